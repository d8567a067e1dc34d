"""A simulated stop: stopping distance and time, peaks and dynamic factors from histories.

The vehicle's along-track motion is the reference's plus the car body's deviation
(rackdyn.rom.vehicle.motion; the histories' variables ``reference_position``,
``position_deviation``, ``reference_speed``, ``speed_deviation``, in m and m/s). A stop
(rackdyn.rom.vehicle.braking) starts at the event time t_e; the vehicle stands still at the
first sample after t_e where its speed v = v_ref + dv has fallen to :data:`STANDSTILL_SPEED`
in magnitude or changed sign, the time in between interpolated linearly. Stopping distance:
|s(t_stop) - s(t_e)|; stopping time: t_stop - t_e. Against the closed forms of
rackdyn.rom.vehicle.braking (v0^2 / 2a plus the build-up term).

The dynamic factor of a peak is the peak over the quasi-static value (e.g. the largest mesh
force of a stop over the hand statics' mesh force at full deceleration,
rackdyn.rom.vehicle.braking.mode_statics).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["STANDSTILL_SPEED", "SimulatedStop", "braking_indices", "simulated_stop"]

STANDSTILL_SPEED = 1e-3
"""|v| [m/s] taken as standstill."""


@dataclass(frozen=True)
class SimulatedStop:
    """Stopping distance [m] and time [s] of a simulated stop; ``speed0`` the speed at the
    event [m/s] (signed); ``hold_drift`` the largest |s - s(t_stop)| over the rest of the
    record [m] (how well the brake holds)."""

    distance: float
    time: float
    speed0: float
    hold_drift: float


def _values(histories, variable: str, **coords) -> np.ndarray:
    """One channel of the labelled histories over time, as float64 (rackdyn.rom.dynamics.
    channels)."""
    return np.asarray(histories[variable].sel(**coords).values, float)


def simulated_stop(histories, event_time: float) -> SimulatedStop:
    """The stop in ``histories`` (an xarray.Dataset with coordinate ``time`` [s] and the
    motion variables, module docstring) whose brakes apply at ``event_time`` [s]. Raises
    ValueError if the vehicle never stands still."""
    t = np.asarray(histories["time"].values, float)
    v = _values(histories, "reference_speed") + _values(histories, "speed_deviation")
    s = _values(histories, "reference_position") + _values(histories, "position_deviation")
    i0 = int(np.searchsorted(t, event_time))
    if i0 >= t.size:
        raise ValueError(f"event_time={event_time!r} s is not allowed; allowed: within the "
                         f"record (0 to {t[-1]:.4g} s)")
    d = 1.0 if v[i0] >= 0.0 else -1.0
    dv = d * v[i0:]
    hit = np.flatnonzero(dv <= STANDSTILL_SPEED)
    if not hit.size:
        raise ValueError(f"the vehicle does not stand still in the record (speed "
                         f"{v[-1]:.4g} m/s at {t[-1]:.4g} s)")
    k = i0 + int(hit[0])
    if k > i0:  # linear interpolation to |v| = STANDSTILL_SPEED between the two samples
        a, b = d * v[k - 1] - STANDSTILL_SPEED, d * v[k] - STANDSTILL_SPEED
        f = a / (a - b) if a != b else 1.0
    else:
        f = 1.0
    t_stop = t[k - 1] + f * (t[k] - t[k - 1]) if k > 0 else t[k]
    s_stop = s[k - 1] + f * (s[k] - s[k - 1]) if k > 0 else s[k]
    s_e = np.interp(event_time, t, s)
    drift = float(np.max(np.abs(s[k:] - s_stop))) if k < s.size else 0.0
    return SimulatedStop(abs(float(s_stop - s_e)), float(t_stop - event_time), float(v[i0]),
                         drift)


def braking_indices(case, histories, quasi_static_mesh_force: float) -> dict:
    """Figures of a descent or stop run (SI): the peak mesh force over both flanks
    (``peak_mesh_force_N``) and its dynamic factor over the quasi-static normal force
    (``dynamic_factor``; rackdyn.rom.vehicle.braking.mode_statics at full deceleration), the
    smallest climb-out margin and its ratio to the holding force and the smallest remaining
    engagement depth (rackdyn.rom.analysis.climb_out), the flank impacts (strikes on the
    reverse flank plus re-contacts, rackdyn.rom.analysis.flank_contact), and on the flexible
    track the largest sleeper displacement and rack fastener force at the pinions.

    Sleeper displacement: the largest |u| of the track window's sleepers along the track and
    the largest irreversible part |u_p| (the longitudinal ballast law, rackdyn.rom.track.
    ballast; zero with the linear spring) over the run; rack: the largest longitudinal
    displacement under a pinion and fastener force at the support nearest to it.
    """
    from rackdyn.rom.analysis.climb_out import climb_out_margin, mounting_of_pinions
    from rackdyn.rom.analysis.flank_contact import flank_contacts

    mounts = mounting_of_pinions(case)
    n_p = sum(len(p) for _, p in mounts)
    pins = range(1, n_p + 1)
    fw = np.array([_values(histories, "mesh_force", pinion=j) for j in pins])
    fr = np.array([_values(histories, "reverse_flank_force", pinion=j) for j in pins])
    lift = np.array([_values(histories, "pinion_lift", pinion=j) for j in pins])
    support = []
    for name, _ in mounts:
        if name.startswith("bogie"):
            support.append(_values(histories, "primary_vertical_force", bogie=int(name[-1])))
        else:
            j = int(name.split("_")[1])
            support.append(_values(histories, "wheel_vertical_force", wheelset=j).sum(axis=1))
    margin = climb_out_margin(case, fw, np.array(support), lift, reverse_force=fr)
    peak = float(np.max(np.maximum(fw, fr)))
    impacts = sum(flank_contacts(fw[i], fr[i]).impacts for i in range(n_p))
    out = {
        "peak_mesh_force_N": peak,
        "dynamic_factor": peak / quasi_static_mesh_force if quasi_static_mesh_force else
        float("nan"),
        "min_climb_out_margin_N": margin.min_margin,
        "min_climb_out_margin_ratio": margin.min_margin_ratio,
        "min_engagement_depth_m": margin.min_engagement_depth,
        "flank_impacts": int(impacts),
        "max_sleeper_displacement_m": float("nan"),
        "max_sleeper_plastic_displacement_m": float("nan"),
        "max_rack_displacement_m": float("nan"),
        "max_rack_fastener_force_N": float("nan"),
    }
    if "rack_longitudinal_displacement" in histories:
        def largest(variable):
            return float(np.max(np.abs(np.asarray(histories[variable].values, float))))

        out["max_sleeper_displacement_m"] = largest("sleeper_longitudinal_displacement_max")
        out["max_sleeper_plastic_displacement_m"] = largest("sleeper_plastic_displacement_max")
        out["max_rack_displacement_m"] = largest("rack_longitudinal_displacement")
        out["max_rack_fastener_force_N"] = largest("rack_fastener_longitudinal_force")
    return out
