"""Refuse before allocating: estimates of memory, time and disk, and the typed refusals.

Every request that can outgrow the machine is estimated before it starts: the peak memory it
allocates [bytes], its wall time [s] and the bytes it writes (:class:`Estimate`). The
estimates live next to what they estimate (the mesh here, the stiffness curve in
:mod:`rackdyn.fem.resources`, a simulation in :mod:`rackdyn.rom.dynamics.resources`); the
library functions check them themselves (:func:`check_memory`, :func:`check_disk`), and the
command line checks the same estimates with its option names (:mod:`rackdyn.app.limits`).

A refusal is a :class:`ResourceError` (a ``ValueError``) that carries the figure needed, the
figure available and what to change: :class:`MemoryLimitError` for memory,
:class:`DiskSpaceError` for the disk (before starting, or when the disk filled up while a
file was written: :func:`rackdyn.meshes.files.atomic_write` turns ``ENOSPC`` into it,
naming the file).

The estimates are upper estimates from the sizes of what is allocated plus per-item costs
measured on the development machine (2 cores; the figures are next to each constant). Their
purpose is to stop a request orders of magnitude too large (a billion positions, a million
seconds) with a message in the user's units, instead of a kernel OOM kill, a NumPy
``_ArrayMemoryError`` or a traceback from a full disk; ``tests/test_limits.py`` checks each
against a measured peak and a written size.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

__all__ = ["GIB", "MIB", "Estimate", "ResourceError", "MemoryLimitError", "DiskSpaceError",
           "machine_memory", "free_space", "check_memory", "check_disk", "format_bytes",
           "format_seconds", "mesh_dofs", "mesh_estimate", "MESH_BYTES_PER_DOF"]

GIB = 1024.0**3
MIB = 1024.0**2

#: Rack dofs (quadratic serendipity hexahedra, 3 per node) of the FE model at the default
#: 6 mm bay refinement (docs/theory/fe_solution.md, FE convergence: 44,874 at 12 mm, 164,856
#: at 6 mm, 311,598 at 4.5 mm, i.e. about h^-1.98).
MESH_REFERENCE_SIZE_M, MESH_REFERENCE_DOFS, MESH_DOF_EXPONENT = 0.006, 164_856, 2.0
#: Mesh command: bytes per estimated FE dof of gmsh, meshio, the checks and the writer
#: (measured: 67 MB peak RSS growth for the rack at 6 mm, all teeth refined, 23,298 nodes).
MESH_BYTES_PER_DOF = 400.0
#: Bytes written per estimated dof by a mesh writer (``rackdyn mesh rack``, all teeth refined;
#: measured: .msh 593 kB at 12 mm and 1.38 MB at 8 mm, 14.4 and 14.9 bytes per estimated
#: dof; .vtu 4.2 and 4.4), rounded up; each file counted at this figure.
MESH_FILE_BYTES_PER_DOF = 20.0


def format_bytes(n: float) -> str:
    """``n`` bytes in B, kiB, MiB, GiB or TiB (1 decimal)."""
    for unit, scale in (("TiB", GIB * 1024), ("GiB", GIB), ("MiB", MIB), ("kiB", 1024.0)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n:,.0f} B"


def format_seconds(s: float) -> str:
    """A duration in s, min, h or days."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 2 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:,.0f} days"


@dataclass(frozen=True)
class Estimate:
    """Estimated peak memory [bytes], wall time [s] and output size [bytes] of a request, and
    what it counts (in words, for the message).

    ``a + b`` is the estimate of ``a`` then ``b``: the larger peak (one after the other), the
    times and the output sizes added.
    """

    bytes: float
    seconds: float
    what: str
    output_bytes: float = 0.0

    def __add__(self, other: Estimate) -> Estimate:
        return Estimate(max(self.bytes, other.bytes), self.seconds + other.seconds,
                        f"{self.what}; {other.what}", self.output_bytes + other.output_bytes)


def _rebuild(cls, message, attrs):
    err = Exception.__new__(cls)
    Exception.__init__(err, message)
    err.__dict__.update(attrs)
    return err


class ResourceError(ValueError):
    """A request refused because it needs more memory or disk than is available.

    Attributes: ``needed`` and ``available`` [bytes], ``change`` (what to change, in words).
    The message holds all three. Picklable (a worker process's refusal reaches the parent).
    """

    def __init__(self, message: str, *, needed: float, available: float, change: str = ""):
        super().__init__(message)
        self.needed, self.available, self.change = float(needed), float(available), change

    def __reduce__(self):
        return _rebuild, (type(self), str(self), dict(self.__dict__))


class MemoryLimitError(ResourceError):
    """The estimated peak memory of a request exceeds the limit (``max_memory``)."""


