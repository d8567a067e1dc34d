"""The report's "Strength and life" section on a small sweep (one method, two grades, two
speeds, 0.3 s runs): the figures and tables are there, the damage per year of each point is
the traffic's passages times the summaries' damage by hand, the governing part is the one
with the largest damage, the braked descents' table by hand from their own runs, and the
traffic case appears only where the sweep holds it and descents are given."""

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.operating_points import OperatingPoint
from rackdyn.rom.dynamics.simulate import read_histories
from rackdyn.validation.strength_report import add_strength_section, point_damage_table

from rackdyn.app.life import run_direction
from rackdyn.app.report import FIGURE_VARIABLES, _Page
from rackdyn.app.sweep import collect_life, histories_path, run_sweep, sweep_points

GRADES, SPEEDS = [0.05, 0.1], [20 / 3.6, 30 / 3.6]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    import matplotlib

    matplotlib.use("Agg")
    out = Path(tmp_path_factory.mktemp("strength"))
    # the traffic at the sweep's grades and its speed: the traffic table can be made
    case = default_case().replace("traffic", grade=(0.05, 0.1), grade_share=(0.3, 0.7))
    ref = OperatingPoint("iso", case.operation.grade, case.operation.speed)
    run_sweep(case, out / "sweep", ["iso"], GRADES, SPEEDS, duration=0.3, workers=1,
              progress=False, life=True, keep_histories=[ref], history_variables=FIGURE_VARIABLES)
    _, membership = sweep_points(case, ["iso"], GRADES, SPEEDS)
    entries = collect_life(out / "sweep", membership)
    descents = run_direction(case, out / "sweep_descent", "iso", "descent", duration=0.3,
                             workers=1, progress=False)
    return case, out, entries, read_histories(histories_path(out / "sweep", ref)), descents


def test_section_writes_its_figures_and_tables(small):
    case, out, entries, hist, descents = small
    page = _Page(out / "page")
    add_strength_section(page, case, entries, hist, descents=descents, descent_duration=0.3)
    text = page.write("strength")
    html = text.read_text()
    assert "11. Strength and life" in html
    for name in ("strength_stress_histories", "strength_dynamic_factor", "strength_damage"):
        png = out / "page" / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 3000
    tables = out / "page" / "tables"
    st = pd.read_csv(tables / "strength_stresses.csv")
    assert {"peak_stress_MPa", "static_limit_MPa", "safety_factor"} <= set(st.columns)
    assert set(st.safety_factor) >= {"S_F", "S_H"}
    kv = pd.read_csv(tables / "strength_dynamic_factor.csv")
    assert len(kv) == 4  # two grades, two speeds (the shared point in both sweeps)
    # f_m = v / p, the pitch pi m of the default module 31.831 mm
    assert (kv.mesh_frequency_Hz / (kv.speed_kmh / 3.6)).to_numpy() == pytest.approx(
        1 / (math.pi * 0.031831), rel=1e-4)
    assert (kv.K_v_sim_peak >= kv.K_v_sim_p99).all()
    traffic = pd.read_csv(tables / "strength_traffic.csv")
    assert traffic.governs.sum() == 1
    assert re.search(r"the \w+ \(\w+\) governs", html)
    assert (traffic.damage_per_passage_descent > 0).any()


def test_descent_table_by_hand_from_the_descents_own_runs(small):
    """A rack tooth at grade g: damage per passage = the sum over the pinions of one
    engagement's mean damage, climbing from the grade sweep's point at the climbing speed,
    descending from the braked descent's own summary (its direction and speed its own)."""
    case, out, entries, _, descents = small
    from rackdyn.validation.strength_report import direction_table

    assert [d.direction for d in descents] == ["descent", "descent"]
    assert all(d.speed == pytest.approx(25 / 3.6) for d in descents)
    table = direction_table(case, entries, descents).set_index(["grade_permille", "part"])
    assert len(table) == 2 * 3  # two grades; pinion, rack tooth, fastener
    for d in descents:
        up = next(s for _, pt, s in entries if abs(pt.speed - 30 / 3.6) < 1e-9
                  and abs(s.grade - d.grade) < 1e-12)
        row = table.loc[(1e3 * d.grade, "rack_tooth")]
        for summary, col, crit in ((d, "descent", row.descent_criterion),
                                   (up, "climb", row.climb_criterion)):
            hand = sum(summary.criterion(j, "rack_tooth", crit).mean_damage
                       for j in summary.pinions)
            assert row[f"{col}_damage_per_passage"] == pytest.approx(hand, rel=1e-12)


def test_point_damage_is_the_passages_times_the_summaries_damage(small):
    """Per point, the line all at its grade: rack tooth and fastener per year = passages a
    year x the sum over the pinions of one unit's mean damage (every passage climbing at the
    point's speed); the pinion = passages x line length / distance x its worst tooth."""
    case, _, entries, _, _ = small
    t = case.traffic
    per_year = t.passages_per_day * t.operating_days_per_year
    table = point_damage_table(case, entries)
    assert len(table) == len(entries)
    for (_, _, s), (_, row) in zip(entries, table.iterrows(), strict=True):
        crits = {"pinion": ("root", "flank"), "rack_tooth": ("root", "flank"),
                 "rack_fastener": ("tension", "shear")}
        want = {}
        for part, names in crits.items():
            vals = []
            for c in names:
                if part == "pinion":
                    vals.append(per_year * max(float(np.max(s.criterion(j, part, c).unit_damage))
                                               * t.line_length / s.distance for j in s.pinions))
                else:
                    vals.append(per_year * sum(s.criterion(j, part, c).mean_damage
                                               for j in s.pinions))
            want[part] = max(vals)
            assert row[f"{part}_damage_per_year"] == pytest.approx(want[part], rel=1e-12,
                                                                   abs=1e-300)
        gov = max(want, key=want.get)
        assert row.governing.startswith(gov)
        assert row.life_years == pytest.approx(1 / want[gov], rel=1e-12)


def test_traffic_missing_from_the_sweep_is_said(small):
    case, out, entries, _, descents = small
    page = _Page(out / "page2")
    add_strength_section(page, default_case(), entries, None,
                         descents=descents)  # traffic at five grades
    text = "".join(page.parts)
    assert "not in the sweep" in text and "150, 200, 250 permille" in text
    assert not any(p.name == "strength_traffic.csv" for p in page.files)
    page = _Page(out / "page3")
    add_strength_section(page, case, entries, None)  # descents in the traffic, none given
    text = "".join(page.parts)
    assert "no braked descents" in text
    assert not any(p.name == "strength_traffic.csv" for p in page.files)


def test_a_case_the_evaluation_refuses_gets_the_reason_not_a_failure(tmp_path):
    """A helical mesh: the report's sweeps run without strength, the section says why. Abt's
    lamellae are evaluated disc by disc where the runs have one mesh per disc (rackdyn life,
    the rack systems section), not in the report's sweeps of the total stiffness."""
    from rackdyn.meshes.case import with_overrides
    from rackdyn.validation.strength_report import add_strength_refusal, strength_refusal

    assert strength_refusal(default_case()) is None
    abt = with_overrides(default_case(), {"rack.system": "abt"})
    assert "lamellae = 2" in strength_refusal(abt)
    assert strength_refusal(abt, sweep_discs=True) is None
    reason = strength_refusal(with_overrides(default_case(), {"gear.helix_angle_deg": 10.0}))
    assert reason is not None and "helix_angle_deg" in reason
    page = _Page(tmp_path)
    add_strength_refusal(page, reason)
    assert "11. Strength and life" in page.parts[0] and "helix_angle_deg" in page.parts[1]
