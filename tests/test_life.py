"""The life entry point on short simulated runs: tables with units, the traffic sums by hand
from climbing and braked descending runs, the refusals, the descent's loaded flank and force
against the hand statics, alternating bending with Y_M, and the rack fasteners on the flexible
track."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate, simulate_batch
from rackdyn.rom.strength.cycles import rainflow_cycles
from rackdyn.rom.strength.damage import (
    equivalent_pulsating_stress,
    mean_stress_factor,
    signed_unit_damage,
)
from rackdyn.rom.strength.life import evaluate_point, life, strength_curves, stress_histories
from rackdyn.rom.strength.sn_curves import SNCurve
from rackdyn.rom.strength.traffic import traffic_weights

G = 9.81  # m/s^2, standard gravity as the case's statics use it (rackdyn.rom.constants)


@pytest.fixture(scope="module")
def lumped():
    # a narrow face makes the stresses (and the damage) large enough to read; the lumped
    # track because the damage bookkeeping, not the track, is under test (and it is cheaper)
    case = default_case().replace("track", model="lumped").replace("gear", face_width=0.02)
    grades = list(case.traffic.grade)
    runs = simulate_batch(case, 3e8, grades=grades, speeds=30 / 3.6, duration=0.6,
                          progress=False)
    down = case.replace("braking", mode="descent", event="none")
    descents = simulate_batch(down, 3e8, grades=grades, speeds=25 / 3.6, duration=0.6,
                              progress=False)
    return case, runs, descents, strength_curves(case)


def test_tables_have_units_and_one_row_per_thing(lumped):
    case, runs, descents, sc = lumped
    res = life(case, runs, descents)
    assert {"K_v_sim_peak", "K_v_iso", "quasi_static_mesh_force_N"} <= set(res.points.columns)
    assert len(res.points) == 2 * 2 * 5  # climb + descent, two pinions, five grades
    assert set(res.points.direction) == {"climb", "descent"}
    assert set(res.points.history) == {"simulated"}
    assert {"peak_stress_MPa", "safety_static", "safety_fatigue"} <= set(res.stresses.columns)
    assert set(res.damage["part"]) == {"pinion", "rack_tooth"}  # no fasteners: lumped track
    assert set(res.factors["symbol"]) >= {"Y_F", "Y_S", "Z_H", "Z_E", "Z_epsilon", "Z_B"}
    assert all(res.factors["source"].str.startswith("ISO"))
    assert res.governing["life_years"] == res.damage["life_years"].min()
    assert not any("proxy" in n for n in res.notes)


def test_traffic_sums_by_hand(lumped):
    case, runs, descents, sc = lumped
    res = life(case, runs, descents)
    w = traffic_weights(case.traffic)
    c_up = w.climbing
    up = [evaluate_point(case, r, curves=sc) for r in runs]
    down = [evaluate_point(case, r, curves=sc) for r in descents]
    assert {p.direction for p in up} == {"climb"} and {p.direction for p in down} == {"descent"}

    def travelled(points, j):
        """A pinion tooth's damage per passage: share-weighted per metre over the grades."""
        acc = 0.0
        for g, p in enumerate(points):
            c = p.pinions[j].criterion("pinion", "flank")
            acc = acc + w.shares[g] * w.line_length / (p.speed * p.duration) * c.unit_damage
        return acc

    # pinion flank: travels the line; per year each tooth adds its climbs and its descents (the
    # root's stresses are so far below its curve that its damage underflows to 0)
    year = w.passages_per_year * max(
        float(np.max(c_up * travelled(up, j) + (1 - c_up) * travelled(down, j)))
        for j in range(2))
    row = res.damage.set_index(["part", "criterion"]).loc[("pinion", "flank")]
    assert year > 0
    assert row["damage_per_year"] == pytest.approx(year, rel=1e-12, abs=0)
    assert row["damage_per_passage_descent"] == pytest.approx(
        max(float(np.max(travelled(down, j))) for j in range(2)), rel=1e-12)
    assert row["damage_per_passage_descent"] != row["damage_per_passage_climbing"]
    # rack tooth flank: stays at its grade, both pinions pass it each passage
    def at_grade(points):
        return np.array([sum(p.pinions[j].criterion("rack_tooth", "flank").mean_damage
                             for j in range(2)) for p in points])
    per_grade = w.passages_per_year * (c_up * at_grade(up) + (1 - c_up) * at_grade(down))
    row = res.damage.set_index(["part", "criterion"]).loc[("rack_tooth", "flank")]
    assert row["damage_per_year"] == pytest.approx(max(per_grade), rel=1e-12)
    assert row["governing_grade_permille"] == pytest.approx(
        1e3 * w.grades[int(np.argmax(per_grade))])
    assert row["life_years"] == pytest.approx(1 / row["damage_per_year"])


