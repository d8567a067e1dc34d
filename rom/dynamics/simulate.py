"""Vehicle-track coupled simulation of a rack railcar: the function API.

::

    from rackdyn.meshes.case import default_case
    from rackdyn.rom.dynamics.simulate import simulate, write_simulation
    result = simulate(default_case(), series, grade=0.1, speed=30 / 3.6, duration=20.0)
    result.histories["mesh_force"].sel(pinion=1)   # xarray, N
    write_simulation(result, "out/")        # histories.parquet, summary.csv

Units: SI like the case -- ``grade`` is tan(theta) (0.1 for 100 permille), ``speed`` in m/s
(30 km/h = 8.333 m/s), times in s. A
:class:`rackdyn.rom.contact.lamella_mesh.LamellaStiffness` (one stiffness per lamella of a
staggered rack) runs one mesh per pinion disc and records ``lamella_mesh_force``; the case's
rack errors (rackdyn.rom.track.rack_errors) are added to the offsets of the mesh channels.
Otherwise ``stiffness`` is anything with
``evaluate_space(x) -> k [N/m]`` (x the rack position of the pinion centre, m): a
:class:`rackdyn.rom.stiffness.fourier.FourierSeries`, a
:class:`rackdyn.rom.stiffness.lookup_table.StiffnessTable`, or a
number for
a constant stiffness [N/m]. The dynamics never calls a stiffness method.

Run
---
1. Assemble the system at each operating point (rackdyn.rom.dynamics.system), sample the FRA
irregularity of
   the case's class and seed along the path (rackdyn.rom.track.excitation).
2. Solve the static equilibrium on the grade on smooth track (rackdyn.rom.dynamics.equilibrium,
Newton).
3. Linearise and refuse a time step above the stability limit (rackdyn.rom.dynamics.integrator).
4. Integrate from t = -T_s (T_s = case.operation.settling_time: the irregularity is faded in
   over it) to t = duration with Zhai's method; record t >= 0 every
   case.operation.output_interval (rounded to a whole number of time steps, at least one).
   With T_s = 0 the irregularity is there from the first step (a start-up transient in the
   record; the statics are always solved on smooth track, where a static equilibrium exists).
   The record is float64 in memory, as the integration; case.operation.output_precision
   ("single", the default, or "double") is the precision of the files written
   (:data:`OUTPUT_DTYPES`: each stored single value is the float64 output rounded once).

Histories (:attr:`SimulationResult.histories`): an :class:`xarray.Dataset` per operating
point, coordinate ``time`` [s] and one variable per recorded quantity with its dimensions and
a ``units`` attribute (rackdyn.rom.dynamics.channels: ``mesh_force`` (time, pinion) in N,
``wheel_vertical_force`` (time, wheelset, side) in N, ``car_body_acceleration`` (time,
direction, position) in m/s^2, ...). Pinions are numbered from the front, wheelsets 1..4
from the front, sides left/right in the direction of travel (uphill). Wheel lateral force:
force of the wheel on the rail (creep, normal-force component on the conical tread, flange),
positive to the left (+y) for both wheels, so that left + right is the wheelset's
track-shifting force (rackdyn.rom.analysis.running_safety). The files keep the wide table of
flat channel names (``time_s``, ``mesh_force_1_N``, ``wheel_vertical_force_1_left_N``, ...):
:meth:`SimulationResult.to_dataframe`, :func:`write_histories`, :func:`read_histories`.
Summary: mean and RMS about the mean of every channel
(rackdyn.rom.analysis.statistics.rms_about_mean).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from numbers import Real
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.analysis.compiled_statistics import block_mean_and_rms
from rackdyn.rom.analysis.statistics import combine_mean_and_rms, mean_and_rms_about_mean
from rackdyn.rom.contact.mesh_force import (
    mean_stiffness,
    stiffness_range,
    tabulate_stiffness,
)
from rackdyn.rom.dynamics.channels import (
    Channel,
    channels_from_json,
    channels_to_json,
    histories_dataset,
    select_variables,
    wide_frame,
)
from rackdyn.rom.dynamics.compiled import Excitation, excitation_offsets
from rackdyn.rom.dynamics.equilibrium import (
    Equilibrium,
    linearise,
    static_equilibrium,
    with_reference_lift,
)
from rackdyn.rom.dynamics.integrator import (
    StabilityLimit,
    check_time_step,
    integrate,
    record_steps,
    stability_limit,
)
from rackdyn.rom.dynamics.system import TR_SIGNALS, BatchKernel, CoupledSystem, build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.track.excitation import build_excitation, ramp
from rackdyn.rom.track.rack_errors import add_rack_error_offsets, rack_errors
from rackdyn.rom.vehicle.motion import end_time, lowest_speed, reference_at

if TYPE_CHECKING:  # pandas is imported where a table is made (0.3 s of a command's start)
    import pandas as pd

__all__ = [
    "ChunkStatistics",
    "RunState",
    "SimulationResult",
    "prepare",
    "read_histories",
    "simulate",
    "simulate_batch",
    "summarise",
    "write_summary_csv",
    "summary_frame",
    "summary_statistics",
    "write_histories",
    "write_simulation",
]

PROGRESS_MIN_STEPS = 20_000
"""Runs with fewer steps show no progress bar."""

@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time histories and summary of one operating point.

    Attributes
    ----------
    time : numpy.ndarray (m,)
        Recording times [s] (t = 0 at the end of the settling time).
    record : numpy.ndarray (n_channels, m) or None
        The recorded channels, one row each, float64 (a view of the run's record; float32
        for a run with ``file_precision`` in single precision, :func:`simulate_batch`);
        None for a run that wrote its histories to a file as it went (``histories_to``):
        :meth:`held_record` reads them from :attr:`histories_file`.
    channels : tuple of rackdyn.rom.dynamics.channels.Channel
        The channel of each row of ``record`` (variable, coordinates, unit).
    statistics : (numpy.ndarray (n_channels,), numpy.ndarray (n_channels,))
        Mean and RMS about the mean of each channel (unit of the channel;
        :func:`summary_statistics`), in the order of ``channels``.
    metadata : dict
        Operating point and run data (grade, speed, time step, stability limit, ...).
    case : rackdyn.meshes.case.Case or None
        The case simulated (for :meth:`indices`).
    final_state : RunState or None
        The state at the run's last step (:class:`RunState`), to continue from.
    histories_file : pathlib.Path or None
        The histories file the run wrote as it went (``histories_to``); in place once the
        run returns (inside rackdyn.meshes.files.deferred_writes: when the group ends).

    The labelled histories are :attr:`histories` (an :class:`xarray.Dataset` built over
    ``record`` without copying it, on first use); :attr:`summary` the table of the
    statistics; :meth:`to_dataframe` gives the wide table of the files. Both tables are
    made on first use: pandas is not imported by a run (0.3 s of a command's start).
    """

    time: np.ndarray
    record: np.ndarray
    channels: tuple[Channel, ...]
    statistics: tuple[np.ndarray, np.ndarray]
    metadata: dict = field(default_factory=dict)
    case: Case | None = None
    final_state: RunState | None = None
    histories_file: Path | None = None

    def held_record(self) -> np.ndarray:
        """:attr:`record`, or for a run that wrote its histories as it went, the record read
        from :attr:`histories_file` (float64 of the file's values, (n_channels, m))."""
        if self.record is not None:
            return self.record
        if self.histories_file is None:
            raise ValueError("this result has neither a record nor a histories file")
        return _read_file(self.histories_file)[1]

    @functools.cached_property
    def summary(self) -> pd.DataFrame:
        """Index: flat channel name (``quantity``); columns ``mean`` and ``rms_about_mean``
        (unit of the channel): the table of ``summary.csv`` (:func:`summary_frame`)."""
        return summary_frame(*self.statistics, self.channels)

    @functools.cached_property
    def histories(self):
        """The labelled histories (:func:`rackdyn.rom.dynamics.channels.histories_dataset`):
        coordinate ``time`` [s], one variable per quantity with dims ``("time", *dims)`` and
        a ``units`` attribute; the run's metadata as attributes. Views of :attr:`record` (of
        the record read from :attr:`histories_file` for a run that wrote it as it went)."""
        return histories_dataset(self.time, self.held_record(), self.channels,
                                 self.metadata)

    @property
    def names(self) -> list[str]:
        """Flat names of the channels (the wide table's columns after ``time_s``)."""
        return [c.name for c in self.channels]

    def to_dataframe(self) -> pd.DataFrame:
        """The wide table: ``time_s`` and one column per channel by its flat name
        (``mesh_force_1_N``, ...), as ``histories.parquet`` holds it (a view of the
        record; :meth:`held_record`)."""
        return wide_frame(self.time, self.held_record(), self.channels)

    def indices(self) -> pd.DataFrame:
        """The ride and safety indices of the run
        (:func:`rackdyn.rom.analysis.indices.simulation_indices`): columns ``quantity``,
        ``value``, ``unit``."""
        from rackdyn.rom.analysis.indices import simulation_indices

        if self.case is None:
            raise ValueError("this result has no case (case=None); allowed: a result of "
                             "simulate, or simulation_indices(histories, case, grade, speed)")
        rows = simulation_indices(self.histories, self.case, self.metadata["grade"],
                                  self.metadata["speed_m_per_s"])
        import pandas as pd

        return pd.DataFrame(rows, columns=["quantity", "value", "unit"])

    def spectrum(self, variable: str = "mesh_force", window: str = "hann", **coords):
        """Amplitude spectrum of one channel, e.g. ``spectrum("mesh_force", pinion=1)``
        (:func:`rackdyn.rom.analysis.spectra.channel_spectrum`): (frequencies [Hz],
        amplitudes [the variable's unit])."""
        from rackdyn.rom.analysis.spectra import channel_spectrum

        return channel_spectrum(self.histories, variable, window=window, **coords)

    def to_parquet(self, path, precision: str | None = None, variables=None) -> Path:
        """Write the wide table to Parquet (:func:`write_histories`)."""
        return write_histories(path, self, precision=precision, variables=variables)

    def to_netcdf(self, path, precision: str | None = None) -> Path:
        """Write the labelled histories to a netCDF file (classic format, scipy's writer),
        atomically; ``precision`` "single" or "double" (default: the case's
        ``output_precision``). Read back with ``xarray.open_dataset(path)``."""
        dtype = OUTPUT_DTYPES[_precision(self, precision)]
        ds = self.histories.copy()
        ds.attrs = {k: _netcdf_attr(v) for k, v in self.metadata.items()}
        enc = {v: {"dtype": np.dtype(dtype).name} for v in ds.data_vars}

        def write(tmp):
            ds.to_netcdf(tmp, engine="scipy", encoding=enc)

        return atomic_write(path, write)


