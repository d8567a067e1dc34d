"""The batched compiled right-hand side of coupled systems (:class:`BatchKernel`).

The channels and generalised forces of a batch of operating points of one case as sparse
products (B, Z and the output rows in compressed-column form, built once here), the contact
laws of rackdyn.rom.contact between them, evaluated by rackdyn.rom.dynamics.compiled. The
systems are built by rackdyn.rom.dynamics.system (module docstring there: the state row and
its parts); the same kernel serves the time loop, the static equilibrium and the
linearisation. A module of its own so that the static equilibrium
(rackdyn.rom.dynamics.equilibrium) evaluates systems without importing their builder.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from rackdyn.rom.dynamics.layout import WHEEL_SIDE, Layout

if TYPE_CHECKING:
    from rackdyn.rom.dynamics.system import CoupledSystem

__all__ = ["BatchKernel"]


def _sparse_columns(dense_stack: np.ndarray):
    """Compressed columns of a stack of matrices (batch, rows, cols) with one shared pattern.

    Returns (ptr (cols + 1,), idx (nnz,), val (batch, nnz)): column c has the rows
    idx[ptr[c]:ptr[c + 1]] and, for batch row b, the values val[b, ptr[c]:ptr[c + 1]].
    """
    mats = np.asarray(dense_stack, float)
    pattern = np.any(mats != 0.0, axis=0)  # (rows, cols)
    rows, cols = np.nonzero(pattern.T)  # column-major order: (col, row) pairs
    ptr = np.zeros(pattern.shape[1] + 1, np.int64)
    np.add.at(ptr, rows + 1, 1)
    ptr = np.cumsum(ptr)
    idx = cols.astype(np.int64)
    val = np.ascontiguousarray(mats[:, idx, rows])
    return ptr, idx, val


def _column_of(ptr: np.ndarray) -> np.ndarray:
    """Column index of every entry of a compressed-column pointer array."""
    return np.repeat(np.arange(ptr.size - 1), np.diff(ptr))


def _wheel_parameter(system: CoupledSystem, name: str) -> float:
    """One entry of the compiled kernel's contact parameter vector (SI)."""
    con = system.contact
    if name == "relaxation_rate":
        return system.relaxation_rate
    if name == "f23":  # the spin-lateral coupling follows the rolling direction (module doc)
        return system.direction * con.creep.f23
    if name in ("f11", "f22", "f33"):
        return getattr(con.creep, name)
    return getattr(con, name)


def _layout_vector(lay: Layout) -> np.ndarray:
    from rackdyn.rom.dynamics.compiled import LAYOUT_FIELDS

    out = []
    for name in LAYOUT_FIELDS:
        if name == "n_creep_parts":
            out.append(lay.SV.stop - lay.SV.start)
            continue
        value = getattr(lay, name)
        out.append(value.start if isinstance(value, slice) else value)
    return np.array(out, np.int64)


