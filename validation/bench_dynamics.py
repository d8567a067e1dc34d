"""Benchmark of the vehicle-track coupled dynamics (rackdyn.rom.dynamics.simulate) on one core.

Run ``python -m rackdyn.validation.bench_dynamics`` (options: ``--duration S`` simulated time after
settling, default 20; ``--batch N`` operating points in the batch run, default 6;
``--profile`` adds a cProfile of a 2 s run, top entries by internal time).

Prints, for the default case at its default time step: the wall time of the time loop and of
the whole call (assembly, irregularity, static equilibrium, stability check included), the
real-time factor (wall time / simulated time; < 1 is faster than real time), and the time per
operating point of a batch (grades 50-250 permille at 30 km/h plus 100 permille at 20 km/h).
Target: under 10 s for 20 s simulated on one core.

The mesh stiffness is a synthetic support-modulated Fourier series (1/p and 1/L terms and
their products); the cost of a step does not depend on the stiffness content (the series is
tabulated once and interpolated). Threads are pinned to one (OMP/MKL/OpenBLAS environment
variables, set before NumPy is imported).
"""

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
             "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import cProfile  # noqa: E402
import io  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from rackdyn.meshes.case import default_case  # noqa: E402
from rackdyn.rom.dynamics.simulate import simulate, simulate_batch  # noqa: E402
from rackdyn.rom.stiffness.fourier import fit_fourier  # noqa: E402


def synthetic_series(pitch: float = 0.1, spacing: float = 0.6, k0: float = 1.0e9):
    """Support-modulated stiffness k0 (1 + 0.15 cos 2pi x/p)(1 + 0.05 cos 2pi x/L) [N/m]."""
    x = np.arange(0.0, spacing, spacing / 1200)
    k = k0 * (1 + 0.15 * np.cos(2 * np.pi * x / pitch))
    k *= 1 + 0.05 * np.cos(2 * np.pi * x / spacing)
    return fit_fourier(x, k, pitch, spacing)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time, s")
    parser.add_argument("--batch", type=int, default=6, help="operating points in a batch")
    parser.add_argument("--profile", action="store_true", help="cProfile a 2 s run")
    args = parser.parse_args(argv)
    case = default_case()
    series = synthetic_series()
    dt = case.operation.time_step

    t0 = time.perf_counter()
    res = simulate(case, series, duration=args.duration, progress=False)
    total = time.perf_counter() - t0
    loop = res.metadata["wall_time_s"]
    sim = res.metadata["simulated_time_s"]
    print(f"single run: {sim:.2f} s simulated ({args.duration:g} s + settling) at dt = {dt:g} s "
          f"({int(round(sim / dt))} steps)")
    print(f"  time loop  {loop:7.2f} s   real-time factor {loop / sim:.3f} "
          f"({1e6 * loop / (sim / dt):.1f} us/step)")
    print(f"  whole call {total:7.2f} s   (assembly, irregularity, statics, stability check)")
    print(f"  target < 10 s for 20 s simulated: {'met' if total < 10.0 else 'NOT met'}")

    grades = list(np.linspace(0.05, 0.25, max(args.batch - 1, 1)))[: args.batch]
    speeds = [30 / 3.6] * len(grades)
    if args.batch > 1:
        grades.append(0.1)
        speeds.append(20 / 3.6)
    grades, speeds = grades[: args.batch], speeds[: args.batch]
    t0 = time.perf_counter()
    out = simulate_batch(case, series, grades, speeds, duration=args.duration, progress=False)
    total_b = time.perf_counter() - t0
    loop_b = out[0].metadata["wall_time_s"]
    n = len(out)
    print(f"batch of {n}: time loop {loop_b:.2f} s ({loop_b / n:.2f} s per case, "
          f"real-time factor per case {loop_b / n / sim:.3f}); whole call {total_b:.2f} s")

    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        simulate(case, series, duration=2.0, progress=False)
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(12)
        print(buf.getvalue())


if __name__ == "__main__":
    main()
