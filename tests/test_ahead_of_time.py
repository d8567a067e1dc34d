"""rackdyn.meshes.ahead_of_time: kernels built into an extension module and attached to their
dispatchers. Each process here is new, with a numba cache of its own, so that what runs is
what the build made: a run with the build attached compiles and loads nothing of numba's."""

import json
import os
import subprocess
import sys
import textwrap
import warnings

import pytest
from rackdyn.meshes import ahead_of_time

#: A module of kernels as rackdyn's are written: options of their own, a NamedTuple of
#: arrays, and the attach call at the end.
KERNELS = textwrap.dedent('''
    from typing import NamedTuple

    import numpy as np
    from numba import njit

    from rackdyn.meshes import ahead_of_time


    class Pair(NamedTuple):
        a: np.ndarray
        scale: float


    @njit(cache=True, error_model="numpy")
    def ratio(x, y):
        return x / y


    @njit(cache=True)
    def scaled_sum(p, out):
        out[0] = p.scale * p.a.sum()
        return out.size


    @njit(cache=True)
    def checked(x):
        if x < 0.0:
            raise ValueError("x < 0: allowed x >= 0")
        return x


    def worker_probe():  # a task of rackdyn.rom.parallel's workers
        return (str(ahead_of_time.enabled_folder()), ahead_of_time.attached(),
                float(ratio(1.0, 4.0)), len(ratio.signatures))


    ahead_of_time.attach(__name__)
''')

#: Calls the kernels with the types the build exports, then builds into argv[1].
BUILD = textwrap.dedent('''
    import sys
    import numpy as np
    import aot_demo_kernels as k
    from rackdyn.meshes import ahead_of_time
    k.ratio(1.0, 2.0)
    k.scaled_sum(k.Pair(np.arange(3.0), 2.0), np.zeros(1))
    k.checked(1.0)
    print(ahead_of_time.build(sys.argv[1], ["aot_demo_kernels"]))
''')

#: Enables the build in argv[1] (unless argv[2] == "jit"), then calls the kernels.
RUN = textwrap.dedent('''
    import json, math, sys
    import numpy as np
    from rackdyn.meshes import ahead_of_time
    if sys.argv[2] == "after":  # the module imported first, then the build enabled
        import aot_demo_kernels as k
    enabled = sys.argv[2] != "jit" and ahead_of_time.enable(sys.argv[1])
    import aot_demo_kernels as k
    out = np.zeros(1)
    n = k.scaled_sum(k.Pair(np.arange(3.0), 2.0), out)
    by_zero = k.ratio(1.0, 0.0)
    try:
        k.checked(-1.0)
        raised = None
    except ValueError as exc:
        raised = str(exc)
    before = {"ratio": len(k.ratio.signatures), "scaled_sum": len(k.scaled_sum.signatures),
              "checked": len(k.checked.signatures),
              "registries": "numba.np.arraymath" in sys.modules}
    ints = k.ratio(1, 2)  # not a type the build holds: compiled just in time
    print(json.dumps({"enabled": bool(enabled), "attached": ahead_of_time.attached(),
                      "sum": out[0], "n": n, "by_zero": repr(by_zero), "ints": ints,
                      "raised": raised,
                      "before": before, "after": len(k.ratio.signatures)}))
''')


def _python(tmp_path, code, *args, cache="numba"):
    env = dict(os.environ, PYTHONPATH=str(tmp_path), NUMBA_CACHE_DIR=str(tmp_path / cache))
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=tmp_path,
                          env=env, capture_output=True, text=True, check=False, timeout=600)


def _run(tmp_path, build, mode, cache) -> dict:
    """The :data:`RUN` script on the build in ``build`` (``mode``: "aot", "jit", "after"),
    in a new process with the numba cache ``cache``: what it printed."""
    proc = _python(tmp_path, RUN, build, mode, cache=cache)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(folder, build process) of the demo kernels' build."""
    tmp = tmp_path_factory.mktemp("aot")
    (tmp / "aot_demo_kernels.py").write_text(KERNELS)
    proc = _python(tmp, BUILD, tmp / "build", cache="numba-build")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return tmp, proc


