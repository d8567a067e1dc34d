"""The supported rack bar against textbook beam formulas."""

import math

import numpy as np
import pytest
from rackdyn.fem.rack_beam import build_rack_beam, shear_coefficient

E, NU, H, B = 210e9, 0.3, 0.06, 0.06
G = E / (2 * (1 + NU))
I, A = B * H**3 / 12, B * H
KGA = shear_coefficient(NU) * G * A
VERTICAL = math.pi / 2  # a 90 deg "pressure angle": a purely vertical force


def vertical_compliance(beam, x, e=0.0):
    c = beam.compliance_matrix(np.array([[x]]), np.array([[e]]), VERTICAL)
    return c[0, 0, 0]


def test_simply_supported_span_mid_deflection():
    span = 0.6
    beam = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU)
    hand = span**3 / (48 * E * I) + span / (4 * KGA)
    assert vertical_compliance(beam, span / 2) == pytest.approx(hand, rel=3.4e-4)  # 6.7e-5


def test_simply_supported_off_centre_deflection():
    span, a = 0.6, 0.2
    b = span - a
    beam = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU)
    hand = a**2 * b**2 / (3 * E * I * span) + a * b / (KGA * span)
    assert vertical_compliance(beam, a) == pytest.approx(hand, rel=3.8e-4)  # measured 7.6e-5


def test_clamped_patches_approach_fixed_fixed_span():
    """Long rigid patches hold the bottom fibre: the span is close to the ideal fixed-fixed
    beam, a little softer because the held section can still rotate by shear."""
    span = 0.6
    hand = span**3 / (192 * E * I) + span / (4 * KGA)
    prev = math.inf
    for patch in (0.02, 0.1, 0.2):
        total = span + 2 * patch
        beam = build_rack_beam(total, H, B, 0.0, [0.0, total], 2 * patch, E, NU,
                               node_spacing=2e-3)
        c = vertical_compliance(beam, total / 2)
        assert hand < c < prev
        prev = c
    assert prev < 1.15 * hand


def test_compliance_vanishes_toward_rigid_supports():
    beam = build_rack_beam(1.2, H, B, 0.0, [0.0, 0.6, 1.2], 0.08, E, NU)
    xs = np.array([0.60, 0.64, 0.645, 0.66, 0.7, 0.9])
    c = np.array([vertical_compliance(beam, x) for x in xs])
    assert c[0] == pytest.approx(0.0, abs=1e-6 * c[-1])
    assert c[1] == pytest.approx(0.0, abs=1e-6 * c[-1])  # on the patch (0.56..0.64)
    assert np.all(np.diff(c[1:]) > 0)
    assert c[2] < 1e-2 * c[-1]  # 5 mm off the patch: only the shear term a/(kGA) is left


def test_elastic_supports_add_their_spring_and_tend_to_rigid():
    span = 0.6
    rigid = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU)
    k = 50e6
    soft = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU, vertical_stiffness=k)
    # each point spring carries P/2 and sinks P/(2k): mid-span sinks P/(2k) more
    assert vertical_compliance(soft, 0.3) - vertical_compliance(rigid, 0.3) == pytest.approx(
        1 / (2 * k), rel=4.6e-11, abs=0)  # measured 9.2e-12
    stiff = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU, vertical_stiffness=1e16)
    assert vertical_compliance(stiff, 0.3) == pytest.approx(vertical_compliance(rigid, 0.3),
                                                            rel=1.2e-8, abs=0)  # 2.5e-9


def test_axial_bar_between_fixed_ends():
    span, a = 0.6, 0.2
    beam = build_rack_beam(span, H, B, 0.0, [0.0, span], 0.0, E, NU)
    c = beam.compliance_matrix(np.array([[a]]), np.array([[0.0]]), 0.0)[0, 0, 0]
    assert c == pytest.approx(a * (span - a) / (E * A * span), rel=3.4e-13, abs=0)  # 6.8e-14


def test_compliance_matrix_symmetric_positive():
    beam = build_rack_beam(2.4, H, B, -0.06, np.arange(5) * 0.6, 0.08, E, NU)
    x = np.array([[0.7, 0.8, 0.9]])
    y = np.array([[0.0, 0.01, 0.02]])
    C = beam.compliance_matrix(x, y, math.radians(14))[0]
    assert np.allclose(C, C.T, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(C) > 0)


def test_unsupported_bar_is_refused():
    with pytest.raises(ValueError, match="not held"):
        build_rack_beam(0.6, H, B, 0.0, [0.3], 0.0, E, NU)


def test_cowper_shear_coefficient_of_a_rectangle():
    """Cowper (1966), rectangle: 5/6 at nu = 0 (Timoshenko's classical value) and 0.850 at
    nu = 0.3; 6/7 for the incompressible limit."""
    assert shear_coefficient(0.0) == pytest.approx(5 / 6, rel=1e-15)
    assert shear_coefficient(0.3) == pytest.approx(0.850, abs=5e-4)  # 0.84967
    assert shear_coefficient(0.5) == pytest.approx(6 / 7, rel=1e-15)


def test_flexibility_columns_are_the_whole_inverse_bit_for_bit():
    """The columns a compliance needs (RackBeam.flexibility_block) are those of the whole
    inverse, bit for bit (LAPACK's banded solve takes each right-hand side on its own), with
    zero rows and columns at the dofs a point support holds; the whole inverse times the
    bar's stiffness is the identity on the free dofs (the factor's own product U^T U)."""
    beam = build_rack_beam(1.2, H, B, -0.06, [0.0, 0.6, 1.2], 0.0, E, NU)  # pins: held dofs
    whole = beam.flexibility
    held = np.nonzero(~beam.free)[0]
    assert held.size > 0 and not whole[held].any() and not whole[:, held].any()
    rng = np.random.default_rng(3)
    dofs = np.concatenate([rng.choice(beam.free.size, 40, replace=False), held[:2]])
    assert np.array_equal(beam.flexibility_block(dofs), whole[np.ix_(dofs, dofs)])
    u = beam.factor  # upper banded: row bw - d holds diagonal d
    bw, nf = u.shape[0] - 1, u.shape[1]
    dense_u = sum(np.diag(u[bw - d, d:], d) for d in range(bw + 1))
    stiffness = dense_u.T @ dense_u
    product = whole[np.ix_(beam.free, beam.free)] @ stiffness
    assert np.abs(product - np.eye(nf)).max() < 1e-10  # measured 1.9e-11 (condition 2e7)
