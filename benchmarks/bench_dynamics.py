"""Benchmark of the vehicle-track coupled dynamics (rackdyn.rom.dynamics.simulate) on one core.

Run ``python benchmarks/bench_dynamics.py`` (options: ``--duration S`` simulated time after
settling, default 20; ``--batch N`` operating points in the batch run, default 6;
``--profile`` adds a cProfile of a 2 s run, top entries by internal time; ``--no-cli`` skips
the ``rackdyn simulate`` subprocess runs; ``--repeats N`` runs of each command duration;
``--flexible-only`` runs only the flexible-track section, :func:`flexible_figures`;
``--report`` also times a cold ``rackdyn report``, :func:`cold_report_time`, about 2-3 minutes;
``--stop-only`` runs only the stop's figures, :func:`stop_figures`: the cost of a 35 km/h
emergency stop per simulated second on the flexible track against a steady run's, target
within 20 %).

Prints, for the default case pinned to what the figures are about: the lumped track
(``track.model = "lumped"``) at dt = 1e-4 s (:data:`PINNED_CASE_TOML`, also the case file of
the ``rackdyn simulate`` runs; the default track model may change):

* the compile time of the numba kernels (a fresh ``NUMBA_CACHE_DIR`` in a subprocess: the
  first call of a new installation) against the cached first call (the same subprocess
  again, now loading the machine code) -- each as the wall time of a 0.1 s simulation;
* the wall time of the time loop and of the whole call (assembly, irregularity, static
  equilibrium, stability check included) for ``--duration`` s, and the real-time factor
  (wall time / simulated time; target: 20 s simulated in under 0.4 s of time loop, i.e.
  >= 50 times faster than real time);
* ``rackdyn simulate`` from outside (a new process: imports, case, analytical stiffness and
  its fit, simulation, Parquet output) for --duration 5, 10, 20 and 40 s, each ``--repeats``
  times (default 2), with the least-squares fit cost = fixed + slope * duration of the wall
  time and of the process's CPU time (user + system): the slope is the cost per simulated
  second (target 0.02 s, 50x real time), the fixed part the imports, statics and
  compile-cache load;
* the CPU time of each stage of the command's work in this process (:func:`stage_costs`:
  set-up, time loop, excitation offsets, summary, output files) at 5 and 40 s simulated and
  its slope per simulated second: less noisy than the subprocess fit, whose figure moves by
  +-30 % with the load of the shared machine;
* the time per operating point of a batch (grades 50-250 permille at 30 km/h plus
  100 permille at 20 km/h), recording every channel and, as a sweep does
  (rackdyn.rom.analysis.operating_points.run_points), only the channels the indices read
  (rackdyn.rom.analysis.indices.INDEX_VARIABLES), with the indices computed;
* beside each, the figure measured before the issue-10 speed work (:data:`BEFORE`).

The mesh stiffness is a synthetic support-modulated Fourier series (1/p and 1/L terms and
their products); the cost of a step does not depend on the stiffness content (the series is
tabulated once and interpolated). Threads are pinned to one (OMP/MKL/OpenBLAS environment
variables, set before NumPy is imported). The machine load (``os.getloadavg``) is printed
beside the figures: on a shared machine the other core may be busy.
"""

import os
import sys

if __name__ == "__main__":  # a script run: pin one BLAS thread before NumPy is imported
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from results import pin_threads

    _USER_THREADS = pin_threads()
else:  # imported (tests, another benchmark): the process is left as it is
    _USER_THREADS = {}

import argparse  # noqa: E402
import cProfile  # noqa: E402
import io  # noqa: E402
import math  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from rackdyn.meshes.case import default_case, parse_case  # noqa: E402
from rackdyn.rom.dynamics.simulate import simulate, simulate_batch  # noqa: E402
from rackdyn.rom.stiffness.fourier import fit_fourier  # noqa: E402

_RECORD = None
"""The run's :class:`results.Recorder` (set by :func:`main`; None when imported)."""


def _figure(key: str, value: float, unit: str, target: str | None = None) -> None:
    """Add a figure to this run's result file (benchmarks/results), when run as a script."""
    if _RECORD is not None:
        _RECORD.add(key, value, unit, target)


