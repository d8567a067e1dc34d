"""Report section "Rack systems": Strub, Riggenbach, Abt-2 and Abt-3 under one vehicle and grade.

The report (rackdyn.app.report) calls :func:`add_rack_systems_section` when asked
(``rackdyn report --rack-systems``) or when the case's rack is not Strub; the default report
is unchanged without it. Kept short in runtime: the lumped track, the analytical stiffness
(one mesh per lamella for Abt, rackdyn.rom.contact.lamella_mesh), :data:`DURATION_S` per run.

Each system is the case with its ``[rack]`` and tooth keys replaced by the system's preset
(rackdyn.meshes.rack_systems.preset_values): the same vehicle, track, grade and irregularity
seed. Shown: each system's k_m(x) over a support bay and the amplitudes of its pitch orders
(rackdyn.rom.stiffness.lamellae.pitch_order_amplitudes), the mesh force RMS about the mean and
the peak over the case's speed sweep at its grade, the Abt discs' load share (the stiffness
method's over a bay, the run's mean and range), the damage per year of each part with the
governing lamella named, from the runs at the case's speed (:func:`strength_table`: the
strength evaluation of rackdyn.rom.strength.life, each Abt disc on its lamella), and the
case's own rack with typical geometric errors (rackdyn.rom.track.rack_errors) against the
ideal rack.
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case, parse_case
from rackdyn.meshes.rack_systems import preset_values
from rackdyn.rom.analysis.spectra import amplitude_spectrum
from rackdyn.rom.analysis.statistics import rms_about_mean

__all__ = ["DURATION_S", "SYSTEMS", "TYPICAL_ERRORS", "add_rack_systems_section",
           "error_comparison", "speed_sweep", "strength_table", "system_case",
           "system_stiffness"]

#: (label, [rack] system, lamellae) of the compared systems.
SYSTEMS = (("Strub", "strub", 1), ("Riggenbach", "riggenbach", 1), ("Abt-2", "abt", 2),
           ("Abt-3", "abt", 3))

#: Simulated time per run [s]: at 10 km/h the pinion crosses 9 support bays, at 35 km/h 32.
DURATION_S = 2.0

#: The joint-error case's [rack] keys (SI), the typical values of meshes/default_case.toml.
TYPICAL_ERRORS = {"joint_pitch_tolerance": 0.5e-3, "temperature_difference": 30.0,
                  "height_tolerance": 1.0e-3}


def system_case(case: Case, system: str, lamellae: int) -> Case:
    """The case with the rack of ``system`` (its preset's tooth, bar and lamella keys) on the
    lumped track; vehicle, grade, irregularity and the other keys stay the case's."""
    data = case.to_toml_dict()
    values = preset_values(system, lamellae)
    for key in ("module_mm", "pitch_mm", "face_width_mm"):
        data["gear"].pop(key, None)
    data["gear"].update(values["gear"])
    data["rack"].update(values["rack"], system=system)
    if lamellae == 1:  # one disc: no coupling to another
        data["rack"]["disc_torsional_stiffness_MN_m_per_rad"] = float("inf")
    data["track"]["model"] = "lumped"
    return parse_case(data, source=f"{case.source} with the {system} rack ({lamellae})")


def system_stiffness(case: Case):
    """(lamella curves, the dynamics' stiffness) of a case, analytical method: one series of
    the pinion's total for one lamella, one per lamella (LamellaStiffness) for several."""
    from rackdyn.fem.lamellae import lamella_curves
    from rackdyn.rom.contact.lamella_mesh import lamella_stiffness
    from rackdyn.rom.stiffness.lamellae import lamella_series
    from rackdyn.rom.stiffness.model import fit_curve

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Sainsot's range: the stiffness section reports it
        curves = lamella_curves(case, "analytical")
    if case.rack.lamellae == 1:
        return curves, fit_curve(curves.total, case)
    return curves, lamella_stiffness(lamella_series(curves, case), case)


def _runs(case: Case, stiffness, speeds, duration):
    from rackdyn.rom.dynamics.simulate import simulate_batch

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate_batch(case, stiffness, case.operation.grade, list(speeds),
                              duration=duration, progress=False)


def _force_figures(result) -> dict:
    h = result.histories
    f = h["mesh_force"].values  # (time, pinion)
    out = {"mesh_force_mean_kN": float(f.mean()) / 1e3,
           "mesh_force_rms_kN": float(rms_about_mean(f, axis=0).mean()) / 1e3,
           "mesh_force_peak_kN": float(f.max()) / 1e3}
    if "lamella_mesh_force" in h:
        lam = h["lamella_mesh_force"].values  # (time, pinion, lamella)
        total = lam.sum(axis=2, keepdims=True)
        loaded = np.broadcast_to(total > 0.0, lam.shape)  # the pinion in contact
        share = lam[loaded] / np.broadcast_to(total, lam.shape)[loaded]
        out["disc_share_min"] = float(share.min()) if share.size else float("nan")
        out["disc_share_max"] = float(share.max()) if share.size else float("nan")
    return out


def speed_sweep(case: Case, speeds=None, duration: float = DURATION_S, evaluate=None):
    """Mesh force figures of every system of :data:`SYSTEMS` over ``speeds`` [m/s] (default
    the case's sweep) at the case's grade: a table indexed by (system, speed_kmh), the
    curves {label: LamellaCurves} and the systems' cases. ``evaluate(label, case, speed,
    result)``, if given, is called with every run (e.g. :func:`strength_table`'s collector)."""
    speeds = case.operation.speed_sweep if speeds is None else speeds
    rows, curves, cases = [], {}, {}
    for label, system, n in SYSTEMS:
        c = system_case(case, system, n)
        curves[label], stiffness = system_stiffness(c)
        cases[label] = (c, stiffness)
        for v, r in zip(speeds, _runs(c, stiffness, speeds, duration), strict=True):
            rows.append({"system": label, "speed_kmh": round(3.6 * v, 6), **_force_figures(r)})
            if evaluate is not None:
                evaluate(label, c, v, r)
    table = pd.DataFrame(rows).set_index(["system", "speed_kmh"])
    return table, curves, cases


def strength_table(runs) -> pd.DataFrame:
    """Damage per year of each part of each system from one run each.

    ``runs``: {label: (system case, SimulationResult)} at one grade and speed. Each run is
    evaluated (rackdyn.rom.strength.life.evaluate_point; an Abt rack disc by disc, each on its
    lamella) and read as the case's traffic on a line all at the run's grade, every passage
    climbing (rackdyn.rom.strength.life.life_from_summaries). Per system and part (Abt: each
    pinion disc and each lamella's teeth) the largest damage per year [1/year] over its
    criteria, with the criterion, and ``governs`` on the system's part with the shortest life.
    """
    from rackdyn.rom.strength.life import evaluate_point, life_from_summaries, strength_curves
    from rackdyn.rom.strength.summary import summarize

    rows = []
    for label, (c, r) in runs.items():
        grade = float(r.metadata.get("grade", c.operation.grade))
        line = c.replace("traffic", grade=(grade,), grade_share=(1.0,), climbing_share=1.0)
        sc = strength_curves(line)
        res = life_from_summaries(line, [summarize(evaluate_point(line, r, curves=sc))],
                                  curves=sc)
        d = res.damage
        for part in dict.fromkeys(d.part):
            sub = d[d.part == part]
            k = sub.damage_per_year.idxmax()
            rows.append({"system": label, "part": part, "criterion": sub.criterion[k],
                         "damage_per_year": float(sub.damage_per_year[k]),
                         "life_years": float(sub.life_years[k]),
                         "governs": bool(d.governs[k])})
    return pd.DataFrame(rows)


def error_comparison(case: Case, stiffness, duration: float = 4.0):
    """The case's rack with :data:`TYPICAL_ERRORS` against the ideal rack at the case's grade
    and speed: (table, {"ideal": result, "with errors": result}). The case's own error keys
    are replaced by the typical ones (its ``bar_length_mm`` stays)."""
    runs = {}
    ideal = case.replace("rack", **{k: 0.0 for k in TYPICAL_ERRORS})
    for name, c in (("ideal", ideal), ("with errors", case.replace("rack", **TYPICAL_ERRORS))):
        runs[name] = _runs(c, stiffness, [case.operation.speed], duration)[0]
    table = pd.DataFrame({k: _force_figures(r) for k, r in runs.items()}).T
    table.index.name = "rack"
    return table, runs


def add_rack_systems_section(page, case: Case, speeds=None,
                             duration: float = DURATION_S) -> None:
    """Report section "Rack systems" (page: the report's page, rackdyn.app.report)."""
    import matplotlib.pyplot as plt
    from rackdyn.rom.stiffness.lamellae import pitch_order_amplitudes

    op = case.operation
    page.h("Rack systems")
    page.p(f"Strub, Riggenbach, Abt with two and with three lamellae under the case's vehicle at "
           f"{op.grade * 1e3:g} permille, each rack from its preset (docs/guide/rack_systems.md)"
           f"; the lumped track, the analytical stiffness (one mesh per lamella for Abt), "
           f"{duration:g} s per run.")
    at_speed = {}
    sweep_speeds = case.operation.speed_sweep if speeds is None else speeds
    near = min(sweep_speeds, key=lambda v: abs(v - op.speed))  # the strength table's speed

    def keep(label, c, v, r):
        if v == near:
            at_speed[label] = (c, r)

    table, curves, cases = speed_sweep(case, speeds, duration, evaluate=keep)

    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
    orders = np.arange(1, 7)
    width = 0.8 / len(curves)
    rows = {}
    for i, (label, cur) in enumerate(curves.items()):
        x = cur.position - cur.position[0]
        axes[0].plot(x * 1e3, cur.mesh_stiffness / 1e6, label=label)
        amp = pitch_order_amplitudes(cur.total, cases[label][0], len(orders))
        k0 = float(np.mean(cur.mesh_stiffness))
        rows[label] = {"k0_N_per_um": k0 / 1e6,
                       **{f"order_{n}_percent_of_k0": 100 * a / k0
                          for n, a in zip(orders, amp, strict=True)}}
        axes[1].bar(orders + (i - len(curves) / 2 + 0.5) * width, 100 * amp / k0, width,
                    label=label)
    axes[0].set(xlabel="pinion position over the bay [mm]", ylabel="k_m [N/um]")
    axes[1].set(xlabel="order n of 1/p", ylabel="amplitude [% of k_0]", yscale="log")
    for ax in axes:
        ax.legend(fontsize=8)
    page.figure(fig, "rack_systems_stiffness", "Mesh stiffness of each rack system over a "
                "support bay (analytical) and the amplitudes of its pitch orders: the "
                "stagger cancels the odd orders (Abt-2) and those not multiples of 3 (Abt-3).")
    page.table(pd.DataFrame(rows).T.rename_axis("system"), "rack_systems_orders",
               "Mean mesh stiffness and pitch-order amplitudes of each system (analytical)")

    page.table(table, "rack_systems_speed_sweep",
               f"Mesh force per pinion over the speed sweep at {op.grade * 1e3:g} permille "
               "(mean, RMS about the mean averaged over the pinions, peak; the Abt discs' "
               "smallest and largest share of their pinion's force)")
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.4))
    for label, sub in table.groupby(level="system", sort=False):
        v = sub.index.get_level_values("speed_kmh")
        axes[0].plot(v, sub["mesh_force_rms_kN"], "o-", label=label)
        axes[1].plot(v, sub["mesh_force_peak_kN"], "o-", label=label)
    axes[0].set(xlabel="speed [km/h]", ylabel="mesh force RMS [kN]")
    axes[1].set(xlabel="speed [km/h]", ylabel="mesh force peak [kN]")
    for ax in axes:
        ax.legend(fontsize=8)
    page.figure(fig, "rack_systems_speed_sweep", "Mesh force RMS and peak per system over "
                "the speed sweep (same vehicle, grade and irregularity sample).")

    fig, ax = plt.subplots(figsize=(7, 3.4))
    for label in ("Abt-2", "Abt-3"):
        cur = curves[label]
        x = (cur.position - cur.position[0]) * 1e3
        for j in range(cur.load_share.shape[1]):
            ax.plot(x, cur.load_share[:, j], label=f"{label} disc {j + 1}")
    ax.set(xlabel="pinion position over the bay [mm]", ylabel="load share F_j / F")
    ax.legend(fontsize=7, ncol=2)
    page.figure(fig, "rack_systems_load_share", "Each disc's share of its pinion's load over "
                "a bay (analytical, rigid discs): each disc's share fluctuates more than the "
                "total stiffness does.")

    from rackdyn.rom.strength.life import check_strength

    try:
        check_strength(case)
        refused = None
    except ValueError as exc:
        refused = str(exc)
    if refused is None and at_speed:
        st = strength_table(at_speed)
        page.table(st.set_index(["system", "part"]), "rack_systems_strength",
                   f"Damage per year [1/year] and life [years] of each part per system at "
                   f"{near * 3.6:g} km/h and {op.grade * 1e3:g} permille (the runs above, "
                   f"{duration:g} s each), the case's passages on a line all at that grade, "
                   f"all climbing: Abt per pinion disc and per lamella")
        words = []
        for system, sub in st.groupby("system", sort=False):
            g = sub[sub.governs]
            if not g.empty:
                g = g.iloc[0]
                words.append(f"{system}: {g.part} ({g.criterion}), {g.damage_per_year:.3g} "
                             "per year")
        page.p("Governing part per system: " + "; ".join(words) + ".")
    elif refused is not None:
        page.p(f"No strength table: {refused}.")

    label = _case_label(case) or f"{case.rack.system} ({case.rack.lamellae})"
    c0 = case.replace("track", model="lumped")  # the case's own rack, as the file gives it
    stiffness = system_stiffness(c0)[1]
    err_table, runs = error_comparison(c0, stiffness)
    page.table(err_table, "rack_systems_joint_errors",
               f"The {label} rack with typical geometric errors (joint pitch "
               f"tolerance 0.5 mm, 30 K above the laying temperature, height 1 mm) against "
               f"the ideal rack, {op.speed * 3.6:g} km/h, {op.grade * 1e3:g} permille")
    fig, ax = plt.subplots(figsize=(8, 3.4))
    bar = round(c0.rack.bar_length / c0.gear.pitch) * c0.gear.pitch
    for name, r in runs.items():
        f, a = amplitude_spectrum(r.histories["mesh_force"].sel(pinion=1).values,
                                  float(r.time[1] - r.time[0]))
        keep = f < 40.0
        ax.semilogy(f[keep], a[keep], label=name, lw=0.8)
    for n in range(1, int(40.0 * bar / op.speed) + 1):
        ax.axvline(n * op.speed / bar, color="0.7", lw=0.5, zorder=0)
    ax.set(xlabel="frequency [Hz]", ylabel="mesh force amplitude [N]")
    ax.legend(fontsize=8)
    page.figure(fig, "rack_systems_joint_errors", f"Front pinion's mesh force spectrum below "
                f"40 Hz with and without the rack's errors; grey: n v / L_bar "
                f"(L_bar = {bar:g} m).")


def _case_label(case: Case) -> str | None:
    """The label in :data:`SYSTEMS` of the case's rack (None: not among them)."""
    for label, system, lamellae in SYSTEMS:
        if system == case.rack.system and lamellae == case.rack.lamellae:
            return label
    return None
