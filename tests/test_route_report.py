"""The route page (rackdyn.validation.route_report): the safety table's limits, the figure and
the page, from a short route run."""

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.route import parse_route

ROUTE = {
    "line": {"name": "report check", "design_adhesion_coefficient": 0.2},
    "schedule": {"speed_kmh": 18.0},
    "section": [
        {"name": "adhesion", "length_m": 20.0, "grade_permille": 20.0, "traction": "adhesion"},
        {"name": "rack", "length_m": 30.0, "grade_permille": 100.0,
         "vertical_curve_radius_m": 300.0, "traction": "rack"},
        {"name": "down", "length_m": 30.0, "grade_permille": -50.0,
         "vertical_curve_radius_m": 150.0, "traction": "rack"},
    ],
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from rackdyn.app.route import run_route

    out = tmp_path_factory.mktemp("route_report")
    route = parse_route(ROUTE)
    return route, run_route(route, default_case(), out, progress=False), out


def test_safety_table_limits(run):
    from rackdyn.validation.route_report import safety_table

    route, res, _ = run
    table = safety_table(res.summary)
    yq = table[table["index"].str.startswith("(Y/Q)_2m")]
    assert np.all(yq["limit"] == 0.8)
    sy = table[table["index"].str.startswith("(ΣY)_2m")]
    # Prud'homme's limit for the default vehicle: 10 kN + 2 Q0 / 3, 2 Q0 = 71.06 kN by hand
    # statics (docs/theory/route.md), on the sections that were run
    run_rows = sy[sy["section"].isin([1, 2])]
    np.testing.assert_allclose(run_rows["limit"], 10e3 + 71.056e3 / 3, rtol=1.5e-5)  # measured 3e-6
    # the downhill section runs in the descent mode: its dynamic and quasi-static indices
    down = table[table["section"] == 3].set_index("index")["value"]
    assert down["mesh force peak"] > 0.0
    assert not np.isnan(down["K_Hβ from the pinion's yaw"])


def test_page_and_figure_are_written(run):
    route, res, out = run
    for name in ("index.html", "route.png", "route_safety.csv", "route_summary.csv",
                 "route_histories.nc"):
        assert (out / name).stat().st_size > 0, name
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "continuing from the previous section's final" in page
    assert (out / "route.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = pd.read_csv(out / "route_safety.csv")
    assert set(table["section"]) == {1, 2, 3}
    # the route's clock runs on over the sections: the rack section's bins begin after the
    # adhesion section's run over 8 rack segments (19.2 m, the nearest whole number to 20 m)
    # at 5 m/s
    rack = res.histories.isel(distance=res.histories["section"].values == 1)
    seg = 24 * np.pi * 31.831e-3  # 24 pitches pi m of the default rack (m = 31.831 mm)
    assert float(rack["time"].min()) == pytest.approx(8 * seg / 5.0 + 0.25 / 5.0, abs=1e-6)


def test_rack_entry_is_simulated_at_the_entry(run):
    """The rack section entered from adhesion carries the entry's figures (its arrival phase
    from the section's seed); the sweep file holds 3 speeds x 3 phases, the entry speed among
    them, each run's steady force the grade load at the entry over cos(alpha)."""
    from rackdyn.rom.route.rack_entry import arrival_phase

    route, res, out = run
    row = res.summary.set_index("section").loc[2]
    seed = default_case().operation.seed + 1  # section 2: index 1
    assert row["entry_arrival_phase"] == pytest.approx(float(arrival_phase(seed)[0]))
    assert row["entry_peak_mesh_force_N"] > 0 and row["entry_tooth_strikes"] >= 1
    assert np.isnan(res.summary.set_index("section").loc[1, "entry_peak_ratio"])
    sweep = pd.read_csv(out / "rack_entry_sweep.csv")
    assert len(sweep) == 9 and set(sweep["section"]) == {2}
    assert sorted(set(np.round(sweep["speed_kmh"], 9))) == [9.0, 18.0, 27.0]
    np.testing.assert_allclose(sweep["peak_ratio"],
                               sweep["peak_mesh_force_N"] / sweep["steady_mesh_force_N"])
