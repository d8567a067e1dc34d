"""A line end to end, section after section: ``rackdyn route ROUTE.toml --out DIR``.

:func:`run_route` checks a route against the case's vehicle
(:func:`rackdyn.rom.route.checks.check_route`: overlapping sections, grade steps without a
vertical curve, curves tighter than the bogie passes, rack entries onto grades the adhesion
cannot hold, ... are refused naming the section) and then runs the vehicle along it **section
by section**.

What is run, exactly
--------------------
* Each section is **one run** of :func:`rackdyn.rom.dynamics.simulate.simulate_batch` on the
  case's track model (the flexible track by default), at the section's constant grade (its
  ``grade_permille``) and its schedule's target speed, made from the inputs
  :func:`section_run` puts together (the one place a section's run inputs are made:
  :func:`section_run_case` sets the traction and the mode): uphill and level sections climb
  (``braking.mode = "climb"``), **downhill sections run in the descent mode** (braked through
  the pinions on rack), with the climb-out margin per rack section
  (:func:`rackdyn.rom.analysis.stops.braking_indices`).
* **Continuity**: a section continues from the previous section's final state
  (:class:`rackdyn.rom.dynamics.simulate.RunState`: the vehicle's state row and the flexible
  track window's state), without statics or settling time, at the track position where the
  previous run ended (``position0``: the same irregular track goes on, the rack's teeth in
  phase). Each run covers a whole number of rack segments (:func:`run_length`; the flexible
  window follows the vehicle by whole segments and is kept window-local, so its state fits
  the next run), the nearest to the section's end; the next run starts where the last ended.
  Not carried: the two-step integrator's previous acceleration (its restart gives a small
  transient, docs/theory/route.md). A chain restarts from the statics, on its own stretch of
  track (seed + k for a chain starting at section index k), where the traction changes
  (adhesion and rack have other degrees of freedom) or the model's direction of travel does
  (climb and descent: the model's x points uphill) (:func:`continues_from`); curves do not
  break a chain (their transitions run, below). The first
  section is the very run ``rackdyn simulate --grade G --speed V --duration T --seed S``
  makes (tests/test_cli_route.py).
* **Vertical curves and transitions run.** A section's run is assembled at the section's
  grade and the curve at the run's start; where a vertical curve or a transition reaches the
  run, the grade, curvature and cant along it in the vehicle's frame
  (:func:`rackdyn.rom.route.dynamic_curving.section_alignment`, the run's ``alignment``)
  enter the dynamics step by step (:mod:`rackdyn.rom.dynamics.alignment`).
* **Speed changes ramp.** A continued run starts at the previous run's exit speed and, where
  that differs from its section's target, ramps to the target at a constant rate
  (:class:`rackdyn.rom.vehicle.motion.SpeedRamp`: the reference speed, the drives'
  feed-forward and d'Alembert's forces follow the ramp) at the section's schedule
  acceleration or deceleration, less where its traction limit (speeding up) or brake limit
  (slowing) binds (:func:`rackdyn.rom.route.schedule.ramp_rate`); then it holds the target.
  The run's duration is the time the ramp's s(t) takes over its whole rack segments
  (:func:`rackdyn.rom.vehicle.motion.ramp_time_for_distance`; a ramp longer than the run
  ends it below its target, and the next run starts there), and the chainage of its
  histories and the route's clock follow the reference s(t) the run ran. The speed change
  happens in the later section (also when it slows: the vehicle enters a lower target at
  the higher speed, unlike the braking curve of :func:`rackdyn.rom.route.schedule.
  speed_profile`, which brakes before it). A chain's first run starts from the statics at
  its target speed (the speed steps where a chain restarts). Summary columns
  ``entry_speed_kmh``, ``exit_speed_kmh``, ``ramp_rate_m_per_s2``, ``ramp_distance_m``.
* **Stops** of the schedule: each a run of its own (:func:`stop_run`), a service stop at the
  schedule's deceleration from the section's target speed on its grade, from the statics,
  standing the case's hold time; stopping distance and time against the closed forms
  (``route_stops.csv``). The section's own run passes the stop at speed.
* **Rack exits** (a rack section followed by adhesion): the pinions' force at the end of the
  rack run and by hand, the wheels' traction or brake force after the handover at the exit
  grade and the adhesion it needs (``route_exits.csv``); the handover itself is
  quasi-static, the adhesion section's run starts from its statics.
* **A curve section runs on its curve and its transitions** (the track-following frame
  of :mod:`rackdyn.rom.dynamics.curve`: the unbalanced lateral force, the creepages'
  curvature terms, the suspension's deflection on the curve, flange contact; along a
  transition body by body, with the cant's twist, :mod:`rackdyn.rom.dynamics.alignment`).
  The dynamic angle of attack, flange forces, Y/Q and sum Y in the curve
  (:func:`rackdyn.rom.route.dynamic_curving.curving_figures`, columns ``*_dynamic*``: means
  while the whole vehicle is on the circular part, over the run where it never is; the
  section's circular curve :func:`rackdyn.rom.route.dynamic_curving.section_curve` names the
  outer rail) sit beside the quasi-static figures (Heumann's rigid bogie,
  :mod:`rackdyn.rom.route.curving`; the pinion's offset and yaw to the rack,
  :mod:`rackdyn.rom.route.alignment`), evaluated along the whole section, transitions
  included.
* On **adhesion sections** the vehicle runs with ``traction_mode = "adhesion"`` at the route's
  design adhesion (:func:`rackdyn.rom.route.checks.adhesion_case`): no pinion, no mesh force.
* **The rack entry** (a rack section after an adhesion one) is a short simulation of its own
  along the rack (:mod:`rackdyn.rom.route.rack_entry`: the pinion meeting the sprung entry
  piece at an arrival phase drawn from the section's seed, then the transfer onto the fixed
  rack until the mesh force has settled), at the section's speed and the grade at its start,
  with a sweep of :data:`ENTRY_SPEED_FACTORS` x :data:`ENTRY_PHASES`.

Outputs (DIR)
-------------
``route_summary.csv``
    One row per section; every column carries its unit in its name (``_m``, ``_mm``, ``_N``,
    ``_kmh``, ``_s``, ``_mrad``, ``_m_per_s2``, ``_permille``; none: dimensionless or text).
``route_histories.nc``
    Histories along distance (netCDF, xarray): per bin of :data:`HISTORY_BIN_M` of track the
    mean, minimum and maximum of the mesh force and of the wheels' vertical and lateral
    forces, with the time at the bin (the route's clock: the sections' run times added) and
    the section index as coordinates.
``rack_entry_sweep.csv``
    Per rack entry, the sweep's runs: speed, arrival phase, peak and steady mesh force, their
    ratio, tooth strikes, settled.
``route_stops.csv``, ``route_exits.csv``
    One row per stop, per rack exit.
``sections/NN/histories.parquet`` (``full_histories``)
    Every section's full-rate histories as ``rackdyn simulate`` writes them.
``index.html`` and figures (:mod:`rackdyn.validation.route_report`).

Running safety per section (columns): the instantaneous max |Q|/P; EN 14363's processed
(Y/Q)_2m and (sum Y)_2m estimated maxima (:mod:`rackdyn.rom.analysis.en14363`: 20 Hz low-pass,
2 m sliding means, 0.15/99.85 % percentiles) against 0.8 and Prud'homme's limit; GB 5599's
Delta P / P_bar against the static wheel load (:mod:`rackdyn.rom.analysis.gb5599`); the mesh
force's mean, RMS about the mean and peak. In rackdyn's channel names P is the vertical and
Q the lateral wheel force (EN 14363's Q and Y).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write, deferred_writes
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.meshes.route import Route, RouteError, Section, Stop, load_route
from rackdyn.rom.analysis.en14363 import (
    SLIDING_WINDOW_M,
    derailment_ratio_assessment,
    track_shift_force_assessment,
)
from rackdyn.rom.analysis.gb5599 import static_wheel_loads, wheel_load_reduction_rate_static
from rackdyn.rom.analysis.indices import INDEX_VARIABLES
from rackdyn.rom.analysis.running_safety import derailment_coefficient
from rackdyn.rom.route.alignment import Alignment
from rackdyn.rom.route.checks import adhesion_case, check_route
from rackdyn.rom.route.dynamic_curving import (
    CURVING_VARIABLES,
    curving_figures,
    section_alignment,
    section_curve,
)
from rackdyn.rom.route.rack_entry import arrival_phase, entry_model, simulate_entry
from rackdyn.rom.route.schedule import ramp_rate
from rackdyn.rom.route.section_geometry import section_geometry
from rackdyn.rom.vehicle.braking import travel_direction
from rackdyn.rom.vehicle.motion import (
    SpeedRamp,
    ramp_distance_at,
    ramp_speed_at,
    ramp_time,
    ramp_time_for_distance,
)

__all__ = ["ENTRY_PHASES", "ENTRY_SPEED_FACTORS", "HISTORY_BIN_M", "RUN_CHANNELS",
           "RouteResult", "SectionRun", "continues_from", "rack_entries", "run_length",
           "run_route", "section_run", "section_run_case", "segment_length", "stop_run"]

ENTRY_SPEED_FACTORS = (0.5, 1.0, 1.5)
"""The entry sweep's speeds, as factors of the entering section's target speed [-]."""
ENTRY_PHASES = (0.1, 0.5, 0.9)
"""The entry sweep's arrival tooth phases [-] (:mod:`rackdyn.rom.route.rack_entry`)."""

