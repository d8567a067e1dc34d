"""The route file: a line as sections along its chainage, loaded into frozen, validated dataclasses.

A route is a TOML file (``docs/guide/route.md``); a long line may keep its sections in a CSV
file that the TOML names (``[line] sections_csv``), one row per section with the section keys
as column names, or be a bare CSV file of sections. Layout of the TOML file::

    [line]                 name, rack_system (default of rack sections), sections_csv,
                           design_adhesion_coefficient
    [schedule]             defaults of the operation schedule: speed_kmh, traction_limit_kN,
                           brake_limit_kN, acceleration_m_per_s2, deceleration_m_per_s2,
                           start_speed_kmh
    [[section]]            one per section, in the order of travel (chainage increasing)
    [[stop]]               name, at_m, dwell_s

Units
-----
As in the case file every key carries its unit in its name (``length_m``, ``grade_permille``,
``cant_mm``, ``speed_kmh``, ``brake_limit_kN``); inside rackdyn everything is SI (m, tan theta,
1/m, m/s, N, m/s^2, s). The attribute is the key without its unit suffix.

Geometry conventions (the formulas are in ``docs/theory/route.md``)
-------------------------------------------------------------------
* Chainage s [m] is the distance along the track; sections follow each other without gap or
  overlap. The vehicle runs towards increasing chainage.
* ``grade_permille``: tan theta x 1000, positive uphill in the direction of travel.
* ``vertical_curve_radius_m``: the circular vertical curve that rounds the grade change at the
  *start* of the section (from the previous section's grade). It is centred on the section
  boundary in chainage: the grade angle theta = arctan(i) varies linearly with chainage over
  R_v |theta_2 - theta_1|, half of it on each side. A grade change without one is refused.
* ``curve_radius_m`` with ``curve_direction`` ("left" / "right"): the circular curve of the
  section; absent (or ``inf``) is straight. ``cant_mm``: the outer rail's height above the
  inner one, only in a curve.
* ``transition_in_m`` / ``transition_out_m``: clothoids inside the section at its start / end,
  over which curvature and cant ramp linearly together. At a boundary with a transition on one
  side only, that transition ramps between the full values of the two sections; with a
  transition on both sides they meet at straight, uncanted track (the inflection of a reverse
  curve); with none, curvature and cant must be equal on both sides (a step is refused).
* ``traction``: ``"adhesion"`` or ``"rack"``; ``rack_system`` names the rack of a rack section
  (the case's rack systems, :data:`rackdyn.meshes.rack_systems.RACK_SYSTEMS`; default
  ``[line] rack_system``).

Validation
----------
A bad value raises :class:`RouteError` (a :class:`~rackdyn.meshes.errors.CaseError`, so the
command line exits with status 2) naming the section (its number and name), the key, the value
found and what is allowed. Refused here, from the route alone: unknown tables and keys (with
the nearest allowed name), values out of range, sections that overlap or leave a gap, a grade
step without a vertical curve, vertical curves or transitions that do not fit their section,
curvature or cant steps without a transition, cant on straight track, a rack system on an
adhesion section, stops outside the line. Checks that need the vehicle (the smallest curve the
bogie can pass, the grade the adhesion can hold at a rack entry, traction and brake limits
against the grade) are in :mod:`rackdyn.rom.route.checks`.
"""

from __future__ import annotations

import bisect
import csv
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .case import Key, _convert, _suggest, _toml_value
from .errors import CaseError
from .files import atomic_write_text
from .rack_systems import RACK_SYSTEMS
from .toml_files import read_toml

__all__ = [
    "RACK_SYSTEMS",
    "TRACTIONS",
    "Route",
    "RouteError",
    "Schedule",
    "Section",
    "Stop",
    "dumps_route",
    "load_route",
    "parse_route",
    "read_sections_csv",
    "write_route",
]

MM = 1e-3
KN = 1e3
KMH = 1.0 / 3.6

TRACTIONS: tuple[str, ...] = ("adhesion", "rack")
DIRECTIONS: tuple[str, ...] = ("left", "right")

