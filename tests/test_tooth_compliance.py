"""Tooth compliance kernels against closed forms and an independent formulation."""

import math

import numpy as np
import pytest
from rackdyn.fem.tooth_compliance import (
    SainsotRangeWarning,
    cantilever_compliance,
    hertz_compliance,
    pinion_tooth_compliance,
    rack_tooth_compliance,
    sainsot_coefficient,
    sainsot_fillet_compliance,
    sainsot_fillet_kernel,
)

E, NU, B = 210e9, 0.3, 0.06
G = E / (2 * (1 + NU))


def tian_pinion_compliance(alpha1, alpha2, youngs_modulus, poisson_ratio, face_width,
                           n_gauss=64):
    """Tian's (2004) closed-form integrals for a tooth rooted at its base circle (m/N).

    Test-only oracle: an independent formulation (integration variable: the involute roll
    angle) used to check :func:`pinion_tooth_compliance` when the root circle coincides with
    the base circle.
    ``alpha1``: load angle (rad), ``alpha2``: half tooth angle on the base circle (rad).
    Returns (c_b, c_s, c_a).
    """
    E, L, nu = youngs_modulus, face_width, poisson_ratio
    a1 = np.asarray(alpha1, dtype=float)[..., None]
    x, w = np.polynomial.legendre.leggauss(n_gauss)
    lo, hi = -a1, alpha2
    a = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    wa = 0.5 * (hi - lo) * w
    den = np.sin(a) + (alpha2 - a) * np.cos(a)
    num_b = 3.0 * (1.0 + np.cos(a1) * ((alpha2 - a) * np.sin(a) - np.cos(a))) ** 2
    c_b = np.sum(num_b * (alpha2 - a) * np.cos(a) / (2.0 * E * L * den**3) * wa, axis=-1)
    c_s = np.sum(1.2 * (1 + nu) * (alpha2 - a) * np.cos(a) * np.cos(a1) ** 2 / (E * L * den)
                 * wa, axis=-1)
    c_a = np.sum((alpha2 - a) * np.cos(a) * np.sin(a1) ** 2 / (2.0 * E * L * den) * wa,
                 axis=-1)
    return c_b, c_s, c_a


def test_rectangular_tooth_is_a_timoshenko_cantilever():
    """With a 0 deg flank the rack tooth is a rectangle and the force is transverse."""
    pitch, d = 0.1, 0.04
    c_b, c_s, c_a = rack_tooth_compliance(np.array([d]), pitch, 0.03, 0.0, E, NU, B)
    h = pitch / 2  # full thickness
    inertia, area = B * h**3 / 12, B * h
    assert c_b[0] == pytest.approx(d**3 / (3 * E * inertia), rel=1e-14, abs=0)
    assert c_s[0] == pytest.approx(d / ((5 / 6) * G * area), rel=1e-14, abs=0)  # 1.2 = 1/kappa
    assert c_a[0] == pytest.approx(0.0, abs=1e-25)


def test_inclined_force_on_rectangular_cantilever():
    d, h, beta = 0.05, 0.01, math.radians(25)
    t, w = np.polynomial.legendre.leggauss(16)
    y = 0.5 * d * (t + 1)
    wt = 0.5 * d * w
    c_b, c_s, c_a = cantilever_compliance(y, np.full_like(y, h), wt, d, h, beta, E, NU, B)
    inertia, area = B * (2 * h) ** 3 / 12, 2 * h * B
    cb, sb = math.cos(beta), math.sin(beta)
    hand = (cb**2 * d**3 / 3 - cb * sb * h * d**2 + sb**2 * h**2 * d) / (E * inertia)
    assert c_b == pytest.approx(hand, rel=1e-14, abs=0)
    assert c_s == pytest.approx(1.2 * cb**2 * d / (G * area), rel=1e-14, abs=0)
    assert c_a == pytest.approx(sb**2 * d / (E * area), rel=1e-14, abs=0)


def test_pinion_tooth_matches_tian_closed_form_when_rooted_at_base_circle():
    rb, psi_b = 0.33974, 0.07637
    rc = np.linspace(rb * 1.002, 0.3788, 7)
    mine = pinion_tooth_compliance(rc, rb, rb, psi_b, E, NU, B)
    ac = np.arccos(rb / rc)
    tian = tian_pinion_compliance(np.tan(ac) - psi_b, psi_b, E, NU, B)
    for a, b in zip(mine, tian, strict=True):
        assert np.allclose(a, b, rtol=1e-6)


