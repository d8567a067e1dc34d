"""Strength and life in the report: stresses, the simulated dynamic factor and damage over the
report's sweeps.

The report's sweep (rackdyn.app.report) runs with ``life=True``: every operating point is
evaluated in its worker (rackdyn.rom.strength.life.evaluate_point) and kept as a life summary
(rackdyn.rom.strength.summary.PointSummary); nothing reruns here. The section
(:func:`add_strength_section`) shows

1. the root and flank stress of the most loaded tooth of pinion and rack over time at the
   case's operating point (rackdyn.rom.strength.life.stress_histories, from the kept mesh
   force and pinion position), with the stresses, limits, S_F and S_H of that point and the
   ISO factors with their clauses;
2. K_v,sim (peak and 99th percentile of the mesh force over its quasi-static value, largest
   pinion) over the grade and speed sweeps against ISO 6336-1's K_v (method B);
3. damage per year of the pinion, the rack tooth and the most-loaded rack fastener (flexible
   track) at every point of the sweeps, each point read as a line all at its grade and speed
   with the case's passages all climbing (:func:`point_damage_table`), and the part that
   governs;
4. climbing against braked descent per traffic grade (:func:`direction_table`): each part's
   damage per passage from the climbing point of the grade sweep and from a steady braked
   descent at the traffic's descent speed (``descents``: simulated by the report's
   orchestration, rackdyn.app.life.run_direction, shorter than the sweep's runs);
5. where the sweeps hold the case's [traffic] (its grades at its climbing speed): the traffic
   case's damage per year and life, climbs and descents each from their own runs
   (rackdyn.rom.strength.life.life_from_summaries).

An Abt rack is evaluated disc by disc (rackdyn.rom.strength.life, parts per lamella); how
damage moves with the rack system (Strub, Riggenbach, Abt-2, Abt-3) is in the report's "Rack
systems" section (rackdyn.validation.rack_systems_report.strength_table), from its own runs.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case

__all__ = ["PARTS", "add_strength_section", "point_damage_table", "traffic_damage_table",
           "direction_table", "dynamic_factor_table", "strength_refusal",
           "add_strength_refusal"]

#: The parts of the damage table and their labels.
PARTS = (("pinion", "pinion"), ("rack_tooth", "rack tooth"),
         ("rack_fastener", "most-loaded rack fastener"))

#: Seconds of the stress histories shown (the end of the record).
STRESS_WINDOW_S = 0.25


def strength_refusal(case: Case, sweep_discs: bool = False) -> str | None:
    """Why the strength evaluation cannot run for ``case`` (its refusal in words), or None.

    The ISO factors of the case, or of each lamella of an Abt rack
    (rackdyn.rom.strength.life.check_strength), refuse what the evaluation is not written
    for: a helical or a contact-ratio-2 mesh. An Abt rack is evaluated disc by disc, which
    needs each disc's mesh force: the report's sweeps run the pinion's total stiffness (one
    mesh per pinion), so for them (``sweep_discs`` False) an Abt rack is refused too, and its
    strength is in the section "Rack systems" (one mesh per lamella). The report then runs its
    sweeps without the evaluation and says why (:func:`add_strength_refusal`).
    """
    from rackdyn.rom.strength.life import check_strength

    try:
        check_strength(case)
    except ValueError as exc:
        return str(exc)
    if case.rack.lamellae > 1 and not sweep_discs:
        return (f"[rack] lamellae = {case.rack.lamellae}: the report's sweeps run each "
                "pinion's total mesh stiffness, not one mesh per disc; the damage of each "
                "disc and lamella is in the section \"Rack systems\" and from rackdyn life")
    return None


def add_strength_refusal(page, reason: str) -> None:
    """The section's heading and why the evaluation did not run."""
    page.h("11. Strength and life")
    page.p(f"Not evaluated for this case: {reason}.")


def _at_grade(case: Case, grade: float, climbing_share: float = 1.0) -> Case:
    """The case's traffic on a line all at one grade (tan theta), a share of the passages
    climbing (1: all)."""
    return case.replace("traffic", grade=(float(grade),), grade_share=(1.0,),
                        climbing_share=float(climbing_share))