BOUNDARY_TOLERANCE_M = 1e-6
"""Two chainages closer than this [m] are the same point (a section start against the previous
section's end): far below any surveyed chainage, far above float rounding of km-long lines."""


class RouteError(CaseError):
    """A route file that cannot be used; the message names the section, key, value and rule."""


def _k(name, unit="", scale=1.0, lo=None, hi=None, **kw) -> Key:
    return Key(name, unit, scale, lo, hi, **kw)


#: Schedule keys: defaults in [schedule], overridable per section.
SCHEDULE_KEYS: tuple[Key, ...] = (
    _k("speed_kmh", "kmh", KMH, 0.0, 200.0, lo_open=True),
    _k("traction_limit_kN", "kN", KN, 0.0, None, lo_open=True, allow_inf=True),
    _k("brake_limit_kN", "kN", KN, 0.0, None, lo_open=True, allow_inf=True),
    _k("acceleration_m_per_s2", "m_per_s2", 1.0, 0.0, 5.0, lo_open=True),
    _k("deceleration_m_per_s2", "m_per_s2", 1.0, 0.0, 5.0, lo_open=True),
)

#: Defaults of the schedule keys where neither [schedule] nor the section gives one (file units).
SCHEDULE_DEFAULTS: dict[str, float] = {
    "traction_limit_kN": math.inf,  # no limit: the drive holds the set speed
    "brake_limit_kN": math.inf,
    "acceleration_m_per_s2": 0.5,  # (typical) service acceleration of a rack railcar
    "deceleration_m_per_s2": 0.7,  # (typical) service braking of a rack railcar
}

GEOMETRY_KEYS: tuple[Key, ...] = (
    _k("start_m", "m", 1.0, -1e7, 1e7),
    _k("length_m", "m", 1.0, 0.0, 1e6, lo_open=True),
    _k("end_m", "m", 1.0, -1e7, 1e7),
    _k("grade_permille", "permille", 1e-3, -500.0, 500.0),
    _k("vertical_curve_radius_m", "m", 1.0, 10.0, None, allow_inf=True),
    _k("curve_radius_m", "m", 1.0, 10.0, None, allow_inf=True),
    _k("curve_direction", kind="str", choices=DIRECTIONS),
    _k("cant_mm", "mm", MM, 0.0, 250.0),
    _k("transition_in_m", "m", 1.0, 0.0, 1e4),
    _k("transition_out_m", "m", 1.0, 0.0, 1e4),
    _k("traction", kind="str", choices=TRACTIONS),
    _k("rack_system", kind="str", choices=RACK_SYSTEMS),
)

SECTION_KEYS: tuple[Key, ...] = GEOMETRY_KEYS + SCHEDULE_KEYS
LINE_KEYS: tuple[Key, ...] = (
    _k("rack_system", kind="str", choices=RACK_SYSTEMS),
    _k("design_adhesion_coefficient", "", 1.0, 0.0, 1.0, lo_open=True),
)
SCHEDULE_TABLE_KEYS: tuple[Key, ...] = SCHEDULE_KEYS + (
    _k("start_speed_kmh", "kmh", KMH, 0.0, 200.0),
)
STOP_KEYS: tuple[Key, ...] = (
    _k("at_m", "m", 1.0, -1e7, 1e7),
    _k("dwell_s", "s", 1.0, 0.0, 86400.0),
)

#: Free-text keys (names, file paths) of each table.
TEXT_KEYS: dict[str, tuple[str, ...]] = {
    "line": ("name", "sections_csv"), "section": ("name",), "stop": ("name",),
    "schedule": ()}
TABLES = ("line", "schedule", "section", "stop")


@dataclass(frozen=True)
class Schedule:
    """The operation schedule of one section (SI).

    Attributes
    ----------
    speed : float
        Target speed [m/s] (``speed_kmh``).
    traction_limit, brake_limit : float
        Largest tractive and brake force of the whole vehicle [N] (``inf``: no limit).
    acceleration, deceleration : float
        Service acceleration and deceleration towards a new target speed or a stop [m/s^2].
    """

    speed: float
    traction_limit: float
    brake_limit: float
    acceleration: float
    deceleration: float