class BatchKernel:
    """Right-hand side of a batch of operating points of one case (compiled, sparse).

    Parameters
    ----------
    systems : sequence of CoupledSystem
        Same case and layout; grade and speed may differ.
    stiffness : rackdyn.rom.contact.mesh_force.LoopTable or periodic stiffness
        k(x) [N/m] of the pinion's rack position (a FourierSeries or StiffnessTable is
        tabulated with rackdyn.rom.contact.mesh_force.tabulate_stiffness).

    Notes
    -----
    :meth:`evaluate` reads q, q', F_c from ``state`` (shape (batch, layout.size)) and the
    channel offsets (batch, nq), and writes the algebraic forces, q'' and F_c' (and the
    channels) into ``state`` in place, through rackdyn.rom.dynamics.compiled.evaluate_batch
    (the function the time loop runs). The dense NumPy form of the same products, the test
    reference of the sparse ones, is rackdyn.rom.dynamics._reference.DenseKernel.
    """

    def __init__(self, systems, stiffness):
        from rackdyn.rom.contact.mesh_force import LoopTable, tabulate_stiffness

        systems = list(systems)
        if not systems:
            raise ValueError("systems is empty; allowed: at least one CoupledSystem")
        s0 = systems[0]
        lay = s0.layout
        for s in systems[1:]:
            if s.layout != lay or s.case is not s0.case or s.direction != s0.direction:
                raise ValueError("systems must share one case and layout (batch of one case)")
        if not isinstance(stiffness, LoopTable):
            stiffness = tabulate_stiffness(stiffness)
        if not isinstance(stiffness, LoopTable):
            raise ValueError(
                f"stiffness={stiffness!r} is not allowed; allowed: a periodic stiffness "
                "(FourierSeries, StiffnessTable, LoopTable) for the compiled time loop"
            )
        n_tab = stiffness.values.shape[0] if stiffness.values.ndim == 2 else 1
        if n_tab not in (1, lay.n_lamellae):  # 1: the pinion's total (e.g. a linearisation)
            raise ValueError(f"stiffness has {n_tab} lamella tables for {lay.n_lamellae} "
                             "meshes per pinion; allowed: 1 or one per lamella")
        self.reverse_rows = np.zeros(1, np.int64)  # the single mesh: k_r(x) = k_m(-x)
        if n_tab > 1:
            from rackdyn.rom.contact.lamella_mesh import mirror_lamellae

            mirror = mirror_lamellae(s0.case)
            if mirror is None and any(math.isfinite(s.backlash) for s in systems):
                rk = s0.case.rack
                raise ValueError(
                    f"[rack] lamella_stagger_pitch = {rk.lamella_stagger:g} with "
                    f"lamella_thickness_mm = {[t * 1e3 for t in rk.lamella_thickness]!r}: a "
                    "lamella whose teeth have no mirror-image lamella of its thickness has no "
                    "reverse-flank stiffness for one mesh per lamella; allowed: a stagger of "
                    "0 or 1/lamellae (Abt) with equal lamella thicknesses, two lamellae at 1/2 "
                    "of any thicknesses (or the one-sided mesh, build_system(..., "
                    "backlash=inf))")
            self.reverse_rows = (np.arange(n_tab, dtype=np.int64) if mirror is None
                                 else mirror)
        self.systems = systems
        self.layout = lay
        self.batch = len(systems)
        self.stiffness = stiffness
        self.kinematics = np.stack([s.kinematics for s in systems])
        self.force_matrix = np.stack([s.force_matrix for s in systems])
        self.constant_force = np.ascontiguousarray(np.stack([s.constant_force for s in systems]))
        self.inv_mass = 1.0 / s0.mass
        self.output_matrix = np.stack([s.output_matrix for s in systems])
        self.output_offset = np.ascontiguousarray(np.stack([s.output_offset for s in systems]))
        self.excitation_matrix = np.stack([s.excitation_matrix for s in systems])
        self.constant_offset = np.stack([s.constant_offset for s in systems])
        self.ex = _sparse_columns(self.excitation_matrix)  # offsets over e
        self.li = _layout_vector(lay)
        self.ch = _sparse_columns(self.kinematics)  # channels over [q, q']
        # forces: -K, -C on their shared pattern (q_j, q'_j) and the nonlinear columns
        fm = self.force_matrix
        n = lay.n
        nonlinear = _sparse_columns(fm[:, lay.FC.start :, :])
        self.fz = (nonlinear[0], nonlinear[1] + lay.FC.start, nonlinear[2])
        lin = _sparse_columns(np.abs(fm[:, :n, :]) + np.abs(fm[:, n : 2 * n, :]))  # union
        self.fl = (lin[0], lin[1], np.ascontiguousarray(np.stack(
            [fm[:, lin[1], _column_of(lin[0])], fm[:, n + lin[1], _column_of(lin[0])]],
            axis=-1)))
        self.out = _sparse_columns(self.output_matrix)  # outputs over the whole row
        from rackdyn.rom.dynamics.compiled import WHEEL_PARAMETERS

        self.wheel_parameters = np.array([
            [_wheel_parameter(s, name) for name in WHEEL_PARAMETERS] for s in systems
        ])
        self.mesh_damping = np.ascontiguousarray(np.stack([s.mesh_damping for s in systems]))
        self.backlash = np.ascontiguousarray(
            [[s.backlash] * lay.n_pinions for s in systems], dtype=float).reshape(
                len(systems), lay.n_pinions)
        self.sin_alpha = np.ascontiguousarray(
            [math.sin(p.pressure_angle) for p in s0.vehicle.pinions], dtype=float)
        self.motion = np.ascontiguousarray(np.stack([s.motion for s in systems]))
        self.side = np.ascontiguousarray(WHEEL_SIDE)
        self._vehicle = None

    def copies(self, count: int) -> BatchKernel:
        """A kernel of ``count`` rows, each this one-row kernel's system: its compiled
        arguments (the compressed columns' values and the per-row parameters) repeated, the
        dense matrices it was built from shared as read-only views (``numpy.broadcast_to``).

        The same arrays as ``BatchKernel([system] * count, stiffness)`` has, row for row,
        without stacking ``count`` copies of the dense matrices and compressing the stack
        again: that took 20-60 ms per Newton solve of the statics (2 m + 1 rows of the
        Jacobian's central differences, rackdyn.rom.dynamics.equilibrium), 0.4 s of a
        command on the flexible track, whose statics solve seven times (profiled,
        docs/performance.md). tests/test_system.py holds it to the stacked kernel."""
        if self.batch != 1:
            raise ValueError(f"copies of a kernel of {self.batch} rows; allowed: a kernel of "
                             "one row")
        count = int(count)
        if count < 1:
            raise ValueError(f"count={count!r} is not allowed; allowed: integers >= 1")
        new = object.__new__(BatchKernel)
        new.__dict__.update(self.__dict__)
        new.systems = self.systems * count
        new.batch = count

        def rows(a):  # a (1, ...) C-contiguous array -> (count, ...), C-contiguous
            return np.repeat(a, count, axis=0)

        for name in ("kinematics", "force_matrix", "output_matrix", "excitation_matrix"):
            view = getattr(self, name)
            new.__dict__[name] = np.broadcast_to(view, (count, *view.shape[1:]))
        for name in ("constant_force", "output_offset", "constant_offset", "wheel_parameters",
                     "mesh_damping", "backlash", "motion"):
            new.__dict__[name] = rows(getattr(self, name))
        new.ex = (self.ex[0], self.ex[1], rows(self.ex[2]))
        new.ch = (self.ch[0], self.ch[1], rows(self.ch[2]))
        new.fz = (self.fz[0], self.fz[1], rows(self.fz[2]))
        new.fl = (self.fl[0], self.fl[1], rows(self.fl[2]))
        new.out = (self.out[0], self.out[1], rows(self.out[2]))
        new._vehicle = None
        return new

    def vehicle(self):
        """The vehicle's linear part for the compiled loops
        (rackdyn.rom.dynamics.compiled.Vehicle)."""
        from rackdyn.rom.dynamics.compiled import Vehicle

        if self._vehicle is None:
            self._vehicle = Vehicle(self.li, *self.ch, *self.fl, *self.fz, self.constant_force,
                                    self.inv_mass)
        return self._vehicle

    def contact(self):
        """The contact laws' parameters (rackdyn.rom.dynamics.compiled.Contact)."""
        from rackdyn.rom.dynamics.compiled import Contact

        return Contact(self.wheel_parameters, self.mesh_damping, self.side, self.backlash,
                       self.sin_alpha)

    def mesh(self):
        """The mesh stiffness table (rackdyn.rom.dynamics.compiled.MeshTable)."""
        from rackdyn.rom.dynamics.compiled import MeshTable

        k = self.stiffness
        values = k.values if k.values.ndim == 2 else k.values[None, :]
        share = getattr(k, "damping_share", None)
        share = np.ones(1) if share is None else np.ascontiguousarray(share, float)
        rack = self.systems[0].case.rack
        widths = (np.asarray(rack.lamella_thickness, float) if values.shape[0] > 1 else
                  np.array([sum(rack.lamella_thickness) / rack.lamellae]))
        return MeshTable(float(k.period), float(k.step), values, share, widths,
                         float(rack.pinion_face_overhang), self.reverse_rows)

    def record(self, hist):
        """The output rows with the record ``hist`` (batch, n_out, records)
        (rackdyn.rom.dynamics.compiled.Record)."""
        from rackdyn.rom.dynamics.compiled import Record

        return Record(hist, *self.out, self.output_offset)

    def offsets(self, excitation) -> np.ndarray:
        """Channel offsets (..., batch, nq) from excitation vectors (..., batch, ne)."""
        e = np.asarray(excitation, float)
        return self.constant_offset + np.einsum("...bi,biq->...bq", e, self.excitation_matrix)

    def _check(self, state: np.ndarray, offset) -> np.ndarray:
        if state.shape != (self.batch, self.layout.size) or state.dtype != np.float64:
            raise ValueError(
                f"state has shape {state.shape}; allowed: float ({self.batch}, "
                f"{self.layout.size})"
            )
        # a writable copy: a broadcast view of one row of the batch's shape is read-only,
        # another type for numba, and a second specialisation of the kernel to load (6 ms
        # of each command) besides the one of a batch of several rows
        return np.array(np.broadcast_to(offset, (self.batch, self.layout.nq)), dtype=float,
                        order="C")

    def evaluate(self, state: np.ndarray, offset: np.ndarray) -> None:
        """Fill the forces, q'' and F_c' of ``state`` (batch, size) in place.

        Parameters
        ----------
        state : numpy.ndarray, shape (batch, layout.size)
            Rows with q [m, rad], q' [m/s, rad/s] and F_c [N] set (C-contiguous).
        offset : numpy.ndarray, shape (batch, nq)
            Channel offsets at this time (:meth:`offsets`).
        """
        from rackdyn.rom.dynamics.compiled import evaluate_batch

        off = self._check(state, offset)
        evaluate_batch(state, off, self.vehicle(), self.contact(), self.mesh())

    def outputs(self, state: np.ndarray, out: np.ndarray) -> None:
        """Write the output channels of ``state`` (batch, size) into out (batch, n_out)."""
        from rackdyn.rom.dynamics.compiled import outputs_batch

        outputs_batch(state, out, self.record(out[:, :, None]))
