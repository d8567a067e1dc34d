"""The life entry point on short simulated runs: tables with units, the traffic sums by hand,
the refusals, and the rack fasteners on the flexible track."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate, simulate_batch
from rackdyn.rom.strength.life import evaluate_point, life, strength_curves, stress_histories
from rackdyn.rom.strength.traffic import traffic_weights


@pytest.fixture(scope="module")
def lumped():
    # a narrow face makes the stresses (and the damage) large enough to read; the lumped
    # track because the damage bookkeeping, not the track, is under test (and it is cheaper)
    case = default_case().replace("track", model="lumped").replace("gear", face_width=0.02)
    grades = list(case.traffic.grade)
    runs = simulate_batch(case, 3e8, grades=grades, speeds=30 / 3.6, duration=0.6,
                          progress=False)
    return case, runs, strength_curves(case)


def test_tables_have_units_and_one_row_per_thing(lumped):
    case, runs, sc = lumped
    res = life(case, runs, descent_proxy=True)
    assert {"K_v_sim_peak", "K_v_iso", "quasi_static_mesh_force_N"} <= set(res.points.columns)
    assert len(res.points) == 2 * 2 * 5  # climb + proxy descent, two pinions, five grades
    assert {"peak_stress_MPa", "safety_static", "safety_fatigue"} <= set(res.stresses.columns)
    assert set(res.damage["part"]) == {"pinion", "rack_tooth"}  # no fasteners: lumped track
    assert set(res.factors["symbol"]) >= {"Y_F", "Y_S", "Z_H", "Z_E", "Z_epsilon", "Z_B"}
    assert all(res.factors["source"].str.startswith("ISO"))
    assert res.governing["life_years"] == res.damage["life_years"].min()
    assert any("descent" in n for n in res.notes)


def test_traffic_sums_by_hand(lumped):
    case, runs, sc = lumped
    res = life(case, runs, descent_proxy=True)
    w = traffic_weights(case.traffic)
    points = [evaluate_point(case, r, curves=sc) for r in runs]
    # pinion flank: travels the line; every tooth's damage share-weighted per metre (the root's
    # stresses are so far below its curve that its damage underflows to 0)
    per_pin = []
    for j in range(2):
        acc = 0.0
        for g, p in enumerate(points):
            c = p.pinions[j].criterion("pinion", "flank")
            acc = acc + w.shares[g] * w.line_length / (p.speed * p.duration) * c.unit_damage
        per_pin.append(acc)
    year = w.passages_per_year * max(float(np.max(v)) for v in per_pin)  # climb + descent
    row = res.damage.set_index(["part", "criterion"]).loc[("pinion", "flank")]
    assert year > 0
    assert row["damage_per_year"] == pytest.approx(year, rel=1e-12, abs=0)
    # rack tooth flank: stays at its grade, both pinions pass it each passage
    per_grade = [sum(p.pinions[j].criterion("rack_tooth", "flank").mean_damage
                     for j in range(2)) for p in points]
    row = res.damage.set_index(["part", "criterion"]).loc[("rack_tooth", "flank")]
    assert row["damage_per_year"] == pytest.approx(w.passages_per_year * max(per_grade),
                                                   rel=1e-12)
    assert row["governing_grade_permille"] == pytest.approx(
        1e3 * w.grades[int(np.argmax(per_grade))])
    assert row["life_years"] == pytest.approx(1 / row["damage_per_year"])


def test_refusals(lumped):
    case, runs, sc = lumped
    with pytest.raises(ValueError, match="climbing_share"):
        life(case, runs)  # descents in the traffic, no descending histories
    with pytest.raises(ValueError, match="150 permille"):
        life(case, runs[:2] + runs[3:], descent_proxy=True)


def test_stress_histories_are_the_factors_times_the_force(lumped):
    case, runs, sc = lumped
    h = stress_histories(case, runs[1], curves=sc)
    assert h["pinion_root_stress"].dims == ("time", "pinion")
    assert h["pinion_flank_stress"].attrs["units"] == "Pa"
    assert sorted(h.data_vars) == ["pinion_flank_stress", "pinion_root_stress",
                                   "rack_flank_stress", "rack_root_stress"]
    ft = runs[1].histories["mesh_force"].sel(pinion=1).values * math.cos(math.radians(14))
    # in single contact the tooth carries the whole tangential force
    ratio = h["pinion_root_stress"].sel(pinion=1).values / ft
    assert ratio.max() == pytest.approx(sc.factors.pinion.root_stress_per_force, rel=1e-12)


@pytest.mark.slow
def test_flexible_track_gives_fastener_damage():
    case = default_case().replace("operation", grade=0.05)
    res = simulate(case, 9e8, duration=1.0, progress=False)
    point = evaluate_point(case, res)
    c = point.pinions[0].criterion("rack_fastener", "tension")
    # one piece per bay the pinion passes over (8.33 m/s x 1 s / 0.6 m ~ 14)
    assert 13 <= c.unit_damage.size <= 16
    assert c.peak > 0
    fz = res.histories["rack_fastener_vertical_force"].sel(pinion=1).values
    st = case.strength
    assert c.peak == pytest.approx(np.abs(fz).max() * st.rack_fastener_bolt_load_factor
                                   / (st.rack_fastener_bolts * st.rack_fastener_bolt_stress_area),
                                   rel=1e-6)