def dynamic_factor_table(entries) -> pd.DataFrame:
    """K_v,sim (peak, P99; largest pinion) and ISO's K_v per (method, sweep, point).

    ``entries``: ``(sweep, OperatingPoint, PointSummary)`` (rackdyn.app.sweep.collect_life).
    """
    rows = []
    for sweep, pt, s in entries:
        pts = pd.DataFrame(list(s.points))
        rows.append({"method": pt.method, "sweep": sweep, "grade_permille": 1e3 * pt.grade,
                     "speed_kmh": 3.6 * pt.speed,
                     "K_v_sim_peak": pts.K_v_sim_peak.max(), "K_v_sim_p99": pts.K_v_sim_p99.max(),
                     "K_v_iso": pts.K_v_iso.max(),
                     "iso_resonance_ratio_N": pts.iso_resonance_ratio_N.iloc[0],
                     "mesh_frequency_Hz": pts.mesh_frequency_Hz.iloc[0]})
    return pd.DataFrame(rows)


def point_damage_table(case: Case, entries, curves=None) -> pd.DataFrame:
    """Damage per year of each part at every point, the line all at that point's grade.

    For each ``(sweep, OperatingPoint, PointSummary)``: the case's traffic (passages per day,
    operating days, line length) on a line all at the point's grade, every passage climbing at
    the point's speed, added up by rackdyn.rom.strength.life.life_from_summaries. Per part
    the largest damage per year over its criteria [1/year], with the criterion;
    ``governing``: the part and criterion with the largest damage per year (the shortest
    life), ``life_years`` its life.
    """
    from rackdyn.rom.strength.life import life_from_summaries, strength_curves

    sc = strength_curves(case) if curves is None else curves
    rows = []
    for sweep, pt, s in entries:
        res = life_from_summaries(_at_grade(case, s.grade), [s], curves=sc)
        d = res.damage
        row = {"method": pt.method, "sweep": sweep, "grade_permille": 1e3 * pt.grade,
               "speed_kmh": 3.6 * pt.speed}
        for part, _ in PARTS:
            sub = d[d.part == part]
            if sub.empty:
                row[f"{part}_damage_per_year"] = math.nan
                row[f"{part}_criterion"] = ""
                continue
            k = sub.damage_per_year.idxmax()
            row[f"{part}_damage_per_year"] = float(sub.damage_per_year[k])
            row[f"{part}_criterion"] = sub.criterion[k]
        g = res.governing
        row["governing"] = f"{g['part']} {g['criterion']}"
        row["life_years"] = float(g["life_years"])
        rows.append(row)
    return pd.DataFrame(rows)


def direction_table(case: Case, entries, descents, curves=None) -> pd.DataFrame:
    """Damage per passage of each part climbing and in a braked descent, per traffic grade.

    ``entries``: the sweep's ``(sweep, OperatingPoint, PointSummary)``, whose points at a
    traffic grade and the traffic's climbing speed give the climb (the first method's);
    ``descents``: PointSummary of braked descents (rackdyn.app.life.run_direction). Per grade
    and part the largest damage per passage over the part's criteria on a line all at that
    grade (the part's criterion named), and descent over climb.
    """
    from rackdyn.rom.strength.life import life_from_summaries, strength_curves
    from rackdyn.rom.strength.traffic import match_grade

    sc = strength_curves(case) if curves is None else curves
    t = case.traffic
    first = next(iter(dict.fromkeys(pt.method for _, pt, _ in entries)), None)
    rows = []
    for d in descents:
        up = [s for _, pt, s in entries if pt.method == first
              and abs(pt.speed - t.climbing_speed) < 1e-9
              and match_grade(s.grade, [d.grade]) is not None]
        if not up:
            continue
        climb = life_from_summaries(_at_grade(case, d.grade, 1.0), [up[0]], curves=sc).damage
        down = life_from_summaries(_at_grade(case, d.grade, 0.0), [], [d], curves=sc).damage
        for part, _ in PARTS:
            c, w = climb[climb.part == part], down[down.part == part]
            if c.empty or w.empty:
                continue
            kc = c.damage_per_passage_climbing.idxmax()
            kd = w.damage_per_passage_descent.idxmax()
            dc = float(c.damage_per_passage_climbing[kc])
            dd = float(w.damage_per_passage_descent[kd])
            rows.append({"grade_permille": 1e3 * d.grade, "part": part,
                         "climb_criterion": c.criterion[kc], "climb_damage_per_passage": dc,
                         "descent_criterion": w.criterion[kd],
                         "descent_damage_per_passage": dd,
                         "descent_over_climb": dd / dc if dc > 0 else math.nan})
    return pd.DataFrame(rows)