@dataclass(frozen=True)
class Section:
    """One section of the line (SI; see the module docstring for the conventions).

    Attributes
    ----------
    index : int
        Position in the line, from 0.
    name : str
        The section's name (``section N`` when the file gives none).
    start, end : float
        Chainage of the section's start and end [m].
    grade : float
        tan theta [-], positive uphill in the direction of travel.
    vertical_curve_radius : float
        Radius of the vertical curve at the section's start [m] (``inf``: none, no grade change).
    curve_radius : float
        Radius of the circular curve [m] (``inf``: straight).
    curve_direction : str or None
        ``"left"`` or ``"right"`` (None on straight track).
    cant : float
        Height of the outer rail above the inner one [m] (0 on straight track).
    transition_in, transition_out : float
        Lengths of the transitions at the start and end of the section [m].
    traction : str
        ``"adhesion"`` or ``"rack"``.
    rack_system : str or None
        The rack of a rack section (None on adhesion sections).
    schedule : Schedule
        Target speed and limits.
    """

    index: int
    name: str
    start: float
    end: float
    grade: float
    vertical_curve_radius: float
    curve_radius: float
    curve_direction: str | None
    cant: float
    transition_in: float
    transition_out: float
    traction: str
    rack_system: str | None
    schedule: Schedule

    @property
    def length(self) -> float:
        """end - start [m]."""
        return self.end - self.start

    @property
    def curvature(self) -> float:
        """Signed curvature of the circular part [1/m]: + left, - right, 0 straight."""
        if math.isinf(self.curve_radius):
            return 0.0
        return (1.0 if self.curve_direction == "left" else -1.0) / self.curve_radius

    @property
    def signed_cant(self) -> float:
        """Cant with the sign of the curvature [m] (the track banks towards the curve's centre)."""
        return math.copysign(self.cant, self.curvature) if self.curvature else 0.0

    @property
    def label(self) -> str:
        """How messages name the section: ``section 3 ('rack ramp')``."""
        return _label(self.index, self.name)


@dataclass(frozen=True)
class Stop:
    """A scheduled stop: where the vehicle comes to rest [m chainage] and for how long [s]."""

    name: str
    position: float
    dwell: float


@dataclass(frozen=True)
class Route:
    """A whole line: its sections in the order of travel, the stops and the start (SI).

    Attributes
    ----------
    name : str
        The line's name.
    sections : tuple of Section
        Contiguous, chainage increasing.
    stops : tuple of Stop
        Sorted by position.
    start_speed : float
        Speed at the line's start [m/s] (0: starting from rest).
    design_adhesion : float or None
        Adhesion coefficient the adhesion sections are checked with [-] (None: the case's
        ``track.friction_coefficient``).
    default_rack_system : str
        ``[line] rack_system`` (what a rack section without its own key uses).
    source : str
        The file it was read from.
    """

    name: str
    sections: tuple[Section, ...]
    stops: tuple[Stop, ...]
    start_speed: float
    design_adhesion: float | None
    default_rack_system: str
    source: str = "<dict>"

    @property
    def start(self) -> float:
        """Chainage of the line's start [m]."""
        return self.sections[0].start

    @property
    def end(self) -> float:
        """Chainage of the line's end [m]."""
        return self.sections[-1].end

    @property
    def length(self) -> float:
        """Length of the line [m]."""
        return self.end - self.start

    def section_at(self, chainage: float) -> Section:
        """The section that holds ``chainage`` [m] (a boundary belongs to the later section;
        the line's end to the last)."""
        s = float(chainage)
        if not self.start - BOUNDARY_TOLERANCE_M <= s <= self.end + BOUNDARY_TOLERANCE_M:
            raise ValueError(f"chainage {s:g} m is outside the line ({self.start:g} to "
                             f"{self.end:g} m)")
        starts = [sec.start for sec in self.sections]
        return self.sections[max(bisect.bisect_right(starts, s) - 1, 0)]


def _label(index: int, name: str) -> str:
    return f"section {index + 1} ({name!r})"


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def _table_keys(table: str) -> tuple[Key, ...]:
    return {"line": LINE_KEYS, "schedule": SCHEDULE_TABLE_KEYS, "section": SECTION_KEYS,
            "stop": STOP_KEYS}[table]


