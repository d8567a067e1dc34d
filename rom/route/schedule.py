"""The reference speed along the route: what the schedule asks the vehicle to do where.

:func:`speed_profile` turns the route's schedule (each section's target speed, service
acceleration and deceleration, the stops, the speed at the start) into the fastest speed
v_ref(s) that keeps every target and stops where the schedule stops:

* forward from the start (and from each stop, at rest) the speed rises at most at the
  section's acceleration a: v^2 <= v_0^2 + 2 a (s - s_0);
* backward from each stop (at rest) and from each lower target the speed falls at most at the
  section's deceleration d: v^2 <= v_1^2 + 2 d (s_1 - s);
* nowhere above the section's target speed (the target of the section the point is in).

Between the nodes of its grid the profile has constant acceleration, v^2 linear in s: the
standard braking-curve construction of running-time calculation (forward and backward passes;
e.g. Brünger & Dahlhaus, "Running time estimation", in Hansen & Pachl (eds.), *Railway
Timetabling & Operations*, Eurailpress, 2008),
exact at the nodes for piecewise-constant a and d. The time to run a piece is
2 ds / (v_1 + v_2) (the mean speed of constant acceleration), plus each stop's dwell.

A kinematic reference, applied to one point of the vehicle (the chainage the dynamics runs
along): whether the drive can deliver it within the traction and brake limits is the dynamics'
business (:mod:`rackdyn.rom.route.checks` refuses limits that cannot even hold the grade).

The rate of a run's speed change (:func:`ramp_rate`)
----------------------------------------------------
Where a section's run changes the speed (rackdyn.app.route: from the previous section's exit
speed to its own target, a ramp of rackdyn.rom.vehicle.motion), it does so at the section's
service acceleration a (speeding up) or deceleration d (slowing), unless the traction or brake
limit of the section binds. Newton's law along the direction of travel for the vehicle with
its rotating parts (rackdyn.rom.vehicle.braking.equivalent_mass), on the section's grade i
(signed along the chainage, + climbing)::

    F_t = m_eq a_t + m g sin(arctan i) + W,     -F_B,max <= F_t <= F_T,max

(F_t the drives' force in the travel direction at the pinions' and wheels' rims, a_t the
acceleration in the travel direction, W the running resistance); so speeding up climbs at
a_t = min(a, (F_T,max - m g sin - W) / m_eq) and slowing brakes at
|a_t| = min(d, (F_B,max + m g sin + W) / m_eq): climbing, the traction limit binds the
acceleration; descending (sin < 0), the brake limit binds the deceleration. m_eq includes
the pinion drives' reflected inertia, which the motors accelerate as well (the limits are
the drives' forces at the rims).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.route import BOUNDARY_TOLERANCE_M, Route, RouteError, Section
from rackdyn.rom.vehicle.braking import equivalent_mass, vehicle_mass
from rackdyn.rom.vehicle.traction import grade_force, running_resistance

__all__ = ["SpeedProfile", "ramp_rate", "speed_profile"]


def ramp_rate(case: Case, section: Section, start_speed: float) -> float:
    """|a_t| [m/s^2] at which the section's run changes the speed from ``start_speed`` [m/s]
    to its target (module docstring): the schedule's acceleration or deceleration, less where
    the traction or brake limit binds; 0 without a change.

    ``case`` the case the section runs with (its traction sets m_eq: no pinion drives on an
    adhesion section).

    Raises
    ------
    rackdyn.meshes.route.RouteError
        A limit that leaves no acceleration (speeding up) or deceleration (slowing) at all,
        naming the section.
    """
    sched = section.schedule
    v1 = sched.speed
    if v1 == start_speed:
        return 0.0
    m = vehicle_mass(case)
    hold = grade_force(m, section.grade) + running_resistance(case, m, section.grade)
    m_eq = equivalent_mass(case)
    if v1 > start_speed:
        rate, room, key = sched.acceleration, sched.traction_limit - hold, "traction_limit_kN"
        limit = sched.traction_limit
    else:
        rate, room, key = sched.deceleration, sched.brake_limit + hold, "brake_limit_kN"
        limit = sched.brake_limit
    if not room > 0.0:
        raise RouteError(
            f"[{section.label}] {key} = {limit / 1e3:g} leaves no force to change the speed "
            f"from {3.6 * start_speed:g} to {3.6 * v1:g} km/h on {1e3 * section.grade:g} "
            f"permille; allowed: {key} above {abs(hold) / 1e3:.1f}")
    return min(rate, room / m_eq)


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """The reference speed along the chainage.

    Attributes
    ----------
    chainage : numpy.ndarray
        Nodes s [m], non-decreasing (a stop appears twice: arrival and departure).
    speed : numpy.ndarray
        v_ref at the nodes [m/s].
    time : numpy.ndarray
        Time of passing each node from the start [s] (a stop's departure node includes its dwell).
    """

    chainage: np.ndarray
    speed: np.ndarray
    time: np.ndarray

    def speed_at(self, s) -> np.ndarray:
        """v_ref(s) [m/s]: v^2 linear between nodes (constant acceleration)."""
        return np.sqrt(np.interp(s, self.chainage, self.speed**2))

    @property
    def total_time(self) -> float:
        """Time from the start to the line's end [s], dwells included."""
        return float(self.time[-1])


def speed_profile(route: Route, step: float = 1.0) -> SpeedProfile:
    """The reference speed along ``route`` (module docstring), on nodes every ``step`` m or less,
    the section boundaries and stops among them.

    Parameters
    ----------
    route : rackdyn.meshes.route.Route
    step : float
        Largest node spacing [m]. The speed is exact at the nodes whatever the step; where an
        acceleration or braking curve begins between two nodes, v^2 is taken linear over that
        piece (1.1 ms too much running time for a braking curve starting mid-piece on a 1 m
        grid, tests/test_route_schedule.py).
    """
    if not step > 0.0:
        raise ValueError(f"step must be > 0 m, got {step!r}")
    edges = [route.start] + [sec.end for sec in route.sections]
    stops = [st.position for st in route.stops]
    nodes = [route.start]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        n = max(int(np.ceil((b - a) / step)), 1)
        nodes.extend(np.linspace(a, b, n + 1)[1:])
    s = np.unique(np.concatenate([nodes, stops]))
    # per piece (between node j and j+1): the section of its midpoint
    mid = 0.5 * (s[:-1] + s[1:])
    secs = [route.section_at(m) for m in mid]
    target = np.array([sec.schedule.speed for sec in secs])
    acc = np.array([sec.schedule.acceleration for sec in secs])
    dec = np.array([sec.schedule.deceleration for sec in secs])
    ds = np.diff(s)
    # node limit: the lower target of the pieces either side
    cap = np.minimum(np.concatenate([target[:1], target]), np.concatenate([target, target[-1:]]))
    at_stop = np.array([any(abs(x - p) <= BOUNDARY_TOLERANCE_M for p in stops) for x in s])
    cap = np.where(at_stop, 0.0, cap)
    v2 = cap**2
    v2[0] = min(v2[0], route.start_speed**2)
    for j in range(len(ds)):  # forward: accelerate at most at a
        v2[j + 1] = min(v2[j + 1], v2[j] + 2.0 * acc[j] * ds[j])
    for j in range(len(ds) - 1, -1, -1):  # backward: brake at most at d
        v2[j] = min(v2[j], v2[j + 1] + 2.0 * dec[j] * ds[j])
    v = np.sqrt(v2)
    with np.errstate(divide="ignore"):
        dt = np.where(ds > 0.0, 2.0 * ds / (v[:-1] + v[1:]), 0.0)
    if not np.all(np.isfinite(dt)):
        j = int(np.argmin(np.isfinite(dt)))
        raise ValueError(f"the reference speed is 0 on both ends of {s[j]:g}..{s[j + 1]:g} m: the "
                         "vehicle never gets going (start_speed_kmh 0 and no acceleration?)")
    time = np.concatenate([[0.0], np.cumsum(dt)])
    # dwell: a departure node right after each stop's arrival node
    out_s, out_v, out_t, extra = [], [], [], 0.0
    for x, vi, ti in zip(s, v, time, strict=True):
        out_s.append(x)
        out_v.append(vi)
        out_t.append(ti + extra)
        dwell = sum(st.dwell for st in route.stops if abs(st.position - x) <= BOUNDARY_TOLERANCE_M)
        if dwell > 0.0:
            extra += dwell
            out_s.append(x)
            out_v.append(vi)
            out_t.append(ti + extra)
    return SpeedProfile(np.array(out_s), np.array(out_v), np.array(out_t))
