"""Ride and safety indices of one simulation, as tidy rows (quantity, value, unit).

Every value comes from :mod:`rackdyn.rom.metrics` applied to the simulated histories of
:func:`rackdyn.rom.dynamics.simulate.simulate`:

* mesh force: mean and RMS about the mean per pinion and averaged over the pinions (N);
* pinion angular acceleration: RMS about the mean, the largest over the pinions (rad/s^2);
* wheel-rail forces: largest and smallest vertical force, largest |lateral| force over all
  wheels (N), largest wheelset lateral force (sum of both wheels, N);
* derailment coefficient Q/P: largest over all wheels and time (instantaneous, and of the
  2 m running mean that EN 14363 uses);
* wheel load reduction rate (P_static - P) / P_static: largest over the wheels;
* car body accelerations: RMS about the mean, vertical and lateral, front / centre / rear
  floor points (m/s^2);
* Sperling ride index Wz, filter method (B-weighted RMS; the spectral method depends on the
  record length for random signals, see rackdyn.rom.metrics), vertical and lateral at the three
  floor points, and the largest;
* axle load transfer between the leading and the trailing wheelset of each bogie: mean
  difference in N and in % of the static wheelset load.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
from rackdyn.rom import metrics
from rackdyn.rom.vehicle.bodies import build_vehicle
from rackdyn.rom.vehicle.traction import normal_weight

__all__ = ["simulation_indices", "STATIC_WHEELSET_LOAD_NOTE"]

STATIC_WHEELSET_LOAD_NOTE = "static wheelset load P0 = m g cos(theta) / (number of wheelsets)"


def _cols(hist: pd.DataFrame, pattern: str) -> list[str]:
    rx = re.compile(pattern)
    return [c for c in hist.columns if rx.fullmatch(c)]


def simulation_indices(hist: pd.DataFrame, case, grade: float, speed: float) -> list[tuple]:
    """Indices of one simulation: list of (quantity, value, unit)."""
    t = hist["time_s"].to_numpy()
    dt = float(np.median(np.diff(t)))
    rows: list[tuple] = []
    vehicle = build_vehicle(case)
    p0_wheelset = normal_weight(vehicle.total_mass, grade) / len(vehicle.wheelset_x)

    mesh = _cols(hist, r"mesh_force_\d+_N")
    fm = hist[mesh].to_numpy().T
    for name, f in zip(mesh, fm, strict=True):
        i = name.split("_")[2]
        rows += [(f"mesh_force_{i}_mean", float(f.mean()), "N"),
                 (f"mesh_force_{i}_rms", float(metrics.rms_about_mean(f)), "N")]
    rows += [("mesh_force_mean", float(fm.mean()), "N"),
             ("mesh_force_rms", float(np.mean(metrics.rms_about_mean(fm))), "N")]
    acc = hist[_cols(hist, r"pinion_angular_acceleration_\d+_rad_per_s2")].to_numpy().T
    rows.append(("pinion_angular_acceleration_rms", float(np.max(metrics.rms_about_mean(acc))),
                 "rad/s^2"))

    pv = _cols(hist, r"wheel_vertical_force_\d+_(left|right)_N")
    P = hist[pv].to_numpy().T
    Q = hist[[c.replace("vertical", "lateral") for c in pv]].to_numpy().T
    rows += [("wheel_vertical_force_max", float(P.max()), "N"),
             ("wheel_vertical_force_min", float(P.min()), "N"),
             ("wheel_lateral_force_max", float(np.abs(Q).max()), "N")]
    n_ws = len(pv) // 2
    qs = Q.reshape(n_ws, 2, -1)
    rows.append(("wheelset_lateral_force_max",
                 float(np.max(metrics.max_wheelset_lateral_force(qs[:, 0], qs[:, 1]))), "N"))
    window = metrics.samples_for_distance(2.0, speed, dt) if speed * t[-1] > 2.0 else None
    qp = metrics.max_derailment_coefficient(Q, P, min_vertical_force=1.0)
    rows.append(("derailment_coefficient_max", float(np.nanmax(qp)), "-"))
    if window is not None and window < P.shape[1]:
        qp2 = metrics.max_derailment_coefficient(Q, P, n_window=window, min_vertical_force=1.0)
        rows.append(("derailment_coefficient_2m_max", float(np.nanmax(qp2)), "-"))
    reduction = metrics.wheel_load_reduction_rate(P, p0_wheelset / 2.0)
    rows.append(("wheel_load_reduction_rate_max", float(np.max(reduction)), "-"))

    sperling = []
    for direction in ("vertical", "lateral"):
        for pos in ("front", "centre", "rear"):
            col = f"car_body_acceleration_{direction}_{pos}_m_per_s2"
            if col not in hist:
                continue
            a = hist[col].to_numpy()
            rows.append((f"car_body_acceleration_{direction}_{pos}_rms",
                         float(metrics.rms_about_mean(a)), "m/s^2"))
            w = float(metrics.sperling_index(a, dt, direction, method="filter"))
            sperling.append((direction, w))
            rows.append((f"sperling_{direction}_{pos}", w, "-"))
    for direction in ("vertical", "lateral"):
        vals = [w for d, w in sperling if d == direction]
        if vals:
            rows.append((f"sperling_{direction}_max", max(vals), "-"))
    col = "car_body_acceleration_longitudinal_centre_m_per_s2"
    if col in hist:
        rows.append(("car_body_acceleration_longitudinal_centre_rms",
                     float(metrics.rms_about_mean(hist[col].to_numpy())), "m/s^2"))

    loads = P.reshape(n_ws, 2, -1).sum(axis=1)  # wheelset loads, front to rear
    for bogie in range(n_ws // 2):
        lead, trail = loads[2 * bogie], loads[2 * bogie + 1]
        tr = metrics.axle_load_transfer(lead.mean(), trail.mean(), p0_wheelset)
        rows += [(f"axle_load_transfer_bogie_{bogie + 1}", float(tr.difference), "N"),
                 (f"axle_load_transfer_bogie_{bogie + 1}_percent",
                  float(tr.percent_of_static), "%")]
    return rows
