"""A line end to end, piecewise: ``rackdyn route ROUTE.toml --out DIR``.

:func:`run_route` checks a route against the case's vehicle
(:func:`rackdyn.rom.route.checks.check_route`: overlapping sections, grade steps without a
vertical curve, curves tighter than the bogie passes, rack entries onto grades the adhesion
cannot hold, ... are refused naming the section) and then runs the vehicle along it **section
by section**.

What is piecewise, exactly
--------------------------
* Each section is **one steady run** of :func:`rackdyn.rom.dynamics.simulate.simulate_batch`
  on the case's track model (the flexible track by default): at the section's constant grade
  (its ``grade_permille``) and its schedule's target speed, for the time the vehicle takes to
  run the section's length at that speed (length / speed), after the case's settling time,
  with the irregularity seed ``seed + section index`` (each section a different stretch of
  irregular track). On straight track the run is the very run ``rackdyn simulate --grade G
  --speed V --duration T --seed S`` makes (tests/test_cli_route.py).
* **Continuity between sections is not modelled**: every section starts from the static
  equilibrium on its own grade; the vehicle's state at the end of one section is not carried
  into the next; speed changes, the acceleration and braking of the schedule, stops, the
  vertical curves, the transitions and the rack entry itself are not run in the dynamics.
* **A curve section runs on its curve**: the circular part's constant curvature and cant
  (:func:`rackdyn.rom.route.dynamic_curving.section_curve`) are in the dynamics over the whole
  section (the track-following frame of :mod:`rackdyn.rom.dynamics.curve`: the unbalanced
  lateral force, the creepages' curvature terms, the suspension's deflection on the curve,
  flange contact), starting from the steady-curving equilibrium; the transitions are not run.
  The dynamic angle of attack, flange forces, Y/Q and sum Y in the curve
  (:func:`rackdyn.rom.route.dynamic_curving.curving_figures`, columns ``*_dynamic*``) sit
  beside the quasi-static figures (Heumann's rigid bogie, :mod:`rackdyn.rom.route.curving`;
  the pinion's offset and yaw to the rack, :mod:`rackdyn.rom.route.alignment`), which are
  still evaluated along the whole section, transitions included.
* **Vertical curves** are evaluated geometrically (the frame pinion's change of engagement
  depth, :meth:`rackdyn.rom.route.alignment.Alignment.depth_change`), not run.
* On **adhesion sections** the vehicle runs with ``traction_mode = "adhesion"`` at the route's
  design adhesion (:func:`rackdyn.rom.route.checks.adhesion_case`): no pinion, no mesh force.
* **Downhill sections are not run** (the time loop climbs; a descent needs the descent and
  brake modes of the dynamics): their rows carry the quasi-static figures only, ``simulated``
  false.
* **The rack entry** (a rack section after an adhesion one) is a short simulation of its own
  along the rack (:mod:`rackdyn.rom.route.rack_entry`: the pinion meeting the sprung entry
  piece at an arrival phase drawn from the section's seed, over the entry piece only), at the
  section's speed and the grade at its start, with a sweep of :data:`ENTRY_SPEED_FACTORS` x
  :data:`ENTRY_PHASES`.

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
from rackdyn.meshes.route import Route, RouteError, Section, load_route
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
from rackdyn.rom.route.dynamic_curving import CURVING_VARIABLES, curving_figures, section_curve
from rackdyn.rom.route.rack_entry import arrival_phase, entry_model, simulate_entry
from rackdyn.rom.route.section_geometry import section_geometry
from rackdyn.rom.vehicle.braking import travel_direction

__all__ = ["ENTRY_PHASES", "ENTRY_SPEED_FACTORS", "HISTORY_BIN_M", "RouteResult",
           "rack_entries", "run_route", "section_run_case"]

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
        Sum of the sections' recorded run times [s] (the route's running time at the target
        speeds over the simulated sections).
    wall_time, cpu_time : float
        Of the whole run [s].
    paths : dict
        Files written (name -> path), empty without ``out_dir``.
    """

    summary: pd.DataFrame
    histories: object
    alignment: Alignment
    simulated_time: float
    wall_time: float
    cpu_time: float
    paths: dict

    @property
    def real_time_factor(self) -> float:
        """simulated_time / wall_time [-] (above 1: faster than real time)."""
        return self.simulated_time / self.wall_time if self.wall_time > 0 else math.inf


def section_run_case(case: Case, route: Route, section: Section) -> Case:
    """The case a section runs with: the case itself on rack, :func:`adhesion_case` on an
    adhesion section."""
    return case if section.traction == "rack" else adhesion_case(case, route)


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
    """Bin edges over [start, end] and the sample index at each edge (distance sorted)."""
    n = max(int(math.floor((end - start) / width + 1e-9)), 1)
    edges = start + width * np.arange(n + 1)
    idx = np.searchsorted(distance, edges, side="left")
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


def _section_histories(hist, sec: Section, distance: np.ndarray, t0: float, t: np.ndarray):
    """The binned histories of one section as an xarray Dataset (dim distance)."""
    import xarray as xr

    edges, idx = _bins(distance, sec.start, sec.end, HISTORY_BIN_M)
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


