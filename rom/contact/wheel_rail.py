"""Wheel-rail contact: Hertz normal force, Kalker creep with saturation, flange contact.

Contact laws (per wheel)
------------------------
* Normal force, nonlinear Hertz with loss of contact (Zhai 2020, *Vehicle-Track Coupled
  Dynamics*, eq. (2.60); docs/theory/dynamics.md)::

      N = (delta / G)^(3/2) for delta > 0, else 0,   G = 4.57 R^-0.149 x 1e-8  m/N^(2/3)

  with delta the normal compression [m] and R the wheel radius [m]. This G is Zhai's value
  for a conical tread, consistent with the conical-tread (constant conicity) geometry used
  here; for a worn (LM) tread Zhai gives G = 3.86 R^-0.115 x 1e-8.
* Creep forces, Kalker's linear theory (Kalker 1967; Garg & Dukkipati, *Dynamics of Railway
  Vehicle Systems*, 1984, ch. 5) on the wheel::

      F_x = -f11 xi_x,   F_y = -f22 xi_y - f23 xi_sp,   M_z = f23 xi_y - f33 xi_sp

  with f_ij from the Hertz ellipse and Kalker's table at a reference load N_0
  (rackdyn.rom.contact.kalker), scaled to the actual normal load N of the wheel at every step
  with the exponents of ab ~ N^(2/3): f11, f22 ~ (N/N_0)^(2/3), f23 ~ N/N_0,
  f33 ~ (N/N_0)^(4/3). The shape a/b does not depend on N, so this scaling is exact within
  Hertz theory and N_0 is only where the table is read (the static level-track wheel load).
* Saturation after Shen, Hedrick & Elkins (1983, Proc. 8th IAVSD Symposium), i.e. the
  Johnson-Vermeulen cubic applied to the resultant of the linear forces::

      beta = |F_lin| / (mu N);   eps = 1 - beta/3 + beta^2/27 (beta <= 3),   eps = 1/beta (beta > 3)

  and (F_x, F_y, M_z) = eps (F_x, F_y, M_z)_lin, so that the resultant never exceeds mu N.
* Creep-force relaxation (non-steady rolling contact): the longitudinal and lateral forces
  follow the saturated steady-state values with the first-order lag
  tau dF/dt + F = F_ss, tau = l / v, l = case ``track.creep_relaxation_length`` (5 mm by
  default, of the order of the contact-patch half-length; the force builds up over about one
  contact length of rolling, e.g. Knothe & Gross-Thebing 1986). Why: with the lumped
  wheelset spin inertia (67 kg m^2) the instantaneous law is a damper with a decay rate
  2 f11 (1/m + R^2/I) / v ~ 9e3 1/s at 30 km/h (3e4 1/s at 10 km/h), which no explicit step
  near 1e-4 s can follow; with the lag the same element is a tangential contact spring f/l
  (about 4e3 rad/s, independent of speed) whose explicit limit is well above the mesh and
  track limits. The lag matters little below ~100 Hz (omega tau < 0.4 at 30 km/h).
* Flange contact: a linear spring k_fl beyond the flange clearance c, one-sided per wheel
  (the left wheel's flange touches the left rail when the wheelset moves left)::

      F_fl = k_fl max(s y_rel - c, 0) s,   s = +1 left, -1 right

  is the lateral component of the flange's normal force (force on the rail, +y; the
  wheelset gets -F_fl). That normal force acts at the flange angle delta_f (case
  ``track.flange_angle``, 70 deg typical), so it also presses the rail down and lifts the
  wheel by |F_fl| cot(delta_f) (rackdyn.rom.dynamics.system puts this vertical component on
  the wheel and the rail; Q/P counts it in P, rackdyn.rom.analysis.running_safety).

Compiled laws
-------------
Each law is one small ``numba.njit(cache=True)`` function of scalars (:func:`hertz_force`,
:func:`saturation_factor`, :func:`creep_forces`, :func:`flange_force`; the loop calls the
forms that share the Hertz square root, :func:`hertz_force_and_cube_root` and
:func:`creep_forces_at`, which the first two call in turn); the compiled time
loop, the static equilibrium and the linearisation (all through
rackdyn.rom.dynamics.compiled) and the tests call these same functions, so a test of a law
reaches the simulation.

Contact geometry (linearised, conical tread of conicity lambda)
---------------------------------------------------------------
Contact points at (0, s b, -R) from the wheelset centre, b half the contact distance
(:data:`RAIL_HEAD_WIDTH_M`). Lateral displacement of the wheel relative to its rail
y_rel = y_w + R phi_w - y_rail - y_irr (y_irr the rail's lateral irregularity); rolling
radius R_s = R + s lambda y_rel; the contact point height z_w + s b phi_w - s lambda y_rel;
normal compression delta = z_rail + z_irr - (contact point height). Creepages (slip velocity
of the wheel material at the contact over v; Garg & Dukkipati ch. 5)::

    xi_x = (dx_w - R dbeta_w - s b dpsi_w) / v - s lambda y_rel / R
    xi_y = (dy_w + R dphi_w) / v - psi_w
    xi_sp = dpsi_w / v - s lambda / R

The rail's lateral velocity is left out of xi_y on the lumped track (with the 25 kg lumped
rail the creep damper would have a decay rate f22/(v m_r) ~ 4e4 1/s); the rail still takes
the reaction of every lateral force. On the flexible track the rail's lateral motion at the
contact enters the lag as the displacement increment (f22 / l) (N/N_0)^(2/3) dy_r per step
(rackdyn.rom.dynamics.compiled_flexible.rail_creep_share): without it the lateral creep force
is a circulatory pair that grew a 640 Hz wheel-load oscillation at low speed
(docs/theory/flexible_track.md, "The rail's share of the lateral creep force").

The normal force's lateral component -s lambda N follows from the virtual work of N on the
compression (the rows of the kinematics are the generalised-force columns).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.contact.kalker import CreepCoefficients, creep_coefficients

__all__ = [
    "RAIL_HEAD_WIDTH_M",
    "SATURATION_CUBIC",
    "WheelRailParameters",
    "creep_forces",
    "creep_forces_at",
    "flange_force",
    "hertz_constant",
    "hertz_force",
    "hertz_force_and_cube_root",
    "hertz_stiffness",
    "saturation_factor",
    "wheel_rail_parameters",
]

RAIL_HEAD_WIDTH_M = 0.06
"""Contact distance = gauge + rail head width [m] (contact at the head centre line: 1.06 m for
metre gauge). Kept here rather than as a case field ``track.contact_distance_m``: the contact
distance is the only use of the case's ``gauge_m``, so a separate contact-distance key would
duplicate the gauge and go stale when only one of the two is changed."""

SATURATION_CUBIC = 27.0
"""The 27 of Shen-Hedrick-Elkins' cubic 1 - beta/3 + beta^2/27 = (27 - 9 beta + beta^2)/27."""

