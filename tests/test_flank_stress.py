"""ISO 6336-2 flank factors against ISO/TR 6336-30:2017 example 1 (m_n = 8 mm, z = 17/103,
alpha_n = 20 deg, beta = 15.8 deg, x = 0.145/0, a_w = 500 mm, b = 100 mm, steel E = 206 GPa,
nu = 0.3): Z_H = 2.39533, Z_E = 189.8117 sqrt(N/mm^2), Z_eps = 0.803, as tabulated from the
TR in the public gfsReboucas/Drivetrain repository (MATISO_6336.m, example_01). The test
works out the example's transverse angles and contact ratio from the gear data itself."""

import math

import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.strength.flank_stress import (
    contact_ratio_factor,
    elasticity_factor,
    helix_factor_flank,
    nominal_contact_stress,
    single_pair_factor_rack,
    zone_factor,
)
from rackdyn.rom.strength.tooth_factors import stress_factors
from test_iso6336 import example1_contact_ratio


def test_tr6336_30_example_1_zone_factor():
    mn, an, beta, z1, z2, aw = 8.0, math.radians(20), math.radians(15.8), 17, 103, 500.0
    at = math.atan(math.tan(an) / math.cos(beta))
    a0 = mn * (z1 + z2) / (2 * math.cos(beta))
    awt = math.acos(a0 * math.cos(at) / aw)
    # measured 1.8e-6 (the TR gives five digits)
    assert zone_factor(at, awt, beta) == pytest.approx(2.39533, rel=9e-6)


def test_tr6336_30_example_1_elasticity_and_contact_ratio_factors():
    z_e = elasticity_factor(206e9, 0.3, 206e9, 0.3) / math.sqrt(1e6)  # sqrt(N/mm^2)
    assert z_e == pytest.approx(189.8117, rel=1.2e-8)  # measured 2.3e-9
    eps_beta = 100.0 * math.sin(math.radians(15.8)) / (math.pi * 8.0)  # b sin(beta)/(pi m_n)
    assert eps_beta > 1.0
    # measured 4.2e-4 (the TR rounds Z_eps to three digits)
    assert contact_ratio_factor(example1_contact_ratio(), eps_beta) == pytest.approx(
        0.803, rel=2.1e-3)


def test_spur_and_rack_forms():
    a = math.radians(14)
    # spur pinion on a rack: alpha_wt = alpha, Z_H = 2 / sqrt(sin 2 alpha)
    assert zone_factor(a, a) == pytest.approx(2 / math.sqrt(math.sin(2 * a)), rel=1e-12)
    assert contact_ratio_factor(1.585) == pytest.approx(math.sqrt((4 - 1.585) / 3), rel=1e-12)
    assert helix_factor_flank(0.0) == 1.0
    # 1 / sqrt(cos 15 deg) = 1 / sqrt(0.9659258) = 1.0174852, by hand (ISO 6336-2:2019 clause 9)
    assert helix_factor_flank(math.radians(15.0)) == pytest.approx(1.0174852, rel=1e-7)
    assert single_pair_factor_rack(0.08, 0.1) == 1.0
    assert single_pair_factor_rack(0.09, 0.04) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="base circle"):
        single_pair_factor_rack(0.08, 0.0)
    assert nominal_contact_stress(4.0, 1.0, 1.0, 2.0) == pytest.approx(4.0)
    assert nominal_contact_stress(4.0, 1.0, 1.0, 2.0, gear_ratio=1.0) == pytest.approx(
        4.0 * math.sqrt(2))


def test_default_case_z_b_from_the_single_contact_point_by_hand():
    """Z_B = sqrt(rho_C / rho_B): rho_C = r sin a (pitch point), rho_B the pinion flank's
    radius of curvature one base pitch past the end of the path (pinion tip circle)."""
    case = default_case()
    geo = pinion_rack_geometry(case)
    r, a = 22 * 31.831e-3 / 2, math.radians(14)
    pb = math.pi * 31.831e-3 * math.cos(a)
    ra = r + 0.9 * 31.831e-3
    rb = r * math.cos(a)
    rho_b = math.sqrt(ra**2 - rb**2) - pb  # from the base tangent point to B
    f = stress_factors(case)
    assert geo.end_reason == "the pinion tip circle"
    assert f.pinion.Z_BD == pytest.approx(math.sqrt(r * math.sin(a) / rho_b), rel=1e-12)
    assert f.rack.Z_BD == 1.0
    # sigma_H per sqrt(N): Z_B|D Z_H Z_E Z_eps Z_beta / sqrt(d_1 b) (ISO 6336-2 clause 5)
    d1, b = 2 * r, 0.060
    for body in (f.pinion, f.rack):
        assert body.contact_stress_per_root_force == pytest.approx(
            body.Z_BD * f.Z_H * f.Z_E * f.Z_eps / math.sqrt(d1 * b), rel=1e-12)


def test_tr6336_30_example_1_nominal_contact_stress():
    """sigma_H0 = Z_H Z_E Z_eps Z_beta sqrt(F_t / (d_1 b) (u + 1) / u) with the TR's own
    factors and load (F_t = 127352 N, d_1 = m_n z_1 / cos(beta), b = 100 mm, u = 103/17):
    the TR's 1206.58 N/mm^2."""
    factor = 2.39533 * 189.8117 * 0.803 * 1.0194 * math.sqrt(1e6)  # sqrt(Pa)
    d1 = 8e-3 * 17 / math.cos(math.radians(15.8))
    s = nominal_contact_stress(127352.0, d1, 0.1, factor, gear_ratio=103 / 17)
    # measured 6.1e-4 (the TR's factors are rounded to 4-6 digits, Z_eps to three)
    assert float(s) / 1e6 == pytest.approx(1206.58207, rel=3e-3)
