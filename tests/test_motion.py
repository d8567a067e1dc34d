"""The speed ramp of the reference motion (rackdyn.rom.vehicle.motion): its closed forms
against s = v_s t + a t^2 / 2 and v = v_s + a t typed here, the mesh force during an on-rack
ramp against the longitudinal balance by hand, a ramp without a change against the steady
run bit for bit, the explicit step checked at the ramp's lowest speed, the schedule's rate
limited by the traction and brake limits (rackdyn.rom.route.schedule.ramp_rate), refusals."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.vehicle.motion import (
    KIND_RAMP,
    SpeedRamp,
    end_time,
    lowest_speed,
    motion_parameters,
    ramp_time_for_distance,
    reference_at,
)

CASE = default_case()
LUMPED = CASE.replace("track", model="lumped")
G = 9.81


@pytest.mark.parametrize("mode, v_s, v_1, a, t_e", [
    ("climb", 10 / 3.6, 18 / 3.6, 0.5, 0.5),   # speeding up uphill
    ("climb", 18 / 3.6, 10 / 3.6, 0.7, 0.0),   # slowing uphill
    ("descent", 10 / 3.6, 25 / 3.6, 0.4, 1.0),  # speeding up downhill (x points uphill)
    ("descent", 25 / 3.6, 0.5, 0.7, 0.2),      # slowing downhill to a crawl
])
def test_ramp_reference_follows_the_closed_forms(mode, v_s, v_1, a, t_e):
    """s, v and a_x of the ramp at run times before, during and after it: v_s t before t_e;
    v_s t_e + v_s tau + a tau^2 / 2, v_s + a tau, a during (tau = t - t_e); then v_1 with the
    ramp's distance (v_s + v_1) t_r / 2 carried; along the model's x (d = -1 downhill); the
    drives' feed-forward and PI on throughout."""
    case = CASE.replace("braking", mode=mode)
    d = 1.0 if mode == "climb" else -1.0
    p = motion_parameters(case, 0.2, v_1, SpeedRamp(v_s, a, t_e))
    assert p[0] == KIND_RAMP
    acc = a if v_1 > v_s else -a
    t_r = (v_1 - v_s) / acc
    for t in np.concatenate([np.linspace(-1.0, t_e, 4), t_e + np.linspace(0, 2 * t_r, 17)]):
        s, v, ax, g_ff, g_pi = reference_at(t, p)
        tau = t - t_e
        if tau < 0.0:
            want = (v_s * t, v_s, 0.0)
        elif tau < t_r:
            want = (v_s * t_e + v_s * tau + acc * tau**2 / 2, v_s + acc * tau, acc)
        else:
            want = (v_s * t_e + (v_s + v_1) / 2 * t_r + v_1 * (tau - t_r), v_1, 0.0)
        assert s == pytest.approx(d * want[0], rel=1e-12, abs=1e-12)
        assert v == pytest.approx(d * want[1], rel=1e-12, abs=1e-12)
        assert ax == pytest.approx(d * want[2], rel=1e-12, abs=1e-12)
        assert (g_ff, g_pi) == (1.0, 1.0)
    assert end_time(p, 7.0, 2.0) == 7.0
    assert lowest_speed(p) == pytest.approx(min(v_s, v_1), rel=1e-15)


@pytest.mark.parametrize("v_s, v_1, a, length", [
    (10 / 3.6, 18 / 3.6, 0.5, 5.0),    # within the ramp
    (10 / 3.6, 18 / 3.6, 0.5, 40.0),   # beyond it
    (18 / 3.6, 10 / 3.6, 0.7, 3.0),    # slowing, within
    (18 / 3.6, 10 / 3.6, 0.7, 30.0),   # slowing, beyond
    (0.0, 5.0, 0.5, 2.0),              # from rest
])
def test_time_to_cover_a_distance_solves_the_closed_form(v_s, v_1, a, length):
    """The run's duration over its length: the root of v_s t + a t^2 / 2 = L (numpy's
    polynomial roots here) within the ramp, t_r + (L - s_r) / v_1 beyond it."""
    acc = a if v_1 > v_s else -a
    t_r = (v_1 - v_s) / acc
    s_r = (v_s + v_1) / 2 * t_r
    if length < s_r:
        roots = np.roots([acc / 2, v_s, -length]).real
        want = min(r for r in roots if r > 0)
    else:
        want = t_r + (length - s_r) / v_1
    assert ramp_time_for_distance(length, v_s, v_1, a) == pytest.approx(want, rel=1e-12)


