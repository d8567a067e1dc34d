"""``rackdyn life``: strength and life of the pinions, the rack teeth and the rack fasteners
for the case's traffic.

:func:`run_life` runs the operating points the traffic case needs through the sweep runner
(:func:`rackdyn.app.sweep.run_sweep` with ``life=True``: every [traffic] grade at the
climbing speed, one stiffness method; resumed or refused like a sweep, in ``out/sweep``),
each point evaluated in its worker and kept as a life summary, then adds the summaries up with
the traffic (:func:`rackdyn.rom.strength.life.life_from_summaries`) and writes the tables:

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
``notes.txt``             where ISO is used outside its range, which histories stood in
========================  ============================================================

The time loop runs the steady climb; a traffic with descents takes each grade's climbing
history for its descent (``descent_proxy``; notes.txt says so). The tables are written as one
group (:func:`rackdyn.meshes.files.deferred_writes`): all of them or none.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

from rackdyn.meshes.case import Case, CaseError, parse_case
from rackdyn.meshes.files import atomic_write_text, deferred_writes
from rackdyn.meshes.toml_files import read_toml

__all__ = ["LIFE_TABLES", "load_traffic", "run_life", "write_life_tables"]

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


def traffic_points(case: Case, method: str):
    """The sweep case and grades of the traffic: every [traffic] grade at the climbing speed."""
    t = case.traffic
    return case.replace("operation", speed=t.climbing_speed), list(t.grade)


def run_life(case: Case, out_dir, method: str = "analytical", *, duration=None, seed=None,
             workers: int | None = None, fresh: bool = False, progress: bool = True,
             max_memory: float | None = None):
    """Simulate the traffic's operating points, evaluate strength and life, write the tables.

    Parameters
    ----------
    case : the case; its [traffic] section is the traffic (see :func:`load_traffic`)
    out_dir : output folder: the tables (:data:`LIFE_TABLES`, ``notes.txt``) and the sweep's
        parts in ``sweep/`` (a rerun resumes from them)
    method : stiffness method of the simulations ("analytical", "fe" or "iso")
    duration, seed : per simulation [s] (default: the case's)
    workers, fresh, max_memory : as :func:`rackdyn.app.sweep.run_sweep`

    Returns
    -------
    rackdyn.rom.strength.life.LifeResult
    """
    from rackdyn.rom.strength.life import life_from_summaries, strength_curves
    from rackdyn.rom.strength.tooth_factors import stress_factors
    from rackdyn.rom.strength.traffic import traffic_weights

    from .sweep import collect_life, run_sweep, sweep_points

    traffic_weights(case.traffic)  # a hand-made case is checked before any work
    stress_factors(case)  # and what the evaluation is not written for (Abt lamellae)
    sweep_case, grades = traffic_points(case, method)
    out = Path(out_dir)
    run_sweep(sweep_case, out / "sweep", [method], grades, [], duration=duration, seed=seed,
              workers=workers, progress=progress, fresh=fresh, max_memory=max_memory,
              life=True)
    _, membership = sweep_points(sweep_case, [method], grades, [])
    summaries = [s for _, _, s in collect_life(out / "sweep", membership)]
    res = life_from_summaries(case, summaries, None, curves=strength_curves(case),
                              descent_proxy=True)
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
