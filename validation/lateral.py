"""Lateral behaviour of the wheelsets on tangent track: table, kinematic wavelength, critical
speed, excitation.

Run ``python -m rackdyn.validation.lateral`` (options: ``--duration S``, default 40, simulated
time per speed; ``--grade PERMILLE``, default 100; ``--class N``, default the case's;
``--out DIR`` also writes the tables as ``DIR/lateral.csv``, ``lateral_summary.csv`` and
``lateral_excitation.csv``, :mod:`rackdyn.validation.run_tables`).

Prints, for 10-35 km/h on the case's FRA class (default 5):

* per speed: RMS (about zero) and largest |y| of the wheel-rail relative lateral displacement
  y_rel = y_w + R phi_w - y_rail - y_irr of every wheel, the share of time any wheel of the
  vehicle is in flange contact (|y_rel| beyond the clearance), the largest Q/P of the leading
  and the trailing wheelsets (rackdyn.rom.analysis.indices) and the dominant frequency of the
  wheelset's lateral motion with its wavelength v / f;
* Klingel's kinematic wavelength of a free wheelset, lambda_w = 2 pi sqrt(R b / lambda)
  (Klingel 1883; Wickens, *Fundamentals of Rail Vehicle Dynamics*, 2003, eq. (2.10)), and of a
  rigid bogie, lambda_b = lambda_w sqrt(1 + (a / b)^2) (a half the wheelbase, Wickens
  eq. (4.9));
* the critical (hunting) speed of the linear model
  (:func:`rackdyn.rom.analysis.critical_speed.critical_speed`; far beyond the rack line's
  speeds: the point is the margin);
* the excitation: band RMS of the alignment and gauge spectra (rackdyn.rom.track.irregularity)
  in wavelength bands, against the flange clearance.

The mesh stiffness is the analytical curve of the case fitted to its Fourier series (the
lateral motion hardly depends on it).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd
from rackdyn.rom.dynamics.simulate import simulate_batch
from rackdyn.rom.track.irregularity import fra_psd_si

__all__ = ["band_rms_m", "excitation_table", "kinematic_wavelengths", "lateral_table", "main",
           "summary_table"]

SPEEDS_KMH = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0)


def kinematic_wavelengths(case) -> tuple[float, float]:
    """(wheelset, rigid bogie) kinematic wavelengths [m] (module docstring)."""
    from rackdyn.rom.contact.wheel_rail import RAIL_HEAD_WIDTH_M

    r, lam = case.vehicle.wheel_radius, case.track.tread_conicity
    b = (case.track.gauge + RAIL_HEAD_WIDTH_M) / 2.0
    if lam <= 0.0:
        return math.inf, math.inf
    lw = 2.0 * math.pi * math.sqrt(r * b / lam)
    a = case.vehicle.bogie_wheelbase / 2.0
    return lw, lw * math.sqrt(1.0 + (a / b) ** 2)


def band_rms_m(kind: str, track_class: int, lam_lo: float, lam_hi: float) -> float:
    """RMS [m] of an FRA irregularity kind between the wavelengths lam_lo and lam_hi [m]."""
    w = np.linspace(2 * math.pi / lam_hi, 2 * math.pi / lam_lo, 20001)
    s = fra_psd_si(kind, w, track_class)
    return float(math.sqrt(np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(w))))


def _dominant_frequency(y: np.ndarray, dt: float, f_lo: float = 0.1, f_hi: float = 20.0):
    from scipy.signal import welch

    n = min(y.size, int(round(16.0 / dt)))
    f, p = welch(y - y.mean(), fs=1.0 / dt, nperseg=n)
    band = (f >= f_lo) & (f <= f_hi)
    return float(f[band][np.argmax(p[band])])


def lateral_table(case, stiffness, grade: float, speeds_kmh=SPEEDS_KMH, duration: float = 40.0,
                  track_class: int | None = None) -> pd.DataFrame:
    """One row per speed (columns with units; module docstring)."""
    from rackdyn.rom.analysis.indices import simulation_indices

    speeds = [s / 3.6 for s in speeds_kmh]
    results = simulate_batch(case, stiffness, [grade] * len(speeds), speeds, duration=duration,
                             track_class=track_class, progress=False)
    clearance = case.track.flange_clearance
    rows = []
    for v, res in zip(speeds, results, strict=True):
        h = res.histories
        dt = float(h["time"].values[1] - h["time"].values[0])
        # every wheel's relative lateral displacement and flange force: (time, wheel)
        y = h["wheel_rail_lateral_displacement"].values.reshape(h.sizes["time"], -1)
        fl = h["flange_force"].values.reshape(h.sizes["time"], -1)
        ind = {q: val for q, val, _ in simulation_indices(h, case, grade, v)}
        ws = np.asarray(h["wheelset_lateral_displacement"].sel(wheelset=1).values)
        f_dom = _dominant_frequency(ws, dt)
        rows.append({
            "speed_kmh": 3.6 * v,
            "relative_lateral_displacement_rms_mm": 1e3 * float(np.sqrt((y**2).mean(axis=0)
                                                                          .max())),
            "relative_lateral_displacement_max_mm": 1e3 * float(np.abs(y).max()),
            "flange_clearance_mm": 1e3 * clearance,
            "flange_contact_share_percent": 100.0 * float(np.mean(np.any(fl != 0.0, axis=1))),
            "q_over_p_leading_max": ind["derailment_coefficient_leading_max"],
            "q_over_p_trailing_max": ind["derailment_coefficient_trailing_max"],
            "lateral_force_rms_leading_kN": 1e-3 * ind["wheelset_lateral_force_leading_rms"],
            "lateral_force_rms_trailing_kN": 1e-3 * ind["wheelset_lateral_force_trailing_rms"],
            "dominant_frequency_Hz": f_dom,
            "dominant_wavelength_m": v / f_dom,
        })
    return pd.DataFrame(rows)


BANDS_M = ((1.5, 5.0), (5.0, 15.0), (15.0, 50.0), (50.0, 300.0))


def summary_table(case, grade: float, series) -> pd.DataFrame:
    """(quantity, value, unit): Klingel's kinematic wavelengths, the critical speed of the
    linear model and its mode, the flange clearance and Nadal's limit (module docstring)."""
    from rackdyn.rom.analysis.critical_speed import critical_speed
    from rackdyn.rom.analysis.running_safety import nadal_limit

    lw, lb = kinematic_wavelengths(case)
    v_c, f_c = critical_speed(case, grade, series.k0)
    t = case.track
    rows = [("kinematic_wavelength_free_wheelset", lw, "m"),
            ("kinematic_wavelength_rigid_bogie", lb, "m"),
            ("critical_speed", 3.6 * v_c, "km/h"),
            ("critical_mode_frequency", f_c, "Hz"),
            ("flange_clearance", 1e3 * t.flange_clearance, "mm"),
            ("nadal_limit", nadal_limit(t.flange_angle, t.friction_coefficient), "-")]
    return pd.DataFrame(rows, columns=["quantity", "value", "unit"])


