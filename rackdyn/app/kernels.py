"""Compile the numba kernels ahead of the first run: ``rackdyn compile``.

The time loops, the track excitation and the FE assembly are numba kernels compiled on their
first call and cached on disk (``cache=True``: in the ``__pycache__`` folder beside each
module, or under ``NUMBA_CACHE_DIR``). Compiling them costs about 15-20 s of CPU once per
installation, and a first ``rackdyn report`` paid it with every worker process at once.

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
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable

__all__ = ["WORKLOADS", "cache_misses", "cached_kernels", "compile_bytecode",
           "compile_kernels", "package_folders"]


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
            for channels in (None, INDEX_VARIABLES):  # what simulate and a sweep record
                simulate_batch(case, series, duration=0.01, settling_time=0.005,
                               progress=False, channels=channels)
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
    """Run every :data:`WORKLOADS` entry once; returns (name, seconds) of each.

    ``progress(text)`` is called before each workload (the command line prints it).
    """
    out = []
    for name, what, run in WORKLOADS:
        if progress is not None:
            progress(f"{name}: {what}")
        t0 = time.perf_counter()
        run()
        out.append((name, time.perf_counter() - t0))
    return out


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
KERNEL_MODULES = ("rackdyn.fem.hex_assembly", "rackdyn.rom.contact.anti_climb",
                  "rackdyn.rom.contact.mesh_force", "rackdyn.rom.contact.wheel_rail",
                  "rackdyn.rom.dynamics.compiled", "rackdyn.rom.dynamics.compiled_flexible",
                  "rackdyn.rom.track.ballast", "rackdyn.rom.track.excitation",
                  "rackdyn.rom.track.flexible_compiled", "rackdyn.rom.track.irregularity",
                  "rackdyn.rom.vehicle.braking")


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


if __name__ == "__main__":  # the wheel build runs ``python -m rackdyn.app.kernels``
    for _name, seconds in compile_kernels(print):
        print(f"  {seconds:.1f} s")