@pytest.mark.slow
def test_build_exports_each_compiled_signature_and_writes_its_index(built):
    tmp, proc = built
    # ratio(float64, float64), scaled_sum(Pair, array), checked(float64)
    assert int(proc.stdout.split()[-1]) == 3
    names = sorted(p.name for p in (tmp / "build").iterdir())
    assert names[0] == ahead_of_time.INDEX_NAME
    assert names[1].startswith(ahead_of_time.EXTENSION_NAME) and len(names) == 2


@pytest.mark.slow
def test_a_run_with_the_build_enabled_compiles_nothing_and_keeps_each_kernels_options(built):
    tmp, _ = built
    got = _run(tmp, tmp / "build", "aot", "numba-aot")
    assert got["enabled"] and got["attached"] == {"aot_demo_kernels": 3}
    assert got["sum"] == 6.0 and got["n"] == 1  # 2 x (0 + 1 + 2), out.size
    # error_model="numpy" kept: 1/0 is inf (the Python error model raises ZeroDivisionError)
    assert got["by_zero"] == "inf"
    # a kernel's exception reaches the caller, its type and message kept
    assert got["raised"] == "x < 0: allowed x >= 0"
    # no kernel compiled or loaded by numba, and its registries never built
    assert got["before"] == {"ratio": 0, "scaled_sum": 0, "checked": 0, "registries": False}
    # a call with other types is numba's as before
    assert got["ints"] == 0.5 and got["after"] == 1
    ref = _run(tmp, tmp / "build", "jit", "numba-jit")
    assert not ref["enabled"] and ref["attached"] == {}
    assert ref["before"]["registries"] and ref["before"]["ratio"] == 1
    assert (ref["sum"], ref["n"], ref["by_zero"], ref["ints"], ref["raised"]) == \
        (got["sum"], got["n"], got["by_zero"], got["ints"], got["raised"])


@pytest.mark.slow
def test_enable_attaches_the_kernel_modules_imported_before_it(built):
    tmp, _ = built
    got = _run(tmp, tmp / "build", "after", "numba-after")
    assert got["attached"] == {"aot_demo_kernels": 3}
    assert got["before"] == {"ratio": 0, "scaled_sum": 0, "checked": 0, "registries": False}


@pytest.mark.slow
def test_a_build_from_kernels_loaded_from_numbas_cache_runs_the_same(built):
    tmp, _ = built
    # the build's own numba cache now holds the kernels: this build links what it loaded
    proc = _python(tmp, BUILD, tmp / "again", cache="numba-build")
    assert proc.returncode == 0, proc.stderr[-3000:]
    first = _run(tmp, tmp / "build", "aot", "r1")
    again = _run(tmp, tmp / "again", "aot", "r2")
    assert again == first and again["before"]["registries"] is False


#: Enables the build in argv[1], then asks two spawned workers (rackdyn.rom.parallel).
WORKERS = textwrap.dedent('''
    import json, sys
    from rackdyn.meshes import ahead_of_time
    from rackdyn.rom.parallel import map_tasks
    ahead_of_time.enable(sys.argv[1])
    import aot_demo_kernels as k
    got = []
    map_tasks(k.worker_probe, [(), ()], got.append, workers=2)
    print(json.dumps(got))
''')


@pytest.mark.slow
def test_spawned_workers_load_the_build_their_parent_loaded(built):
    tmp, _ = built
    proc = _python(tmp, WORKERS, tmp / "build", cache="numba-workers")
    assert proc.returncode == 0, proc.stderr[-3000:]
    for folder, attached, quarter, signatures in json.loads(proc.stdout.splitlines()[-1]):
        assert folder == str(tmp / "build") and attached == {"aot_demo_kernels": 3}
        assert quarter == 0.25 and signatures == 0  # the build's function, not numba's


def test_enable_without_a_build_returns_false_and_a_damaged_build_warns(tmp_path, monkeypatch):
    monkeypatch.setattr(ahead_of_time, "_ENABLED", None)
    assert ahead_of_time.enable(tmp_path / "none") is False
    assert ahead_of_time.enabled_folder() is None and ahead_of_time.attached() == {}
    (tmp_path / ahead_of_time.INDEX_NAME).write_bytes(b"not a pickle")
    with pytest.warns(RuntimeWarning, match="could not be loaded .* run `rackdyn compile`"):
        assert ahead_of_time.enable(tmp_path) is False
    assert ahead_of_time.enabled_folder() is None


