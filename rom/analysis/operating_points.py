"""Operating points simulated as one batch and summarised by the indices of a run, as tidy
rows: the one run function of the sweeps, the design studies and the ROM error run.

An :class:`OperatingPoint` is (stiffness method, grade tan(theta) [-], speed [m/s]);
:func:`run_points` simulates points of one stiffness as an array batch
(:func:`rackdyn.rom.dynamics.simulate.simulate_batch`) and summarises each run with
:func:`rackdyn.rom.analysis.indices.simulation_indices`: one row per quantity with its value
and unit, and the point's method, grade [permille] and speed [km/h] in front.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd
from rackdyn.meshes.case import Case

__all__ = ["OperatingPoint", "run_points", "sweep_points"]


@dataclass(frozen=True)
class OperatingPoint:
    """One simulation of a sweep (SI: grade tan(theta), speed m/s)."""

    method: str
    grade: float
    speed: float

    @property
    def key(self) -> str:
        return f"{self.method}_g{self.grade * 1e3:07.2f}_v{self.speed * 3.6:06.2f}"


def run_points(case: Case, stiffness, points, duration=None, seed=None,
               keep_histories=(), *, evaluate=None, extra_channels=()) -> list[tuple]:
    """Simulate operating points of one method as one batch
    (rackdyn.rom.dynamics.simulate.simulate_batch).

    Returns, per point, its tidy rows and (for points in ``keep_histories``) its
    :class:`rackdyn.rom.dynamics.simulate.SimulationResult` (else None). ``evaluate``: a
    function ``(point, result) -> value`` called on every point's result before it is
    dropped (e.g. the strength evaluation, rackdyn.rom.strength); with it each entry is
    ``(rows, result or None, value)``. ``extra_channels``: variables recorded beside the
    indices' (what ``evaluate`` reads) when no history is kept whole.
    """
    from rackdyn.rom.analysis.indices import INDEX_VARIABLES, simulation_indices
    from rackdyn.rom.dynamics.simulate import simulate_batch

    # a batch without kept histories records only what the indices read (a third of the
    # channels: recording and summary cost follow the channel count)
    keep = any(p in keep_histories for p in points)
    results = simulate_batch(case, stiffness, [p.grade for p in points],
                             [p.speed for p in points], duration=duration, seed=seed,
                             progress=False,
                             channels=None if keep else tuple(dict.fromkeys(
                                 INDEX_VARIABLES + tuple(extra_channels))))
    out = []
    for point, res in zip(points, results, strict=True):
        rows = simulation_indices(res.histories, case, point.grade, point.speed)
        df = pd.DataFrame(rows, columns=["quantity", "value", "unit"])
        df.insert(0, "speed_kmh", point.speed * 3.6)
        df.insert(0, "grade_permille", point.grade * 1e3)
        df.insert(0, "method", point.method)
        kept = res if point in keep_histories else None
        out.append((df, kept) if evaluate is None else (df, kept, evaluate(point, res)))
    return out


def sweep_points(case: Case, methods, grades=None, speeds=None):
    """Operating points of both sweeps and the sweep(s) each belongs to.

    Returns (points, membership) with membership a list of (sweep name, point) pairs: the
    grade sweep at the case speed and the speed sweep at the case grade.
    """
    op = case.operation
    grades = op.grade_sweep if grades is None else tuple(grades)
    speeds = op.speed_sweep if speeds is None else tuple(speeds)
    membership = []
    from rackdyn.fem.methods import METHODS

    for m in methods:
        if m not in METHODS:
            raise ValueError(f"method {m!r}: must be one of {', '.join(METHODS)}")
        membership += [("grade", OperatingPoint(m, g, op.speed)) for g in grades]
        membership += [("speed", OperatingPoint(m, op.grade, v)) for v in speeds]
    points = list(dict.fromkeys(p for _, p in membership))
    return points, membership