@dataclass(frozen=True, eq=False)
class RunState:
    """The state at the end of a run, to start the next run from (a line run section after
    section, rackdyn.app.route): no static equilibrium and no settling time then.

    Attributes
    ----------
    vehicle : numpy.ndarray (size,)
        The row of the integrated state (q [m, rad], q' [m/s, rad/s], the creep-force states
        [N], the controllers' states), perturbations about the reference motion
        (rackdyn.rom.vehicle.bodies), in the layout of the run's system.
    track : dict or None
        The flexible track's window state (``q``, ``v`` [m, rad and their rates], the
        sleepers' irreversible displacements ``plastic`` [m], the contact forces ``forces``
        [N] and displacements ``disp`` [m] of the last step, the rails' lateral displacement at
        the wheels' contacts ``lateral`` [m]), window-local: valid for a next
        run whose reference starts at the same position within a rack segment (the window
        follows the vehicle by whole segments, rackdyn.rom.track.flexible). None on the
        lumped track.
    distance : float
        The reference's signed position at the run's end [m] (from s = 0 at run time 0, the
        end of the settling time): the ``position0`` increment of a run that continues this
        one.
    layout : rackdyn.rom.dynamics.layout.Layout or None
        The layout of ``vehicle``: a next run whose layout differs only in its channels (a
        steady run after a ramp or the other way round) takes the state before the channels
        and the lamella discs' forces; its channels are recomputed from them.
    speed : float
        The reference's signed speed at the run's end [m/s] (nan if not known).
    """

    vehicle: np.ndarray
    track: dict | None
    distance: float
    layout: object = None
    speed: float = math.nan


