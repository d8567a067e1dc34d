"""A route's curve sections run on their curve (rackdyn.rom.route.dynamic_curving).

By hand: the section's curvature 1/R and cant angle u / b_c (flipped in the vehicle's frame
when it runs downhill); the curving figures of a constructed history whose values are known;
and the route's curve section against the steady curving of the same curve (the statics of
rackdyn.rom.dynamics.equilibrium, the state the run starts from and oscillates about).
"""

import math

import numpy as np
import pytest
import xarray as xr
from rackdyn.meshes.case import default_case
from rackdyn.meshes.route import parse_route
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.curve import TrackCurve
from rackdyn.rom.dynamics.equilibrium import static_equilibrium
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.route.dynamic_curving import curving_figures, section_curve
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

B_C = 1.06  # contact distance of metre gauge [m]


def route(radius=100.0, direction="left", cant_mm=60.0, length=5.0):
    return parse_route({
        "line": {"name": "curve", "design_adhesion_coefficient": 0.2},
        "schedule": {"speed_kmh": 18.0},
        "section": [{"name": "curve", "length_m": length, "grade_permille": 100.0,
                     "curve_radius_m": radius, "curve_direction": direction,
                     "cant_mm": cant_mm, "traction": "rack"}]})


def test_section_curve_by_hand():
    """kappa = +-1/R (left +), phi = u / b_c with the curvature's sign; descending, the
    vehicle's frame turns both; a straight section is straight track."""
    sec = route(100.0, "left", 60.0).sections[0]
    c = section_curve(sec, B_C)
    assert (c.curvature, c.cant) == (pytest.approx(0.01, rel=1e-15),
                                     pytest.approx(0.06 / 1.06, rel=1e-15))
    r = section_curve(route(250.0, "right", 30.0).sections[0], B_C)
    assert (r.curvature, r.cant) == (pytest.approx(-1 / 250, rel=1e-15),
                                     pytest.approx(-0.03 / 1.06, rel=1e-15))
    d = section_curve(sec, B_C, direction=-1)
    assert (d.curvature, d.cant) == (pytest.approx(-0.01, rel=1e-15),
                                     pytest.approx(-0.06 / 1.06, rel=1e-15))
    straight = parse_route({"line": {"name": "s", "design_adhesion_coefficient": 0.2},
                            "schedule": {"speed_kmh": 18.0},
                            "section": [{"name": "s", "length_m": 5.0, "grade_permille": 0.0,
                                         "traction": "rack"}]}).sections[0]
    assert section_curve(straight, B_C).straight
    with pytest.raises(ValueError, match="direction=0"):
        section_curve(sec, B_C, direction=0)


def _history(yaw, flange, lateral, vertical):
    """A two-sample history with the given (4,) yaws and (4, 2) wheel values."""
    t = np.arange(2)
    def wheel(v):
        return (("time", "wheelset", "side"), np.repeat(np.asarray(v, float)[None], 2, 0))
    return xr.Dataset(
        {"wheelset_yaw": (("time", "wheelset"), np.repeat(np.asarray(yaw, float)[None], 2, 0)),
         "flange_force": wheel(flange), "wheel_lateral_force": wheel(lateral),
         "wheel_vertical_force": wheel(vertical)},
        coords={"time": t, "wheelset": [1, 2, 3, 4], "side": ["left", "right"]})


