"""What the life evaluation adds to a sweep: a sweep batch with and without it, alternately.

Run ``python benchmarks/bench_life.py`` (options: ``--duration S`` per point, default 20;
``--repeats N`` alternations, default 3; ``--points N`` operating points in the batch,
default 2). The default case (flexible track, two pinions, the analytical stiffness's
Fourier series) is run as the sweep runs a batch
(:func:`rackdyn.rom.analysis.operating_points.run_points`, the index channels only):

* ``plain``: the batch as a sweep without life;
* ``life``: the same batch with each point evaluated and summarised in the worker, as
  ``run_sweep(..., life=True)`` does (the strength channels recorded beside the indices',
  :func:`rackdyn.rom.strength.life.evaluate_point`, :func:`rackdyn.rom.strength.summary.summarize`
  and the JSON of the summary);
* ``life_library_only``: the same with every cycle counted by the ``rainflow`` package's loop
  (the NumPy extraction of the nested cycles switched off): the cost before it;
* ``descent_life``: the traffic's descents, the same grades as steady braked descents
  (``[braking] mode = "descent"``) at the traffic's descent speed, with life: the new
  simulations a traffic with descents needs (``rackdyn life`` runs them with the climbs'
  duration, the report for at most ``rackdyn.app.life.REPORT_DESCENT_DURATION_S`` each).

The three alternate ``--repeats`` times; least wall and CPU times. The figures: the life
evaluation's CPU time over the plain batch's (the target: below 10 %), the same for the whole
added cost (life minus plain over plain, which includes the one more recorded channel and is
noisier), and the library-only share for comparison.
"""

import os
import sys

if __name__ == "__main__":  # a script run: pin one BLAS thread before NumPy is imported
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from results import pin_threads

    pin_threads()

import argparse  # noqa: E402
import time  # noqa: E402


def _batch(case, series, points, duration, strength, library_only=False, down=None):
    """(wall s, CPU s, evaluation CPU s) of one batch; ``strength`` None: no life."""
    import numpy as np
    from rackdyn.rom.analysis.operating_points import run_points
    from rackdyn.rom.strength import cycles
    from rackdyn.rom.strength.life import HISTORY_VARIABLES, evaluate_point
    from rackdyn.rom.strength.summary import summarize

    spent = [0.0]

    def evaluate(point, result):
        c0 = time.process_time()
        text = summarize(evaluate_point(case, result, curves=strength)).to_json()
        spent[0] += time.process_time() - c0
        return text

    nested = cycles.nested_cycles
    if library_only:  # every reversal to the library's loop
        cycles.nested_cycles = lambda z: (np.arange(len(z)), np.zeros(0, np.int64),
                                          np.zeros(0, np.int64))
    try:
        if down is not None:  # the same points as braked descents at the descent speed
            from rackdyn.rom.analysis.operating_points import OperatingPoint

            case = down
            points = [OperatingPoint(p.method, p.grade, down.traffic.descent_speed)
                      for p in points]
        w0, c0 = time.perf_counter(), time.process_time()
        if strength is None:
            run_points(case, series, points, duration)
        else:
            run_points(case, series, points, duration, evaluate=evaluate,
                       extra_channels=HISTORY_VARIABLES)
        return time.perf_counter() - w0, time.process_time() - c0, spent[0]
    finally:
        cycles.nested_cycles = nested


def measure(duration: float = 20.0, repeats: int = 3, n_points: int = 2) -> dict:
    """Least times (s) of the three variants (module docstring)."""
    from default_series import default_series
    from rackdyn.rom.analysis.operating_points import OperatingPoint
    from rackdyn.rom.strength.life import strength_curves

    case, curve, series = default_series()
    strength = strength_curves(case, curve)
    grades = [0.05 + 0.2 * i / max(1, n_points - 1) for i in range(n_points)]
    points = [OperatingPoint("analytical", g, case.operation.speed) for g in grades]
    down = case.replace("braking", mode="descent", event="none")
    _batch(case, series, points[:1], 0.2, strength)  # warm the evaluation's imports
    _batch(case, series, points[:1], 0.2, strength, down=down)  # and the descent's actuators
    best = {k: [float("inf")] * 3 for k in ("plain", "life", "life_library_only",
                                            "descent_life")}
    for _ in range(repeats):
        for name, st, lib, dn in (("plain", None, False, None), ("life", strength, False, None),
                                  ("life_library_only", strength, True, None),
                                  ("descent_life", strength, False, down)):
            got = _batch(case, series, points, duration, st, lib, dn)
            best[name] = [min(a, b) for a, b in zip(best[name], got, strict=True)]
    return {"duration_s": duration, "points": n_points, **{
        f"{k}_{what}": v[i] for k, v in best.items()
        for i, what in enumerate(("wall_s", "cpu_s", "evaluation_cpu_s"))}}


def main(argv=None) -> int:
    from results import record

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--points", type=int, default=2)
    args = p.parse_args(argv)
    m = measure(args.duration, args.repeats, args.points)
    plain = m["plain_cpu_s"]
    figures = {
        "sweep_batch_cpu_s": (plain, "s", None),
        "sweep_batch_wall_s": (m["plain_wall_s"], "s", None),
        "sweep_batch_with_life_cpu_s": (m["life_cpu_s"], "s", None),
        "sweep_batch_with_life_wall_s": (m["life_wall_s"], "s", None),
        "life_evaluation_cpu_s": (m["life_evaluation_cpu_s"], "s", None),
        "life_evaluation_share_of_sweep_cpu": (m["life_evaluation_cpu_s"] / plain, "-",
                                               "< 0.10"),
        "life_added_share_of_sweep_cpu": ((m["life_cpu_s"] - plain) / plain, "-", "< 0.10"),
        "life_added_share_of_sweep_wall": ((m["life_wall_s"] - m["plain_wall_s"])
                                           / m["plain_wall_s"], "-", None),
        "library_only_evaluation_cpu_s": (m["life_library_only_evaluation_cpu_s"], "s", None),
        "library_only_evaluation_share_of_sweep_cpu": (
            m["life_library_only_evaluation_cpu_s"] / plain, "-", None),
        "descent_batch_with_life_cpu_s": (m["descent_life_cpu_s"], "s", None),
        "descent_batch_with_life_wall_s": (m["descent_life_wall_s"], "s", None),
        "descent_evaluation_cpu_s": (m["descent_life_evaluation_cpu_s"], "s", None),
        "descent_evaluation_share_of_descent_batch_cpu": (
            m["descent_life_evaluation_cpu_s"]
            / (m["descent_life_cpu_s"] - m["descent_life_evaluation_cpu_s"]), "-", "< 0.10"),
        "descent_batch_over_climbing_batch_cpu": (m["descent_life_cpu_s"] / m["life_cpu_s"],
                                                  "-", None),
    }
    for key, (value, unit, target) in figures.items():
        print(f"{key:46s} {value:10.4g} {unit}{'  target ' + target if target else ''}")
    record("bench_life", figures, notes=f"default flexible case, a batch of {m['points']} "
           f"points x {m['duration_s']:g} s, least of {args.repeats} alternations")
    return 0


if __name__ == "__main__":
    sys.exit(main())