def synthetic_series(pitch: float = 0.1, spacing: float = 0.6, k0: float = 1.0e9):
    """Support-modulated stiffness k0 (1 + 0.15 cos 2pi x/p)(1 + 0.05 cos 2pi x/L) [N/m]."""
    x = np.arange(0.0, spacing, spacing / 1200)
    k = k0 * (1 + 0.15 * np.cos(2 * np.pi * x / pitch))
    k *= 1 + 0.05 * np.cos(2 * np.pi * x / spacing)
    return fit_fourier(x, k, pitch, spacing)


#: Figures of this benchmark on c83bac9 (before the issue-10 work on the overhead around the
#: loop), measured at load average 1.9-2.3 on the shared 2-core machine, 2026-12-15 [s]
#: (sweep_batch: best of 2; the other figures: one run of this benchmark).
BEFORE = {"whole_call": 0.862, "cli_fixed": 2.07, "cli_per_s": 0.044, "batch_whole": 6.58,
          "sweep_batch": 6.63}


PINNED_CASE_TOML = """\
# The case of the dynamics benchmark: the default case on the lumped track at dt = 1e-4 s
# (pinned: the default track model and step may change; the figures are about this one).
[track]
model = "lumped"

[operation]
lumped_time_step_s = 1.0e-4
"""

CLI_DURATIONS = (5.0, 10.0, 20.0, 40.0)
"""--duration values [s] of the ``rackdyn simulate`` runs whose cost is fitted."""

FLEXIBLE_CASE_TOML = """\
# The flexible-track figures' case: the default case pinned to the flexible track at its
# default step (the default track model and step may change; the figures are about this one).
[track]
model = "flexible"

[operation]
time_step_s = 6.0e-5
"""

FLEXIBLE_CLI_DURATIONS = (5.0, 40.0)
"""--duration values [s] of the flexible track's command slope (the issue's measure: a 5 s
and a 40 s run, alternately, least times)."""


def pinned_case():
    """The default case with :data:`PINNED_CASE_TOML` (lumped track, dt = 1e-4 s)."""
    import tomllib

    return parse_case(tomllib.loads(PINNED_CASE_TOML), source="bench_dynamics")


_FIRST_CALL = (
    "import time; t = time.perf_counter(); "
    "from rackdyn.rom.dynamics.simulate import simulate; "
    f"import sys; sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r}); "
    "from bench_dynamics import pinned_case, synthetic_series; "
    "simulate(pinned_case(), synthetic_series(), duration=0.1, settling_time=0.0, "
    "progress=False); print(time.perf_counter() - t)"
)


def user_environment() -> dict:
    """The environment a user's command runs in: this process's, with the thread variables
    this benchmark pins for itself (one BLAS thread) as they were before it pinned them."""
    env = dict(os.environ)
    for var, value in _USER_THREADS.items():
        if value is None:
            env.pop(var, None)
        else:
            env[var] = value
    return env


def cold_report_time() -> tuple[float, float]:
    """(wall, CPU) [s] of ``rackdyn report`` from a cold start, install excluded: a new
    process in the user's environment (:func:`user_environment`, both cores), an empty
    ``RACKDYN_CACHE_DIR`` (the FE curve is computed), a new output directory; the numba cache
    as installed (compiled on the first call of an installation, :func:`first_call_times`).
    CPU: user + system time of the finished child and its workers."""
    import resource
    import shutil
    import subprocess
    import sys
    import tempfile

    exe = shutil.which("rackdyn")
    cmd = [exe] if exe else [sys.executable, "-m", "rackdyn.app.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(user_environment(), RACKDYN_CACHE_DIR=os.path.join(tmp, "cache"))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd + ["report", "--out", os.path.join(tmp, "report")], env=env,
                       check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def first_call_times() -> tuple[float, float]:
    """(compile, cached) wall time [s] of a first 0.1 s simulation in a new process."""
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            done = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                                  capture_output=True, text=True)
            out.append(float(done.stdout.strip().splitlines()[-1]))
    return out[0], out[1]


