"""The console script's end (rackdyn.app.cli.run): the process ends without the interpreter's
teardown, after its exit handlers, with every byte written and the command's exit status
(docs/performance.md, "The fixed cost of a command")."""

from __future__ import annotations

import os
import subprocess
import sys

from rackdyn.meshes.case import default_case_text
from rackdyn.meshes.geometry import geometry_summary

import rackdyn

PROBE = ("import atexit, sys\n"
         "atexit.register(lambda: sys.stderr.write('exit handler ran\\n'))\n"
         "sys.argv = ['rackdyn', *sys.argv[1:]]\n"
         "from rackdyn.app.cli import run\n"
         "run()\n"
         "sys.stderr.write('not reached\\n')\n")


def _run(*args: str) -> subprocess.CompletedProcess:
    # buffered standard streams, as a user's shell gives them (not PYTHONUNBUFFERED)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True,
                          text=True, check=False, env=env)


def test_the_script_ends_with_its_status_its_output_flushed_and_its_exit_handlers_run():
    ok = _run("case")
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout == default_case_text()  # the whole default file through a pipe (27 kB)
    assert "exit handler ran" in ok.stderr and "not reached" not in ok.stderr
    small = _run("geometry")  # print()s smaller than the pipe's buffer: flushed at the end
    assert small.returncode == 0, small.stderr
    assert small.stdout == geometry_summary(rackdyn.geometry(rackdyn.default_case())) + "\n"
    bad = _run("case", "--case", "/nonexistent/case.toml")
    assert bad.returncode == 2
    assert "/nonexistent/case.toml" in bad.stderr and "exit handler ran" in bad.stderr
    usage = _run("simulate", "--no-such-option")  # argparse's own exit: status 2, as before
    assert usage.returncode == 2 and "exit handler ran" in usage.stderr
