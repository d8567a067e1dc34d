"""Wheel-rail contact: Hertz normal force, Kalker creep with saturation, flange contact.

Contact laws (per wheel)
------------------------
* Normal force, nonlinear Hertz with loss of contact (Zhai 2020, *Vehicle-Track Coupled
  Dynamics*, eq. (2.60); SPEC section 4)::

      N = (delta / G)^(3/2) for delta > 0, else 0,   G = 4.57 R^-0.149 x 1e-8  m/N^(2/3)

  with delta the normal compression [m] and R the wheel radius [m]. This G is Zhai's value
  for a conical tread, consistent with the conical-tread (constant conicity) geometry used
  here; for a worn (LM) tread Zhai gives G = 3.86 R^-0.115 x 1e-8.
* Creep forces, Kalker's linear theory (Kalker 1967; Garg & Dukkipati, *Dynamics of Railway
  Vehicle Systems*, 1984, eq. 5.x) on the wheel::

      F_x = -f11 xi_x,   F_y = -f22 xi_y - f23 xi_sp,   M_z = f23 xi_y - f33 xi_sp

  with coefficients scaled by (N / N_0)^(2/3) (they are proportional to the contact area
  ab ~ N^(2/3); N_0 the static wheel load on level track, for which the case coefficients
  are given). Hertz gives (N / N_0)^(2/3) = delta / delta_0 directly.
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

  (force on the rail, +y; the wheelset gets -F_fl).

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

The rail's lateral velocity is left out of xi_y (with the 25 kg lumped rail the creep damper
would have a decay rate f22/(v m_r) ~ 4e4 1/s); the rail still takes the reaction of every
lateral force. The normal force's lateral component -s lambda N follows from the virtual work
of N on the compression (the rows of the kinematics are the generalised-force columns).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.rom.vehicle.bodies import GRAVITY

__all__ = [
    "RAIL_HEAD_WIDTH_M",
    "WheelRailParameters",
    "creep_forces",
    "flange_force",
    "hertz_constant",
    "hertz_force",
    "hertz_stiffness",
    "kalker_matrix",
    "saturation_factor",
    "wheel_rail_parameters",
]

RAIL_HEAD_WIDTH_M = 0.06
"""Contact distance = gauge + rail head width [m] (contact at the head centre line: 1.06 m for
metre gauge). Kept here rather than as a case field ``track.contact_distance_m``: the contact
distance is the only use of the case's ``gauge_m``, so a separate contact-distance key would
duplicate the gauge and go stale when only one of the two is changed."""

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


def hertz_force(compression, g: float) -> np.ndarray:
    """Hertz normal force N = (max(delta, 0) / G)^(3/2) [N] of compressions delta [m]."""
    d = np.maximum(np.asarray(compression, float), 0.0)
    return d * np.sqrt(d) * g**-1.5


def hertz_stiffness(load, g: float) -> np.ndarray:
    """Tangent stiffness dN/d delta = 1.5 N^(1/3) / G [N/m] at the normal load N [N]."""
    return 1.5 * np.cbrt(np.maximum(np.asarray(load, float), 0.0)) / g


def kalker_matrix(f11: float, f22: float, f23: float, f33: float) -> np.ndarray:
    """Matrix K with (F_x, F_y, M_z) = K (xi_x, xi_y, xi_sp) (Kalker linear theory).

    Parameters
    ----------
    f11, f22 : float
        Longitudinal and lateral creep coefficients [N].
    f23 : float
        Lateral/spin coefficient [N m].
    f33 : float
        Spin coefficient [N m^2].
    """
    return np.array([[-f11, 0.0, 0.0], [0.0, -f22, -f23], [0.0, f23, -f33]])


def saturation_factor(resultant, limit) -> np.ndarray:
    """Shen-Hedrick-Elkins factor eps = F_sat / F_lin for a linear resultant F_lin [N].

    Parameters
    ----------
    resultant : array_like
        |F_lin| = hypot(F_x, F_y) of the linear creep forces [N].
    limit : array_like
        mu N [N].

    Returns
    -------
    numpy.ndarray
        eps = 1 - beta/3 + beta^2/27 for beta = F_lin / (mu N) <= 3, 1/beta beyond (the
        cubic reaches mu N at beta = 3 with zero slope).
    """
    beta = np.asarray(resultant, float) / (np.asarray(limit, float) + _TINY_FORCE)
    bc = np.minimum(beta, 3.0)
    return ((bc * (1.0 / 27.0) - 1.0 / 3.0) * bc + 1.0) * (3.0 / np.maximum(beta, 3.0))


def creep_forces(creepage, load_scale, kalker, limit) -> np.ndarray:
    """Saturated creep forces (F_x, F_y, M_z) [N, N, N m] of each wheel.

    Parameters
    ----------
    creepage : array_like, shape (..., 3)
        (xi_x, xi_y, xi_sp) [-, -, 1/m].
    load_scale : array_like, shape (...)
        (N / N_0)^(2/3) [-].
    kalker : numpy.ndarray, shape (3, 3)
        :func:`kalker_matrix` at N_0.
    limit : array_like, shape (...)
        mu N [N].

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    lin = (np.asarray(creepage, float) @ kalker.T) * np.asarray(load_scale, float)[..., None]
    eps = saturation_factor(np.hypot(lin[..., 0], lin[..., 1]), limit)
    return lin * eps[..., None]


