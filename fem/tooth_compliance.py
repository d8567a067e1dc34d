"""Potential-energy compliances of one tooth pair: the tooth beams, the fillet foundation and
the Hertzian contact. Plain array kernels, vectorised over contact positions.

Every compliance is in m/N for the normal force along the line of action and the
displacement along it (the work-conjugate pair), for the whole face width ``L`` (m).

The cantilever tooth (general beam form, docs/theory/stiffness.md)
--------------------------------------------------------
A force F along the line of action acts at the contact point, at height ``d`` above the
cantilever root on the tooth centreline and at half-thickness ``h`` from it, at angle ``beta``
to the normal of the centreline. Bending, shear and axial energies give (Yang & Lin 1987;
Tian 2004; Chen & Shao 2011)

    1/k_b = int_0^d [(d - y) cos(beta) - h sin(beta)]^2 / (E I_y) dy,   I_y = (2 h_y)^3 L / 12
    1/k_s = int_0^d 1.2 cos^2(beta) / (G A_y) dy,                        A_y = 2 h_y L
    1/k_a = int_0^d sin^2(beta) / (E A_y) dy

with the local half-thickness ``h_y`` at height ``y``. The integrals are evaluated by
Gauss-Legendre quadrature on the real profile:

* Pinion: the involute from the base circle to the contact radius, integrated in the
  pressure angle of the profile point (which removes the square-root behaviour at the base
  circle), plus the straight segment of constant thickness (the base-circle tooth thickness)
  from the root circle to the base circle where the root circle lies below the base circle
  (Chen & Shao 2011). The undercut that the generating rack cuts into that segment is NOT
  modelled here (the FE model has it): the analytical pinion tooth is therefore slightly
  stiffer than the real undercut tooth.
* Rack: a straight-flanked (trapezoidal) cantilever on the rack root line; the force makes the
  pressure angle with the normal of its centreline.

Fillet foundation (Sainsot, Velex & Duverger 2004)
--------------------------------------------------
1/k_f = cos^2(beta)/(E L) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 beta)],
X* = A/theta_f^2 + B h_fi^2 + C h_fi/theta_f + D/theta_f + E h_fi + F, h_fi = r_f / r_int,
u_f: distance from the root circle to where the line of force crosses the centreline,
S_f = 2 r_f theta_f the root arc thickness. The coefficient table was fitted on solid and
rimmed standard gears (:data:`SAINSOT_RANGE`); outside that range the formula extrapolates and
:func:`sainsot_fillet_compliance` warns (:class:`SainsotRangeWarning`). The default pinion
(z = 22 at 14 deg, theta_f = 0.0821 rad, h_fi = 1.664) lies just past the largest fitted
theta_f.
Hand value of the polynomial (theta_f = 0.05 rad, h_fi = 2, terms A/theta^2, B h^2, C h/theta,
D/theta, E h, F): L* = -0.022296 - 0.007994 - 0.009206 + 0.095404 + 0.0542 + 6.8045 =
6.914608; M* = 0.240444 + 0.1124 - 0.333724 - 0.198512 + 0.3248 + 0.9086 = 1.054008;
P* = -0.203808 + 0.742 + 0.000215 + 1.066 + 0.579 + 0.9236 = 3.107007; Q* = -0.024817 +
0.036356 - 0.016386 + 0.156594 - 0.2944 + 0.6904 = 0.547747. With beta = 0.2 rad and
u_f/S_f = 1.5: bracket = 6.914608 * 2.25 + 1.054008 * 1.5 + 3.107007 (1 + 0.547747 *
0.041091) = 20.315818, cos^2 beta = 0.960530, so 1/k_f = 0.960530 * 20.315818 / (210e9 *
0.06) = 1.548727e-9 m/N (checked in ``tests/test_tooth_compliance.py``).
Applied to the pinion only: the formula is fitted to gear bodies (circular rims); the rack's
body is the beam of :mod:`rackdyn.fem.rack_beam`. The rack tooth's local root (foundation)
compliance has no published closed form here and is left out;
the FE comparison measures what this omission costs.

Hertz (docs/theory/stiffness.md): k_h = pi E L / (4 (1 - nu^2)), constant along the path (line
contact
of two bodies of the same material, Yang & Lin 1987). Hand value for steel (E = 210 GPa,
nu = 0.3) over L = 60 mm: pi * 210e9 * 0.06 = 3.958407e10, / (4 * 0.91 = 3.64) =
1.087474e10 N/m (10,875 N/um), i.e. 9.19562e-11 m/N; a 10 kN load flattens the contact by
0.920 um.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .quadrature import gauss_unit as _gauss

__all__ = [
    "SAINSOT_COEFFICIENTS",
    "SAINSOT_RANGE",
    "SainsotRangeWarning",
    "sainsot_coefficient",
    "sainsot_fillet_kernel",
    "cantilever_compliance",
    "pinion_tooth_compliance",
    "rack_tooth_compliance",
    "sainsot_fillet_compliance",
    "hertz_compliance",
]

#: Sainsot et al. (2004) table: rows L*, M*, P*, Q*; columns A, B, C, D, E, F.
SAINSOT_COEFFICIENTS = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}

#: Range of the fit: Sainsot, Velex & Duverger (2004) fitted the table on FE models of standard
#: gears (basic rack 20 deg, h_a* = 1, c* = 0.25) of 25 to 250 teeth with h_fi = r_f / r_int
#: from 1.4 to 7 (as cited in the literature that uses the table; the original's table of the
#: fitting set was not available to re-check here). The theta_f bounds are theta_f =
#: asin(r_b sin psi_b / r_f) of that rack at z = 250 and z = 25.
SAINSOT_RANGE = {"theta_f": (0.0201, 0.0811), "h_fi": (1.4, 7.0)}


class SainsotRangeWarning(UserWarning):
    """Sainsot's fillet coefficients are evaluated outside the range they were fitted on."""


