"""Longitudinal ballast resistance under the brake force: UIC 774-3's elastic-plastic law.

The law (UIC Code 774-3, *Track/bridge interaction: recommendations for calculations*, 2001)
----------------------------------------------------------------------------------------
UIC 774-3 gives the longitudinal resistance of ballasted track per unit length of track as a
function of the displacement u: elastic up to u0 = 2 mm, then constant at r (20 kN/m for
unloaded track in good condition, 12 kN/m poorly maintained, 60 kN/m under a vehicle's load).
Per sleeper of spacing s (0.6 m in the default case) that is an elastic-perfectly plastic
element (Prandtl's, or a Jenkin element: a spring in series with a friction slider) of
yield force F_y = r s and elastic stiffness k_e = F_y / u0::

    R = k_e (u - u_p),  |R| <= F_y;  u_p moves so that |R| = F_y while the sleeper slides

with the irreversible displacement u_p as the sleeper's state (return mapping, exact for
perfect plasticity: Simo & Hughes, *Computational Inelasticity*, 1998, ch. 1). R is the
force of the sleeper on the ballast (+x forward, rackdyn.rom.track.flexible); the sleeper gets
-R. The ballast's viscous damping (``sleeper_longitudinal_damping``) stays linear beside it.
A cycle beyond u0 and back to zero load leaves u_p = u_max - u0 (the irreversible sleeper
displacement a field test measures after a stop).

Choice: where the law acts
--------------------------
UIC 774-3's law is stated for the rail relative to the ground, fastening included. On a rack
line the rack pushes the sleepers directly through the rack fasteners, and the rails are held
through their own (elastic) fastenings; what slides is the sleeper in the ballast. The law
therefore acts between each sleeper's longitudinal DOF and the ground, with UIC's parameters
(u0 at the sleeper). With the default case's values its elastic stiffness is the flexible
track's linear sleeper spring (60 kN/m x 0.6 m / 2 mm = 18 MN/m), so below the limit the
track is today's. The rail's displacement adds the fastening's F / k_fx (0.6 mm at the yield
force of a loaded sleeper with two 30 MN/m seats).

How the time loop uses it (rackdyn.rom.track.flexible's sleeper DOFs)
---------------------------------------------------------------------
1. Build the track with the linear ballast spring removed (``sleeper_kx = 0`` in its
   parameters; the damping ``sleeper_cx`` stays in C).
2. Keep one u_p per sleeper of the window (array, n_sleepers), zero at the start (a track at
   rest, no earlier slip).
3. Every step: u = q[sleeper_dof(s, 3)] for all sleepers; :func:`ballast_forces` writes R and
   updates u_p in place; add -R to the sleepers' generalised forces.
4. When the window moves by k segments, move u_p with ``shift_state(u_p, k, segment_bays)``
   (the new sleepers ahead start at u_p = 0).
5. Statics and the stable time step are those of the elastic track (the law's tangent is k_e
   or 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case

__all__ = [
    "BallastLaw",
    "SleeperResponse",
    "ballast_forces",
    "ballast_law",
    "elastic_plastic_force",
    "single_sleeper_response",
    "uic_774_3_law",
]


@dataclass(frozen=True)
class BallastLaw:
    """Elastic-perfectly plastic longitudinal resistance of one sleeper (SI).

    Attributes
    ----------
    stiffness : float
        k_e [N/m].
    limit : float
        F_y [N] (inf: linear).
    """

    stiffness: float
    limit: float

    @property
    def elastic_limit(self) -> float:
        """u0 = F_y / k_e [m]."""
        return self.limit / self.stiffness


def uic_774_3_law(resistance_per_length: float, elastic_limit: float = 2e-3,
                  spacing: float = 0.6) -> BallastLaw:
    """Per-sleeper law of UIC 774-3 (module docstring).

    Parameters
    ----------
    resistance_per_length : float
        r [N/m of track]: 20e3 unloaded, 12e3 poorly maintained, 60e3 loaded.
    elastic_limit : float
        u0 [m] (2 mm for ballasted track).
    spacing : float
        Sleeper spacing s [m].
    """
    if not (resistance_per_length > 0 and elastic_limit > 0 and spacing > 0):
        raise ValueError(
            f"resistance_per_length={resistance_per_length!r} N/m, elastic_limit="
            f"{elastic_limit!r} m, spacing={spacing!r} m are not allowed; allowed: all > 0")
    limit = resistance_per_length * spacing
    return BallastLaw(limit / elastic_limit, limit)


def ballast_law(case: Case) -> BallastLaw:
    """The case's law per sleeper: ``track.ballast_longitudinal_law`` "linear" (the spring
    ``sleeper_longitudinal_resistance``, no limit) or "uic_774_3" (resistance per metre and
    u0 of ``[track]``, the sleeper spacing of ``[supports]``)."""
    t = case.track
    if t.ballast_longitudinal_law == "linear":
        return BallastLaw(t.sleeper_longitudinal_resistance, math.inf)
    return uic_774_3_law(t.ballast_longitudinal_resistance,
                         t.ballast_longitudinal_elastic_limit, case.supports.spacing)


@njit(cache=True)
def elastic_plastic_force(u: float, u_plastic: float, stiffness: float, limit: float):
    """Resistance R [N] and the new irreversible displacement u_p [m] (compiled).

    ``u`` the sleeper's displacement [m], ``u_plastic`` its u_p before the step [m],
    ``stiffness`` k_e [N/m], ``limit`` F_y [N] (module docstring: return mapping).
    """
    r = stiffness * (u - u_plastic)
    if r > limit:
        return limit, u - limit / stiffness
    if r < -limit:
        return -limit, u + limit / stiffness
    return r, u_plastic


@njit(cache=True)
def ballast_forces(u: np.ndarray, u_plastic: np.ndarray, stiffness: float, limit: float,
                   out: np.ndarray) -> None:
    """:func:`elastic_plastic_force` for every sleeper: R into ``out`` [N], u_p updated in
    place [m] (arrays of n_sleepers)."""
    for i in range(u.size):
        out[i], u_plastic[i] = elastic_plastic_force(u[i], u_plastic[i], stiffness, limit)


@njit(cache=True)
def _sleeper_loop(mass, damping, stiffness, limit, k_f, c_f, dt, drive, by_force):
    n = drive.size
    u = np.zeros(n)
    up = np.zeros(n)
    res = np.zeros(n)
    load = np.zeros(n)
    v = 0.0
    u_p = 0.0
    for i in range(n):
        r, u_p = elastic_plastic_force(u[i], u_p, stiffness, limit)
        if by_force:
            p = drive[i]
        else:
            w_rate = (drive[i] - drive[i - 1]) / dt if i > 0 else 0.0
            p = k_f * (drive[i] - u[i]) + c_f * (w_rate - v)
        res[i], up[i], load[i] = r, u_p, p
        if i + 1 < n:
            v += dt * (p - r - damping * v) / mass  # semi-implicit (symplectic) Euler
            u[i + 1] = u[i] + dt * v
    return u, up, res, load


@dataclass(frozen=True)
class SleeperResponse:
    """Histories of the single-sleeper model (SI), one sample per step.

    Attributes
    ----------
    time : numpy.ndarray [s]
    displacement : numpy.ndarray -- u [m]
    plastic_displacement : numpy.ndarray -- u_p [m]
    resistance : numpy.ndarray -- R of the law [N]
    load : numpy.ndarray -- the force pushing the sleeper (fastener or imposed) [N]
    """

    time: np.ndarray
    displacement: np.ndarray
    plastic_displacement: np.ndarray
    resistance: np.ndarray
    load: np.ndarray


def single_sleeper_response(law: BallastLaw, mass: float, damping: float, time_step: float,
                            *, rack_displacement=None, force=None,
                            fastener_stiffness: float = 0.0,
                            fastener_damping: float = 0.0) -> SleeperResponse:
    """One sleeper on the ballast law, pushed along the track (the law's own test bench).

    m u'' + c u' + R(u, u_p) = P, P the imposed ``force`` [N] history or the rack fastener's
    k_f (w - u) + c_f (w' - u') for an imposed ``rack_displacement`` w [m] history (one value
    per step of ``time_step`` [s]); semi-implicit Euler (stable for dt < 2 / omega,
    omega^2 = (k_e + k_f) / m).

    Parameters
    ----------
    law : BallastLaw
    mass : float
        The sleeper's mass [kg] (a whole sleeper: twice ``track.half_sleeper_mass``).
    damping : float
        Ballast damping c [N s/m] (``track.sleeper_longitudinal_damping``).
    time_step : float
        dt [s].
    rack_displacement, force : array_like
        Exactly one of them.
    fastener_stiffness, fastener_damping : float
        k_f [N/m], c_f [N s/m] (``track.rack_fastener_longitudinal_*``).
    """
    if (rack_displacement is None) == (force is None):
        raise ValueError("give exactly one of rack_displacement (m) and force (N)")
    drive = np.ascontiguousarray(force if force is not None else rack_displacement, float)
    omega = math.sqrt((law.stiffness + fastener_stiffness) / mass)
    if not 0.0 < time_step < 2.0 / omega:
        raise ValueError(f"time_step={time_step!r} s is not allowed; allowed: 0 < dt < "
                         f"{2.0 / omega:.4g} s (2 / omega of the sleeper on its springs)")
    u, up, res, load = _sleeper_loop(mass, damping, law.stiffness, law.limit,
                                     fastener_stiffness, fastener_damping, time_step, drive,
                                     force is not None)
    return SleeperResponse(time_step * np.arange(drive.size), u, up, res, load)


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
