"""The flexible track (rackdyn.rom.track.flexible) coupled to the vehicle in the time loop.

Least invasive coupling to the array kernel of rackdyn.rom.dynamics.system (issue 11, part B)
-------------------------------------------------------------------------------------------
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
  rows of the original Z: -N; s lambda N - F_cy + F_fl), the mesh force acts on the rack along
  -n: (-cos a, -sin a) F_m; the track moves by Zhai's scheme in the same step (both parts use
  the forces of step n), and the window follows the rearmost wheel by whole rack segments.

Contact positions follow the nominal motion s = v t (as the irregularity does); the window
schedule and the contact rows are computed per chunk of steps, vectorised.

Statics: the vehicle's equilibrium (rackdyn.rom.dynamics.equilibrium) with the rails and the
rack displaced by the track's static response to the contact forces, by fixed-point passes on
the forces (the wheel loads and the mesh force hardly depend on the track's deflection: the
suspension is soft, the mesh force is the controller's static force), to 1e-9 m.

The time loop that runs: :class:`CompiledFlexibleKernel` (rackdyn.rom.dynamics.compiled_track:
the same step in numba, the vehicle by compiled.evaluate_row, the contact rows refreshed per
step); :class:`FlexibleKernel` is its NumPy reference (``integrate(..., reference=True)``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.dynamics.equilibrium import Equilibrium, static_equilibrium
from rackdyn.rom.dynamics.integrator import StabilityLimit, zhai_critical_omega, zhai_update
from rackdyn.rom.dynamics.system import N_WHEELS, BatchKernel, CoupledSystem, _sparse_columns
from rackdyn.rom.track.flexible import (
    FlexibleTrack,
    build_flexible_track,
    flexible_parameters,
    shift_state,
    window_blocks,
)
from rackdyn.rom.track.lumped import SIDES

__all__ = ["CompiledFlexibleKernel", "FlexibleCoupling", "FlexibleKernel", "couple_flexible",
           "flexible_equilibrium", "rack_contact_step_limit", "track_stability_limit"]

CHUNK = 2000
"""Steps per precomputed block of contact rows."""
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
        """Forces on the track along its channels (N) from one state row."""
        lay = self.system.layout
        rail = row[lay.FC.start:lay.A.start] @ self.rail_forces
        fm = row[lay.FM]
        return np.concatenate([rail, -self.cos_a * fm, -self.sin_a * fm])


def _frozen_columns(system: CoupledSystem) -> np.ndarray:
    veh = system.vehicle
    return np.arange(veh.n_dof, system.n)


@functools.lru_cache(maxsize=4)
def _track(params, n_blocks: int) -> FlexibleTrack:
    """The assembled window (1.2 s of Python assembly), shared by the points of a batch or a
    sweep: it depends only on the case's track parameters and the window length."""
    return build_flexible_track(params, n_blocks)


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
    return off


def flexible_equilibrium(cp: FlexibleCoupling, stiffness, offset, s0: float,
                         max_passes: int = 8) -> tuple[Equilibrium, np.ndarray]:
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
        eq = static_equilibrium(static, stiffness, off0 + _channel_offsets(cp, rack, 0 * d))
        forces = cp.contact_forces(eq.state, n_p)
        q = cp.track.static_response(w, forces)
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


