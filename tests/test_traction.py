"""Tests of rom.vehicle.traction: grade force, running resistance, feed-forward and PI gains."""

import math

import pytest
from rackdyn.meshes.case import CaseError, default_case, parse_case
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.vehicle import traction
from rackdyn.rom.vehicle.bodies import build_vehicle

CASE = default_case()
MASS = 28973.0


@pytest.mark.parametrize("permille, kilonewton", [(50, 14.2), (250, 68.9)])
def test_grade_force_of_the_default_vehicle(permille, kilonewton):
    # docs/theory/indices.md: 14.2 kN at 50 permille, 68.9 kN at 250 permille
    assert traction.grade_force(MASS, permille / 1000) / 1e3 == pytest.approx(kilonewton, abs=0.05)


def test_running_resistance_of_the_default_vehicle_by_hand():
    """The default 2 N/kN on the level: 28.973 t weigh 284.225 kN (9.81 m/s^2), so W = 568.450 N;
    on a grade only the weight normal to the track counts: W(i) = W(0) / sqrt(1 + i^2)
    (cos(arctan i), e.g. 0.99504 at 100 permille)."""
    assert CASE.vehicle.running_resistance == 2.0  # N/kN, the default (typical)
    level = traction.running_resistance(CASE, MASS, 0.0)
    assert level == pytest.approx(568.450, abs=5e-4)  # hand: 284.22513 kN x 2 N/kN = 568.45026
    for grade in (0.05, 0.1, 0.25):
        assert traction.running_resistance(CASE, MASS, grade) == pytest.approx(
            level / math.sqrt(1 + grade**2), rel=1e-14)
    doubled = CASE.replace("vehicle", running_resistance=4.0)
    assert traction.running_resistance(doubled, MASS, 0.1) == pytest.approx(
        2 * traction.running_resistance(CASE, MASS, 0.1), rel=1e-14)


def test_feed_forward_carries_grade_force_and_resistance():
    veh = build_vehicle(CASE)
    grade = 0.25
    ctl = traction.traction_controller(CASE, veh, grade)
    r = veh.pinions[0].pitch_radius
    total = traction.grade_force(MASS, grade) + traction.running_resistance(CASE, MASS, grade)
    assert ctl.tangential_force * len(veh.pinions) == pytest.approx(total)
    assert ctl.feed_forward_torque == pytest.approx(ctl.tangential_force * r)


def test_gains_give_the_closed_loop_target():
    veh = build_vehicle(CASE)
    ctl = traction.traction_controller(CASE, veh, 0.1)
    r, n_p = veh.pinions[0].pitch_radius, len(veh.pinions)
    m_eq = MASS + sum(p.inertia for p in veh.pinions) / r**2
    omega = math.sqrt(n_p * ctl.stiffness / r**2 / m_eq)
    zeta = n_p * ctl.damping / r**2 / (2 * m_eq * omega)
    assert omega / (2 * math.pi) == pytest.approx(CASE.vehicle.traction_controller_bandwidth)
    assert zeta == pytest.approx(CASE.vehicle.traction_controller_damping_ratio)


def test_controller_gains_follow_the_case():
    veh = build_vehicle(CASE)
    assert CASE.vehicle.traction_controller_bandwidth == 0.5  # the default (typical)
    assert CASE.vehicle.traction_controller_damping_ratio == 1.0
    base = traction.traction_controller(CASE, veh, 0.1)
    fast = CASE.replace("vehicle", traction_controller_bandwidth=1.0,
                        traction_controller_damping_ratio=0.7)
    ctl = traction.traction_controller(fast, veh, 0.1)
    # k_c ~ omega_c^2, c_c ~ zeta_c omega_c; the feed-forward does not depend on the loop
    assert ctl.stiffness == pytest.approx(4.0 * base.stiffness)
    assert ctl.damping == pytest.approx(2.0 * 0.7 * base.damping)
    assert ctl.feed_forward_torque == base.feed_forward_torque


def test_bad_controller_bandwidth_is_refused_naming_the_key():
    with pytest.raises(CaseError, match=r"\[vehicle\] traction_controller_bandwidth_Hz = 0"):
        parse_case({"vehicle": {"traction_controller_bandwidth_Hz": 0}})


def test_normal_weight_is_m_g_cos_theta():
    # 100 permille: cos(arctan 0.1) = 1 / sqrt(1.01)
    assert traction.normal_weight(MASS, 0.1) == pytest.approx(MASS * GRAVITY / math.sqrt(1.01))
    assert traction.normal_weight(MASS, 0.0) == pytest.approx(MASS * GRAVITY)