def _netcdf_attr(value):
    """A metadata value as a netCDF attribute (numbers and text; bools as 0/1)."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (int, float, str)):
        return value
    return str(value)


def _precision(result: SimulationResult, precision: str | None) -> str:
    p = result.metadata.get("output_precision", "double") if precision is None else precision
    if p not in OUTPUT_DTYPES:
        raise ValueError(f"precision={p!r} is not allowed; allowed: {', '.join(OUTPUT_DTYPES)}")
    return p


def _as_stiffness(stiffness):
    if isinstance(stiffness, Real) and not isinstance(stiffness, bool):
        k = float(stiffness)
        if not (math.isfinite(k) and k > 0.0):
            raise ValueError(f"stiffness={stiffness!r} is not allowed; allowed: > 0 N/m")
        return StiffnessTable.constant(k)
    if not callable(getattr(stiffness, "evaluate_space", None)):
        raise ValueError(
            f"stiffness={stiffness!r} is not allowed; allowed: an object with "
            "evaluate_space(x) -> k [N/m] (FourierSeries, StiffnessTable) or a number in N/m"
        )
    return stiffness


def _grade(value) -> float:
    g = float(value)
    if not (math.isfinite(g) and 0.0 <= g <= 0.5):
        raise ValueError(
            f"grade={g:g} ({g * 1e3:g} permille) is not allowed; allowed: tan(theta) from 0 "
            "to 0.5, i.e. 0 to 500 permille (SI like the case: 100 permille is grade=0.1)"
        )
    return g


def _speed(value) -> float:
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= 200.0 / 3.6):
        raise ValueError(
            f"speed={v:g} m/s ({v * 3.6:g} km/h) is not allowed; allowed: 0 < speed <= "
            "55.6 m/s, i.e. 200 km/h "
            "(SI like the case: 30 km/h is speed=8.333)"
        )
    return v


def _positive(name: str, value, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}={v:g} {unit} is not allowed; allowed: a finite value > 0 "
                         f"{unit}")
    return v


@dataclass(frozen=True, eq=False)
class Prepared:
    """Everything a run needs, before integrating (see :func:`prepare`)."""

    systems: list[CoupledSystem]
    kernel: BatchKernel
    stiffness_callable: object
    equilibria: list[Equilibrium]
    limits: list[StabilityLimit]
    offsets: object
    time_step: float
    n_steps: int
    record_start: int
    record_every: int
    settling_time: float
    duration: float
    seed: int
    track_class: int
    irregularity: bool
    metadata: dict
    forces: object = None


OUTPUT_DTYPES = {"single": np.float32, "double": np.float64}
"""File dtype of each ``[operation] output_precision`` (meshes/default_case.toml says why
single is the default: half the file, 7 significant digits); the record in memory is float64."""


def prepare(case: Case, stiffness, grades: Sequence[float], speeds: Sequence[float], *,
            duration: float | None = None, seed: int | None = None,
            time_step: float | None = None, track_class: int | None = None,
            irregularity: bool = True, output_every: int | None = None,
            settling_time: float | None = None, channels=None,
            max_memory: float | None = None, curve=None,
            position0: float = 0.0, alignment=None, speed_ramp=None,
            streamed: bool = False) -> Prepared:
    """Assemble, solve the statics and check the step for a batch (arguments of simulate;
    ``channels``, ``position0``, ``alignment`` and ``speed_ramp`` as in :func:`simulate_batch`).

    Before the irregularity is sampled or the record allocated, the run's memory estimate
    (rackdyn.rom.dynamics.resources.simulation_estimate) is checked against ``max_memory``
    [bytes] (default: this machine's memory): a request too large raises
    rackdyn.meshes.resources.MemoryLimitError (a ValueError) with the figure needed, the
    figure available and what to change."""
    if not isinstance(case, Case):
        raise ValueError(f"case={case!r} is not allowed; allowed: a rackdyn.meshes.case.Case")
    k_obj = _as_stiffness(stiffness)
    op = case.operation
    # each track model its own step, the lumped track a smaller one for a run whose speed
    # varies (a [braking] coast or stop, a speed ramp: rackdyn.meshes.case.Case.track_time_step)
    varies = case.speed_varies or speed_ramp is not None
    dt = _positive("time_step", case.track_time_step(varies) if time_step is None
                   else time_step, "s")
    step_name = case.track_time_step_key(varies) if time_step is None else "time_step"
    duration = _positive("duration", op.duration if duration is None else duration, "s")
    settle = float(op.settling_time if settling_time is None else settling_time)
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settling_time={settling_time!r} is not allowed; allowed: >= 0 s")
    seed = int(op.seed if seed is None else seed)
    if seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed; allowed: integers >= 0")
    cls = int(op.track_class if track_class is None else track_class)
    if cls not in range(1, 7):
        raise ValueError(f"track_class={track_class!r} is not allowed; allowed: 1 to 6")
    if output_every is None:
        output_every = max(1, int(round(op.output_interval / dt)))
    if isinstance(output_every, bool) or int(output_every) != output_every or output_every < 1:
        raise ValueError(f"output_every={output_every!r} is not allowed; allowed: integers >= 1")
    output_every = int(output_every)

    k_fast = tabulate_stiffness(k_obj)
    k0 = mean_stiffness(k_obj)
    k_lo, k_hi = stiffness_range(k_obj)
    if k_lo <= 0.0:
        raise ValueError(f"stiffness has minimum {k_lo:.4g} N/m; allowed: k(x) > 0 N/m")
    from rackdyn.rom.analysis.stop_limits import check_stop

    for g in sorted(set(grades)):  # a stop beyond what adhesion and the rack allow
        check_stop(case, g)
    n_lam = int(getattr(k_fast, "count", 1))  # one mesh per lamella: LamellaStiffness
    # the flexible track solves its own reference lift below: no lumped statics for it
    systems = [build_system(case, g, v, k0, lamellae=n_lam, curve=curve, speed_ramp=speed_ramp,
                            solve_lift=case.track.model != "flexible")
               for g, v in zip(grades, speeds, strict=True)]
    if channels is not None:
        systems = _select_channels(systems, channels)
    terms = None
    if alignment is not None:  # a grade varying along the track (rackdyn.rom.dynamics.alignment)
        from rackdyn.rom.dynamics.alignment import AlignmentTerms

        terms = [AlignmentTerms(s, alignment) for s in systems]
        start = [_start_force(s, a, settle) for s, a in zip(systems, terms, strict=True)]
        systems = [dataclasses.replace(
            s, constant_force=s.constant_force + np.pad(df, (0, s.constant_force.size
                                                              - df.size)),
            start_terms=(df, _start_offset(s, a, settle)))
            for s, a, df in zip(systems, terms, start, strict=True)]
    _check_memory(case, systems, duration, dt, output_every, settle, max_memory, streamed)
    kernel = BatchKernel(systems, k_fast)
    flexible = case.track.model == "flexible"  # rackdyn.rom.dynamics.flexible_coupling
    if flexible:  # imported here: its sparse track model (scipy.sparse) is the flexible's
        from rackdyn.rom.dynamics.flexible_coupling import (
            CompiledFlexibleKernel,
            couple_flexible,
            flexible_equilibrium,
            flexible_reference_lift,
            track_stability_limit,
        )
    couplings = [couple_flexible(s) for s in systems] if flexible else None
    n_settle = int(round(settle / dt))
    motion = np.stack([s.motion for s in systems])
    t_end = max(end_time(m, duration, case.braking.hold_time) for m in motion)
    n_steps = n_settle + int(round(t_end / dt))
    t_start = -n_settle * dt
    wheel_x, pin_x = systems[0].wheel_x, systems[0].pinion_x
    ends = np.concatenate([wheel_x, pin_x])  # no pinion with adhesion-only traction
    # the reference's extreme positions over the run (monotonic: one direction per run)
    s_ends = np.array([[reference_at(t, m)[0] for t in (t_start, t_start + n_steps * dt)]
                       for m in motion])
    pos0 = float(position0)
    if not math.isfinite(pos0):
        raise ValueError(f"position0={position0!r} is not allowed; allowed: a finite track "
                         "position in m")
    x_lo = float(s_ends.min() + ends.min()) + pos0
    x_hi = float(s_ends.max() + ends.max()) + pos0
    band = (op.irregularity_min_wavelength, op.irregularity_max_wavelength)
    exc = build_excitation(x_lo, x_hi, cls, seed, band, t_start, settle, irregularity)

    x0, dx, coef = exc.coefficient_table()
    e_ptr, e_idx, e_val = kernel.ex

    base_kernel = kernel  # the flexible track wraps it below; the offsets stay the vehicle's

    # the irregularity and the rack's tooth positions at track position position0 + s + x
    exc_data = Excitation(float(t_start), float(dt), np.ascontiguousarray(motion),
                          np.ascontiguousarray(np.asarray(wheel_x, float) + pos0),
                          np.ascontiguousarray(np.asarray(pin_x, float) + pos0),
                          float(t_start), float(settle),
                          float(x0), float(dx), coef, e_ptr, e_idx, e_val,
                          base_kernel.constant_offset, int(base_kernel.layout.TR.start))

    errors = rack_errors(case)  # None: the ideal rack (rackdyn.rom.track.rack_errors)
    lay0 = base_kernel.layout
    error_channels = {"MD": lay0.MD.start, "MR": lay0.MR.start, "EJ": lay0.EJ.start,
                      "EJR": lay0.EJR.start, "KW": lay0.KW.start, "n_kw": lay0.n_kw,
                      "LZ": lay0.LZ.start, "LZR": lay0.LZR.start,
                      "lamellae": lay0.n_lamellae}

    def offsets(steps, rough=True, aligned=True):
        """Channel offsets (len(steps), batch, nq) (rackdyn.rom.dynamics.compiled); without the
        alignment's (``aligned`` False: the reference lift's level, straight statics)."""
        st = np.ascontiguousarray(steps, dtype=np.int64)
        out = np.empty((st.size, base_kernel.batch, base_kernel.layout.nq))
        excitation_offsets(out, st, bool(rough and irregularity), exc_data)
        if errors is not None and rough:  # the rack's errors, faded in as the irregularity
            times = t_start + st * dt
            # the pinions' rack positions from the reference s(t) and v(t) (the channels TR
            # that excitation_offsets wrote), as the irregularity's
            tr = base_kernel.layout.TR
            s_ref = out[:, :, tr.start + TR_SIGNALS.index("position")].copy()
            v_ref = out[:, :, tr.start + TR_SIGNALS.index("speed")].copy()
            add_rack_error_offsets(out, s_ref, v_ref, np.asarray(pin_x, float) + pos0, errors,
                                   case.gear.pressure_angle, error_channels,
                                   ramp(times, t_start, settle),
                                   exc.rack_alignment if irregularity else None)
        if terms is not None and aligned:  # the alignment's terms
            tr = base_kernel.layout.TR.start
            for b, a in enumerate(terms):
                out[:, b] += a.offsets(out[:, b, tr + TR_SIGNALS.index("position")],
                                       out[:, b, tr + TR_SIGNALS.index("speed")],
                                       out[:, b, tr + TR_SIGNALS.index("feed_forward_switch")])
        return out

    step_forces = None
    if terms is not None:
        step_forces = _alignment_forces(terms, start, base_kernel.layout.TR.start)

    off0 = offsets([0], rough=False)[0]  # statics: smooth track
    if flexible:
        # where the engagement depth is nominal (the vehicle standing on level track, the
        # mesh open) on this track: the lift channels dz count from there (build_system
        # solved it on the lumped track; rackdyn.rom.dynamics.equilibrium)
        lift = flexible_reference_lift(systems[0], k_fast,
                                       offsets([0], rough=False, aligned=False)[0, 0],
                                       float(reference_at(t_start, systems[0].motion)[0]))
        base_kernel.constant_offset[:, base_kernel.layout.LZ] = -lift  # exc_data.c0 too
        off0 = offsets([0], rough=False)[0]
        systems = [with_reference_lift(s, lift) for s in systems]
        couplings = [couple_flexible(s) for s in systems]
    lift = systems[0].reference_lift
    equilibria, limits, tracks, forces = [], [], [], []
    pitch = pinion_rack_geometry(case).pitch
    k_max = StiffnessTable.constant(k_hi)
    for b, sys in enumerate(systems):
        if flexible:
            cp = couplings[b]
            eq, q_track = flexible_equilibrium(cp, k_fast, off0[b],
                                             cp.reference_position(t_start))
            tracks.append(q_track)
            forces.append(cp.contact_forces(eq.state, len(cp.cos_a)))
            sys = cp.system
        else:
            eq = static_equilibrium(sys, k_fast, off0[b])
        equilibria.append(eq)
        lim = stability_limit(linearise(sys, k_max, eq), sys.mass,
                              sys.dof_names)
        if flexible:
            lim = track_stability_limit(lim, cp, k_hi)
        if sys.variable_speed:  # the step must hold at the lowest speed too (rom.vehicle.motion)
            if b == 0:  # once per batch: at low speed the grade and speed hardly change it
                rest = _standstill_limit(sys, eq, k_max, cp if flexible else None, k_hi,
                                         lowest_speed(sys.motion))
            lim = min(lim, rest, key=lambda x: x.time_step)
        limits.append(lim)
        fastest = max(abs(sys.motion[1]), abs(sys.motion[8]))  # a ramp's higher end speed
        check_time_step(dt, lim, fastest / pitch, step_name)
    if flexible:
        # the compiled loop (rackdyn.rom.dynamics.compiled_flexible); its NumPy reference is
        # rackdyn.rom.dynamics._reference.FlexibleKernel
        kernel = CompiledFlexibleKernel(couplings, k_fast, tracks, forces, dt, t_start)
    meta = {
        "time_step_s": dt, "duration_s": duration, "settling_time_s": settle, "seed": seed,
        "track_class": cls, "irregularity": bool(irregularity),
        "output_interval_s": dt * output_every, "stiffness": repr(k_obj),
        "mesh_k0_N_per_m": k0, "mesh_k_min_N_per_m": k_lo, "mesh_k_max_N_per_m": k_hi,
        "case_source": case.source, "output_precision": op.output_precision,
        "reference_lift_m": [float(x) for x in lift], "run_time_s": float(t_end),
        # "braking_mode", not "mode": scipy's netCDF writer keeps its own file mode in an
        # attribute of that name, which a global attribute "mode" would overwrite (to_netcdf)
        "braking_mode": case.braking.mode, "braking_event": case.braking.event,
        "curvature_1_per_m": systems[0].curve.curvature, "cant_rad": systems[0].curve.cant,
    }
    return Prepared(systems, kernel, k_fast, equilibria, limits, offsets, dt, n_steps,
                    n_settle, output_every, settle, duration, seed, cls, bool(irregularity),
                    meta, step_forces)


def _start_force(system, terms, settling_time: float) -> np.ndarray:
    """The alignment's force change (n_veh,) at the run's first step (the reference at
    t = -settling_time), which F_0 holds so that the statics stand on the track there."""
    s0, v0 = reference_at(-float(settling_time), system.motion)[:2]
    return terms.forces(np.array([s0]), np.array([v0]))[0]


def _start_offset(system, terms, settling_time: float) -> np.ndarray:
    """The alignment's channel offsets (nq,) at the run's first step (:func:`_start_force`),
    which the statics' continuation scales with the force (rackdyn.rom.dynamics.equilibrium)."""
    s0, v0 = reference_at(-float(settling_time), system.motion)[:2]
    return terms.offsets(np.array([s0]), np.array([v0]))[0]