def test_attach_without_enable_does_nothing(monkeypatch):
    monkeypatch.setattr(ahead_of_time, "_ENABLED", None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ahead_of_time.attach("rackdyn.rom.dynamics.compiled") == 0
    assert ahead_of_time.attached() == {}


#: Calls some of the kernels (argv[3]: comma-separated names), then builds them into argv[1]
#: as the extension argv[2]: one part of a build made in several processes.
BUILD_PART = textwrap.dedent('''
    import sys
    import numpy as np
    import aot_demo_kernels as k
    from rackdyn.meshes import ahead_of_time
    calls = {"ratio": lambda: k.ratio(1.0, 2.0),
             "scaled_sum": lambda: k.scaled_sum(k.Pair(np.arange(3.0), 2.0), np.zeros(1)),
             "checked": lambda: k.checked(1.0)}
    for name in sys.argv[3].split(","):
        calls[name]()
    print(ahead_of_time.build(sys.argv[1], ["aot_demo_kernels"], sys.argv[2]))
''')


@pytest.mark.slow
def test_parts_built_in_two_processes_merge_into_one_build_that_runs_the_same(built,
                                                                              monkeypatch):
    """Two parts, each built by its own process from the kernels it called (``ratio`` in
    both), joined by merge: each kernel's types attached once, from the first part that
    has them; the run compiles nothing and gives the single build's results."""
    tmp, _ = built
    monkeypatch.syspath_prepend(str(tmp))  # merge reads the argument types (the Pair class)
    parts = []
    for i, names in enumerate(("ratio,scaled_sum", "ratio,checked"), start=1):
        part = tmp / f"part{i}"
        proc = _python(tmp, BUILD_PART, part, f"demo_part_{i}", names, cache=f"numba-p{i}")
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert int(proc.stdout.split()[-1]) == 2
        parts.append(part)
    assert ahead_of_time.merge(tmp / "merged", parts) == 3
    files = sorted(p.name.split(".")[0] for p in (tmp / "merged").iterdir())
    assert files == ["demo_part_1", "demo_part_2", ahead_of_time.INDEX_NAME.split(".")[0]]
    merged = _run(tmp, tmp / "merged", "aot", "numba-merged")
    single = _run(tmp, tmp / "build", "aot", "numba-single")
    assert merged == single and merged["attached"] == {"aot_demo_kernels": 3}
    assert merged["before"]["registries"] is False


def test_merge_refuses_parts_of_one_extension_name_and_leaves_the_folder(tmp_path):
    import pickle

    for i in (1, 2):
        part = tmp_path / f"p{i}"
        part.mkdir()
        (part / "same.so").write_bytes(b"")
        with open(part / ahead_of_time.INDEX_NAME, "wb") as f:
            pickle.dump({"extensions": ["same.so"], "modules": {}}, f)
    target = tmp_path / "build"
    target.mkdir()
    (target / "kept").write_text("a build before")
    with pytest.raises(ValueError, match="share the extension name 'same.so'"):
        ahead_of_time.merge(target, [tmp_path / "p1", tmp_path / "p2"])
    assert (target / "kept").read_text() == "a build before"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".build-")]


def test_a_missing_c_compiler_is_said_before_any_kernel_is_looked_at(tmp_path, monkeypatch):
    """``CC`` naming no program: build raises the RuntimeError that names it, before it looks
    for compiled kernels (here there are none, which would be a ValueError) or does any LLVM
    work; a compiler that exists passes the check."""
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc") + " -O2")
    with pytest.raises(RuntimeError, match=r"no C compiler: '.*no-such-cc' \(the CC"):
        ahead_of_time.build(tmp_path / "build", ["aot_no_such_module"])
    assert not (tmp_path / "build").exists()
    monkeypatch.setenv("CC", sys.executable)  # a program that exists
    with pytest.raises(ModuleNotFoundError):  # past the check: the modules are looked at
        ahead_of_time.build(tmp_path / "build", ["aot_no_such_module"])