def excitation_table(track_class: int) -> pd.DataFrame:
    """RMS [mm] of the alignment and gauge irregularity of an FRA class in wavelength bands
    (:data:`BANDS_M`) and over the whole 1.5-300 m band."""
    rows = []
    for kind in ("alignment", "gauge"):
        for lo, hi in ((1.5, 300.0), *BANDS_M):
            rows.append({"kind": kind, "wavelength_from_m": lo, "wavelength_to_m": hi,
                         "rms_mm": 1e3 * band_rms_m(kind, track_class, lo, hi)})
    return pd.DataFrame(rows)


def main(argv=None) -> None:
    from rackdyn.fem.analytical import analytical_curve
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.stiffness.model import fit_curve

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="simulated time, s")
    parser.add_argument("--grade", type=float, default=100.0, help="grade, permille")
    parser.add_argument("--class", dest="track_class", type=int, default=None)
    parser.add_argument("--out", metavar="DIR",
                        help="also write lateral.csv, lateral_summary.csv and "
                             "lateral_excitation.csv into DIR")
    args = parser.parse_args(argv)
    case = default_case()
    cls = args.track_class or case.operation.track_class
    grade = args.grade * 1e-3
    series = fit_curve(analytical_curve(case, span="bay"), case)
    tables = {"lateral": lateral_table(case, series, grade, duration=args.duration,
                                       track_class=cls),
              "lateral_summary": summary_table(case, grade, series),
              "lateral_excitation": excitation_table(cls)}
    pd.set_option("display.width", 200)
    print(f"lateral behaviour on FRA class {cls}, {args.grade:g} permille, "
          f"{args.duration:g} s per speed")
    for df in tables.values():
        print(df.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    if args.out:
        from rackdyn.validation.run_tables import write_tables

        for path in write_tables(args.out, tables):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
