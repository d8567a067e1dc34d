"""Compile the numba kernels ahead of the first run: ``rackdyn compile``.

The time loops, the track excitation and the FE assembly are numba kernels compiled on their
first call and cached on disk (``cache=True``: in the ``__pycache__`` folder beside each
module, or under ``NUMBA_CACHE_DIR``). Compiling them costs about 40 s of CPU once per
installation, and a first ``rackdyn report`` pays it in its worker processes as they go.
``rackdyn compile`` (:func:`compile_installation`) runs the workloads in a process each,
as many at once as there are cores.

:func:`compile_kernels` calls each kernel with the argument types a real run gives it, on the
smallest inputs that do: a 0.01 s simulation on each track model (all channels and the
channels a sweep records) and its static output channels, and the FE assembly of a
2 x 2 x 2 block (whole and upper triangle). The kernels are then in the cache and later runs
load them (about 0.1-0.3 s). numba checks the cache against a hash of each source file, the
processor and its own version, and compiles again where one differs (after an upgrade, on
another processor): run ``rackdyn compile`` again then.

Why not ship the cache in the wheel: a custom build backend that compiles during ``pip
install`` was tried; it made the install depend on every runtime package at build time and
the cache is valid only on the building machine's processor. Compiling ahead of time is one
command and needs no build machinery.

**Ahead of time, without numba's start.** Loading a kernel from numba's cache still costs
the first call of a process 0.4-0.45 s (numba's typing and lowering registries;
rackdyn.meshes.ahead_of_time). ``rackdyn compile`` therefore also builds the kernels into
CPython extension modules for this installation and processor (numba.pycc links the kernels
the workloads compiled or loaded: a part per process that ran them, joined into one build
by :func:`compile_installation`), in the result cache's
``kernels/<key>/`` folder, the key a hash of the installation's sources (path, size and
modification time of each module), Python's, numba's, NumPy's and llvmlite's versions and the
processor (:func:`installation_key`). The commands that compute load it
(:func:`enable_ahead_of_time`; ``RACKDYN_AHEAD_OF_TIME=0`` turns it off); a key that matches
no build (an edited module, an upgrade, another processor) leaves the kernels just in time,
as before (the four newest builds are kept, so installations sharing a result cache each keep
theirs). The build needs a C compiler and setuptools; without them ``rackdyn compile``
says so and the cache of the just-in-time kernels still serves.
"""

from __future__ import annotations

import functools
import importlib
import time
from collections.abc import Callable
from typing import NamedTuple

__all__ = ["AHEAD_OF_TIME_ENV", "KERNEL_MODULES", "WORKLOADS", "Compiled",
           "ahead_of_time_folder", "cache_misses", "cached_kernels",
           "compile_bytecode", "compile_installation", "compile_kernels", "compile_part",
           "enable_ahead_of_time", "installation_key", "package_folders", "prune_builds",
           "run_workload"]


def _simulations(model: str) -> Callable[[], None]:
    def run() -> None:
        import warnings

        from rackdyn.meshes.case import default_case
        from rackdyn.rom.analysis.indices import INDEX_VARIABLES
        from rackdyn.rom.analysis.statics import static_channels
        from rackdyn.rom.dynamics.simulate import simulate_batch
        from rackdyn.rom.stiffness.model import stiffness_model

        case = default_case().replace("track", model=model)
        series = stiffness_model(case, "iso")  # a Fourier series, as the commands give
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # what simulate records (in the files' precision: the chunks' statistics
            # compiled) and what a sweep records
            for channels, file_precision in ((None, True), (INDEX_VARIABLES, False)):
                simulate_batch(case, series, duration=0.01, settling_time=0.005,
                               progress=False, channels=channels,
                               file_precision=file_precision)
            op = case.operation
            static_channels(case, series, op.grade, op.speed)  # the output rows alone
    return run


def _fe_assembly() -> None:
    import numpy as np
    from skfem import Basis, ElementHex1, ElementVector, MeshHex

    from rackdyn.fem.assembly import _assemble

    mesh = MeshHex.init_tensor(*(np.linspace(0.0, 1.0, 3) for _ in range(3)))
    basis = Basis(mesh, ElementVector(ElementHex1()))
    for upper in (False, True):
        _assemble(basis, 210e9, 0.3, None, None, upper)


