"""A constant-radius curve with cant in the dynamics: the track-following frame's constant terms.

The vehicle runs at the set speed v through a circular curve of curvature kappa = 1/R (+ to
the left, 1/m) with a cant angle phi (+ banking towards the left, rad: the outer rail of a
left curve raised; phi = u / b_c for a cant height u over the contact distance b_c, small
angles). Every body's coordinates are measured in its **own** track-following frame: lateral y
from the track centre line at the body's centre, perpendicular to the local tangent, yaw psi
from the local tangent (the radial line's normal), in the canted track plane. With kappa = 0
and phi = 0 every term vanishes: the straight-track model. References: Wickens,
*Fundamentals of Rail Vehicle Dynamics*, 2003, ch. 6 (the wheelset and the bogie in a
curve); Iwnicki (ed.), *Handbook of Railway Vehicle Dynamics*, 2006, ch. "Curving"; Garg &
Dukkipati, *Dynamics of Railway Vehicle Systems*, 1984, ch. 5 (creepages in a curve).

Terms (all constant on a constant curve; small angles, first order in kappa and phi)
-----------------------------------------------------------------------------------
* **Unbalanced lateral force** on every body i of mass m_i at its centre of gravity
  (:func:`unbalanced_forces`)::

      F_y,i = m_i (g phi - v^2 kappa)           (+y: towards the left)

  the track plane's share of gravity less the centripetal force the rails must supply. Left
  out: the second-order parts (cos phi = 1 in the vertical, the centripetal force's component
  normal to the canted plane v^2 kappa phi), the Coriolis forces of the relative motion
  (2 v kappa y' ~ 0 in steady curving) and the wheelsets' gyroscopic moments. The track's own
  DOFs count from the track's static state on its cant (no term on them).
* **Longitudinal creepage** of wheel s (+1 left, -1 right) at its lateral position s b: the
  track frame turns at d v kappa, which moves the contact point of the wheel at s b by
  -s b d v kappa along the rail; with the rolling-radius difference::

      xi_x += -d s b kappa        (beside -d s lambda y_rel / r0)

  so the pure-rolling offset is y0 = -r0 b kappa / lambda (outwards; Wickens 2003 ch. 6:
  y0 = r0 b / (lambda R)).
* **Spin creepage**: the wheel's yaw rate about the contact normal gains the frame's d v kappa,
  xi_sp += d kappa (beside -d s lambda / r0).
* **Lateral creepage** xi_y = (y' + r phi_w')/v - d psi_w unchanged: psi_w is already the
  wheelset's yaw to its own tangent, i.e. measured from the radial line.
* **Suspension deflection in the curve**: the frames of two bodies centred at x_a and x_b
  (vehicle coordinates) differ by the turn kappa (x_b - x_a) and the versine. A rigid,
  undeflected vehicle on the curve (its chord through the car body's centre) has, in every
  body's own frame, y_i^c = -kappa x_i^2 / 2 and psi_i^c = -kappa x_i
  (:func:`chord_coordinates`), so every connection's deflection D q becomes D (q - q^c) and
  the suspension adds the constant force K_s q^c. For a wheelset at +-a from its bogie this is
  the primary yaw deflection psi_w - psi_b +- kappa a (the wheelset yaw measured from the
  radial line: psi_w relative to the frame is psi_w - (psi_b -+ a kappa), Wickens' psi - a/R),
  the lateral deflection y_w - y_b -+ a psi_b + kappa a^2 / 2 (the versine), and the bogie
  yaw to the car body psi_b - psi_c +- kappa l_c (bogie centres at +-l_c).
* **Flange contact**: the existing flange springs beyond the clearance act on y_rel, which is
  relative to the local rail: nothing to add.
* A **frame pinion's lateral offset to the rack** (the rack's lateral channel, with
  ``[rack] lateral_tolerance_mm``): the rack follows the track, the pinion at d from its
  carrier's centre sits off the carrier's tangent by the versine kappa d^2 / 2.

Where the terms go: the constant force F_0 (the body forces and K_s q^c) and the channels'
constant offsets (the creepages, the rack's offset), so the compiled loops take the curve
through their existing argument structures (rackdyn.rom.dynamics.compiled.Vehicle.f0 and
Excitation.c0) and the static equilibrium (rackdyn.rom.dynamics.equilibrium) is the steady
curving solution. Transitions (curvature and cant varying along the track) are
rackdyn.rom.dynamics.alignment's, with these laws body by body. Not modelled: the flange's
lead and friction, the pinion's lateral guidance by the rack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.constants import GRAVITY

__all__ = ["MAX_CANT_RAD", "MAX_CURVATURE", "STRAIGHT", "TrackCurve", "chord_coordinates",
           "curve_channel_offsets", "curve_forces", "unbalanced_forces"]

MAX_CURVATURE = 0.1
"""Largest |kappa| accepted [1/m] (R >= 10 m; far below what a bogie passes, the route's
check refuses tighter curves for the vehicle)."""

MAX_CANT_RAD = 0.2
"""Largest |phi| accepted [rad] (about 210 mm on metre gauge: the small-angle forms hold)."""


@dataclass(frozen=True)
class TrackCurve:
    """A constant-radius curve with cant for one run (SI; module docstring).

    Attributes
    ----------
    curvature : float
        kappa = 1/R [1/m], + to the left (0: straight).
    cant : float
        phi [rad], + banking towards the left (the left rail low), small angle: phi = u / b_c
        for a cant height u [m] over the contact distance b_c [m].
    """

    curvature: float = 0.0
    cant: float = 0.0

    def __post_init__(self):
        k, c = float(self.curvature), float(self.cant)
        if not (math.isfinite(k) and abs(k) <= MAX_CURVATURE):
            raise ValueError(f"curvature={self.curvature!r} 1/m is not allowed; allowed: a finite"
                             f" curvature with |1/R| <= {MAX_CURVATURE:g} 1/m (R >= "
                             f"{1 / MAX_CURVATURE:g} m; 0 straight)")
        if not (math.isfinite(c) and abs(c) <= MAX_CANT_RAD):
            raise ValueError(f"cant={self.cant!r} rad is not allowed; allowed: |phi| <= "
                             f"{MAX_CANT_RAD:g} rad")
        object.__setattr__(self, "curvature", k)
        object.__setattr__(self, "cant", c)

    @classmethod
    def from_radius(cls, radius: float, cant_height: float = 0.0,
                    contact_distance: float = 1.06) -> TrackCurve:
        """The curve of radius R [m] (+ left, inf straight) with cant height u [m] over the
        contact distance b_c [m] (phi = u / b_c)."""
        r = float(radius)
        if r == 0.0 or math.isnan(r):
            raise ValueError(f"radius={radius!r} m is not allowed; allowed: |R| >= "
                             f"{1 / MAX_CURVATURE:g} m, inf for straight track")
        if not (math.isfinite(contact_distance) and contact_distance > 0.0):
            raise ValueError(f"contact_distance={contact_distance!r} m is not allowed; "
                             "allowed: > 0 m")
        return cls(0.0 if math.isinf(r) else 1.0 / r, float(cant_height) / contact_distance)

    @property
    def straight(self) -> bool:
        """True without curvature and cant (build_system then adds nothing: the
        straight-track system bit for bit)."""
        return self.curvature == 0.0 and self.cant == 0.0

    def unbalanced_acceleration(self, speed: float) -> float:
        """a_u = g phi - v^2 kappa [m/s^2] along +y in the track plane at speed v [m/s]
        (the rails must supply -a_u per unit mass)."""
        return GRAVITY * self.cant - float(speed) ** 2 * self.curvature


STRAIGHT = TrackCurve()
"""Straight track without cant."""


def chord_coordinates(body_x, curvature: float) -> tuple[np.ndarray, np.ndarray]:
    """(y^c, psi^c) [m, rad] of each body of a rigid, undeflected vehicle on the curve, in the
    body's own track frame: -kappa x^2 / 2 and -kappa x for a body centred at x [m] from the
    car-body centre (the car body's chord, module docstring)."""
    x = np.asarray(body_x, float)
    return -0.5 * curvature * x * x, -curvature * x


def unbalanced_forces(body_mass, curve: TrackCurve, speed: float) -> np.ndarray:
    """F_y = m (g phi - v^2 kappa) [N] on each body of mass m [kg] (module docstring)."""
    return np.asarray(body_mass, float) * curve.unbalanced_acceleration(speed)


def curve_forces(veh, curve: TrackCurve, speed: float) -> np.ndarray:
    """Constant generalised force (veh.n_dof,) [N, N m] of the curve on the vehicle's DOFs:
    the unbalanced lateral forces on every body's y plus the suspension's K_s q^c, q^c the
    chord coordinates (:func:`chord_coordinates`) on every body's y and yaw.

    ``veh`` a rackdyn.rom.vehicle.bodies.VehicleModel (body_mass, body_x, stiffness, dof)."""
    n_bodies = len(veh.body_mass)
    f = np.zeros(veh.n_dof)
    y_idx = np.array([veh.dof(i, "y") for i in range(n_bodies)])
    yaw_idx = np.array([veh.dof(i, "yaw") for i in range(n_bodies)])
    f[y_idx] += unbalanced_forces(veh.body_mass, curve, speed)
    q_c = np.zeros(veh.n_dof)
    q_c[y_idx], q_c[yaw_idx] = chord_coordinates(veh.body_x, curve.curvature)
    return f + veh.stiffness @ q_c


def curve_channel_offsets(veh, con, lay, curve: TrackCurve, direction: int,
                          variable: bool) -> np.ndarray:
    """Constant channel offsets (lay.nq,) of the curve (module docstring): per wheel
    xi_x += -d s b kappa and xi_sp += d kappa in the creepages at the set speed (CR) and, for a
    run whose speed varies, in their geometric parts (SG); per frame pinion with the rack's
    lateral channel (KW) the versine kappa d^2 / 2.

    ``veh`` the VehicleModel, ``con`` the rackdyn.rom.contact.wheel_rail.WheelRailParameters
    (b), ``lay`` the rackdyn.rom.dynamics.layout.Layout, ``direction`` d (+1 uphill)."""
    from rackdyn.rom.dynamics.layout import N_WHEELS, WHEEL_SIDE

    c0 = np.zeros(lay.nq)
    kappa, d, b = curve.curvature, float(direction), con.half_contact_distance
    rows = [lay.CR.start] + ([lay.SG.start] if variable else [])
    for w in range(N_WHEELS):
        s = WHEEL_SIDE[w]
        for start in rows:
            c0[start + 3 * w] += -d * s * b * kappa
            c0[start + 3 * w + 2] += d * kappa
    if lay.n_kw:
        for j, pin in enumerate(veh.pinions):
            arm = pin.x - veh.body_x[pin.carrier]
            c0[lay.KW.start + j] += 0.5 * kappa * arm * arm
    return c0
