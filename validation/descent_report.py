"""The report's "Descent and braking" section: a descent sweep and emergency stops.

* **Descent sweep**: steady descent, braked through the pinions, over the case's grade sweep
  at the case's speed; per grade the braking force per pinion against the hand statics
  (m g sin(theta) - W) / n_p (rackdyn.rom.vehicle.drive), the peak mesh force and its dynamic
  factor, the smallest climb-out margin and engagement depth, the flank impacts.
* **Emergency stops** from 25 and 35 km/h at the sweep's grades and at 480 permille (the
  limiting case of the steepest rack lines): per stop the peak mesh force and its dynamic
  factor over the quasi-static mesh force at full deceleration
  (rackdyn.rom.vehicle.braking.mode_statics), the smallest climb-out margin and engagement
  depth (rackdyn.rom.analysis.climb_out), the simulated stopping distance and time against
  v0^2 / 2a with the build-up time (rackdyn.rom.vehicle.braking), and on the flexible track the
  largest sleeper displacement and its irreversible part, the rack's largest displacement and
  fastener force at the pinions (rackdyn.rom.analysis.stops.braking_indices). On the flexible
  track the stops run with UIC 774-3's elastic-plastic ballast law
  (``ballast_longitudinal_law = "uic_774_3"`` with the case's resistance and u0: below the
  limit it is the linear spring, so only a sliding sleeper changes the run).
* Where the stops fall against the published field test of emergency braking on a 120
  permille rack line (sleeper displacement within 2 mm; local ballast instability reported
  above 240 permille), stated without tuning.

Cost: on the case's track (the flexible one by default); the runs of one speed form one batch
in one process (the stops of one speed and deceleration last equally long), two batches on
workers (:func:`stop_table`), short (the descent sweep
:data:`DESCENT_DURATION_S`, the stops' hold :data:`HOLD_S`), recorded every
:data:`OUTPUT_INTERVAL_S`.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case
from rackdyn.rom.analysis.stops import braking_indices, simulated_stop
from rackdyn.rom.dynamics.simulate import simulate_batch
from rackdyn.rom.vehicle.braking import mode_statics, stop_schedule

__all__ = ["FIELD_TEST", "STOP_SPEEDS_KMH", "add_descent_section", "descent_table",
           "stop_table"]

STOP_SPEEDS_KMH = (25.0, 35.0)
"""Initial speeds of the emergency stops [km/h]."""

LIMITING_GRADE = 0.48
"""The limiting case's grade tan(theta) [-] (480 permille: Pilatus)."""

DESCENT_DURATION_S = 1.0
HOLD_S = 0.5
OUTPUT_INTERVAL_S = 6e-4
"""Recorded time of the descent runs, hold after standstill of the stops [s], recording
interval [s] (peaks of 25-160 Hz mesh dynamics need no finer one)."""

FIELD_TEST = {"grade": 0.120, "sleeper_displacement_limit_m": 2e-3,
              "ballast_instability_grade": 0.240}
"""The published field test of emergency braking on a rack line: at 120 permille the
sleepers' longitudinal displacement stayed within a 2 mm threshold; local ballast instability
was reported above 240 permille."""


def _every(case: Case) -> int:
    return max(1, int(round(OUTPUT_INTERVAL_S / case.time_step)))


def descent_table(case: Case, stiffness, grades=None, speed=None,
                  workers: int = 1) -> pd.DataFrame:
    """The descent sweep (module docstring): one row per grade (tan(theta) [-]) at ``speed``
    [m/s] (defaults: the case's sweep grades and speed).

    ``workers`` > 1 runs the grades in that many batches on as many processes
    (rackdyn.rom.parallel.map_tasks); a grade's run does not depend on its batch."""
    from rackdyn.rom.parallel import map_tasks

    grades = list(case.operation.grade_sweep if grades is None else grades)
    speed = case.operation.speed if speed is None else float(speed)
    c = case.replace("braking", mode="descent", event="none")
    parts = _parts(grades, int(workers or 1))
    done: dict = {}
    map_tasks(_descent_rows, [(c, stiffness, part, speed) for part in parts],
              lambda r: done.update([r]), workers=len(parts))
    rows = [row for part in parts for row in done[part[0]]]
    return pd.DataFrame(rows).set_index("grade_permille")