def cli_runs(durations=CLI_DURATIONS, repeats: int = 2,
             case_toml: str = PINNED_CASE_TOML) -> list[tuple[float, float, float]]:
    """(duration [s], wall [s], CPU [s]) of ``rackdyn simulate --duration d`` in new processes.

    The case file is ``case_toml`` (default :data:`PINNED_CASE_TOML`, the lumped track; the
    flexible track's: :data:`FLEXIBLE_CASE_TOML`); the durations alternate in order (up, then
    down) so that a change of the machine's load spreads over all of them. CPU time: user +
    system time of the finished child (``resource.getrusage``), less sensitive than the wall
    time to the other core's load.
    """
    import resource
    import shutil
    import subprocess
    import sys
    import tempfile

    exe = shutil.which("rackdyn")
    cmd = [exe] if exe else [sys.executable, "-m", "rackdyn.app.cli"]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        case = os.path.join(tmp, "case.toml")
        with open(case, "w", encoding="utf-8") as fh:
            fh.write(case_toml)
        order = list(durations)
        for r in range(repeats):
            for d in order if r % 2 == 0 else order[::-1]:
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(cmd + ["simulate", "--case", case, "--duration", str(d),
                                      "--out", os.path.join(tmp, f"{d}-{r}")],
                               check=True, capture_output=True, text=True,
                               env=user_environment())
                wall = time.perf_counter() - t0
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                runs.append((float(d), wall, cpu))
    return runs


def fit_cost(durations, times) -> tuple[float, float, float]:
    """Least-squares cost = fixed + slope * duration: (fixed [s], slope [s/s], its standard
    error [s/s]; nan with fewer than three runs)."""
    d = np.asarray(durations, float)
    t = np.asarray(times, float)
    a = np.column_stack([np.ones_like(d), d])
    coef, *_ = np.linalg.lstsq(a, t, rcond=None)
    dof = d.size - 2
    if dof < 1:
        return float(coef[0]), float(coef[1]), math.nan
    resid = t - a @ coef
    cov = np.linalg.inv(a.T @ a) * float(resid @ resid) / dof
    return float(coef[0]), float(coef[1]), float(math.sqrt(cov[1, 1]))



def least_time_fit(runs, column: int) -> tuple[float, float]:
    """(fixed [s], slope [s/s]) of the least time per duration of ``runs`` (cli_runs rows;
    ``column`` 1 wall, 2 CPU), fitted as :func:`fit_cost`.

    The machine's noise only adds time: on this VM the first touch of fresh memory (the
    kernel zeroing the pages of the history buffer, ``clear_page_erms`` in ``perf``) took
    0.03-0.36 s for the same 128 MB from run to run, so the least time per duration is the
    figure of the command's own work and the plain fit the figure of a typical run.
    """
    by: dict = {}
    for row in runs:
        by[row[0]] = min(row[column], by.get(row[0], math.inf))
    d = sorted(by)
    fixed, slope, _ = fit_cost(d, [by[x] for x in d])
    return fixed, slope


STAGE_DURATIONS = (5.0, 40.0)
"""Simulated times [s] whose difference gives the per-stage cost per simulated second."""


