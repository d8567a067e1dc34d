"""``rackdyn compile`` (rackdyn.app.kernels): the numba kernels compiled ahead of the first run.

The property that matters is checked from outside the process: a first process runs
:func:`compile_kernels`; a second process then runs what a user runs first (``rackdyn
simulate`` on both track models, the channels a sweep records, the FE assembly) and numba
reports no compilation the disk cache did not serve (``cache_misses``), and every signature the
run's kernels have is one the compile process compiled or loaded. That pair holds whatever the
cache held before ``rackdyn compile``, so the test uses the installation's own cache (which
the rest of the suite fills anyway) rather than compiling every kernel a second time in an
empty one (a minute of CPU); that a process in an empty cache compiles, and that the miss
counter sees it, is shown on the FE assembly, the cheapest kernel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from rackdyn.app.kernels import KERNEL_MODULES, WORKLOADS, cached_kernels

#: The first work of a user: what each workload of rackdyn compile stands for, run as a run
#: would (each its own call path, not compile_kernels' own).
FIRST_RUN = r"""
import json, sys, warnings
warnings.simplefilter("ignore")
from rackdyn.app import kernels
import importlib


def signatures():  # {kernel: its signatures in this process, as text}
    out = {}
    for key in kernels.cached_kernels():
        module, attr = key.rsplit(".", 1)
        obj = getattr(importlib.import_module(module), attr)
        out[key] = sorted(str(sig) for sig in obj.signatures)
    return out


before = kernels.cached_kernels()
if sys.argv[1] == "compile":
    done = kernels.compile_kernels(lambda text: None)
    print(json.dumps({"done": done, "before": before, "after": kernels.cached_kernels(),
                      "signatures": signatures()}))
elif sys.argv[1] == "fe":  # the cheapest first work: the FE assembly alone
    kernels._fe_assembly()
    print(json.dumps({"misses": kernels.cache_misses(), "after": kernels.cached_kernels()}))
else:
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.analysis.indices import INDEX_VARIABLES
    from rackdyn.rom.dynamics.simulate import simulate, simulate_batch
    from rackdyn.rom.stiffness.model import stiffness_model
    for model in ("lumped", "flexible"):
        case = default_case().replace("track", model=model)
        series = stiffness_model(case, "analytical", progress=False)
        simulate(case, series, duration=0.02, settling_time=0.01, progress=False)
        simulate_batch(case, series, duration=0.02, settling_time=0.01, progress=False,
                       channels=INDEX_VARIABLES)  # as a sweep records
    kernels._fe_assembly()
    print(json.dumps({"misses": kernels.cache_misses(), "after": kernels.cached_kernels(),
                      "signatures": signatures()}))
"""


def _run(what: str, cache_dir=None) -> dict:
    """The script in a new process; ``cache_dir`` None: the installation's own numba cache."""
    env = dict(os.environ)
    if cache_dir is None:
        env.pop("NUMBA_CACHE_DIR", None)
    else:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    proc = subprocess.run([sys.executable, "-c", FIRST_RUN, what], capture_output=True,
                          text=True, check=False, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.splitlines()[-1])


def test_cached_kernels_lists_each_kernel_once_under_its_module():
    kernels = cached_kernels()
    modules = {k.rsplit(".", 1)[0] for k in kernels}
    assert modules == set(KERNEL_MODULES)  # every module that defines a cached kernel
    assert "rackdyn.rom.dynamics.compiled.zhai_steps" in kernels
    # mesh_force is defined in rom.contact.mesh_force and imported by rom.dynamics.compiled
    assert "rackdyn.rom.contact.mesh_force.mesh_force" in kernels
    assert "rackdyn.rom.dynamics.compiled.mesh_force" not in kernels


@pytest.mark.slow
def test_after_compile_a_first_run_compiles_nothing(tmp_path):
    # The miss counter sees a compilation: in an empty cache, the FE assembly (the cheapest
    # workload; the time loops would compile for a minute) compiles its kernel.
    cold = _run("fe", tmp_path / "empty")
    assert cold["misses"]["rackdyn.fem.hex_assembly.scatter_elasticity"] > 0
    compiled = _run("compile")
    assert [name for name, _ in compiled["done"]] == [name for name, _, _ in WORKLOADS]
    assert all(seconds > 0.0 for _, seconds in compiled["done"])
    assert sum(compiled["before"].values()) == 0  # a new process: nothing loaded yet
    assert set(compiled["after"]) == set(compiled["before"])
    warm = _run("run")
    assert {k: v for k, v in warm["misses"].items() if v} == {}
    # every specialisation the run uses is one rackdyn compile made or loaded, so a cache
    # filled by nothing but rackdyn compile serves the run too
    for kernel, used in warm["signatures"].items():
        assert set(used) <= set(compiled["signatures"][kernel]), kernel
    # the kernels the run calls from Python were loaded (not compiled) in the warm process
    called = {k for k, v in warm["after"].items() if v}
    assert {"rackdyn.rom.dynamics.compiled.zhai_steps",
            "rackdyn.rom.dynamics.compiled.excitation_offsets",
            "rackdyn.rom.dynamics.compiled_flexible.flexible_steps",
            "rackdyn.fem.hex_assembly.scatter_elasticity"} <= called
    assert called <= {k for k, v in compiled["after"].items() if v}


