"""Refuse before allocating: the command line's resource checks and output path checks.

Every command estimates the memory, the time and the output size of what it was asked before
it starts and refuses (exit status 2) when the memory exceeds ``--max-memory`` (default: this
machine's memory, :func:`machine_memory`) or the output does not fit in the free space where
``--out`` is (:class:`rackdyn.meshes.resources.MemoryLimitError`,
:class:`rackdyn.meshes.resources.DiskSpaceError`, both a :class:`ResourceError`). Output
paths are checked (:func:`check_output`) before any work, so a run never computes for
minutes and then fails to write.

Each estimate exists once, next to what it estimates, and the library checks it itself (so
the Python API refuses what the command line refuses): the mesh in
:mod:`rackdyn.meshes.resources`, the stiffness curve in :mod:`rackdyn.fem.resources`, a
simulation in :mod:`rackdyn.rom.dynamics.resources`. This module composes them into the
requests of the commands (a sweep, a report) and words the refusals with the command line's
option names. ``tests/test_limits.py`` checks each estimate against a measured peak, a
written size and an independent count (the FE dofs of a real mesh).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rackdyn.fem.methods import METHODS
from rackdyn.fem.resources import curve_size, fe_dofs, fe_estimate, stiffness_estimate
from rackdyn.meshes import resources as _res
from rackdyn.meshes.resources import (
    GIB,
    DiskSpaceError,
    Estimate,
    MemoryLimitError,
    ResourceError,
    format_bytes,
    format_seconds,
    machine_memory,
    mesh_estimate,
)
from rackdyn.rom.dynamics.resources import (
    HISTORY_COPIES,
    history_file_bytes,
    output_channels,
    recorded_rows,
    simulation_estimate,
    variable_channels,
)

__all__ = ["Estimate", "ResourceError", "MemoryLimitError", "DiskSpaceError",
           "OutputPathError", "machine_memory", "check_memory", "check_disk", "check_output",
           "stiffness_estimate", "fe_estimate", "simulation_estimate", "sweep_estimate",
           "report_estimate", "mesh_estimate", "format_bytes", "format_seconds", "fe_dofs",
           "curve_size", "output_channels", "HISTORY_COPIES", "GIB"]

#: Bytes written per operating point of a sweep besides its kept histories: its part
#: (``parts/<point>.csv``, measured 4.8-6.3 kB) and its rows in ``sweep.csv`` (measured
#: 148 kB for the report's 30 points, 4.9 kB each), rounded up.
SWEEP_BYTES_PER_POINT = 16_384.0
#: Bytes of an operating point's life summary when a sweep evaluates strength and life
#: (``parts/<point>_life.json``, measured 60 kB for a 20 s point of the default case,
#: 44 kB for 0.5 s), rounded up.
LIFE_BYTES_PER_POINT = 65_536.0
#: Fixed bytes of a sweep folder (``sweep_inputs.json``, measured 10.9 kB), rounded up.
SWEEP_FIXED_BYTES = 65_536.0
#: The report's page: index.html, figures/ and tables/ (measured 2.6 MB for the default
#: report: 44 PNG figures 2.2 MB, 56 tables 0.26 MB, index.html 0.12 MB) and the stiffness
#: design studies' folders (0.13 MB); three times that, rounded up.
REPORT_PAGE_BYTES = 8.0 * 1024**2


class OutputPathError(ValueError):
    """An output path that cannot be created or written (exit status 2)."""


def check_memory(estimate: Estimate, limit_bytes: float | None, hint: str = "") -> Estimate:
    """Raise :class:`MemoryLimitError` if ``estimate`` needs more than ``limit_bytes``
    (rackdyn.meshes.resources.check_memory, worded with ``--max-memory``, in GiB)."""
    return _res.check_memory(estimate, limit_bytes, hint, option="--max-memory",
                             raise_as="--max-memory GIB")


def check_disk(estimate: Estimate, out, hint: str = "", option: str = "--out",
               reusable_bytes: float = 0.0) -> Estimate:
    """Raise :class:`DiskSpaceError` if the output of ``estimate`` does not fit in the free
    space where ``out`` is or will be (rackdyn.meshes.resources.check_disk, worded with the
    command line's option)."""
    return _res.check_disk(estimate, out, hint, option=option, reusable_bytes=reusable_bytes)


# ----------------------------------------------------------------------------- estimates


def sweep_estimate(case, n_points: int, duration: float, max_speed: float, channels: int,
                   workers: int, batch_size: int, kept: int = 0,
                   kept_channels: int | None = None) -> Estimate:
    """Memory, time and output of a sweep: ``workers`` processes each simulating a batch at
    once; ``kept`` points also write their histories (``kept_channels`` channels each;
    None: all ``channels``)."""
    batch = max(1, min(batch_size, n_points))
    one = simulation_estimate(case, duration, max_speed, channels, batch)
    per_point = one.seconds / batch
    value_bytes = 4.0 if case.operation.output_precision == "single" else 8.0
    files = (SWEEP_FIXED_BYTES + SWEEP_BYTES_PER_POINT * n_points
             + kept * history_file_bytes(recorded_rows(case, duration),
                                         channels if kept_channels is None else kept_channels,
                                         value_bytes))
    return Estimate(one.bytes * max(1, min(workers, n_points)),
                    per_point * n_points / max(1, min(workers, n_points)),
                    f"{n_points} operating points x {duration:g} s, {workers} worker(s)"
                    f"{f', {kept} histories kept' if kept else ''}", files)


# ----------------------------------------------------------------------------- output paths


def check_output(path, option: str = "--out", kind: str = "file") -> Path:
    """Refuse an output path that cannot be created or written, before any work.

    ``kind`` is "file" (the path itself is a file) or "dir" (a directory to create or reuse).
    The nearest existing ancestor must be a directory in which a file can be created (probed
    with a temporary file that is removed at once); nothing else is created.
    """
    p = Path(path)
    shown = f"{option} {str(path)!r}"
    if p.exists():
        if kind == "file" and p.is_dir():
            raise OutputPathError(f"{shown}: is a directory; give a file name")
        if kind == "dir" and not p.is_dir():
            raise OutputPathError(f"{shown}: is an existing file, not a directory")
    parent = p if (kind == "dir" and p.is_dir()) else p.parent
    probe = parent
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputPathError(f"{shown}: cannot be created, {str(probe)!r} is a file, "
                              "not a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".rackdyn-probe-", dir=probe)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise OutputPathError(f"{shown}: cannot write in {str(probe)!r} ({reason})") from None
    os.close(fd)
    os.unlink(tmp)
    if kind == "file" and p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(f"{shown}: the existing file is not writable")
    return p


def positive_gib(text: str) -> float:
    """argparse type of ``--max-memory``: a finite number of GiB > 0, returned in bytes."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of GiB") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} GiB: must be a finite number > 0")
    return value * GIB


def option_value(text: str, section: str, key: str) -> float | int:
    """argparse type of an option that sets case key ``[section] key``: the same range and
    unit as the case file (:data:`rackdyn.meshes.case.SCHEMA`), the value in the file's unit.

    The message is in the user's unit (``--grade 2000``: "2000 permille is not allowed").
    """
    import argparse
    import dataclasses

    from rackdyn.meshes.case import SCHEMA

    spec = next(k for k in SCHEMA[section] if k.name == key)
    spec = dataclasses.replace(spec, kind="int" if spec.kind == "int" else "float")
    unit = spec.unit.replace("_per_", "/").replace("_", " ")
    shown = f"{text} {unit}".strip()
    try:
        value = int(text) if spec.kind == "int" else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number; must be {spec.allowed()}") from None
    bad = not math.isfinite(value)
    bad |= spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
    bad |= spec.hi is not None and (value >= spec.hi if spec.hi_open else value > spec.hi)
    if bad:
        raise argparse.ArgumentTypeError(
            f"{shown} is not allowed; must be {spec.allowed()}")
    return value


# ----------------------------------------------------------------------------- requests


@dataclass(frozen=True)
class Wording:
    """The names a refusal gives the knobs to turn: the command line's options or the Python
    API's arguments (:data:`CLI`, :data:`API`)."""

    max_memory: str
    raise_memory: str
    out: str
    duration: str
    positions: str
    size: str
    workers: str


CLI = Wording("--max-memory", "--max-memory GIB", "--out", "--duration", "--positions",
              "--size", "--workers")
API = Wording("max_memory", "max_memory [bytes]", "out_dir", "duration", "n_positions",
              "size [m]", "workers")


def _memory(est: Estimate, max_memory, change: str, words: Wording) -> Estimate:
    return _res.check_memory(est, max_memory, change, option=words.max_memory,
                             raise_as=words.raise_memory)


def _disk(est: Estimate, out, change: str, words: Wording, reusable: float = 0.0) -> Estimate:
    if out is None:
        return est
    return _res.check_disk(est, out, change, option=words.out, reusable_bytes=reusable)


def check_stiffness_request(case, method: str, span: str = "bay",
                            n_positions: int | None = None, size: float | None = None,
                            max_memory: float | None = None, out=None,
                            words: Wording = CLI) -> Estimate:
    """Refuse a stiffness curve too large for the memory limit, or whose CSV does not fit
    where ``out`` is (``rackdyn stiffness``, ``rackdyn table``)."""
    n = curve_size(case, method, span, n_positions)
    size = case.stiffness.fe_mesh_size if size is None else size
    hint = f"use fewer {words.positions}" + (f" or a larger {words.size}" if method == "fe"
                                             else "")
    est = _memory(stiffness_estimate(method, n, size), max_memory, hint, words)
    return _disk(est, out, hint, words)


def _model_estimate(case, spec: str) -> Estimate:
    """The stiffness a simulation or sweep computes first (a method name or a curve file);
    its curve is not written (output 0)."""
    if spec in METHODS:
        est = stiffness_estimate(spec, curve_size(case, spec), case.stiffness.fe_mesh_size)
        return Estimate(est.bytes, est.seconds, est.what)
    return Estimate(0.0, 0.0, f"the curve {spec}")


def check_dynamics_case(case) -> None:
    """Refuse before any stiffness is computed what the dynamics would refuse after it: on
    the flexible track its parameters (rackdyn.rom.track.flexible.flexible_parameters: the
    rack segment in whole support bays, rigid supports in k_m). ValueError names the key."""
    if case.track.model == "flexible":
        from rackdyn.rom.track.flexible import flexible_parameters

        flexible_parameters(case)


def check_simulation_request(case, stiffness: str, duration: float | None,
                             speed: float | None, max_memory: float | None = None,
                             out=None, words: Wording = CLI,
                             streamed: bool = False) -> Estimate:
    """Refuse a simulation too large for the memory limit or whose files do not fit where
    ``out`` is (``rackdyn simulate``; ``streamed``: its histories written as it goes), or of
    a case the dynamics refuses (:func:`check_dynamics_case`)."""
    check_dynamics_case(case)
    op = case.operation
    est = simulation_estimate(case, op.duration if duration is None else duration,
                              op.speed if speed is None else speed, output_channels(case),
                              streamed=streamed)
    hint = f"shorten {words.duration} or lengthen [operation] output_interval_s"
    est = _memory(_model_estimate(case, stiffness) + est, max_memory, hint, words)
    return _disk(est, out, hint, words)


def _sweep_request(case, methods, grades, speeds, duration, workers, batch_size, kept,
                   extra_points: int = 0, extra_kept: int = 0,
                   history_variables=None, life: bool = False) -> Estimate:
    """The estimate of the stiffness of ``methods`` then their sweeps, ``kept`` histories
    written (of ``history_variables``; None: all); ``extra_points`` and ``extra_kept``:
    further points of the same duration (the report's track sweeps); ``life``: each point
    also writes its life summary (:data:`LIFE_BYTES_PER_POINT`)."""
    from rackdyn.rom.analysis.operating_points import sweep_points

    points, _ = sweep_points(case, methods, grades, speeds)
    op = case.operation
    n_workers = workers or os.cpu_count() or 1
    est = Estimate(0.0, 0.0, "stiffness")
    for m in methods:
        est = est + _model_estimate(case, m)
    vmax = max([p.speed for p in points] or [op.speed])
    sims = sweep_estimate(case, len(points) + extra_points,
                          op.duration if duration is None else duration, vmax,
                          output_channels(case), n_workers, batch_size, kept + extra_kept,
                          variable_channels(case, history_variables))
    summaries = LIFE_BYTES_PER_POINT * len(points) if life else 0.0
    return Estimate(max(est.bytes, sims.bytes), est.seconds + sims.seconds,
                    f"{sims.what}, after the stiffness of {', '.join(methods)}",
                    sims.output_bytes + summaries)


def existing_bytes(*folders) -> float:
    """Bytes of the files under ``folders`` (those that exist): the parts a rerun reuses."""
    total = 0.0
    for folder in folders:
        for root, _, files in os.walk(folder):
            for f in files:
                try:
                    total += os.stat(os.path.join(root, f)).st_size
                except OSError:
                    pass
    return total


def check_sweep_request(case, methods, grades=None, speeds=None, duration=None,
                        workers: int | None = None, max_memory: float | None = None,
                        batch_size: int = 4, out=None, kept: int = 0,
                        words: Wording = CLI, life: bool = False) -> Estimate:
    """Refuse a sweep too large for the memory limit, or whose output does not fit where
    ``out`` is (what ``out`` already holds counted as reused), or of a case the dynamics
    refuses (:func:`check_dynamics_case`). ``rackdyn sweep``; :func:`rackdyn.app.sweep.run_sweep`
    checks the same with ``words=API``; ``life``: the sweep evaluates strength and life."""
    check_dynamics_case(case)
    est = _sweep_request(case, methods, grades, speeds, duration, workers, batch_size, kept,
                         life=life)
    hint = (f"use fewer points, a shorter {words.duration} or fewer {words.workers}")
    est = _memory(est, max_memory, hint, words)
    return _disk(est, out, "use fewer points or a shorter " + words.duration, words,
                 existing_bytes(out) if out is not None else 0.0)


def report_estimate(case, methods, grades=None, speeds=None, duration=None,
                    workers: int | None = None, batch_size: int = 4,
                    comparison_duration=None, history_variables=None) -> Estimate:
    """Memory, time and output of ``rackdyn report``: the stiffness and the sweeps of
    ``methods`` (the histories of the case's operating point kept for each, the channels of
    ``history_variables``; None: all), the sweeps of the first method on the other track
    model (rackdyn.validation.track_comparison; its points and one kept history, at the
    comparison duration) and the page (:data:`REPORT_PAGE_BYTES`)."""
    from rackdyn.rom.analysis.operating_points import sweep_points

    dur = case.operation.duration if duration is None else duration
    comp = dur if comparison_duration is None else comparison_duration
    main = _sweep_request(case, methods, grades, speeds, duration, workers, batch_size,
                          len(methods), history_variables=history_variables, life=True)
    track, _ = sweep_points(case, list(methods)[:1], grades, speeds)
    other = sweep_estimate(case, len(track), comp, case.operation.speed,
                           output_channels(case), workers or os.cpu_count() or 1, batch_size, 1,
                           variable_channels(case, history_variables))
    return Estimate(max(main.bytes, other.bytes), main.seconds + other.seconds,
                    f"{main.what}; the report's page and the track comparison",
                    main.output_bytes + other.output_bytes + REPORT_PAGE_BYTES)


def check_report_request(case, methods, grades=None, speeds=None, duration=None,
                         workers: int | None = None, max_memory: float | None = None,
                         out=None, comparison_duration=None, batch_size: int = 4,
                         words: Wording = CLI, history_variables=None) -> Estimate:
    """Refuse a report too large for the memory limit or whose folder does not fit where
    ``out`` is (the sweep, track and study parts already there counted as reused), or of a
    case the dynamics refuses. ``rackdyn report``; :func:`rackdyn.app.report.build_report`
    checks the same with ``words=API``."""
    check_dynamics_case(case)
    est = report_estimate(case, methods, grades, speeds, duration, workers, batch_size,
                          comparison_duration, history_variables)
    hint = f"use fewer points, a shorter {words.duration} or fewer {words.workers}"
    est = _memory(est, max_memory, hint, words)
    if out is None:
        return est
    reused = existing_bytes(*(Path(out) / d for d in ("sweep", "track_lumped",
                                                      "track_flexible", "studies")))
    return _disk(est, out, "use fewer points or a shorter " + words.duration, words, reused)


def check_mesh_request(case, size: float | None = None, max_memory: float | None = None,
                       out=None, files: int = 1) -> Estimate:
    """Refuse a mesh too large for the memory limit or whose ``files`` do not fit where
    ``out`` is (``rackdyn mesh``)."""
    size = case.stiffness.fe_mesh_size if size is None else size
    est = check_memory(mesh_estimate(size, files), max_memory, "use a larger --size")
    return _disk(est, out, "use a larger --size", CLI)