class FlexibleKernel:
    """A BatchKernel of flexible-track systems plus their track windows, for ``integrate``.

    ``evaluate(state, offset)`` is called once per step by rackdyn.rom.dynamics.integrator: it
    adds the track's contact displacements to the offsets, evaluates the vehicle, advances the
    track by Zhai's scheme with the same forces and moves the window when due. ``outputs``
    appends the track outputs (names in ``track_output_names``) to the system's outputs.
    """

    def __init__(self, couplings, stiffness, q_track, forces, time_step, t_start):
        self.couplings = list(couplings)
        self.kernel = BatchKernel([c.system for c in self.couplings], stiffness)
        self.layout = self.kernel.layout
        self.dt = float(time_step)
        self.t_start = float(t_start)
        self.q = np.array(q_track, dtype=float)  # (b, n_dof)
        self.v = np.zeros_like(self.q)
        self.prev = None
        self.step = 0
        self._chunk = None
        cp0 = self.couplings[0]
        self.n_p = len(cp0.cos_a)
        self.origin = np.array([cp.window_positions(np.array([self._s(b, 0)]))[0][0]
                                for b, cp in enumerate(self.couplings)])
        names = []
        for w in range(N_WHEELS):
            names.append(f"rail_deflection_{w // 2 + 1}_{SIDES[w % 2]}_m")
        for j in range(self.n_p):
            names += [f"rack_longitudinal_displacement_{j + 1}_m",
                      f"rack_vertical_displacement_{j + 1}_m",
                      f"rack_fastener_longitudinal_force_{j + 1}_N",
                      f"rack_fastener_vertical_force_{j + 1}_N"]
        names.append("rack_joint_min_opening_m")
        self.track_output_names = tuple(names)
        n_base = self.kernel.output_matrix.shape[-1]  # (batch, size, n_out)
        self.output_matrix = np.empty((0, n_base + len(names)))  # shape: outputs per row
        self._d = np.zeros((len(self.couplings), cp0.n_channels))
        self._forces = np.array(forces, dtype=float)  # contact forces of the last step
        self._q_eval = self.q.copy()  # the track state the last evaluation used

    def _s(self, b, step):
        return (self.t_start + step * self.dt) * self.couplings[b].system.speed

    def _rows(self, b, step):
        """Contact rows of row b at ``step`` (precomputed per chunk) and its window origin."""
        if self._chunk is None or not (self._chunk[0] <= step < self._chunk[0] + CHUNK):
            steps = np.arange(step, step + CHUNK)
            data = []
            for cp in self.couplings:
                s = (self.t_start + steps * self.dt) * cp.system.speed
                origin, xw, xp = cp.window_positions(s)
                rails = np.broadcast_to(cp.wheel_rails, xw.shape)
                data.append((origin, cp.track.contact_weights(xw, rails, xp)))
            self._chunk = (step, data)
        origin, w = self._chunk[1][b]
        i = step - self._chunk[0]
        return origin[i], type(w)(w.index[i], w.weight[i], w.local[i], w.slope[i])

    def evaluate(self, state, offset):
        off = np.array(offset, dtype=float)
        rows = []
        for b, cp in enumerate(self.couplings):
            origin, w = self._rows(b, self.step)
            if origin != self.origin[b]:
                k = int(round((origin - self.origin[b]) / cp.track.block_length))
                self.q[b] = shift_state(self.q[b], k, cp.track.block_size)
                self.v[b] = shift_state(self.v[b], k, cp.track.block_size)
                if self.prev is not None:
                    self.prev[b] = shift_state(self.prev[b], k, cp.track.block_size)
                self.origin[b] = origin
            speed = cp.system.speed
            d = w.displacement(self.q[b]) + w.local * self._forces[b]
            r = w.rate(self.q[b], self.v[b], speed)
            self._d[b] = d
            off[b] += _channel_offsets(cp, d, r)
            rows.append(w)
        self._q_eval[...] = self.q
        self.kernel.evaluate(state, off)
        acc = np.empty_like(self.q)
        for b, cp in enumerate(self.couplings):
            forces = cp.contact_forces(state[b], self.n_p)
            self._forces[b] = forces
            acc[b] = cp.track.accelerations(self.q[b], self.v[b], rows[b], forces)
        zhai_update(self.q, self.v, acc, self.prev, self.dt)  # Zhai (1996), psi = phi = 1/2
        self.prev = acc
        self.step += 1

    def outputs(self, state, out):
        """Base outputs then the track outputs of the last evaluation into out (batch, n_out)."""
        n_base = self.kernel.output_matrix.shape[-1]  # (batch, size, n_out)
        self.kernel.outputs(state, out[:, :n_base])
        n_w, n_p = N_WHEELS, self.n_p
        for b, cp in enumerate(self.couplings):
            d = self._d[b]
            col = n_base
            out[b, col:col + n_w] = d[:n_w]
            col += n_w
            s = self._s(b, self.step - 1)
            blk, node = _nearest_support(cp, s + cp.system.pinion_x - self.origin[b])
            fx, fz = cp.track.rack_fastener_forces(self._q_eval[b], blocks=blk, nodes=node)
            for j in range(n_p):
                out[b, col:col + 4] = (d[2 * n_w + j], d[2 * n_w + n_p + j], fx[j], fz[j])
                col += 4
            out[b, col] = cp.track.joint_openings(self._q_eval[b]).min()