#: (name, what it compiles, function) of each workload.
WORKLOADS: tuple[tuple[str, str, Callable[[], None]], ...] = (
    ("lumped track", "the lumped-track time loop, excitation and contact kernels",
     _simulations("lumped")),
    ("flexible track", "the flexible-track time loop and window kernels",
     _simulations("flexible")),
    ("FE assembly", "the hexahedral stiffness assembly of the FE method", _fe_assembly),
)


def compile_kernels(progress: Callable[[str], None] | None = None) -> list[tuple[str, float]]:
    """Run every :data:`WORKLOADS` entry once in this process; returns (name, seconds) of
    each. ``progress(text)`` is called before each workload (the command line prints it).
    In several processes at once: :func:`compile_installation`."""
    out = []
    for i, (name, what, _) in enumerate(WORKLOADS):
        if progress is not None:
            progress(f"{name}: {what}")
        out.append((name, run_workload(i)))
    return out


def run_workload(index: int) -> float:
    """Run :data:`WORKLOADS` entry ``index`` in this process; returns its seconds."""
    t0 = time.perf_counter()
    WORKLOADS[index][2]()
    return time.perf_counter() - t0


#: The package and the folders pyproject.toml's ``package-dir`` maps into it.
PACKAGES = ("rackdyn", "rackdyn.meshes", "rackdyn.fem", "rackdyn.rom", "rackdyn.validation")


def package_folders() -> list[str]:
    """The installation's folders of :data:`PACKAGES` (an editable install: the checkout's
    ``rackdyn/``, ``meshes/``, ``fem/``, ``rom/``, ``validation/``), found without importing
    the subpackages."""
    import importlib.util

    out: list[str] = []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        for folder in (spec.submodule_search_locations or ()) if spec else ():
            if folder not in out:
                out.append(folder)
    return out


def compile_bytecode(folders=None) -> list[str]:
    """Write the bytecode (``__pycache__/*.pyc``) of every module of ``folders`` (default
    :func:`package_folders`) that has none or an outdated one; returns the folders where it
    could not be written (read-only).

    A wheel install has its bytecode from pip. An editable install gets it from the first
    import, unless bytecode is not written (``PYTHONDONTWRITEBYTECODE``, ``python -B``):
    then every command compiled the package's ~70 modules it imports from source, 0.2 s of
    ``rackdyn simulate --duration 0.1`` (profiled, docs/performance.md). Python reads a
    ``.pyc`` whatever that setting, and checks it against the source's time stamp and size
    (a module edited since is compiled from source again)."""
    import compileall

    failed = []
    for folder in package_folders() if folders is None else folders:
        if not compileall.compile_dir(folder, quiet=2, workers=1):
            failed.append(str(folder))
    return failed


#: The modules that define cached kernels.
KERNEL_MODULES = ("rackdyn.fem.hex_assembly", "rackdyn.rom.analysis.compiled_statistics",
                  "rackdyn.rom.contact.anti_climb",
                  "rackdyn.rom.contact.lamella_mesh", "rackdyn.rom.contact.mesh_force",
                  "rackdyn.rom.contact.wheel_rail", "rackdyn.rom.dynamics.compiled",
                  "rackdyn.rom.dynamics.compiled_flexible", "rackdyn.rom.route.rack_entry",
                  "rackdyn.rom.track.ballast", "rackdyn.rom.track.excitation",
                  "rackdyn.rom.track.flexible_compiled",
                  "rackdyn.rom.vehicle.braking", "rackdyn.rom.vehicle.motion")


def cached_kernels() -> dict[str, int]:
    """{module.function: number of compiled signatures in this process} of every cached
    numba kernel, each under the module that defines it (a kernel another module imports is
    listed once). After :func:`compile_kernels`: the kernels a run calls from Python have
    one or more (compiled or loaded); a kernel called only from other kernels has 0 here (its
    machine code is part of its callers')."""
    out = {}
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for attr, obj in vars(module).items():
            cache = getattr(obj, "_cache", None)  # a numba dispatcher with cache=True
            if (type(cache).__name__ == "FunctionCache" and hasattr(obj, "signatures")
                    and getattr(obj.py_func, "__module__", None) == name):
                out[f"{name}.{attr}"] = len(obj.signatures)
    return out