class DiskSpaceError(ResourceError):
    """The output does not fit on the disk: refused before starting, or the disk filled up
    while ``path`` was written (then nothing of that output is left behind).

    Extra attribute ``path``: the file being written, or the output folder checked.
    """

    def __init__(self, message: str, *, needed: float, available: float, change: str = "",
                 path: str | os.PathLike = ""):
        super().__init__(message, needed=needed, available=available, change=change)
        self.path = str(path)


def machine_memory() -> float:
    """Memory this process may use [bytes]: physical memory, or a smaller cgroup v2 limit."""
    total = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    try:
        text = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if text.isdigit():
            total = min(total, float(text))
    except OSError:
        pass
    return total


def existing_ancestor(path: str | os.PathLike) -> Path:
    """``path`` or its nearest ancestor that exists."""
    p = Path(os.path.abspath(path))
    while not p.exists() and p.parent != p:
        p = p.parent
    return p


def free_space(path: str | os.PathLike) -> float:
    """Bytes free for this user on the filesystem that holds (or will hold) ``path``."""
    p = existing_ancestor(path)
    return float(shutil.disk_usage(p if p.is_dir() else p.parent).free)


def check_memory(estimate: Estimate, limit_bytes: float | None = None, change: str = "", *,
                 option: str = "max_memory", raise_as: str = "max_memory [bytes]") -> Estimate:
    """Raise :class:`MemoryLimitError` if ``estimate`` needs more than ``limit_bytes``.

    ``limit_bytes`` None means :func:`machine_memory`. The message gives the estimate, what it
    counts, the estimated time, the limit and its source (``option``, or this machine), what
    to change (``change``) and the option to raise (``raise_as``); the command line passes
    its option names (``--max-memory``, ``--max-memory GIB``).
    """
    default = limit_bytes is None
    limit = machine_memory() if default else float(limit_bytes)
    if estimate.bytes > limit:
        source = "this machine's memory" if default else option
        raise MemoryLimitError(
            f"refused before starting: needs about {format_bytes(estimate.bytes)} of memory "
            f"and about {format_seconds(estimate.seconds)} ({estimate.what}), more than "
            f"{format_bytes(limit)} ({source}); {change + '; ' if change else ''}"
            f"or raise {raise_as}", needed=estimate.bytes, available=limit, change=change)
    return estimate


def check_disk(estimate: Estimate, out: str | os.PathLike, change: str = "", *,
               option: str = "out_dir", reusable_bytes: float = 0.0) -> Estimate:
    """Raise :class:`DiskSpaceError` if the output of ``estimate`` does not fit where ``out``
    is (or will be) written.

    ``reusable_bytes``: bytes already in ``out`` that the request reuses rather than writes
    again (the parts of an interrupted sweep), counted off what it needs.
    """
    needed = max(0.0, estimate.output_bytes - reusable_bytes)
    free = free_space(out)
    if needed > free:
        where = existing_ancestor(out)
        raise DiskSpaceError(
            f"refused before starting: the output needs about {format_bytes(needed)} on disk "
            f"({estimate.what}), more than the {format_bytes(free)} free at {str(where)!r} "
            f"({option} {str(out)!r}); {change + '; ' if change else ''}or free space or "
            f"choose another {option}", needed=needed, available=free, change=change,
            path=out)
    return estimate


def disk_full(path: str | os.PathLike, needed: float | None,
              lower_bound: bool = False) -> DiskSpaceError:
    """The refusal of a file that could not be written because its filesystem is full:
    names the file, the space it needs [bytes] (``lower_bound``: at least what was written
    before the disk filled; None: not known) and the space free."""
    free = free_space(path)
    if needed is None:
        size, needed = "more than is free", float("nan")
    else:
        size = f"{'at least ' if lower_bound else 'about '}{format_bytes(needed)}"
    change = ("free space on that filesystem or write the output elsewhere, and run again "
              "(a sweep, study or report resumes from the parts it finished)")
    return DiskSpaceError(
        f"the disk is full: writing {str(path)!r} needs {size}, {format_bytes(free)} is free "
        f"on its filesystem; the file was not written and no output is left half-written; "
        f"{change}", needed=needed, available=free, change=change, path=path)


def mesh_dofs(size_m: float) -> float:
    """Estimated rack dofs of the FE model at element size ``size_m`` [m] (bay refinement)."""
    return MESH_REFERENCE_DOFS * (MESH_REFERENCE_SIZE_M / size_m) ** MESH_DOF_EXPONENT


def mesh_estimate(size_m: float, files: int = 1) -> Estimate:
    """Memory, time and output of building a mesh at ``size_m`` [m] and writing ``files``."""
    n = mesh_dofs(size_m)
    return Estimate(MESH_BYTES_PER_DOF * n, 2e-5 * n,
                    f"a mesh of about {n / 3:,.0f} nodes at {size_m * 1e3:g} mm",
                    MESH_FILE_BYTES_PER_DOF * n * files)