def test_refusals(lumped):
    case, runs, descents, sc = lumped
    with pytest.raises(ValueError, match="climbing_share"):
        life(case, runs)  # descents in the traffic, no descending histories
    with pytest.raises(ValueError, match="150 permille"):
        life(case, runs[:2] + runs[3:], descents)
    with pytest.raises(ValueError, match="150 permille"):
        life(case, runs, descents[:2] + descents[3:])
    # a climbing history is not a descent, nor the other way round
    with pytest.raises(ValueError, match="braking_mode 'climb'"):
        life(case, runs, runs)
    with pytest.raises(ValueError, match="braking_mode 'descent'"):
        life(case, descents, descents)
    # all passages climbing: no descent needed
    assert life(case.replace("traffic", climbing_share=1.0), runs).damage[
        "damage_per_passage_descent"].eq(0).all()


def test_descent_loads_the_working_flank_with_the_braking_statics(lumped):
    """A steady braked descent: the rack pushes the pinions uphill as in the climb, so the
    working flank carries it and the reverse flank stays free; the car rolls downhill. Its
    force, m g sin(theta) - W in all (W = 2 N/kN of the normal weight, the case's running
    resistance), from the balance along the track of the whole car over a run long enough
    for the speed controller's start to fade (3 s at 250 permille)."""
    case, runs, descents, sc = lumped
    for down in descents:
        h = down.histories
        assert np.all(h["reverse_flank_force"].values == 0.0)
        assert h["mesh_force"].values.min() > 0.0  # the working flank, never lost
        x = h["pinion_rack_position"].sel(pinion=1).values
        assert x[-1] < x[0]  # rolling downhill
    v = case.vehicle
    m = v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass
    assert m == pytest.approx(20303 + 2 * 2543 + 4 * 896)
    th = math.atan(0.25)
    for mode, speed, d in (("descent", 25 / 3.6, -1), ("climb", 30 / 3.6, 1)):
        c = case.replace("braking", mode=mode, event="none")
        h = simulate(c, 3e8, grade=0.25, speed=speed, duration=3.0, progress=False).histories
        hand = m * G * math.sin(th) + d * 2e-3 * m * G * math.cos(th)
        total = float(h["mesh_tangential_force"].mean("time").sum())
        # measured 0.107 % (descent) and 0.042 % (climb): the controller's start, 3 s
        assert total == pytest.approx(hand, rel=5e-3)


def test_fully_reversed_constant_amplitude_damage_with_y_m():
    """n alternating cycles +sigma / -sigma of a tooth bent on both flanks: Miner damage from
    the S-N curve read at sigma / Y_M, Y_M = 0.7 for R = -1 (ISO 6336-5's factor for
    alternating bending), N by hand from the curve's points."""
    S = 1000e6  # Pa, the curve's stress at 3e6 cycles
    curve = SNCurve((1e4, 3e6, 1e10), (2.5 * S, S, 0.85 * S), "static", "extend")
    sigma, n = 500e6, 40
    history = np.array([sigma, -sigma] * n)  # 2n reversals
    assert mean_stress_factor(-1.0) == pytest.approx(0.7, rel=1e-15)
    assert mean_stress_factor(0.0) == 1.0
    # ASTM E1049-85 counts 2n - 1 ranges of 2 sigma between the reversals, each a half cycle
    # (every one reaches back to the history's start point): n - 1/2 cycles at R = -1
    cycles = n - 0.5
    s_eq = sigma / 0.7  # 714.3 MPa: on the line from (3e6, S) to (1e10, 0.85 S)
    m = math.log(1e10 / 3e6) / math.log(1 / 0.85)  # 49.9
    N = 3e6 * (S / s_eq) ** m
    d = signed_unit_damage([history], curve)
    assert d.damage[0] == pytest.approx(cycles / N, rel=1e-12)  # measured 2e-15
    assert d.peak[0] == sigma
    # the same amplitude pulsating on one flank (0 -> sigma): the curve at sigma, no Y_M
    pulsating = signed_unit_damage([np.array([0.0, sigma] * n + [0.0])], curve)
    assert sigma < S
    assert pulsating.damage[0] == pytest.approx(n / (3e6 * (S / sigma) ** m), rel=1e-12)