def stage_costs(case, series, durations=STAGE_DURATIONS, repeats: int = 3) -> dict:
    """CPU time [s] of each stage of ``rackdyn simulate``'s work, in this process.

    Stages: set-up (rackdyn.rom.dynamics.simulate.prepare: assembly, irregularity sampling,
    statics, stability check), time loop (``cpu_time_s`` of the run: the compiled loop with
    the excitation offsets of each chunk), of which the excitation offsets (``prep.offsets``
    over every step, in chunks as the loop takes them), summary (``summarise``), output
    (``write_simulation``: histories.parquet and summary.csv into a temporary directory).
    Each stage is timed by ``time.process_time`` for each duration, ``repeats`` times in
    alternating order; the least time of each is kept (the load of the other core only
    adds). Returns {stage: (t_short [s], t_long [s], slope [s per simulated second])}, slope
    = (t_long - t_short) / (long - short).
    """
    import tempfile

    from rackdyn.rom.dynamics.integrator import CHUNK_STEPS
    from rackdyn.rom.dynamics.simulate import prepare, summarise, write_simulation

    best: dict = {}
    op = case.operation
    prepare(case, series, [op.grade], [op.speed], duration=0.1)  # load the kernels first
    simulate(case, series, duration=0.1, progress=False)
    for r in range(repeats):
        for d in durations if r % 2 == 0 else durations[::-1]:
            t = {}
            c0 = time.process_time()
            prep = prepare(case, series, [op.grade], [op.speed], duration=d)
            t["set-up (prepare)"] = time.process_time() - c0
            c0 = time.process_time()
            for a in range(0, prep.n_steps + 1, CHUNK_STEPS):
                prep.offsets(np.arange(a, min(a + CHUNK_STEPS, prep.n_steps + 1)))
            t["  of which in the loop: excitation offsets"] = time.process_time() - c0
            res = simulate(case, series, duration=d, progress=False)
            t["time loop (offsets included)"] = res.metadata["cpu_time_s"]
            c0 = time.process_time()
            summarise(res.record, res.channels)
            t["summary (mean, RMS)"] = time.process_time() - c0
            with tempfile.TemporaryDirectory() as tmp:
                c0 = time.process_time()
                write_simulation(res, tmp)
                t["histories.parquet + summary.csv"] = time.process_time() - c0
            for k, v in t.items():
                best[(k, d)] = min(v, best.get((k, d), math.inf))
    lo, hi = min(durations), max(durations)
    names = dict.fromkeys(k for k, _ in best)
    return {k: (best[(k, lo)], best[(k, hi)], (best[(k, hi)] - best[(k, lo)]) / (hi - lo))
            for k in names}

def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time, s")
    parser.add_argument("--batch", type=int, default=6, help="operating points in a batch")
    parser.add_argument("--profile", action="store_true", help="cProfile a 2 s run")
    parser.add_argument("--no-cli", action="store_true", help="skip the rackdyn simulate runs")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs of each rackdyn simulate duration")
    parser.add_argument("--flexible-only", action="store_true",
                        help="only the flexible-track figures")
    parser.add_argument("--report", action="store_true",
                        help="also time a cold rackdyn report (about 2-3 minutes)")
    parser.add_argument("--stop-only", action="store_true",
                        help="only the emergency stop's cost against a steady run's")
    args = parser.parse_args(argv)
    global _RECORD
    from results import Recorder

    _RECORD = Recorder("bench_dynamics", notes=f"arguments: {vars(args)}")
    try:
        _run(args)
    finally:
        _RECORD.write()