def _hand_mesh_force(case, grade, a_x):
    """Sum of the pinions' normal mesh forces by hand: the pinions push the vehicle with its
    wheelsets' spin along, F_t = (m + 4 J_w / R^2) a + m g sin(theta) + W (the motors
    accelerate their own reflected inertia n_p J / r^2: m_eq less that), over cos(alpha)."""
    from rackdyn.rom.vehicle.braking import equivalent_mass
    from rackdyn.rom.vehicle.traction import running_resistance

    v = case.vehicle
    m = v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass
    geo = pinion_rack_geometry(case)
    n_p = 2 * v.pinions_per_bogie
    m_rim = equivalent_mass(case) - n_p * v.pinion_inertia / geo.pitch_radius**2
    assert m_rim == pytest.approx(m + 4 * v.wheelset_pitch_inertia / v.wheel_radius**2)
    w = running_resistance(case, m, grade)
    f_t = m_rim * a_x + m * G * math.sin(math.atan(grade)) + w
    return f_t / math.cos(geo.pressure_angle)


@pytest.fixture(scope="module")
def ramp_runs():
    """An on-rack climb at 200 permille, lumped track, smooth track (no irregularity): a ramp
    from 10 to 18 km/h at 0.5 m/s^2 from t = 0.5 s, and the steady run at 18 km/h."""
    from rackdyn.rom.dynamics.simulate import simulate_batch
    from rackdyn.rom.stiffness.model import stiffness_model

    model = stiffness_model(LUMPED, "analytical")
    kw = {"duration": 6.0, "seed": 1, "progress": False, "irregularity": False,
          "settling_time": 1.0}
    ramp = simulate_batch(LUMPED, model, 0.2, 18 / 3.6, speed_ramp=SpeedRamp(10 / 3.6, 0.5, 0.5),
                          **kw)[0]
    steady = simulate_batch(LUMPED, model, 0.2, 18 / 3.6, **kw)[0]
    return ramp, steady


def test_mesh_force_during_an_on_rack_ramp_is_the_hand_balance(ramp_runs):
    """During the ramp (from 0.5 s after its start to 0.2 s before its end) the pinions' summed
    mean mesh force is (m + 4 J_w / R^2) a + m g sin(theta) + W over cos(alpha) (measured
    1.8e-4 relative), and its rise over the steady run's mean is the inertia term alone
    (measured 8.4e-4 of 15.7 kN); after the ramp the steady run's mean (measured 1.3e-3);
    the reference follows the ramp and the car body follows the reference (its speed
    deviation at most 0.019 m/s, measured)."""
    ramp, steady = ramp_runs
    t = ramp.histories.time.values
    t_r = (18 - 10) / 3.6 / 0.5
    during = (t >= 1.0) & (t < 0.5 + t_r - 0.2)
    after = t >= 0.5 + t_r + 0.5
    f = ramp.histories["mesh_force"].values.sum(axis=1)
    f_steady = steady.histories["mesh_force"].values.sum(axis=1)
    hand = _hand_mesh_force(LUMPED, 0.2, 0.5)
    assert f[during].mean() == pytest.approx(hand, rel=9e-4)  # measured 1.8e-4
    rise = f[during].mean() - f_steady.mean()
    assert rise == pytest.approx(hand - _hand_mesh_force(LUMPED, 0.2, 0.0), rel=4e-3)
    assert f[after].mean() == pytest.approx(f_steady.mean(), rel=6e-3)  # measured 1.3e-3
    v = ramp.histories["reference_speed"].values
    assert v[during] == pytest.approx(10 / 3.6 + 0.5 * (t[during] - 0.5), rel=1e-12)
    assert np.abs(ramp.histories["speed_deviation"].values).max() < 0.05  # measured 0.019


def test_ramp_without_a_change_is_the_steady_run_bit_for_bit():
    """A ramp whose start speed is the set speed (rate 0) runs the variable-speed machinery
    (creepage factors, d'Alembert's column, the regularised speed) at a_x = 0: the histories
    equal the steady run's to the bit."""
    from rackdyn.rom.dynamics.simulate import simulate_batch
    from rackdyn.rom.stiffness.model import stiffness_model

    model = stiffness_model(LUMPED, "analytical")
    kw = {"duration": 0.5, "seed": 3, "progress": False, "settling_time": 0.2}
    kw["time_step"] = LUMPED.track_time_step(variable_speed=True)  # a ramp's, for both
    ramp = simulate_batch(LUMPED, model, 0.1, 15 / 3.6, speed_ramp=SpeedRamp(15 / 3.6, 0.0),
                          **kw)[0]
    steady = simulate_batch(LUMPED, model, 0.1, 15 / 3.6, **kw)[0]
    assert motion_parameters(LUMPED, 0.1, 15 / 3.6, SpeedRamp(15 / 3.6, 0.0))[0] == KIND_RAMP
    for var in ("mesh_force", "wheel_vertical_force", "wheel_lateral_force",
                "car_body_acceleration"):
        assert np.array_equal(ramp.histories[var].values, steady.histories[var].values), var