def test_equivalent_stress_across_both_flanks_by_hand():
    """A cycle from +300 to -100 MPa: R = -1/3, Y_M = 1 / (1 + (1/3)(0.6/1.4)) = 0.875, read at
    300 / 0.875 = 342.857 MPa = 300 + 100 x 0.6 / 1.4; a cycle within one flank keeps its
    range; the reverse flank alone counts like the working flank."""
    c = rainflow_cycles(np.array([0.0, 300.0, -100.0, 300.0, 0.0, -300.0, -100.0, -300.0, 0.0]))
    s = equivalent_pulsating_stress(c)
    table = {(float(r), float(mn)): float(e) for r, mn, e in zip(c.range, c.mean, s, strict=True)}
    assert table[(400.0, 100.0)] == pytest.approx(342.857142857, rel=1e-11)
    assert table[(200.0, -200.0)] == pytest.approx(200.0, rel=1e-15)


def test_stress_histories_are_the_factors_times_the_force(lumped):
    case, runs, descents, sc = lumped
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


def _synthetic_run(x, working, reverse, grade=0.1, speed=25 / 3.6, mode="climb"):
    """A run's histories (two pinions alike) from a position and both flanks' normal forces."""
    import types

    import xarray as xr

    t = np.arange(x.size) * 1e-4
    def two(a):
        return (np.stack([a, a], axis=1))
    ds = xr.Dataset({"mesh_force": (("time", "pinion"), two(working)),
                     "reverse_flank_force": (("time", "pinion"), two(reverse)),
                     "pinion_rack_position": (("time", "pinion"), two(x))},
                    coords={"time": t, "pinion": [1, 2]})
    return types.SimpleNamespace(histories=ds, metadata={"grade": grade, "speed_m_per_s": speed,
                                                         "braking_mode": mode})


def test_reverse_flank_damage_is_the_mirror_image_of_the_working_flank(lumped):
    """Mirror symmetry of the mesh (x -> -x swaps the flanks): a pinion rolling over the rack
    with its reverse flank loaded does the teeth the damage of the working flank loaded at the
    mirrored positions. The reverse flank goes through the signed tooth-by-tooth count, the
    working flank through the pulse count: two paths, one answer."""
    case, runs, descents, sc = lumped
    x = np.linspace(0.3, 2.3, 20001)  # 2 m, 20 pitches
    f = 25e3 * (1.0 + 0.3 * np.sin(2 * np.pi * x / 0.37))  # N, with a ripple
    zero = np.zeros_like(f)
    rev = evaluate_point(case, _synthetic_run(x, zero, f), curves=sc)
    work = evaluate_point(case, _synthetic_run(-x, f, zero), curves=sc)
    for part, crit in (("pinion", "root"), ("rack_tooth", "root"), ("pinion", "flank"),
                       ("rack_tooth", "flank")):
        a = rev.pinions[0].criterion(part, crit)
        b = work.pinions[0].criterion(part, crit)
        assert a.peak == pytest.approx(b.peak, rel=1e-12)
        assert 0 < a.unit_damage.sum() < math.inf
        # measured: equal to 1e-16 (the same cycles, counted per tooth or in one sequence)
        assert a.unit_damage.sum() == pytest.approx(b.unit_damage.sum(), rel=1e-9)