_TINY_FORCE = 1e-6  # N, guards 0/0 in the saturation of an unloaded wheel


def hertz_constant(radius: float) -> float:
    """Hertz contact constant G [m/N^(2/3)] of a conical tread (Zhai 2020, eq. (2.60)).

    Parameters
    ----------
    radius : float
        Wheel rolling radius R [m], > 0.

    Returns
    -------
    float
        G = 4.57 R^-0.149 x 1e-8.
    """
    r = float(radius)
    if not (math.isfinite(r) and r > 0.0):
        raise ValueError(f"radius={radius!r} is not allowed; allowed: a finite radius > 0 m")
    return 4.57e-8 * r**-0.149


@njit(cache=True)
def hertz_force(compression: float, g: float) -> float:
    """Hertz normal force N = (max(delta, 0) / G)^(3/2) [N] of a compression delta [m].

    G [m/N^(2/3)] from :func:`hertz_constant` (Zhai 2020, eq. (2.60)). Compiled scalar law
    (:func:`hertz_force_and_cube_root` without the cube root).
    """
    return hertz_force_and_cube_root(compression, g)[0]


@njit(cache=True, inline="always")
def hertz_force_and_cube_root(compression: float, g: float):
    """(N, N^(1/3)) [N, N^(1/3)] of :func:`hertz_force`: the one Hertz law.

    N^(1/3) = sqrt(delta / G) comes with N = (delta / G)^(3/2) for the price of the square
    root N needs anyway. The time loop scales the creep coefficients with (N/N_0)^(1/3)
    (:func:`creep_forces_at`): from this root it needs no cube root per wheel, which was
    half the cost of the contact laws (0.31 against 0.16 us per step for the 8
    wheels and 2 pinions, profiled in isolation).
    """
    if compression <= 0.0:
        return 0.0, 0.0
    d = compression / g
    root = math.sqrt(d)
    return d * root, root