def _descent_rows(c: Case, stiffness, grades, speed: float) -> tuple[float, list[dict]]:
    """The rows of :func:`descent_table` of one batch of grades (a pool task):
    (the batch's first grade, rows)."""
    results = simulate_batch(c, stiffness, grades, speed, duration=DESCENT_DURATION_S,
                             progress=False, output_every=_every(c))
    rows = []
    for g, res in zip(grades, results, strict=True):
        st = mode_statics(c, g)
        h = res.histories
        sim = float(h["mesh_tangential_force"].mean())  # over time and the pinions
        row = {"grade_permille": 1e3 * g, "braking_force_per_pinion_kN": sim / 1e3,
               "hand_statics_kN": st.pinion_tangential_force / 1e3}
        row.update(_scaled(braking_indices(c, h, abs(st.mesh_force))))
        rows.append(row)
    return grades[0], rows


def _parts(values: list, n: int) -> list[list]:
    """``values`` in ``n`` contiguous parts of sizes differing by at most one (fewer when
    there are fewer values; none empty)."""
    n = max(1, min(n, len(values)))
    size, extra = divmod(len(values), n)
    out, start = [], 0
    for i in range(n):
        end = start + size + (1 if i < extra else 0)
        out.append(values[start:end])
        start = end
    return out


def stop_table(case: Case, stiffness, grades=None, speeds_kmh=STOP_SPEEDS_KMH,
               limiting_grade: float | None = LIMITING_GRADE,
               workers: int = 1) -> pd.DataFrame:
    """The emergency stops (module docstring) of a descent from each speed [km/h] at each
    grade (default: the case's sweep grades), the field test's and ``limiting_grade``.

    Each speed's grades are one batch in one process; ``workers`` > 1 splits each speed's
    grades in two batches and runs the batches on that many processes
    (rackdyn.rom.parallel.map_tasks; a stop's run does not depend on its batch): the stops
    from the higher speed last longer, so two tasks of unequal length would leave a worker
    waiting, and the four tasks of the report's two speeds keep both cores busy."""
    from rackdyn.rom.parallel import map_tasks

    grades = list(case.operation.grade_sweep if grades is None else grades)
    for extra in (FIELD_TEST["grade"], limiting_grade):
        if extra is not None and extra not in grades:
            grades.append(extra)
    grades.sort()
    c = case.replace("braking", mode="descent", event="emergency_stop", hold_time=HOLD_S,
                     stop_set_by="deceleration")
    if c.track.model == "flexible":  # the sleepers may slide (module docstring)
        c = c.replace("track", ballast_longitudinal_law="uic_774_3")
    # on the lumped track a stop runs at [operation] lumped_variable_speed_time_step_s
    # (rackdyn.meshes.case.Case.track_time_step): stable standing still too
    speeds_kmh = list(speeds_kmh)
    workers = int(workers or 1)
    parts = _parts(grades, 2 if workers > 1 else 1)
    tasks = [(c, stiffness, part, v_kmh) for v_kmh in speeds_kmh for part in parts]
    done: dict = {}
    map_tasks(_stop_rows, tasks, lambda r: done.update([r]),
              workers=max(1, min(workers, len(tasks))))
    rows = [row for v_kmh in speeds_kmh for part in parts for row in done[(v_kmh, part[0])]]
    return pd.DataFrame(rows).set_index(["speed_kmh", "grade_permille"])