def _alignment_forces(terms, start, tr: int):
    """forces(steps, off, f0) of rackdyn.rom.dynamics.integrator.integrate: F_0 (which holds
    the change at the first step ``start``, :func:`_start_force`) plus the alignment's change
    since the first step, at each step's reference position and speed (the offsets' channels
    TR)."""
    i_s, i_v = tr + TR_SIGNALS.index("position"), tr + TR_SIGNALS.index("speed")

    def forces(steps, off, f0):
        out = np.repeat(np.asarray(f0, float)[None], len(steps), axis=0)
        for b, a in enumerate(terms):
            df = a.step_forces(off[:, b, i_s], off[:, b, i_v]) - start[b]
            out[:, b, : df.shape[1]] += df
        return out

    return forces


def _check_memory(case, systems, duration, dt, output_every, settle, max_memory,
                  streamed: bool = False) -> None:
    """Refuse a batch whose estimated memory exceeds ``max_memory`` [bytes] (None: this
    machine's), before anything large is allocated (``streamed``: a run writing its
    histories as it goes, rackdyn.rom.dynamics.resources.simulation_estimate)."""
    from rackdyn.meshes.resources import check_memory

    from .resources import channels_of, simulation_estimate

    est = simulation_estimate(case, duration, max(s.speed for s in systems),
                              channels_of(case, len(systems[0].output_names)), len(systems),
                              time_step=dt, output_every=output_every, settling_time=settle,
                              streamed=streamed)
    check_memory(est, max_memory, "shorten duration, lengthen [operation] output_interval_s "
                 "(or output_every), record fewer channels or simulate fewer points at once")