def test_straight_segment_adds_compliance():
    rb, psi_b = 0.33974, 0.07637
    rc = np.array([0.35, 0.37])
    with_seg = sum(pinion_tooth_compliance(rc, rb, 0.3162, psi_b, E, NU, B))
    without = sum(pinion_tooth_compliance(rc, rb, rb, psi_b, E, NU, B))
    assert np.all(with_seg > without)


def test_compliance_grows_toward_the_tip():
    rb, psi_b = 0.33974, 0.07637
    rc = np.linspace(0.341, 0.378, 10)
    total = sum(pinion_tooth_compliance(rc, rb, 0.3162, psi_b, E, NU, B))
    total = total + sainsot_fillet_compliance(rc, rb, 0.3162, psi_b, 0.19, E, B)
    assert np.all(np.diff(total) > 0)
    rack = sum(rack_tooth_compliance(np.linspace(0.005, 0.05, 10), 0.1, 0.0339,
                                     math.radians(14), E, NU, B))
    assert np.all(np.diff(rack) > 0)


def test_hertz_against_hand_value():
    """Steel, 60 mm face: k_h = pi 210e9 0.06 / 3.64 = 1.087474e10 N/m (hand, docstring)."""
    assert 1.0 / hertz_compliance(E, NU, B) == pytest.approx(1.087474e10, rel=1e-6)
    assert 10e3 * hertz_compliance(E, NU, B) == pytest.approx(0.920e-6, rel=1e-3)  # 10 kN


def test_sainsot_coefficients_against_hand_values():
    """theta_f = 0.05 rad, h_fi = 2: the six terms summed by hand (module docstring)."""
    hand = {"L": 6.914608, "M": 1.054008, "P": 3.107007, "Q": 0.547747}
    for name, value in hand.items():
        assert sainsot_coefficient(name, 0.05, 2.0) == pytest.approx(value, abs=2e-6)


def test_sainsot_kernel_against_hand_value():
    c = sainsot_fillet_kernel(1.5, 0.2, 0.05, 2.0, E, B)
    # the hand value of the module docstring (coefficients to six decimals): measured 3.3e-8
    assert c == pytest.approx(1.548727e-9, rel=1.7e-7, abs=0)


def test_fillet_geometry_from_the_base_circle_tangent():
    """u_f from an independent construction: the line of force is the tangent to the base
    circle through the contact point (it touches it at polar angle psi_b - tan a_c from the
    centreline), intersected with the centreline."""
    rb, psi_b, rf, rint = 0.33974, 0.07637, 0.3162, 0.19
    rc = 0.36
    ac = math.acos(rb / rc)
    psi = psi_b - (math.tan(ac) - ac)
    cx, cy = rc * math.sin(psi), rc * math.cos(psi)
    tx, ty = rb * math.sin(psi_b - math.tan(ac)), rb * math.cos(psi_b - math.tan(ac))
    assert (cx - tx) * tx + (cy - ty) * ty == pytest.approx(0.0, abs=1e-12)  # tangent at T
    y_cross = cy - cx * (cy - ty) / (cx - tx)  # the line C-T at x = 0
    theta_f = math.asin(rb * math.sin(psi_b) / rf)
    beta = math.atan2(cy - ty, cx - tx)  # angle of the force to the centreline normal (x)
    ratio = (y_cross - rf * math.cos(theta_f)) / (2 * rf * theta_f)
    want = sainsot_fillet_kernel(ratio, beta, theta_f, rf / rint, E, B)
    with pytest.warns(SainsotRangeWarning):
        got = sainsot_fillet_compliance(np.array(rc), rb, rf, psi_b, rint, E, B)
    assert got == pytest.approx(want, rel=1e-14, abs=0)  # measured 0


def test_sainsot_warns_outside_the_fitted_range():
    with pytest.warns(SainsotRangeWarning, match="theta_f = 0.09"):
        sainsot_fillet_kernel(1.0, 0.2, 0.09, 2.0, E, B)
    with pytest.warns(SainsotRangeWarning, match="h_fi = 1.2"):
        sainsot_fillet_kernel(1.0, 0.2, 0.05, 1.2, E, B)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sainsot_fillet_kernel(1.0, 0.2, 0.05, 2.0, E, B)  # inside: silent


def test_bad_inputs():
    with pytest.raises(ValueError, match="contact_radius"):
        pinion_tooth_compliance(np.array([0.3]), 0.34, 0.32, 0.07, E, NU, B)
    with pytest.raises(ValueError, match="load_height"):
        rack_tooth_compliance(np.array([-0.01]), 0.1, 0.03, 0.2, E, NU, B)