def _stop_rows(c: Case, stiffness, grades, v_kmh: float) -> tuple[tuple, list[dict]]:
    """The rows of :func:`stop_table` of one speed [km/h] and one batch of its grades (a pool
    task): ((v_kmh, the batch's first grade), rows)."""
    v0 = v_kmh / 3.6
    results = simulate_batch(c, stiffness, grades, v0, progress=False, output_every=_every(c))
    rows = []
    for g, res in zip(grades, results, strict=True):
        sched = stop_schedule(c, g, v0)
        st = mode_statics(c, g, sched.deceleration)
        sim = simulated_stop(res.histories, c.braking.event_time)
        row = {"speed_kmh": v_kmh, "grade_permille": 1e3 * g,
               "quasi_static_mesh_force_kN": abs(st.mesh_force) / 1e3}
        row.update(_scaled(braking_indices(c, res.histories, abs(st.mesh_force))))
        row.update({"stopping_distance_m": sim.distance,
                    "closed_form_distance_m": sched.stop_distance,
                    "v2_over_2a_m": v0 * v0 / (2.0 * sched.deceleration),
                    "stopping_time_s": sim.time, "closed_form_time_s": sched.stop_time})
        rows.append(row)
    return (v_kmh, grades[0]), rows


def _scaled(ind: dict) -> dict:
    """braking_indices in the report's units (kN, mm)."""
    return {"peak_mesh_force_kN": ind["peak_mesh_force_N"] / 1e3,
            "dynamic_factor": ind["dynamic_factor"],
            "min_climb_out_margin_kN": ind["min_climb_out_margin_N"] / 1e3,
            "min_engagement_depth_mm": ind["min_engagement_depth_m"] * 1e3,
            "flank_impacts": ind["flank_impacts"],
            "max_sleeper_displacement_mm": ind["max_sleeper_displacement_m"] * 1e3,
            "max_sleeper_plastic_displacement_mm":
                ind["max_sleeper_plastic_displacement_m"] * 1e3,
            "max_rack_displacement_mm": ind["max_rack_displacement_m"] * 1e3,
            "max_rack_fastener_force_kN": ind["max_rack_fastener_force_N"] / 1e3}


def field_test_statement(stops: pd.DataFrame) -> str:
    """Where the stops' largest sleeper displacements fall against the field test (module
    docstring), in plain words; empty on the lumped track."""
    u = stops["max_sleeper_displacement_mm"]
    if u.isna().all():
        return ""
    grades = stops.index.get_level_values("grade_permille")
    near = np.abs(grades - 1e3 * FIELD_TEST["grade"])
    at = u[near == near.min()]
    lim = 1e3 * FIELD_TEST["sleeper_displacement_limit_m"]
    steep = u[grades > 1e3 * FIELD_TEST["ballast_instability_grade"]]
    text = (f"Field test (emergency braking on a {1e3 * FIELD_TEST['grade']:g} permille rack "
            f"line: sleeper displacement within {lim:g} mm): at "
            f"{grades[near == near.min()][0]:g} permille rackdyn's largest sleeper "
            f"displacement is {at.max():.3g} mm, "
            f"{'within' if at.max() <= lim else 'beyond'} the threshold. ")
    if len(steep):
        slid = stops["max_sleeper_plastic_displacement_mm"][
            grades > 1e3 * FIELD_TEST["ballast_instability_grade"]].max()
        text += (f"Above {1e3 * FIELD_TEST['ballast_instability_grade']:g} permille (local "
                 f"ballast instability reported) it reaches {steep.max():.3g} mm with "
                 f"{slid:.3g} mm irreversible (UIC 774-3's law, "
                 f"{'no sleeper slides' if slid == 0 else 'sleepers slide'}): ")
        text += ("the rack bar spreads the brake force over many sleepers and the law's "
                 "loaded-track resistance holds them, so rackdyn shows no instability there; "
                 "a local one (the ballast shoulder, an unloaded or poorly kept bed, the "
                 "wheels' brake forces on the rails, which go to ground in the model) is "
                 "outside the model. " if slid == 0 else "")
    return text + "Not tuned."