def _check_keys(where: str, table: str, given: Mapping[str, Any]) -> None:
    names = [k.name for k in _table_keys(table)] + list(TEXT_KEYS[table])
    for name in given:
        if name not in names:
            raise RouteError(f"unknown key [{where}] {name}{_suggest(name, names)}; allowed "
                             f"keys: {', '.join(names)}")


def _values(where: str, table: str, given: Mapping[str, Any]) -> dict[str, Any]:
    """Check and convert the keys given in one table: file key name -> SI value."""
    _check_keys(where, table, given)
    out: dict[str, Any] = {}
    for key in _table_keys(table):
        if key.name in given:
            try:
                out[key.name] = _convert(where, key, given[key.name])
            except RouteError:
                raise
            except CaseError as exc:  # the case's value checks, raised as the route's error
                raise RouteError(str(exc)) from None
    for name in TEXT_KEYS[table]:
        if name in given:
            if not isinstance(given[name], str):
                raise RouteError(f"[{where}] {name} = {given[name]!r}: must be text")
            out[name] = given[name]
    return out


def _si(keys: Sequence[Key], name: str, file_value: Any) -> Any:
    key = next(k for k in keys if k.name == name)
    return file_value * key.scale if key.kind == "float" and not math.isinf(file_value) \
        else file_value


def parse_route(data: Mapping[str, Any], source: str = "<dict>",
                base_dir: str | os.PathLike | None = None) -> Route:
    """Build a validated :class:`Route` from TOML data (``[[section]]`` as a list of tables).

    ``base_dir`` is the folder a relative ``[line] sections_csv`` is read from (the TOML
    file's folder; default the working directory).
    """
    for table in data:
        if table not in TABLES:
            raise RouteError(f"unknown table [{table}]{_suggest(table, list(TABLES))}; allowed "
                             f"tables: [line], [schedule], [[section]], [[stop]]")
    line_raw = data.get("line", {})
    sched_raw = data.get("schedule", {})
    for table, raw in (("line", line_raw), ("schedule", sched_raw)):
        if not isinstance(raw, Mapping):
            raise RouteError(f"[{table}] must be a table of keys, got {raw!r}")
    line = _values("line", "line", line_raw)
    sched = _values("schedule", "schedule", sched_raw)
    rows = data.get("section")
    if "sections_csv" in line:
        if rows is not None:
            raise RouteError("[line] sections_csv and [[section]] tables are both given; "
                             "allowed: one of the two")
        path = Path(line["sections_csv"])
        if not path.is_absolute():
            path = Path(base_dir or ".") / path
        rows = read_sections_csv(path)
    if not isinstance(rows, list) or not rows or not all(isinstance(r, Mapping) for r in rows):
        raise RouteError("the route has no sections; allowed: one [[section]] table per "
                         "section (or [line] sections_csv naming a CSV file of them)")
    stops_raw = data.get("stop", [])
    if not isinstance(stops_raw, list) or not all(isinstance(r, Mapping) for r in stops_raw):
        raise RouteError("[[stop]] must be an array of tables (one [[stop]] per stop)")
    default_rack = line.get("rack_system", "strub")
    sections = _sections(rows, sched, default_rack)
    _check_profile(sections)
    stops = _stops(stops_raw, sections)
    return Route(
        name=line.get("name", "route"),
        sections=tuple(sections), stops=tuple(stops),
        start_speed=sched.get("start_speed_kmh", 0.0),
        design_adhesion=line.get("design_adhesion_coefficient"),
        default_rack_system=default_rack, source=source,
    )


def _schedule(where: str, given: dict, defaults: dict) -> Schedule:
    values = {}
    for key in SCHEDULE_KEYS:
        if key.name in given:
            values[key.attr] = given[key.name]
        elif key.name in defaults:
            values[key.attr] = defaults[key.name]
        elif key.name in SCHEDULE_DEFAULTS:
            values[key.attr] = _si(SCHEDULE_KEYS, key.name, SCHEDULE_DEFAULTS[key.name])
        else:
            raise RouteError(f"[{where}] {key.name} is missing (and [schedule] gives no "
                             f"default); must be {key.allowed()}")
    return Schedule(**values)


