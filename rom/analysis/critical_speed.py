"""The critical (hunting) speed of the linear model on tangent track.

The lowest speed at which an eigenvalue of the linearisation about the static equilibrium
(rackdyn.rom.dynamics.equilibrium, flange springs inactive, the mesh a constant spring) whose
mode is mostly wheelset or bogie lateral/yaw motion (more than half of its modal share,
rackdyn.rom.dynamics.modal) has Re p > 0: the linear stability limit of the wheelsets' kinematic
oscillation (Wickens, *Fundamentals of Rail Vehicle Dynamics*, 2003, ch. 4). Found by
bisection, to a relative tolerance, between the last stable and the first unstable point of
a speed grid (10 to 400 km/h).
"""

from __future__ import annotations

import math

import numpy as np
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.equilibrium import linearise, static_equilibrium
from rackdyn.rom.dynamics.modal import modal_analysis
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

__all__ = ["critical_speed"]

#: DOF name endings of the lateral motion (of wheelsets and bogies).
_LATERAL = (".y", ".yaw")


def _least_damped_lateral(case, grade: float, speed: float, k_mesh: float):
    sys = build_system(case, grade, speed, k_mesh)
    k_fast = tabulate_stiffness(StiffnessTable.constant(k_mesh))
    # the channel offsets on smooth track at the reference position 0 (the pinions at their
    # rack positions, the reference motion's channels set): the steady state's statics
    eq = static_equilibrium(sys, k_fast, sys.smooth_offset())
    modes = modal_analysis(linearise(sys, k_fast, eq), sys.mass, sys.dof_names)
    names = np.array(sys.dof_names)
    lateral = np.array([any(n.endswith(s) for s in _LATERAL) and n.startswith(("wheelset",
                                                                                 "bogie"))
                        for n in names])
    share = modes.shares[:, lateral].sum(axis=1)
    osc = (modes.eigenvalues.imag > 0.0) & (share > 0.5)
    if not np.any(osc):
        return -math.inf, math.nan
    growth = modes.eigenvalues.real[osc]
    k = int(np.argmax(growth))
    return float(growth[k]), float(modes.eigenvalues.imag[osc][k] / (2.0 * math.pi))


def critical_speed(case, grade: float, k_mesh: float, v_max: float = 400 / 3.6,
                   rel_tol: float = 0.01) -> tuple[float, float]:
    """Lowest speed [m/s] with an unstable lateral mode, and its frequency [Hz].

    ``grade`` tan(theta) [-]; ``k_mesh`` the mesh stiffness [N/m] (a constant spring);
    ``v_max`` the top of the speed grid [m/s]; ``rel_tol`` the bisection's relative width.
    (inf, nan) if every lateral mode is damped up to ``v_max`` (module docstring).
    """
    grid = np.array([10, 20, 35, 50, 70, 100, 140, 200, 250, 300, 400]) / 3.6
    grid = grid[grid <= v_max]
    prev = None
    for v in grid:
        rate, freq = _least_damped_lateral(case, grade, float(v), k_mesh)
        if rate > 0.0:
            lo = prev if prev is not None else 0.5 * v
            hi = v
            while hi - lo > rel_tol * hi:
                mid = 0.5 * (lo + hi)
                r_mid, f_mid = _least_damped_lateral(case, grade, mid, k_mesh)
                if r_mid > 0.0:
                    hi, freq = mid, f_mid
                else:
                    lo = mid
            return hi, freq
        prev = float(v)
    return math.inf, math.nan