def cache_misses() -> dict[str, int]:
    """{module.function: compilations in this process that the on-disk cache did not serve}
    of every :func:`cached_kernels` kernel (numba's ``stats.cache_misses``): after
    ``rackdyn compile`` a run of the same installation has none."""
    out = {}
    for key in cached_kernels():
        module, attr = key.rsplit(".", 1)
        obj = getattr(importlib.import_module(module), attr)
        out[key] = sum(obj.stats.cache_misses.values())
    return out


#: Set to ``0`` to leave the kernels just in time (the build is not loaded).
AHEAD_OF_TIME_ENV = "RACKDYN_AHEAD_OF_TIME"


@functools.cache
def installation_key() -> str:
    """Hex digest naming this installation's build of the kernels compiled ahead of time:
    each module's path, size and modification time (numba's own test of a cached kernel's
    source) in :func:`package_folders`, the versions of Python, numba, NumPy and llvmlite,
    and the processor as numba's just-in-time compiler sees it (name and features, or
    ``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``). Computed once per process (the modules a
    process runs are those it imported)."""
    import hashlib
    import platform
    import sys
    from pathlib import Path

    import llvmlite
    import llvmlite.binding as ll
    import numba
    import numpy
    from numba.core import config

    h = hashlib.sha256()
    for part in (sys.version, platform.machine(), numba.__version__, numpy.__version__,
                 llvmlite.__version__, config.CPU_NAME or ll.get_host_cpu_name(),
                 config.CPU_FEATURES or ll.get_host_cpu_features().flatten()):
        h.update(str(part).encode() + b"\0")
    for folder in package_folders():
        root = Path(folder)
        for path in sorted(root.rglob("*.py")):
            st = path.stat()
            h.update(f"{path.relative_to(root)}:{st.st_size}:{st.st_mtime_ns}\0".encode())
    return h.hexdigest()[:24]


def ahead_of_time_folder():
    """This installation's build folder: ``kernels/<installation_key()>`` in the result cache
    (rackdyn.fem.fe_cache.cache_dir: ``$RACKDYN_CACHE_DIR``, else ~/.cache/rackdyn)."""
    from rackdyn.fem.fe_cache import cache_dir

    return cache_dir() / "kernels" / installation_key()


def enable_ahead_of_time() -> bool:
    """Load this installation's kernels compiled ahead of time, if built
    (rackdyn.meshes.ahead_of_time.enable); True if loaded. Not with
    ``RACKDYN_AHEAD_OF_TIME=0``."""
    import os

    from rackdyn.meshes import ahead_of_time

    if os.environ.get(AHEAD_OF_TIME_ENV, "1") == "0":
        return False
    return ahead_of_time.enable(ahead_of_time_folder())


def _build_error(exc: Exception) -> RuntimeError:
    """The RuntimeError that names why numba.pycc could not build; ``exc`` itself if it is
    none of the build's failures (a bug, not a missing tool)."""
    # setuptools missing (ImportError); no C compiler (numba's RuntimeError, distutils'
    # CompileError, LinkError, DistutilsExecError); a full disk (OSError)
    if not isinstance(exc, (ImportError, OSError, RuntimeError)) and type(exc).__name__ \
            not in ("CompileError", "LinkError", "DistutilsExecError"):
        raise exc
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return RuntimeError(f"the kernels could not be compiled ahead of time "
                        f"({type(exc).__name__}: {first})")


class Compiled(NamedTuple):
    """What :func:`compile_installation` did.

    Attributes
    ----------
    workloads : [(name, seconds)] of each :data:`WORKLOADS` entry, in its order
    processes : how many processes ran them
    functions : kernel functions built ahead of time (0: no build)
    build_seconds : s -- the build (the longest of its parts, which run at once)
    error : why the build failed (no C compiler, no setuptools), or None
    """

    workloads: list
    processes: int
    functions: int
    build_seconds: float
    error: str | None