class CompiledFlexibleKernel(FlexibleKernel):
    """:class:`FlexibleKernel`'s step in compiled code (rackdyn.rom.dynamics.compiled_track).

    ``compiled_loop`` is what rackdyn.rom.dynamics.integrator.integrate runs (chunks of
    CHUNK_STEPS steps, like the lumped loop); ``integrate(..., reference=True)`` runs the
    inherited NumPy ``evaluate``/``outputs`` instead, the reference the compiled loop is tested
    against (tests/test_compiled_track.py). One case per batch, so one track for all rows.
    """

    def __init__(self, couplings, stiffness, q_track, forces, time_step, t_start):
        super().__init__(couplings, stiffness, q_track, forces, time_step, t_start)
        from rackdyn.rom.dynamics.compiled_track import track_arrays

        cps = self.couplings
        self.track_arguments = track_arrays(cps[0].track, self.n_p)
        self.rail_arguments = (
            *_sparse_columns(np.stack([c.rail_kinematics.T for c in cps])),
            *_sparse_columns(np.stack([c.rail_velocity_kinematics.T for c in cps])),
            *_sparse_columns(np.stack([c.rail_forces for c in cps])))
        s0 = cps[0].system
        self.contact_arguments = (
            np.array([c.system.speed for c in cps]), np.ascontiguousarray(s0.wheel_x, float),
            np.ascontiguousarray(s0.pinion_x, float), cps[0].wheel_rails.astype(np.int64),
            cps[0].cos_a, cps[0].sin_a)

    # integrate(..., reference=True) calls these: the NumPy step of FlexibleKernel
    evaluate_reference = FlexibleKernel.evaluate
    outputs_reference = FlexibleKernel.outputs

    def compiled_loop(self, state, n_steps, offsets, record_start, record_every, n_rec, dt,
                      bar, output_dtype=np.float64):
        """Advance ``state`` (batch, size) and the track over steps 0..n_steps; the recorded
        outputs (batch, n_rec, n_out) of ``output_dtype`` as integrator.integrate returns
        them."""
        from rackdyn.rom.dynamics.compiled_track import flexible_steps, permute, track_vectors
        from rackdyn.rom.dynamics.integrator import CHUNK_STEPS, _check_chunk

        lay = self.layout
        if not state.flags.c_contiguous:
            raise ValueError("state is not C-contiguous; allowed: a C-contiguous float array")
        n_out = self.output_matrix.shape[-1]
        hist = np.empty((state.shape[0], n_out, n_rec), output_dtype)  # channel-major
        prev = np.empty((state.shape[0], lay.n + lay.FC.stop - lay.FC.start))
        ti = self.track_arguments[0]
        perm = permute(np.arange(self.q.shape[1]), int(ti[1]), int(ti[0]))
        # DOF-type major, a ghost block at each end of each DOF type's aligned row
        q, v, tp, ta = track_vectors(self.q.shape[0], int(ti[1]), int(ti[0]))
        q[:, perm], v[:, perm] = self.q, self.v
        args = self.kernel.kernel_arguments()
        o_args = self.kernel.output_arguments()
        k_rec = 0
        for c0 in range(0, n_steps + 1, CHUNK_STEPS):
            steps = np.arange(c0, min(c0 + CHUNK_STEPS, n_steps + 1))
            off = np.ascontiguousarray(offsets(steps), dtype=float)
            k_rec = flexible_steps(state, prev, off, int(c0), int(n_steps), float(dt),
                                   self.t_start, int(record_start), int(record_every), hist,
                                   k_rec, *o_args, *args, q, v, tp, ta, self.origin,
                                   self._forces, self._d, *self.contact_arguments,
                                   *self.track_arguments, *self.rail_arguments)
            bar.update(steps.size)
            _check_chunk(state, lay, steps[-1], dt)
        self.q[...], self.v[...] = q[:, perm], v[:, perm]
        self.step = n_steps + 1
        return hist.transpose(0, 2, 1)  # (batch, records, n_out), each point Fortran-ordered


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