def _run(args) -> None:
    if args.stop_only:
        stop_figures()
        return
    if args.flexible_only:
        flexible_figures(args.duration)
        if not args.no_cli:
            flexible_command_figures(args.repeats)
        report_figure(args.report)
        return
    case = pinned_case()
    series = synthetic_series()
    dt = case.time_step

    compile_s, cached_s = first_call_times()
    _figure("lumped_first_call_compiling_s", compile_s, "s")
    _figure("lumped_first_call_cached_s", cached_s, "s")
    print(f"first call in a new process (0.1 s simulated): {compile_s:.2f} s compiling the "
          f"numba kernels, {cached_s:.2f} s with the cache  [{_load()}]")

    simulate(case, series, duration=0.1, progress=False, time_step=dt)  # load the kernels
    best = None
    for _ in range(3):
        t0 = time.perf_counter()
        res = simulate(case, series, duration=args.duration, progress=False, time_step=dt)
        total = time.perf_counter() - t0
        if best is None or res.metadata["wall_time_s"] < best[0]:
            best = (res.metadata["wall_time_s"], total, res)
    loop, total, res = best
    cpu = res.metadata["cpu_time_s"]
    sim = res.metadata["simulated_time_s"]
    rec = args.duration / sim
    print(f"single run: {sim:.2f} s simulated ({args.duration:g} s + settling) at dt = {dt:g} s "
          f"({int(round(sim / dt))} steps), best of 3  [{_load()}]")
    _figure("lumped_loop_s_per_simulated_s", loop / sim, "s/s")
    _figure("lumped_loop_us_per_step", 1e6 * loop / (sim / dt), "us")
    print(f"  time loop  {loop:7.3f} s   real-time factor {loop / sim:.4f} "
          f"({1e6 * loop / (sim / dt):.2f} us/step); for {args.duration:g} s: {loop * rec:.3f} s")
    print(f"  time loop CPU time {cpu:7.3f} s (process time: what the run itself used, less "
          f"sensitive to the other core's load)")
    print(f"  whole call {total:7.3f} s   (assembly, irregularity, statics, stability check; "
          f"before {BEFORE['whole_call']:.2f} s)")
    print(f"  target: {args.duration:g} s in < {0.02 * args.duration:.2f} s of time loop "
          f"(50x real time): {'met' if loop * rec < 0.02 * args.duration else 'NOT met'}")

    stages = stage_costs(case, series, repeats=args.repeats)
    lo, hi = STAGE_DURATIONS
    print(f"CPU time per stage of the command's work, in process (least of {args.repeats} "
          f"at {lo:g} and {hi:g} s simulated)  [{_load()}]:")
    for name, (t_lo, t_hi, slope) in stages.items():
        print(f"  {name:44s} {t_lo:6.3f} s {t_hi:6.3f} s  {slope:.4f} s per simulated second")
    total = sum(v[2] for k, v in stages.items() if not k.startswith(" "))
    print(f"  {'sum of the stages (offsets counted once)':44s} {'':17s} {total:.4f} s per "
          f"simulated second (target 0.02 s; aim 0.018 s)")

    if not args.no_cli:
        runs = cli_runs(CLI_DURATIONS, args.repeats)
        durations = [r[0] for r in runs]
        print(f"rackdyn simulate from outside (track.model = lumped, dt = {dt:g} s), "
              f"{len(runs)} runs of --duration {', '.join(f'{d:g}' for d in CLI_DURATIONS)} "
              f"s (+ {case.operation.settling_time:g} s settling)  [{_load()}]:")
        for label, col in (("wall", 1), ("CPU ", 2)):
            fixed, slope, err = fit_cost(durations, [r[col] for r in runs])
            print(f"  {label} time = {fixed:.2f} s + {slope:.4f} (+- {err:.4f}) s per "
                  f"simulated second ({1.0 / slope:.0f}x real time; target 0.02 s: "
                  f"{'met' if slope <= 0.02 else 'NOT met'})")
            lo_fixed, lo_slope = least_time_fit(runs, col)
            kind = "wall" if col == 1 else "cpu"
            _figure(f"lumped_simulate_command_{kind}_s_per_simulated_s", lo_slope, "s/s",
                    "<= 0.01 (100x real time)")
            _figure(f"lumped_simulate_command_{kind}_fixed_s", lo_fixed, "s")
            print(f"    least of the {args.repeats} runs per duration: {lo_fixed:.2f} s + "
                  f"{lo_slope:.4f} s per simulated second ({1.0 / lo_slope:.0f}x real time)")
        print("  runs (duration s, wall s, CPU s): "
              + ", ".join(f"({d:g}, {w:.2f}, {c:.2f})" for d, w, c in runs))
        print(f"  before: {BEFORE['cli_per_s']:.3f} s per simulated second after "
              f"{BEFORE['cli_fixed']:.2f} s (difference of a 1 s and a 20 s run)")

    grades = list(np.linspace(0.05, 0.25, max(args.batch - 1, 1)))[: args.batch]
    speeds = [30 / 3.6] * len(grades)
    if args.batch > 1:
        grades.append(0.1)
        speeds.append(20 / 3.6)
    grades, speeds = grades[: args.batch], speeds[: args.batch]
    t0 = time.perf_counter()
    out = simulate_batch(case, series, grades, speeds, duration=args.duration, progress=False,
                         time_step=dt)
    total_b = time.perf_counter() - t0
    loop_b = out[0].metadata["wall_time_s"]
    n = len(out)
    print(f"batch of {n}: time loop {loop_b:.2f} s ({loop_b / n:.3f} s per case, "
          f"real-time factor per case {loop_b / n / sim:.4f}); whole call {total_b:.2f} s  "
          f"[{_load()}]; before {BEFORE['batch_whole']:.2f} s")
    from rackdyn.rom.analysis.indices import INDEX_VARIABLES, simulation_indices

    t0 = time.perf_counter()
    out = simulate_batch(case, series, grades, speeds, duration=args.duration, progress=False,
                         time_step=dt, channels=INDEX_VARIABLES)
    for g, v, res in zip(grades, speeds, out, strict=True):
        simulation_indices(res.histories, case, g, v)
    total_s = time.perf_counter() - t0
    print(f"batch of {n} as a sweep records it ({len(out[0].channels)} channels) "
          f"with its indices: {total_s:.2f} s ({total_s / n:.3f} s per case)  [{_load()}]; "
          f"before (all channels) {BEFORE['sweep_batch']:.2f} s")

    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        simulate(case, series, duration=2.0, progress=False, time_step=dt)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        print(buf.getvalue())
    flexible_figures(args.duration)
    if not args.no_cli:
        flexible_command_figures(args.repeats)
    report_figure(args.report)


