"""The reference motion of a run: constant speed, a stop, coasting, a speed ramp; the
regularised speed.

The dynamics' DOFs are perturbations about a reference that moves along the track
(rackdyn.rom.vehicle.bodies): s(t) its position (+x uphill), v(t) = s'(t) its signed speed,
a_x(t) = v'(t). Today's steady runs have s = v0 t; a run with an event (``[braking] event``,
rackdyn.rom.vehicle.braking) follows

* ``"service_stop"``, ``"emergency_stop"``: the stop's closed forms from ``event_time`` on
  (rackdyn.rom.vehicle.braking.stop_speed_at, stop_distance_at, stop_deceleration_at: the
  deceleration built up linearly over t_b, full until standstill), then standing still;
* ``"coast"``: a_x = -(m g sin(theta) + d W) / m_eq from ``event_time`` on (gravity and the
  running resistance on the vehicle with its rotating parts, rackdyn.rom.vehicle.braking.
  equivalent_mass); a climbing vehicle's run ends when it stands still (it would then roll
  back, which the reference does not follow);
* a **speed ramp** (:class:`SpeedRamp`, a route's change of target speed,
  rackdyn.app.route): from ``start_time`` the speed changes at a constant rate from the start
  speed v_s to the set speed v_1, then holds v_1; with tau = t - t_e, a_x the signed rate
  along +x and t_r = (v_1 - v_s) / a_x the ramp's time (:func:`ramp_distance_at`,
  :func:`ramp_speed_at`)::

      v(tau) = v_s + a_x tau,   s(tau) = v_s t_e + v_s tau + a_x tau^2 / 2    (tau < t_r)
      v = v_1,   s = v_s t_e + (v_s + v_1) t_r / 2 + v_1 (tau - t_r)          (tau >= t_r)

  with the drives' feed-forward and PI on (g_ff = g_pi = 1), so that the feed-forward
  follows a_x and the PI corrects the deviation from the ramp. The system is assembled at
  v_1 (the creepages at the set speed, the curve's unbalanced force: after the ramp the run
  is the steady run at v_1); during the ramp the creepages and the relaxation follow v(t)
  through the regularised speed below.

Choice: the ramp's acceleration is a step from 0 to a_x at its start (no jerk-limited
build-up). The ramp's rate is the schedule's service acceleration or deceleration
(0.5 and 0.7 m/s^2 typical, below the traction or brake limit where one binds:
rackdyn.rom.route.schedule.ramp_rate); a step of 0.5 m/s^2 in a_x changes the drives' force
by m_eq a_x, about 15 kN on the default vehicle, within a tenth of a second through the PI
and the feed-forward. The step excites the car body's longitudinal mode on its secondary
suspension by the deflection m_c a_x / k_x: on the default vehicle at 200 permille (lumped
track, smooth) the summed mesh force overshoots the ramp's mean by 2.3 kN (14 % of the
15.7 kN inertia step) in the first 0.2 s and then follows the hand balance
(docs/theory/route.md, tests/test_motion.py). A drive's jerk limit would spread the step over
a second or so; it is not modelled, so the figures at a ramp's start are upper estimates.

Because the reference carries the vehicle's rigid motion, the equations of motion get
d'Alembert's forces of its acceleration (-m a_x on every body's x, -J a_x / r on the pinions'
and motors' rotations, -J_w a_x / R on the wheelsets' spins) and the drives' feed-forward
follows a_x (rackdyn.rom.vehicle.actuators); the PI then only corrects the small deviation.

The regularised speed (creepages at a varying speed)
----------------------------------------------------
Creepages are slip velocities over the rolling speed |v| (rackdyn.rom.contact.wheel_rail), and
the creep force's relaxation rate is |v| / l. At standstill both are undefined. The loop uses
V = max(|v|, v_eps) with v_eps = :data:`REGULARISING_SPEED`: above v_eps exactly the creepages
of today; below it the creepage is slip / v_eps, and the geometric creepages (those of the
rolling itself: the conicity's rolling-radius difference and spin, the yaw angle's lateral
creepage) scale with |v| / V, vanishing at rest. With the lag
tau F_c' = F_ss - F_c, tau = l / V, the linear creep law gives F_c' = -(f11 / l) u' - (V / l)
F_c: at rest the contact is a tangential spring f11 / l on the slip displacement u (the
contact's own tangential stiffness, Kalker's relaxation length l = f11 / k) whose only damping
is the lag's rate V / l. So the regularisation changes nothing above v_eps, and at standstill
it gives the physical limit instead of a division by zero.

Choice of v_eps = 1 m/s, by the explicit step's stability at rest. The contact spring f11 / l
on a wheelset's longitudinal slip is a mode of about 300 Hz, and its creep-force state is
advanced by the two-step velocity formula (rackdyn.rom.dynamics.integrator), which cannot
carry an undamped oscillation: the linearised scheme at rest (spectral radius, default case,
lumped track) is stable up to 5.8e-5 s with v_eps = 0.01 m/s, 9.4e-5 s with 0.3 m/s,
1.36e-4 s with 1 m/s, 2.0e-4 s with 4 m/s (2.1e-4 s moving at 35 km/h). 1 m/s keeps the
lumped track's 1e-4 s and the flexible track's 6e-5 s stable standing still; below it (the
last 0.7 s of a stop at 1.5 m/s^2) the creep forces are those of a contact rolling at 1 m/s,
which the pinion-braked vehicle hardly uses (its wheels only decelerate their own spin). A
run whose speed varies checks its step at its lowest speed too (:func:`lowest_speed`:
standstill for a stop or coasting, a ramp's lower end speed; rackdyn.rom.dynamics.simulate).

The running resistance acts against the motion: -W w(t) along x with w = v / V (+-1 moving,
0 at rest, linear in between).

Parameters per row (:func:`motion_parameters`, a vector of :data:`MOTION_FIELDS`), evaluated
by the compiled :func:`reference_at` in the loops' excitation (rackdyn.rom.dynamics.compiled).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.vehicle.braking import (
    equivalent_mass,
    stop_deceleration_at,
    stop_distance_at,
    stop_kind,
    stop_schedule,
    stop_speed_at,
    travel_direction,
    vehicle_mass,
)
from rackdyn.rom.vehicle.traction import running_resistance

__all__ = [
    "KIND_COAST",
    "KIND_RAMP",
    "KIND_STEADY",
    "KIND_STOP",
    "MOTION_FIELDS",
    "REGULARISING_SPEED",
    "coast_acceleration",
    "SpeedRamp",
    "end_time",
    "lowest_speed",
    "motion_parameters",
    "ramp_distance_at",
    "ramp_speed_at",
    "ramp_time",
    "ramp_time_for_distance",
    "reference_at",
    "regularised_speed",
    "speed_factors",
]

REGULARISING_SPEED = 1.0
"""v_eps [m/s] (module docstring)."""

KIND_STEADY, KIND_STOP, KIND_COAST, KIND_RAMP = 0.0, 1.0, 2.0, 3.0

MOTION_FIELDS = ("kind", "speed0", "event_time", "deceleration", "build_up_time", "stop_time",
                 "open_loop", "regularising_speed", "ramp_speed0")
"""Order of a row's motion parameters: kind (0 steady, 1 stop, 2 coast, 3 ramp), v0 signed
[m/s] (the set speed the system is assembled at; a ramp's end speed v_1), the event's run
time [s] (a ramp's start), the stop's full deceleration a > 0 or the coast's or the ramp's
a_x [m/s^2], the build-up time [s], the time from the event to standstill [s] (inf without;
a ramp's time t_r), 1 for a stop set by its brake force (PI off until standstill), v_eps
[m/s], a ramp's start speed v_s signed [m/s] (v0 for the other kinds)."""


@dataclass(frozen=True)
class SpeedRamp:
    """A change of the reference speed at a constant rate (module docstring), to the run's set
    speed.

    Attributes
    ----------
    start_speed : float
        v_s [m/s], >= 0, in the travel direction.
    rate : float
        |a_x| [m/s^2], > 0 (0 only with start_speed equal to the set speed: the steady run).
    start_time : float
        Run time t_e of the ramp's start [s] (0: the end of the settling time).
    """

    start_speed: float
    rate: float
    start_time: float = 0.0

    def __post_init__(self):
        for name, lo in (("start_speed", 0.0), ("rate", 0.0), ("start_time", -math.inf)):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x >= lo):
                raise ValueError(f"SpeedRamp {name}={x!r} is not allowed; allowed: a finite "
                                 f"value >= {lo:g}")


def regularised_speed(speed: float, eps: float = REGULARISING_SPEED) -> float:
    """V = max(|v|, v_eps) [m/s] (module docstring)."""
    return max(abs(speed), eps)


@njit(cache=True)
def ramp_speed_at(tau, v_s, a, t_r, v_1):
    """v(tau) [m/s] of a ramp tau [s] after its start (module docstring): v_s + a tau [m/s,
    m/s^2] up to t_r [s], then v_1 [m/s] (v_s before the start)."""
    if tau <= 0.0:
        return v_s
    if tau >= t_r:
        return v_1
    return v_s + a * tau


@njit(cache=True)
def ramp_distance_at(tau, v_s, a, t_r, v_1):
    """s(tau) [m] run since a ramp's start tau [s] before (module docstring): v_s tau + a tau^2
    / 2 up to t_r, then (v_s + v_1) t_r / 2 + v_1 (tau - t_r) (v_s tau before the start)."""
    if tau <= 0.0:
        return v_s * tau
    if tau < t_r:
        return v_s * tau + 0.5 * a * tau * tau
    return 0.5 * (v_s + v_1) * t_r + v_1 * (tau - t_r)


def ramp_time(start_speed: float, end_speed: float, rate: float) -> float:
    """t_r = |v_1 - v_s| / |a| [s] (0 without a change)."""
    dv = abs(float(end_speed) - float(start_speed))
    if dv == 0.0:
        return 0.0
    if not rate > 0.0:
        raise ValueError(f"rate={rate!r} m/s^2 is not allowed for a change of speed from "
                         f"{start_speed:g} to {end_speed:g} m/s; allowed: > 0")
    return dv / float(rate)


def ramp_time_for_distance(distance: float, start_speed: float, end_speed: float,
                           rate: float) -> float:
    """Time [s] a ramp from v_s to v_1 [m/s] at the rate |a| [m/s^2] takes to cover
    ``distance`` [m] > 0 from its start: the root of v_s t + a t^2 / 2 = L within the ramp
    (in the form 2 L / (v_s + sqrt(v_s^2 + 2 a L)), without cancellation), else
    t_r + (L - s_r) / v_1 (s_r = (v_s + v_1) t_r / 2)."""
    big_l, v_s, v_1 = float(distance), float(start_speed), float(end_speed)
    t_r = ramp_time(v_s, v_1, rate)
    s_r = 0.5 * (v_s + v_1) * t_r
    if big_l >= s_r:
        if v_1 <= 0.0:
            raise ValueError(f"distance={big_l:g} m is not allowed: a ramp to standstill "
                             f"covers {s_r:g} m")
        return t_r + (big_l - s_r) / v_1
    a = math.copysign(float(rate), v_1 - v_s)
    root = v_s * v_s + 2.0 * a * big_l
    return 2.0 * big_l / (v_s + math.sqrt(max(root, 0.0)))


@njit(cache=True, inline="always")
def reference_at(t, p):
    """Reference (s [m], v [m/s], a_x [m/s^2], g_ff, g_pi) at run time t [s] of the motion
    parameters p (:data:`MOTION_FIELDS`): position, signed speed, acceleration along +x and
    the switches of the drives' feed-forward and PI (rackdyn.rom.vehicle.actuators).
    Inlined into the kernels that call it (their offsets' loop runs without reference counts:
    a call counted a reference to ``p`` up and down at every step)."""
    kind, v0, t_e = p[0], p[1], p[2]
    if kind == 3.0:
        v_s, a_r, t_r = p[8], p[3], p[5]
        tau = t - t_e
        s = v_s * t_e + ramp_distance_at(tau, v_s, a_r, t_r, v0)
        ax = a_r if 0.0 <= tau < t_r else 0.0
        return s, ramp_speed_at(tau, v_s, a_r, t_r, v0), ax, 1.0, 1.0
    if kind == 0.0 or t < t_e:
        return v0 * t, v0, 0.0, 1.0, 1.0
    d = 1.0 if v0 >= 0.0 else -1.0
    tau = t - t_e
    if kind == 1.0:
        a, t_b, t_s = p[3], p[4], p[5]
        s = v0 * t_e + d * stop_distance_at(tau, abs(v0), a, t_b, t_s)
        v = d * stop_speed_at(tau, abs(v0), a, t_b)
        ax = -d * stop_deceleration_at(tau, a, t_b, t_s)
        g_pi = 0.0 if (p[6] != 0.0 and tau < t_s) else 1.0
        return s, v, ax, 1.0, g_pi
    a_c, t_s = p[3], p[5]
    tau = min(tau, t_s)
    s = v0 * t_e + v0 * tau + 0.5 * a_c * tau * tau
    v = v0 + a_c * tau
    ax = a_c if t - t_e < t_s else 0.0
    return s, v, ax, 0.0, 0.0


@njit(cache=True)
def speed_factors(v, v0, eps):
    """(w, f_v, f_g, r_f) of the regularised speed V = max(|v|, eps) (module docstring):
    w = v / V, f_v = 1/V - 1/|v0| [s/m], f_g = |v| / V - 1 and r_f = V / |v0|, so that the
    creepages are xi = xi(v0) + f_v u' + f_g xi_geo and the relaxation rate r_f |v0| / l;
    exactly (d, 0, 0, 1) at v = v0."""
    big_v = max(abs(v), eps)
    return v / big_v, 1.0 / big_v - 1.0 / abs(v0), abs(v) / big_v - 1.0, big_v / abs(v0)


def coast_acceleration(case: Case, grade: float) -> float:
    """a_x [m/s^2] of a coasting vehicle on the grade i [-] in the case's direction:
    -(m g sin(theta) + d W) / m_eq (module docstring)."""
    m = vehicle_mass(case)
    d = travel_direction(case)
    force = m * GRAVITY * math.sin(math.atan(grade)) + d * running_resistance(case, m, grade)
    return -force / equivalent_mass(case)


def motion_parameters(case: Case, grade: float, speed: float,
                      ramp: SpeedRamp | None = None) -> np.ndarray:
    """The row's motion parameters (:data:`MOTION_FIELDS`) for the case's mode and event on the
    grade i [-] at the set speed [m/s] (> 0; signed by the travel direction here), or for the
    speed ramp ``ramp`` to the set speed (a case without an event)."""
    d = travel_direction(case)
    b = case.braking
    v0 = d * float(speed)
    out = np.array([KIND_STEADY, v0, math.inf, 0.0, 0.0, math.inf, 0.0, REGULARISING_SPEED,
                    v0])
    if ramp is not None:
        if b.event != "none":
            raise ValueError(f"a speed ramp is not allowed with [braking] event = "
                             f"{b.event!r}; allowed: event = \"none\"")
        t_r = ramp_time(ramp.start_speed, speed, ramp.rate)
        a_x = d * math.copysign(ramp.rate, float(speed) - ramp.start_speed) if t_r else 0.0
        out[[0, 2, 3, 5, 8]] = (KIND_RAMP, ramp.start_time, a_x, t_r, d * ramp.start_speed)
        return out
    kind = stop_kind(case)
    if kind is not None:
        stop = stop_schedule(case, grade, speed, kind)
        out[[0, 2, 3, 4, 5, 6]] = (KIND_STOP, b.event_time, stop.deceleration,
                                   stop.build_up_time, stop.stop_time,
                                   1.0 if b.stop_set_by == "brake_force" else 0.0)
    elif b.event == "coast":
        a_c = coast_acceleration(case, grade)
        t_s = -v0 / a_c if v0 * a_c < 0.0 else math.inf
        out[[0, 2, 3, 5]] = (KIND_COAST, b.event_time, a_c, t_s)
    return out


def end_time(params: np.ndarray, duration: float, hold: float) -> float:
    """Run time [s] (0 at the end of the settling time) at which a run with these motion
    parameters ends: ``duration`` [s] for a steady run; standstill plus ``hold`` [s] for a stop
    (``duration`` is not used); ``duration``, or the standstill of a coasting climb if that
    comes first; ``duration`` for a ramp."""
    kind, t_e, t_s = params[0], params[2], params[5]
    if kind in (KIND_STEADY, KIND_RAMP):
        return duration
    if kind == KIND_STOP:
        return t_e + t_s + hold
    return min(duration, t_e + t_s)


def lowest_speed(params: np.ndarray) -> float:
    """The lowest |v| [m/s] the reference of these motion parameters passes: a ramp's lower
    end speed; 0 for a stop or coasting (a descending coast speeds up, but rest is taken as
    the bound); the set speed of a steady run. The explicit step is checked there
    (rackdyn.rom.dynamics.simulate)."""
    if params[0] == KIND_RAMP:
        return float(min(abs(params[1]), abs(params[8])))
    if params[0] == KIND_STEADY:
        return float(abs(params[1]))
    return 0.0


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
