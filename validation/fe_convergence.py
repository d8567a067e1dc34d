"""Mesh convergence of the FE mesh stiffness: mean and peak-to-peak over one support bay.

Run ``python -m rackdyn.validation.fe_convergence [--sizes 12 6 4.5] [--out DIR]``. Prints,
for each mesh size, the free dofs of the rack and the pinion models, the mean mesh stiffness
and its peak-to-peak over the bay, and the change of both from the previous (coarser) size;
``--out DIR`` also writes the table as ``DIR/fe_convergence.csv``
(:mod:`rackdyn.validation.run_tables`). Convergence is shown when, at the default size, both
change by under 2 % on one further refinement. Results are cached (a second run reads them
back, dofs included).
"""

from __future__ import annotations

import argparse
import json

import pandas as pd


def _timings(case, curve) -> dict:
    """The FE run's record (dofs per body, stage times): the curve's own, or, for a curve read
    from the FE cache, the record stored with the cache entry (read back from the cache by
    the same key: the curve's positions, size, element and bay)."""
    if "timings" in curve.metadata:
        return curve.metadata["timings"]
    from rackdyn.fem.fe_stiffness import fe_compliances

    meta = curve.metadata
    _, res, _ = fe_compliances(case, curve.position, meta["mesh_size_m"], meta["element"],
                               meta["bay"], progress=False)
    return json.loads(str(res["timings_json"])) if "timings_json" in res else {}


def convergence_table(case, sizes_mm) -> pd.DataFrame:
    """One row per mesh size [mm], coarse to fine (module docstring; stiffness in N/um)."""
    from rackdyn.fem.fe_stiffness import fe_curve

    rows = []
    for size in sizes_mm:
        curve = fe_curve(case, size=size * 1e-3, progress=False)
        timings = _timings(case, curve)
        rows.append({"mesh_size_mm": size,
                     "rack_dofs": timings.get("dofs_rack"),
                     "pinion_dofs": timings.get("dofs_pinion"),
                     "mean_N_per_um": curve.mean / 1e6,
                     "peak_to_peak_N_per_um": curve.peak_to_peak / 1e6})
    df = pd.DataFrame(rows)
    df.insert(4, "mean_change_percent", 100.0 * df.mean_N_per_um.pct_change())
    df["peak_to_peak_change_percent"] = 100.0 * df.peak_to_peak_N_per_um.pct_change()
    return df


def main(argv=None) -> pd.DataFrame:
    from rackdyn.meshes.case import default_case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[12.0, 6.0, 4.5],
                    help="mesh sizes in mm, coarse to fine")
    ap.add_argument("--out", metavar="DIR", help="also write fe_convergence.csv into DIR")
    args = ap.parse_args(argv)
    table = convergence_table(default_case(), args.sizes)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    if args.out:
        from rackdyn.validation.run_tables import write_tables

        for path in write_tables(args.out, {"fe_convergence": table}):
            print(f"wrote {path}")
    return table


if __name__ == "__main__":
    main()