def _standstill_limit(system, equilibrium, k_max, coupling, k_hi,
                      speed: float = 0.0) -> StabilityLimit:
    """The stability limit of the explicit step at the lowest speed |v| = ``speed`` [m/s] of a
    run whose speed varies (rackdyn.rom.vehicle.motion.lowest_speed: 0 for a stop, standing
    still, the creep states at rest, no running resistance; a ramp's lower end speed; the
    regularised speed max(|v|, v_eps) sets the creep states' rates), linearised about the
    run's static state with the offsets of that speed."""
    lay = system.layout
    rest = system.smooth_offset(speed=system.direction * float(speed))
    off = np.array(equilibrium.offset, dtype=float)
    for sl in (lay.TR, lay.FF):
        off[sl] = rest[sl]
    eq = dataclasses.replace(equilibrium, offset=off)
    lim = stability_limit(linearise(system, k_max, eq), system.mass, system.dof_names)
    if coupling:
        from rackdyn.rom.dynamics.flexible_coupling import track_stability_limit

        lim = track_stability_limit(lim, coupling, k_hi)
    where = "standing still" if speed == 0.0 else f"at {speed:.4g} m/s"
    return dataclasses.replace(lim, critical_state=f"{lim.critical_state} ({where})")


def _select_channels(systems, channels):
    """The systems recording only the channels of the variables ``channels`` (names of
    rackdyn.rom.dynamics.channels.VARIABLES; the flexible track's own outputs are always
    recorded)."""
    own = systems[0].output_channels
    chosen = select_variables(own, channels)
    if not chosen:
        have = ", ".join(dict.fromkeys(c.variable for c in own))
        raise ValueError(f"channels={list(channels)[:5]!r} selects none of the vehicle's "
                         f"output channels; allowed: at least one of its variables ({have})")
    where = {c: i for i, c in enumerate(systems[0].output_channels)}
    idx = np.array([where[c] for c in chosen])
    # each output is its own sparse row of the output matrix: a subset records the same values
    return [dataclasses.replace(s, output_channels=chosen,
                                output_matrix=np.ascontiguousarray(s.output_matrix[:, idx]),
                                output_offset=np.ascontiguousarray(s.output_offset[idx]))
            for s in systems]