#: Budget of a cold ``rackdyn report`` on 2 cores [s]: 3 minutes with the flexible track the
#: default (an earlier 90 s budget was set for the lumped default, met at 58 s).
REPORT_BUDGET_S = 180.0


def report_figure(run: bool) -> None:
    """Print the cold ``rackdyn report`` time (:func:`cold_report_time`) when ``run``."""
    if not run:
        return
    wall, cpu = cold_report_time()
    _figure("report_cold_wall_s", wall, "s", f"< {REPORT_BUDGET_S:g}")
    _figure("report_cold_cpu_s", cpu, "s")
    print(f"rackdyn report from a cold start (empty RACKDYN_CACHE_DIR, numba cache warm): "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU of both cores; target < {REPORT_BUDGET_S:.0f} s: "
          f"{'met' if wall < REPORT_BUDGET_S else 'NOT met'}  [{_load()}]")


def flexible_figures(duration: float) -> None:
    """The flexible track's compiled loop (rackdyn.rom.dynamics.compiled_flexible): one
    run of ``duration`` s on ``[track] model = "flexible"`` at the default case's time step,
    best of 2 by CPU time;
    target: 20 s simulated in < 4 s of time loop on one core (5x faster than real time)."""
    from rackdyn.rom.track.flexible import flexible_parameters, window_blocks

    case = default_case().replace("track", model="flexible")
    dt = case.time_step
    series = synthetic_series()
    simulate(case, series, duration=0.1, progress=False, time_step=dt)  # load the kernels
    best = None
    for _ in range(2):
        t0 = time.perf_counter()
        res = simulate(case, series, duration=duration, progress=False, time_step=dt)
        total = time.perf_counter() - t0
        if best is None or res.metadata["cpu_time_s"] < best[0]:
            best = (res.metadata["cpu_time_s"], total, res)
    cpu, total, res = best
    loop, sim = res.metadata["wall_time_s"], res.metadata["simulated_time_s"]
    steps = int(round(sim / dt))
    from rackdyn.rom.dynamics.system import build_system

    p = flexible_parameters(case)
    sys_ = build_system(case, case.operation.grade, case.operation.speed, 1e9)
    ends = np.concatenate([sys_.wheel_x, sys_.pinion_x])
    span = float(ends.max() - ends.min())  # m, first to last contact
    print(f"flexible track: {sim:.2f} s simulated at dt = {dt:g} s ({steps} steps), window "
          f"{window_blocks(p, span)} rack segments (margin {p.window_margin:g} m), best of 2  "
          f"[{_load()}]")
    print(f"  time loop  {loop:7.3f} s wall, {cpu:.3f} s CPU ({1e6 * cpu / steps:.2f} us/step);"
          f" real-time factor {cpu / sim:.3f} (CPU); whole call {total:.2f} s")
    rec = duration / sim
    _figure("flexible_loop_cpu_s_per_simulated_s", cpu / sim, "s/s")
    _figure("flexible_loop_us_per_step", 1e6 * cpu / steps, "us")
    print(f"  target: {duration:g} s in < {0.2 * duration:.1f} s of time loop (5x real time, "
          f"one core): {'met' if cpu * rec < 0.2 * duration else 'NOT met'} (CPU "
          f"{cpu * rec:.2f} s, wall {loop * rec:.2f} s for {duration:g} s)")


