"""S-N curves (ISO 6336-2/-3/-5, EN 1993-1-9) and Palmgren-Miner damage.

References written out here: the life-factor points of ISO 6336-3 (Y_NT: 2.5 at 1e3 cycles,
1 at 3e6 for case-hardened steel), the EN 1993-1-9 figures for detail 50 (Delta sigma_D =
37 MPa at 5e6, Delta sigma_L = 20 MPa at 1e8, as Figure 7.1 prints them) and the n/N of a
constant-amplitude history."""

import math

import numpy as np
import pytest
from rackdyn.rom.strength.damage import pulse_damage, safety_factor_for_life, window_pulses
from rackdyn.rom.strength.sn_curves import (
    SNCurve,
    bolt_shear_sn_curve,
    bolt_tension_sn_curve,
    gear_flank_sn_curve,
    gear_root_sn_curve,
    material_limits,
    root_size_factor,
)

MPA = 1e6


def test_material_limits_and_refusals():
    eh = material_limits("Eh", "MQ", 700.0)
    assert eh.contact == pytest.approx(1500 * MPA) and eh.bending == pytest.approx(425 * MPA)
    v = material_limits("V", "ME", 300.0)
    assert v.contact == pytest.approx((2.213 * 300 + 260) * MPA)
    with pytest.raises(ValueError, match="not tabulated"):
        material_limits("GG", "MQ", 200.0)
    with pytest.raises(ValueError, match="outside the range"):
        material_limits("Eh", "MQ", 500.0, field="[strength] pinion_material_class")


def test_size_factor():
    assert root_size_factor("Eh", 0.031831) == 0.8
    assert root_size_factor("V", 0.031831) == 0.85
    assert root_size_factor("Eh", 0.010) == pytest.approx(0.95)
    assert root_size_factor("V", 0.003) == 1.0


def _pulsating(sigma, n, samples=40):
    t = np.linspace(0.0, n, n * samples + 1)
    return sigma / 2 * (1 - np.cos(2 * np.pi * t))


def test_miner_damage_of_a_constant_amplitude_history_is_n_over_N():
    curve = gear_root_sn_curve(425 * MPA, "Eh", 0.031831, 0.85)
    ref = 425 * MPA * 2.0 * 0.8  # sigma_Flim Y_ST Y_X
    m1 = math.log(3e6 / 1e3) / math.log(2.5)  # between (1e3, 2.5) and (3e6, 1)
    m2 = math.log(1e10 / 3e6) / math.log(1 / 0.85)  # between (3e6, 1) and (1e10, 0.85)
    for factor, N in ((1.5, 1e3 * (2.5 / 1.5) ** m1), (0.9, 3e6 * (1 / 0.9) ** m2)):
        n = 37
        y = _pulsating(factor * ref, n)
        lab = np.zeros(y.size, dtype=np.int64)
        d = pulse_damage(y, lab, 1, curve)
        assert d.cycles.total == pytest.approx(n)
        assert d.total == pytest.approx(n / N, rel=1e-12)


def test_static_limit_and_cutoff():
    curve = gear_flank_sn_curve(1500 * MPA, "Eh", 0.85)
    assert curve.cycles_to_failure([1.7 * 1500 * MPA])[0] == 0.0  # above Z_NT = 1.6: static
    assert curve.cycles_to_failure([1500 * MPA])[0] == pytest.approx(5e7)
    assert curve.cycles_to_failure([0.0])[0] == math.inf
    flat = gear_flank_sn_curve(1500 * MPA, "Eh", 1.0)
    assert flat.cycles_to_failure([0.99 * 1500 * MPA])[0] == math.inf
    assert flat.stress_at(1e12) == pytest.approx(1500 * MPA)
    with pytest.raises(ValueError, match="0.85"):
        gear_flank_sn_curve(1500 * MPA, "Eh", 0.8)


def test_en1993_bolt_curves():
    t = bolt_tension_sn_curve(50 * MPA)
    assert t.stress[1] / MPA == pytest.approx(37, abs=0.5)  # Delta sigma_D at 5e6
    assert t.stress[2] / MPA == pytest.approx(20, abs=0.5)  # Delta sigma_L at 1e8
    assert t.cycles_to_failure([100 * MPA])[0] == pytest.approx(2e6 * (50 / 100) ** 3)
    assert t.cycles_to_failure([19 * MPA])[0] == math.inf
    s = bolt_shear_sn_curve(100 * MPA)
    assert s.stress[1] / MPA == pytest.approx(46, abs=0.5)  # Delta tau_L at 1e8
    assert s.cycles_to_failure([150 * MPA])[0] == pytest.approx(2e6 * (100 / 150) ** 5)


def test_sn_curve_refuses_bad_points():
    with pytest.raises(ValueError, match="N increasing"):
        SNCurve((1e6, 1e5), (1.0, 0.5))
    with pytest.raises(ValueError, match="allowed"):
        SNCurve((1e5, 1e6), (1.0, 0.5), above="x")


def test_window_pulses_and_life_safety_factor():
    seq, lab, ids = window_pulses([1.0, 2.0, 3.0, 4.0], [0, 0, 1, 1])
    assert list(seq) == [0, 1, 2, 0, 3, 4, 0] and list(lab) == [-1, 0, 0, -1, 1, 1, -1]
    assert list(ids) == [0, 1]
    curve = bolt_tension_sn_curve(50 * MPA)
    # 1e5 cycles of 50 MPa a year for 20 years: D = 2e6 / 2e6 at s = 1
    s = safety_factor_for_life([50 * MPA], [1e5], curve, 20.0)
    assert s == pytest.approx(1.0, rel=2e-6)  # measured 4.1e-7
    assert safety_factor_for_life([1.0], [1.0], curve, 1.0) == math.inf
