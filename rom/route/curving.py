"""Quasi-static curving of a rigid two-axle bogie: Heumann's friction-centre method.

A rigid frame with two rigid wheelsets of cylindrical wheels runs through a circular curve of
radius R at speed v. Relative to the track the frame turns at v/R about one point of its axis,
the **friction centre** (pole) P, the point of the axis where the frame is tangential to the
track. Every wheel then slides on its rail with a velocity proportional to its distance from P
and perpendicular to it; with the creep forces saturated (full sliding, Coulomb friction mu Q
at every wheel) each wheel's friction force is mu Q directed against its sliding, whatever
the speed. The outer flange of the leading wheelset guides the bogie (force Y_1 of the rail on
the flange, towards the curve's centre); the trailing wheelset either runs free between the
rails (**free running**, Y_2 = 0, the pole where the yaw moments balance) or bears with its
inner flange on the inner rail (**chord position**, German *Spiessgang*, the pole fixed by the
geometry and Y_2 > 0). This is the method of H. Heumann (friction centre, German
*Reibungsmittelpunkt*; Heumann, "Grundzüge der Führung der Schienenfahrzeuge", Elektrische
Bahnen, 1950-1953, as it is presented in the textbooks of rail vehicle guidance, e.g.
Wickens, *Fundamentals of Rail Vehicle Dynamics*, Swets & Zeitlinger, 2003; chapter not
confirmed).

Coordinates: x along the frame from the pole, positive forwards; y across, positive towards
the curve's centre. Leading axle at x_1 = p, trailing axle at x_2 = p - L (L the wheelbase,
p the pole's distance behind the leading axle), wheels at y = +-b (b half the distance of the
contact points). Sliding velocity of the wheel at (x, y): (v/R)(-y, x); its friction force
mu Q (y, -x) / r, r = sqrt(x^2 + y^2). With H the external lateral force on the frame at its
centre (positive towards the curve's centre: H = -m_b a_q for an unbalanced lateral
acceleration a_q outwards):

* lateral balance:  Y_1 - Y_2 - 2 mu Q (p / r_1 + (p - L) / r_2) + H = 0;
* yaw moment about the leading axle (Y_1 acts there):
  -2 mu Q b^2 / r_1 + 2 mu Q (L (p - L) - b^2) / r_2 - H L / 2 + L Y_2 = 0;

r_1 = sqrt(p^2 + b^2), r_2 = sqrt((p - L)^2 + b^2). Free running: Y_2 = 0, the moment
equation gives p (for H = 0 the pole lies behind the trailing axle, p > L + b^2 / L).
Chord position: the leading axle against the outer rail and the trailing axle against the
inner one, 2 sigma apart laterally (sigma the flangeway play per side), so
L (2p - L) / (2R) = 2 sigma, p = L / 2 + 2 sigma R / L, and the two equations give Y_1 and
Y_2. The bogie takes the free-running position while its trailing axle stays within the play
(p_free <= p_chord), the chord position otherwise.

Left out (the method's own simplifications): wheel conicity and the rolling-radius
difference (cylindrical wheels), creep below saturation (the forces are sliding friction),
the flange's own friction and its lead ahead of the axle, the load transfer between the wheels
(equal Q), the secondary suspension's yaw moment, and -- for a rack vehicle -- any lateral
force of the rack on a frame-mounted pinion (the rack's guide play is taken as large enough;
the pinion's offset from the rack is :meth:`rackdyn.rom.route.alignment.Alignment.lateral_offset`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rackdyn.meshes.roots import bisect

__all__ = ["BogieCurving", "chord_position_pole", "free_running_pole", "rigid_bogie_curving"]


@dataclass(frozen=True)
class BogieCurving:
    """Quasi-static curving of a rigid bogie (module docstring; SI).

    Attributes
    ----------
    position : str
        ``"free running"`` or ``"chord position"``.
    pole : float
        p, the friction centre's distance behind the leading axle [m].
    leading_flange_force : float
        Y_1, the outer rail on the leading outer flange, towards the curve's centre [N].
    trailing_flange_force : float
        Y_2, the inner rail on the trailing inner flange, outwards [N] (0 running free).
    leading_angle_of_attack : float
        p / R [rad]: the leading wheelset's yaw to the rail tangent.
    leading_outer_lateral_force : float
        The leading outer wheel's total lateral force on the rail, outwards [N]:
        Y_1 less its own friction force mu Q p / r_1.
    wheel_load : float
        Q [N].
    """

    position: str
    pole: float
    leading_flange_force: float
    trailing_flange_force: float
    leading_angle_of_attack: float
    leading_outer_lateral_force: float
    wheel_load: float

    @property
    def leading_outer_derailment_ratio(self) -> float:
        """Y/Q of the leading outer wheel [-] (lateral force on the rail over Q)."""
        return self.leading_outer_lateral_force / self.wheel_load


def _moment(p: float, wheelbase: float, b: float, mu_q: float, lateral: float) -> float:
    """Yaw moment about the leading axle of friction and H for Y_2 = 0 [N m]."""
    r1 = math.hypot(p, b)
    r2 = math.hypot(p - wheelbase, b)
    return (-2.0 * mu_q * b * b / r1 + 2.0 * mu_q * (wheelbase * (p - wheelbase) - b * b) / r2
            - lateral * wheelbase / 2.0)


def free_running_pole(wheelbase: float, half_contact_distance: float, mu_q: float,
                      lateral: float = 0.0) -> float:
    """p of the free-running position [m]: the root of the yaw moment with Y_2 = 0.

    The moment rises monotonically with p beyond the trailing axle; the root is bracketed
    between p = -100 L and p = 100 L. Raises ValueError when it is not there (an outward H
    too large for the friction: the frame would run against the outer rail with both axles).
    """
    lo, hi = -100.0 * wheelbase, 100.0 * wheelbase

    def f(p):
        return _moment(p, wheelbase, half_contact_distance, mu_q, lateral)

    if f(lo) * f(hi) > 0.0:
        raise ValueError(f"no free-running position for H = {lateral:g} N with mu Q = "
                         f"{mu_q:g} N (the yaw moments do not balance)")
    return bisect(f, lo, hi, xtol=1e-12 * wheelbase)


def chord_position_pole(wheelbase: float, radius: float, flange_clearance: float) -> float:
    """p of the chord position [m]: L / 2 + 2 sigma R / L (module docstring)."""
    return wheelbase / 2.0 + 2.0 * flange_clearance * radius / wheelbase


def rigid_bogie_curving(radius: float, wheelbase: float, half_contact_distance: float,
                        wheel_load: float, friction: float, flange_clearance: float,
                        lateral: float = 0.0) -> BogieCurving:
    """Heumann's friction-centre solution for a rigid two-axle bogie (module docstring).

    Parameters
    ----------
    radius : float
        R [m] (> 0).
    wheelbase : float
        L [m].
    half_contact_distance : float
        b [m], half the distance between the wheel-rail contact points.
    wheel_load : float
        Q [N], the same at every wheel.
    friction : float
        mu [-], sliding friction at the treads.
    flange_clearance : float
        sigma [m], the flangeway play per side (wheelset centred to flange contact).
    lateral : float
        H [N] on the frame at its centre, + towards the curve's centre.
    """
    for name, value in (("radius", radius), ("wheelbase", wheelbase),
                        ("half_contact_distance", half_contact_distance),
                        ("wheel_load", wheel_load), ("friction", friction)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} = {value!r} is not allowed; allowed: a finite value > 0")
    if not (math.isfinite(flange_clearance) and flange_clearance >= 0.0):
        raise ValueError(f"flange_clearance = {flange_clearance!r} is not allowed; allowed: >= 0")
    L, b, mu_q = float(wheelbase), float(half_contact_distance), friction * wheel_load
    p_chord = chord_position_pole(L, radius, flange_clearance)
    try:
        p_free = free_running_pole(L, b, mu_q, lateral)
    except ValueError:
        p_free = math.inf
    if p_free <= p_chord:
        p, y2, position = p_free, 0.0, "free running"
    else:
        p, position = p_chord, "chord position"
        y2 = -_moment(p, L, b, mu_q, lateral) / L
    r1, r2 = math.hypot(p, b), math.hypot(p - L, b)
    y1 = y2 + 2.0 * mu_q * (p / r1 + (p - L) / r2) - lateral
    return BogieCurving(position, p, y1, y2, p / radius, y1 - mu_q * p / r1, float(wheel_load))