def stop_figures(repeats: int = 3) -> tuple[float, float]:
    """The time loop's CPU time per simulated second of a 35 km/h emergency stop of a descent
    on 250 permille (1.5 m/s^2, 0.5 s build-up, 2 s hold: 9.2 s simulated after the 0.5 s of
    settling) on the flexible track with UIC 774-3's elastic-plastic ballast law at the
    default case's time step, against a steady descent of the same simulated time on the same
    track; alternate runs, least CPU times. Target: the stop within 20 % of the steady run
    (the reference motion, the creepages' slip and geometric channels and the two flanks cost
    a little per step). Also the steady run with the linear ballast spring: what the law's
    per-sleeper return mapping costs. Returns (steady, stop) in s per simulated s."""
    base = default_case().replace("track", model="flexible",
                                  ballast_longitudinal_law="uic_774_3")
    steady = base.replace("braking", mode="descent", event="none")
    stop = base.replace("braking", mode="descent", event="emergency_stop")
    linear = steady.replace("track", ballast_longitudinal_law="linear")
    series = synthetic_series()
    v = 35 / 3.6
    run_time = 0.5 + (v / 1.5 + 0.25) + 2.0  # event, stop, hold [s]
    runs = {"steady": steady, "stop": stop, "linear": linear}
    for c in runs.values():  # load the kernels
        simulate(c, series, 0.25, v, duration=0.1, progress=False)
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeats):
        for name, c in runs.items():
            res = simulate(c, series, 0.25, v, duration=run_time, progress=False)
            per_s = res.metadata["cpu_time_s"] / res.metadata["simulated_time_s"]
            best[name] = min(best[name], per_s)
    ratio = best["stop"] / best["steady"]
    law = best["steady"] / best["linear"]
    print(f"flexible track, UIC 774-3 ballast, 35 km/h on 250 permille, {run_time + 0.5:.2f} s "
          f"simulated, least of {repeats} alternate runs  [{_load()}]")
    print(f"  steady descent   {best['steady']:.4f} s CPU per simulated s "
          f"({law:.3f} x the linear ballast spring's {best['linear']:.4f})")
    print(f"  emergency stop   {best['stop']:.4f} s CPU per simulated s: {ratio:.3f} x the "
          f"steady run (target <= 1.2: {'met' if ratio <= 1.2 else 'NOT met'})")
    _figure("stop_steady_descent_cpu_s_per_simulated_s", best["steady"], "s/s")
    _figure("stop_emergency_cpu_s_per_simulated_s", best["stop"], "s/s")
    _figure("stop_steady_linear_ballast_cpu_s_per_simulated_s", best["linear"], "s/s")
    _figure("stop_over_steady_cost_ratio", ratio, "-", "<= 1.2")
    _figure("uic_ballast_over_linear_cost_ratio", law, "-")
    return best["steady"], best["stop"]


def flexible_command_figures(repeats: int) -> None:
    """``rackdyn simulate`` on the flexible track (:data:`FLEXIBLE_CASE_TOML`) from outside:
    ``--duration`` 5 and 40 s alternately, ``repeats`` runs each; the slope of the least
    times per duration is the cost per simulated second (target 0.05 s, 20x real time)."""
    runs = cli_runs(FLEXIBLE_CLI_DURATIONS, max(repeats, 1), FLEXIBLE_CASE_TOML)
    print(f"rackdyn simulate from outside (track.model = flexible, dt = 6e-5 s), {len(runs)} "
          f"runs of --duration {', '.join(f'{d:g}' for d in FLEXIBLE_CLI_DURATIONS)} s  "
          f"[{_load()}]:")
    for label, col in (("wall", 1), ("cpu", 2)):
        fixed, slope = least_time_fit(runs, col)
        _figure(f"flexible_simulate_command_{label}_s_per_simulated_s", slope, "s/s",
                "<= 0.05 (20x real time)")
        _figure(f"flexible_simulate_command_{label}_fixed_s", fixed, "s")
        print(f"  {label} least time per duration: {fixed:.2f} s + {slope:.4f} s per simulated "
              f"second ({1.0 / slope:.1f}x real time; target 0.05 s: "
              f"{'met' if slope <= 0.05 else 'NOT met'})")
    print("  runs (duration s, wall s, CPU s): "
          + ", ".join(f"({d:g}, {w:.2f}, {c:.2f})" for d, w, c in runs))


if __name__ == "__main__":
    main()