def _sections(rows: list[Mapping], sched: dict, default_rack: str) -> list[Section]:
    sections: list[Section] = []
    for i, row in enumerate(rows):
        name = row.get("name", f"section {i + 1}")
        where = _label(i, str(name))
        v = _values(where, "section", row)
        name = v.get("name", name)
        prev_end = sections[-1].end if sections else 0.0
        start = v.get("start_m", prev_end)
        if sections and abs(start - prev_end) > BOUNDARY_TOLERANCE_M:
            prev = sections[-1]
            what = (f"overlaps {prev.label}, which ends at {prev_end:g} m" if start < prev_end
                    else f"leaves a gap of {start - prev_end:g} m after {prev.label}, which "
                         f"ends at {prev_end:g} m")
            raise RouteError(f"[{where}] start_m = {start:g} {what}; allowed: start_m = "
                             f"{prev_end:g} (sections follow each other in the order of travel)")
        start = prev_end if sections else start
        if ("length_m" in v) == ("end_m" in v):
            raise RouteError(f"[{where}] gives {'both' if 'length_m' in v else 'neither'} "
                             "length_m and end_m; allowed: exactly one of the two")
        end = start + v["length_m"] if "length_m" in v else v["end_m"]
        if end <= start + BOUNDARY_TOLERANCE_M:
            raise RouteError(f"[{where}] end_m = {end:g} is not after the section's start at "
                             f"{start:g} m; allowed: end_m > start")
        for key in ("grade_permille", "traction"):
            if key not in v:
                allowed = next(k for k in SECTION_KEYS if k.name == key).allowed()
                raise RouteError(f"[{where}] {key} is missing; must be {allowed}")
        radius = v.get("curve_radius_m", math.inf)
        direction = v.get("curve_direction")
        if math.isinf(radius) and direction is not None:
            raise RouteError(f"[{where}] curve_direction = {direction!r} is given on straight "
                             "track; allowed: only with curve_radius_m")
        if not math.isinf(radius) and direction is None:
            raise RouteError(f"[{where}] curve_radius_m = {radius:g} needs curve_direction; "
                             "must be one of 'left', 'right'")
        cant = v.get("cant_mm", 0.0)
        if cant > 0.0 and math.isinf(radius):
            raise RouteError(f"[{where}] cant_mm = {cant / MM:g} is given on straight track; "
                             "allowed: cant only in a curve (curve_radius_m)")
        t_in, t_out = v.get("transition_in_m", 0.0), v.get("transition_out_m", 0.0)
        if t_in + t_out > end - start + BOUNDARY_TOLERANCE_M:
            raise RouteError(f"[{where}] transition_in_m = {t_in:g} + transition_out_m = "
                             f"{t_out:g} exceed the section's length {end - start:g} m; "
                             "allowed: together at most the length")
        traction = v["traction"]
        if traction == "adhesion" and "rack_system" in v:
            raise RouteError(f"[{where}] rack_system = {v['rack_system']!r} is given on an "
                             "adhesion section; allowed: only with traction = 'rack'")
        sections.append(Section(
            index=i, name=str(name), start=start, end=end, grade=v["grade_permille"],
            vertical_curve_radius=v.get("vertical_curve_radius_m", math.inf),
            curve_radius=radius, curve_direction=direction, cant=cant,
            transition_in=t_in, transition_out=t_out, traction=traction,
            rack_system=v.get("rack_system", default_rack) if traction == "rack" else None,
            schedule=_schedule(where, v, sched),
        ))
    return sections


def vertical_curve_length(previous: Section, section: Section) -> float:
    """Length of the vertical curve at ``section``'s start [m]: R_v |arctan i_2 - arctan i_1|
    (0 without a grade change)."""
    if previous.grade == section.grade:
        return 0.0
    return section.vertical_curve_radius * abs(math.atan(section.grade) - math.atan(previous.grade))