def traffic_damage_table(case: Case, entries, curves=None, descents=()
                         ) -> tuple[pd.DataFrame, list[str]]:
    """The case's [traffic] from the grade sweep of each method, where the sweep holds every
    traffic grade at the traffic's climbing speed, with the braked descents ``descents``
    (PointSummary, one per traffic grade) for the descending passages: the damage table of
    rackdyn.rom.strength.life.life_from_summaries with a first column ``method``; and the
    methods whose sweep does not hold the traffic (their reason, in words)."""
    from rackdyn.rom.strength.life import life_from_summaries, strength_curves
    from rackdyn.rom.strength.traffic import match_grade

    sc = strength_curves(case) if curves is None else curves
    t = case.traffic
    frames, missing = [], []
    descents = list(descents)
    if t.climbing_share < 1.0 and not descents:
        return pd.DataFrame(), ["every method: no braked descents for the traffic's "
                                "descending passages"]
    for method in dict.fromkeys(pt.method for _, pt, _ in entries):
        at_speed = [s for _, pt, s in entries if pt.method == method
                    and abs(pt.speed - t.climbing_speed) < 1e-9]
        have = [g for g in t.grade if any(match_grade(s.grade, [g]) is not None
                                          for s in at_speed)]
        if len(have) < len(t.grade):
            gone = [f"{1e3 * g:g}" for g in t.grade if g not in have]
            missing.append(f"{method}: no point at {', '.join(gone)} permille and "
                           f"{3.6 * t.climbing_speed:g} km/h")
            continue
        res = life_from_summaries(case, at_speed, descents if t.climbing_share < 1.0 else (),
                                  curves=sc)
        df = res.damage.copy()
        df.insert(0, "method", method)
        frames.append(df)
    return (pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()), missing


def _trend(df: pd.DataFrame, axis: str, part: str) -> str:
    """How a part's damage per year moves along a sweep, in words."""
    col = f"{part}_damage_per_year"
    sub = df[[axis, col]].dropna().sort_values(axis)
    sub = sub[sub[col] > 0]
    if len(sub) < 2:
        return "no damage"
    lo, hi = sub.iloc[0], sub.iloc[-1]
    return (f"{lo[col]:.2g} at {lo[axis]:g} to {hi[col]:.2g} per year at {hi[axis]:g} "
            f"(x {hi[col] / lo[col]:.3g})")