def compile_installation(progress: Callable[[str], None] | None = None, *,
                         workers: int = 1, ahead_of_time: bool = True) -> Compiled:
    """``rackdyn compile``: every :data:`WORKLOADS` entry, then, with ``ahead_of_time``, this
    installation's build in :func:`ahead_of_time_folder` (the oldest builds beside it
    removed, :func:`prune_builds`).

    The workloads are shared out over ``workers`` processes (at most one per workload,
    workload i to process i mod n; one: this process, more: spawned ones) and each process
    builds what it compiled as a part of its own (rackdyn.meshes.ahead_of_time.build), as
    soon as its workloads are done; the parts are then joined into one build
    (rackdyn.meshes.ahead_of_time.merge). So the build of one process overlaps the
    compilation of the other: on two cores 47-49 s instead of 60 s in one process, from an
    empty numba cache (measured, docs/performance.md). ``progress(text)`` is called before
    each workload. A build that fails (no C compiler, no setuptools) leaves the workloads'
    cache and says why in :attr:`Compiled.error`.
    """
    import shutil
    import tempfile
    from pathlib import Path

    from rackdyn.meshes.ahead_of_time import EXTENSION_NAME, merge

    n = max(1, min(int(workers), len(WORKLOADS)))
    folder = ahead_of_time_folder()
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}-parts-", dir=folder.parent))
    try:
        groups = [list(range(g, len(WORKLOADS), n)) for g in range(n)]
        tasks = [(group, work / f"part{g + 1}" if ahead_of_time else None,
                  f"{EXTENSION_NAME}_{g + 1}") for g, group in enumerate(groups)]
        if n == 1:
            results = [compile_part(*tasks[0], progress=progress)]
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            spawn = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(n, mp_context=spawn) as pool:
                futures = []
                for task in tasks:
                    for i in task[0]:
                        if progress is not None:
                            progress(f"{WORKLOADS[i][0]}: {WORKLOADS[i][1]}")
                    futures.append(pool.submit(compile_part, *task))
                results = [f.result() for f in futures]
        seconds = dict(zip((i for group in groups for i in group),
                           (t for times, _, _, _ in results for t in times), strict=True))
        done = [(name, seconds[i]) for i, (name, _, _) in enumerate(WORKLOADS)]
        if not ahead_of_time:
            return Compiled(done, n, 0, 0.0, None)
        errors = [error for _, _, _, error in results if error is not None]
        if errors:
            return Compiled(done, n, 0, 0.0, errors[0])
        functions = merge(folder, [task[1] for task in tasks])
        prune_builds(folder)
        return Compiled(done, n, functions, max(t for _, _, t, _ in results), None)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def compile_part(indices, folder, name: str, progress: Callable[[str], None] | None = None):
    """The task of :func:`compile_installation`'s processes: the workloads ``indices``
    (:func:`run_workload`; ``progress(text)`` before each), then, if ``folder`` is given, the
    kernels this process compiled or loaded built into the extension ``name`` there. Returns
    (each workload's seconds, functions built, the build's seconds, why it failed or None)."""
    from rackdyn.meshes import ahead_of_time

    times = []
    for i in indices:
        if progress is not None:
            progress(f"{WORKLOADS[i][0]}: {WORKLOADS[i][1]}")
        times.append(run_workload(i))
    if folder is None:
        return times, 0, 0.0, None
    t0 = time.perf_counter()
    try:
        functions = ahead_of_time.build(folder, KERNEL_MODULES, name)
    except Exception as exc:  # noqa: BLE001 - _build_error re-raises what is not a build's
        return times, 0, 0.0, str(_build_error(exc))
    return times, functions, time.perf_counter() - t0, None


#: Builds kept in the result cache's ``kernels/`` folder (the newest; about 1.2 MB each).
KEPT_BUILDS = 4


def prune_builds(current, keep: int = KEPT_BUILDS) -> list:
    """Remove the oldest builds beside ``current`` (a build folder) so that ``keep`` remain,
    ``current`` among them; returns the folders removed. Each edit of a module or upgrade
    makes a new key: the old builds would pile up, but two installations sharing one result
    cache (two virtual environments, a checkout beside a release) each keep theirs."""
    import shutil
    from pathlib import Path

    current = Path(current)
    others = [p for p in current.parent.iterdir()
              if p != current and p.is_dir() and not p.name.startswith(".")]
    others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    removed = others[max(keep - 1, 0):]
    for folder in removed:
        shutil.rmtree(folder, ignore_errors=True)
    return removed


if __name__ == "__main__":  # the wheel build runs ``python -m rackdyn.app.kernels``
    for _name, seconds in compile_kernels(print):
        print(f"  {seconds:.1f} s")
