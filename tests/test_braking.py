"""Operation modes and stops (rackdyn.rom.vehicle.braking) and the stop limits
(rackdyn.rom.analysis.stop_limits): stopping distance and time against the numerical
integral of the deceleration's build-up, the brake force against an energy balance of the
stop, the steady descent's brake force by hand, the loaded flank of every mode, refusals."""

import math
import subprocess
import sys

import numpy as np
import pytest
from rackdyn.meshes.case import CaseError, default_case, with_overrides
from rackdyn.rom.analysis.stop_limits import check_stop, max_deceleration, stop_violation
from rackdyn.rom.contact.mesh_force import loaded_flank
from rackdyn.rom.vehicle import braking as br
from rackdyn.rom.vehicle.drive import drive_statics
from scipy.integrate import solve_ivp

CASE = default_case()
M = 20303.0 + 2 * 2543.0 + 4 * 896.0  # 28,973 kg
G = 9.81


def _integrate(v0, a, tb):
    """v' = -a(t) (the build-up alone), s' = v, until v = 0: (t_stop, s_stop)."""
    def rhs(t, y):
        return [-(a * min(t / tb, 1.0) if tb > 0 else a), y[0]]

    def stopped(t, y):
        return y[0]

    stopped.terminal = True
    sol = solve_ivp(rhs, (0.0, 100.0), [v0, 0.0], events=stopped, rtol=1e-12, atol=1e-12,
                    max_step=min(tb, 1.0) / 50 if tb > 0 else 0.01)
    return sol.t_events[0][0], sol.y_events[0][0][1]


@pytest.mark.parametrize("v0, a, tb", [(35 / 3.6, 1.5, 0.5), (25 / 3.6, 1.0, 1.5),
                                       (2.0, 2.0, 3.0), (30 / 3.6, 1.2, 0.0)])
def test_stopping_distance_and_time_against_the_integrated_build_up(v0, a, tb):
    """v0^2 / 2a plus the build-up term, against integrating the deceleration ramp (the
    third case stops during the build-up)."""
    t_ref, s_ref = _integrate(v0, a, tb)
    assert br.stopping_time(v0, a, tb) == pytest.approx(t_ref, rel=2.8e-10)  # measured 5.6e-11
    assert br.stopping_distance(v0, a, tb) == pytest.approx(s_ref, rel=4.5e-10)  # 9.1e-11
    if tb == 0.0:  # the textbook v0^2 / 2a, v0 / a
        assert br.stopping_distance(v0, a, tb) == v0**2 / (2 * a)


def test_schedule_in_run_time_follows_the_build_up_and_the_hold():
    sch = br.StopSchedule(35 / 3.6, 1.5, 0.5, start_time=2.0, hold_time=1.0, direction=-1)
    t = np.linspace(0.0, sch.end_time, 20001)
    v, s, a = sch.speed_at(t), sch.distance_at(t), sch.deceleration_at(t)
    # s is the integral of v, v of -a (trapezoids on the grid, up to standstill for v)
    ds = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    np.testing.assert_allclose(s - s[0], ds, rtol=0, atol=1.5e-7)  # measured 3.0e-8 m
    dv = np.concatenate([[0.0], np.cumsum(-0.5 * (a[1:] + a[:-1]) * np.diff(t))])
    moving = t < sch.start_time + sch.stop_time
    np.testing.assert_allclose((v - v[0])[moving], dv[moving], atol=4e-7)  # measured 8.3e-8
    assert sch.deceleration_at(2.25) == pytest.approx(0.75)
    assert sch.speed_at(sch.start_time + sch.stop_time + 0.5) == 0.0
    assert sch.distance_at(sch.end_time) == pytest.approx(sch.stop_distance)
    assert sch.end_time == pytest.approx(2.0 + (35 / 3.6) / 1.5 + 0.25 + 1.0)
    assert sch.acceleration_at(3.0) == pytest.approx(1.5)  # downhill: decelerating is +x


