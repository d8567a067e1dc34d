"""Benchmark: the cold FE curve of a two-lamella Abt rack and of a ladder rack against the bar.

Run ``python benchmarks/bench_lamellae.py [--size MM] [--repeat N] [--cases A,B,...]``. Each
run computes, with a fresh FE cache each time and alternating the cases (the machine is
shared), the FE curve of one support bay of

* ``abt-1``: the Abt preset with one lamella of the full width (50 mm, one bar);
* ``abt-2``: the Abt preset, two 25 mm lamellae at p/2 (two lamella plates, two discs);
* ``default``: the study's single bar (for scale);
* ``riggenbach``: the Riggenbach preset, the ladder rack (rungs between two cheeks).

It prints the least wall and CPU time of each, the ratio abt-2 / abt-1 (target: below 2) and
riggenbach / default (no target: the ladder is a larger model), and writes a result file
(:mod:`results`).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

TARGET_RATIO = 2.0


def cases():
    from rackdyn.meshes.case import default_case, parse_case

    return {
        "default": default_case(),
        "abt-1": parse_case({"rack": {"system": "abt", "lamellae": 1,
                                      "lamella_thickness_mm": [50.0]}}),
        "abt-2": parse_case({"rack": {"system": "abt"}}),
        "riggenbach": parse_case({"rack": {"system": "riggenbach"}}),
    }


def timed(case, size_mm: float | None) -> tuple[float, float, float]:
    """(wall s, CPU s, mean k N/m) of one cold FE curve."""
    from rackdyn.fem.methods import stiffness_curve

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["RACKDYN_CACHE_DIR"] = tmp
        t0, c0 = time.perf_counter(), time.process_time()
        curve = stiffness_curve(case, "fe", size=None if size_mm is None else size_mm * 1e-3,
                                progress=False)
        return time.perf_counter() - t0, time.process_time() - c0, curve.mean


def main(argv=None) -> int:
    from results import Recorder, pin_threads

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=None, help="FE mesh size (mm)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cases", default="default,abt-1,abt-2,riggenbach",
                    help="comma-separated cases to run (default: all)")
    args = ap.parse_args(argv)
    pin_threads()
    chosen = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = sorted(set(chosen) - set(cases()))
    if unknown:
        ap.error(f"--cases {args.cases!r}: unknown {', '.join(unknown)}; allowed: "
                 f"{', '.join(cases())}")
    runs: dict[str, list] = {}
    for _ in range(args.repeat):
        for name, case in cases().items():
            if name in chosen:
                runs.setdefault(name, []).append(timed(case, args.size))
    best = {k: (min(r[0] for r in v), min(r[1] for r in v), v[0][2]) for k, v in runs.items()}
    for k, (w, c, km) in best.items():
        print(f"{k:8s} wall {w:7.2f} s  CPU {c:7.2f} s  mean k {km / 1e6:8.2f} N/um")
    rec = Recorder("bench_lamellae", notes=f"size {args.size or 'case default'} mm; cases "
                   f"{', '.join(chosen)}; {args.repeat} alternate runs, least times")
    for k, (w, c, km) in best.items():
        rec.add(f"{k}_wall_s", w, "s")
        rec.add(f"{k}_cpu_s", c, "s")
        rec.add(f"{k}_mean_stiffness_N_per_um", km / 1e6, "N/um")
    if {"abt-1", "abt-2"} <= set(best):
        ratio = best["abt-2"][0] / best["abt-1"][0]
        print(f"abt-2 / abt-1: {ratio:.2f} wall, {best['abt-2'][1] / best['abt-1'][1]:.2f} CPU "
              f"(target < {TARGET_RATIO:g})")
        rec.add("abt2_over_abt1_wall", ratio, "-", target=f"< {TARGET_RATIO:g}")
    if {"default", "riggenbach"} <= set(best):
        for what, i in (("wall", 0), ("cpu", 1)):
            r = best["riggenbach"][i] / best["default"][i]
            print(f"riggenbach / default: {r:.2f} {what}")
            rec.add(f"riggenbach_over_default_{what}", r, "-")
    print(rec.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
