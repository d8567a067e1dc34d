"""Benchmark: ``rackdyn route examples/demo_line.toml --out DIR`` against real time.

Runs the command as a user would (a subprocess, the whole command: start-up, checks, the
stiffness model, every section's run, the files and the report page) ``--repeats`` times and
records the least wall time with its CPU time, and two ratios:

* **simulated time / wall time**: every section's run (climb and descent, continued from
  section to section, ``rackdyn.app.route``) at its target speed plus the stop runs, their
  recorded time against the command's wall time: the target is >= 5 (five times faster than
  real time); and against the CPU time of the command with its worker processes;
* **the line's scheduled running time / wall time**: the schedule's reference running time of
  the whole line (acceleration, braking and dwell included,
  :func:`rackdyn.rom.route.schedule.speed_profile`), for comparison.

``--workers`` lists the process counts to measure (each repeated ``--repeats`` times,
alternating, the least wall time kept per count): the independent chains of sections run in
that many processes.

    python benchmarks/bench_route.py [--repeats N] [--route FILE] [--workers 1 2]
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


def run_once(route: Path, out: Path, workers: int = 2) -> tuple[float, float, float]:
    """(wall [s], CPU of the child and its workers [s], simulated time the command reports
    [s])."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "route", str(route),
                           "--out", str(out), "--workers", str(workers)], capture_output=True,
                          text=True, check=False, env=os.environ.copy())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"rackdyn route failed ({proc.returncode}): {proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    m = re.search(r"([\d.]+) s simulated", proc.stdout)
    if m is None:
        raise SystemExit(f"no simulated time in the output: {proc.stdout[-1000:]}")
    return wall, cpu, float(m.group(1))


DEFAULT_WORKERS = 2
"""``rackdyn route``'s default process count: its figures have no suffix."""


def figure_suffix(workers: int) -> str:
    """The suffix of a figure measured with ``workers`` processes: none for the command's
    default (:data:`DEFAULT_WORKERS`, so that every run's default figures share one name),
    ``_workers<N>`` otherwise, whatever the order of ``--workers``."""
    return "" if workers == DEFAULT_WORKERS else f"_workers{workers}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--route", type=Path, default=ROOT / "examples" / "demo_line.toml")
    parser.add_argument("--workers", type=int, nargs="+", default=[DEFAULT_WORKERS])
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from rackdyn.meshes.route import load_route
    from rackdyn.rom.route.schedule import speed_profile
    from results import Recorder

    line_time = speed_profile(load_route(args.route)).total_time
    rec = Recorder("bench_route", notes=f"arguments: {vars(args)}")
    runs: dict[int, list] = {w: [] for w in args.workers}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            for w in args.workers:  # alternate runs: the same load for each count
                runs[w].append(run_once(args.route, Path(tmp) / f"out{k}_{w}", w))
                print(f"workers {w}: wall {runs[w][-1][0]:.1f} s, CPU {runs[w][-1][1]:.1f} s, "
                      f"load {os.getloadavg()[0]:.2f}", flush=True)
    for w in args.workers:
        wall, cpu, simulated = min(runs[w])
        tag = figure_suffix(w)
        rec.add(f"route_command_wall_s{tag}", wall, "s", workers=w)
        rec.add(f"route_command_cpu_s{tag}", cpu, "s", workers=w)
        rec.add(f"route_simulated_time_s{tag}", simulated, "s")
        rec.add(f"route_real_time_factor_simulated{tag}", simulated / wall, "-",
                target=f">= {TARGET_FACTOR:g} (5x real time)", workers=w)
        rec.add(f"route_real_time_factor_simulated_cpu{tag}", simulated / cpu, "-", workers=w)
        rec.add(f"route_line_schedule_time_factor{tag}", line_time / wall, "-")
    rec.add("route_line_schedule_time_s", line_time, "s")
    for key, fig in rec.figures.items():
        print(f"{key}: {fig['value']:.4g} {fig['unit']}")
    rec.write()


if __name__ == "__main__":
    main()
