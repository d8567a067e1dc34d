"""Static equilibrium on the grade and the linearisation about it.

Static (steady) equilibrium
---------------------------
At the set speed on smooth track the vehicle is at rest in the moving frame, except that each
wheelset may spin at a constant rate perturbation (the rolling radii change a little with the
static rail spread, so the spin that makes the creep forces vanish is not exactly v/R). The
unknowns are therefore: all displacements except the four wheelset spin angles (cyclic
coordinates, no stiffness), the four spin-rate perturbations, and the 16 creep-force states.
The equations: every generalised force balances (q'' = 0, including the spin equations) and
the creep states equal their steady values (F_c' = 0).

Solution: Newton's method on the full nonlinear model (Hertz contact, mesh with k_m at the
start position, creep with saturation), the Jacobian by central differences evaluated in one
batched kernel call (rackdyn.rom.dynamics.system.BatchKernel: each perturbed state is one batch
row). Start:
every wheel compressed to the Hertz deflection of the static wheel load delta_0 and each mesh
to its static deflection, so that the first Newton step is the linear static solution with the
contact linearised at the nominal load; a backtracking line search keeps the residual falling.
Converged when the largest force residual is below 1e-6 of the static wheel load.

Linearisation
-------------
The first-order system z' = L z with z = [q, q', F_c], by central differences of the same
kernel about the equilibrium: the Hertz and mesh springs enter with their tangent stiffness
at the static loads, the creep forces with their Kalker coefficients at the static loads, the
flange springs with zero stiffness (inside the clearance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rackdyn.rom.dynamics.system import N_CREEP, BatchKernel, CoupledSystem

__all__ = ["Equilibrium", "linearise", "spin_dofs", "static_equilibrium"]

_TOL_RELATIVE = 1e-6
_MAX_ITER = 40


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The static state of one operating point.

    Attributes
    ----------
    state : numpy.ndarray (layout.size,)
        Full state row (q, q', F_c and everything the kernel derives from them).
    offset : numpy.ndarray (nq,)
        Channel offsets the equilibrium was solved with.
    iterations : int
        Newton iterations used.
    residual : float
        Largest force residual [N or N m].
    """

    state: np.ndarray
    offset: np.ndarray
    iterations: int
    residual: float


def spin_dofs(system: CoupledSystem) -> np.ndarray:
    """Indices of the four wheelset spin (pitch) DOFs."""
    return np.array([system.dof(f"wheelset_{j}.pitch") for j in range(1, 5)])


def _unknown_map(system: CoupledSystem):
    lay = system.layout
    spins = spin_dofs(system)
    disp = np.setdiff1d(np.arange(lay.n), spins)
    # positions in the state row of the unknowns: displacements, spin rates, creep states
    where = np.concatenate([lay.X.start + disp, lay.V.start + spins,
                            np.arange(lay.FC.start, lay.FC.stop)])
    return where


def _residual(system: CoupledSystem, state: np.ndarray) -> np.ndarray:
    """Residual rows (batch, n + 16): M q'' [N, N m] and tau F_c' = F_ss - F_c [N]."""
    lay = system.layout
    force = state[:, lay.A] * system.mass
    creep = state[:, lay.DFC] / system.relaxation_rate
    return np.hstack([force, creep])


def _initial_state(system: CoupledSystem, stiffness, offset: np.ndarray) -> np.ndarray:
    lay, con = system.layout, system.contact
    state = np.zeros(lay.size)
    for w in range(8):
        state[lay.X.start + system.dof(f"rail_{w // 2 + 1}_{('left', 'right')[w % 2]}.z")] = (
            con.reference_compression
        )
    x_pin = offset[lay.MX]
    k = np.asarray(stiffness(x_pin[None, :]), float).ravel()
    for j, pin in enumerate(system.vehicle.pinions):
        ca = np.cos(pin.pressure_angle)
        normal = system.controller.tangential_force / ca
        # the mesh compressed by its static force, net of any offset of the transmission error
        # (e.g. the flexible rack's static displacement, rackdyn.rom.dynamics.flexible_coupling)
        state[lay.X.start + system.vehicle.pinion_dof(j)] = (
            (normal / k[j] - offset[lay.MD][j]) / (pin.pitch_radius * ca))
    return state


