"""The NumPy reference kernels: the plain forms the compiled loops are tested against.

Nothing in the library runs these; the tests do (tests/test_compiled.py,
tests/test_compiled_track.py). ``rackdyn.rom.dynamics.integrator.integrate`` runs a kernel
without compiled arguments through its NumPy loop, so ::

    integrate(reference_kernel(prep.kernel), state, ...)

runs the same case with dense NumPy products (the lumped track: :class:`DenseKernel`) or the
NumPy step of the flexible track (:class:`FlexibleKernel`), for comparison with
``integrate(prep.kernel, ...)``.
"""

from __future__ import annotations

import math

import numpy as np
from rackdyn.rom.contact.wheel_rail import saturation_tangent
from rackdyn.rom.dynamics.compiled import row_contact
from rackdyn.rom.dynamics.flexible_coupling import (
    CompiledFlexibleKernel,
    _channel_offsets,
    track_output_values,
)
from rackdyn.rom.dynamics.integrator import zhai_update
from rackdyn.rom.dynamics.system import N_WHEELS, BatchKernel
from rackdyn.rom.track.flexible import shift_sleepers, shift_state
from rackdyn.rom.vehicle.motion import reference_at

__all__ = ["DenseKernel", "FlexibleKernel", "reference_kernel"]

CHUNK = 2000
"""Steps per precomputed block of contact rows (:class:`FlexibleKernel`)."""


def reference_kernel(kernel):
    """The NumPy reference of a compiled kernel: :class:`DenseKernel` of a BatchKernel,
    :class:`FlexibleKernel` of a CompiledFlexibleKernel (built from its state before a run)."""
    if isinstance(kernel, CompiledFlexibleKernel):
        return FlexibleKernel(kernel)
    if isinstance(kernel, BatchKernel):
        return DenseKernel(kernel)
    raise ValueError(f"kernel={kernel!r} is not allowed; allowed: a BatchKernel or a "
                     "CompiledFlexibleKernel")


class DenseKernel:
    """A BatchKernel's right-hand side with dense NumPy products (the former kernel): the
    channels [q, q'] B + offset, the same compiled contact laws
    (rackdyn.rom.dynamics.compiled.row_contact), q'' = M^-1 (F_0 + Z head) and the outputs as
    dense matrix products."""

    def __init__(self, kernel: BatchKernel):
        self.kernel = kernel
        self.layout = kernel.layout
        self.output_matrix = kernel.output_matrix

    def evaluate(self, state: np.ndarray, offset: np.ndarray) -> None:
        """BatchKernel.evaluate with dense products."""
        k = self.kernel
        lay, n = k.layout, k.layout.n
        off = k._check(state, offset)
        state[:, lay.QC] = np.einsum("bi,biq->bq", state[:, : 2 * n], k.kinematics) + off
        con, mesh = k.contact(), k.mesh()
        for b in range(k.batch):
            row_contact(state[b], k.li, con.wp[b], con.cm[b], con.side, mesh, con.bn[b],
                        con.sa)
        head = state[:, : lay.A.start]
        state[:, lay.A] = (np.einsum("bi,bin->bn", head, k.force_matrix)
                           + k.constant_force) * k.inv_mass

    def outputs(self, state: np.ndarray, out: np.ndarray) -> None:
        """BatchKernel.outputs as a dense product."""
        k = self.kernel
        out[...] = np.einsum("bi,bio->bo", state, k.output_matrix) + k.output_offset


