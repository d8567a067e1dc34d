"""ISO 6336-1 method B against ISO/TR 6336-30:2017 example 1."""

import math

import numpy as np
import pytest
from rackdyn.fem.iso6336 import (
    engagement_stiffness_curve,
    flexibility_q,
    iso_curve,
    iso_single_stiffness,
    iso_stiffness_for_case,
    virtual_teeth,
)
from rackdyn.meshes.case import default_case


def example1_contact_ratio():
    """Transverse contact ratio of TR 6336-30 example 1 from standard geometry (ISO 21771),
    with tip diameters d_a = d + 2 m_n (1 + x) (h_aP = 1 m_n) and the working centre distance
    that the profile shifts give. Computed here, independently of rackdyn."""
    mn, an, beta = 8.0, math.radians(20), math.radians(15.8)
    z1, z2, x1, x2 = 17, 103, 0.145, 0.0
    at = math.atan(math.tan(an) / math.cos(beta))
    inv = lambda a: math.tan(a) - a  # noqa: E731
    inv_wt = inv(at) + 2 * math.tan(an) * (x1 + x2) / (z1 + z2)
    lo, hi = 0.0, 1.0
    for _ in range(100):  # invert the involute function by bisection
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if inv(mid) < inv_wt else (lo, mid)
    awt = (lo + hi) / 2
    d1, d2 = z1 * mn / math.cos(beta), z2 * mn / math.cos(beta)
    db1, db2 = d1 * math.cos(at), d2 * math.cos(at)
    a = (d1 + d2) / 2 * math.cos(at) / math.cos(awt)
    da1, da2 = d1 + 2 * mn * (1 + x1), d2 + 2 * mn * (1 + x2)
    g = (math.sqrt(da1**2 - db1**2) + math.sqrt(da2**2 - db2**2)) / 2 - a * math.sin(awt)
    return g / (math.pi * mn * math.cos(at) / math.cos(beta))


def test_tr6336_30_example_1():
    eps = example1_contact_ratio()
    assert eps == pytest.approx(1.55, abs=2.3e-3)  # measured 4.6e-4 (TR gives 1.55)
    r = iso_single_stiffness(17, 103, 0.145, 0.0, math.radians(20), math.radians(15.8),
                             dedendum_coefficient=1.4, contact_ratio=eps, face_width=0.1)
    # measured 2.3e-6 (the TR's six digits); c_gamma_alpha 2.4e-4 (eps computed, not given)
    assert r.single_theoretical == pytest.approx(17.8558, rel=1.1e-5)
    assert r.single == pytest.approx(12.3705, rel=1.1e-5)
    assert r.mesh_alpha == pytest.approx(17.4648, rel=1.2e-3)


def test_virtual_teeth_and_rack():
    assert virtual_teeth(20, 0.0, math.radians(20)) == pytest.approx(20)
    assert math.isinf(virtual_teeth(math.inf, 0.2, math.radians(20)))
    q = flexibility_q(22, math.inf, 0.0, 0.0)
    assert q == pytest.approx(0.04723 + 0.15551 / 22)


def test_basic_rack_factor_is_one_on_isos_reference_rack():
    """C_B corrects ISO's fit for a basic rack other than its reference (alpha_Pn = 20 deg,
    h_fP = 1.2 m_n; ISO 6336-1 clause 9): there it is 1, and c' = c'_th C_M for a spur pair."""
    ref = iso_single_stiffness(22, math.inf, 0.0, 0.0, math.radians(20), 0.0,
                               dedendum_coefficient=1.2, contact_ratio=1.6, face_width=0.06)
    assert ref.c_b == pytest.approx(1.0, rel=1e-15)
    assert ref.single == pytest.approx(0.8 * ref.single_theoretical, rel=1e-15)
    # ISO's two corrections worked by hand for the default rack: 2 % per degree below 20 deg
    # (14 deg: 0.88) and half the dedendum's shortfall from 1.2 m_n (1.066: 1.067)
    iso = iso_stiffness_for_case(default_case())
    assert iso.c_b == pytest.approx(0.88 * 1.067, rel=1e-12)


def test_rack_is_the_limit_of_ever_larger_wheels():
    """z_2 -> inf: the pair with a wheel of 10^3 .. 10^9 teeth tends to the rack (z_2 = inf) as
    1 / z_2 (C3 / z_n2 of q'), and the default case's ISO stiffness is that of its own
    geometry (22 teeth, x = 0, 14 deg, h_fP = (0.9 + 0.166) m, b = 60 mm)."""
    args = dict(shift1=0.0, shift2=0.0, pressure_angle=math.radians(14), helix_angle=0.0,
                dedendum_coefficient=1.066, contact_ratio=1.585, face_width=0.06)
    rack = iso_single_stiffness(22, math.inf, **args)
    gaps = [1 - iso_single_stiffness(22, z2, **args).single / rack.single
            for z2 in (1e3, 1e6, 1e9)]
    assert gaps[0] > gaps[1] > gaps[2] > 0
    assert gaps[0] / gaps[1] == pytest.approx(1e3, rel=1e-2)  # ~ 1 / z_2 (measured 4.7e-3)
    iso = iso_stiffness_for_case(default_case())
    assert iso.single == pytest.approx(rack.single, rel=1e-15)
    assert iso.contact_ratio == pytest.approx(1.585, abs=9e-5)  # the brief: 1.585; measured 1.8e-5
    # c' b in N/m: N/(mm um) x 60 mm = 60 N/um = 6e7 N/m per N/(mm um)
    assert iso.single_pair_stiffness == pytest.approx(iso.single * 6e7, rel=1e-15)


def test_engagement_curve_switches_and_keeps_the_iso_mean():
    case = default_case()
    curve = iso_curve(case, n_positions=60000)
    iso = iso_stiffness_for_case(case)
    assert set(np.unique(curve.pairs_in_contact)) == {1, 2}
    assert len(np.unique(np.round(curve.mesh_stiffness))) == 2
    assert curve.mean == pytest.approx(iso.mean_mesh_stiffness, rel=5.5e-5)  # measured 1.1e-5
    # load balance: the pairs in contact share the whole load equally
    np.testing.assert_allclose(curve.load_share.sum(axis=1), 1.0, rtol=1e-15)
    two = curve.pairs_in_contact == 2
    np.testing.assert_allclose(curve.load_share[two].max(axis=1), 0.5, rtol=1e-15)
    single = engagement_stiffness_curve(np.array([1, 2]), iso, "single")
    assert single[1] == pytest.approx(2 * iso.single_pair_stiffness)


def test_bad_inputs():
    with pytest.raises(ValueError, match="contact_ratio"):
        iso_single_stiffness(20, 40, 0, 0, 0.35, 0.0, 1.25, 0.9, 0.01)
    with pytest.raises(ValueError, match="helix_angle"):
        iso_single_stiffness(20, 40, 0, 0, 0.35, 1.0, 1.25, 1.5, 0.01)
    with pytest.raises(ValueError, match="mode"):
        engagement_stiffness_curve([1, 2], iso_stiffness_for_case(default_case()), "max")