def test_curving_figures_of_a_constructed_history():
    """A left curve climbing: wheelset 1 leads, its outer wheel is the right one. Flange forces
    on the rails -20 kN (right, leading) and +8 kN (left, trailing: the inner rail pushes the
    flange outwards); yaw -0.02 rad (front to the right: outwards); the leading wheels'
    lateral forces on the rails +3 kN (left) and -15 kN (right) over 50 kN: Y/Q 0.3 outwards,
    sum Y 12 kN outwards. Descending on the same curve (in the vehicle's frame) wheelset 4
    leads: its figures are read instead."""
    fl = np.zeros((4, 2))
    fl[0, 1], fl[1, 0] = -20e3, 8e3
    lat = np.zeros((4, 2))
    lat[0] = (3e3, -15e3)
    lat[2] = (0.0, 40e3)  # the largest |sum Y|
    fig = curving_figures(_history([-0.02, 0.004, 0, 0], fl, lat, np.full((4, 2), 50e3)),
                          TrackCurve(0.01, 0.0))
    assert fig["leading_angle_of_attack_dynamic_mrad"] == pytest.approx(20.0, rel=1e-12)
    assert fig["leading_flange_force_dynamic_N"] == pytest.approx(20e3, rel=1e-12)
    assert fig["trailing_flange_force_dynamic_N"] == pytest.approx(8e3, rel=1e-12)
    assert fig["leading_outer_derailment_ratio_dynamic"] == pytest.approx(0.3, rel=1e-12)
    assert fig["leading_track_shift_force_dynamic_N"] == pytest.approx(12e3, rel=1e-12)
    assert fig["flange_force_max_dynamic_N"] == pytest.approx(20e3, rel=1e-12)
    assert fig["track_shift_force_max_dynamic_N"] == pytest.approx(40e3, rel=1e-12)
    # descending: wheelset 4 leads with its front at -x (yaw +0.01: front to the right)
    fl4 = np.zeros((4, 2))
    fl4[3, 1] = -5e3
    down = curving_figures(_history([0, 0, 0, 0.01], fl4, np.zeros((4, 2)),
                                    np.full((4, 2), 50e3)), TrackCurve(0.01, 0.0), -1)
    assert down["leading_angle_of_attack_dynamic_mrad"] == pytest.approx(10.0, rel=1e-12)
    assert down["leading_flange_force_dynamic_N"] == pytest.approx(5e3, rel=1e-12)
    straight = curving_figures(_history(np.zeros(4), fl, lat, np.full((4, 2), 50e3)),
                               TrackCurve(0.0, 0.0))
    assert math.isnan(straight["leading_angle_of_attack_dynamic_mrad"])
    assert straight["flange_force_max_dynamic_N"] == pytest.approx(20e3, rel=1e-12)


def test_route_curve_section_runs_on_its_curve():
    """A 100 m left curve with 60 mm of cant at 18 km/h (v^2 / R = 0.25 m/s^2 against
    g u / b_c = 0.56 m/s^2: a cant excess), 1 s on the lumped track: the summary's
    dynamic angle of attack and leading flange force are the steady curving of that curve
    (the run's start, oscillating about it over the irregular track), beside Heumann's
    quasi-static figures; a straight run would have neither flange contact nor an angle of
    attack of 20 mrad."""
    from rackdyn.app.route import run_route

    case = default_case().replace("track", model="lumped").replace("operation",
                                                                   lumped_time_step=1e-4)
    res = run_route(route(), case, progress=False)
    row = res.summary.iloc[0]
    assert row["simulated"]
    sys = build_system(case, 0.1, 5.0, 1e9, curve=TrackCurve(0.01, 0.06 / 1.06))
    eq = static_equilibrium(sys, tabulate_stiffness(StiffnessTable.constant(1e9)),
                            sys.smooth_offset())
    out = dict(zip(sys.output_names, sys.output_matrix.T @ eq.state + sys.output_offset,
                   strict=True))
    aoa = -1e3 * out["wheelset_yaw_1_rad"]
    y1 = -out["flange_force_1_right_N"]
    assert aoa > 10.0 and y1 > 5e3
    # the means over the irregular track's response: measured -3.1 %, -0.7 %
    assert row["leading_angle_of_attack_dynamic_mrad"] == pytest.approx(aoa, rel=0.1)
    assert row["leading_flange_force_dynamic_N"] == pytest.approx(y1, rel=0.03)
    for key in ("leading_angle_of_attack_mrad", "leading_flange_force_N",
                "track_shift_force_max_dynamic_N", "leading_outer_derailment_ratio_dynamic"):
        assert np.isfinite(row[key]), key