class FlexibleKernel:
    """The flexible track's step with NumPy arrays, for ``integrate``'s NumPy loop.

    ``evaluate(state, offset)`` is called once per step by rackdyn.rom.dynamics.integrator: it
    adds the track's contact displacements to the offsets, evaluates the vehicle, advances the
    track by Zhai's scheme with the same forces and moves the window when due (plain forms:
    ``FlexibleTrack.contact_weights``, ``accelerations``, ``shift_state``,
    ``rack_fastener_forces``, ``joint_openings``). ``outputs`` appends the track outputs
    (``track_output_names``) to the system's outputs. Built from a CompiledFlexibleKernel
    before its run (the same couplings, stiffness, initial track state and forces).
    """

    def __init__(self, compiled: CompiledFlexibleKernel):
        self.couplings = compiled.couplings
        self.kernel = compiled.kernel
        self.layout = compiled.layout
        self.dt, self.t_start = compiled.dt, compiled.t_start
        self.q = compiled.q.copy()
        self.v = compiled.v.copy()
        self.origin = compiled.origin.copy()
        self.prev = None
        self.step = 0
        self._chunk = None
        self.n_p = compiled.n_p
        self.track_output_channels = compiled.track_output_channels
        self.track_output_names = compiled.track_output_names
        self.output_matrix = compiled.output_matrix
        self._d = np.zeros((len(self.couplings), self.couplings[0].n_channels))
        self._forces = compiled.initial_forces.copy()
        self._lateral = compiled._lateral.copy()  # W_y q at the contacts, last step (NaN: none)
        self._q_eval = self.q.copy()  # the track state the last evaluation used
        self.plastic = compiled.plastic.copy()  # the sleepers' irreversible displacements
        self._plastic_eval = self.plastic.copy()

    def _s(self, b, step):
        return self.couplings[b].reference_position(self.t_start + step * self.dt)

    def _v(self, b, step):
        """The reference's signed speed [m/s] of row b at ``step``."""
        return float(reference_at(self.t_start + step * self.dt,
                                  self.couplings[b].system.motion)[1])

    def _rows(self, b, step):
        """Contact rows of row b at ``step`` (precomputed per chunk) and its window origin."""
        if self._chunk is None or not (self._chunk[0] <= step < self._chunk[0] + CHUNK):
            steps = np.arange(step, step + CHUNK)
            data = []
            for cp in self.couplings:
                s = np.array([cp.reference_position(self.t_start + st * self.dt)
                              for st in steps])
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
                self.plastic[b] = shift_sleepers(self.plastic[b], k,
                                                 cp.track.params.segment_bays)
                self.origin[b] = origin
            speed = self._v(b, self.step)
            wq = w.displacement(self.q[b])
            d = wq + w.local * self._forces[b]
            r = w.rate(self.q[b], self.v[b], speed)
            self._d[b] = d
            # the rail's share of the lateral creep forces (compiled_flexible.rail_creep_share)
            lat, con = wq[N_WHEELS:2 * N_WHEELS], cp.system.contact
            if np.all(np.isfinite(self._lateral[b])):
                normal = np.maximum(state[b, self.layout.NF], 0.0)
                fc = state[b, self.layout.FC]
                tangent = np.array([saturation_tangent(math.hypot(fc[2 * i], fc[2 * i + 1]),
                                                       con.friction * normal[i])
                                    for i in range(N_WHEELS)])
                state[b, self.layout.FC.start + 1:self.layout.FC.stop:2] += (
                    con.creep.f22 / con.relaxation_length
                    * (normal / con.reference_load) ** (2.0 / 3.0) * tangent
                    * (lat - self._lateral[b]))
            self._lateral[b] = lat
            off[b] += _channel_offsets(cp, d, r)
            rows.append(w)
        self._q_eval[...] = self.q
        self._plastic_eval[...] = self.plastic
        self.kernel.evaluate(state, off)
        acc = np.empty_like(self.q)
        for b, cp in enumerate(self.couplings):
            forces = cp.contact_forces(state[b], self.n_p)
            self._forces[b] = forces
            acc[b] = cp.track.accelerations(self.q[b], self.v[b], rows[b], forces)
            acc[b] += cp.track.rail_axial_load(
                self._s(b, self.step) + cp.system.wheel_x - self.origin[b], cp.wheel_rails,
                -state[b, self.layout.FC.start:self.layout.FC.stop:2]) / cp.track.mass
            sl = cp.track.sleeper_dof(np.arange(cp.track.n_sleepers), 3)
            acc[b][sl] += (cp.track.ballast_correction(self.q[b], self.plastic[b])
                           / cp.track.mass[sl])
        zhai_update(self.q, self.v, acc, self.prev, self.dt)  # Zhai (1996), psi = phi = 1/2
        self.prev = acc
        self.step += 1

    def outputs(self, state, out):
        """Base outputs then the track outputs of the last evaluation into out (batch, n_out)."""
        n_base = self.kernel.output_matrix.shape[-1]  # (batch, size, n_out)
        self.kernel.outputs(state, out[:, :n_base])
        for b, cp in enumerate(self.couplings):
            out[b, n_base:] = track_output_values(cp, self._q_eval[b], self._d[b],
                                                  self._s(b, self.step - 1), self.origin[b],
                                                  self._plastic_eval[b])
