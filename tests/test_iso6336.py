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
    assert eps == pytest.approx(1.55, abs=0.01)
    r = iso_single_stiffness(17, 103, 0.145, 0.0, math.radians(20), math.radians(15.8),
                             dedendum_coefficient=1.4, contact_ratio=eps, face_width=0.1)
    assert r.single_theoretical == pytest.approx(17.8558, rel=5e-3)
    assert r.single == pytest.approx(12.3705, rel=5e-3)
    assert r.mesh_alpha == pytest.approx(17.4648, rel=5e-3)


def test_virtual_teeth_and_rack():
    assert virtual_teeth(20, 0.0, math.radians(20)) == pytest.approx(20)
    assert math.isinf(virtual_teeth(math.inf, 0.2, math.radians(20)))
    q = flexibility_q(22, math.inf, 0.0, 0.0)
    assert q == pytest.approx(0.04723 + 0.15551 / 22)


def test_default_case_values():
    iso = iso_stiffness_for_case(default_case())
    c_b = (1 + 0.5 * (1.2 - 1.066)) * (1 - 0.02 * (20 - 14))
    assert iso.c_b == pytest.approx(c_b)
    assert iso.single == pytest.approx(0.8 * c_b / (0.04723 + 0.15551 / 22))
    # c' b in N/m: N/(mm um) x mm -> N/um
    assert iso.single_pair_stiffness == pytest.approx(iso.single * 60 * 1e6)


def test_engagement_curve_switches_and_keeps_the_iso_mean():
    case = default_case()
    curve = iso_curve(case, n_positions=60000)
    iso = iso_stiffness_for_case(case)
    assert set(np.unique(curve.pairs_in_contact)) == {1, 2}
    assert len(np.unique(np.round(curve.mesh_stiffness))) == 2
    assert curve.mean == pytest.approx(iso.mean_mesh_stiffness, rel=2e-3)
    single = engagement_stiffness_curve(np.array([1, 2]), iso, "single")
    assert single[1] == pytest.approx(2 * iso.single_pair_stiffness)


def test_bad_inputs():
    with pytest.raises(ValueError, match="contact_ratio"):
        iso_single_stiffness(20, 40, 0, 0, 0.35, 0.0, 1.25, 0.9, 0.01)
    with pytest.raises(ValueError, match="helix_angle"):
        iso_single_stiffness(20, 40, 0, 0, 0.35, 1.0, 1.25, 1.5, 0.01)
    with pytest.raises(ValueError, match="mode"):
        engagement_stiffness_curve([1, 2], iso_stiffness_for_case(default_case()), "max")