def summary_statistics(record: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean, RMS about the mean) of every row of ``record`` (channels, times), each (n,)
    (rackdyn.rom.analysis.statistics.mean_and_rms_about_mean, the formula of
    rms_about_mean)."""
    values = np.asarray(record)
    # Channel by channel along the contiguous time axis of each row: one channel and its
    # temporary (0.8 MB at 20 s, 5 kHz) stay in the cache for all three passes, and the mean
    # is computed once. Profiled (20 s simulated, load 6): 0.024 s in blocks of whole
    # channels of 1 MiB (before; the mean taken twice), 0.0134 s like this. The same
    # reductions along the same contiguous axis: the same bits (tests/test_simulate.py).
    # A record in time-major order (from elsewhere) is copied into channel rows first.
    rows = values if values.flags.c_contiguous else np.ascontiguousarray(values)
    mean, rms = np.empty(rows.shape[0]), np.empty(rows.shape[0])
    for j, row in enumerate(rows):
        mean[j], rms[j] = mean_and_rms_about_mean(row)
    return mean, rms


class ChunkStatistics:
    """Mean and RMS about the mean of every channel of a run, from its records chunk by
    chunk (the ``on_records`` of rackdyn.rom.dynamics.integrator.integrate: float64 blocks
    (batch, channels, k) in time order): each chunk's own (:func:`summary_statistics`'s
    formula, rackdyn.rom.analysis.statistics.mean_and_rms_about_mean, in its compiled loop
    rackdyn.rom.analysis.compiled_statistics.block_mean_and_rms) joined to the
    previous ones' (rackdyn.rom.analysis.statistics.combine_mean_and_rms). The whole
    record's values to about 1e-15 relative (tests/test_simulate.py), without the float64
    record."""

    def __init__(self):
        self.count = 0
        self.mean = self.rms = None

    def __call__(self, block: np.ndarray) -> None:
        k = block.shape[-1]
        mean, rms = block_mean_and_rms(block)
        if self.count == 0:
            self.mean, self.rms = mean, rms
        else:
            _, self.mean, self.rms = combine_mean_and_rms(self.count, self.mean, self.rms,
                                                          k, mean, rms)
        self.count += k

    def of(self, b: int, shape) -> tuple[np.ndarray, np.ndarray]:
        """(mean, RMS) (channels,) of operating point ``b`` (``shape``: its record's, for a
        run that recorded nothing: NaN as the mean of no values)."""
        if self.count == 0:
            return np.full(shape[0], np.nan), np.full(shape[0], np.nan)
        return np.array(self.mean[b]), np.array(self.rms[b])


def summary_frame(mean, rms, channels) -> pd.DataFrame:
    """The summary table of :func:`summary_statistics`: indexed by the flat channel names
    (``quantity``), columns ``mean`` and ``rms_about_mean``, as summary.csv holds them."""
    import pandas as pd

    return pd.DataFrame(
        {"mean": mean, "rms_about_mean": rms},
        index=pd.Index([c.name for c in channels], name="quantity"),
    )


def summarise(record: np.ndarray, channels) -> pd.DataFrame:
    """Mean and RMS about the mean of every channel (rows of ``record`` (channels, times))
    (:func:`summary_statistics`); indexed by the flat channel names (``quantity``), as
    summary.csv holds them (:func:`summary_frame`)."""
    return summary_frame(*summary_statistics(record), channels)


def simulate_batch(case: Case, stiffness, grades=None, speeds=None, *,
                   duration: float | None = None, seed: int | None = None,
                   progress: bool = True, time_step: float | None = None,
                   track_class: int | None = None, irregularity: bool = True,
                   output_every: int | None = None,
                   settling_time: float | None = None,
                   channels=None, max_memory: float | None = None,
                   curve=None, position0: float = 0.0,
                   initial=None, file_precision: bool = False,
                   alignment=None, speed_ramp=None,
                   histories_to=None) -> list[SimulationResult]:
    """Simulate several operating points of one case as one batch (leading case axis).

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
    stiffness : FourierSeries, StiffnessTable, object with evaluate_space, or float [N/m]
    grades, speeds : float or sequence of float, optional
        tan(theta) [-] and v [m/s]; broadcast against each other; None: the case's value.
    duration, seed, progress, time_step, track_class, irregularity, output_every,
    settling_time
        As in :func:`simulate`.
    channels : sequence of str, optional
        Record only the channels of these variables (names of
        rackdyn.rom.dynamics.channels.VARIABLES, e.g.
        :data:`rackdyn.rom.analysis.indices.INDEX_VARIABLES`, what a sweep's indices read);
        default all. Fewer channels: less recording, smaller histories; the recorded values
        are the same. The flexible track's outputs are always recorded.
    curve : rackdyn.rom.dynamics.curve.TrackCurve, optional
        Run every operating point on this constant-radius curve with cant (curvature
        [1/m], cant [rad]; rackdyn.rom.dynamics.curve); None: straight track.
    position0 : float, default 0
        Track position [m] of the reference's s = 0: the irregularity and the rack's teeth
        (the mesh stiffness's phase, the rack's errors) are those at position0 + s + x. A run
        that continues another from its end position gives a continuous track.
    initial : RunState or sequence of RunState, optional
        Start from these states (one per point, or one for all; :attr:`SimulationResult.
        final_state` of a previous run of the same layout) instead of the static equilibrium;
        on the flexible track the window's state too. Give ``settling_time=0`` with it (the
        state is already on the irregular track). The statics are still solved (the stability
        limit is linearised about them).
    file_precision : bool, default False
        True: record in the case's ``output_precision`` (the files' precision; for a caller
        that only writes the files, ``rackdyn simulate``). In single precision the record is
        float32, half the memory (:class:`~rackdyn.rom.dynamics.integrator.ChunkRecord`;
        each value the float64 output rounded once, the values the files hold either way),
        and the statistics come from the float64 outputs chunk by chunk
        (:class:`ChunkStatistics`): equal to those of the float64 record to about 1e-15
        relative, not to the bit. False: the float64 record.
    alignment : rackdyn.rom.dynamics.alignment.TrackAlignment, optional
        The grade angle theta(X), curvature kappa(X) and cant phi(X) along the track
        coordinate X = s + x (the reference's position plus the vehicle coordinate; +x
        uphill): gravity, the vertical curves' centripetal and chord terms, the transitions'
        unbalanced force, chord and twist, the creepages' curvature and the feed-forward follow
        them step by step (rackdyn.rom.dynamics.alignment); the system is assembled at
        ``grades`` and ``curve`` (the base). None: the base everywhere (bit for bit the run
        without it).
    speed_ramp : rackdyn.rom.vehicle.motion.SpeedRamp, optional
        The reference speed changes from ``speed_ramp.start_speed`` to each point's speed
        at ``speed_ramp.rate`` from ``speed_ramp.start_time`` on, then holds it
        (rackdyn.rom.vehicle.motion; a case without a ``[braking]`` event). A ramp without a
        change (rate 0) is the steady run. ``initial`` may then be the final state of a
        steady run (and the other way round): the layouts differ only in the channels,
        which are recomputed.
    histories_to : sequence of path-like, optional
        One histories file per operating point, written as the run goes (each chunk's records
        in the case's ``output_precision``, rackdyn.rom.dynamics.histories_file: the bytes
        :func:`write_histories` writes of the same run held in memory), atomically
        (rackdyn.meshes.files.atomic_file: inside ``deferred_writes`` when its group ends;
        removed if the run fails). No record is held (each result's ``record`` is None, its
        ``histories_file`` the path; the statistics from the float64 outputs chunk by chunk,
        as with ``file_precision``): the memory and the first touch of a record's pages are
        not paid (``rackdyn simulate``).

    Returns
    -------
    list of SimulationResult
        One per operating point, in order; each with its :attr:`~SimulationResult.
        final_state`.
    """
    grades = np.atleast_1d(case.operation.grade if grades is None else grades).astype(float)
    speeds = np.atleast_1d(case.operation.speed if speeds is None else speeds).astype(float)
    try:
        grades, speeds = np.broadcast_arrays(grades, speeds)
    except ValueError:
        raise ValueError(
            f"grades (length {grades.size}) and speeds (length {speeds.size}) are not allowed "
            "together; allowed: equal lengths, or one of them a single value"
        ) from None
    grades = [_grade(g) for g in grades.ravel()]
    speeds = [_speed(s) for s in speeds.ravel()]
    paths = None if histories_to is None else [Path(p) for p in histories_to]
    if paths is not None and len(paths) != len(grades):  # refused before the statics
        raise ValueError(f"histories_to has {len(paths)} path(s); allowed: one per operating "
                         f"point ({len(grades)})")
    prep = prepare(case, stiffness, grades, speeds, duration=duration, seed=seed,
                   time_step=time_step, track_class=track_class, irregularity=irregularity,
                   output_every=output_every, settling_time=settling_time,
                   channels=channels, max_memory=max_memory, curve=curve,
                   position0=position0, alignment=alignment, speed_ramp=speed_ramp,
                   streamed=paths is not None)
    state = np.stack([eq.state for eq in prep.equilibria])
    if initial is not None:
        _start_from(prep, state, initial)
    show = bool(progress) and prep.n_steps >= PROGRESS_MIN_STEPS
    chans = prep.systems[0].output_channels + getattr(prep.kernel, "track_output_channels", ())
    times = (record_steps(prep.record_start, prep.n_steps, prep.record_every)
             - prep.record_start) * prep.time_step
    metas = [_point_metadata(prep, b) for b in range(len(prep.systems))]
    dtype = (OUTPUT_DTYPES[case.operation.output_precision]
             if file_precision or paths is not None else np.float64)
    stream = ChunkStatistics() if dtype != np.float64 or paths is not None else None
    with contextlib.ExitStack() as files:
        sink = stream
        if paths is not None:  # each point's file, written as the run goes
            writers = [files.enter_context(_streamed_histories(p, chans, dtype, metas[b],
                                                               times.size))
                       for b, p in enumerate(paths)]
            sink = _StreamedRecords(stream, writers, times)
        started, cpu_started = time.perf_counter(), time.process_time()
        _, out = integrate(prep.kernel, state, prep.time_step, prep.n_steps, prep.offsets,
                           prep.record_start, prep.record_every, progress=show,
                           output_dtype=None if paths is not None else dtype,
                           on_records=sink, forces=prep.forces)
        wall = time.perf_counter() - started
        cpu = time.process_time() - cpu_started
    finals = _final_states(prep, state)
    results = []
    shape = (len(chans), times.size)  # of each point's record
    for b in range(len(prep.systems)):
        record = None if paths is not None else out[b].T  # (channels, times): a view
        meta = {**metas[b], "wall_time_s": wall, "cpu_time_s": cpu}
        stats = summary_statistics(record) if stream is None else stream.of(b, shape)
        results.append(SimulationResult(times, record, chans, stats, meta, case, finals[b],
                                        None if paths is None else paths[b]))
    return results


def _point_metadata(prep: Prepared, b: int) -> dict:
    """The run metadata of operating point ``b`` known before the run (all but the wall and
    CPU times): the case's, the point's, its stability limit and statics."""
    sys, lim = prep.systems[b], prep.limits[b]
    meta = dict(prep.metadata)
    meta.update({
        "grade": sys.grade, "grade_permille": 1e3 * sys.grade, "speed_m_per_s": sys.speed,
        "speed_kmh": 3.6 * sys.speed, "stability_limit_s": lim.time_step,
        "stability_limit_undamped_s": lim.undamped_bound,
        "stability_limiting_mode": lim.describe(),
        "equilibrium_iterations": prep.equilibria[b].iterations,
        "equilibrium_residual": prep.equilibria[b].residual,
        "static_tangential_force_per_pinion_N": sys.controller.tangential_force,
        "batch_size": len(prep.systems),
        "simulated_time_s": prep.n_steps * prep.time_step,
    })
    return meta


@contextlib.contextmanager
def _streamed_histories(path: Path, chans, dtype, metadata: dict, n_records: int):
    """A histories file at ``path`` written as the run goes: the writer
    (rackdyn.rom.dynamics.histories_file.HistoriesWriter) on an atomic temporary, with the
    metadata :func:`write_simulation` gives a result's file (the same bytes)."""
    from rackdyn.meshes.files import atomic_file
    from rackdyn.rom.dynamics.histories_file import HistoriesWriter

    size = _histories_size((len(chans), n_records), dtype)
    with atomic_file(path, size_hint=size) as tmp, HistoriesWriter(
            tmp, [c.name for c in chans], dtype,
            _histories_keys(chans, _histories_metadata(metadata), True)) as writer:
        yield writer