def add_strength_section(page, case: Case, entries, reference_histories=None,
                         descents=(), descent_duration=None) -> None:
    """Report section "11. Strength and life" (see the module docstring).

    ``entries``: ``(sweep, OperatingPoint, PointSummary)`` of the report's sweep
    (rackdyn.app.sweep.collect_life); ``reference_histories``: the kept histories (an
    xarray.Dataset with ``mesh_force`` and ``pinion_rack_position``) of the case's operating
    point for the stress figure, or None (no figure); ``descents``: PointSummary of steady
    braked descents at the traffic's grades (the first method), simulated over
    ``descent_duration`` [s] each.
    """
    import matplotlib.pyplot as plt
    from rackdyn.rom.strength.life import strength_curves, stress_histories

    page.h("11. Strength and life")
    sc = strength_curves(case)
    op = case.operation
    methods = list(dict.fromkeys(pt.method for _, pt, _ in entries))
    first = methods[0]
    page.p("Tooth root stress by ISO 6336-3:2019 method B and flank stress by ISO 6336-2:2019 "
           "(the rack as a gear of infinite radius) from the simulated mesh force of each "
           "pinion and the load sharing of the pairs in contact; rainflow cycles (ASTM "
           "E1049-85) and Palmgren-Miner damage against ISO 6336-5 S-N curves, the rack "
           "fastener bolts against EN 1993-1-9 (flexible track). Every point of the sweeps "
           "is evaluated where it is simulated; the theory is in docs/theory/strength.md. "
           "The traffic's descents are steady braked descents simulated at its grades and "
           "descent speed: the rack pushes the pinion uphill as in the climb, so they load "
           "the same working flanks, with m g sin(theta) - W instead of + W. Tooth histories "
           "are kept signed (the reverse flank bends a tooth the other way; cycles across "
           "both flanks are read with ISO 6336-3's mean stress influence factor Y_M). An Abt "
           "rack is evaluated disc by disc, each on its lamella; how damage moves with the "
           "rack system (Strub, Riggenbach, Abt) is compared where the report compares the "
           "rack systems (rackdyn report --rack-systems).")

    # 1. stresses at the case's operating point
    here = [s for sweep, pt, s in entries if pt.method == first
            and abs(pt.grade - op.grade) < 1e-9 and abs(pt.speed - op.speed) < 1e-9]
    if reference_histories is not None:
        h = stress_histories(case, reference_histories, curves=sc)
        t = h["time"].values
        sel = t >= t[-1] - STRESS_WINDOW_S
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.4), sharex=True)
        for ax, kind in zip(axes, ("root", "flank"), strict=True):
            for body, style in (("pinion", "-"), ("rack", "--")):
                v = h[f"{body}_{kind}_stress"].isel(pinion=0).values[sel] / 1e6
                ax.plot(t[sel], v, style, lw=0.9, label=f"{body} tooth")
            ax.set(xlabel="time [s]", ylabel=f"{kind} stress [MPa]")
            ax.legend(fontsize=8)
        page.figure(fig, "strength_stress_histories",
                    f"Root (ISO 6336-3) and flank (ISO 6336-2) stress of the most loaded tooth "
                    f"of the front pinion and of the rack, the last {STRESS_WINDOW_S:g} s at "
                    f"{op.grade * 1e3:g} permille and {op.speed * 3.6:g} km/h ({first})")
    if here:
        st = pd.DataFrame(list(here[0].stresses)).drop(columns=["direction", "history"])
        page.table(st.set_index(["pinion", "part", "criterion"]), "strength_stresses",
                   f"Peak stress, static and fatigue limits [MPa], the safety factors (S_F "
                   f"root, S_H flank, the bolts' ratio to their curve) and the damage per "
                   f"history at {op.grade * 1e3:g} permille and {op.speed * 3.6:g} km/h "
                   f"({first})")
    from rackdyn.rom.strength.life import factor_table

    page.table(factor_table(sc.factors).set_index(["body", "symbol"]), "strength_factors",
               "The ISO factors of the case with their units and the standard's clause")

    # 2. K_v,sim against ISO's K_v
    kv = dynamic_factor_table(entries)
    page.table(kv.set_index(["method", "sweep", "grade_permille", "speed_kmh"]),
               "strength_dynamic_factor",
               "K_v,sim (peak and 99th percentile of the mesh force over its mean, the "
               "largest pinion) against ISO 6336-1:2019's K_v (method B, 6.5) with its "
               "resonance ratio N = f_m / f_E and the mesh frequency f_m [Hz]")
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.4))
    for ax, (sweep, axis, label) in zip(axes, (("grade", "grade_permille", "grade [permille]"),
                                               ("speed", "speed_kmh", "speed [km/h]")),
                                        strict=True):
        sub = kv[kv.sweep == sweep]
        for m in methods:
            d = sub[sub.method == m].sort_values(axis)
            ax.plot(d[axis], d.K_v_sim_peak, "o-", label=f"K_v,sim peak ({m})")
            ax.plot(d[axis], d.K_v_sim_p99, "s:", label=f"K_v,sim P99 ({m})")
        d = sub[sub.method == first].sort_values(axis)
        ax.plot(d[axis], d.K_v_iso, "k--", label="ISO 6336-1 K_v")
        ax.set(xlabel=label, ylabel="dynamic factor [-]")
        ax.legend(fontsize=7)
    page.figure(fig, "strength_dynamic_factor", "K_v,sim over the grade and speed sweeps "
                "against ISO 6336-1's K_v (the standard knows only the pinion-and-drive mesh "
                "resonance; its pitch-deviation terms dominate)")
    lo, hi = kv.K_v_sim_peak.min(), kv.K_v_sim_peak.max()
    page.p(f"K_v,sim (peak) lies between {lo:.3g} and {hi:.3g} over the sweeps; ISO 6336-1's "
           f"K_v between {kv.K_v_iso.min():.3g} and {kv.K_v_iso.max():.3g} (resonance ratio "
           f"N from {kv.iso_resonance_ratio_N.min():.2f} to "
           f"{kv.iso_resonance_ratio_N.max():.2f}).")

    # 3. damage per year at each point
    dmg = point_damage_table(case, entries, sc)
    page.table(dmg.set_index(["method", "sweep", "grade_permille", "speed_kmh"]),
               "strength_damage",
               f"Damage per year [1/year] of the pinion, the rack tooth and the most-loaded "
               f"rack fastener (the largest over each part's criteria), each point read as a "
               f"line all at its grade and speed with the case's traffic "
               f"({case.traffic.passages_per_day:g} passages a day, "
               f"{case.traffic.operating_days_per_year:g} days a year), the governing part and "
               f"its life [years]")
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.4))
    for ax, (sweep, axis, label) in zip(axes, (("grade", "grade_permille", "grade [permille]"),
                                               ("speed", "speed_kmh", "speed [km/h]")),
                                        strict=True):
        d = dmg[(dmg.sweep == sweep) & (dmg.method == first)].sort_values(axis)
        for part, name in PARTS:
            v = d[f"{part}_damage_per_year"].to_numpy(float)
            v = np.where(v > 0, v, np.nan)
            if np.isfinite(v).any():
                ax.semilogy(d[axis], v, "o-", label=name)
        ax.set(xlabel=label, ylabel="damage per year [1/year]")
        ax.legend(fontsize=8)
    page.figure(fig, "strength_damage", f"Damage per year over the grade and speed sweeps "
                f"({first}; zero damage not drawn)")
    words = []
    for part, name in PARTS:
        g = dmg[(dmg.sweep == "grade") & (dmg.method == first)]
        v = dmg[(dmg.sweep == "speed") & (dmg.method == first)]
        words.append(f"{name}: with grade {_trend(g, 'grade_permille', part)}; with speed "
                     f"{_trend(v, 'speed_kmh', part)}")
    at = dmg[(dmg.method == first) & np.isclose(dmg.grade_permille, op.grade * 1e3)
             & np.isclose(dmg.speed_kmh, op.speed * 3.6)]
    gov = at.iloc[0] if not at.empty else dmg.loc[dmg.life_years.idxmin()]
    page.p(f"At {gov.grade_permille:g} permille and {gov.speed_kmh:g} km/h the {gov.governing} "
           f"governs (life {gov.life_years:.3g} years). How damage moves ({first}): "
           + "; ".join(words) + ".")

    # 4. climbing against braked descent
    descents = list(descents)
    if descents:
        dirs = direction_table(case, entries, descents, sc)
        if not dirs.empty:
            page.table(dirs.set_index(["grade_permille", "part"]), "strength_directions",
                       f"Damage per passage [-] climbing at "
                       f"{3.6 * case.traffic.climbing_speed:g} km/h ({first}, the grade "
                       f"sweep's runs) and in a steady braked descent at "
                       f"{3.6 * case.traffic.descent_speed:g} km/h (its own runs, "
                       f"{descent_duration or 0:g} s each), the largest over each part's "
                       f"criteria, a line all at the grade")
            r = dirs.descent_over_climb.replace([np.inf, -np.inf], np.nan).dropna()
            if not r.empty:
                page.p(f"The braked descent does between {r.min():.3g} and {r.max():.3g} times "
                       "the climb's damage per passage: the same flanks, a lower force "
                       "(m g sin(theta) - W) at a lower speed, with the brake's dynamics.")

    # 5. the case's traffic
    traffic, missing = traffic_damage_table(case, entries, sc, descents)
    if not traffic.empty:
        page.table(traffic.set_index(["method", "part", "criterion"]), "strength_traffic",
                   "The case's [traffic] from the grade sweep: damage per passage and per year, "
                   "life [years], damage over the design life, the design-life safety factor "
                   "(S_F, S_H) and the grade that governs a part fixed in the track")
        g = traffic[traffic.governs].iloc[0]
        page.p(f"For the case's traffic ({first if len(methods) == 1 else 'per method'}), "
               f"the {g.part} ({g.criterion}) governs: {g.damage_per_year:.3g} damage per "
               f"year, a life of {g.life_years:.3g} years.")
    if missing:
        page.p("The case's traffic is not in the sweep for " + "; ".join(missing) + ".")