def test_steady_descent_brake_force_by_hand():
    """Brake force = m g sin(theta) - W: 28,973 kg on 100 permille, W = 2 N/kN of the normal
    weight; travelling uphill the drive pulls m g sin(theta) + W."""
    th = math.atan(0.1)
    w = 2e-3 * M * G * math.cos(th)
    down = drive_statics(CASE, 0.1, direction=-1)
    assert down.tractive_force == pytest.approx(M * G * math.sin(th) - w, rel=1e-13)
    assert down.tractive_force == pytest.approx(28281.4 - 565.6, abs=0.1)  # kN by hand
    up = drive_statics(CASE, 0.1)
    assert up.tractive_force == pytest.approx(M * G * math.sin(th) + w, rel=1e-13)
    assert br.mode_statics(CASE.replace("braking", mode="descent"), 0.1).tractive_force == \
        down.tractive_force


def test_brake_force_stop_balances_its_energy():
    """A stop set by its brake force, built up at once: the brake's work over the stopping
    distance is the kinetic energy of the translating and rotating masses plus the potential
    energy lost minus the running resistance's work (descent):
    F_B s = 1/2 m_eq v0^2 + (m g sin(theta) - W) s."""
    case = CASE.replace("braking", mode="descent", event="emergency_stop",
                        stop_set_by="brake_force", emergency_build_up_time=0.0)
    grade, v0 = 0.2, 35 / 3.6
    sch = br.stop_schedule(case, grade, v0)
    r = 0.350141  # pitch radius m z / 2
    m_eq = M + 2 * 439.0 / r**2 + 4 * 67.44 / 0.43**2  # two pinions, four wheelsets
    th = math.atan(grade)
    downhill = M * G * math.sin(th) - 2e-3 * M * G * math.cos(th)
    s = sch.stop_distance
    assert 120e3 * s == pytest.approx(0.5 * m_eq * v0**2 + downhill * s, rel=1e-12)
    assert br.equivalent_mass(case) == pytest.approx(m_eq, rel=1e-12)


def test_feed_forward_torque_is_linear_in_the_acceleration():
    """T = r F_t + J a_x / r per pinion: slope r (m + 4 J_w / R^2) / n_p + J / r (rack only,
    two pinions), by hand."""
    r = 0.350141
    t0, t1 = br.feed_forward_torque_line(CASE, 0.25, -1)
    assert t0 == pytest.approx(r * drive_statics(CASE, 0.25, direction=-1).tractive_force / 2)
    assert t1 == pytest.approx(r * (M + 4 * 67.44 / 0.43**2) / 2 + 439.0 / r, rel=1e-12)
    st = drive_statics(CASE, 0.25, direction=-1, acceleration=0.8)
    assert t0 + 0.8 * t1 == pytest.approx(r * st.pinion_tangential_force + 439.0 * 0.8 / r)


def test_loaded_flank_of_every_mode():
    """Climb, steady descent and a descent stop push the pinion uphill (working flank, the
    downhill side of each tooth space, as operators find on their racks); a climbing stop
    braked harder than g sin(theta) + W / m loads the reverse flank."""
    climb, descent = CASE, CASE.replace("braking", mode="descent")
    for grade in (0.05, 0.25):
        assert loaded_flank(br.mode_statics(climb, grade).pinion_tangential_force) == "working"
        for a in (0.0, 1.5):
            st = br.mode_statics(descent, grade, a)
            assert loaded_flank(st.pinion_tangential_force) == "working"
    gs = G * math.sin(math.atan(0.05))
    assert loaded_flank(br.mode_statics(climb, 0.05, 0.9 * gs).pinion_tangential_force) \
        == "working"
    assert loaded_flank(br.mode_statics(climb, 0.05, 1.5).pinion_tangential_force) == "reverse"