HISTORY_BIN_M = 0.5
"""Length of track per sample of ``route_histories.nc`` [m] (EN 14363's step of the 2 m
sliding windows): each bin keeps the mean, minimum and maximum of the full-rate record, so a
peak is kept however coarse the bins."""

HISTORY_VARIABLES = ("mesh_force", "wheel_vertical_force", "wheel_lateral_force")
"""Variables of ``route_histories.nc``."""


@dataclass(frozen=True, eq=False)
class RouteResult:
    """The result of :func:`run_route`.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per section (columns with their unit in the name).
    histories : xarray.Dataset
        Histories along distance (dim ``distance`` [m]; coordinates ``time`` [s], ``section``).
    alignment : rackdyn.rom.route.alignment.Alignment
    simulated_time : float
        Sum of the runs' recorded times [s] (the sections' running times, speed ramps
        included, and the stop runs).
    wall_time, cpu_time : float
        Of the whole run [s].
    paths : dict
        Files written (name -> path), empty without ``out_dir``.
    stops : pandas.DataFrame
        One row per stop of the schedule (``route_stops.csv``).
    exits : pandas.DataFrame
        One row per rack exit (``route_exits.csv``).
    """

    summary: pd.DataFrame
    histories: object
    alignment: Alignment
    simulated_time: float
    wall_time: float
    cpu_time: float
    paths: dict
    stops: pd.DataFrame = None
    exits: pd.DataFrame = None

    @property
    def real_time_factor(self) -> float:
        """simulated_time / wall_time [-] (above 1: faster than real time)."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf


def section_run_case(case: Case, route: Route, section: Section) -> Case:
    """The case a section runs with: the case itself on rack, :func:`adhesion_case` on an
    adhesion section; ``braking.mode`` "descent" on a downhill section (braked through the
    pinions on rack, through the wheels on adhesion), "climb" otherwise, without an event."""
    out = case if section.traction == "rack" else adhesion_case(case, route)
    mode = "descent" if section.grade < 0.0 else "climb"
    return out.replace("braking", mode=mode, event="none")


RUN_CHANNELS = tuple(dict.fromkeys(
    INDEX_VARIABLES + CURVING_VARIABLES
    + ("reverse_flank_force", "pinion_lift", "primary_vertical_force", "reference_position",
       "position_deviation", "reference_speed", "speed_deviation")))
"""Variables a section's run records: the running-safety indices', the curving figures', and
those of the climb-out margin and of a stop (:func:`rackdyn.rom.analysis.stops.braking_indices`,
:func:`rackdyn.rom.analysis.stops.simulated_stop`)."""


@dataclass(frozen=True, eq=False)
class SectionRun:
    """The inputs of one dynamic run along the route (made by :func:`section_run` and
    :func:`stop_run` only: the one place a run's inputs are put together).

    Attributes
    ----------
    section : rackdyn.meshes.route.Section
    case : rackdyn.meshes.case.Case
        :func:`section_run_case` (with the stop's event for a stop run).
    grade : float
        |tan theta| [-] the run runs on (the direction is the case's ``braking.mode``).
    speed : float
        Target speed [m/s].
    duration : float
        Recorded time [s] (a stop run ends at standstill plus the case's hold time).
    seed : int
        Irregularity seed (one per chain of continued runs).
    start : float
        Chainage where the run starts (t = 0) [m].
    position0 : float
        Track position of the run's s = 0 along its chain's irregular track [m]
        (:func:`rackdyn.rom.dynamics.simulate.simulate_batch`).
    continues : bool
        Starts from the previous run's final state (no statics, no settling time).
    curve : rackdyn.rom.dynamics.curve.TrackCurve
        The section's constant curve and cant in the vehicle's frame
        (:func:`rackdyn.rom.route.dynamic_curving.section_curve`; straight: zero curvature).
    kind : str
        "section" or "stop".
    alignment : rackdyn.rom.dynamics.alignment.TrackAlignment or None
        The grade, curvature and cant along the run in the vehicle's frame where a vertical
        curve or a transition reaches it
        (:func:`rackdyn.rom.route.dynamic_curving.section_alignment`); None: ``grade`` and
        ``run_curve`` all along.
    run_curve : rackdyn.rom.dynamics.curve.TrackCurve or None
        The run's own constant curve: the curve and cant at its start (None: ``curve``).
    entry_speed : float or None
        Speed at the run's start [m/s] (None: ``speed``): a continued run starts at the
        previous run's exit speed and ramps to ``speed`` at ``rate``.
    rate : float
        |a| of the ramp [m/s^2] (:func:`rackdyn.rom.route.schedule.ramp_rate`; 0: none).
    """

    section: Section
    case: Case
    grade: float
    speed: float
    duration: float
    seed: int
    start: float
    position0: float
    continues: bool
    curve: object = None
    kind: str = "section"
    alignment: object = None
    run_curve: object = None
    entry_speed: float | None = None
    rate: float = 0.0

    @property
    def direction(self) -> int:
        """d: +1 climbing (the vehicle's x along the chainage), -1 descending."""
        return travel_direction(self.case)

    @property
    def start_speed(self) -> float:
        """Speed at the run's start [m/s]."""
        return self.speed if self.entry_speed is None else float(self.entry_speed)

    @property
    def speed_ramp(self) -> SpeedRamp | None:
        """The run's change of speed (rackdyn.rom.vehicle.motion.SpeedRamp from the run's
        start), None at constant speed."""
        if self.start_speed == self.speed:
            return None
        return SpeedRamp(self.start_speed, self.rate)

    def _ramp(self) -> tuple[float, float, float, float]:
        """(v_s, a, t_r, v_1) [m/s, m/s^2 signed along the travel, s, m/s] of the run."""
        v_s, v_1 = self.start_speed, self.speed
        t_r = ramp_time(v_s, v_1, self.rate)
        return v_s, math.copysign(self.rate, v_1 - v_s) if t_r else 0.0, t_r, v_1

    @property
    def length(self) -> float:
        """Chainage the run covers over its duration [m] (a section run): v t at constant
        speed, the ramp's s(t) otherwise (rackdyn.rom.vehicle.motion.ramp_distance_at)."""
        return float(ramp_distance_at(self.duration, *self._ramp()))

    @property
    def exit_speed(self) -> float:
        """Speed at the run's end [m/s] (the target unless the ramp is longer than the run)."""
        return float(ramp_speed_at(self.duration, *self._ramp()))

    @property
    def ramp_distance(self) -> float:
        """Chainage the run covers while its speed changes [m] (0 at constant speed; the run's
        length if the target is not reached)."""
        v_s, a, t_r, v_1 = self._ramp()
        return float(ramp_distance_at(min(t_r, self.duration), v_s, a, t_r, v_1))


def segment_length(case: Case) -> float:
    """Length of one rack segment [m] (``rack.teeth`` pitches): the flexible track window's
    block, and a whole number of tooth pitches."""
    return pinion_rack_geometry(case).rack_length


def run_length(case: Case, start: float, end: float) -> float:
    """Chainage [m] a section's run covers from ``start`` towards the section's ``end``: the
    nearest whole number of rack segments (at least one), so that the next run continues on
    the same tooth and window phase (module docstring)."""
    seg = segment_length(case)
    return seg * max(int(round((end - start) / seg)), 1)


def section_run(case: Case, route: Route, al: Alignment, section: Section, *, start: float,
                position0: float, seed: int, continues: bool,
                entry_speed: float | None = None) -> SectionRun:
    """The run of one section from chainage ``start`` (the previous run's end) to its target
    speed: the inputs of the dynamics for that section (its case by
    :func:`section_run_case`, |grade|, speed, duration over :func:`run_length`, its curve by
    :func:`rackdyn.rom.route.dynamic_curving.section_curve`). From ``entry_speed`` [m/s]
    (the previous run's exit speed; None: the target) the run ramps to the target at
    :func:`rackdyn.rom.route.schedule.ramp_rate`; its duration is the time the ramp's s(t)
    takes over the run's length (:func:`rackdyn.rom.vehicle.motion.ramp_time_for_distance`)."""
    sec_case = section_run_case(case, route, section)
    v = section.schedule.speed
    v_s = v if entry_speed is None else float(entry_speed)
    rate = ramp_rate(sec_case, section, v_s)
    length = run_length(sec_case, start, section.end)
    d = travel_direction(sec_case)
    curve = section_curve(section, al.contact_distance, d)
    run_curve, track = section_alignment(al, start, length, section.grade, d)
    duration = ramp_time_for_distance(length, v_s, v, rate) if v_s != v else length / v
    return SectionRun(section, sec_case, abs(section.grade), v, duration, seed, start,
                      position0, continues, curve, alignment=track, run_curve=run_curve,
                      entry_speed=None if v_s == v else v_s, rate=rate)


def stop_run(case: Case, route: Route, al: Alignment, section: Section, stop: Stop,
             seed: int) -> SectionRun:
    """The run of a stop of the schedule: a service stop at the schedule's deceleration from
    the section's target speed on its grade (``event = "service_stop"``, ``stop_set_by =
    "deceleration"``), from the static equilibrium, standing the case's ``hold_time`` after
    standstill."""
    sec_case = section_run_case(case, route, section)
    sched = section.schedule
    stop_case = sec_case.replace("braking", event="service_stop", stop_set_by="deceleration",
                                 service_deceleration=sched.deceleration)
    curve = section_curve(section, al.contact_distance, travel_direction(stop_case))
    return SectionRun(section, stop_case, abs(section.grade), sched.speed, 1.0, seed,
                      stop.position, 0.0, False, curve, "stop")


def continues_from(previous: Section | None, section: Section) -> bool:
    """Whether a section's run continues from the previous section's final state: same
    traction (the same degrees of freedom) and the same direction of travel in the model
    (climb or descent: the model's x points uphill, so a crest reverses it). Curves do not
    break a chain: their transitions run (a curvature or cant step without one is refused by
    the route's checks), so the vehicle passes from one section's curve into the next."""
    if previous is None:
        return False
    return (previous.traction == section.traction
            and (previous.grade < 0.0) == (section.grade < 0.0))


def _on_circle(spec: SectionRun, distance: np.ndarray) -> np.ndarray:
    """The samples of a run (car body centre at chainage ``distance`` [m]) where the whole
    vehicle (its outermost wheelsets) is on the section's circular part, between its
    transitions: the dynamic curving figures' means are taken there."""
    from rackdyn.rom.vehicle.bodies import build_vehicle

    sec = spec.section
    reach = float(np.max(np.abs(build_vehicle(spec.case).wheelset_x)))
    lo, hi = sec.start + sec.transition_in, sec.end - sec.transition_out
    return (distance - reach >= lo) & (distance + reach <= hi)


def rack_entries(route: Route) -> list[Section]:
    """The rack sections entered from an adhesion section (where a pinion meets the rack)."""
    secs = route.sections
    return [sec for k, sec in enumerate(secs)
            if k and sec.traction == "rack" and secs[k - 1].traction == "adhesion"]


def _entry(case: Case, al: Alignment, sec: Section, k_mean: float, seed: int):
    """The entry at the section's start: its row figures and the sweep's rows."""
    grade = float(al.grade(sec.start))
    model = entry_model(case, k_mean, max(grade, 0.0))
    v = sec.schedule.speed
    phase = float(arrival_phase(seed)[0])
    one = simulate_entry(model, v, phase)
    row = {"entry_arrival_phase": phase, "entry_peak_mesh_force_N": float(one.peak_force),
           "entry_peak_ratio": float(one.peak_ratio), "entry_tooth_strikes": int(one.strikes),
           "entry_settled": bool(one.settled)}
    speeds = np.array(ENTRY_SPEED_FACTORS)[:, None] * v
    phases = np.array(ENTRY_PHASES)[None, :]
    sw = simulate_entry(model, speeds, phases)
    rows = []
    for i in range(speeds.shape[0]):
        for j in range(phases.shape[1]):
            rows.append({"section": sec.index + 1, "name": sec.name,
                         "speed_kmh": 3.6 * float(speeds[i, 0]), "arrival_phase": phases[0, j],
                         "peak_mesh_force_N": float(sw.peak_force[i, j]),
                         "steady_mesh_force_N": sw.steady_force,
                         "peak_ratio": float(sw.peak_ratio[i, j]),
                         "tooth_strikes": int(sw.strikes[i, j]),
                         "settled": bool(sw.settled[i, j])})
    return row, rows


def _bins(distance: np.ndarray, start: float, end: float, width: float):
    """Bin edges over [start, end] (bins of ``width``, the last one the remainder) and the
    sample index at each edge (distance sorted; the last edge takes the last sample)."""
    n = max(int(math.ceil((end - start) / width - 1e-6)), 1)
    edges = np.minimum(start + width * np.arange(n + 1), end)
    edges[-1] = end
    idx = np.searchsorted(distance, edges, side="left")
    idx[-1] = max(idx[-1], int(np.searchsorted(distance, end, side="right")))
    return edges, idx


def _binned(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Mean, min and max (stacked on a new first axis) of ``values`` (..., n) over the samples
    between successive indices ``idx`` (bins without a sample: NaN)."""
    lo, hi = idx[:-1], idx[1:]
    ok = hi > lo
    out = np.full((3,) + values.shape[:-1] + (lo.size,), np.nan)
    if not np.any(ok):
        return out
    starts, ends = lo[ok], hi[ok]
    csum = np.concatenate([np.zeros(values.shape[:-1] + (1,)), np.cumsum(values, axis=-1)],
                          axis=-1)
    out[0][..., ok] = (csum[..., ends] - csum[..., starts]) / (ends - starts)
    # non-empty bins are contiguous runs of samples: reduceat over the samples they hold
    held = values[..., :ends[-1]]
    out[1][..., ok] = np.minimum.reduceat(held, starts, axis=-1)
    out[2][..., ok] = np.maximum.reduceat(held, starts, axis=-1)
    return out


def _section_histories(hist, sec: Section, distance: np.ndarray, t0: float, t: np.ndarray,
                       start: float, end: float):
    """The binned histories of one section's run over the chainage [start, end] it covered
    as an xarray Dataset (dim distance)."""
    import xarray as xr

    edges, idx = _bins(distance, start, end, HISTORY_BIN_M)
    centre = 0.5 * (edges[:-1] + edges[1:])
    t_at = t0 + np.interp(centre, distance, t)
    data = {}
    for var in HISTORY_VARIABLES:
        if var not in hist:
            continue
        da = hist[var]
        dims = [d for d in da.dims if d != "time"]
        arr = da.transpose(*dims, "time").values
        stats = _binned(arr, idx)
        for k, stat in enumerate(("mean", "min", "max")):
            data[f"{var}_{stat}"] = xr.Variable(
                (*dims, "distance"), stats[k],
                attrs={"units": da.attrs.get("units", ""), "statistic": stat,
                       "bin_m": HISTORY_BIN_M})
    coords = {"distance": xr.Variable("distance", centre, attrs={"units": "m"}),
              "time": xr.Variable("distance", t_at, attrs={"units": "s"}),
              "section": xr.Variable("distance", np.full(centre.size, sec.index))}
    for var in HISTORY_VARIABLES:
        if var in hist:
            for d in hist[var].dims:
                if d != "time" and d in hist.coords:
                    coords[d] = hist.coords[d].values
    return xr.Dataset(data, coords=coords)


def _safety(hist, distance, dt, static_load) -> dict[str, float]:
    """Running-safety figures of one section's run (module docstring)."""
    y = hist["wheel_lateral_force"].transpose("wheelset", "side", "time").values
    q = hist["wheel_vertical_force"].transpose("wheelset", "side", "time").values
    out: dict[str, float] = {}
    qp = derailment_coefficient(y, q, absolute=True)
    out["derailment_coefficient_max"] = float(np.nanmax(qp))
    out["wheel_load_reduction_rate_static_max"] = float(np.max(
        wheel_load_reduction_rate_static(q, static_load[:, None, None])))
    if distance[-1] - distance[0] >= SLIDING_WINDOW_M:
        yq = derailment_ratio_assessment(y, q, distance, dt)
        out["en14363_derailment_ratio_2m_max"] = float(np.nanmax(yq.estimated_maximum))
        sy = track_shift_force_assessment(y[:, 0], y[:, 1], distance, dt, 2.0 * static_load)
        out["en14363_track_shift_force_2m_max_N"] = float(np.max(sy.estimated_maximum))
        out["prudhomme_limit_N"] = float(np.min(sy.limit))
        out["en14363_track_shift_force_utilisation"] = float(np.max(sy.utilisation))
    else:
        for k in ("en14363_derailment_ratio_2m_max", "en14363_track_shift_force_2m_max_N",
                  "prudhomme_limit_N", "en14363_track_shift_force_utilisation"):
            out[k] = math.nan
    return out


def _mesh(result) -> dict[str, float]:
    """Mean, RMS about the mean (largest over the pinions) and peak of the mesh force [N]."""
    s = result.summary
    rows = [n for n in s.index if n.startswith("mesh_force_")]
    if not rows:
        return {"mesh_force_mean_N": math.nan, "mesh_force_rms_N": math.nan,
                "mesh_force_peak_N": math.nan}
    peak = float(np.max(result.histories["mesh_force"].values))
    return {"mesh_force_mean_N": float(s.loc[rows, "mean"].max()),
            "mesh_force_rms_N": float(s.loc[rows, "rms_about_mean"].max()),
            "mesh_force_peak_N": peak}


def _refuse(sec: Section, exc: Exception):
    return RouteError(f"[{sec.label}] {exc}")


def _check_runs(case: Case, route: Route, al: Alignment) -> None:
    """Refuse, before any run, a section whose drive or brake the adhesion cannot carry and a
    stop beyond what adhesion and the rack allow (naming the section)."""
    from rackdyn.rom.analysis.stop_limits import check_stop
    from rackdyn.rom.vehicle.braking import mode_statics
    from rackdyn.rom.vehicle.drive import check_adhesion

    for sec in route.sections:
        sec_case = section_run_case(case, route, sec)
        try:
            if sec.grade >= 0.0:
                check_adhesion(sec_case, sec.grade)
            else:
                st = mode_statics(sec_case, -sec.grade)
                if st.adhesion_utilisation > 1.0:
                    raise ValueError(
                        f"the descent on {1e3 * sec.grade:g} permille needs an adhesion of "
                        f"{max(st.adhesion_demand):.3f} at the braked wheels, above mu = "
                        f"{st.friction:g}; allowed: a rack section or a smaller grade")
        except RouteError:
            raise
        except ValueError as exc:
            raise _refuse(sec, exc) from None
    for stop in route.stops:
        sec = route.section_at(stop.position)
        spec = stop_run(case, route, al, sec, stop, 0)
        try:
            check_stop(spec.case, spec.grade)
        except ValueError as exc:
            raise RouteError(f"[{sec.label}] stop {stop.name!r} at {stop.position:g} m: "
                             f"{exc}") from None


def _simulate(spec: SectionRun, model, initial, max_memory):
    """One run of the dynamics with the inputs ``spec`` (continuing from ``initial``)."""
    from rackdyn.rom.dynamics.simulate import simulate_batch

    kw = {"duration": spec.duration, "seed": spec.seed, "progress": False,
          "channels": RUN_CHANNELS, "max_memory": max_memory, "position0": spec.position0,
          "curve": spec.curve if spec.run_curve is None else spec.run_curve,
          "alignment": spec.alignment, "speed_ramp": spec.speed_ramp}
    if spec.continues and initial is not None:
        kw.update(initial=initial, settling_time=0.0)
    try:
        return simulate_batch(spec.case, model, spec.grade, spec.speed, **kw)[0]
    except RouteError:
        raise
    except ValueError as exc:
        raise _refuse(spec.section, exc) from None


def _climb_out(spec: SectionRun, hist) -> dict[str, float]:
    """The climb-out margin, the flank impacts and the mesh force's dynamic factor of a rack
    run (:func:`rackdyn.rom.analysis.stops.braking_indices`; quasi-static: the mode's hand
    statics on the grade)."""
    from rackdyn.rom.analysis.stops import braking_indices
    from rackdyn.rom.vehicle.braking import mode_statics

    qs = mode_statics(spec.case, spec.grade).mesh_force
    b = braking_indices(spec.case, hist, qs)
    return {"climb_out_margin_min_N": b["min_climb_out_margin_N"],
            "climb_out_margin_ratio_min": b["min_climb_out_margin_ratio"],
            "engagement_depth_min_mm": 1e3 * b["min_engagement_depth_m"],
            "flank_impacts": b["flank_impacts"],
            "mesh_force_dynamic_factor": b["dynamic_factor"]}


def _stop_row(spec: SectionRun, stop: Stop, res) -> dict:
    """A stop's figures: simulated stopping distance and time against the closed forms
    (:func:`rackdyn.rom.vehicle.braking.stop_schedule`), peak mesh force, climb-out margin."""
    from rackdyn.rom.analysis.stops import simulated_stop
    from rackdyn.rom.vehicle.braking import stop_schedule

    b = spec.case.braking
    sim = simulated_stop(res.histories, b.event_time)
    hand = stop_schedule(spec.case, spec.grade, spec.speed)
    row = {"stop": stop.name, "at_m": stop.position, "section": spec.section.index + 1,
           "section_name": spec.section.name, "grade_permille": 1e3 * spec.section.grade,
           "traction": spec.section.traction, "speed_kmh": 3.6 * spec.speed,
           "deceleration_m_per_s2": hand.deceleration,
           "build_up_time_s": hand.build_up_time,
           "stop_distance_m": sim.distance, "stop_distance_hand_m": hand.stop_distance,
           "stop_time_s": sim.time, "stop_time_hand_s": hand.stop_time,
           "hold_drift_mm": 1e3 * sim.hold_drift, "dwell_s": stop.dwell,
           "run_time_s": float(res.time[-1] - res.time[0])}
    row.update(_mesh(res))
    if spec.section.traction == "rack":
        row.update(_climb_out(spec, res.histories))
    return row


def _exit_row(case: Case, route: Route, al: Alignment, sec: Section, nxt: Section,
              res) -> dict:
    """The rack exit at the end of ``sec`` onto the adhesion section ``nxt``: the pinions'
    force before the handover (the last second of the rack run, and the hand statics), the
    wheels' traction after it and the adhesion it needs at the exit grade (module
    docstring)."""
    from rackdyn.rom.vehicle.braking import mode_statics

    g = float(al.grade(sec.end))
    after = mode_statics(section_run_case(case, route, nxt), abs(g))
    before = mode_statics(section_run_case(case, route, sec), abs(g))
    row = {"section": sec.index + 1, "name": sec.name, "at_m": sec.end,
           "exit_grade_permille": 1e3 * g, "speed_kmh": 3.6 * nxt.schedule.speed,
           "pinion_mesh_force_hand_N": before.mesh_force,
           "wheel_traction_after_N": float(sum(after.wheelset_longitudinal_force)),
           "adhesion_required": float(max(after.adhesion_demand)),
           "adhesion_available": float(after.friction),
           "adhesion_utilisation": float(after.adhesion_utilisation),
           "adhesion_holds": bool(after.adhesion_utilisation <= 1.0),
           "handover_time_s": case.rack_entry.handover_time,
           "handover_distance_m": nxt.schedule.speed * case.rack_entry.handover_time}
    if res is not None and "mesh_force" in res.histories:
        t = np.asarray(res.time)
        late = t >= t[-1] - 1.0
        f = res.histories["mesh_force"].values[late]
        row["pinion_mesh_force_before_N"] = float(np.max(np.mean(f, axis=0)))
    return row


def plan_chains(case: Case, route: Route, al: Alignment,
                base_seed: int) -> list[list[SectionRun]]:
    """The route's runs in chains (:func:`continues_from`): each chain's sections run one
    after the other, each from the previous one's final state; the chains are independent
    (each from its own statics, on its own stretch of track: seed ``base_seed`` + the index
    of its first section). ``position0`` is the planned one (the runs' lengths added); the
    run uses the reference distance the previous run actually covered."""
    chains: list[list[SectionRun]] = []
    secs = route.sections
    for k, sec in enumerate(secs):
        cont = continues_from(secs[k - 1] if k else None, sec)
        if cont:
            prev = chains[-1][-1]
            spec = section_run(case, route, al, sec, start=prev.start + prev.length,
                               position0=prev.position0 + prev.length, seed=prev.seed,
                               continues=True, entry_speed=prev.exit_speed)
            chains[-1].append(spec)
        else:
            chains.append([section_run(case, route, al, sec, start=sec.start, position0=0.0,
                                       seed=base_seed + k, continues=False)])
    return chains


def run_chain(case: Case, route: Route, al: Alignment, chain: list[SectionRun], clock: float,
              model, k_mean: float, base_seed: int, static_load, max_memory,
              full_histories: bool) -> list[dict]:
    """Run one chain of sections (:func:`plan_chains`) with its rack entries, exits and
    stops; one dict of outputs per section (``row``, ``histories``, ``entry_rows``,
    ``stop_rows``, ``exit_rows``, ``simulated`` [s], ``result`` with ``full_histories``).
    ``clock`` [s]: the route's clock at the chain's start. A module-level function: the
    chains run in worker processes (:func:`rackdyn.rom.parallel.map_tasks`)."""
    import dataclasses

    from rackdyn.rom.dynamics.integrator import single_thread_blas

    entries = {sec.index for sec in rack_entries(route)}
    secs = route.sections
    out, final, position0 = [], None, 0.0
    with single_thread_blas():
        for spec in chain:
            sec = spec.section
            if final is not None:  # the reference distance the previous run covered
                spec = dataclasses.replace(spec, position0=position0)
            v = spec.speed
            row = {"section": sec.index + 1, "name": sec.name, "start_m": sec.start,
                   "end_m": sec.end, "traction": sec.traction,
                   "grade_permille": 1e3 * sec.grade, "speed_kmh": 3.6 * v,
                   "entry_speed_kmh": 3.6 * spec.start_speed,
                   "exit_speed_kmh": 3.6 * spec.exit_speed,
                   "ramp_rate_m_per_s2": spec.rate, "ramp_distance_m": spec.ramp_distance,
                   "mode": spec.case.braking.mode, "run_start_m": spec.start,
                   "run_end_m": spec.start + spec.length, "run_time_s": spec.duration,
                   "continued": spec.continues, "seed": spec.seed}
            row.update(section_geometry(spec.case, al, sec, v, k_mean))
            entry_rows, stop_rows, exit_rows = [], [], []
            if sec.index in entries:
                entry, entry_rows = _entry(case, al, sec, k_mean, base_seed + sec.index)
                row.update(entry)
            res = _simulate(spec, model, final, max_memory)
            row["simulated"] = True
            row["note"] = "" if spec.continues else "from the static equilibrium"
            hist = res.histories
            t = np.asarray(res.time)
            # chainage: the reference's s(t) the run followed (signed along the model's x)
            distance = spec.start + spec.direction * hist["reference_position"].values
            dt = float(t[1] - t[0]) if t.size > 1 else spec.duration
            row.update(_mesh(res))
            row.update(_safety(hist, distance, dt, static_load))
            row.update(curving_figures(hist, spec.curve, spec.direction,
                                       _on_circle(spec, distance)))
            if sec.traction == "rack":
                row.update(_climb_out(spec, hist))
            part = _section_histories(hist, sec, distance, clock, t, spec.start,
                                      spec.start + spec.length)
            simulated = float(t[-1] - t[0]) if t.size > 1 else 0.0
            clock += spec.duration
            final = res.final_state
            position0 = spec.position0 + final.distance
            nxt = secs[sec.index + 1] if sec.index + 1 < len(secs) else None
            if sec.traction == "rack" and nxt is not None and nxt.traction == "adhesion":
                exit_rows.append(_exit_row(case, route, al, sec, nxt, res))
                row.update({f"exit_{c}": exit_rows[-1][c] for c in (
                    "adhesion_required", "adhesion_utilisation", "adhesion_holds")})
            for stop in route.stops:
                if route.section_at(stop.position).index != sec.index:
                    continue
                sspec = stop_run(case, route, al, sec, stop, base_seed + sec.index)
                sres = _simulate(sspec, model, None, max_memory)
                stop_rows.append(_stop_row(sspec, stop, sres))
                simulated += float(sres.time[-1] - sres.time[0])
            out.append({"row": row, "histories": part, "entry_rows": entry_rows,
                        "stop_rows": stop_rows, "exit_rows": exit_rows,
                        "simulated": simulated,
                        "result": res if full_histories else None})
    return out


def run_route(route, case: Case, out_dir=None, *, stiffness="analytical",
              seed: int | None = None, progress: bool = True, full_histories: bool = False,
              max_memory: float | None = None, workers: int | None = 1) -> RouteResult:
    """Check a route against the case and run the vehicle along it (module docstring).

    Section after section, each run starting from the previous one's final state where the
    traction and the direction of travel stay the same; downhill sections in the descent
    mode; each stop of the schedule a stop run; the rack entries' and exits' figures.

    Parameters
    ----------
    route : rackdyn.meshes.route.Route or path
        The route (a path is read with :func:`rackdyn.meshes.route.load_route`).
    case : rackdyn.meshes.case.Case
    out_dir : path, optional
        Where to write the outputs (module docstring), all or none.
    stiffness : str or stiffness model
        A method name or curve file (:func:`rackdyn.rom.stiffness.model.stiffness_model`), or a
        model with ``evaluate_space``.
    seed : int, optional
        Irregularity seed of the first chain of runs (a chain starting at section k uses
        seed + k); default the case's.
    progress : bool
        A progress bar by distance [m].
    full_histories : bool
        Also write every section's full-rate histories.
    max_memory : float, optional
        Memory limit of one section's run [bytes] (default: the machine's).
    workers : int, optional
        Processes the independent chains of sections run on (:func:`plan_chains`,
        :func:`rackdyn.rom.parallel.map_tasks`); None: the machine's cores; the results do not
        depend on it.

    Raises
    ------
    rackdyn.meshes.route.RouteError
        A route the vehicle cannot run, naming the section.
    """
    from tqdm.auto import tqdm

    from rackdyn.rom.contact.mesh_force import mean_stiffness
    from rackdyn.rom.dynamics.integrator import single_thread_blas
    from rackdyn.rom.dynamics.simulate import write_histories
    from rackdyn.rom.parallel import map_tasks
    from rackdyn.rom.stiffness.model import stiffness_model

    if not isinstance(route, Route):
        route = load_route(route)
    al = check_route(route, case)
    base_seed = int(case.operation.seed if seed is None else seed)
    _check_runs(case, route, al)  # refuse before any run
    wall0, cpu0 = time.perf_counter(), time.process_time()
    static_load = static_wheel_loads(case)
    rows, parts, runs, entry_rows, stop_rows, exit_rows = [], [], {}, [], [], []
    simulated = 0.0
    if workers is None:
        import os

        workers = os.cpu_count() or 1
    with single_thread_blas():
        model = stiffness if hasattr(stiffness, "evaluate_space") else \
            stiffness_model(case, stiffness)
        k_mean = mean_stiffness(model)
    chains = plan_chains(case, route, al, base_seed)
    clocks = np.concatenate([[0.0], np.cumsum([sum(r.duration for r in c) for c in chains])])
    bar = tqdm(total=round(route.length, 1), disable=not progress, unit="m", desc="route")
    outputs = []

    def done(result):
        outputs.extend(result)
        bar.update(round(sum(o["row"]["end_m"] - o["row"]["start_m"] for o in result), 1))

    # the longest chains first, so that the processes finish together
    order = sorted(range(len(chains)), key=lambda c: -sum(r.duration for r in chains[c]))
    tasks = [(case, route, al, chains[c], float(clocks[c]), model, k_mean, base_seed,
              static_load, max_memory, full_histories) for c in order]
    n = max(1, min(int(workers or 1), len(tasks)))
    map_tasks(run_chain, tasks, done, workers=n)
    bar.close()
    outputs.sort(key=lambda o: o["row"]["section"])
    for o in outputs:
        rows.append(o["row"])
        parts.append(o["histories"])
        entry_rows.extend(o["entry_rows"])
        stop_rows.extend(o["stop_rows"])
        exit_rows.extend(o["exit_rows"])
        simulated += o["simulated"]
        if o["result"] is not None:
            runs[o["row"]["section"] - 1] = o["result"]
    summary = pd.DataFrame(rows)
    stops = pd.DataFrame(stop_rows)
    exits = pd.DataFrame(exit_rows)
    import xarray as xr

    histories = xr.concat(parts, dim="distance", join="outer", data_vars="all",
                          coords="different", compat="equals") if parts else xr.Dataset()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    histories.attrs.update({"route": route.name, "source": route.source,
                            "bin_m": HISTORY_BIN_M, "seed_first_section": base_seed})
    paths: dict[str, Path] = {}
    result = RouteResult(summary, histories, al, simulated, wall, cpu, paths, stops, exits)
    if out_dir is not None:
        out = Path(out_dir)
        with deferred_writes(out):
            paths["summary"] = atomic_write(out / "route_summary.csv",
                                            lambda tmp: summary.to_csv(tmp, index=False))
            enc = {v: {"dtype": "float32"} for v in histories.data_vars}

            def write_nc(tmp):
                histories.to_netcdf(tmp, engine="scipy", encoding=enc)

            paths["histories"] = atomic_write(out / "route_histories.nc", write_nc)
            if entry_rows:
                entry_table = pd.DataFrame(entry_rows)
                paths["rack_entry"] = atomic_write(
                    out / "rack_entry_sweep.csv",
                    lambda tmp: entry_table.to_csv(tmp, index=False))
            if stop_rows:
                paths["stops"] = atomic_write(out / "route_stops.csv",
                                              lambda tmp: stops.to_csv(tmp, index=False))
            if exit_rows:
                paths["exits"] = atomic_write(out / "route_exits.csv",
                                              lambda tmp: exits.to_csv(tmp, index=False))
            for k, res in runs.items():
                paths[f"section_{k + 1}"] = write_histories(
                    out / "sections" / f"{k + 1:02d}" / "histories.parquet", res)
            from rackdyn.validation.route_report import write_route_report

            paths["report"] = write_route_report(result, route, out)
    return result