def _check_profile(sections: list[Section]) -> None:
    """Grade steps, vertical curves and transitions that fit, continuous curvature and cant."""
    first = sections[0]
    if not math.isinf(first.vertical_curve_radius):
        raise RouteError(f"[{first.label}] vertical_curve_radius_m = "
                         f"{first.vertical_curve_radius:g} is given on the first section; "
                         "allowed: only where the grade changes from the previous section")
    half = [0.0] * (len(sections) + 1)  # half vertical-curve length at each boundary
    for k in range(1, len(sections)):
        prev, sec = sections[k - 1], sections[k]
        if prev.grade != sec.grade and math.isinf(sec.vertical_curve_radius):
            raise RouteError(
                f"[{sec.label}] grade_permille = {1e3 * sec.grade:g} changes from "
                f"{1e3 * prev.grade:g} of {prev.label} without a vertical curve; allowed: a "
                "vertical_curve_radius_m on this section (the curve rounding the change)")
        if prev.grade == sec.grade and not math.isinf(sec.vertical_curve_radius):
            raise RouteError(
                f"[{sec.label}] vertical_curve_radius_m = {sec.vertical_curve_radius:g} is given "
                f"where the grade does not change ({1e3 * sec.grade:g} permille as {prev.label}); "
                "allowed: only at a grade change")
        half[k] = 0.5 * vertical_curve_length(prev, sec)
    for k, sec in enumerate(sections):
        if half[k] + half[k + 1] > sec.length + BOUNDARY_TOLERANCE_M:
            raise RouteError(
                f"[{sec.label}] the vertical curves do not fit the section's length "
                f"{sec.length:g} m: {half[k]:g} m of the curve at its start and {half[k + 1]:g} m "
                "of the curve at its end lie in it; allowed: together at most the length (a "
                "smaller vertical_curve_radius_m or a longer section)")
    for k in range(1, len(sections)):
        prev, sec = sections[k - 1], sections[k]
        if prev.transition_out == 0.0 and sec.transition_in == 0.0:
            if prev.curvature != sec.curvature:
                raise RouteError(
                    f"[{sec.label}] the curvature steps from {_curve(prev)} of {prev.label} to "
                    f"{_curve(sec)} without a transition; allowed: transition_in_m on this "
                    "section or transition_out_m on the previous one")
            if prev.signed_cant != sec.signed_cant:
                raise RouteError(
                    f"[{sec.label}] the cant steps from {prev.cant / MM:g} mm of {prev.label} "
                    f"to {sec.cant / MM:g} mm without a transition; allowed: transition_in_m on "
                    "this section or transition_out_m on the previous one")


def _curve(sec: Section) -> str:
    if math.isinf(sec.curve_radius):
        return "straight track"
    return f"a {sec.curve_radius:g} m {sec.curve_direction} curve"


def _stops(rows: list[Mapping], sections: list[Section]) -> list[Stop]:
    start, end = sections[0].start, sections[-1].end
    stops = []
    for i, row in enumerate(rows):
        where = f"stop {i + 1}" + (f" ({row['name']!r})" if "name" in row else "")
        v = _values(where, "stop", row)
        for key in STOP_KEYS:
            if key.name not in v:
                raise RouteError(f"[{where}] {key.name} is missing; must be {key.allowed()}")
        at = v["at_m"]
        if not start - BOUNDARY_TOLERANCE_M <= at <= end + BOUNDARY_TOLERANCE_M:
            raise RouteError(f"[{where}] at_m = {at:g} is outside the line; allowed: "
                             f"{start:g} to {end:g} m")
        stops.append(Stop(name=v.get("name", f"stop {i + 1}"), position=at, dwell=v["dwell_s"]))
    stops.sort(key=lambda s: s.position)
    for a, b in zip(stops, stops[1:], strict=False):
        if b.position - a.position <= BOUNDARY_TOLERANCE_M:
            raise RouteError(f"[stop {b.name!r}] at_m = {b.position:g} repeats the stop "
                             f"{a.name!r}; allowed: one stop per place")
    return stops