def test_kernel_modules_are_every_module_that_defines_a_cached_kernel():
    """KERNEL_MODULES against the sources: every module of the package folders with an
    ``njit(cache=True ...)`` decorator (the list is what the ahead-of-time build exports and
    what cached_kernels reports)."""
    import re
    from pathlib import Path

    from rackdyn.app.kernels import PACKAGES, package_folders

    found = set()
    for package, folder in zip(PACKAGES, package_folders(), strict=True):
        root = Path(folder)
        for path in root.rglob("*.py"):
            if re.search(r"^@njit\(cache=True", path.read_text(encoding="utf-8"), re.M):
                rel = path.relative_to(root).with_suffix("")
                found.add(".".join((package, *rel.parts)))
    assert found == set(KERNEL_MODULES)


#: A lumped-track run of the command in this process, then what it used of numba: the
#: functions attached from the build and whether numba's registries were built.
COMMAND_RUN = r"""
import json, sys
from rackdyn.app.cli import main
status = main(["simulate", "--case", sys.argv[1], "--duration", "0.2", "--out", sys.argv[2]])
from rackdyn.meshes import ahead_of_time
print(json.dumps({"status": status, "attached": ahead_of_time.attached(),
                  "registries": "numba.np.arraymath" in sys.modules}))
"""


@pytest.mark.slow
def test_rackdyn_compile_command_prints_each_workload_and_exits_0(tmp_path):
    """The command as installed (the installation's own numba cache: loads, or compiles
    once), building the kernels ahead of time into the suite's result cache; then a lumped
    run of ``rackdyn simulate`` with that build attached compiles nothing, never builds
    numba's registries, and writes the same histories as a run without it
    (``RACKDYN_AHEAD_OF_TIME=0``)."""
    import pyarrow.parquet as pq

    from rackdyn.app.kernels import ahead_of_time_folder

    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "compile"],
                          capture_output=True, text=True, check=False, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name, what, _ in WORKLOADS:
        assert f"compiling {name}: {what} ..." in proc.stdout
        assert f"  {name}: " in proc.stdout
    assert "kernels compiled or loaded in" in proc.stdout
    assert "compiling the kernels ahead of time for this processor ..." in proc.stdout
    assert f"-> {ahead_of_time_folder()}" in proc.stdout
    assert proc.stderr == ""
    api = subprocess.run([sys.executable, "-c", "import rackdyn; "
                          "print(rackdyn.load_compiled_kernels())"],
                         capture_output=True, text=True, check=True)
    assert api.stdout.split() == ["True"]  # the API's call finds the build
    # histories in double precision: the float64 outputs themselves are compared
    double = '[operation]\noutput_precision = "double"\n'
    lumped = tmp_path / "lumped.toml"
    lumped.write_text('[track]\nmodel = "lumped"\n' + double)
    default = tmp_path / "default.toml"
    default.write_text(double)  # the default case: the flexible track
    for case, loop_module in ((lumped, "rackdyn.rom.dynamics.compiled"),
                              (default, "rackdyn.rom.dynamics.compiled_flexible")):
        runs = {}
        for aot in ("1", "0"):
            env = dict(os.environ, RACKDYN_AHEAD_OF_TIME=aot)
            out = tmp_path / f"{case.stem}{aot}"
            run = subprocess.run([sys.executable, "-c", COMMAND_RUN, str(case), str(out)],
                                 capture_output=True, text=True, check=False, env=env,
                                 timeout=600)
            assert run.returncode == 0, run.stderr[-2000:]
            runs[aot] = (json.loads(run.stdout.splitlines()[-1]),
                         pq.read_table(out / "histories.parquet"))
        (with_build, table), (without, reference) = runs["1"], runs["0"]
        assert with_build["status"] == 0 and without["status"] == 0
        assert with_build["registries"] is False and without["registries"] is True
        assert with_build["attached"][loop_module] >= 1  # the time loop at least
        assert without["attached"] == {}
        # every value, bit for bit (the flexible track's stencil contracts products into
        # FMAs: built for another processor's features, its bits would differ)
        assert table.equals(reference), case.stem


