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

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from rackdyn.rom.contact.mesh_force import static_flank_compressions
from rackdyn.rom.dynamics.kernel import BatchKernel
from rackdyn.rom.dynamics.layout import N_CREEP, TR_SIGNALS

if TYPE_CHECKING:
    from rackdyn.rom.dynamics.system import CoupledSystem

__all__ = ["Equilibrium", "linearise", "reference_lift", "reference_system",
           "spin_dofs", "static_equilibrium", "with_reference_lift"]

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
    frozen_position : bool
        True when solved with k at the pinions' nominal rack positions
        (:func:`static_equilibrium`, Notes).
    """

    state: np.ndarray
    offset: np.ndarray
    iterations: int
    residual: float
    frozen_position: bool = False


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


def _initial_state(system: CoupledSystem, stiffness, offset: np.ndarray,
                   start_open: bool = False) -> np.ndarray:
    lay, con = system.layout, system.contact
    state = np.zeros(lay.size)
    for w in range(8):
        state[lay.X.start + system.dof(f"rail_{w // 2 + 1}_{('left', 'right')[w % 2]}.z")] = (
            con.reference_compression
        )
    if start_open:  # the pinions clear of the rack (reference_system): nothing to compress
        return state
    x_pin = offset[lay.MX]
    k = np.asarray(stiffness(x_pin[None, :]), float).ravel()
    k_r = np.asarray(stiffness(-x_pin[None, :]), float).ravel()
    f_t = system.controller.tangential_force
    for j, pin in enumerate(system.vehicle.pinions):
        ca = np.cos(pin.pressure_angle)
        # the loaded flank compressed by its static force (rackdyn.rom.contact.mesh_force:
        # the working flank for F_t >= 0, else the reverse one through the backlash), net of
        # any offset of the transmission error (e.g. the flexible rack's static displacement,
        # rackdyn.rom.dynamics.flexible_coupling) and of the lift
        delta, _ = static_flank_compressions(f_t, pin.pressure_angle, k[j], k_r[j],
                                             system.backlash, offset[lay.LZ][j])
        state[lay.X.start + system.vehicle.pinion_dof(j)] = (
            (delta - offset[lay.MD][j]) / (pin.pitch_radius * ca))
        motor = system.vehicle.motor_dof(j)
        if motor != system.vehicle.pinion_dof(j):  # the drive train twisted by the torque
            drive = system.vehicle.drive_train
            state[lay.X.start + motor] = (state[lay.X.start + system.vehicle.pinion_dof(j)]
                                          + pin.pitch_radius * f_t / drive.stiffness)
    return state


def static_equilibrium(system: CoupledSystem, stiffness, offset, *,
                       start_open: bool = False) -> Equilibrium:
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

    Notes
    -----
    The mesh stiffness k(x) jumps where the tooth pairs switch, and the pinion's rack
    position x = x_ref + x_c carries the carrier's static displacement x_c (millimetres): a
    static state whose x lies at a jump has no equilibrium (the mesh force is too large on one
    side, too small on the other), and Newton wanders across the jump (on the flexible track
    with the ISO stiffness at 50 permille and no settling time, for instance). Then the
    statics are solved again with k evaluated at the nominal position x_ref (the MX channels'
    rows removed: ``Equilibrium.frozen_position``); the run starts from that state, a step of
    k away from its equilibrium, and settles (the settling time is for that).
    """
    try:
        return _solve(system, stiffness, offset, start_open)
    except RuntimeError:
        if not system.layout.n_pinions:
            raise
        lay = system.layout
        kin = system.kinematics.copy()
        kin[:, lay.MX] = 0.0  # x = x_ref: the offsets alone
        frozen = dataclasses.replace(system, kinematics=kin)
        eq = _solve(frozen, stiffness, offset, start_open)
        return dataclasses.replace(eq, frozen_position=True)


_CURVE_MIN_STEP = 1.0 / 512.0  # smallest step of the curve's continuation parameter
_CURVE_MAX_ITER = 15  # Newton iterations per continuation step before the step is halved


