"""A point's strength evaluation reduced to what the traffic sums need: the life summary a
sweep keeps per operating point instead of its histories.

:func:`summarize` turns a :class:`~rackdyn.rom.strength.life.PointStrength` (thousands of
cycles and engagements per criterion) into a :class:`PointSummary`: per pinion and criterion
the damage of every pinion tooth (the pinion travels the line, its teeth are summed per
tooth), the mean and largest damage of a complete unit (a rack tooth engagement, a fastener
passage), the peak stress, and the cycle spectrum in log classes
(:func:`~rackdyn.rom.strength.damage.cycle_classes`, 100 a decade, each at its upper edge)
for the design-life safety factor; and the point's rows of the ``points`` and ``stresses``
tables. :func:`rackdyn.rom.strength.life.life_from_summaries` adds summaries up with the
traffic case; :func:`rackdyn.rom.strength.life.life` goes through the same summaries, so a
life from histories and one from a sweep's parts are the same sums.

A summary is a few tens of kB as JSON (:meth:`PointSummary.to_json`,
:meth:`PointSummary.from_json`), numbers to 9 significant digits.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from .damage import cycle_classes

__all__ = ["CriterionSummary", "PointSummary", "summarize", "point_rows", "safety_symbol"]

MPA = 1e6

#: The safety factor's symbol of each criterion (ISO 6336-3 S_F for the root, ISO 6336-2 S_H
#: for the flank; the bolts' ratio of the EN 1993-1-9 curve's stress to the peak).
SAFETY_SYMBOLS = {"root": "S_F", "flank": "S_H", "tension": "S_bolt_tension",
                  "shear": "S_bolt_shear"}


def safety_symbol(criterion: str) -> str:
    return SAFETY_SYMBOLS[criterion]


@dataclass(frozen=True)
class CriterionSummary:
    """One pinion's criterion of one point, reduced.

    Attributes
    ----------
    pinion : pinion label of the histories
    part, criterion : as :class:`~rackdyn.rom.strength.life.Criterion`
    unit_damage : (z,) - -- damage of each pinion tooth over the history (the pinion's
        criteria; empty for the rack tooth and the fasteners)
    mean_damage, max_damage : - -- mean and largest damage of a complete unit
    peak : Pa -- largest stress of the history
    units : - -- over how many units the cycles spread
    spectrum_range : Pa -- upper edges of the cycle classes
    spectrum_count : cycles -- cycles of the history in each class
    """

    pinion: int
    part: str
    criterion: str
    unit_damage: np.ndarray
    mean_damage: float
    max_damage: float
    peak: float
    units: int
    spectrum_range: np.ndarray
    spectrum_count: np.ndarray


@dataclass(frozen=True)
class PointSummary:
    """What the traffic sums need of one operating point (see the module docstring).

    grade : - (tan theta); speed : m/s; direction : "climb" or "descent"; duration : s;
    distance : m; source : which history; pinions : pinion labels;
    points, stresses : the point's rows of the life tables; criteria : CriterionSummary's
    """

    grade: float
    speed: float
    direction: str
    duration: float
    distance: float
    source: str
    pinions: tuple[int, ...]
    points: tuple[dict, ...]
    stresses: tuple[dict, ...]
    criteria: tuple[CriterionSummary, ...]

    def criterion(self, pinion: int, part: str, criterion: str) -> CriterionSummary:
        for c in self.criteria:
            if c.pinion == pinion and c.part == part and c.criterion == criterion:
                return c
        raise KeyError(f"no criterion {part}/{criterion} for pinion {pinion}")

    def has(self, pinion: int, part: str, criterion: str) -> bool:
        return any(c.pinion == pinion and c.part == part and c.criterion == criterion
                   for c in self.criteria)

    def parts(self) -> list[tuple[str, str]]:
        """(part, criterion) pairs in their order of first appearance."""
        return list(dict.fromkeys((c.part, c.criterion) for c in self.criteria))

    def to_json(self) -> str:
        def arr(a):
            return [float(f"{v:.9g}") for v in np.asarray(a, float)]

        data = {k: getattr(self, k) for k in ("grade", "speed", "direction", "duration",
                                               "distance", "source")}
        data["pinions"] = list(self.pinions)
        data["points"], data["stresses"] = list(self.points), list(self.stresses)
        data["criteria"] = [
            {"pinion": c.pinion, "part": c.part, "criterion": c.criterion,
             "unit_damage": arr(c.unit_damage), "mean_damage": c.mean_damage,
             "max_damage": c.max_damage, "peak": c.peak, "units": c.units,
             "spectrum_range": arr(c.spectrum_range), "spectrum_count": arr(c.spectrum_count)}
            for c in self.criteria]
        return json.dumps(data, indent=None, separators=(",", ":"), default=_plain)

    @classmethod
    def from_json(cls, text: str) -> PointSummary:
        d = json.loads(text)
        crit = tuple(CriterionSummary(
            int(c["pinion"]), c["part"], c["criterion"], np.asarray(c["unit_damage"], float),
            float(c["mean_damage"]), float(c["max_damage"]), float(c["peak"]), int(c["units"]),
            np.asarray(c["spectrum_range"], float), np.asarray(c["spectrum_count"], float))
            for c in d["criteria"])
        return cls(float(d["grade"]), float(d["speed"]), d["direction"], float(d["duration"]),
                   float(d["distance"]), d["source"], tuple(int(j) for j in d["pinions"]),
                   tuple(d["points"]), tuple(d["stresses"]), crit)


def _plain(value):
    """numpy scalars as Python numbers for json."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def point_rows(p) -> tuple[list[dict], list[dict]]:
    """The rows of one :class:`~rackdyn.rom.strength.life.PointStrength` in the ``points``
    table (dynamic factors, N and -) and the ``stresses`` table (MPa, safety factors -)."""
    prow, srow = [], []
    base = {"grade_permille": 1e3 * p.grade, "speed_kmh": 3.6 * p.speed,
            "direction": p.direction, "history": p.source}
    for pin in p.pinions:
        d, iso = pin.dynamic, pin.iso
        prow.append({**base, "pinion": pin.index,
                     "quasi_static_mesh_force_N": d.quasi_static, "peak_mesh_force_N": d.peak,
                     "p99_mesh_force_N": d.p99, "K_v_sim_peak": d.peak_factor,
                     "K_v_sim_p99": d.p99_factor, "K_v_iso": iso.K_v,
                     "iso_resonance_ratio_N": iso.resonance_ratio,
                     "iso_resonance_frequency_Hz": iso.resonance_frequency,
                     "mesh_frequency_Hz": iso.mesh_frequency, "iso_range": iso.range})
        for c in pin.criteria:
            static = c.curve.stress[0] if c.curve.above == "static" else math.nan
            fatigue = c.curve.stress[1]
            srow.append({**base, "pinion": pin.index, "part": c.part, "criterion": c.criterion,
                         "peak_stress_MPa": c.peak / MPA,
                         "static_limit_MPa": static / MPA, "fatigue_limit_MPa": fatigue / MPA,
                         "safety_factor": safety_symbol(c.criterion),
                         "safety_static": static / c.peak if c.peak > 0 else math.inf,
                         "safety_fatigue": fatigue / c.peak if c.peak > 0 else math.inf,
                         "units": c.units, "mean_unit_damage_per_history": c.mean_damage,
                         "max_unit_damage_per_history": c.max_damage,
                         "curve": c.curve.name})
    return prow, srow


def summarize(p) -> PointSummary:
    """The :class:`PointSummary` of a :class:`~rackdyn.rom.strength.life.PointStrength`."""
    prow, srow = point_rows(p)
    crit = []
    for pin in p.pinions:
        for c in pin.criteria:
            r, n = cycle_classes(c.ranges, c.counts)
            crit.append(CriterionSummary(
                pin.index, c.part, c.criterion,
                np.asarray(c.unit_damage, float) if c.part.startswith("pinion")
                else np.zeros(0),
                c.mean_damage, c.max_damage, float(c.peak), int(c.units), r, n))
    return PointSummary(p.grade, p.speed, p.direction, p.duration, p.distance, p.source,
                        tuple(pin.index for pin in p.pinions), tuple(prow), tuple(srow),
                        tuple(crit))
