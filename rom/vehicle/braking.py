"""Operation modes and braking: climb, descent, coasting, stops, and their closed forms.

Modes and events (case ``[braking]``, docs/guide/descent.md)
------------------------------------------------------------
* ``mode = "climb"``: driving uphill at the set speed (the study's run), travel direction
  d = +1; ``"descent"``: running downhill on the same grade at the set speed, d = -1, braked
  through the pinions (the electric or regenerative brake through the drive, or a pinion-shaft
  brake: ``brake``, rackdyn.rom.vehicle.drive_train). In both the rack pushes the pinions
  uphill: the working flank (rackdyn.rom.contact.mesh_force).
* ``event`` at ``event_time`` after the settling time: ``"coast"`` (drive and brake torques off:
  the vehicle runs on under gravity and running resistance), ``"service_stop"`` or
  ``"emergency_stop"`` (from the set speed to standstill, then ``hold_time`` standing braked).

Steady longitudinal balance (rackdyn.rom.vehicle.drive, "Descent, braking")
------------------------------------------------------------------------
Along +x (uphill), with the vehicle's along-track acceleration a_x = -d a (a the deceleration,
> 0 when slowing) the pinions and driven wheels must deliver
F = m (g s + a_x) + d W + 4 J_w a_x / R^2; steady descent (a = 0): F = m g s - W, the brake
force the pinions hold.

The brake force and the deceleration
------------------------------------
The brake force F_B is the total force of the brakes opposing the motion, referred to the
pinions' pitch circles (and the rails for braked wheels): F_B = -d sum(T_j) / r. Newton's law
for the vehicle with its rotating parts, m_eq a = F_B + d m g s + W, with the equivalent mass
(:func:`equivalent_mass`) m_eq = m + n_p J / r^2 + 4 J_w / R^2 (J the pinion's inertia with
the reflected drive, J_w the wheelset spin inertia; the brakes decelerate both). A stop set by
its brake force therefore has the deceleration a = (F_B + d m g s + W) / m_eq: a descent stops
only if F_B > m g s - W, and standing still on the grade needs F_B >= m g s (no running
resistance at rest).

The stop: build-up and closed forms
-----------------------------------
The deceleration builds up linearly from 0 (the steady state) to a over the build-up time t_b,
then stays at a until standstill (the usual idealisation of a brake application: EN 14531-1,
UIC 544-1, equivalent response time t_b / 2). With v0 the initial speed::

    a(t) = a t / t_b (t < t_b),  a (t >= t_b)
    v(t) = v0 - a t^2 / (2 t_b) (t < t_b),  v0 - a t_b / 2 - a (t - t_b) (t >= t_b)
    if v0 >= a t_b / 2 (standstill after the build-up):
        t_stop = v0 / a + t_b / 2,      s_stop = v0^2 / (2 a) + v0 t_b / 2 - a t_b^2 / 24
    else (standstill during the build-up):
        t_stop = sqrt(2 v0 t_b / a),    s_stop = 2 v0 t_stop / 3

i.e. v0^2 / 2a plus the build-up term v0 t_b / 2 - a t_b^2 / 24 (the integral of v(t)). In the
time loop the stop is a reference (speed, distance) for the speed controller and a feed-forward
torque per pinion T(t) = T_0 + T_1 a_x(t) (:func:`feed_forward_torque_line`); a stop set by its
brake force runs open loop (feed-forward only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case, CaseError
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.vehicle.drive import DriveStatics, drive_statics
from rackdyn.rom.vehicle.traction import running_resistance, wheel_traction_share

__all__ = [
    "StopSchedule",
    "equivalent_mass",
    "feed_forward_torque_line",
    "full_deceleration",
    "mode_statics",
    "stop_deceleration_at",
    "stop_distance_at",
    "stop_kind",
    "stop_schedule",
    "stop_speed_at",
    "stopping_distance",
    "stopping_time",
    "travel_direction",
    "vehicle_mass",
]


def travel_direction(case: Case) -> int:
    """d = +1 for ``braking.mode = "climb"`` (uphill), -1 for ``"descent"``."""
    return 1 if case.braking.mode == "climb" else -1


def stop_kind(case: Case) -> str | None:
    """"service" or "emergency" for a stop event, None otherwise."""
    event = case.braking.event
    return event.removesuffix("_stop") if event.endswith("_stop") else None


def mode_statics(case: Case, grade: float, deceleration: float = 0.0) -> DriveStatics:
    """Hand statics of the case's mode on the grade i [-] at a deceleration a [m/s^2].

    :func:`rackdyn.rom.vehicle.drive.drive_statics` with the travel direction d of
    ``braking.mode`` and a_x = -d a (a = 0: the steady climb or descent).
    """
    d = travel_direction(case)
    return drive_statics(case, grade, direction=d, acceleration=-d * float(deceleration))


def _pinion_count(case: Case) -> int:
    """Engaged pinions n_p (none with adhesion-only traction)."""
    return 0 if wheel_traction_share(case) == 1.0 else 2 * case.vehicle.pinions_per_bogie


def vehicle_mass(case: Case) -> float:
    """m = m_car + 2 m_bogie + 4 m_wheelset [kg]: the vehicle's rigid-body mass."""
    v = case.vehicle
    return v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass


