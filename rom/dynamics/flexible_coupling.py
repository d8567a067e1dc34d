"""The flexible track (rackdyn.rom.track.flexible) coupled to the vehicle in the time loop.

Least invasive coupling to the array kernel of rackdyn.rom.dynamics.system
-------------------------------------------------------------------------
The coupled system is built as for the lumped track; then

* the lumped track's DOFs are **frozen**: their columns of the force matrix Z and their
  constant forces are zeroed, so they keep q = 0 (nothing of the lumped track acts);
* the rail displacement under each wheel enters every channel exactly as the lumped rail's DOF
  did: the frozen rail DOF's row of the kinematics B (Hertz compression, lateral offset,
  creepages through the conicity) times the flexible rail's displacement at the wheel,
  W_rz q + c_l F (``contact_weights``, ``local`` the clamped-element compliance, with the
  contact force of the previous step: a one-step lag, |c_l k_Hertz| < 0.3, stable);
* the rack's displacement at the pinion shifts the transmission error by
  cos(a) W_rx q + sin(a) W_rz q and its rate by the same of d/dt (W q) (``ContactWeights.rate``);
* the contact forces on the rails are the frozen rail DOFs' generalised forces (the contact
  rows of the original Z: -N; s lambda N - F_cy + F_fl) and the creep forces -F_cx along the
  rails (rackdyn.rom.track.flexible.FlexibleTrack.rail_axial_load; the lumped track has no
  longitudinal rail DOF: there they go to ground), the mesh force acts on the rack along
  -n: (-cos a, -sin a) F_m; the track moves by Zhai's scheme in the same step (both parts use
  the forces of step n), and the window follows the rearmost wheel by whole rack segments.

Contact positions follow the nominal motion s = v t (as the irregularity does); the window
schedule and the contact rows are computed per chunk of steps, vectorised.

Statics: the vehicle's equilibrium (rackdyn.rom.dynamics.equilibrium) with the rails and the
rack displaced by the track's static response to the contact forces, by fixed-point passes on
the forces (the wheel loads and the mesh force hardly depend on the track's deflection: the
suspension is soft, the mesh force is the controller's static force), to 1e-9 m.

The time loop that runs: :class:`CompiledFlexibleKernel` (rackdyn.rom.dynamics.compiled_flexible:
the step in numba, the vehicle by compiled.py's row functions, the contact rows refreshed per
step); rackdyn.rom.dynamics._reference.FlexibleKernel is its NumPy reference.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.dynamics.channels import Channel, channel
from rackdyn.rom.dynamics.equilibrium import Equilibrium, reference_system, static_equilibrium
from rackdyn.rom.dynamics.integrator import StabilityLimit, zhai_critical_omega
from rackdyn.rom.dynamics.system import N_WHEELS, BatchKernel, CoupledSystem, _sparse_columns
from rackdyn.rom.track.flexible import (
    FlexibleTrack,
    flexible_parameters,
    stored_flexible_track,
    window_blocks,
)
from rackdyn.rom.track.lumped import SIDES
from rackdyn.rom.vehicle.motion import reference_at

__all__ = ["CompiledFlexibleKernel", "FlexibleCoupling", "couple_flexible",
           "flexible_equilibrium", "rack_contact_step_limit", "track_output_channels",
           "track_output_names", "track_stability_limit"]

HOLD = 1e9
"""N/m: spring holding each frozen DOF in the statics (they are decoupled from the rest)."""


@dataclass(frozen=True, eq=False)
class FlexibleCoupling:
    """A coupled system with its lumped track frozen and the flexible track beside it.

    Attributes
    ----------
    system : CoupledSystem -- the dynamic system (lumped track columns zeroed)
    static_system : CoupledSystem -- the same with the frozen DOFs held by springs (statics)
    track : FlexibleTrack
    rail_dofs : (16,) int -- frozen rail DOFs: z of the 8 wheels, then y
    rail_kinematics : (16, nq) -- their displacement rows of B (channel per unit rail motion)
    rail_velocity_kinematics : (16, nq) -- their velocity rows of B (zero in the current kernel:
        the rail's velocity is left out of the creepages)
    rail_forces : (A.start - FC.start, 16) -- contact rows of the original Z on them
    wheel_rails : (8,) int -- rail (0 left, 1 right) of each wheel
    cos_a, sin_a : (P,) -- pinion pressure angle
    """

    system: CoupledSystem
    static_system: CoupledSystem
    track: FlexibleTrack
    rail_dofs: np.ndarray
    rail_kinematics: np.ndarray
    rail_velocity_kinematics: np.ndarray
    rail_forces: np.ndarray
    wheel_rails: np.ndarray
    cos_a: np.ndarray
    sin_a: np.ndarray

    @property
    def n_channels(self) -> int:
        return 2 * N_WHEELS + 2 * len(self.cos_a)

    def window_positions(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Window origin (m) and window positions of the wheels and pinions for vehicle
        centre positions s (m, array): origins (m,), wheels (m, 8), pinions (m, P)."""
        s = np.asarray(s, dtype=float)
        xw = s[:, None] + self.system.wheel_x
        xp = s[:, None] + self.system.pinion_x
        rear = np.concatenate([xw, xp], axis=1).min(axis=1)  # no pinion: adhesion-only
        seg = self.track.block_length
        origin = np.floor((rear - self.track.params.window_margin) / seg + 1e-12) * seg
        return origin, xw - origin[:, None], xp - origin[:, None]

    def contact_forces(self, row, n_pinions) -> np.ndarray:
        """Forces on the track along its channels (N) from one state row: the mesh's on the
        rack -(cos a (F_w - F_r), sin a (F_w + F_r)) (both flanks, rackdyn.rom.contact.
        mesh_force)."""
        lay = self.system.layout
        rail = row[lay.FC.start:lay.A.start] @ self.rail_forces
        fm, fr = row[lay.FM], row[lay.FR]
        return np.concatenate([rail, -self.cos_a * (fm - fr), -self.sin_a * (fm + fr)])

    def reference_position(self, t: float) -> float:
        """The reference's position s(t) [m] at run time t [s]
        (rackdyn.rom.vehicle.motion.reference_at)."""
        return float(reference_at(float(t), self.system.motion)[0])


def _frozen_columns(system: CoupledSystem) -> np.ndarray:
    veh = system.vehicle
    return np.arange(veh.n_dof, system.n)


@functools.lru_cache(maxsize=4)
def _track(params, n_blocks: int) -> FlexibleTrack:
    """The assembled window, shared by the points of a batch or a sweep: it depends only on
    the case's track parameters and the window length (kept in the result cache too,
    rackdyn.rom.track.flexible.stored_flexible_track)."""
    return stored_flexible_track(params, n_blocks)


def couple_flexible(system: CoupledSystem) -> FlexibleCoupling:
    """Freeze the lumped track of ``system`` and build the flexible track window for it."""
    case = system.case
    params = flexible_parameters(case)
    ends = np.concatenate([system.wheel_x, system.pinion_x])  # no pinion: adhesion-only
    span = float(ends.max() - ends.min())
    track = _track(params, window_blocks(params, span))
    lay = system.layout
    frozen = _frozen_columns(system)
    rail = np.array([system.dof(f"rail_{w // 2 + 1}_{SIDES[w % 2]}.{c}")
                     for c in ("z", "y") for w in range(N_WHEELS)])
    z_dyn = system.force_matrix.copy()
    rail_forces = z_dyn[lay.FC.start:lay.A.start][:, rail].copy()
    z_dyn[:, frozen] = 0.0
    z_dyn[lay.X.start + frozen] = 0.0
    z_dyn[lay.V.start + frozen] = 0.0
    f0 = system.constant_force.copy()
    f0[frozen] = 0.0
    k_dyn = system.stiffness.copy()
    c_dyn = system.damping.copy()
    for m in (k_dyn, c_dyn):
        m[frozen] = 0.0
        m[:, frozen] = 0.0
    dyn = dataclasses.replace(system, force_matrix=z_dyn, constant_force=f0, stiffness=k_dyn,
                              damping=c_dyn)
    z_st = z_dyn.copy()
    z_st[lay.X.start + frozen, frozen] = -HOLD
    static = dataclasses.replace(dyn, force_matrix=z_st)
    n = system.n
    pins = system.vehicle.pinions
    return FlexibleCoupling(
        system=dyn, static_system=static, track=track, rail_dofs=rail,
        rail_kinematics=system.kinematics[rail], rail_velocity_kinematics=system.kinematics[
            n + rail], rail_forces=rail_forces,
        wheel_rails=np.array([w % 2 for w in range(N_WHEELS)]),
        cos_a=np.array([math.cos(p.pressure_angle) for p in pins]),
        sin_a=np.array([math.sin(p.pressure_angle) for p in pins]),
    )


def _channel_offsets(cp: FlexibleCoupling, d, r) -> np.ndarray:
    """Channel offsets (nq,) of track contact displacements d and rates r (n_ch,)."""
    lay = cp.system.layout
    off = d[:2 * N_WHEELS] @ cp.rail_kinematics + r[:2 * N_WHEELS] @ cp.rail_velocity_kinematics
    n_p = len(cp.cos_a)
    dx, dz = d[2 * N_WHEELS:2 * N_WHEELS + n_p], d[2 * N_WHEELS + n_p:]
    rx, rz = r[2 * N_WHEELS:2 * N_WHEELS + n_p], r[2 * N_WHEELS + n_p:]
    off[lay.MD] += cp.cos_a * dx + cp.sin_a * dz
    off[lay.MR] += cp.cos_a * rx + cp.sin_a * rz
    off[lay.LZ] -= dz  # the pinion's lift relative to the displaced rack
    off[lay.LZR] -= rz
    return off


def flexible_equilibrium(cp: FlexibleCoupling, stiffness, offset, s0: float,
                         max_passes: int = 8, *,
                         start_open: bool = False) -> tuple[Equilibrium, np.ndarray]:
    """Static equilibrium of vehicle and flexible track at vehicle position s0 (m).

    Each pass solves the vehicle with its frozen rail DOFs held (by the static system's hold
    springs and a constant force) at the flexible rails' displacement under the wheels -- so
    they enter every channel through B as in the time loop, and Newton starts in contact --
    and the rack's displacement in the transmission-error offsets; then the track's static
    response to the resulting contact forces. Until the contact displacements change by less
    than 1e-9 m.

    Returns (equilibrium: the state with the rail DOFs back at 0 and the rail and rack
    displacements in its offsets, as the time loop has them; track state q_track (n_dof,)).
    """
    _, xw, xp = cp.window_positions(np.array([s0]))
    w = cp.track.contact_weights(xw[0], cp.wheel_rails, xp[0])
    off0 = np.asarray(offset, dtype=float)
    d = np.zeros(cp.n_channels)
    n_p, n_r = len(cp.cos_a), 2 * N_WHEELS
    lay = cp.system.layout
    base = cp.static_system.constant_force
    for _ in range(max_passes):
        f0 = base.copy()
        f0[cp.rail_dofs] += HOLD * d[:n_r]
        static = dataclasses.replace(cp.static_system, constant_force=f0)
        rack = np.zeros_like(d)
        rack[n_r:] = d[n_r:]
        eq = static_equilibrium(static, stiffness, off0 + _channel_offsets(cp, rack, 0 * d),
                                start_open=start_open)
        forces = cp.contact_forces(eq.state, n_p)
        creep = cp.track.rail_axial_load(xw[0], cp.wheel_rails,
                                         -eq.state[lay.FC.start:lay.FC.stop:2])
        q = cp.track.static_response(w, forces, creep)
        d_new = w.displacement(q) + w.local * forces
        change = float(np.max(np.abs(d_new - d)))
        d = d_new
        if change < 1e-9:
            state = eq.state.copy()
            state[lay.X.start + cp.rail_dofs] = 0.0
            off = off0 + _channel_offsets(cp, d, np.zeros_like(d))
            return Equilibrium(state, off, eq.iterations, eq.residual), q
    raise RuntimeError(
        f"the vehicle-track statics did not converge in {max_passes} passes (last change "
        f"{change:.3g} m of the contact displacements)"
    )


def flexible_reference_lift(system: CoupledSystem, stiffness, offset,
                            s0: float) -> np.ndarray:
    """dz_ref (P,) [m] on the flexible track: rackdyn.rom.dynamics.equilibrium.reference_lift
    with the vehicle-track statics (:func:`flexible_equilibrium` of the reference system of
    ``system`` (before coupling) at vehicle position s0 m; the rack's displacement under the
    pinion is part of dz)."""
    ref, (keep, add) = reference_system(system)
    eq, _ = flexible_equilibrium(couple_flexible(ref), stiffness,
                                 np.asarray(offset, float) * keep + add, s0, start_open=True)
    lay = system.layout
    return eq.state[lay.QC.start + lay.LZ.start: lay.QC.start + lay.LZ.stop].copy()


class CompiledFlexibleKernel:
    """A batch of flexible-track systems plus their track windows, for ``integrate``.

    ``compiled_loop`` is what rackdyn.rom.dynamics.integrator.integrate runs (chunks of
    CHUNK_STEPS steps through rackdyn.rom.dynamics.compiled_flexible.flexible_steps, like the
    lumped loop). Its NumPy reference, the same step written with NumPy arrays, is
    rackdyn.rom.dynamics._reference.FlexibleKernel (tests/test_compiled_track.py). One case
    per batch, so one track for all rows.

    Attributes
    ----------
    q, v : (batch, n_dof) -- track state (m, rad; block-major numbering), at rest in the
        window of ``origin`` (batch,) m before the run, its last state after it
    track_output_channels, track_output_names : the track outputs appended to the vehicle's
        (rackdyn.rom.dynamics.channels.Channel, and their flat names)
    output_matrix : (0, n_out) -- its shape gives the outputs per row
    """

    def __init__(self, couplings, stiffness, q_track, forces, time_step, t_start):
        from rackdyn.rom.track.flexible_compiled import track_arrays

        self.couplings = list(couplings)
        self.kernel = BatchKernel([c.system for c in self.couplings], stiffness)
        self.layout = self.kernel.layout
        self.dt = float(time_step)
        self.t_start = float(t_start)
        self.q = np.array(q_track, dtype=float)  # (b, n_dof)
        self.v = np.zeros_like(self.q)
        # the sleepers' irreversible longitudinal displacements (none at the start)
        self.plastic = np.zeros((self.q.shape[0], self.couplings[0].track.n_sleepers))
        self.step = 0
        cp0 = self.couplings[0]
        self.n_p = len(cp0.cos_a)
        self.origin = np.array([
            cp.window_positions(np.array([cp.reference_position(self.t_start)]))[0][0]
            for cp in self.couplings])
        self.track_output_channels = track_output_channels(self.n_p)
        self.track_output_names = tuple(c.name for c in self.track_output_channels)
        n_base = self.kernel.output_matrix.shape[-1]  # (batch, size, n_out)
        self.output_matrix = np.empty((0, n_base + len(self.track_output_names)))
        self.initial_forces = np.array(forces, dtype=float)  # contact forces at the statics
        self._d = np.zeros((len(self.couplings), cp0.n_channels))
        self._forces = self.initial_forces.copy()  # contact forces of the last step
        # the rails' lateral displacement at the wheels' contacts at the last step (NaN: none
        # yet; the rail's share of the lateral creep force, compiled_flexible.rail_creep_share)
        self._lateral = np.full((len(self.couplings), N_WHEELS), np.nan)
        cps = self.couplings
        self.track_arrays = track_arrays(cps[0].track, self.n_p)
        s0 = cps[0].system
        self._coupling = (
            np.array([c.system.speed for c in cps]), np.ascontiguousarray(s0.wheel_x, float),
            np.ascontiguousarray(s0.pinion_x, float), cps[0].wheel_rails.astype(np.int64),
            cps[0].cos_a, cps[0].sin_a,
            *_sparse_columns(np.stack([c.rail_kinematics.T for c in cps])),
            *_sparse_columns(np.stack([c.rail_velocity_kinematics.T for c in cps])),
            *_sparse_columns(np.stack([c.rail_forces for c in cps])),
            np.array([c.system.contact.creep.f22 / c.system.contact.relaxation_length
                      for c in cps]))

    def outputs(self, state, out):
        """Base outputs then the track outputs of ``state`` (batch, size) at the kernel's
        current step and track state (before a run: the statics) into out (batch, n_out)."""
        n_base = self.kernel.output_matrix.shape[-1]  # (batch, size, n_out)
        self.kernel.outputs(state, out[:, :n_base])
        for b, cp in enumerate(self.couplings):
            s = cp.reference_position(self.t_start + self.step * self.dt)
            xw, xp = s + cp.system.wheel_x - self.origin[b], s + cp.system.pinion_x - \
                self.origin[b]
            w = cp.track.contact_weights(xw, cp.wheel_rails, xp)
            d = w.displacement(self.q[b]) + w.local * self._forces[b]
            out[b, n_base:] = track_output_values(cp, self.q[b], d, s, self.origin[b],
                                                  self.plastic[b])

    def coupling(self):
        """The vehicle-track coupling of the compiled loop
        (rackdyn.rom.dynamics.compiled_flexible.TrackCoupling)."""
        from rackdyn.rom.dynamics.compiled_flexible import TrackCoupling

        return TrackCoupling(*self._coupling)

    def compiled_loop(self, state, n_steps, offsets, record_start, record_every, n_rec, dt,
                      bar, output_dtype=np.float64, *, on_records=None, forces=None):
        """Advance ``state`` (batch, size) and the track over steps 0..n_steps; the recorded
        outputs (batch, n_rec, n_out) of ``output_dtype`` as integrator.integrate returns
        them (``on_records``: as there, rackdyn.rom.dynamics.integrator.ChunkRecord)."""
        from rackdyn.rom.dynamics.compiled import Steps
        from rackdyn.rom.dynamics.compiled_flexible import TrackState, flexible_steps
        from rackdyn.rom.dynamics.integrator import (
            CHUNK_STEPS,
            ChunkRecord,
            _check_chunk,
            chunk_forces,
        )
        from rackdyn.rom.track.flexible_compiled import permute, track_vectors

        lay = self.layout
        if not state.flags.c_contiguous:
            raise ValueError("state is not C-contiguous; allowed: a C-contiguous float array")
        n_out = self.output_matrix.shape[-1]
        out = ChunkRecord(state.shape[0], n_out, n_rec, output_dtype, record_every, on_records)
        prev = np.empty((state.shape[0], lay.n + lay.FC.stop - lay.FC.start))
        ti = self.track_arrays.ti
        perm = permute(np.arange(self.q.shape[1]), int(ti[1]), int(ti[0]))
        # DOF-type major, a ghost block at each end of each DOF type's aligned row
        q, v, tp, ta = track_vectors(self.q.shape[0], int(ti[1]), int(ti[0]))
        q[:, perm], v[:, perm] = self.q, self.v
        ts = TrackState(q, v, tp, ta, self.origin, self._forces, self._d, self.plastic,
                        self._lateral)
        k = self.kernel
        veh, con, mesh = k.vehicle(), k.contact(), k.mesh()
        rec = k.record(out.target)  # channel-major
        cp = self.coupling()
        for c0 in range(0, n_steps + 1, CHUNK_STEPS):
            steps = np.arange(c0, min(c0 + CHUNK_STEPS, n_steps + 1))
            off = np.ascontiguousarray(offsets(steps), dtype=float)
            run = Steps(int(c0), int(n_steps), float(dt), int(record_start), int(record_every),
                        int(out.start), self.t_start)
            k_next = flexible_steps(state, prev, off, run, rec, veh, con, mesh,
                                    self.track_arrays, ts, cp,
                                    chunk_forces(forces, steps, off, veh.f0))
            bar.update(steps.size)
            _check_chunk(state, lay, steps[-1], dt)
            out.taken(k_next)
        self.q[...], self.v[...] = q[:, perm], v[:, perm]
        self.step = n_steps + 1
        return out.hist.transpose(0, 2, 1)  # (batch, records, n_out), Fortran-ordered


def track_output_values(cp: FlexibleCoupling, q, d, s: float, origin: float,
                        plastic=None) -> np.ndarray:
    """The track outputs (:func:`track_output_names`) of track state q (n_dof,) with contact
    displacements d (n_ch,) m, vehicle centre at s m, window origin m and the sleepers'
    irreversible displacements ``plastic`` (n_sleepers,) m (default none): rail deflection
    under each wheel, per pinion the rack's longitudinal and vertical displacement and the
    forces on the fastener of the support nearest to it (FlexibleTrack.rack_fastener_forces),
    the smallest joint opening (FlexibleTrack.joint_openings), the largest |u| of the
    window's sleepers along the track and the largest |u_p|."""
    n_w, n_p = N_WHEELS, len(cp.cos_a)
    blk, node = _nearest_support(cp, s + cp.system.pinion_x - origin)
    fx, fz = cp.track.rack_fastener_forces(q, blocks=blk, nodes=node)
    rack = np.stack([d[2 * n_w:2 * n_w + n_p], d[2 * n_w + n_p:], fx, fz], axis=-1)
    trk = cp.track
    u = q[trk.sleeper_dof(np.arange(trk.n_sleepers), 3)]
    u_p = np.zeros_like(u) if plastic is None else np.asarray(plastic, float)
    return np.concatenate([d[:n_w], rack.ravel(), [trk.joint_openings(q).min()],
                           [np.abs(u).max(), np.abs(u_p).max()]])


def track_output_channels(n_pinions: int) -> tuple[Channel, ...]:
    """The flexible track's output channels (rackdyn.rom.dynamics.channels), in the loop's
    order (:func:`track_output_values`)."""
    out = [channel("rail_deflection", w // 2 + 1, SIDES[w % 2]) for w in range(N_WHEELS)]
    for j in range(n_pinions):
        out += [channel(var, j + 1) for var in (
            "rack_longitudinal_displacement", "rack_vertical_displacement",
            "rack_fastener_longitudinal_force", "rack_fastener_vertical_force")]
    out.append(channel("rack_joint_min_opening"))
    out += [channel("sleeper_longitudinal_displacement_max"),
            channel("sleeper_plastic_displacement_max")]
    return tuple(out)


def track_output_names(n_pinions: int) -> tuple[str, ...]:
    """Flat names of the flexible track's outputs (:func:`track_output_channels`)."""
    return tuple(c.name for c in track_output_channels(n_pinions))


def _nearest_support(cp: FlexibleCoupling, x_window) -> tuple[np.ndarray, np.ndarray]:
    """(block, node) arrays of the rack supports nearest to window positions x (m)."""
    p = cp.track.params
    bay = np.rint(np.asarray(x_window) / p.bay).astype(int)
    block = np.minimum(bay // p.segment_bays, cp.track.n_blocks - 1)
    return block, bay - block * p.segment_bays


TRACK_DAMPING_RATIO = 0.05
"""Damping ratio taken for the track's highest mode (the rails' axial mode on their
fastenings: c / (2 m omega) = 50e3 / (2 x 29.6 kg x 17.1e3 rad/s) = 0.05)."""


def rack_contact_step_limit(cp: FlexibleCoupling, mesh_stiffness_max: float) -> float:
    """Largest stable dt (s) of the mesh spring-damper on the rack's contact point.

    The mesh damper c_m is sized for the pinion; on the rack side it acts on the contact
    point's small effective mass m_c = 1 / (g^T M^-1 g) (g = cos a W_x + sin a W_z, the contact
    row along the line of action; ~14 kg at a segment end) with the mesh spring k_m and the
    rack's local stiffness k_l = g^T M^-1 K M^-1 g m_c^2 (the Rayleigh quotient of the
    contact-localised shape M^-1 g). Zhai's scheme loses stability at z = -1 when
    Omega^2 + 8 zeta Omega = 4 (rackdyn.rom.dynamics.integrator), i.e.
    a dt^2 + b dt = 4 with a = (k_m + k_l) / m_c, b = 4 c_m / m_c. Smallest over a segment.
    Measured on the default case: 9.0e-5 s; the run chatters at 1e-4 s (the mesh force
    alternates 0 / 36 kN step by step) and is clean at 5e-5 s.
    """
    return _rack_contact_limit(cp, mesh_stiffness_max)[0]


def _rack_contact_limit(cp: FlexibleCoupling, mesh_stiffness_max: float):
    """(dt limit s, frequency Hz, damping ratio) of :func:`rack_contact_step_limit`."""
    trk = cp.track
    x = trk.block_length * (1.0 + np.linspace(0.0, 1.0, 201))
    wx, wz = trk.rack_weights(x, True), trk.rack_weights(x, False)
    rows = np.repeat(np.arange(x.size), wx.index.shape[1])
    best = (np.inf, 0.0, 0.0)
    if not len(cp.cos_a):
        return best  # adhesion-only: no mesh on the rack
    c_m = float(np.max(cp.system.mesh_damping))
    for ca, sa in zip(cp.cos_a, cp.sin_a, strict=True):
        g = np.zeros((x.size, trk.n_dof))
        np.add.at(g, (rows, wx.index.ravel()), ca * wx.weight.ravel())
        np.add.at(g, (rows, wz.index.ravel()), sa * wz.weight.ravel())
        gm = g / trk.mass
        m_c = 1.0 / np.einsum("ij,ij->i", gm, g)
        k_l = np.einsum("ij,ij->i", gm, (trk.stiffness @ gm.T).T) * m_c**2
        a = (mesh_stiffness_max + k_l) / m_c
        b = 4.0 * c_m / m_c
        dt = (-b + np.sqrt(b * b + 16.0 * a)) / (2.0 * a)
        i = int(np.argmin(dt))
        best = min(best, (float(dt[i]), float(np.sqrt(a[i]) / (2 * math.pi)),
                          float(b[i] / (8.0 * np.sqrt(a[i])))))
    return best


def track_stability_limit(limit: StabilityLimit, cp: FlexibleCoupling,
                          mesh_stiffness_max: float) -> StabilityLimit:
    """The vehicle's limit (its lumped track frozen) combined with the track's own two:
    Omega_c(zeta) / omega_max of the track's highest mode (rackdyn.rom.dynamics.integrator;
    zeta = TRACK_DAMPING_RATIO, the rails' axial mode at one element per bay) and the mesh
    spring-damper on the rack contact (:func:`rack_contact_step_limit`)."""
    omega = cp.track.highest_frequency()
    rack = _rack_contact_limit(cp, mesh_stiffness_max)
    bounds = [(float(zhai_critical_omega(TRACK_DAMPING_RATIO)) / omega,
               "flexible track (rails, axial)", omega / (2 * math.pi), TRACK_DAMPING_RATIO),
              (rack[0], "mesh spring-damper on the rack contact", *rack[1:])]
    bound, what, freq, zeta = min(bounds)
    if bound >= limit.time_step:
        return limit
    return dataclasses.replace(
        limit, time_step=bound, modal_estimate=min(limit.modal_estimate, bound),
        undamped_bound=min(limit.undamped_bound, 2.0 / omega),
        omega_max=max(limit.omega_max, omega), mode_frequency_hz=freq,
        mode_damping_ratio=zeta, mode_dof=what, critical_state=what)