def test_a_tooth_bent_both_ways_counts_the_alternating_cycle(lumped):
    """The working flank loaded for the first half, the reverse flank for the second: the
    pinion teeth engaged in both halves see +sigma and -sigma, so their root damage exceeds
    the two halves' sum (one cycle of sigma_1 + sigma_2 (1 - M)/(1 + M) instead of two
    pulsating ones); the flank damage, not signed, is the halves' sum. By hand, with K ~ 5.5
    engagements per tooth and the Eh root curve's m = ln(3000) / ln(2.5) = 8.7 between 1e3 and
    3e6 cycles: ((K - 1) + (1 / 0.7)^8.74) / K = 4.9 (K is not exact: teeth at the
    halves' ends engage once less)."""
    case, runs, descents, sc = lumped
    x = np.linspace(0.3, 6.3, 60001)  # 6 m: every pinion tooth engages in both halves
    f = np.full(x.size, 150e3)
    half = x < 3.3
    both = evaluate_point(case, _synthetic_run(x, np.where(half, f, 0), np.where(half, 0, f)),
                          curves=sc)
    first = evaluate_point(case, _synthetic_run(x[half], f[half], 0 * f[half]), curves=sc)
    second = evaluate_point(case, _synthetic_run(x[~half], 0 * f[~half], f[~half]), curves=sc)
    root = [p.pinions[0].criterion("pinion", "root").unit_damage.sum()
            for p in (both, first, second)]
    assert root[1] > 0 and root[2] > 0
    # measured 4.65, 5 % below the hand estimate
    assert root[0] / (root[1] + root[2]) == pytest.approx(4.9, rel=0.1)
    flank = [p.pinions[0].criterion("pinion", "flank").unit_damage.sum()
             for p in (both, first, second)]
    assert flank[0] == pytest.approx(flank[1] + flank[2], rel=1e-9)  # measured 1e-16


@pytest.fixture(scope="module")
def abt():
    from rackdyn.validation.rack_systems_report import system_case

    case = system_case(default_case(), "abt", 2)  # two 25 mm lamellae, half a pitch apart
    return case, strength_curves(case)


def _abt_run(case, x, lamella_forces):
    """A run's histories with one working-flank force per disc (time, lamella) [N]."""
    import xarray as xr

    run = _synthetic_run(x, lamella_forces.sum(axis=1), np.zeros(x.size))
    two = np.stack([lamella_forces, lamella_forces], axis=1)  # (time, pinion, lamella)
    run.histories["lamella_mesh_force"] = xr.DataArray(
        two, dims=("time", "pinion", "lamella"),
        coords={"lamella": np.arange(1, lamella_forces.shape[1] + 1)})
    return run


def test_abt_lamella_stress_is_the_single_lamella_stress_at_its_share(abt):
    """n = 2 lamellae of equal thickness t = b/2 under the same total force F, shared 60/40:
    each lamella's peak root and flank stress is that of one lamella of thickness t carrying
    its share (sigma_F = share F Y / (t m)), and one lamella of thickness b carrying F has half
    the root stress of one of thickness t (sigma_F ~ F / b; sigma_H ~ sqrt(F / b))."""
    from rackdyn.meshes.rack_systems import lamella_case

    case, sc = abt
    t = case.rack.lamella_thickness[0]
    assert case.rack.lamella_thickness == (t, t) and case.gear.face_width == pytest.approx(2 * t)
    x = np.linspace(0.3, 2.7, 24001)
    F, share = 40e3, (0.6, 0.4)
    p = evaluate_point(case, _abt_run(case, x, np.stack([share[0] * np.full(x.size, F),
                                                         share[1] * np.full(x.size, F)], 1)),
                       curves=sc)
    assert {c.part for c in p.pinions[0].criteria} == {
        "pinion_lamella_1", "rack_tooth_lamella_1", "pinion_lamella_2", "rack_tooth_lamella_2"}
    one = lamella_case(case, 0).case  # one lamella of thickness t, the first's phase
    single = evaluate_point(one, _synthetic_run(x, np.full(x.size, F), np.zeros(x.size)))
    wide = one.replace("gear", face_width=2 * t).replace("rack", lamella_thickness=(2 * t,))
    broad = evaluate_point(wide, _synthetic_run(x, np.full(x.size, F), np.zeros(x.size)))
    for part in ("pinion", "rack_tooth"):
        ref_root = single.pinions[0].criterion(part, "root").peak
        ref_flank = single.pinions[0].criterion(part, "flank").peak
        for lam, sh in zip((1, 2), share, strict=True):
            c = p.pinions[0]
            # measured 1e-16 (constant force: the single-contact peak whatever the phase)
            assert c.criterion(f"{part}_lamella_{lam}", "root").peak == pytest.approx(
                sh * ref_root, rel=1e-12)
            assert c.criterion(f"{part}_lamella_{lam}", "flank").peak == pytest.approx(
                math.sqrt(sh) * ref_flank, rel=1e-12)
        assert broad.pinions[0].criterion(part, "root").peak == pytest.approx(
            ref_root / 2, rel=1e-12)
        assert broad.pinions[0].criterion(part, "flank").peak == pytest.approx(
            ref_flank / math.sqrt(2), rel=1e-12)


