"""Benchmark: ``rackdyn route examples/demo_line.toml --out DIR`` against real time.

Runs the command as a user would (a subprocess, the whole command: start-up, checks, the
stiffness model, every section's run, the files and the report page) ``--repeats`` times and
records the least wall time with its CPU time, and two ratios:

* **simulated time / wall time**: the sections the dynamics runs (the uphill and level ones;
  downhill sections are not run, ``rackdyn.app.route``), their recorded run time at the
  target speed against the command's wall time: the target is >= 5 (five times faster than
  real time);
* **the line's scheduled running time / wall time**: the schedule's reference running time of
  the whole line (acceleration, braking and dwell included,
  :func:`rackdyn.rom.route.schedule.speed_profile`), for comparison; it flatters the command
  while the descent is not run.

    python benchmarks/bench_route.py [--repeats N] [--route FILE]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_FACTOR = 5.0


def run_once(route: Path, out: Path) -> tuple[float, float, float]:
    """(wall [s], CPU of the child [s], simulated time the command reports [s])."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "route", str(route),
                           "--out", str(out)], capture_output=True, text=True, check=False,
                          env=os.environ.copy())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"rackdyn route failed ({proc.returncode}): {proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    m = re.search(r"([\d.]+) s simulated", proc.stdout)
    if m is None:
        raise SystemExit(f"no simulated time in the output: {proc.stdout[-1000:]}")
    return wall, cpu, float(m.group(1))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--route", type=Path, default=ROOT / "examples" / "demo_line.toml")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from rackdyn.meshes.route import load_route
    from rackdyn.rom.route.schedule import speed_profile
    from results import Recorder

    line_time = speed_profile(load_route(args.route)).total_time
    rec = Recorder("bench_route", notes=f"arguments: {vars(args)}")
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            runs.append(run_once(args.route, Path(tmp) / f"out{k}"))
    wall, cpu, simulated = min(runs)
    rec.add("route_command_wall_s", wall, "s")
    rec.add("route_command_cpu_s", cpu, "s")
    rec.add("route_simulated_time_s", simulated, "s")
    rec.add("route_real_time_factor_simulated", simulated / wall, "-",
            target=f">= {TARGET_FACTOR:g} (5x real time)")
    rec.add("route_real_time_factor_simulated_cpu", simulated / cpu, "-")
    rec.add("route_line_schedule_time_s", line_time, "s")
    rec.add("route_line_schedule_time_factor", line_time / wall, "-")
    for key, fig in rec.figures.items():
        print(f"{key}: {fig['value']:.4g} {fig['unit']}")
    rec.write()


if __name__ == "__main__":
    main()
