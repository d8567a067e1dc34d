"""The drive and brake torques of a run: where they act, their feed-forward and their PI.

Every torque the vehicle's drives and brakes apply is one *actuator*: a torque T about a DOF
(a pinion's motor or pinion shaft, a driven wheelset's spin) with the reaction -T on the pitch
of the bogie that carries it (the stator, the brake caliper). Its law (evaluated in the time
loop, rackdyn.rom.dynamics.compiled.row_contact)::

    T = g_ff(t) (T_g + T_w w(t) + T_a a_x(t)) - g_pi(t) (k_c e + c_c e')

* the feed-forward line, from the hand statics (rackdyn.rom.vehicle.drive.drive_statics):
  T_g the torque that holds the grade force at rest, T_w the running resistance's share
  (w(t) = v / max(|v|, v_eps), the resistance's direction, +1 climbing, -1 descending,
  0 at rest: rackdyn.rom.vehicle.motion), T_a the slope in the along-track acceleration
  a_x (the vehicle's own mass and the rotating parts: r dF_t / da + J / r for a pinion).
  T_g + T_w = rackdyn.rom.vehicle.traction's feed-forward T_ff of the climb;
  T_g - T_w that of the steady descent, m g sin(theta) - W shared by the pinions;
* the PI on the speed error about the reference motion (rackdyn.rom.vehicle.traction's spring
  k_c = K_I r^2 and damper c_c = K_P r^2 between the torque's DOF and its bogie's pitch; for
  adhesion-only traction the wheel drives' gains on the car body's position,
  rackdyn.rom.vehicle.drive.wheel_speed_gains); e is the DOF's angle relative to its bogie
  (the integral of the speed error over r);
* g_ff, g_pi in {0, 1}: the operation's switches (rackdyn.rom.vehicle.motion): both on at
  constant speed and in a stop set by its deceleration, the PI off during a stop set by its
  brake force (open loop), both off while coasting.

Where the torque acts (rackdyn.rom.vehicle.drive_train): climbing (the steady climb, a coast
from it) on the motor DOF; braking (the steady descent, any stop) on the brake's DOF
(``braking.brake``: the motor's for the electric brake, the pinion's for a pinion-shaft brake).
Choice: in a stop from a climb with a pinion-shaft brake the torque acts on the pinion shaft
from the start of the run, so that one torque carries on through the event (with a rigid drive
train, the default, all of them are the pinion DOF). The driven wheelsets of a mixed drive
carry their share s_a of the line (a constant torque without PI, as
rackdyn.rom.vehicle.drive.wheel_drive_torques).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.rom.vehicle.bodies import CAR, WHEELSETS, VehicleModel
from rackdyn.rom.vehicle.drive import drive_statics, driven_wheelsets, wheel_speed_gains
from rackdyn.rom.vehicle.traction import traction_controller, wheel_traction_share

__all__ = ["Actuator", "actuators", "torque_dof_role"]


@dataclass(frozen=True)
class Actuator:
    """One drive or brake torque (SI; module docstring).

    Attributes
    ----------
    name : str
        "pinion_1", ..., "wheelset_1", ...
    dof, reaction : int
        Vehicle DOF the torque acts on and the bogie pitch that takes -T.
    feed_forward : tuple of 3 float
        (T_g, T_w, T_a) [N m, N m, N m s^2/m].
    pi_displacement, pi_velocity : numpy.ndarray (n_dof,)
        The PI's rows over the vehicle DOFs: k_c e and c_c e' [N m] as rows times q and q'.
    """

    name: str
    dof: int
    reaction: int
    feed_forward: tuple[float, float, float]
    pi_displacement: np.ndarray
    pi_velocity: np.ndarray


def torque_dof_role(case: Case) -> str:
    """"motor" when the run only drives (``braking.mode = "climb"`` with no stop), "brake"
    when it brakes (a descent, a stop): where the pinions' torque acts (module docstring)."""
    b = case.braking
    return "motor" if b.mode == "climb" and not b.event.endswith("_stop") else "brake"


def _line(case: Case, grade: float, value) -> tuple[float, float, float]:
    """(T_g, T_w, T_a) of a torque ``value(statics)`` linear in w and a_x."""
    t_g = value(drive_statics(case, grade, direction=0))
    t_w = value(drive_statics(case, grade, direction=1)) - t_g
    t_a = value(drive_statics(case, grade, direction=0, acceleration=1.0)) - t_g
    return t_g, t_w, t_a


def actuators(case: Case, vehicle: VehicleModel, grade: float) -> tuple[Actuator, ...]:
    """The run's actuators on the grade i = tan(theta) [-]: one per pinion, then one per
    driven wheelset (module docstring)."""
    n = vehicle.n_dof
    out = []
    brake = torque_dof_role(case) == "brake"
    if vehicle.pinions:
        ctl = traction_controller(case, vehicle, grade)
        for j, pin in enumerate(vehicle.pinions):
            r, inertia = pin.pitch_radius, pin.inertia
            line = _line(case, grade, lambda st, r=r, inertia=inertia:
                         r * st.pinion_tangential_force + inertia * st.acceleration / r)
            dof = vehicle.brake_dof(j) if brake else vehicle.motor_dof(j)
            pitch = vehicle.dof(pin.bogie, "pitch")
            e = np.zeros(n)
            e[dof], e[pitch] = 1.0, -1.0
            out.append(Actuator(f"pinion_{j + 1}", dof, pitch, line, ctl.stiffness * e,
                                ctl.damping * e))
    driven = driven_wheelsets(case)
    if driven:
        share, big_r = wheel_traction_share(case), vehicle.wheel_radius
        line = _line(case, grade, lambda st: big_r * share * st.tractive_force / len(driven))
        k_w, c_w = wheel_speed_gains(case, vehicle)  # zero unless the wheels alone pull
        for ws in driven:
            j = WHEELSETS.index(ws)
            bogie = int(vehicle.wheelset_bogie[j])
            e = np.zeros(n)
            e[vehicle.dof(CAR, "x")] = big_r
            out.append(Actuator(f"wheelset_{j + 1}", vehicle.dof(ws, "pitch"),
                                vehicle.dof(bogie, "pitch"), line, k_w * e, c_w * e))
    return tuple(out)