def test_abt_damage_per_lamella_and_the_governing_one(abt):
    """The more loaded lamella governs; the traffic table has a row per disc and lamella."""
    case, sc = abt
    x = np.linspace(0.3, 2.7, 24001)
    F = 80e3 * (1.0 + 0.2 * np.sin(2 * np.pi * x / 0.43))
    run = _abt_run(case, x, np.stack([0.45 * F, 0.55 * F], 1))
    line = case.replace("traffic", grade=(0.1,), grade_share=(1.0,), climbing_share=1.0)
    from rackdyn.rom.strength.life import life_from_summaries
    from rackdyn.rom.strength.summary import summarize

    res = life_from_summaries(line, [summarize(evaluate_point(line, run, curves=sc))],
                              curves=sc)
    d = res.damage.set_index(["part", "criterion"])
    for part in ("pinion", "rack_tooth"):
        for crit in ("root", "flank"):
            assert (d.loc[(f"{part}_lamella_2", crit)].damage_per_year
                    > d.loc[(f"{part}_lamella_1", crit)].damage_per_year)
    assert "_lamella_2" in res.governing["part"]


def test_abt_run_without_disc_forces_is_refused(abt):
    case, sc = abt
    x = np.linspace(0.3, 0.5, 201)
    with pytest.raises(ValueError, match="lamella_mesh_force"):
        evaluate_point(case, _synthetic_run(x, np.full(x.size, 1e4), np.zeros(x.size)),
                       curves=sc)


def test_abt_lamella_is_its_own_pair_in_its_own_frame(abt):
    """Lamella 2 of the Abt rack (teeth half a pitch ahead) under a force that varies along
    the rack gives the damage of its one-lamella case (rackdyn.meshes.rack_systems.
    lamella_case: thickness t, its frame x' = x - e) run at x' with the same force: the
    lamella's phase is where its teeth stand, not the first lamella's."""
    from rackdyn.meshes.rack_systems import lamella_case

    case, sc = abt
    x = np.linspace(0.3, 2.7, 24001)
    F = 50e3 * (1.0 + 0.5 * np.sin(2 * np.pi * x / (2 * case.gear.pitch)))  # two pitches
    abt_point = evaluate_point(case, _abt_run(case, x, np.stack([F, F], 1)), curves=sc)
    for lam in (1, 2):
        lc = lamella_case(case, lam - 1)
        one = evaluate_point(lc.case, _synthetic_run(x - lc.offset, F, np.zeros(x.size)))
        for part in ("pinion", "rack_tooth"):
            a = abt_point.pinions[0].criterion(f"{part}_lamella_{lam}", "root")
            b = one.pinions[0].criterion(part, "root")
            assert a.peak == pytest.approx(b.peak, rel=1e-12)
            assert a.unit_damage.sum() == pytest.approx(b.unit_damage.sum(), rel=1e-12)
    # the two lamellae differ: the force's two-pitch wave meets their teeth at other phases
    assert abt_point.pinions[0].criterion("rack_tooth_lamella_1", "root").unit_damage.sum() \
        != pytest.approx(
        abt_point.pinions[0].criterion("rack_tooth_lamella_2", "root").unit_damage.sum(),
        rel=1e-3)


@pytest.mark.slow
def test_descent_pushes_the_fasteners_the_same_way_as_the_climb():
    """The rack pushes the pinion uphill in both (F = m g s -/+ W > 0), so the pinion pushes
    the rack downhill and its fasteners' longitudinal force (positive forward, uphill) is
    negative on average in the braked descent as in the climb: not reversed."""
    case = default_case()
    for mode, speed in (("climb", 30 / 3.6), ("descent", 25 / 3.6)):
        c = case.replace("braking", mode=mode, event="none")
        h = simulate(c, 9e8, grade=0.25, speed=speed, duration=1.0, progress=False).histories
        fx = h["rack_fastener_longitudinal_force"].mean("time").values
        # measured -5.1 kN (climb) and -4.8 / -5.3 kN (descent) per pinion's nearest support
        assert np.all(fx < -2e3)
