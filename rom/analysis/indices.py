"""Ride and safety indices of one simulation, as tidy rows (quantity, value, unit).

Every value comes from the modules of :mod:`rackdyn.rom.analysis` applied to the simulated
histories of
:func:`rackdyn.rom.dynamics.simulate.simulate`:

* mesh force: mean and RMS about the mean per pinion and averaged over the pinions (N);
* pinion angular acceleration: RMS about the mean, the largest over the pinions (rad/s^2);
* wheel-rail forces: largest and smallest vertical force, largest |lateral| force over all
  wheels (N), the vertical force's RMS about each wheel's mean averaged over the wheels,
  the largest of them and the average of the leading wheelset's two (the wheelset an
  axle-mounted pinion rides on: rackdyn.validation.drive_report), largest wheelset lateral
  force (sum of both wheels, N), and the lateral force RMS about the mean per wheelset,
  leading and trailing (the study reports trailing ones);
* derailment quotient Q/P per wheel from the *total* contact forces of that wheel: Q the
  lateral force on the rail (creep, tread normal force on the cone, flange), P the vertical
  force (tread plus the flange's vertical component at the flange angle), Q taken positive
  towards the wheel's own flange (s Q, s = +1 left, -1 right: the flange-climbing sense);
  largest over all wheels, over the leading and the trailing wheelsets, instantaneous and as
  the 2 m running mean (EN 14363), with Nadal's limit for the case's flange angle and mu;
* wheel load reduction rate (P̄ - P) / P̄ with P̄ that wheel's mean in the run: largest;
* lateral behaviour: wheel-rail relative lateral displacement per wheelset (RMS about zero
  and largest |y|), share of time with flange contact;
* car body accelerations: RMS about the mean, vertical and lateral, front / centre / rear
  floor points (m/s^2);
* Sperling ride index Wz, filter method (B-weighted RMS; the spectral method depends on the
  record length for random signals, see rackdyn.rom.analysis.ride_comfort), vertical and lateral at
  the three
  floor points, and the largest;
* axle load transfer between the leading and the trailing wheelset of each bogie from the
  mean wheelset loads of the run: difference in N and in % of the static wheelset load, and
  the hand statics (:func:`rackdyn.rom.vehicle.drive.drive_statics`) with its split by cause
  (``axle_load_transfer_<part>``, :data:`rackdyn.rom.vehicle.drive.TRANSFER_PARTS`) and the
  separating force per pinion beside it;
* rack fastener forces (flexible track only, ``track.model = "flexible"``: the variables
  ``rack_fastener_{longitudinal,vertical}_force`` (time, pinion) of
  :class:`rackdyn.rom.dynamics.flexible_coupling.CompiledFlexibleKernel`, the force of the
  rack on the fastener of the support nearest to pinion j, forward / up positive, about the track's
  self-weight state): per direction the largest magnitude over the pinions and the run
  (``_max``, the design load of a fastener), the mean over the pinions and the run (``_mean``,
  signed) and the RMS about each pinion's mean averaged over the pinions (``_rms``), in N.

The histories are the labelled :class:`xarray.Dataset` of a run
(:attr:`rackdyn.rom.dynamics.simulate.SimulationResult.histories`); every variable is
selected by its name and dimensions (rackdyn.rom.dynamics.channels.VARIABLES).
"""

from __future__ import annotations

import numpy as np
from rackdyn.rom.analysis import ride_comfort, running_safety, statistics
from rackdyn.rom.vehicle.bodies import build_vehicle
from rackdyn.rom.vehicle.drive import TRANSFER_PARTS, drive_statics
from rackdyn.rom.vehicle.traction import normal_weight

__all__ = ["INDEX_VARIABLES", "STATIC_WHEELSET_LOAD_NOTE", "pinion_rms", "simulation_indices",
           "wheel_vertical_rms"]

STATIC_WHEELSET_LOAD_NOTE = "static wheelset load P0 = m g cos(theta) / (number of wheelsets)"

#: The variables :func:`simulation_indices` reads (rackdyn.rom.dynamics.channels.VARIABLES);
#: a sweep records only these for the points whose histories are not kept
#: (``simulate_batch(..., channels=INDEX_VARIABLES)``).
INDEX_VARIABLES = (
    "mesh_force", "pinion_angular_acceleration", "wheel_vertical_force", "wheel_lateral_force",
    "wheel_rail_lateral_displacement", "flange_force", "car_body_acceleration",
    "rack_fastener_longitudinal_force", "rack_fastener_vertical_force")


def pinion_rms(hist) -> dict[str, float]:
    """The pinions' RMS about the mean over the run: ``mesh_force_rms`` [N], the mean over the
    pinions, and ``pinion_angular_acceleration_rms`` [rad/s^2], the largest pinion's (from the
    histories' ``mesh_force`` and ``pinion_angular_acceleration``)."""
    fm = _time_last(hist, "mesh_force")  # (pinion, time)
    acc = _time_last(hist, "pinion_angular_acceleration")
    return {"mesh_force_rms": float(np.mean(statistics.rms_about_mean(fm))),
            "pinion_angular_acceleration_rms": float(np.max(statistics.rms_about_mean(acc)))}