def run_route(route, case: Case, out_dir=None, *, stiffness="analytical",
              seed: int | None = None, progress: bool = True, full_histories: bool = False,
              max_memory: float | None = None) -> RouteResult:
    """Check a route against the case and run the vehicle along it section by section.

    Piecewise (module docstring): each uphill (or level) section one steady run at its grade
    and target speed on the case's track, a curve section on its constant curve and cant;
    continuity between sections not modelled; transitions and vertical curves quasi-static;
    downhill sections not run.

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
        Irregularity seed of the first section (section k uses seed + k); default the case's.
    progress : bool
        A progress bar by distance [m].
    full_histories : bool
        Also write every section's full-rate histories.
    max_memory : float, optional
        Memory limit of one section's run [bytes] (default: the machine's).

    Raises
    ------
    rackdyn.meshes.route.RouteError
        A route the vehicle cannot run, naming the section.
    """
    from tqdm.auto import tqdm

    from rackdyn.rom.contact.mesh_force import mean_stiffness
    from rackdyn.rom.dynamics.integrator import single_thread_blas
    from rackdyn.rom.dynamics.simulate import simulate_batch, write_histories
    from rackdyn.rom.stiffness.model import stiffness_model
    from rackdyn.rom.vehicle.drive import check_adhesion

    if not isinstance(route, Route):
        route = load_route(route)
    al = check_route(route, case)
    base_seed = int(case.operation.seed if seed is None else seed)
    for sec in route.sections:  # refuse before any run
        if sec.grade >= 0.0:
            try:
                check_adhesion(section_run_case(case, route, sec), sec.grade)
            except RouteError:
                raise
            except ValueError as exc:
                raise RouteError(f"[{sec.label}] {exc}") from None
    wall0, cpu0 = time.perf_counter(), time.process_time()
    static_load = static_wheel_loads(case)
    rows, parts, runs, entry_rows = [], [], {}, []
    entries = {sec.index for sec in rack_entries(route)}
    clock, simulated = 0.0, 0.0
    with single_thread_blas():
        model = stiffness if hasattr(stiffness, "evaluate_space") else \
            stiffness_model(case, stiffness)
        k_mean = mean_stiffness(model)
        bar = tqdm(total=round(route.length, 1), disable=not progress, unit="m",
                   desc="route")
        for sec in route.sections:
            v = sec.schedule.speed
            duration = sec.length / v
            row = {"section": sec.index + 1, "name": sec.name, "start_m": sec.start,
                   "end_m": sec.end, "traction": sec.traction,
                   "grade_permille": 1e3 * sec.grade, "speed_kmh": 3.6 * v,
                   "run_time_s": duration}
            row.update(section_geometry(section_run_case(case, route, sec), al, sec, v, k_mean))
            if sec.index in entries:
                entry, sweep_rows = _entry(case, al, sec, k_mean, base_seed + sec.index)
                row.update(entry)
                entry_rows.extend(sweep_rows)
            if sec.grade < 0.0:
                row["simulated"] = False
                row["note"] = "downhill: not run (the time loop climbs)"
            else:
                row["simulated"] = True
                row["note"] = ""
                sec_case = section_run_case(case, route, sec)
                bar.set_postfix_str(sec.name[:30])
                direction = travel_direction(sec_case)
                curve = section_curve(sec, al.contact_distance, direction)
                try:
                    res = simulate_batch(sec_case, model, sec.grade, v, duration=duration,
                                         seed=base_seed + sec.index, progress=False,
                                         channels=tuple(dict.fromkeys(
                                             INDEX_VARIABLES + CURVING_VARIABLES)),
                                         max_memory=max_memory, curve=curve)[0]
                except RouteError:
                    raise
                except ValueError as exc:
                    raise RouteError(f"[{sec.label}] {exc}") from None
                hist = res.histories
                t = np.asarray(res.time)
                distance = sec.start + v * t
                dt = float(t[1] - t[0]) if t.size > 1 else duration
                row.update(_mesh(res))
                row.update(_safety(hist, distance, dt, static_load))
                row.update(curving_figures(hist, curve, direction))
                parts.append(_section_histories(hist, sec, distance, clock, t))
                if full_histories:
                    runs[sec.index] = res
                simulated += float(t[-1] - t[0]) if t.size > 1 else 0.0
            clock += duration
            rows.append(row)
            bar.update(round(sec.length, 1))
        bar.close()
    summary = pd.DataFrame(rows)
    import xarray as xr

    histories = xr.concat(parts, dim="distance", join="outer", data_vars="all",
                          coords="different", compat="equals") if parts else xr.Dataset()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    histories.attrs.update({"route": route.name, "source": route.source,
                            "bin_m": HISTORY_BIN_M, "seed_first_section": base_seed})
    paths: dict[str, Path] = {}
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
            for k, res in runs.items():
                paths[f"section_{k + 1}"] = write_histories(
                    out / "sections" / f"{k + 1:02d}" / "histories.parquet", res)
            result = RouteResult(summary, histories, al, simulated, wall, cpu, paths)
            from rackdyn.validation.route_report import write_route_report

            paths["report"] = write_route_report(result, route, out)
        return result
    return RouteResult(summary, histories, al, simulated, wall, cpu, paths)