def static_equilibrium(system: CoupledSystem, stiffness, offset) -> Equilibrium:
    """Solve the static equilibrium of one operating point (see the module docstring).

    Parameters
    ----------
    system : CoupledSystem
    stiffness : callable
        k(x) [N/m] (rackdyn.rom.contact.mesh_force.tabulate_stiffness).
    offset : array_like (nq,)
        Channel offsets at the start time (smooth track: the constant offsets and the
        pinions' rack positions).

    Returns
    -------
    Equilibrium

    Raises
    ------
    RuntimeError
        If Newton's method does not converge (the message gives the residual).
    """
    lay = system.layout
    off = np.asarray(offset, float)
    where = _unknown_map(system)
    m = where.size
    single = BatchKernel([system], stiffness)
    kernel = BatchKernel([system] * (2 * m + 1), single.stiffness)
    state = _initial_state(system, single.stiffness, off)
    tol = _TOL_RELATIVE * system.contact.reference_load
    scale = np.where(where < lay.V.start, 1e-9, 1e-7)
    scale[where >= lay.FC.start] = 1e-3

    def evaluate(row):
        st = row[None, :].copy()
        single.evaluate(st, off[None, :])
        return st, _residual(system, st)[0]

    current, res = evaluate(state)
    for iteration in range(1, _MAX_ITER + 1):
        err = float(np.max(np.abs(res)))
        if err < tol:
            return Equilibrium(current[0], off, iteration - 1, err)
        block = np.repeat(current[:1], 2 * m + 1, axis=0)
        idx = np.arange(m)
        block[1 + idx, where] += scale
        block[1 + m + idx, where] -= scale
        kernel.evaluate(block, np.broadcast_to(off, (2 * m + 1, off.size)))
        r_all = _residual(system, block)
        jac = (r_all[1 : 1 + m] - r_all[1 + m :]).T / (2.0 * scale)
        try:
            step = -np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            step = -np.linalg.lstsq(jac, res, rcond=None)[0]
        alpha = 1.0
        for _ in range(30):
            trial = current[0].copy()
            trial[where] += alpha * step
            cand, cand_res = evaluate(trial)
            if np.max(np.abs(cand_res)) < err:
                break
            alpha *= 0.5
        current, res = cand, cand_res
    raise RuntimeError(
        f"static equilibrium did not converge in {_MAX_ITER} Newton iterations (largest "
        f"residual {float(np.max(np.abs(res))):.4g} against the tolerance {tol:.3g}); check "
        f"grade={system.grade!r} and the stiffness"
    )


def linearise(system: CoupledSystem, stiffness, equilibrium: Equilibrium) -> np.ndarray:
    """First-order system matrix L (z' = L z, z = [q, q', F_c]) about an equilibrium.

    Parameters
    ----------
    system : CoupledSystem
    stiffness : callable
        k(x) [N/m] used for the mesh (pass a constant one for a bound at k_max).
    equilibrium : Equilibrium

    Returns
    -------
    numpy.ndarray, shape (2n + 16, 2n + 16)
        Central differences of the kernel (steps 1e-9 m or rad, 1e-7 m/s, 1e-3 N).
    """
    lay = system.layout
    n = lay.n
    size = 2 * n + N_CREEP
    # One kernel of this system, evaluated row by row: the rows are independent
    # (compiled.evaluate_batch loops over them), and a kernel of 2 size copies of the system
    # cost 0.1-0.2 s of stacking per call, more than the evaluations (profiled).
    kernel = BatchKernel([system], stiffness)
    scale = np.concatenate([np.full(n, 1e-9), np.full(n, 1e-7), np.full(N_CREEP, 1e-3)])
    block = np.repeat(equilibrium.state[None, :], 2 * size, axis=0)
    idx = np.arange(size)
    block[idx, idx] += scale
    block[size + idx, idx] -= scale
    off = equilibrium.offset[None, :]
    for i in range(2 * size):
        kernel.evaluate(block[i : i + 1], off)
    deriv = np.hstack([block[:, lay.V], block[:, lay.A], block[:, lay.DFC]])
    return ((deriv[:size] - deriv[size:]) / (2.0 * scale[:, None])).T