def wheel_vertical_rms(hist) -> dict[str, float]:
    """The wheels' vertical force RMS about each wheel's own mean over the run [N]:
    ``wheel_vertical_force_rms`` the mean over the wheels, ``..._rms_max`` the largest,
    ``..._rms_wheelset_1`` the mean of the leading wheelset's two (from the histories'
    ``wheel_vertical_force``, wheelset by side, the front wheelset first)."""
    n_ws = hist.sizes["wheelset"]
    p_rms = statistics.rms_about_mean(
        _time_last(hist, "wheel_vertical_force").reshape(2 * n_ws, -1))  # (wheel,)
    return {"wheel_vertical_force_rms": float(p_rms.mean()),
            "wheel_vertical_force_rms_max": float(p_rms.max()),
            "wheel_vertical_force_rms_wheelset_1": float(p_rms[:2].mean())}


def _time_last(hist, variable: str) -> np.ndarray:
    """A variable's values with time moved last ((*dims, time): each channel a row, a view
    of the record where it allows)."""
    return np.moveaxis(np.asarray(hist[variable].values), 0, -1)


def _check(hist) -> None:
    missing = [v for v in ("wheel_vertical_force", "wheel_lateral_force") if v not in hist]
    if not hasattr(hist, "data_vars") or missing:
        raise ValueError(
            f"histories={type(hist).__name__} is not allowed (missing variables: {missing}); "
            "allowed: the labelled histories of a run (SimulationResult.histories, an "
            "xarray.Dataset with the wheel forces)")


