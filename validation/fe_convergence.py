"""Mesh convergence of the FE mesh stiffness: mean and peak-to-peak over one support bay.

Run ``python -m rackdyn.validation.fe_convergence [--sizes 12 6 4.5]``. Prints, for each mesh size,
the mean mesh stiffness and its peak-to-peak change over the bay, and the change from the
previous (coarser) size. Target (issue 3): at the default size (6 mm) both change by under
2 % on one further refinement. Results are cached (a second run reads them back).
"""

from __future__ import annotations

import argparse
import time


def main(argv=None) -> list[tuple[float, float, float]]:
    from rackdyn.fem.fe_stiffness import fe_curve
    from rackdyn.meshes.case import default_case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[12.0, 6.0, 4.5],
                    help="mesh sizes in mm, coarse to fine")
    args = ap.parse_args(argv)
    case = default_case()
    rows = []
    print(f"{'size mm':>8}{'dofs rack':>11}{'mean N/um':>11}{'change %':>10}"
          f"{'p-p N/um':>10}{'change %':>10}{'time s':>8}")
    for size in args.sizes:
        t0 = time.perf_counter()
        curve = fe_curve(case, size=size * 1e-3, progress=False)
        dt = time.perf_counter() - t0
        mean, ptp = curve.mean, curve.peak_to_peak
        dofs = curve.metadata.get("timings", {}).get("dofs_rack", "cached")
        if rows:
            dm = 100 * (mean / rows[-1][1] - 1)
            dp = 100 * (ptp / rows[-1][2] - 1)
            ch = f"{dm:10.2f}", f"{dp:10.2f}"
        else:
            ch = f"{'':>10}", f"{'':>10}"
        print(f"{size:8.2f}{dofs!s:>11}{mean / 1e6:11.1f}{ch[0]}{ptp / 1e6:10.1f}{ch[1]}"
              f"{dt:8.1f}")
        rows.append((size, mean, ptp))
    return rows


if __name__ == "__main__":
    main()