def flange_force(lateral, side, clearance: float, stiffness: float) -> np.ndarray:
    """Flange contact force on the rail [N, +y] of wheels at lateral offsets y_rel [m].

    Parameters
    ----------
    lateral : array_like
        y_rel of each wheel against its rail [m].
    side : array_like
        +1 for a left wheel, -1 for a right wheel.
    clearance : float
        Flange clearance c [m] (each side).
    stiffness : float
        Flange contact stiffness k_fl [N/m].
    """
    s = np.asarray(side, float)
    return stiffness * s * np.maximum(s * np.asarray(lateral, float) - clearance, 0.0)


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
        N_0 = m g / 8 [N], static wheel load on level track (creep coefficients given there).
    reference_compression : float
        delta_0 = G N_0^(2/3) [m].
    kalker : numpy.ndarray
        (3, 3) linear creep matrix at N_0.
    friction : float
        mu [-].
    flange_clearance, flange_stiffness : float
        c [m], k_fl [N/m].
    relaxation_length : float
        l [m] (case ``track.creep_relaxation_length``).
    """

    radius: float
    half_contact_distance: float
    conicity: float
    hertz_g: float
    reference_load: float
    reference_compression: float
    kalker: np.ndarray
    friction: float
    flange_clearance: float
    flange_stiffness: float
    relaxation_length: float

    def static_hertz_stiffness(self) -> float:
        """Hertz tangent stiffness at N_0 [N/m]."""
        return float(hertz_stiffness(self.reference_load, self.hertz_g))


def wheel_rail_parameters(case: Case, total_mass: float) -> WheelRailParameters:
    """Contact data of a case for a vehicle of total mass [kg] on 8 wheels."""
    t, r = case.track, case.vehicle.wheel_radius
    g = hertz_constant(r)
    n0 = total_mass * GRAVITY / 8.0
    return WheelRailParameters(
        radius=r,
        half_contact_distance=(t.gauge + RAIL_HEAD_WIDTH_M) / 2.0,
        conicity=t.tread_conicity,
        hertz_g=g,
        reference_load=n0,
        reference_compression=g * n0 ** (2.0 / 3.0),
        kalker=kalker_matrix(t.creep_longitudinal, t.creep_lateral, t.creep_spin_lateral,
                             t.creep_spin),
        friction=t.friction_coefficient,
        flange_clearance=t.flange_clearance,
        flange_stiffness=t.flange_stiffness,
        relaxation_length=t.creep_relaxation_length,
    )