def equivalent_mass(case: Case) -> float:
    """m_eq = m + n_p J / r^2 + 4 J_w / R^2 [kg] (module docstring): the vehicle's mass with
    its pinion drives and wheelsets spinning along."""
    v = case.vehicle
    m = vehicle_mass(case)
    r = pinion_rack_geometry(case).pitch_radius
    return (m + _pinion_count(case) * v.pinion_inertia / r**2
            + 4 * v.wheelset_pitch_inertia / v.wheel_radius**2)


def full_deceleration(case: Case, grade: float, kind: str | None = None) -> float:
    """The stop's full deceleration a [m/s^2] on the grade i [-] (module docstring).

    ``kind`` "service" or "emergency" (default: the case's stop event). With ``stop_set_by =
    "deceleration"`` the case's deceleration; with ``"brake_force"`` a = (F_B + d m g s + W) /
    m_eq.

    Raises
    ------
    CaseError
        A brake force that cannot stop the vehicle (a <= 0) or cannot hold it at standstill
        (F_B < m g s), naming the key.
    """
    kind = kind or stop_kind(case)
    if kind not in ("service", "emergency"):
        raise ValueError(f"kind={kind!r} is not allowed; allowed: 'service' or 'emergency' "
                         "(or a case whose [braking] event is a stop)")
    b = case.braking
    if b.stop_set_by == "deceleration":
        return getattr(b, f"{kind}_deceleration")
    force = getattr(b, f"{kind}_brake_force")
    key = f"[braking] {kind}_brake_force_kN = {force / 1e3:g}"
    m = vehicle_mass(case)
    d = travel_direction(case)
    grade_f = m * GRAVITY * math.sin(math.atan(grade))
    a = (force + d * grade_f + running_resistance(case, m, grade)) / equivalent_mass(case)
    if a <= 0.0:
        need = grade_f - running_resistance(case, m, grade)
        raise CaseError(
            f"{key} is not allowed at grade {1e3 * grade:g} permille: it cannot stop the "
            f"descending vehicle; must be above m g sin(theta) - W = {need / 1e3:.4g} kN"
        )
    if force < grade_f:
        raise CaseError(
            f"{key} is not allowed at grade {1e3 * grade:g} permille: it cannot hold the "
            f"vehicle at standstill; must be at least m g sin(theta) = {grade_f / 1e3:.4g} kN"
        )
    return a


# ------------------------------------------------------------------------ closed forms


def stopping_time(v0: float, a: float, build_up: float) -> float:
    """Time from the brake application to standstill [s] (module docstring).

    v0 [m/s] initial speed, a [m/s^2] full deceleration, build_up t_b [s] (linear).
    """
    if v0 >= a * build_up / 2.0:
        return v0 / a + build_up / 2.0
    return math.sqrt(2.0 * v0 * build_up / a)


def stopping_distance(v0: float, a: float, build_up: float) -> float:
    """Distance from the brake application to standstill [m]: v0^2 / 2a plus the build-up
    term v0 t_b / 2 - a t_b^2 / 24 (or 2 v0 t_stop / 3 when it stops during the build-up);
    module docstring."""
    if v0 >= a * build_up / 2.0:
        return v0 * v0 / (2.0 * a) + v0 * build_up / 2.0 - a * build_up**2 / 24.0
    return 2.0 * v0 * stopping_time(v0, a, build_up) / 3.0


@njit(cache=True)
def stop_deceleration_at(t: float, a: float, build_up: float, t_stop: float) -> float:
    """Deceleration a(t) [m/s^2] of a stop at time t [s] after the application (compiled):
    the linear build-up over ``build_up`` [s] to ``a`` [m/s^2]; 0 before 0 and from standstill
    ``t_stop`` [s] on."""
    if t <= 0.0 or t >= t_stop:
        return 0.0
    if t < build_up:
        return a * t / build_up
    return a


@njit(cache=True)
def stop_speed_at(t: float, v0: float, a: float, build_up: float) -> float:
    """Speed v(t) [m/s] of the stop (compiled; v0 before the application, 0 at standstill)."""
    if t <= 0.0:
        return v0
    if t < build_up:
        v = v0 - a * t * t / (2.0 * build_up)
    else:
        v = v0 - a * build_up / 2.0 - a * (t - build_up)
    return v if v > 0.0 else 0.0