class _StreamedRecords:
    """The ``on_records`` of a run writing its histories as it goes: each chunk's float64
    records (batch, channels, k) to the statistics and to each point's writer, with their
    times (``times`` (m,) s of all records, in order)."""

    def __init__(self, statistics: ChunkStatistics, writers, times: np.ndarray):
        self.statistics, self.writers, self.times = statistics, writers, times
        self.k = 0

    def __call__(self, block: np.ndarray) -> None:
        self.statistics(block)
        k = block.shape[-1]
        for writer, values in zip(self.writers, block, strict=True):
            writer.append(self.times[self.k:self.k + k], values)
        self.k += k


_TRACK_STATE = ("q", "v", "plastic", "_forces", "_d", "_lateral")
"""The flexible kernel's attributes a :class:`RunState` carries (its ``track`` keys without
the underscore)."""


def _start_from(prep: Prepared, state: np.ndarray, initial) -> None:
    """Put the states ``initial`` (RunState, one or one per row) into ``state`` and the
    flexible kernel, refusing a layout that differs."""
    rows = [initial] * state.shape[0] if isinstance(initial, RunState) else list(initial)
    if len(rows) != state.shape[0] or not all(isinstance(r, RunState) for r in rows):
        raise ValueError(f"initial={initial!r} is not allowed; allowed: a RunState or one "
                         f"per operating point ({state.shape[0]})")
    kernel = prep.kernel
    for b, r in enumerate(rows):
        v = np.asarray(r.vehicle, float)
        lay = prep.systems[b].layout
        if v.shape != state[b].shape and _same_but_channels(r.layout, lay):
            head = lay.QC.start  # q, q', F_c, the algebraic forces, the derivatives
            state[b, :head] = v[:head]
            state[b, lay.FJ] = v[r.layout.FJ]
            # the channels: recomputed from the state at the first step
        elif v.shape != state[b].shape:
            raise ValueError(f"initial state has {v.size} entries; allowed: {state[b].size} "
                             "(a final state of a run with the same layout)")
        else:
            state[b] = v
        if hasattr(kernel, "compiled_loop") and r.track is not None:
            for name in _TRACK_STATE:
                have = getattr(kernel, name)[b]
                new = np.asarray(r.track[name.lstrip("_")], float)
                if new.shape != have.shape:
                    raise ValueError(f"initial track state {name.lstrip('_')!r} has shape "
                                     f"{new.shape}; allowed: {have.shape} (the same track "
                                     "window)")
                getattr(kernel, name)[b] = new


def _same_but_channels(a, b) -> bool:
    """Whether the layouts a and b (rackdyn.rom.dynamics.layout.Layout) have the same state
    before the channels QC and the same lamella discs (the slices up to QC.start equal)."""
    if a is None or b is None:
        return False
    names = ("X", "V", "FC", "NF", "FL", "MZ", "FM", "KM", "FR", "TQ", "IN", "A", "DFC")
    return (all(getattr(a, k) == getattr(b, k) for k in names)
            and a.FJ.stop - a.FJ.start == b.FJ.stop - b.FJ.start)


def _final_states(prep: Prepared, state: np.ndarray) -> list[RunState]:
    """The :class:`RunState` of each row after the run (``state`` the integrated rows)."""
    kernel = prep.kernel
    t1 = (prep.n_steps - prep.record_start) * prep.time_step  # run time of the last step
    out = []
    for b, sys in enumerate(prep.systems):
        track = None
        if hasattr(kernel, "compiled_loop"):
            track = {n.lstrip("_"): np.array(getattr(kernel, n)[b]) for n in _TRACK_STATE}
        s1, v1 = reference_at(t1, sys.motion)[:2]
        dist = float(s1 - reference_at(0.0, sys.motion)[0])
        out.append(RunState(np.array(state[b]), track, dist, sys.layout, float(v1)))
    return out


def simulate(case: Case, stiffness, grade: float | None = None, speed: float | None = None,
             duration: float | None = None, seed: int | None = None, progress: bool = True,
             *, time_step: float | None = None, track_class: int | None = None,
             irregularity: bool = True, output_every: int | None = None,
             settling_time: float | None = None,
             max_memory: float | None = None, curve=None,
             file_precision: bool = False, histories_to=None) -> SimulationResult:
    """Simulate the rack railcar on its grade at constant speed over an FRA-irregular track.

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
        SI case (vehicle, track, operation sections).
    stiffness : FourierSeries, StiffnessTable, object with evaluate_space, or float
        Mesh stiffness k_m(x) [N/m] against the pinion's rack position x [m].
    grade : float, optional
        tan(theta) [-] (0.1 = 100 permille); default case.operation.grade.
    speed : float, optional
        Set speed v [m/s]; default case.operation.speed.
    duration : float, optional
        Recorded time [s] after the settling time; default case.operation.duration.
    seed : int, optional
        Irregularity seed; default case.operation.seed.
    progress : bool, default True
        tqdm bar for runs of at least PROGRESS_MIN_STEPS steps.
    time_step : float, optional
        dt [s]; default the case's step of its track model (case.time_step:
        ``[operation] time_step_s`` on the flexible track, ``lumped_time_step_s`` on the
        lumped track, at most ``lumped_variable_speed_time_step_s`` there for a coast or a
        stop). Refused above the stability limit.
    track_class : int, optional
        FRA class 1..6; default case.operation.track_class.
    irregularity : bool, default True
        False: smooth track.
    output_every : int, optional
        Record every n-th step; default round(case.operation.output_interval / dt), at
        least 1, so that the recorded interval is a whole multiple of dt (default 2e-4 s:
        5 kHz, above twice the highest track mode, ~1 kHz).
    settling_time : float, optional
        Fade-in time before t = 0 [s]; default case.operation.settling_time.
    max_memory : float, optional
        Memory limit [bytes] the run's estimate is checked against before anything large is
        allocated (rackdyn.rom.dynamics.resources.simulation_estimate); default this
        machine's memory.
    curve : rackdyn.rom.dynamics.curve.TrackCurve, optional
        A constant-radius curve with cant (curvature [1/m], cant [rad]) in the
        track-following frame (docs/theory/curving.md); default straight track.
    file_precision : bool, default False
        Record in the case's ``output_precision`` (as :func:`simulate_batch`).
    histories_to : path-like, optional
        Write the histories to this file as the run goes, holding no record (as
        :func:`simulate_batch`; ``rackdyn simulate``).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Bad argument (named in the message) or a time step above the stability limit.
    rackdyn.meshes.resources.MemoryLimitError
        (a ValueError) the run needs more memory than ``max_memory``: the message and the
        attributes ``needed``, ``available`` [bytes] and ``change`` say what to change.
    """
    return simulate_batch(case, stiffness, grade, speed, duration=duration, seed=seed,
                          progress=progress, time_step=time_step, track_class=track_class,
                          irregularity=irregularity, output_every=output_every,
                          settling_time=settling_time, max_memory=max_memory,
                          curve=curve, file_precision=file_precision,
                          histories_to=None if histories_to is None else [histories_to])[0]