def test_step_is_checked_at_the_ramps_lowest_speed():
    """The explicit step of a ramp holds over all its speeds: the lumped track's 1.6e-4 s is
    stable at 18 km/h (limit 2.09e-4 s, measured) but not at 1 m/s (1.40e-4 s), so with that
    step for ramps too a ramp that slows from 18 km/h to 1 m/s is refused (its statics stand
    at 18 km/h: the check at the lowest speed finds it), as is one that speeds up from 1 m/s
    (statics there). At the defaults a ramp takes ``lumped_variable_speed_time_step_s``
    (1.2e-4 s) and both run."""
    from rackdyn.rom.dynamics.simulate import prepare
    from rackdyn.rom.stiffness.model import stiffness_model

    model = stiffness_model(LUMPED, "analytical")
    op = LUMPED.operation
    same = LUMPED.replace("operation", lumped_variable_speed_time_step=op.lumped_time_step)
    ok = prepare(same, model, [0.2], [18 / 3.6], duration=1.0,
                 speed_ramp=SpeedRamp(10 / 3.6, 0.5))
    assert ok.time_step == op.lumped_time_step < ok.limits[0].time_step
    for v_s, v_1 in ((18 / 3.6, 1.0), (1.0, 18 / 3.6)):
        with pytest.raises(ValueError, match=r"lumped_time_step_s=0.00016 s is not allowed"):
            prepare(same, model, [0.2], [v_1], duration=1.0, speed_ramp=SpeedRamp(v_s, 0.5))
        run = prepare(LUMPED, model, [0.2], [v_1], duration=1.0, speed_ramp=SpeedRamp(v_s, 0.5))
        assert run.time_step == op.lumped_variable_speed_time_step < run.limits[0].time_step


def _section(**schedule):
    from rackdyn.meshes.route import parse_route

    row = {"name": "s", "length_m": 100.0, "grade_permille": schedule.pop("grade", 200.0),
           "traction": "rack", **schedule}
    route = parse_route({"line": {"name": "r", "design_adhesion_coefficient": 0.2},
                         "schedule": {"speed_kmh": 18.0}, "section": [row]})
    return route.sections[0]


def test_ramp_rate_is_the_schedules_unless_a_limit_binds():
    """Speeding up uphill at the schedule's acceleration, or at (F_T - m g sin - W) / m_eq
    where the traction limit binds; slowing downhill at the deceleration, or at
    (F_B + m g sin(theta) + W) / m_eq (sin < 0) where the brake limit binds (typed here with
    the default vehicle's 28,973 kg and m_eq)."""
    from rackdyn.meshes.route import RouteError
    from rackdyn.rom.route.schedule import ramp_rate
    from rackdyn.rom.vehicle.braking import equivalent_mass
    from rackdyn.rom.vehicle.traction import running_resistance

    m, m_eq = 28973.0, equivalent_mass(CASE)
    free = _section(acceleration_m_per_s2=0.4)
    assert ramp_rate(CASE, free, 10 / 3.6) == 0.4
    assert ramp_rate(CASE, free, 18 / 3.6) == 0.0
    th = math.atan(0.2)
    hold = m * G * math.sin(th) + running_resistance(CASE, m, 0.2)
    tight = _section(acceleration_m_per_s2=0.4, traction_limit_kN=hold / 1e3 + 3.0)
    assert ramp_rate(CASE, tight, 10 / 3.6) == pytest.approx(3e3 / m_eq, rel=1e-12)
    down = _section(grade=-250.0, deceleration_m_per_s2=0.7, brake_limit_kN=80.0)
    th = math.atan(-0.25)
    room = 80e3 + m * G * math.sin(th) + running_resistance(CASE, m, -0.25)
    assert ramp_rate(CASE, down, 25 / 3.6) == pytest.approx(room / m_eq, rel=1e-12)
    assert room / m_eq < 0.7
    with pytest.raises(RouteError, match=r"\[.*\] traction_limit_kN = .* leaves no force"):
        ramp_rate(CASE, _section(traction_limit_kN=hold / 1e3), 10 / 3.6)


@pytest.mark.parametrize("kwargs, needle", [
    ({"start_speed": -1.0, "rate": 0.5}, "start_speed=-1.0"),
    ({"start_speed": 1.0, "rate": math.nan}, "rate=nan"),
])
def test_bad_ramps_are_refused_naming_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=re_escape(needle)):
        SpeedRamp(**kwargs)


def re_escape(text):
    import re

    return re.escape(text)


def test_ramp_with_a_braking_event_or_no_rate_is_refused():
    with pytest.raises(ValueError, match="speed ramp is not allowed with"):
        motion_parameters(CASE.replace("braking", event="coast"), 0.1, 5.0, SpeedRamp(3.0, 0.5))
    with pytest.raises(ValueError, match="rate=0.0"):
        motion_parameters(CASE, 0.1, 5.0, SpeedRamp(3.0, 0.0))