@njit(cache=True)
def stop_distance_at(t: float, v0: float, a: float, build_up: float, t_stop: float) -> float:
    """Distance s(t) [m] run since the application (compiled; v0 t before it, the stopping
    distance from standstill ``t_stop`` on): the integral of :func:`stop_speed_at`."""
    if t <= 0.0:
        return v0 * t
    t = min(t, t_stop)
    if t < build_up:
        return v0 * t - a * t**3 / (6.0 * build_up)
    s_b = v0 * build_up - a * build_up * build_up / 6.0
    tau = t - build_up
    return s_b + (v0 - a * build_up / 2.0) * tau - a * tau * tau / 2.0


@dataclass(frozen=True)
class StopSchedule:
    """One stop (SI): the closed forms of the module docstring, in run time.

    Attributes
    ----------
    speed0 : float
        v0 [m/s].
    deceleration : float
        Full deceleration a [m/s^2].
    build_up_time : float
        t_b [s].
    start_time : float
        Run time of the brake application [s].
    hold_time : float
        Standing time after standstill [s].
    direction : int
        d: +1 travelling uphill, -1 downhill.
    """

    speed0: float
    deceleration: float
    build_up_time: float
    start_time: float = 0.0
    hold_time: float = 0.0
    direction: int = 1

    @property
    def stop_time(self) -> float:
        """Time from the application to standstill [s] (:func:`stopping_time`)."""
        return stopping_time(self.speed0, self.deceleration, self.build_up_time)

    @property
    def stop_distance(self) -> float:
        """Stopping distance [m] (:func:`stopping_distance`)."""
        return stopping_distance(self.speed0, self.deceleration, self.build_up_time)

    @property
    def end_time(self) -> float:
        """Run time at which the run ends: standstill plus the hold [s]."""
        return self.start_time + self.stop_time + self.hold_time

    def _each(self, fun, t, *args):
        tt = np.asarray(t, dtype=float) - self.start_time
        out = np.array([fun(x, *args) for x in tt.ravel()])
        return out.reshape(tt.shape)

    def deceleration_at(self, t) -> np.ndarray:
        """a(t) [m/s^2] at run times t [s] (any shape)."""
        return self._each(stop_deceleration_at, t, self.deceleration, self.build_up_time,
                          self.stop_time)

    def speed_at(self, t) -> np.ndarray:
        """v(t) [m/s] at run times t [s]."""
        return self._each(stop_speed_at, t, self.speed0, self.deceleration, self.build_up_time)

    def distance_at(self, t) -> np.ndarray:
        """Distance run since the application s(t) [m] at run times t [s]."""
        return self._each(stop_distance_at, t, self.speed0, self.deceleration,
                          self.build_up_time, self.stop_time)

    def acceleration_at(self, t) -> np.ndarray:
        """The vehicle's along-track acceleration a_x(t) = -d a(t) [m/s^2]."""
        return -self.direction * self.deceleration_at(t)


def stop_schedule(case: Case, grade: float | None = None, speed: float | None = None,
                  kind: str | None = None, start_time: float | None = None) -> StopSchedule:
    """The case's stop on the grade i [-] from the speed [m/s] (defaults: the case's
    ``[operation]`` grade and speed, the stop event's kind, ``event_time`` as the start)."""
    grade = case.operation.grade if grade is None else float(grade)
    speed = case.operation.speed if speed is None else float(speed)
    kind = kind or stop_kind(case)
    a = full_deceleration(case, grade, kind)
    b = case.braking
    t0 = b.event_time if start_time is None else float(start_time)
    return StopSchedule(speed, a, getattr(b, f"{kind}_build_up_time"), t0, b.hold_time,
                        travel_direction(case))


def feed_forward_torque_line(case: Case, grade: float, direction: int) -> tuple[float, float]:
    """Per-pinion drive (or brake) torque T(a_x) = T_0 + T_1 a_x [N m, N m s^2/m].

    From the hand statics (rackdyn.rom.vehicle.drive): T = r F_t + J a_x / r, linear in the
    along-track acceleration a_x [m/s^2]; T_0 at constant speed (the climb's or the descent's
    feed-forward), T_1 its slope. Positive T drives uphill; a braked descent has T > 0 too
    (the brake holds the pinion against the rack's push). ``direction`` as in drive_statics.
    """
    n_p = _pinion_count(case)
    if n_p == 0:
        return 0.0, 0.0
    r = pinion_rack_geometry(case).pitch_radius
    j = case.vehicle.pinion_inertia
    f0 = drive_statics(case, grade, direction=direction).pinion_tangential_force
    f1 = drive_statics(case, grade, direction=direction, acceleration=1.0)
    return r * f0, r * (f1.pinion_tangential_force - f0) + j / r


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
