"""Benchmark: the analytical mesh stiffness curve for 10,000 rack positions.

Run ``python benchmarks/bench_analytical.py``. Prints the wall time of the whole curve (beam
assembly and inversion, contact geometry, tooth integrals, coupled load sharing) for 10,000
positions over the rack segment, best of five runs. Target: under 1 s.
"""

from __future__ import annotations

import time

from rackdyn.fem.analytical import analytical_curve
from rackdyn.meshes.case import default_case


def main(n_positions: int = 10_000, repeat: int = 5) -> float:
    case = default_case()
    analytical_curve(case, span="segment", n_positions=100)  # warm imports
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        curve = analytical_curve(case, span="segment", n_positions=n_positions)
        times.append(time.perf_counter() - t0)
    best = min(times)
    print(f"analytical curve, {n_positions} positions over the {curve.position[-1]:.2f} m segment")
    print(f"  best of {repeat}: {best:.3f} s  (all: {', '.join(f'{t:.3f}' for t in times)} s)")
    print(f"  target < 1 s: {'met' if best < 1.0 else 'MISSED'}")
    print(f"  mean mesh stiffness {curve.mean / 1e6:.1f} N/um")
    from results import record

    record("bench_analytical", {
        "analytical_curve_10000_positions_s": (best, "s", "< 1"),
        "mean_mesh_stiffness_N_per_m": (curve.mean, "N/m")})
    return best


if __name__ == "__main__":
    main()
