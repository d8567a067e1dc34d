"""Kernels compiled ahead of time, attached to their numba dispatchers.

A numba kernel (``@njit(cache=True)``) called from Python loads its machine code from
numba's on-disk cache at its first call, and the first such load in a process also builds
numba's typing and lowering registries (importing ``numba.np.*`` and ``scipy.linalg``):
0.4-0.45 s of CPU, measured on a script calling one cached one-line kernel, against 1.0-1.2 s
for the whole of ``rackdyn simulate --duration 0.1``.

:func:`build` writes the kernels of some modules, as compiled in this process, into one
CPython extension module (``numba.pycc``, numba's ahead-of-time compiler): one exported
function per kernel and argument types, a thin function that calls the kernel, so each kernel
keeps its own options (``error_model``, ``fastmath``) and its machine code is the code its
dispatcher runs. It is built for this processor (numba's just-in-time choice: the host's name
and features), so it runs only where it was built.

:func:`enable` loads such an extension and gives each kernel's dispatcher its functions for
the exact argument types they were built for (``Dispatcher._insert``, the call numba's own
``add_overload`` makes). A call with those types then runs the extension's function, numba's
compiler and its registries untouched; any other call compiles or loads from the cache as
before, so a missing or partial build changes speed, never results. A kernel module
calls :func:`attach` at its end, so that modules imported after :func:`enable` are attached
too; without :func:`enable` (the default) :func:`attach` does nothing.

``Dispatcher._insert`` is numba's internal API (numba 0.6x), and so are the steps of
``numba.pycc.CC.compile`` that :func:`build` runs in its own order (:func:`_compile`); if a
numba release changes them, :func:`enable` warns, or the build fails with the exception
``rackdyn compile`` reports, and the kernels compile just in time as before. The application builds
and locates the extension (``rackdyn compile``: rackdyn.app.kernels).
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import importlib.util
import os
import pickle
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

__all__ = ["EXTENSION_NAME", "INDEX_NAME", "attach", "attached", "build", "enable",
           "enabled_folder", "merge"]

#: The extension module's name (its ``PyInit_`` symbol); the parts of a build made in
#: several processes (:func:`merge`) are named ``rackdyn_kernels_1``, ``_2``, ...
EXTENSION_NAME = "rackdyn_kernels"
#: The build's index, beside its extensions: their file names and, per module, its exports
#: (pickled: kernel name, numba argument types, exported symbol, the extension's position).
INDEX_NAME = "index.pickle"


class _Enabled:
    """The loaded build: its folder, extension module, index and what is attached."""

    def __init__(self, folder: Path, extensions: list, modules: dict[str, bytes]):
        self.folder = folder
        self.extensions = extensions
        self.modules = modules
        # module -> [(kernel name, argument types, function)]: the argument types are kept
        # alive here, since numba matches a call by the type objects' codes, which a new
        # instance of the same type (after these were freed) would not have
        self.attached: dict[str, list] = {}


_ENABLED: _Enabled | None = None


def enabled_folder() -> Path | None:
    """The folder of the build :func:`enable` loaded in this process, or None."""
    return None if _ENABLED is None else _ENABLED.folder


def attached() -> dict[str, int]:
    """{module: functions attached to its kernels} in this process (empty: none)."""
    if _ENABLED is None:
        return {}
    return {name: len(entries) for name, entries in _ENABLED.attached.items()}


def enable(folder) -> bool:
    """Load the build in ``folder`` (:func:`build`) and attach it to the kernel modules
    already imported (those imported later attach themselves, :func:`attach`).

    Returns True if the build is loaded (now or before); False if ``folder`` holds none, or,
    with a warning, if it cannot be loaded (a damaged build, another numba): the kernels then
    compile just in time or load from numba's cache. Once per process: a second call with
    another folder leaves the first build in place and returns False.
    """
    global _ENABLED
    folder = Path(folder)
    if _ENABLED is not None:
        return _ENABLED.folder == folder
    index_path = folder / INDEX_NAME
    if not index_path.is_file():
        return False
    try:
        with open(index_path, "rb") as f:
            index = pickle.load(f)
        extensions = [_load_extension(folder / name) for name in index["extensions"]]
        modules = dict(index["modules"])
    except Exception as exc:  # noqa: BLE001 - any failure leaves the kernels just in time
        warnings.warn(f"the kernels compiled ahead of time in {folder} could not be loaded "
                      f"({type(exc).__name__}: {exc}); the kernels compile just in time or "
                      "load from numba's cache instead: run `rackdyn compile` again",
                      RuntimeWarning, stacklevel=2)
        return False
    _ENABLED = _Enabled(folder, extensions, modules)
    for name in modules:
        if name in sys.modules:
            attach(name)
    return True


def attach(module_name: str) -> int:
    """Give the kernels of the module ``module_name`` (imported, or at the end of its own
    import) the functions of the enabled build; returns how many (0 without :func:`enable`,
    for a module the build does not hold, or when already attached)."""
    state = _ENABLED
    if state is None or module_name not in state.modules or module_name in state.attached:
        return 0
    module = sys.modules[module_name]
    entries = []
    try:
        exports = pickle.loads(state.modules[module_name])
        for kernel, arg_types, symbol, part in exports:
            dispatcher = getattr(module, kernel, None)
            insert = getattr(dispatcher, "_insert", None)
            if insert is None:  # not a dispatcher (NUMBA_DISABLE_JIT=1)
                continue
            function = getattr(state.extensions[part], symbol)
            insert([t._code for t in arg_types], function, False)
            entries.append((kernel, arg_types, function))
    except Exception as exc:  # noqa: BLE001 - this module's kernels stay just in time
        warnings.warn(f"the kernels of {module_name} compiled ahead of time could not be "
                      f"attached ({type(exc).__name__}: {exc}); they compile just in time",
                      RuntimeWarning, stacklevel=2)
    state.attached[module_name] = entries
    return len(entries)


def _load_extension(path: Path):
    name = path.name.split(".")[0]  # the module name the file was built under
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --------------------------------------------------------------------------- building


def _exports(module_names):
    """[(module, kernel, signature, dispatcher, overload)] of every compiled signature of every
    numba dispatcher defined in ``module_names``; a signature with a literal type (which only a call
    from another kernel gives) is left out."""
    import importlib

    from numba.core import types
    from numba.core.registry import CPUDispatcher

    out = []
    for name in module_names:
        module = importlib.import_module(name)
        for kernel, obj in sorted(vars(module).items()):
            if not isinstance(obj, CPUDispatcher) or obj.py_func.__module__ != name:
                continue
            for sig, overload in obj.overloads.items():
                if any(isinstance(t, types.Literal) for t in sig):
                    continue
                out.append((name, kernel, sig, obj, overload))
    return out


def _caller(dispatcher, n_args: int):
    """A function of ``n_args`` arguments that returns ``dispatcher(*args)`` (what the
    extension exports: the kernel's own compiled code, called once, with its options)."""
    names = ", ".join(f"a{i}" for i in range(n_args))
    namespace = {"kernel": dispatcher}
    exec(f"def call({names}):\n    return kernel({names})\n", namespace)  # noqa: S102
    return namespace["call"]


@contextlib.contextmanager
def _host_features():
    """numba.pycc compiles for the named processor's baseline features; its just-in-time
    compiler uses the host's own features (``get_host_cpu_features``), which on a virtual
    machine may be fewer than the name implies. The build takes the just-in-time choice."""
    from numba.core import codegen

    original = codegen.AOTCPUCodegen._customize_tm_features
    codegen.AOTCPUCodegen._customize_tm_features = (
        lambda self: self._get_host_cpu_features())
    try:
        yield
    finally:
        codegen.AOTCPUCodegen._customize_tm_features = original


def _compile(cc) -> None:
    """``cc.compile()`` (numba.pycc.CC, numba 0.6x) with numba's C helpers (the "mixins",
    compiled by the C compiler in subprocesses) compiled by a thread while LLVM emits the
    kernels' object file in this one: the same objects linked the same way. The helpers'
    compilation is a third to a half of a build's wall time (3.7-4.6 s of 12-17 s, measured
    alternately in new processes: 9.4 against 12.5 s, least of 3)."""
    from concurrent.futures import ThreadPoolExecutor

    cc._toolchain.verbose = cc.verbose
    work = tempfile.mkdtemp(prefix=f"pycc-build-{cc._basename}-")
    try:
        with ThreadPoolExecutor(1) as pool:
            mixins = pool.submit(cc._compile_mixins, work)
            objects, dll_exports = cc._compile_object_files(work)
            objects += mixins.result()
        tools = cc._toolchain
        tools.link_shared(os.path.join(cc._output_dir, cc._output_file), objects,
                          tools.get_python_libraries(), tools.get_python_library_dirs(),
                          export_symbols=dll_exports, extra_ldflags=cc._get_extra_ldflags())
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _check_c_compiler() -> None:
    """Raise RuntimeError if the C compiler the build would call (``CC``, else Python's own,
    as distutils chooses) is not found: said before the LLVM work rather than after it."""
    import shlex
    import sysconfig

    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    program = shlex.split(cc)[0] if cc.strip() else "cc"
    if shutil.which(program) is None:
        raise RuntimeError(f"no C compiler: {program!r} (the CC environment variable, else "
                           "Python's own compiler) is not found")


def build(folder, module_names, name: str = EXTENSION_NAME) -> int:
    """Write the kernels of ``module_names`` compiled in this process into an extension
    module ``name`` and its index in ``folder`` (replaced whole, or left as it was on
    failure); returns the number of exported functions.

    Every signature compiled or loaded from numba's cache in this process is exported: call
    the kernels first with the argument types a run gives them. (numba's cache keeps each
    kernel's optimised LLVM IR beside its machine code, for inlining into other libraries; that
    IR is what the extension links.) Needs a C compiler and setuptools (numba.pycc links the
    extension with them).
    """
    from numba.core.errors import NumbaPendingDeprecationWarning

    folder = Path(folder)
    _check_c_compiler()
    exports = _exports(module_names)
    if not exports:
        raise ValueError(f"no compiled kernel in {', '.join(module_names)}: call them first")
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
            from numba.pycc import CC

            cc = CC(name)
        cc.output_dir = str(work)
        cc.target_cpu = "host"
        index: dict[str, list] = {}
        for i, (module, kernel, sig, dispatcher, overload) in enumerate(exports):
            symbol = f"k{i}_{kernel}"
            cc.export(symbol, overload.signature)(_caller(dispatcher, len(sig)))
            index.setdefault(module, []).append((kernel, tuple(sig), symbol, 0))
        with _host_features():
            _compile(cc)
        extension = next(p.name for p in work.iterdir() if p.name.split(".")[0] == name)
        _write_index(work, [extension], index)
        _replace(work, folder)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return len(exports)


def merge(folder, parts) -> int:
    """Join builds ``parts`` (folders of :func:`build`, each made in its own process under
    its own extension name, e.g. one per workload of ``rackdyn compile``) into one build in
    ``folder`` (replaced whole, or left as it was on failure); the parts are moved into it.
    A kernel's argument types exported by several parts are attached from the first that
    has them (each part's function is the kernel's own code for those types), so the
    kernels' modules must be importable here (the argument types name their classes).
    Returns the number of functions attached from the joined build."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        extensions: list[str] = []
        index: dict[str, list] = {}
        seen = set()
        for part in map(Path, parts):
            with open(part / INDEX_NAME, "rb") as f:
                own = pickle.load(f)
            offset = len(extensions)
            for name in own["extensions"]:
                if any(e.split(".")[0] == name.split(".")[0] for e in extensions):
                    raise ValueError(f"the parts {list(parts)!r} share the extension name "
                                     f"{name!r}; allowed: one name per part")
                os.replace(part / name, work / name)
                extensions.append(name)
            for module, entries in own["modules"].items():
                for kernel, arg_types, symbol, position in pickle.loads(entries):
                    key = (module, kernel, tuple(str(t) for t in arg_types))
                    if key not in seen:
                        seen.add(key)
                        index.setdefault(module, []).append(
                            (kernel, arg_types, symbol, position + offset))
        _write_index(work, extensions, index)
        _replace(work, folder)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return len(seen)


def _write_index(folder: Path, extensions, index) -> None:
    with open(folder / INDEX_NAME, "wb") as f:
        pickle.dump({"extensions": list(extensions),
                     "modules": {name: pickle.dumps(entries)
                                 for name, entries in index.items()}}, f)


def _replace(work: Path, folder: Path) -> None:
    """The finished build ``work`` in place of ``folder``."""
    if folder.exists():
        shutil.rmtree(folder)
    os.replace(work, folder)