_GAUSS_N = 24


def _shear_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio))


def cantilever_compliance(y, half_thickness, dy_weight, load_height, load_offset, beta,
                          youngs_modulus, poisson_ratio, face_width):
    """Bending, shear and axial compliance (m/N) of a variable-section cantilever.

    Parameters
    ----------
    y : (..., q) m -- quadrature heights above the root (0 <= y <= load_height)
    half_thickness : (..., q) m -- h_y at those heights
    dy_weight : (..., q) m -- quadrature weights times dy (so sum(f * dy_weight) = int f dy)
    load_height : (...) m -- d, height of the load point above the root
    load_offset : (...) m -- h, half-thickness (lateral offset) of the load point
    beta : (...) rad -- angle of the force with the normal of the centreline
    youngs_modulus : Pa; poisson_ratio : -; face_width : m

    Returns
    -------
    (c_bending, c_shear, c_axial) arrays of shape (...)
    """
    E, L = youngs_modulus, face_width
    G = _shear_modulus(E, poisson_ratio)
    d = np.asarray(load_height)[..., None]
    hl = np.asarray(load_offset)[..., None]
    b = np.asarray(beta)[..., None]
    area = 2.0 * half_thickness * L
    inertia = (2.0 * half_thickness) ** 3 * L / 12.0
    arm = (d - y) * np.cos(b) - hl * np.sin(b)
    c_b = np.sum(arm**2 / (E * inertia) * dy_weight, axis=-1)
    c_s = np.sum(1.2 * np.cos(b) ** 2 / (G * area) * dy_weight, axis=-1)
    c_a = np.sum(np.sin(b) ** 2 / (E * area) * dy_weight, axis=-1)
    return c_b, c_s, c_a