@pytest.mark.parametrize("key, value, needle", [
    ("braking.emergency_brake_force_kN", -5.0, "emergency_brake_force_kN = -5"),
    ("gear.backlash_mm", 60.0, "backlash_mm = 60 is not allowed: .* tooth space"),
    ("gear.backlash_mm", -1.0, "backlash_mm = -1"),
    ("vehicle.anti_climb_clearance_mm", 60.0, None),
    ("braking.service_deceleration_m_per_s2", 6.0, "service_deceleration_m_per_s2 = 6"),
])
def test_bad_keys_are_refused_naming_the_field(key, value, needle):
    overrides = {key: value}
    if key.startswith("vehicle.anti"):
        overrides["vehicle.anti_climb_device"] = "stop"
        needle = "anti_climb_clearance_mm = 60 is not"
    with pytest.raises(CaseError, match=needle):
        with_overrides(CASE, overrides)


def test_brake_force_that_cannot_stop_or_hold_is_refused():
    weak = CASE.replace("braking", mode="descent", event="service_stop",
                        stop_set_by="brake_force", service_brake_force=20e3)
    with pytest.raises(CaseError, match="service_brake_force_kN = 20 .* cannot stop"):
        br.full_deceleration(weak, 0.1)
    climb = CASE.replace("braking", event="service_stop", stop_set_by="brake_force",
                         service_brake_force=20e3)
    with pytest.raises(CaseError, match="cannot hold the vehicle at standstill"):
        br.full_deceleration(climb, 0.1)


def test_deceleration_beyond_adhesion_is_refused_with_the_limit():
    """A mixed drive brakes 40 % on its leading wheelsets: at 250 permille an emergency stop
    of 1.5 m/s^2 needs more than mu = 0.3 of their load. The limit is where the statics'
    adhesion use reaches 1."""
    case = CASE.replace("vehicle", traction_mode="mixed", adhesion_share=0.4,
                        pinion_mounting="axle", driven_wheelsets_per_bogie=1).replace(
        "braking", mode="descent", event="emergency_stop")
    with pytest.raises(CaseError, match=r"emergency_deceleration_m_per_s2 = 1.5 .* adhesion"):
        check_stop(case, 0.25)
    a_max = max_deceleration(case, 0.25)
    assert 0.0 < a_max < 1.5
    use = br.mode_statics(case, 0.25, a_max).adhesion_utilisation
    assert use == pytest.approx(1.0, abs=1e-9)
    check_stop(case.replace("braking", emergency_deceleration=0.99 * a_max), 0.25)


def test_deceleration_beyond_the_racks_climb_out_limit_is_refused():
    """With a flank friction of 0.8 an axle pinion's lift |F_t| tan(alpha + rho) reaches
    its wheelset's load below 5 m/s^2; an anti-climb device lifts the limit until the
    unloaded wheelset's spin needs more adhesion than it has."""
    case = CASE.replace("vehicle", pinion_mounting="axle").replace(
        "gear", flank_friction_coefficient=0.8).replace(
        "braking", mode="descent", event="emergency_stop", emergency_deceleration=4.0)
    why = stop_violation(case, 0.25, 4.0)
    assert why.startswith("the rack: the pinions on wheelset_")
    with pytest.raises(CaseError, match="climb-out margin exhausted"):
        check_stop(case, 0.25)
    a_rack = max_deceleration(case, 0.25)
    held = case.replace("vehicle", anti_climb_device="stop")
    check_stop(held, 0.25)
    a_held = max_deceleration(held, 0.25)
    assert a_rack < 4.0 < a_held
    assert stop_violation(held, 0.25, a_held + 1e-3).startswith("adhesion: wheelset")
    assert max_deceleration(CASE.replace("braking", mode="descent"), 0.25) == 5.0


def test_command_line_refuses_a_negative_brake_force_with_status_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[braking]\nemergency_brake_force_kN = -10.0\n")
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "geometry",
                           "--case", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "emergency_brake_force_kN = -10" in proc.stderr
    assert "Traceback" not in proc.stderr