def _solve(system: CoupledSystem, stiffness, offset, start_open: bool) -> Equilibrium:
    """Newton's method; on a curve (``system.curve``), continuation in the curve's terms.

    Steady curving with saturated creep and the flange springs is far from the straight-track
    start (the wheelsets shift by the flange clearance, the creep forces saturate), and Newton
    from there fails for tight curves. The curve's constant forces and channel offsets
    (rackdyn.rom.dynamics.curve) are scaled by alpha from 0 (straight track) to 1, each
    solution the next one's start: the first try is the whole curve (alpha = 1) from the
    straight-track start, as on straight track; a step that does not converge within
    :data:`_CURVE_MAX_ITER` iterations is halved (down to 1/512), one that converges is
    doubled for the next. The result is the equilibrium of the full curve (alpha = 1),
    converged to the same tolerance."""
    if system.curve.straight and system.start_terms is None:
        return _newton(system, stiffness, offset, start_open)
    from rackdyn.rom.dynamics.curve import curve_channel_offsets, curve_forces

    veh, lay = system.vehicle, system.layout
    d_force = np.zeros(lay.n)
    d_off = np.zeros(lay.nq)
    if not system.curve.straight:
        d_force[: veh.n_dof] = curve_forces(veh, system.curve, system.speed)
        d_off = curve_channel_offsets(veh, system.contact, lay, system.curve,
                                      system.direction, system.variable_speed)
    if system.start_terms is not None:  # the track alignment's at the run's first step
        f_a, o_a = system.start_terms
        d_force[: f_a.size] += f_a
        d_off = d_off + o_a
    off = np.asarray(offset, float)
    done, step, start, last = 0.0, 1.0, None, None
    while done < 1.0:
        alpha = min(1.0, done + step)
        scaled = dataclasses.replace(
            system, constant_force=system.constant_force - (1.0 - alpha) * d_force)
        try:
            eq = _newton(scaled, stiffness, off - (1.0 - alpha) * d_off, start_open, start,
                         max_iter=_CURVE_MAX_ITER)
        except RuntimeError as exc:
            last = exc
            step *= 0.5
            if step < _CURVE_MIN_STEP:
                raise RuntimeError(f"steady curving: no equilibrium beyond {done:.4g} of the "
                                   f"curve's terms ({last})") from None
            continue
        done, start, step = alpha, eq.state, 2.0 * step
    return Equilibrium(eq.state, off, eq.iterations, eq.residual)


def _newton(system: CoupledSystem, stiffness, offset, start_open: bool,
            start: np.ndarray | None = None, max_iter: int = _MAX_ITER) -> Equilibrium:
    """Newton's method of :func:`static_equilibrium` (module docstring), from the state row
    ``start`` if given, at most ``max_iter`` iterations."""
    lay = system.layout
    off = np.asarray(offset, float)
    where = _unknown_map(system)
    m = where.size
    single = BatchKernel([system], stiffness)
    kernel = single.copies(2 * m + 1)  # the Jacobian's rows: the same system
    state = (_initial_state(system, single.stiffness, off, start_open) if start is None
             else np.array(start, float))
    tol = _TOL_RELATIVE * system.contact.reference_load
    scale = np.where(where < lay.V.start, 1e-9, 1e-7)
    scale[where >= lay.FC.start] = 1e-3

    def evaluate(row):
        st = row[None, :].copy()
        single.evaluate(st, off[None, :])
        return st, _residual(system, st)[0]

    current, res = evaluate(state)
    for iteration in range(1, max_iter + 1):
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
        f"static equilibrium did not converge in {max_iter} Newton iterations (largest "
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


# ----------------------------------------------------------------------------- reference lift

HOLD = 1e9
"""N/m: the springs that hold every body's x in the reference statics (:func:`reference_system`;
on level track without torques the vehicle's along-track position is otherwise free)."""