def _pinion_load_point(contact_radius, base_radius, base_half_angle):
    """Load point of a pinion tooth in tooth coordinates (centreline = y axis).

    Returns (x_c, y_c, beta): half-thickness offset, height above the centre, load angle
    beta = tan(a_c) - psi_b with cos a_c = r_b / r_c (Tian 2004: alpha_1).
    """
    rc = np.asarray(contact_radius, dtype=float)
    ac = np.arccos(np.clip(base_radius / rc, -1.0, 1.0))
    psi = base_half_angle - (np.tan(ac) - ac)
    return rc * np.sin(psi), rc * np.cos(psi), np.tan(ac) - base_half_angle


def pinion_tooth_compliance(contact_radius, base_radius, root_radius, base_half_angle,
                            youngs_modulus, poisson_ratio, face_width, n_gauss=_GAUSS_N):
    """Bending, shear and axial compliance (m/N) of the involute pinion tooth.

    The cantilever root is the root circle; between the root and the base circle (if the
    root lies below it) the tooth is a straight segment with the base-circle thickness
    (Chen & Shao 2011). ``contact_radius`` (m) is any array of contact radii >= r_b.

    Returns (c_b, c_s, c_a) with the shape of ``contact_radius``.
    """
    rc = np.asarray(contact_radius, dtype=float)
    if np.any(rc < base_radius * (1 - 1e-9)):
        raise ValueError("contact_radius: every contact must lie on the involute (>= r_b)")
    xc, yc, beta = _pinion_load_point(rc, base_radius, base_half_angle)
    hb = base_radius * math.sin(base_half_angle)
    yb = base_radius * math.cos(base_half_angle)
    r_root = min(root_radius, base_radius)
    y_root = math.sqrt(max(r_root**2 - hb**2, 0.0))
    t, w = _gauss(n_gauss)
    # involute segment, parameter: pressure angle a of the profile point, 0..a_c
    ac = np.arccos(np.clip(base_radius / rc, -1.0, 1.0))[..., None]
    a = ac * t
    rho = base_radius / np.cos(a)
    psi = base_half_angle - (np.tan(a) - a)
    y_inv = rho * np.cos(psi) - y_root
    h_inv = rho * np.sin(psi)
    dy_da = (np.cos(psi) + np.sin(psi) * np.tan(a)) * base_radius * np.sin(a) / np.cos(a) ** 2
    wt_inv = dy_da * ac * w
    # straight segment below the base circle (constant thickness 2 h_b)
    seg = yb - y_root
    y_seg = np.broadcast_to(seg * t, y_inv.shape)
    h_seg = np.full_like(y_inv, hb)
    wt_seg = np.broadcast_to(seg * w, y_inv.shape)
    y_all = np.concatenate([y_seg, y_inv], axis=-1)
    h_all = np.concatenate([h_seg, h_inv], axis=-1)
    w_all = np.concatenate([wt_seg, wt_inv], axis=-1)
    return cantilever_compliance(y_all, h_all, w_all, yc - y_root, xc, beta, youngs_modulus,
                                 poisson_ratio, face_width)


def sainsot_coefficient(name: str, theta_f: float, h_fi: float) -> float:
    """X*(theta_f, h_fi) = A/theta_f^2 + B h_fi^2 + C h_fi/theta_f + D/theta_f + E h_fi + F."""
    A, B, C, D, E, F = SAINSOT_COEFFICIENTS[name]
    return A / theta_f**2 + B * h_fi**2 + C * h_fi / theta_f + D / theta_f + E * h_fi + F