def hertz_stiffness(load, g: float) -> np.ndarray:
    """Tangent stiffness dN/d delta = 1.5 N^(1/3) / G [N/m] at the normal load N [N]."""
    return 1.5 * np.cbrt(np.maximum(np.asarray(load, float), 0.0)) / g


@njit(cache=True)
def saturation_factor(resultant: float, limit: float) -> float:
    """Shen-Hedrick-Elkins factor eps = F_sat / F_lin for a linear resultant F_lin [N].

    Parameters
    ----------
    resultant : float
        |F_lin| = hypot(F_x, F_y) of the linear creep forces [N].
    limit : float
        mu N [N].

    Returns
    -------
    float
        eps = 1 - beta/3 + beta^2/27 for beta = F_lin / (mu N) <= 3, 1/beta beyond (the
        cubic reaches mu N at beta = 3 with zero slope). Shen, Hedrick & Elkins (1983),
        Proc. 8th IAVSD Symposium; the Johnson-Vermeulen cubic.
    """
    beta = resultant / (limit + _TINY_FORCE)
    if beta >= 3.0:
        return 3.0 * (SATURATION_CUBIC - 18.0) / (SATURATION_CUBIC * beta)
    return (SATURATION_CUBIC - 9.0 * beta + beta * beta) / SATURATION_CUBIC


@njit(cache=True)
def saturation_tangent(saturated: float, limit: float) -> float:
    """Tangent dF_sat / dF_lin [-] of :func:`saturation_factor`'s law along the resultant, from
    the saturated resultant F_sat [N] and the limit mu N [N].

    F_sat = eps F_lin = mu N (beta - beta^2/3 + beta^3/27) = mu N (1 - (1 - beta/3)^3) for
    beta <= 3 (Shen, Hedrick & Elkins 1983), so dF_sat/dF_lin = (1 - beta/3)^2
    = (1 - F_sat / (mu N))^(2/3): 1 without load, 0 at full saturation and beyond. The
    contact's tangential stiffness to a further slip along the resultant, as the creep law
    has it (the rail's share of the lateral creep force, rackdyn.rom.dynamics.
    compiled_flexible.rail_creep_share).
    """
    root = np.cbrt(saturation_rest(saturated, limit))
    return root * root


@njit(cache=True, inline="always")
def saturation_rest(saturated: float, limit: float) -> float:
    """(1 - beta/3)^3 = 1 - F_sat / (mu N) [-], at least 0: the cube of the square root of
    :func:`saturation_tangent` (Shen, Hedrick & Elkins 1983), from the saturated resultant
    F_sat [N] and the limit mu N [N]; for a caller that takes the cube root of a product
    (rackdyn.rom.dynamics.compiled_flexible.rail_creep_share: one cube root instead of two)."""
    return max(1.0 - saturated / (limit + _TINY_FORCE), 0.0)


@njit(cache=True)
def creep_forces(xi_x: float, xi_y: float, xi_sp: float, normal: float, reference_load: float,
                 f11: float, f22: float, f23: float, f33: float, friction: float):
    """Saturated creep forces (F_x, F_y, M_z) [N, N, N m] on one wheel (compiled scalar law).

    Parameters
    ----------
    xi_x, xi_y, xi_sp : float
        Creepages [-, -] and spin [1/m].
    normal : float
        Normal load N [N] (0: no contact, no force).
    reference_load : float
        N_0 [N] at which f11..f33 hold.
    f11, f22, f23, f33 : float
        Kalker's coefficients at N_0 [N, N, N m, N m^2] (rackdyn.rom.contact.kalker).
    friction : float
        mu [-].

    Returns
    -------
    (float, float, float)
        Kalker linear forces with f11, f22 scaled by (N/N_0)^(2/3), f23 by N/N_0 and f33 by
        (N/N_0)^(4/3), then all three by :func:`saturation_factor` of hypot(F_x, F_y) and
        mu N (Shen-Hedrick-Elkins): :func:`creep_forces_at` with (N/N_0)^(1/3) = cbrt(N/N_0).
    """
    if normal <= 0.0:
        return 0.0, 0.0, 0.0
    return creep_forces_at(xi_x, xi_y, xi_sp, normal, np.cbrt(normal / reference_load),
                           f11, f22, f23, f33, friction)


