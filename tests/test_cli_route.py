"""``rackdyn route``: refusals naming the section (exit 2, nothing written), the steady section
against ``rackdyn simulate``, and the outputs along distance."""

import textwrap

import numpy as np
import pandas as pd
import pytest
import xarray as xr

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
length_m = 5.0
grade_permille = 100.0
traction = "rack"
[[section]]
name = "second stretch"
length_m = 5.0
grade_permille = 100.0
traction = "rack"
"""


@pytest.fixture(scope="module")
def steady_run(tmp_path_factory):
    """Two straight rack sections of 5 m at 18 km/h (1 s each) by ``rackdyn route``, and the
    same operating points by ``rackdyn simulate`` (seeds 7 and 8)."""
    tmp = tmp_path_factory.mktemp("steady")
    path = _route(tmp, STEADY)
    assert main(["route", str(path), "--out", str(tmp / "route"), "--seed", "7"]) == 0
    for name, seed in (("sim", "7"), ("sim2", "8")):
        assert main(["simulate", "--grade", "100", "--speed", "18", "--duration", "1",
                     "--seed", seed, "--out", str(tmp / name)]) == 0
    return tmp


def _sim_summary(tmp, name="sim"):
    """summary.csv below its header of metadata (a metadata value may span lines)."""
    import io

    text = (tmp / name / "summary.csv").read_text()
    table = text[text.index("\nquantity,") + 1:]
    return pd.read_csv(io.StringIO(table), index_col="quantity")


def test_steady_section_reproduces_simulate(steady_run):
    """The route's steady section is the run ``rackdyn simulate`` makes at the same grade,
    speed, duration and seed: its mesh force RMS and mean within 0.5 % (measured: equal)."""
    route = pd.read_csv(steady_run / "route" / "route_summary.csv")
    sim = _sim_summary(steady_run)
    mesh = sim.loc[[n for n in sim.index if n.startswith("mesh_force_")]]
    row = route.iloc[0]
    assert row["mesh_force_rms_N"] == pytest.approx(mesh["rms_about_mean"].max(), rel=5e-3)
    assert row["mesh_force_mean_N"] == pytest.approx(mesh["mean"].max(), rel=5e-3)
    # measured: identical to the last digit (the same run)
    assert row["mesh_force_rms_N"] == pytest.approx(mesh["rms_about_mean"].max(), rel=1e-12)
    # the second section is the next stretch of track: seed + 1
    sim2 = _sim_summary(steady_run, "sim2")
    mesh2 = sim2.loc[[n for n in sim2.index if n.startswith("mesh_force_")]]
    assert route.iloc[1]["mesh_force_rms_N"] == pytest.approx(mesh2["rms_about_mean"].max(),
                                                              rel=1e-12)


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
    s = 5.0 * t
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
        assert float(h["mesh_force_mean"].sel(pinion=pin).mean()) == pytest.approx(
            rec.mean(), rel=3.4e-5)
    d = h["distance"].values
    assert d[0] == pytest.approx(0.25) and d[-1] == pytest.approx(4.75)
    # the route's clock: time at each bin centre is its distance over the speed, on through
    # the second section
    d = whole["distance"].values
    assert d[-1] == pytest.approx(9.75) and np.all(np.diff(d) > 0)
    np.testing.assert_allclose(whole["time"].values, d / 5.0, rtol=0, atol=1e-12)  # measured 2e-16
    assert h["mesh_force_max"].attrs["units"] == "N"


def test_outputs_and_units(steady_run):
    out = steady_run / "route"
    table = pd.read_csv(out / "route_summary.csv")
    for col in ("start_m", "end_m", "grade_permille", "speed_kmh", "run_time_s",
                "mesh_force_rms_N", "mesh_force_peak_N", "en14363_track_shift_force_2m_max_N",
                "prudhomme_limit_N", "wheel_load_reduction_rate_static_max",
                "en14363_derailment_ratio_2m_max"):
        assert col in table.columns
    assert table.loc[0, "run_time_s"] == pytest.approx(1.0)
    # Prud'homme for the default vehicle: 10 kN + 2 Q0 / 3 with 2 Q0 = 71.06 kN (hand statics,
    # docs/theory/route.md: static wheel load 35.5 kN)
    assert table.loc[0, "prudhomme_limit_N"] == pytest.approx(10e3 + 2 * 35.53e3 / 3,
                                                      rel=2e-4)  # measured 4e-5
    assert (out / "index.html").exists() and (out / "route.png").exists()
    safety = pd.read_csv(out / "route_safety.csv")
    assert {"section", "index", "value", "unit", "limit"} <= set(safety.columns)


def test_downhill_section_is_reported_not_run(tmp_path):
    """A downhill section is not run (the time loop climbs): its row says so, the
    quasi-static figures are there, the dynamic ones are NaN."""
    from rackdyn.meshes.case import default_case

    from rackdyn.app.route import run_route

    path = _route(tmp_path, """
        [[section]]
        name = "down"
        length_m = 20.0
        grade_permille = -100.0
        curve_radius_m = 100.0
        curve_direction = "left"
        traction = "rack"
        """)
    res = run_route(path, default_case(), progress=False)
    row = res.summary.iloc[0]
    assert not row["simulated"] and "downhill" in row["note"]
    assert np.isnan(row["mesh_force_rms_N"]) if "mesh_force_rms_N" in row else True
    # versine of the frame pinion at the bogie centre, a^2 / (2 R) = 1.1^2 / 200 m by hand
    assert row["pinion_offset_max_mm"] == pytest.approx(1e3 * 1.1**2 / 200.0, rel=1e-9)
    assert res.simulated_time == 0.0