def reference_system(system: CoupledSystem) -> tuple[CoupledSystem, np.ndarray]:
    """The system standing on level, straight track with the mesh unloaded, and its offset
    factors.

    Where the engagement depth is nominal (rackdyn.rom.analysis.climb_out): the vehicle at rest
    on level track, its pinions clear of the rack (no reverse flank: b_n = inf; the pinion
    rotation held by its drive's PI), no torques, no running resistance, every body's x held
    by a spring :data:`HOLD` to the ground (it carries nothing: no along-track load). Returns
    the system and (keep, add) (nq,) that turn the run's offsets into its: offset keep + add
    (no feed-forward, no running resistance, the mesh open)."""
    lay, veh = system.layout, system.vehicle
    z = system.force_matrix.copy()
    z[lay.FM] = 0.0  # the pinions clear of the rack: the mesh does no work
    z[lay.FR] = 0.0
    for body in range(len(veh.body_mass)):
        dof = veh.dof(body, "x")
        z[lay.X.start + dof, dof] -= HOLD
    f0 = np.concatenate([veh.gravity_force(0.0), system.track.gravity_force(0.0)])
    kin = system.kinematics.copy()
    kin[:, lay.MD] = 0.0  # the mesh held open by 1 m: no force on the pinion or the rack
    kin[:, lay.MR] = 0.0
    from rackdyn.rom.dynamics.curve import STRAIGHT, curve_channel_offsets

    ref = dataclasses.replace(system, grade=0.0, force_matrix=z, constant_force=f0,
                              backlash=np.inf, kinematics=kin, curve=STRAIGHT,
                              start_terms=None)
    keep = np.ones(lay.nq)
    keep[lay.FF] = 0.0
    keep[lay.MD] = keep[lay.MR] = 0.0
    keep[lay.LZ] = keep[lay.LZR] = 0.0  # dz itself, not from an earlier reference
    tr = lay.TR.start
    for name in ("resistance_direction", "feed_forward_switch", "acceleration"):
        keep[tr + TR_SIGNALS.index(name)] = 0.0
    add = np.zeros(lay.nq)
    add[lay.MD] = -1.0
    if not system.curve.straight:  # straight track: the curve's constant offsets taken out
        add -= keep * curve_channel_offsets(veh, system.contact, lay, system.curve,
                                            system.direction, system.variable_speed)
    return ref, (keep, add)


def reference_lift(system: CoupledSystem, stiffness=None, offset=None) -> np.ndarray:
    """dz_ref (P,) [m]: each pinion centre's rise relative to the rack pitch line where the
    engagement depth is nominal (:func:`reference_system`), solved on the lumped track by
    :func:`static_equilibrium` with the run's smooth-track offsets ``offset`` (nq,; default
    CoupledSystem.smooth_offset). The mesh is open, so ``stiffness`` (default: a constant
    table of the system's k_0) does not enter."""
    if stiffness is None:
        from rackdyn.rom.contact.mesh_force import tabulate_stiffness
        from rackdyn.rom.stiffness.lookup_table import StiffnessTable

        stiffness = tabulate_stiffness(StiffnessTable.constant(system.mesh_k0))
    if offset is None:
        offset = system.smooth_offset()
    ref, (keep, add) = reference_system(system)
    off = np.asarray(offset, float) * keep + add
    eq = static_equilibrium(ref, stiffness, off, start_open=True)
    lay = system.layout
    return eq.state[lay.QC.start + lay.LZ.start: lay.QC.start + lay.LZ.stop].copy()


def with_reference_lift(system: CoupledSystem, lift) -> CoupledSystem:
    """The system whose lift channels dz are measured from ``lift`` (P,) [m]: -dz_ref in their
    constant offsets, so that dz = 0 where the depth is nominal (the reverse flank's backlash
    and the engagement depth are counted from there, rackdyn.rom.contact.mesh_force)."""
    lay = system.layout
    c0 = system.constant_offset.copy()
    c0[lay.LZ] = -np.asarray(lift, float)
    return dataclasses.replace(system, constant_offset=c0, reference_lift=np.array(
        lift, dtype=float))