def test_sainsot_warns_exactly_outside_its_published_range():
    """Sainsot, Velex & Duverger (2004) fitted theta_f in [0.0201, 0.0811] rad and h_fi in
    [1.4, 7.0]: a warning just outside each edge, silence just inside."""
    import warnings

    for theta_f, h_fi in ((0.0200, 2.0), (0.0812, 2.0), (0.05, 1.399), (0.05, 7.01)):
        with pytest.warns(SainsotRangeWarning):
            sainsot_fillet_kernel(1.0, 0.2, theta_f, h_fi, E, B)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for theta_f, h_fi in ((0.0202, 1.401), (0.0810, 6.99)):
            sainsot_fillet_kernel(1.0, 0.2, theta_f, h_fi, E, B)


def test_rack_tooth_is_the_trapezoid_of_the_basic_rack():
    """The rack tooth is p/2 thick at its datum line and its flanks lean at the pressure
    angle; the load sits on the flank. Its energy integrals (bending with the load's offset,
    shear, axial) by adaptive quadrature over that trapezoid against the module's Gauss
    rule: measured 1.3e-15."""
    from scipy import integrate

    pitch, datum, alpha = 0.1, 0.0339, math.radians(14)
    for d in (0.01, 0.03, 0.05):
        def half(y):  # half-thickness: the flank through (p/4, datum) at alpha
            return pitch / 4 + (datum - y) * math.tan(alpha)

        def bending(y, d=d):
            arm = (d - y) * math.cos(alpha) - half(d) * math.sin(alpha)
            return arm**2 / (E * B * (2 * half(y)) ** 3 / 12)

        want = (integrate.quad(bending, 0.0, d, epsabs=0, epsrel=1e-13)[0],
                integrate.quad(lambda y: 1.2 * math.cos(alpha) ** 2 / (G * 2 * half(y) * B),
                               0.0, d, epsabs=0, epsrel=1e-13)[0],
                integrate.quad(lambda y: math.sin(alpha) ** 2 / (E * 2 * half(y) * B),
                               0.0, d, epsabs=0, epsrel=1e-13)[0])
        got = rack_tooth_compliance(np.array([d]), pitch, datum, alpha, E, NU, B)
        for g, w in zip(got, want, strict=True):
            assert g[0] == pytest.approx(w, rel=6e-15, abs=0)


def test_straight_segment_is_a_constant_section_beam_below_the_base_circle():
    """Root circle below the base circle (Chen & Shao 2011): the tooth between them is a
    straight segment of the base circle's half-thickness h_b, from the root circle
    (height sqrt(r_f^2 - h_b^2) above the centre) to the base circle; it adds its own
    closed-form energy -- bending int ((D - y) cos b - x_c sin b)^2 / (E I) dy, shear
    1.2 cos^2 b s / (G A), axial sin^2 b s / (E A), D the load's height above the root --
    to the tooth rooted at the base circle (measured 5.6e-16)."""
    rb, psi_b, rf = 0.33974, 0.07637, 0.3162
    rc = np.array([0.345, 0.36, 0.375])
    low = pinion_tooth_compliance(rc, rb, rf, psi_b, E, NU, B)
    base = pinion_tooth_compliance(rc, rb, rb, psi_b, E, NU, B)
    hb, yb = rb * math.sin(psi_b), rb * math.cos(psi_b)
    y_root = math.sqrt(rf**2 - hb**2)
    s = yb - y_root  # the segment's length
    ac = np.arccos(rb / rc)
    psi = psi_b - (np.tan(ac) - ac)
    xc, yc, beta = rc * np.sin(psi), rc * np.cos(psi), np.tan(ac) - psi_b
    inertia, area = B * (2 * hb) ** 3 / 12, 2 * hb * B
    cb, sb = np.cos(beta), np.sin(beta)
    arm = lambda y: (yc - y_root - y) * cb - xc * sb  # noqa: E731
    seg_b = (arm(0.0) ** 3 - arm(s) ** 3) / (3 * cb * E * inertia)
    seg_s = 1.2 * cb**2 * s / (G * area)
    seg_a = sb**2 * s / (E * area)
    for lo, bs, seg in zip(low, base, (seg_b, seg_s, seg_a), strict=True):
        np.testing.assert_allclose(lo - bs, seg, rtol=3e-15)