#: Metadata that measures the run rather than describes it (kept out of histories.parquet).
_TIMINGS = ("wall_time_s", "cpu_time_s")


def write_histories(path, result: SimulationResult, metadata: dict | None = None, *,
                    precision: str | None = None, variables=None) -> Path:
    """Write a result's histories as the wide table to Parquet at ``path``, atomically.

    Columns ``time_s`` (float64) and one per channel by its flat name
    (:meth:`SimulationResult.to_dataframe`), in ``precision`` ("single": float32, "double":
    float64; default: the case's ``output_precision``), by row groups
    (rackdyn.rom.dynamics.histories_file: the same bytes as the file a run writes as it goes,
    :func:`simulate_batch`'s ``histories_to``). ``variables``: write only the channels of
    these variables (names of rackdyn.rom.dynamics.channels.VARIABLES; default all).
    ``metadata`` (str -> str) goes into the schema metadata beside pandas' own and the
    channel list (key ``rackdyn_channels``, :func:`read_histories`); the pandas frame read
    back equals the wide table. The one writer of histories held in memory
    (:func:`write_simulation`, the kept points of rackdyn.app.sweep).
    """
    from rackdyn.rom.dynamics.histories_file import HistoriesWriter

    if not isinstance(result, SimulationResult):
        raise ValueError(f"result={result!r} is not allowed; allowed: a SimulationResult")
    dtype = OUTPUT_DTYPES[_precision(result, precision)]
    chans, record = result.channels, result.held_record()
    if variables is not None:
        chosen = select_variables(chans, variables)
        if not chosen:
            raise ValueError(f"variables={list(variables)!r} selects none of the result's "
                             "channels")
        rows = [i for i, c in enumerate(chans) if c in set(chosen)]
        chans, record = chosen, record[rows]

    def write_parquet(tmp):
        # The schema pandas' own conversion gives (its pandas metadata included); the
        # columns as Arrow arrays over NumPy memory: the same file as pa.Table.from_pandas
        # of the wide table (tests/test_simulate.py).
        with HistoriesWriter(tmp, [c.name for c in chans], dtype,
                             _histories_keys(chans, metadata, variables is None)) as writer:
            writer.write_record(np.asarray(result.time, float), record)

    # the size of the values: what a full disk's message names as needed (plain encoding)
    return atomic_write(path, write_parquet, size_hint=_histories_size(record.shape, dtype))


def _histories_keys(chans, metadata: dict | None, all_channels: bool) -> dict[bytes, bytes]:
    """rackdyn's schema metadata of a histories file: ``metadata`` (str -> str), the channel
    list (``rackdyn_channels``) and whether they are all of the run's
    (``rackdyn_all_channels``)."""
    extra = {k.encode(): v.encode() for k, v in (metadata or {}).items()}
    extra[b"rackdyn_channels"] = channels_to_json(chans).encode()
    extra[b"rackdyn_all_channels"] = b"1" if all_channels else b"0"
    return extra


def _histories_size(shape, dtype) -> float:
    """The size [bytes] of a record of ``shape`` (channels, times) in a histories file of
    ``dtype`` with its time column (plain encoding): what a full disk's message names."""
    return float((shape[0] * np.dtype(dtype).itemsize + 8) * shape[1])


def _histories_metadata(metadata: dict) -> dict[str, str]:
    """The ``rackdyn`` key of a histories file: the run's metadata as JSON without what
    measures the run (:data:`_TIMINGS`: wall and CPU times differ from run to run, so that
    the same inputs give the same bytes, tests/test_determinism.py)."""
    return {"rackdyn": json.dumps({k: v for k, v in metadata.items() if k not in _TIMINGS},
                                  default=str, sort_keys=True)}


def write_summary_csv(fh, result: SimulationResult) -> None:
    """Write summary.csv's table to the text file ``fh``: header ``quantity,mean,
    rms_about_mean``, one row per channel, the values as ``DataFrame.to_csv`` of
    :attr:`SimulationResult.summary` writes them (NumPy's shortest repr, NaN empty), without
    importing pandas; tests/test_simulate.py holds the bytes to pandas' own."""
    import csv

    def text(values):
        out = np.asarray(values, float).astype(str)
        out[np.isnan(values)] = ""
        return out

    mean, rms = result.statistics
    writer = csv.writer(fh, lineterminator="\n")
    writer.writerow(["quantity", "mean", "rms_about_mean"])
    writer.writerows(zip([c.name for c in result.channels], text(mean), text(rms),
                         strict=True))


def read_histories(path):
    """The labelled histories (:class:`xarray.Dataset`, float64) of a ``histories.parquet``
    written by :func:`write_histories` (``rackdyn simulate``, a sweep's kept points).

    The channels come from the file's channel list (schema metadata ``rackdyn_channels``),
    not from the column names; the run's metadata (key ``rackdyn``) becomes the attributes.
    """
    time_s, record, chans, attrs = _read_file(path)
    return histories_dataset(time_s, record, chans, attrs)


def _read_file(path):
    """(time (m,) s, record (n_channels, m) float64, channels, run metadata) of a histories
    file (:func:`read_histories`)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    if b"rackdyn_channels" not in meta:
        raise ValueError(f"{str(path)!r} has no channel list (schema metadata "
                         "'rackdyn_channels'); allowed: a histories file written by rackdyn "
                         "(rackdyn simulate, rackdyn sweep)")
    chans = channels_from_json(meta[b"rackdyn_channels"].decode())
    names = [c.name for c in chans]
    missing = [n for n in ["time_s", *names] if n not in table.column_names]
    if missing:
        raise ValueError(f"{str(path)!r} lacks the columns {missing[:5]!r} of its channel list")
    record = np.empty((len(chans), table.num_rows))
    for row, name in zip(record, names, strict=True):
        row[:] = table.column(name).to_numpy()
    attrs = json.loads(meta[b"rackdyn"].decode()) if b"rackdyn" in meta else {}
    return table.column("time_s").to_numpy(), record, chans, attrs


def write_simulation(result: SimulationResult, out_dir) -> dict[str, Path]:
    """Write ``histories.parquet`` and ``summary.csv`` into out_dir (each atomically).

    The histories as the wide table of flat channel names (:func:`write_histories`, in the
    case's ``output_precision``). The run metadata goes into the parquet schema metadata (key
    ``rackdyn``, JSON) and into comment lines (``# key: value``) at the top of summary.csv.

    Returns
    -------
    dict
        {"histories": path, "summary": path}.
    """
    if not isinstance(result, SimulationResult):
        raise ValueError(f"result={result!r} is not allowed; allowed: a SimulationResult")
    out = Path(out_dir)
    hist_path, sum_path = out / "histories.parquet", out / "summary.csv"

    def write_csv(tmp):
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            for key, value in sorted(result.metadata.items()):
                # one line per key: a value's own line breaks (a stiffness model's repr)
                # would leave lines without the '#' that readers skip
                fh.write(f"# {key}: {' '.join(str(value).split())}\n")
            write_summary_csv(fh, result)

    # Wall and CPU times go to summary.csv only (_histories_metadata). A run that wrote its
    # histories as it went (histories_to) wrote them there already.
    streamed = result.histories_file
    if streamed is None or Path(os.path.abspath(streamed)) != Path(os.path.abspath(hist_path)):
        write_histories(hist_path, result, _histories_metadata(result.metadata))
    atomic_write(sum_path, write_csv)
    return {"histories": hist_path, "summary": sum_path}