def test_package_folders_are_the_installed_modules_folders():
    import rackdyn.rom.dynamics.simulate

    import rackdyn.app.cli
    from rackdyn.app.kernels import package_folders

    folders = [os.path.realpath(f) for f in package_folders()]
    for module in (rackdyn.app.cli, rackdyn.rom.dynamics.simulate):
        path = os.path.realpath(module.__file__)
        assert any(path.startswith(f + os.sep) for f in folders), (path, folders)


def test_compile_bytecode_writes_what_an_import_without_bytecode_writing_reads(tmp_path):
    """``rackdyn compile``'s bytecode: a module of a folder it compiled is then imported
    from its ``.pyc`` by a process that writes no bytecode (``PYTHONDONTWRITEBYTECODE``),
    without compiling the source; an edited module is compiled from source again."""
    import importlib.util

    from rackdyn.app.kernels import compile_bytecode

    pkg = tmp_path / "probe_pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "mod.py").write_text("VALUE = 1\n")
    assert compile_bytecode([str(pkg)]) == []
    cached = importlib.util.cache_from_source(str(pkg / "sub" / "mod.py"))
    assert os.path.isfile(cached)
    code = ("import importlib._bootstrap_external as be, json, sys\n"
            "seen = []\n"
            "orig = be.SourceLoader.source_to_code\n"
            "def spy(self, data, path, *a, **k):\n"
            "    seen.append(path)\n"
            "    return orig(self, data, path, *a, **k)\n"
            "be.SourceLoader.source_to_code = spy\n"
            "import probe_pkg.sub.mod as m\n"
            "print(json.dumps([m.VALUE, [p for p in seen if 'probe_pkg' in p]]))\n")
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "PYTHONPATH": str(tmp_path)}

    def probe():
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env=env, check=True)
        return json.loads(proc.stdout)

    assert probe() == [1, []]  # from the bytecode
    (pkg / "sub" / "mod.py").write_text("VALUE = 22\n")  # another size: the .pyc is stale
    value, compiled = probe()
    assert value == 22 and compiled == [str(pkg / "sub" / "mod.py")]


@pytest.mark.slow
def test_rackdyn_compile_without_a_c_compiler_warns_and_the_cache_still_serves(tmp_path):
    """No working C compiler (``CC`` naming none): the ahead-of-time build is a warning on
    the standard error, the exit status 0, nothing left in the build folder; the just-in-time
    kernels are compiled or loaded as before."""
    env = dict(os.environ, CC=str(tmp_path / "no-such-cc"), RACKDYN_CACHE_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "compile"], env=env,
                          capture_output=True, text=True, check=False, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "kernels compiled or loaded in" in proc.stdout
    assert "rackdyn compile: warning: the kernels could not be compiled ahead of time" \
        in proc.stderr
    assert "The kernels compiled just in time serve every command" in proc.stderr
    assert not any((tmp_path / "kernels").glob("*/index.pickle"))
    assert "Traceback" not in proc.stderr


def test_prune_builds_keeps_the_newest_builds_and_the_current_one(tmp_path):
    from rackdyn.app.kernels import prune_builds

    for i, name in enumerate(["a", "b", "c", "d", "e", "current"]):
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (1000.0 + i, 1000.0 + i))  # a oldest ... e newest
    os.utime(tmp_path / "current", (500.0, 500.0))  # the current build, however old
    (tmp_path / ".tmp-build").mkdir()  # another process's build in progress: not touched
    removed = prune_builds(tmp_path / "current", keep=4)
    assert sorted(p.name for p in removed) == ["a", "b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".tmp-build", "c", "current", "d",
                                                          "e"]


@pytest.mark.slow
def test_compile_installation_runs_every_workload_in_this_process_or_in_several():
    """Without the build (``ahead_of_time=False``): in this process (one worker) and shared
    out over two spawned processes, every workload is run once and reported in the order of
    WORKLOADS with its time, and nothing is built; the processes say how many ran them."""
    from rackdyn.app.kernels import compile_installation

    for workers, processes in ((1, 1), (2, 2), (9, len(WORKLOADS))):
        said = []
        done = compile_installation(said.append, workers=workers, ahead_of_time=False)
        names = [name for name, _, _ in WORKLOADS]
        assert [name for name, _ in done.workloads] == names
        assert all(seconds > 0.0 for _, seconds in done.workloads)
        assert sorted(said) == sorted(f"{name}: {what}" for name, what, _ in WORKLOADS)
        assert (done.processes, done.functions, done.error) == (processes, 0, None)
