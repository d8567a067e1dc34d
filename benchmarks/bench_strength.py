"""What the strength and life evaluation of a history costs against the simulation that made it.

Run ``python benchmarks/bench_strength.py`` (options: ``--duration S`` simulated seconds,
default 20; ``--repeats N``, default 7). The default case (flexible track, two pinions, the
analytical stiffness's Fourier series) is simulated once for ``--duration`` seconds, timed;
then :func:`rackdyn.rom.strength.life.evaluate_point` (tooth engagements, root and flank
stresses of pinion and rack, rainflow and Miner damage of both, the rack fasteners' bolts,
K_v,sim and ISO's K_v) runs ``--repeats`` times on that history with the case's factors and
S-N curves prepared once (as a sweep would), least wall and CPU time. The target: the
evaluation adds less than 10 % to the simulation's time per simulated second.
"""

import os
import sys

if __name__ == "__main__":  # a script run: pin one BLAS thread before NumPy is imported
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from results import pin_threads

    pin_threads()

import argparse  # noqa: E402
import time  # noqa: E402


def measure(duration: float = 20.0, repeats: int = 7) -> dict:
    """Figures (s) of one simulation and of the evaluation of its history."""
    from default_series import default_series
    from rackdyn.rom.dynamics.simulate import simulate
    from rackdyn.rom.strength.life import evaluate_point, strength_curves

    case, curve, series = default_series()
    w0, c0 = time.perf_counter(), time.process_time()
    result = simulate(case, series, duration=duration, progress=False)
    sim_wall, sim_cpu = time.perf_counter() - w0, time.process_time() - c0
    w0, c0 = time.perf_counter(), time.process_time()
    curves = strength_curves(case, curve)
    prep_wall, prep_cpu = time.perf_counter() - w0, time.process_time() - c0
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        evaluate_point(case, result, curves=curves)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return {"duration_s": duration, "simulate_wall_s": sim_wall, "simulate_cpu_s": sim_cpu,
            "prepare_wall_s": prep_wall, "prepare_cpu_s": prep_cpu,
            "evaluate_wall_s": min(walls), "evaluate_cpu_s": min(cpus)}


def main(argv=None) -> int:
    from results import record

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--repeats", type=int, default=7)
    args = p.parse_args(argv)
    m = measure(args.duration, args.repeats)
    d = m["duration_s"]
    share = m["evaluate_cpu_s"] / m["simulate_cpu_s"]
    figures = {
        "simulate_per_simulated_second_s": (m["simulate_wall_s"] / d, "s/s", None),
        "simulate_cpu_per_simulated_second_s": (m["simulate_cpu_s"] / d, "s/s", None),
        "strength_prepare_wall_s": (m["prepare_wall_s"], "s", None),
        "strength_evaluate_per_simulated_second_s": (m["evaluate_wall_s"] / d, "s/s", None),
        "strength_evaluate_cpu_per_simulated_second_s": (m["evaluate_cpu_s"] / d, "s/s", None),
        "strength_share_of_simulation_cpu": (share, "-", "< 0.10"),
    }
    for key, (value, unit, target) in figures.items():
        print(f"{key:48s} {value:10.4g} {unit}{'  target ' + target if target else ''}")
    record("bench_strength", figures, notes=f"default flexible case, {d:g} s simulated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