def simulation_indices(hist, case, grade: float, speed: float) -> list[tuple]:
    """Indices of one simulation: list of (quantity, value, unit).

    ``hist``: the labelled histories (xarray.Dataset) of a run; ``grade`` tan(theta) [-],
    ``speed`` [m/s].
    """
    _check(hist)
    t = np.asarray(hist["time"].values, float)
    dt = float(np.median(np.diff(t)))
    rows: list[tuple] = []
    vehicle = build_vehicle(case)
    p0_wheelset = normal_weight(vehicle.total_mass, grade) / len(vehicle.wheelset_x)

    if "mesh_force" in hist:  # no pinion with adhesion-only traction (rackdyn.rom.vehicle.drive)
        fm = _time_last(hist, "mesh_force")  # (pinion, time)
        for i, f in zip(hist["pinion"].values, fm, strict=True):
            rows += [(f"mesh_force_{i}_mean", float(f.mean()), "N"),
                     (f"mesh_force_{i}_rms", float(statistics.rms_about_mean(f)), "N")]
        rms = pinion_rms(hist)
        rows += [("mesh_force_mean", float(fm.mean()), "N"),
                 ("mesh_force_rms", rms["mesh_force_rms"], "N"),
                 ("pinion_angular_acceleration_rms", rms["pinion_angular_acceleration_rms"],
                  "rad/s^2")]

    # (wheelset, side, time) -> (wheel, time), wheels 1 left, 1 right, 2 left, ...
    n_ws = hist.sizes["wheelset"]
    P = _time_last(hist, "wheel_vertical_force").reshape(2 * n_ws, -1)
    Q = _time_last(hist, "wheel_lateral_force").reshape(2 * n_ws, -1)
    rows += [("wheel_vertical_force_max", float(P.max()), "N"),
             ("wheel_vertical_force_min", float(P.min()), "N"),
             *((q, v, "N") for q, v in wheel_vertical_rms(hist).items()),
             ("wheel_lateral_force_max", float(np.abs(Q).max()), "N")]
    qs = Q.reshape(n_ws, 2, -1)
    rows.append(("wheelset_lateral_force_max",
                 float(np.max(running_safety.max_wheelset_lateral_force(qs[:, 0], qs[:, 1]))), "N"))
    h_rms = statistics.rms_about_mean(running_safety.wheelset_lateral_force(qs[:, 0], qs[:, 1]))
    for j in range(n_ws):
        rows.append((f"wheelset_lateral_force_{j + 1}_rms", float(h_rms[j]), "N"))
    rows += [("wheelset_lateral_force_leading_rms", float(np.mean(h_rms[0::2])), "N"),
             ("wheelset_lateral_force_trailing_rms", float(np.mean(h_rms[1::2])), "N")]

    # Q/P towards the wheel's own flange, from the total contact forces of that wheel
    side = np.tile([{"left": 1.0, "right": -1.0}[s] for s in hist["side"].values],
                   n_ws)[:, None]
    window = statistics.samples_for_distance(2.0, speed, dt) if speed * t[-1] > 2.0 else None
    qp = running_safety.derailment_coefficient(side * Q, P, min_vertical_force=1.0, absolute=False)
    qp_max = np.where(np.all(np.isnan(qp), axis=1), np.nan,
                      np.nanmax(np.where(np.isnan(qp), -np.inf, qp), axis=1))
    rows.append(("derailment_coefficient_max", float(np.nanmax(qp_max)), "-"))
    per_ws = qp_max.reshape(n_ws, 2).max(axis=1)
    rows += [("derailment_coefficient_leading_max", float(np.nanmax(per_ws[0::2])), "-"),
             ("derailment_coefficient_trailing_max", float(np.nanmax(per_ws[1::2])), "-")]
    if window is not None and window < P.shape[1]:
        qp2 = statistics.running_mean(qp, window, axis=-1)
        rows.append(("derailment_coefficient_2m_max", float(np.nanmax(qp2)), "-"))
    rows.append(("nadal_limit", running_safety.nadal_limit(case.track.flange_angle,
                                                    case.track.friction_coefficient), "-"))
    reduction = running_safety.wheel_load_reduction_rate(P)
    rows.append(("wheel_load_reduction_rate_max", float(np.max(reduction)), "-"))

    if "wheel_rail_lateral_displacement" in hist:
        y = _time_last(hist, "wheel_rail_lateral_displacement").mean(axis=1)  # (wheelset, t)
        touch = np.any(_time_last(hist, "flange_force") != 0.0, axis=1)
        for j in range(n_ws):
            rows += [(f"wheelset_{j + 1}_lateral_displacement_rms",
                      float(np.sqrt(np.mean(y[j] ** 2))), "m"),
                     (f"wheelset_{j + 1}_lateral_displacement_max", float(np.abs(y[j]).max()),
                      "m"),
                     (f"wheelset_{j + 1}_flange_contact_share", float(touch[j].mean()), "-")]
        rows.append(("flange_contact_share_max", float(touch.mean(axis=1).max()), "-"))

    sperling = []
    body = hist["car_body_acceleration"] if "car_body_acceleration" in hist else None
    for direction in ("vertical", "lateral"):
        for pos in ("front", "centre", "rear"):
            if body is None:
                continue
            a = np.asarray(body.sel(direction=direction, position=pos).values)
            rows.append((f"car_body_acceleration_{direction}_{pos}_rms",
                         float(statistics.rms_about_mean(a)), "m/s^2"))
            w = float(ride_comfort.sperling_index(a, dt, direction, method="filter"))
            sperling.append((direction, w))
            rows.append((f"sperling_{direction}_{pos}", w, "-"))
    for direction in ("vertical", "lateral"):
        vals = [w for d, w in sperling if d == direction]
        if vals:
            rows.append((f"sperling_{direction}_max", max(vals), "-"))
    if body is not None:
        a = np.asarray(body.sel(direction="longitudinal", position="centre").values)
        rows.append(("car_body_acceleration_longitudinal_centre_rms",
                     float(statistics.rms_about_mean(a)), "m/s^2"))

    rows += _rack_fastener_rows(hist)

    loads = P.reshape(n_ws, 2, -1).sum(axis=1)  # wheelset loads, front to rear
    # the hand statics of the case's drive configuration (rackdyn.rom.vehicle.drive), and
    # its split by cause (the same for both bogies: the bogie 1 values)
    hand = drive_statics(case, grade)
    for bogie in range(n_ws // 2):
        lead, trail = loads[2 * bogie], loads[2 * bogie + 1]
        tr = running_safety.axle_load_transfer(lead.mean(), trail.mean(), p0_wheelset)
        rows += [(f"axle_load_transfer_bogie_{bogie + 1}", float(tr.difference), "N"),
                 (f"axle_load_transfer_bogie_{bogie + 1}_percent",
                  float(tr.percent_of_static), "%"),
                 (f"axle_load_transfer_bogie_{bogie + 1}_hand", hand.transfer[bogie], "N")]
    for part in TRANSFER_PARTS:
        rows.append((f"axle_load_transfer_{part}", hand.transfer_parts[part][0], "N"))
    rows.append(("mesh_separating_force_per_pinion", hand.separating_force, "N"))
    return rows


def _rack_fastener_rows(hist) -> list[tuple]:
    """Rack fastener force indices (module docstring); none on the lumped track."""
    rows: list[tuple] = []
    for direction in ("longitudinal", "vertical"):
        var = f"rack_fastener_{direction}_force"
        if var not in hist:
            continue
        f = _time_last(hist, var)  # (pinion, time)
        rows += [(f"rack_fastener_{direction}_force_max", float(np.abs(f).max()), "N"),
                 (f"rack_fastener_{direction}_force_mean", float(f.mean()), "N"),
                 (f"rack_fastener_{direction}_force_rms",
                  float(np.mean(statistics.rms_about_mean(f))), "N")]
    return rows