@njit(cache=True, inline="always")
def creep_forces_at(xi_x: float, xi_y: float, xi_sp: float, normal: float, load_root: float,
                    f11: float, f22: float, f23: float, f33: float, friction: float):
    """:func:`creep_forces` given load_root = (N/N_0)^(1/3) [-] beside N [N]: the one creep law.

    The time loop takes the root from the Hertz law (:func:`hertz_force_and_cube_root`,
    root / N_0^(1/3)) instead of a cube root per wheel and step.
    """
    if normal <= 0.0:
        return 0.0, 0.0, 0.0
    r23 = load_root * load_root
    r1 = r23 * load_root
    fx = -f11 * r23 * xi_x
    fy = -f22 * r23 * xi_y - f23 * r1 * xi_sp
    mz = f23 * r1 * xi_y - f33 * r23 * r23 * xi_sp
    eps = saturation_factor(math.sqrt(fx * fx + fy * fy), friction * normal)
    return eps * fx, eps * fy, eps * mz


@njit(cache=True)
def flange_force(lateral: float, side: float, clearance: float, stiffness: float) -> float:
    """Flange contact force on the rail [N, +y] of a wheel at lateral offset y_rel [m].

    Parameters
    ----------
    lateral : float
        y_rel of the wheel against its rail [m].
    side : float
        +1 for a left wheel, -1 for a right wheel.
    clearance : float
        Flange clearance c [m] (each side).
    stiffness : float
        Flange contact stiffness k_fl [N/m] (lateral).

    Returns
    -------
    float
        k_fl s max(s y_rel - c, 0): one-sided, the lateral component of the flange force.
    """
    gap = side * lateral - clearance
    if gap <= 0.0:
        return 0.0
    return stiffness * side * gap


@dataclass(frozen=True)
class WheelRailParameters:
    """Wheel-rail contact data of a case (SI).

    Attributes
    ----------
    radius : float
        Nominal rolling radius R [m].
    half_contact_distance : float
        b [m] = (gauge + rail head width) / 2.
    conicity : float
        Tread conicity lambda [-].
    hertz_g : float
        G [m/N^(2/3)].
    reference_load : float
        N_0 = m g / 8 [N], static wheel load on level track (where Kalker's table is read).
    reference_compression : float
        delta_0 = G N_0^(2/3) [m].
    creep : rackdyn.rom.contact.kalker.CreepCoefficients
        f11, f22, f23, f33 at N_0 from the Hertz ellipse (case radii) and Kalker's table.
    friction : float
        mu [-].
    flange_clearance, flange_stiffness : float
        c [m], k_fl [N/m].
    flange_angle : float
        delta_f [rad].
    relaxation_length : float
        l [m] (case ``track.creep_relaxation_length``).
    """

    radius: float
    half_contact_distance: float
    conicity: float
    hertz_g: float
    reference_load: float
    reference_compression: float
    creep: CreepCoefficients
    friction: float
    flange_clearance: float
    flange_stiffness: float
    flange_angle: float
    relaxation_length: float

    def static_hertz_stiffness(self) -> float:
        """Hertz tangent stiffness at N_0 [N/m]."""
        return float(hertz_stiffness(self.reference_load, self.hertz_g))


def wheel_rail_parameters(case: Case, total_mass: float) -> WheelRailParameters:
    """Contact data of a case for a vehicle of total mass [kg] on 8 wheels.

    The creep coefficients come from the case's radii (``vehicle.wheel_radius``,
    ``track.wheel_profile_radius``, ``track.rail_profile_radius``) and material (wheel and
    rail steel taken as the case's ``material``: E, nu) at N_0 = m g / 8.
    """
    t, r = case.track, case.vehicle.wheel_radius
    g = hertz_constant(r)
    n0 = total_mass * GRAVITY / 8.0
    coeff = creep_coefficients(n0, r, t.wheel_profile_radius, t.rail_profile_radius,
                               case.material.youngs_modulus, case.material.poisson_ratio)
    return WheelRailParameters(
        radius=r,
        half_contact_distance=(t.gauge + RAIL_HEAD_WIDTH_M) / 2.0,
        conicity=t.tread_conicity,
        hertz_g=g,
        reference_load=n0,
        reference_compression=g * n0 ** (2.0 / 3.0),
        creep=coeff,
        friction=t.friction_coefficient,
        flange_clearance=t.flange_clearance,
        flange_stiffness=t.flange_stiffness,
        flange_angle=t.flange_angle,
        relaxation_length=t.creep_relaxation_length,
    )


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
