"""``rackdyn life``: strength and life of the pinions, the rack teeth and the rack fasteners
for the case's traffic.

:func:`run_life` runs the operating points the traffic case needs through the sweep runner
(:func:`rackdyn.app.sweep.run_sweep` with ``life=True``, one stiffness method; resumed or
refused like a sweep): every [traffic] grade climbing at the climbing speed (``out/sweep``)
and, when [traffic] climbing_share < 1, every grade as a steady braked descent at the descent
speed (``[braking] mode = "descent"``, event none: ``out/sweep_descent``). Each point is
evaluated in its worker and kept as a life summary; the summaries are added up with the traffic
(:func:`rackdyn.rom.strength.life.life_from_summaries`) and the tables written:

========================  ============================================================
``factors.csv``           the ISO factors: symbol, body, value, unit, standard and clause
``points.csv``            per grade and pinion: quasi-static, peak and P99 mesh force [N],
                          K_v,sim (peak, P99) and ISO 6336-1's K_v
``stresses.csv``          per grade, pinion, part and criterion: peak stress, static and
                          fatigue limit [MPa], the safety factor's symbol (S_F, S_H) and
                          its static and fatigue values, damage per history
``damage.csv``            per part and criterion: damage per passage (climbing, descent) and
                          per year, life [years], the design-life safety factor, the
                          governing grade, ``governs`` on the part with the shortest life
``notes.txt``             the governing part, where ISO is used outside its range
========================  ============================================================

A rack of several lamellae (Abt) runs one mesh per disc (:func:`disc_stiffness`), so each
disc's force is recorded and evaluated on its lamella. The descents are simulated like the
climbs (same duration and seed): they cost as much again
(``benchmarks/bench_life.py`` measures both). The tables are written as one group
(:func:`rackdyn.meshes.files.deferred_writes`): all of them or none.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

from rackdyn.meshes.case import Case, CaseError, parse_case
from rackdyn.meshes.files import atomic_write_text, deferred_writes
from rackdyn.meshes.toml_files import read_toml

__all__ = ["LIFE_TABLES", "SWEEP_DIRS", "REPORT_DESCENT_DURATION_S", "disc_stiffness",
           "load_traffic",
           "run_direction", "run_life", "traffic_points", "write_life_tables"]

#: The tables :func:`run_life` writes (CSV), by LifeResult attribute.
LIFE_TABLES = ("factors", "points", "stresses", "damage")


def load_traffic(case: Case, path: str | os.PathLike) -> Case:
    """The case with the ``[traffic]`` section of a traffic file (TOML, the case file's keys
    and units: ``passages_per_day``, ``grade_permille``, ...; keys left out keep the case's).

    Raises :class:`rackdyn.meshes.case.CaseError` naming the file, the key and what is
    allowed: a file that cannot be read, other sections than [traffic], a negative count, grade
    shares that do not sum to 1.
    """
    path = Path(path)
    data = read_toml(path, "traffic file", CaseError)
    other = sorted(k for k in data if k != "traffic")
    if other or "traffic" not in data:
        raise CaseError(f"traffic file {str(path)!r}: must hold a [traffic] section and nothing "
                        f"else (found {other or 'no [traffic]'}); the other sections belong in "
                        "the case file")
    return parse_case({"traffic": data["traffic"]}, source=f"{case.source} + {path}",
                      base=case)


def traffic_points(case: Case, method: str, direction: str = "climb"):
    """The sweep case and grades of the traffic in one direction: every [traffic] grade at the
    climbing speed (``"climb"``), or as a steady braked descent at the descent speed
    (``"descent"``: ``[braking] mode = "descent"``, no event)."""
    t = case.traffic
    if direction == "climb":
        return (case.replace("operation", speed=t.climbing_speed)
                .replace("braking", mode="climb", event="none"), list(t.grade))
    if direction == "descent":
        return (case.replace("operation", speed=t.descent_speed)
                .replace("braking", mode="descent", event="none"), list(t.grade))
    raise ValueError(f"direction = {direction!r}: must be 'climb' or 'descent'")


#: Where :func:`run_life` keeps each direction's sweep (under its ``out_dir``).
SWEEP_DIRS = {"climb": "sweep", "descent": "sweep_descent"}

#: Simulated time per descent point in the report [s] (at most the report's run duration):
#: the report's climbing points come from its own sweeps; its descents are extra runs, kept
#: short (damage is taken per metre, so a shorter record changes the sampling of the
#: irregularity, not the scale).
REPORT_DESCENT_DURATION_S = 4.0


def disc_stiffness(case: Case, method: str, progress: bool = True):
    """The dynamics' stiffness for the life runs of a rack of several lamellae: one mesh per
    disc (rackdyn.rom.contact.lamella_mesh.lamella_stiffness of the method's lamella curves,
    rackdyn.fem.lamellae.lamella_curves), so that each disc's force is recorded; None for one
    lamella (the sweep's own series of the method)."""
    if case.rack.lamellae == 1:
        return None
    import warnings

    from rackdyn.fem.lamellae import lamella_curves
    from rackdyn.rom.contact.lamella_mesh import lamella_stiffness
    from rackdyn.rom.stiffness.lamellae import lamella_series

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Sainsot's range: rackdyn stiffness reports it
        curves = lamella_curves(case, method, progress=progress)
    return lamella_stiffness(lamella_series(curves, case), case)


def run_direction(case: Case, out_dir, method: str, direction: str, *, stiffness=None,
                  duration=None, seed=None, workers: int | None = None, fresh: bool = False,
                  progress: bool = True, max_memory: float | None = None) -> list:
    """Simulate and evaluate every [traffic] grade in one direction (:func:`traffic_points`)
    through the sweep runner with ``life=True`` in ``out_dir`` (resumed or refused like a
    sweep); returns the points' life summaries
    (:class:`rackdyn.rom.strength.summary.PointSummary`), in the traffic's grade order.
    ``stiffness``: the method's series if already computed (else computed here)."""
    from .sweep import collect_life, run_sweep, sweep_points

    sweep_case, grades = traffic_points(case, method, direction)
    run_sweep(sweep_case, out_dir, [method], grades, [], duration=duration, seed=seed,
              workers=workers, progress=progress, fresh=fresh, max_memory=max_memory,
              stiffness=None if stiffness is None else {method: stiffness}, life=True)
    _, membership = sweep_points(sweep_case, [method], grades, [])
    return [s for _, _, s in collect_life(out_dir, membership)]


def run_life(case: Case, out_dir, method: str = "analytical", *, duration=None, seed=None,
             workers: int | None = None, fresh: bool = False, progress: bool = True,
             max_memory: float | None = None):
    """Simulate the traffic's operating points, evaluate strength and life, write the tables.

    Parameters
    ----------
    case : the case; its [traffic] section is the traffic (see :func:`load_traffic`)
    out_dir : output folder: the tables (:data:`LIFE_TABLES`, ``notes.txt``) and the sweeps'
        parts in ``sweep/`` (climbing) and ``sweep_descent/`` (a rerun resumes from them)
    method : stiffness method of the simulations ("analytical", "fe" or "iso")
    duration, seed : per simulation [s] (default: the case's)
    workers, fresh, max_memory : as :func:`rackdyn.app.sweep.run_sweep`

    Returns
    -------
    rackdyn.rom.strength.life.LifeResult
    """
    from rackdyn.rom.strength.life import check_strength, life_from_summaries, strength_curves
    from rackdyn.rom.strength.traffic import traffic_weights

    weights = traffic_weights(case.traffic)  # a hand-made case is checked before any work
    check_strength(case)  # and what the evaluation is not written for
    out = Path(out_dir)
    summaries = {}
    stiffness = disc_stiffness(case, method, progress)
    for direction in weights.directions():
        summaries[direction] = run_direction(
            case, out / SWEEP_DIRS[direction], method, direction, stiffness=stiffness,
            duration=duration, seed=seed, workers=workers, fresh=fresh, progress=progress,
            max_memory=max_memory)
    res = life_from_summaries(case, summaries.get("climb", []), summaries.get("descent", []),
                              curves=strength_curves(case))
    write_life_tables(res, out)
    return res


def write_life_tables(res, out_dir) -> list[Path]:
    """Write the tables of a LifeResult to ``out_dir`` as one group; returns the paths."""
    out = Path(out_dir)
    paths = [out / f"{name}.csv" for name in LIFE_TABLES] + [out / "notes.txt"]
    with deferred_writes(*paths):
        for name, path in zip(LIFE_TABLES, paths, strict=False):
            buf = io.StringIO()
            getattr(res, name).to_csv(buf, index=False, float_format="%.6g")
            atomic_write_text(path, buf.getvalue())
        gov = res.governing
        lines = [f"governing: {gov['part']} {gov['criterion']} ({gov['safety_factor']}), "
                 f"damage per year {gov['damage_per_year']:.3g}, life "
                 f"{gov['life_years']:.3g} years", *res.notes]
        atomic_write_text(paths[-1], "\n".join(lines) + "\n")
    return paths
