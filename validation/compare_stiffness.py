"""Comparison of the three stiffness methods on one support bay of the default case.

Run ``python -m rackdyn.validation.compare_stiffness [--no-fe] [--out DIR]``. Prints, for the
analytical curve (and, for scale, the analytical curve without the rack body's bending and
stretching: engagement and teeth only), the FE and the ISO curves: mean, minimum, maximum,
the spectral amplitudes at 1/p (pitch) and 1/L (support spacing) and whether each is a
spectral peak, and the ratios to the analytical method; ``--out DIR`` also writes the table
as ``DIR/compare_stiffness.csv`` (:func:`comparison_frame`, :mod:`rackdyn.validation.
run_tables`).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
from rackdyn.fem.curve import StiffnessCurve
from rackdyn.rom.analysis.bay_curve import bay_summary, curve_spectrum


def is_peak(curve: StiffnessCurve, freq: float) -> bool:
    """Whether the curve's spectral line nearest ``freq`` (1/m) is a local maximum of the
    amplitude spectrum standing 5x above the median line and above 0.1 % of the largest
    line (below that: rounding and sampling, not a line;
    rackdyn.rom.analysis.bay_curve.curve_spectrum)."""
    f, amp = curve_spectrum(curve)
    i = int(np.argmin(np.abs(f - freq)))
    return bool(amp[i] >= amp[max(i - 1, 1)] and amp[i] >= amp[min(i + 1, len(amp) - 1)]
                and amp[i] > 5 * np.median(amp[1:]) and amp[i] > 1e-3 * amp[1:].max())


def comparison_table(curves: dict[str, StiffnessCurve], pitch: float, spacing: float):
    """Rows of (method, mean, min, max, A(1/p), peak, A(1/L), peak) in N/m
    (rackdyn.rom.analysis.bay_curve.bay_summary)."""
    rows = []
    for name, c in curves.items():
        s = bay_summary(c, spacing)
        rows.append((name, s.mean, s.min, s.max, s.amplitude_1_per_p, is_peak(c, 1 / pitch),
                     s.amplitude_1_per_L, is_peak(c, 1 / spacing)))
    return rows


def comparison_frame(rows) -> pd.DataFrame:
    """:func:`comparison_table`'s rows as a table, stiffness in N/um, with the mean's ratio to
    the first method's."""
    df = pd.DataFrame(rows, columns=["method", "mean_N_per_um", "min_N_per_um", "max_N_per_um",
                                     "amplitude_1_per_p_N_per_um", "peak_at_1_per_p",
                                     "amplitude_1_per_L_N_per_um", "peak_at_1_per_L"])
    for col in df.columns:
        if col.endswith("_N_per_um"):
            df[col] = df[col] / 1e6
    df.insert(2, "mean_over_" + str(df.method.iloc[0]), df.mean_N_per_um / df.mean_N_per_um.iloc[0])
    for col in ("peak_at_1_per_p", "peak_at_1_per_L"):
        df[col] = df[col].map({True: "yes", False: "no"})
    return df


def main(argv=None):
    from rackdyn.fem.analytical import analytical_curve
    from rackdyn.fem.iso6336 import iso_curve
    from rackdyn.meshes.case import default_case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-fe", action="store_true", help="skip the FE method")
    ap.add_argument("--out", metavar="DIR", help="also write compare_stiffness.csv into DIR")
    args = ap.parse_args(argv)
    case = default_case()
    n = int(round(case.stiffness.fe_positions_per_pitch * case.supports.spacing / 0.1))
    curves = {"analytical": analytical_curve(case, n_positions=n),
              "analytical_without_rack_body": analytical_curve(case, n_positions=n,
                                                               include_rack_body=False)}
    if not args.no_fe:
        from rackdyn.fem.fe_stiffness import fe_curve

        curves["fe"] = fe_curve(case)
    curves["iso"] = iso_curve(case, n_positions=n)
    rows = comparison_table(curves, curves["analytical"].pitch, case.supports.spacing)
    ref = rows[0][1]
    print("mesh stiffness over one support bay (N/um = 1e6 N/m)")
    print(f"{'method':<29}{'mean':>8}{'/ana':>7}{'min':>8}{'max':>8}{'A(1/p)':>9}{'peak':>6}"
          f"{'A(1/L)':>9}{'peak':>6}")
    for name, mean, lo, hi, a_p, p_p, a_l, p_l in rows:
        print(f"{name:<29}{mean / 1e6:8.1f}{mean / ref:7.3f}{lo / 1e6:8.1f}{hi / 1e6:8.1f}"
              f"{a_p / 1e6:9.1f}{'yes' if p_p else 'no':>6}{a_l / 1e6:9.1f}"
              f"{'yes' if p_l else 'no':>6}")
    if args.out:
        from rackdyn.validation.run_tables import write_tables

        for path in write_tables(args.out, {"compare_stiffness": comparison_frame(rows)}):
            print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