def add_descent_section(page, case: Case, stiffness,
                        workers: int = 1) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Add the section to the report page (rackdyn.app.report's page: h, p, table, figure);
    returns the descent and the stop tables (their batches on ``workers`` processes)."""
    import matplotlib.pyplot as plt

    page.h("Descent and braking")
    page.p(f"Descent braked through the pinions ({case.braking.brake} brake) on the case's "
           f"{case.track.model} track; emergency stops at "
           f"{case.braking.emergency_deceleration:g} m/s^2 built up over "
           f"{case.braking.emergency_build_up_time:g} s (docs/guide/descent.md). Dynamic "
           "factor: the peak mesh force over the hand statics' quasi-static mesh force (at "
           "full deceleration for a stop). Climb-out margin: the holding force less the "
           "lift |F_t| tan(alpha + rho) (docs/theory/descent.md). Flank impacts: strikes on "
           "the reverse flank and re-contacts of the working flank after a separation. "
           "Sleeper displacement: the largest of the track window's sleepers along the "
           "track, and its irreversible part under UIC 774-3's elastic-plastic ballast law "
           "(the stops on the flexible track run with it); rack displacement and fastener "
           "force: the largest at the pinions (flexible track only). On the lumped track "
           "the stops from 35 km/h pass the rigid rack's mesh resonance (RMS 43 kN in a "
           "steady descent at 35 km/h on 250 permille against 16 kN at 25 km/h) and their "
           "dynamic factor is about 7.")
    descent = descent_table(case, stiffness, workers=workers)
    page.table(descent, "descent_sweep",
               f"Steady descent at {case.operation.speed * 3.6:g} km/h: braking force per "
               "pinion against the hand statics, peaks and climb-out", float_format="%.4g")
    stops = stop_table(case, stiffness, workers=workers)
    page.table(stops, "emergency_stops",
               "Emergency stops of a descent: peaks, climb-out, sleeper displacement, "
               "stopping distance (simulated, closed form with the build-up, v^2/2a alone) "
               "and time", float_format="%.4g")
    statement = field_test_statement(stops)
    if statement:
        page.p(statement)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for v_kmh, grp in stops.groupby(level="speed_kmh"):
        g = grp.index.get_level_values("grade_permille")
        axes[0].plot(g, grp["dynamic_factor"], "o-", label=f"stop from {v_kmh:g} km/h")
        axes[1].plot(g, grp["min_climb_out_margin_kN"], "o-", label=f"{v_kmh:g} km/h")
        axes[2].plot(g, grp["max_sleeper_displacement_mm"], "o-", label=f"{v_kmh:g} km/h")
    axes[0].plot(descent.index, descent["dynamic_factor"], "s--", label="steady descent")
    axes[1].plot(descent.index, descent["min_climb_out_margin_kN"], "s--", label="descent")
    axes[2].plot(descent.index, descent["max_sleeper_displacement_mm"], "s--",
                 label="descent")
    axes[2].axhline(1e3 * FIELD_TEST["sleeper_displacement_limit_m"], color="k", lw=0.8,
                    ls=":", label="field test threshold")
    axes[0].set(xlabel="grade [permille]", ylabel="dynamic factor [-]")
    axes[1].set(xlabel="grade [permille]", ylabel="smallest climb-out margin [kN]")
    axes[2].set(xlabel="grade [permille]", ylabel="largest sleeper displacement [mm]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    page.figure(fig, "descent_braking", "Dynamic factor of the mesh force, smallest "
                "climb-out margin and largest sleeper displacement, steady descent and "
                "emergency stops")
    worst = min(stops["min_climb_out_margin_kN"].min(), descent["min_climb_out_margin_kN"].min())
    if not math.isfinite(float(worst)) or worst <= 0.0:
        page.p("<strong>Warning:</strong> the climb-out margin is exhausted in at least one "
               "run.")
    return descent, stops