def _cell(text: str) -> Any:
    text = text.strip()
    if text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_sections_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of a CSV file of sections: one row per section, the section keys as column
    names (units in the names, as in the TOML file); an empty cell leaves the key out."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            names = [k.name for k in SECTION_KEYS] + list(TEXT_KEYS["section"])
            for col in reader.fieldnames or []:
                if col.strip() not in names:
                    raise RouteError(f"CSV file {str(path)!r}: unknown column {col!r}"
                                     f"{_suggest(col.strip(), names)}; allowed columns: "
                                     f"{', '.join(names)}")
            rows = []
            for row in reader:
                cells = {k.strip(): _cell(v or "") for k, v in row.items() if k is not None}
                if None in row:
                    raise RouteError(f"CSV file {str(path)!r}, line {reader.line_num}: more "
                                     "cells than columns")
                cells = {k: v for k, v in cells.items() if v is not None}
                if "name" in cells:
                    cells["name"] = str(cells["name"])
                rows.append(cells)
    except FileNotFoundError:
        raise RouteError(f"CSV file of sections {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RouteError(f"CSV file of sections {str(path)!r} cannot be read: {exc}") from None
    return rows


def load_route(path: str | os.PathLike) -> Route:
    """Load and validate a route file: TOML, or a bare CSV file of sections (``.csv``)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        return parse_route({"section": read_sections_csv(path)}, source=str(path),
                           base_dir=path.parent)
    data = read_toml(path, "route file", RouteError)
    return parse_route(data, source=str(path), base_dir=path.parent)


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------
def _file(keys: Sequence[Key], name: str, si: float) -> float:
    key = next(k for k in keys if k.name == name)
    return si if math.isinf(si) else round(si / key.scale, 12)


def to_toml_data(route: Route) -> dict[str, Any]:
    """The route as file values (the units of the key names), every section written in full."""
    sections = []
    for sec in route.sections:
        row: dict[str, Any] = {
            "name": sec.name, "start_m": _file(SECTION_KEYS, "start_m", sec.start),
            "length_m": _file(SECTION_KEYS, "length_m", sec.length),
            "grade_permille": _file(SECTION_KEYS, "grade_permille", sec.grade)}
        if not math.isinf(sec.vertical_curve_radius):
            row["vertical_curve_radius_m"] = sec.vertical_curve_radius
        if not math.isinf(sec.curve_radius):
            row["curve_radius_m"] = sec.curve_radius
            row["curve_direction"] = sec.curve_direction
            row["cant_mm"] = _file(SECTION_KEYS, "cant_mm", sec.cant)
        row["transition_in_m"] = sec.transition_in
        row["transition_out_m"] = sec.transition_out
        row["traction"] = sec.traction
        if sec.rack_system is not None:
            row["rack_system"] = sec.rack_system
        for key in SCHEDULE_KEYS:
            row[key.name] = _file(SCHEDULE_KEYS, key.name, getattr(sec.schedule, key.attr))
        sections.append(row)
    line: dict[str, Any] = {"name": route.name, "rack_system": route.default_rack_system}
    if route.design_adhesion is not None:
        line["design_adhesion_coefficient"] = route.design_adhesion
    return {
        "line": line,
        "schedule": {"start_speed_kmh": _file(SCHEDULE_TABLE_KEYS, "start_speed_kmh",
                                              route.start_speed)},
        "section": sections,
        "stop": [{"name": s.name, "at_m": s.position, "dwell_s": s.dwell} for s in route.stops],
    }


def dumps_route(route: Route) -> str:
    """The route as TOML text (reads back to an equal :class:`Route`)."""
    data = to_toml_data(route)
    lines = ["# rackdyn route file (written by rackdyn)", ""]
    for table in ("line", "schedule"):
        lines.append(f"[{table}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in data[table].items())
        lines.append("")
    for table in ("section", "stop"):
        for row in data[table]:
            lines.append(f"[[{table}]]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in row.items())
            lines.append("")
    return "\n".join(lines)


def write_route(route: Route, path: str | os.PathLike) -> None:
    """Write a route as a TOML file, atomically (:func:`rackdyn.meshes.files.atomic_write_text`)."""
    atomic_write_text(path, dumps_route(route))
