"""``rackdyn route``: refusals naming the section (exit 2, nothing written), the steady section
against ``rackdyn simulate``, and the outputs along distance."""

import math
import textwrap

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from rackdyn.rom.constants import GRAVITY

from rackdyn.app.cli import main

HEAD = """
[line]
name = "test line"
design_adhesion_coefficient = 0.2
[schedule]
speed_kmh = 18.0
"""


def _route(tmp_path, sections: str, name="route.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(HEAD) + textwrap.dedent(sections))
    return path


@pytest.mark.parametrize("sections, needles", [
    # overlapping sections
    ("""
     [[section]]
     name = "first"
     start_m = 0.0
     length_m = 50.0
     grade_permille = 100.0
     traction = "rack"
     [[section]]
     name = "second"
     start_m = 40.0
     length_m = 50.0
     grade_permille = 100.0
     traction = "rack"
     """, ["section 2 ('second')", "overlaps", "start_m = 50"]),
    # a curve tighter than the bogie passes on rack (75.6 m for the default bogie)
    ("""
     [[section]]
     name = "tight curve"
     length_m = 100.0
     grade_permille = 100.0
     curve_radius_m = 70.0
     curve_direction = "left"
     traction = "rack"
     """, ["section 1 ('tight curve')", "curve_radius_m = 70", "curve_radius_m >= 75.6"]),
    # a grade step without a vertical curve
    ("""
     [[section]]
     name = "lower"
     length_m = 50.0
     grade_permille = 100.0
     traction = "rack"
     [[section]]
     name = "steeper"
     length_m = 50.0
     grade_permille = 200.0
     traction = "rack"
     """, ["section 2 ('steeper')", "without a vertical curve", "vertical_curve_radius_m"]),
    # a rack entry onto a grade the adhesion cannot hold (170 permille at mu = 0.2)
    ("""
     [[section]]
     name = "approach"
     length_m = 100.0
     grade_permille = 180.0
     traction = "adhesion"
     [[section]]
     name = "rack entry"
     length_m = 100.0
     grade_permille = 180.0
     traction = "rack"
     """, ["section 2 ('rack entry')", "rack entry", "adhesion cannot hold"]),
])
def test_bad_route_is_refused_naming_the_section(tmp_path, capsys, sections, needles):
    path = _route(tmp_path, sections)
    out = tmp_path / "out"
    assert main(["route", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists()  # nothing half-written


STEADY = """
[[section]]
name = "steady"
length_m = 4.8
grade_permille = 100.0
traction = "rack"
speed_kmh = 19.2
[[section]]
name = "second stretch"
length_m = 4.8
grade_permille = 100.0
traction = "rack"
speed_kmh = 19.2
"""
# Two rack segments (2 x 24 pitches of 100 mm) each at 19.2 km/h: 0.9 s, a whole number of
# recording intervals (1.8e-4 s), so that the second section's samples fall on those of one
# run of 1.8 s.


@pytest.fixture(scope="module")
def steady_run(tmp_path_factory):
    """Two straight rack sections of 4.8 m at 19.2 km/h (0.9 s each) by ``rackdyn route``,
    and by ``rackdyn simulate`` the first alone (0.9 s) and both as one run (1.8 s), seed 7."""
    tmp = tmp_path_factory.mktemp("steady")
    path = _route(tmp, STEADY)
    assert main(["route", str(path), "--out", str(tmp / "route"), "--seed", "7",
                 "--full-histories"]) == 0
    for name, duration in (("sim", "0.9"), ("sim2", "1.8")):
        assert main(["simulate", "--grade", "100", "--speed", "19.2", "--duration", duration,
                     "--seed", "7", "--out", str(tmp / name)]) == 0
    return tmp


def _sim_summary(tmp, name="sim"):
    """summary.csv below its header of metadata (a metadata value may span lines)."""
    import io

    text = (tmp / name / "summary.csv").read_text()
    table = text[text.index("\nquantity,") + 1:]
    return pd.read_csv(io.StringIO(table), index_col="quantity")


def test_steady_section_reproduces_simulate(steady_run):
    """The route's first section is the run ``rackdyn simulate`` makes at the same grade,
    speed, duration and seed: its mesh force RMS and mean within 0.5 % (measured: equal)."""
    route = pd.read_csv(steady_run / "route" / "route_summary.csv")
    sim = _sim_summary(steady_run)
    mesh = sim.loc[[n for n in sim.index if n.startswith("mesh_force_")]]
    row = route.iloc[0]
    assert row["mesh_force_rms_N"] == pytest.approx(mesh["rms_about_mean"].max(), rel=5e-3)
    assert row["mesh_force_mean_N"] == pytest.approx(mesh["mean"].max(), rel=5e-3)
    # measured: identical to the last digit (the same run)
    assert row["mesh_force_rms_N"] == pytest.approx(mesh["rms_about_mean"].max(), rel=1e-12)
    assert not row["continued"] and route.iloc[1]["continued"]


def test_second_section_continues_the_first_as_one_run(steady_run):
    """Continuity: the second section starts from the first one's final state (vehicle and
    flexible track window) on the next stretch of the same track, so the two sections are one
    run of 1.8 s (``rackdyn simulate --duration 1.8``) up to the restart of the two-step
    integrator (its previous acceleration is not carried): over the second section's last
    half the mesh force equals the single run's to 19 N of an RMS of 1.5 kN (measured: 0.05 N
    but for one blip where the flexible window moves on one step apart, the run's 4.8 m
    being 1.7 um short of two segments), at its start it differs by at most 128 N (measured;
    decaying within 0.1 s -- a re-settling from the statics would start from the static
    force, off by the whole dynamic part), and the RMS agrees within measured 7e-5."""
    from rackdyn.rom.dynamics.simulate import read_histories

    one = read_histories(steady_run / "sim2" / "histories.parquet")
    sec2 = read_histories(steady_run / "route" / "sections" / "02" / "histories.parquet")
    t1 = one["time"].values
    i0 = int(np.searchsorted(t1, 0.9 - 1e-9))
    for pin in (1, 2):
        f1 = one["mesh_force"].sel(pinion=pin).values[i0:]
        f2 = sec2["mesh_force"].sel(pinion=pin).values
        n = min(f1.size, f2.size)
        d = np.abs(f1[:n] - f2[:n])
        assert d[0] < 1.0  # the first sample: the same state (single precision files)
        assert d.max() < 5 * 130.0
        assert d[n // 2:].max() < 5 * 19.0
        assert np.std(f2) == pytest.approx(np.std(f1[:n]), rel=5 * 7e-5)


def test_section_safety_figures_are_the_standards_on_the_same_run(steady_run):
    """The route's EN 14363 and GB 5599 figures are those of rackdyn.rom.analysis.en14363 and
    gb5599 applied to ``rackdyn simulate``'s histories of the same run (stored in single
    precision: measured 5.4e-8 relative at most)."""
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.analysis.en14363 import (
        derailment_ratio_assessment,
        track_shift_force_assessment,
    )
    from rackdyn.rom.analysis.gb5599 import (
        static_wheel_loads,
        wheel_load_reduction_rate_static,
    )
    from rackdyn.rom.dynamics.simulate import read_histories

    h = read_histories(steady_run / "sim" / "histories.parquet")
    t = h["time"].values
    y = h["wheel_lateral_force"].transpose("wheelset", "side", "time").values
    q = h["wheel_vertical_force"].transpose("wheelset", "side", "time").values
    s = (19.2 / 3.6) * t
    dt = t[1] - t[0]
    p0 = static_wheel_loads(default_case())
    row = pd.read_csv(steady_run / "route" / "route_summary.csv").iloc[0]
    yq = derailment_ratio_assessment(y, q, s, dt)
    sy = track_shift_force_assessment(y[:, 0], y[:, 1], s, dt, 2 * p0)
    rr = wheel_load_reduction_rate_static(q, p0[:, None, None])
    assert row["en14363_derailment_ratio_2m_max"] == pytest.approx(
        np.nanmax(yq.estimated_maximum), rel=3e-7)
    assert row["en14363_track_shift_force_2m_max_N"] == pytest.approx(
        np.max(sy.estimated_maximum), rel=3e-7)
    assert row["wheel_load_reduction_rate_static_max"] == pytest.approx(np.max(rr), rel=3e-7)


def test_steady_section_histories_against_simulate(steady_run):
    """The binned histories along distance hold the simulate run's extremes and mean: the
    largest bin maximum is the record's maximum, the bins' means average to the record's mean
    (bins of equal sample count up to one sample; measured 6.7e-6 relative; the extremes
    equal, both files single precision)."""
    from rackdyn.rom.dynamics.simulate import read_histories

    sim = read_histories(steady_run / "sim" / "histories.parquet")
    with xr.open_dataset(steady_run / "route" / "route_histories.nc") as whole:
        whole = whole.load()
    h = whole.isel(distance=whole["section"].values == 0)
    for pin in (1, 2):
        rec = sim["mesh_force"].sel(pinion=pin).values
        assert float(h["mesh_force_max"].sel(pinion=pin).max()) == pytest.approx(
            rec.max(), rel=1.2e-7)  # one float32 step; measured 0
        assert float(h["mesh_force_min"].sel(pinion=pin).min()) == pytest.approx(
            rec.min(), rel=1.2e-7)
        # the whole bins (0 to 4.5 m; the last one holds the remaining 0.3 m)
        whole_bins = h["mesh_force_mean"].sel(pinion=pin).values[:-1]
        assert float(whole_bins.mean()) == pytest.approx(
            rec[sim["time"].values * (19.2 / 3.6) < 4.5].mean(), rel=3.4e-5)
    d = h["distance"].values
    assert d[0] == pytest.approx(0.25) and d[-1] == pytest.approx(4.65)
    # the route's clock: time at each bin centre is its distance over the speed, on through
    # the second section
    d = whole["distance"].values
    assert d[-1] == pytest.approx(9.45) and np.all(np.diff(d) > 0)
    np.testing.assert_allclose(whole["time"].values, d / (19.2 / 3.6), rtol=0,
                               atol=1e-6)  # measured 3e-7 (the runs' segments: 4.8000017 m)
    assert h["mesh_force_max"].attrs["units"] == "N"


def test_outputs_and_units(steady_run):
    out = steady_run / "route"
    table = pd.read_csv(out / "route_summary.csv")
    for col in ("start_m", "end_m", "grade_permille", "speed_kmh", "run_time_s",
                "mesh_force_rms_N", "mesh_force_peak_N", "en14363_track_shift_force_2m_max_N",
                "prudhomme_limit_N", "wheel_load_reduction_rate_static_max",
                "en14363_derailment_ratio_2m_max"):
        assert col in table.columns
    assert table.loc[0, "run_time_s"] == pytest.approx(0.9, rel=1e-6)
    # Prud'homme for the default vehicle: 10 kN + 2 Q0 / 3 with 2 Q0 = 71.06 kN (hand statics,
    # docs/theory/route.md: static wheel load 35.5 kN)
    assert table.loc[0, "prudhomme_limit_N"] == pytest.approx(10e3 + 2 * 35.53e3 / 3,
                                                      rel=2e-4)  # measured 4e-5
    assert (out / "index.html").exists() and (out / "route.png").exists()
    safety = pd.read_csv(out / "route_safety.csv")
    assert {"section", "index", "value", "unit", "limit"} <= set(safety.columns)


DOWNHILL = """
[[section]]
name = "down"
length_m = 9.6
grade_permille = -100.0
curve_radius_m = 100.0
curve_direction = "left"
transition_out_m = 2.0
traction = "rack"
speed_kmh = 10.0
deceleration_m_per_s2 = 0.8
[[section]]
name = "terminus"
length_m = 9.6
grade_permille = -40.0
vertical_curve_radius_m = 100.0
traction = "adhesion"
speed_kmh = 10.0
[[stop]]
name = "halt"
at_m = 5.0
dwell_s = 30.0
"""


@pytest.fixture(scope="module")
def downhill(tmp_path_factory):
    from rackdyn.meshes.case import default_case

    from rackdyn.app.route import run_route

    tmp = tmp_path_factory.mktemp("downhill")
    return run_route(_route(tmp, DOWNHILL), default_case(), progress=False)


def _mass_and_resistance(grade):
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.vehicle.traction import running_resistance

    case = default_case()
    v = case.vehicle
    m = v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass
    return m, running_resistance(case, m, grade)


def test_downhill_section_runs_braked_through_the_pinions(downhill):
    """A downhill rack section runs in the descent mode: the pinions hold the brake force
    sum m_i g sin(theta_i) - W, so their normal mesh forces add up to (sum m_i g sin(theta_i)
    - W) / cos(alpha) (the longitudinal balance by hand, each body at the grade under it: the
    vertical curve into the terminus reaches the run's last 9 m, where the leading pinion sits
    up to 6 mm shallower over the R_v = 100 m sag and the trailing one takes more of the force;
    measured 5.3e-3 relative for the sum over the run), with the climb-out margin reported;
    the curve's versine offset of the frame pinion at the bogie centre is a^2 / (2 R) =
    1.1^2 / 200 m by hand."""
    import math

    from rackdyn.meshes.case import default_case
    from rackdyn.meshes.geometry import pinion_rack_geometry
    from rackdyn.rom.vehicle.bodies import build_vehicle

    row = downhill.summary.iloc[0]
    assert row["mode"] == "descent" and row["simulated"]
    m, w = _mass_and_resistance(0.1)
    alpha = pinion_rack_geometry(default_case()).pressure_angle
    h = downhill.histories
    first = h.section.values == 0
    chainage = h.distance.values[first]
    veh = build_vehicle(default_case())
    # descending: the body at vehicle x sits at chainage c - x, its grade along +x is -theta
    theta = -downhill.alignment.grade_angle(chainage[:, None] - veh.body_x[None, :])
    by_hand = ((veh.body_mass * GRAVITY * np.sin(theta)).sum(1) - w) / math.cos(alpha)
    total = np.nansum(h["mesh_force_mean"].transpose("pinion", "distance").values[:, first], 0)
    assert total.mean() == pytest.approx(by_hand.mean(), rel=1.5e-2)
    assert m == pytest.approx(veh.body_mass.sum())
    assert 0.0 < row["climb_out_margin_ratio_min"] < 1.0
    assert row["engagement_depth_min_mm"] > 0.0
    assert row["pinion_offset_max_mm"] == pytest.approx(1e3 * 1.1**2 / 200.0, rel=1e-9)
    # the adhesion section after it: a new chain (other degrees of freedom)
    assert not downhill.summary.iloc[1]["continued"]
    assert downhill.summary.iloc[1]["mode"] == "descent"


def test_stop_of_the_schedule_is_run(downhill):
    """The stop runs as a service stop at the schedule's deceleration: its stopping distance
    and time against the closed forms v0^2 / (2a) + v0 t_b / 2 - a t_b^2 / 24 and
    v0 / a + t_b / 2 (typed here; measured 6.6e-4 and 3.1e-4 relative)."""
    stop = downhill.stops.iloc[0]
    v0, a, tb = 10 / 3.6, 0.8, stop["build_up_time_s"]
    assert stop["deceleration_m_per_s2"] == pytest.approx(a)
    assert stop["stop_distance_m"] == pytest.approx(v0**2 / (2 * a) + v0 * tb / 2
                                                    - a * tb**2 / 24, rel=3e-3)
    assert stop["stop_time_s"] == pytest.approx(v0 / a + tb / 2, rel=1.5e-3)
    assert stop["section"] == 1 and stop["climb_out_margin_ratio_min"] > 0.0


def test_rack_exit_hands_the_brake_force_to_the_wheels(downhill):
    """At the rack exit the wheels take over the brake force: at the exit grade (the middle of
    the vertical curve) m g sin(theta) - W by hand, and the adhesion it needs against the
    route's design adhesion."""
    import math

    ex = downhill.exits.iloc[0]
    g = abs(float(downhill.alignment.grade(ex["at_m"])))
    assert ex["exit_grade_permille"] == pytest.approx(-70.0, rel=1e-3)  # (100 + 40) / 2
    m, w = _mass_and_resistance(g)
    assert abs(ex["wheel_traction_after_N"]) == pytest.approx(
        m * GRAVITY * math.sin(math.atan(g)) - w, rel=1e-9)
    assert ex["adhesion_available"] == pytest.approx(0.2)
    assert ex["adhesion_holds"] and ex["pinion_mesh_force_before_N"] > 0.0


def test_chains_in_two_processes_give_the_same_route(tmp_path, downhill):
    """The route's two chains (the rack descent, the adhesion terminus) run in two worker
    processes give the same summary, stops and histories as in one process (independent
    chains, each from its own statics)."""
    from rackdyn.meshes.case import default_case

    from rackdyn.app.route import run_route

    two = run_route(_route(tmp_path, DOWNHILL), default_case(), progress=False, workers=2)
    pd.testing.assert_frame_equal(two.summary, downhill.summary)
    pd.testing.assert_frame_equal(two.stops, downhill.stops)
    xr.testing.assert_equal(two.histories, downhill.histories)  # attrs: the route file path


def test_descent_sections_continue_as_one_run(tmp_path):
    """Continuity downhill (the model's x points uphill: the reference runs backwards, the
    flexible window shifts backwards, the track positions count down): two descent sections
    of 4.8 m at 19.2 km/h are one ``rackdyn simulate --mode descent`` run of 1.8 s up to the
    integrator's restart (measured: first sample 0.0 N; RMS within 6e-6; one blip of 115 N
    where the flexible window moves on a step apart, as uphill: the runs' 4.8 m are 1.7 um
    short of two segments, so a shift threshold falls a step earlier or later)."""
    from rackdyn.rom.dynamics.simulate import read_histories

    path = _route(tmp_path, STEADY.replace("grade_permille = 100.0", "grade_permille = -100.0"))
    assert main(["route", str(path), "--out", str(tmp_path / "route"), "--seed", "7",
                 "--full-histories"]) == 0
    assert main(["simulate", "--mode", "descent", "--grade", "100", "--speed", "19.2",
                 "--duration", "1.8", "--seed", "7", "--out", str(tmp_path / "sim")]) == 0
    one = read_histories(tmp_path / "sim" / "histories.parquet")
    sec2 = read_histories(tmp_path / "route" / "sections" / "02" / "histories.parquet")
    i0 = int(np.searchsorted(one["time"].values, 0.9 - 1e-9))
    for pin in (1, 2):
        f1 = one["mesh_force"].sel(pinion=pin).values[i0:]
        f2 = sec2["mesh_force"].sel(pinion=pin).values
        n = min(f1.size, f2.size)
        d = np.abs(f1[:n] - f2[:n])
        assert d[0] < 1.0
        assert d.max() < 5 * 116.0
        assert np.std(f2) == pytest.approx(np.std(f1[:n]), rel=5 * 6.1e-6)


def test_chains_break_where_traction_direction_or_curve_change():
    """A section continues the previous one on the same traction and in the same direction
    of travel; curves do not break a chain (their transitions run)."""
    from rackdyn.meshes.route import parse_route

    from rackdyn.app.route import continues_from

    rows = [
        {"name": "a", "length_m": 50.0, "grade_permille": 100.0, "traction": "rack"},
        {"name": "b", "length_m": 50.0, "grade_permille": 100.0, "traction": "rack"},
        {"name": "c", "length_m": 100.0, "grade_permille": 100.0, "traction": "rack",
         "curve_radius_m": 200.0, "curve_direction": "left", "transition_in_m": 20.0,
         "transition_out_m": 20.0},
        {"name": "d", "length_m": 50.0, "grade_permille": 100.0, "traction": "rack"},
        {"name": "e", "length_m": 50.0, "grade_permille": -100.0, "traction": "rack",
         "vertical_curve_radius_m": 300.0},
        {"name": "f", "length_m": 50.0, "grade_permille": -50.0, "traction": "adhesion",
         "vertical_curve_radius_m": 600.0},
    ]
    route = parse_route({"line": {"name": "chains", "design_adhesion_coefficient": 0.2},
                         "schedule": {"speed_kmh": 18.0}, "section": rows})
    s = route.sections
    assert not continues_from(None, s[0])
    assert [continues_from(s[k - 1], s[k]) for k in range(1, len(s))] == [
        True, True, True, False, False]


RAMPS = """
[[section]]
name = "slow"
length_m = 4.8
grade_permille = 100.0
traction = "rack"
speed_kmh = 10.0
[[section]]
name = "faster"
length_m = 28.8
grade_permille = 100.0
traction = "rack"
speed_kmh = 19.2
[[section]]
name = "slower"
length_m = 14.4
grade_permille = 100.0
traction = "rack"
speed_kmh = 12.0
"""
# Whole rack segments (2.4 m); the schedule's defaults: 0.5 m/s^2 up, 0.7 m/s^2 down.


@pytest.fixture(scope="module")
def ramps(tmp_path_factory):
    """Three rack sections at 10, 19.2 and 12 km/h on the lumped track, one chain."""
    from rackdyn.meshes.case import default_case

    from rackdyn.app.route import run_route

    tmp = tmp_path_factory.mktemp("ramps")
    case = default_case().replace("track", model="lumped")
    res = run_route(_route(tmp, RAMPS), case, tmp / "out", progress=False,
                    full_histories=True, seed=5)
    return res, tmp / "out"


def _ramp_closed_form(v_s, v_1, a, length):
    """(t_r, s_r, T): the ramp's time and distance, the time to cover ``length``."""
    t_r = abs(v_1 - v_s) / a
    s_r = v_s * t_r + math.copysign(a, v_1 - v_s) * t_r**2 / 2
    return t_r, s_r, t_r + (length - s_r) / v_1


def test_sections_of_different_speeds_ramp_to_their_targets(ramps):
    """A continued section starts at the previous section's speed and ramps to its own target
    at the schedule's acceleration (0.5 m/s^2) or deceleration (0.7 m/s^2): it ends at its
    target, its run time is t_r + (L - s_r) / v_1 with s_r = v_s t_r + a t_r^2 / 2 (typed
    here) for its whole segments L, and the reference it ran covered L (within a time step's
    travel) and ends at the target speed."""
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.dynamics.simulate import read_histories

    from rackdyn.app.route import segment_length

    case = default_case()
    res, out = ramps
    s = res.summary
    assert list(s["continued"]) == [False, True, True]
    assert list(s["entry_speed_kmh"]) == pytest.approx([10.0, 10.0, 19.2], rel=1e-12)
    assert list(s["exit_speed_kmh"]) == pytest.approx([10.0, 19.2, 12.0], rel=1e-12)
    assert list(s["ramp_rate_m_per_s2"]) == [0.0, 0.5, 0.7]
    for k, (v_s, v_1, a, length) in ((1, (10 / 3.6, 19.2 / 3.6, 0.5, 28.8)),
                                     (2, (19.2 / 3.6, 12 / 3.6, 0.7, 14.4))):
        row = s.iloc[k]
        seg = segment_length(case)  # 24 pitches of pi x 31.831 mm: 2.400001 m
        assert length / seg == pytest.approx(round(length / seg), abs=1e-5)
        length = round(length / seg) * seg
        t_r, s_r, t_end = _ramp_closed_form(v_s, v_1, a, length)
        assert row["run_time_s"] == pytest.approx(t_end, rel=1e-12)
        assert row["ramp_distance_m"] == pytest.approx(s_r, rel=1e-12)
        assert row["run_end_m"] - row["run_start_m"] == pytest.approx(length, abs=1e-9)
        h = read_histories(out / "sections" / f"{k + 1:02d}" / "histories.parquet")
        t = h["time"].values
        ref = h["reference_position"].values
        # the reference's end (single-precision file, measured 2.8e-7 m; the last record
        # within one recorded interval of t_end: the last step is within dt / 2 of it, and
        # a ramp on the lumped track at 1.2e-4 s records every second step: measured
        # 4.6e-4 m short at most)
        s_end = s_r + v_1 * (t[-1] - t_r)
        assert ref[-1] == pytest.approx(s_end, abs=1.4e-6)
        assert ref[-1] == pytest.approx(length, abs=v_1 * (t[1] - t[0]))
        assert h["reference_speed"].values[-1] == pytest.approx(v_1, rel=1.5e-7)  # 3e-8
        # the car body follows (measured 0.031 m/s at most, after the step of a_x)
        assert np.abs(h["speed_deviation"].values).max() < 0.05


def test_route_clock_and_chainage_follow_the_ramp(ramps):
    """The histories along distance: the time at a chainage inside the faster section's ramp
    is the closed form's, the root of v_s t + a t^2 / 2 = c - c_0 added to the first
    section's run time (it would be (c - c_0) / v at a step of the speed)."""
    res, _ = ramps
    h = res.histories
    sec = h.section.values == 1
    c = h.distance.values[sec]
    t = h.time.values[sec]
    row = res.summary.iloc[1]
    c0, t0 = row["run_start_m"], res.summary.iloc[0]["run_time_s"]
    v_s, a = 10 / 3.6, 0.5
    inside = c - c0 < 20.0  # s_r = 20.7 m
    want = t0 + (-v_s + np.sqrt(v_s**2 + 2 * a * (c[inside] - c0))) / a
    # measured 5.2e-10 s at most (the bins' time interpolated between samples)
    assert t[inside] == pytest.approx(want, abs=2.5e-9)
    assert h.time.values[h.section.values == 2][0] > t0 + row["run_time_s"]


@pytest.mark.parametrize("v_s_kmh, v_1_kmh, rate", [(19.2, 12.0, 0.7), (10.0, 19.2, 0.5)])
def test_a_ramp_longer_than_its_run_ends_below_its_target(v_s_kmh, v_1_kmh, rate):
    """A run of 1 s whose ramp takes longer: it ends at v_s + a t (a signed: slowing or
    speeding up), having covered v_s t + a t^2 / 2 (typed here), all of it ramping."""
    from rackdyn.meshes.case import default_case

    from rackdyn.app.route import SectionRun

    v_s, v_1 = v_s_kmh / 3.6, v_1_kmh / 3.6
    spec = SectionRun(None, default_case(), 0.1, v_1, 1.0, 0, 0.0, 0.0, True,
                      entry_speed=v_s, rate=rate)
    a = rate if v_1 > v_s else -rate
    assert spec.exit_speed == pytest.approx(v_s + a, rel=1e-12)
    assert spec.length == pytest.approx(v_s + a / 2, rel=1e-12)
    assert spec.ramp_distance == pytest.approx(spec.length, rel=1e-12)
    assert spec.speed_ramp.start_speed == v_s and spec.speed_ramp.rate == rate
