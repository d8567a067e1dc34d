"""The fixed cost of a command: ``import rackdyn`` and ``rackdyn simulate`` load only what they
use (docs/performance.md, "The fixed cost of a command").

Each check runs in a fresh interpreter (this test session has imported everything already) and
reads ``sys.modules`` afterwards. The heavy libraries named here cost 0.1-0.3 s each to import
(measured with ``python -X importtime``: pandas 0.30 s, scipy.optimize and scipy.interpolate
0.27 s, matplotlib 0.3 s, xarray 0.25 s) and the lumped-track simulation uses none of them:
pandas only where a table is made (``SimulationResult.summary``, ``to_dataframe``), xarray only
for the labelled histories (``SimulationResult.histories``), scipy.sparse only on the flexible
track. scipy.linalg is not listed: numba imports it when it loads its first kernel.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Never imported by ``import rackdyn`` alone.
NOT_ON_IMPORT = ("matplotlib", "pandas", "xarray", "scipy.optimize", "scipy.interpolate",
                 "scipy.sparse", "scipy.signal", "skfem", "gmsh", "meshio", "numba", "pyarrow",
                 "tqdm")

#: Never imported by ``rackdyn simulate`` on the lumped track with the analytical stiffness.
#: tqdm (with tqdm.auto's asyncio and ssl) only for a progress bar shown, which a short run
#: does not show.
NOT_IN_SIMULATE = ("matplotlib", "pandas", "xarray", "scipy.optimize", "scipy.interpolate",
                   "scipy.sparse", "scipy.signal", "scipy.integrate", "skfem", "gmsh",
                   "meshio", "rackdyn.rom.track.flexible", "rackdyn.app.report", "tqdm",
                   "asyncio")

LUMPED_CASE = """\
[track]
model = "lumped"

[operation]
lumped_time_step_s = 1.0e-4
"""


def _modules(code: str, env=None) -> set[str]:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, env=env)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.splitlines()[-1]))


def _loaded(modules: set[str], names) -> list[str]:
    return sorted(n for n in names if n in modules)


def test_import_rackdyn_loads_no_heavy_library():
    got = _modules("import json, sys, rackdyn; print(json.dumps(sorted(sys.modules)))")
    assert "rackdyn" in got  # the probe saw the import
    assert _loaded(got, NOT_ON_IMPORT) == []


#: Never imported by the command line's module and its parser (what every command, its
#: ``--help`` and a refused option load before any work): the numerical libraries come with
#: the work that needs them (numba's import alone is about 0.3 s).
NOT_IN_COMMAND_LINE = ("scipy", "numba", "llvmlite", "pyarrow", "pandas", "xarray",
                       "matplotlib", "tqdm", "skfem", "gmsh", "meshio",
                       "rackdyn.rom.dynamics.simulate", "rackdyn.rom.track.flexible")


def test_command_line_module_and_its_parser_load_no_numerical_library():
    got = _modules("import contextlib, io, json, sys\n"
                   "from rackdyn.app.cli import main\n"
                   "with contextlib.redirect_stdout(io.StringIO()), "
                   "contextlib.suppress(SystemExit):\n"
                   "    main(['simulate', '--help'])\n"
                   "print(json.dumps(sorted(sys.modules)))")
    assert "rackdyn.app.cli" in got and "argparse" in got  # the probe parsed
    assert _loaded(got, NOT_IN_COMMAND_LINE) == []


@pytest.mark.slow
def test_simulate_command_loads_only_what_the_lumped_run_uses(tmp_path):
    """The whole command (case, analytical stiffness and its fit, statics, stability check,
    time loop, histories.parquet and summary.csv) in a fresh process."""
    import os

    case = tmp_path / "case.toml"
    case.write_text(LUMPED_CASE)
    out = tmp_path / "run"
    code = ("import json, sys\n"
            "from rackdyn.app.cli import main\n"
            f"status = main(['simulate', '--case', {str(case)!r}, '--duration', '0.05', "
            f"'--out', {str(out)!r}])\n"
            "assert status == 0, status\n"
            "print(json.dumps(sorted(sys.modules)))\n")
    env = {**os.environ, "RACKDYN_CACHE_DIR": str(tmp_path / "cache")}
    got = _modules(code, env)
    assert (out / "histories.parquet").is_file() and (out / "summary.csv").is_file()
    assert {"numba", "pyarrow.parquet", "rackdyn.rom.dynamics.compiled"} <= got  # it ran
    assert _loaded(got, NOT_IN_SIMULATE) == []


def test_the_probe_sees_a_heavy_import():
    """The check can fail: a process that imports pandas shows it."""
    got = _modules("import json, sys, rackdyn, pandas; print(json.dumps(sorted(sys.modules)))")
    assert "pandas" in _loaded(got, NOT_ON_IMPORT)