def sainsot_fillet_kernel(ratio, beta, theta_f: float, h_fi: float, youngs_modulus: float,
                          face_width: float):
    """1/k_f = cos^2(beta)/(E L) [L* r^2 + M* r + P* (1 + Q* tan^2 beta)] in m/N (Sainsot et al.
    2004), with r = u_f / S_f (``ratio``) and the coefficients at (theta_f, h_fi); warns
    (:class:`SainsotRangeWarning`) outside :data:`SAINSOT_RANGE`."""
    for name, value in (("theta_f", theta_f), ("h_fi", h_fi)):
        lo, hi = SAINSOT_RANGE[name]
        if not lo <= value <= hi:
            warnings.warn(
                f"Sainsot fillet coefficients evaluated at {name} = {value:.4g}, outside the "
                f"fitted range [{lo:g}, {hi:g}]: the fillet-foundation term extrapolates. "
                "For the result: the analytical method's pinion fillet compliance (with the "
                "default pinion about half of a tooth pair's compliance) comes from "
                "Sainsot et al. (2004) beyond the gears they fitted, so read the analytical "
                "k_m with that uncertainty; the FE and ISO methods do not use the formula",
                SainsotRangeWarning, stacklevel=3)
    Ls, Ms, Ps, Qs = (sainsot_coefficient(k, theta_f, h_fi) for k in "LMPQ")
    ratio, beta = np.asarray(ratio, dtype=float), np.asarray(beta, dtype=float)
    return (np.cos(beta) ** 2 / (youngs_modulus * face_width)
            * (Ls * ratio**2 + Ms * ratio + Ps * (1.0 + Qs * np.tan(beta) ** 2)))


def sainsot_fillet_compliance(contact_radius, base_radius, root_radius, base_half_angle,
                              bore_radius, youngs_modulus, face_width):
    """Fillet-foundation compliance (m/N) of the pinion tooth, Sainsot et al. (2004).

    theta_f is the half-angle of the tooth at the root circle, from the straight-segment
    thickness (the base-circle half-thickness h_b: sin theta_f = h_b / r_f); S_f = 2 r_f
    theta_f; u_f = y_cross - r_f cos theta_f with y_cross where the line of force crosses the
    centreline; h_fi = r_f / r_int (r_int: bore radius). See :func:`sainsot_fillet_kernel`.
    """
    xc, yc, beta = _pinion_load_point(contact_radius, base_radius, base_half_angle)
    hb = base_radius * math.sin(base_half_angle)
    rf = root_radius
    theta_f = math.asin(min(hb / rf, 1.0))
    y_cross = yc - xc * np.tan(beta)
    u_f = y_cross - rf * math.cos(theta_f)
    return sainsot_fillet_kernel(u_f / (2.0 * rf * theta_f), beta, theta_f, rf / bore_radius,
                                 youngs_modulus, face_width)


def rack_tooth_compliance(load_height, pitch, datum_height, pressure_angle, youngs_modulus,
                          poisson_ratio, face_width, n_gauss=_GAUSS_N):
    """Bending, shear and axial compliance (m/N) of the trapezoidal rack tooth.

    ``load_height`` (m): contact height above the rack root line; ``datum_height`` (m): height
    of the datum line (where the tooth is p/2 thick) above the root. Half-thickness
    h(y) = p/4 + (datum_height - y) tan(a); the force makes the angle ``a`` with the normal of
    the (vertical) centreline.
    """
    d = np.asarray(load_height, dtype=float)
    if np.any(d <= 0):
        raise ValueError("load_height: contacts must lie above the rack root line (> 0 m)")
    ta = math.tan(pressure_angle)
    t, w = _gauss(n_gauss)
    y = d[..., None] * t
    h = pitch / 4.0 + (datum_height - y) * ta
    wt = d[..., None] * w
    h_load = pitch / 4.0 + (datum_height - d) * ta
    beta = np.full_like(d, pressure_angle)
    return cantilever_compliance(y, h, wt, d, h_load, beta, youngs_modulus, poisson_ratio,
                                 face_width)


def hertz_compliance(youngs_modulus: float, poisson_ratio: float, face_width: float) -> float:
    """Hertzian contact compliance 1/k_h = 4 (1 - nu^2) / (pi E L) in m/N
    (docs/theory/stiffness.md)."""
    return 4.0 * (1.0 - poisson_ratio**2) / (math.pi * youngs_modulus * face_width)
