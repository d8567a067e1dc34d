"""Benchmark: the Morris sensitivity screening (8 inputs, 10 trajectories, i.e.
90 dynamics runs of 10 s, target under 10 minutes on 2 cores).

Runs the screening of ``rackdyn/app/studies/screening.toml`` (its inputs, 10 s at 100 permille and
30 km/h, on the track model and time step the file names: the flexible track at 3e-5 s) with
``--trajectories`` trajectories (default 2: a scaled-down run) on ``--workers`` processes, from
a cold start (new output directory, empty in-process stiffness memo), and prints the wall time,
the time per run and the extrapolation to the issue's 8 inputs x 10 trajectories = 90 runs
(linear in the run count: every run is one independent simulation of the same length).
It names the time-loop kernel it ran on and the machine load (the other core
may be busy on a shared machine), and, less dependent on that load, the CPU time per run and
what 90 runs would take on otherwise idle cores.

    python benchmarks/bench_study.py [--trajectories N] [--workers N] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
import warnings

TARGET_INPUTS, TARGET_TRAJECTORIES, TARGET_S = 8, 10, 600.0


def kernel_name(track_model: str = "lumped") -> str:
    """The time loop the dynamics runs on: the module of the track model's loop
    (rackdyn.rom.dynamics.compiled.zhai_steps for the lumped track, compiled_flexible.
    flexible_steps for the flexible one) and whether it is compiled (its source has numba
    decorators)."""
    import importlib
    import inspect

    name, what = (("compiled_flexible", "flexible_steps") if track_model == "flexible" else
                  ("compiled", "zhai_steps"))
    try:
        module = importlib.import_module(f"rackdyn.rom.dynamics.{name}")
    except ImportError:  # no compiled loop: the NumPy step of rackdyn.rom.dynamics.integrator
        module, what = importlib.import_module("rackdyn.rom.dynamics.integrator"), "integrate"
    src = inspect.getsource(module)
    compiled = "@njit" in src or "@numba." in src or "@nb." in src
    return (f"{module.__name__}.{what} "
            f"({'numba-compiled loop' if compiled else 'NumPy loop, not compiled'})")


def _cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (the pool's
    workers are joined when the study's pool closes)."""
    import resource

    t = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        t += r.ru_utime + r.ru_stime
    return t


def main(argv=None) -> int:
    from rackdyn.meshes.case import default_case

    from rackdyn.app.study import load_study, run_study, study_file

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectories", type=int, default=2)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", help="output directory (default: a temporary one)")
    args = ap.parse_args(argv)
    study = dataclasses.replace(load_study(study_file("screening")),
                                trajectories=args.trajectories)
    d = len(study.inputs)
    runs = args.trajectories * (d + 1)
    print(f"Morris screening: {d} inputs ({', '.join(i.key for i in study.inputs)}), "
          f"{args.trajectories} trajectories = {runs} runs of "
          f"{study.fixed['operation.duration_s']:g} s, {args.workers} workers")
    track = study.fixed.get("track.model", default_case().track.model)
    dt = study.fixed.get("operation.time_step_s", default_case().operation.time_step)
    print(f"track model: {track}, time step {dt:g} s")
    print(f"kernel: {kernel_name(track)}")
    print(f"load before: {os.getloadavg()[0]:.2f} (1 min average, {os.cpu_count()} cores)")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or tmp
        cpu0 = _cpu_seconds()
        t0 = time.perf_counter()
        with warnings.catch_warnings():  # one trajectory has no spread: sigma is nan
            warnings.simplefilter("ignore", RuntimeWarning)
            run_study(study, default_case(), out, workers=args.workers, progress=True)
        wall = time.perf_counter() - t0
        cpu = _cpu_seconds() - cpu0
    target_runs = TARGET_TRAJECTORIES * (TARGET_INPUTS + 1)
    per_run = wall / runs
    print(f"wall time {wall:.1f} s, {per_run:.2f} s per run ({per_run * args.workers:.2f} s "
          f"of one core), load after: {os.getloadavg()[0]:.2f}")
    est = per_run * target_runs
    print(f"extrapolated to {TARGET_INPUTS} inputs x {TARGET_TRAJECTORIES} trajectories = "
          f"{target_runs} runs: {est:.0f} s = {est / 60:.1f} min (target {TARGET_S / 60:.0f} "
          f"min: {'met' if est < TARGET_S else 'NOT met'})")
    idle = cpu / runs * target_runs / max(args.workers, 1)
    print(f"CPU time {cpu:.1f} s ({cpu / runs:.2f} s per run, this process and its workers): "
          f"{target_runs} runs on {args.workers} otherwise idle cores would take about "
          f"{idle:.0f} s = {idle / 60:.1f} min (target: {'met' if idle < TARGET_S else 'NOT met'})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
