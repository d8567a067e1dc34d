"""The compiled right-hand side and Zhai time loop (numba, one function per concern).

State row of one operating point (rackdyn.rom.dynamics.system.Layout)::

    [q | q' | F_c | N, F_fl, M_z, F_m, k_m | q'', F_c' | qc]

One step of one row (:func:`evaluate_row`):

1. channels qc = [q, q'] B + offset(t) as a sparse product (:func:`row_channels`; B in
   compressed-column form over the channels);
2. the contact laws of rackdyn.rom.contact (:func:`row_contact`): per wheel Hertz, flange and
   Kalker creep with Shen-Hedrick-Elkins saturation and the creep-force lag, per pinion (or
   per pinion disc, one mesh per lamella: :func:`row_lamellae`) the stiffness table lookup
   and both flanks' mesh forces with the backlash;
3. q'' = M^-1 (F_0 + Z [row head]) as a sparse product (:func:`row_accelerations`; Z holds
   -K, -C on one shared pattern and the generalised-force columns of the nonlinear forces).

:func:`zhai_steps` advances a batch over a chunk of steps with Zhai's explicit scheme
(rackdyn.rom.dynamics.integrator) and records the outputs (sparse rows over the state row)
without leaving compiled code. It runs the products of :func:`evaluate_row` by entries
(:func:`entry_channels`, :func:`entry_accelerations`: the same sums in the same order, one
flat loop over the nonzeros instead of one short loop per row) and calls the same
:func:`row_contact`. The static equilibrium and the linearisation evaluate the
same :func:`evaluate_batch`, so all three see identical physics.

Interface for extra linear DOFs
-------------------------------
Arguments travel as a few typed structures, one per concern (:class:`Vehicle`: layout and the
sparse B and Z; :class:`Contact`: the contact laws' parameters; :class:`MeshTable`: the mesh
stiffness; :class:`Record`: the record and its output rows; :class:`Steps`: the chunk and its
record schedule), so a new concern adds a structure, not a dozen positional arrays.

The loop never assumes what the DOFs are: every linear element lives in the sparse rows of
Z (stiffness and damping, ``f_ptr/f_idx/f_val``), M is diagonal (``inv_mass``) and each contact
sees the DOFs only through its channel row in B (``ch_ptr/ch_idx/ch_val``) and its
generalised-force column in Z. Rails, sleepers, ballast and rack as extra DOFs with a lumped
or modal (diagonal) mass and sparse K, C therefore need (a) their rows appended to q, (b) their
K, C entries added to Z, (c) the contact-point weights (shape functions of the wheel and
pinion positions on the rail/rack) in the channel rows and the matching force columns. With
moving contacts those weights depend on time: the flexible track's loop
(rackdyn.rom.dynamics.compiled_flexible) computes them per step from the contact positions
and adds the track's contact displacements to the channel offsets; the contact laws do not
change.

Compile time: the first call in a fresh environment compiles (``cache=True`` stores the
machine code next to the module, in ``__pycache__``); later processes load it.
``python benchmarks/bench_dynamics.py`` reports both times.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.rom.contact.lamella_mesh import contact_width_factor
from rackdyn.rom.contact.mesh_force import two_flank_mesh_force_tables
from rackdyn.rom.contact.wheel_rail import creep_forces_at, flange_force, hertz_force_and_cube_root
from rackdyn.rom.kernel_options import NO_REFERENCE_COUNTS
from rackdyn.rom.track.excitation import ramp_scalar, spline_slope, spline_value
from rackdyn.rom.vehicle.motion import reference_at, speed_factors

__all__ = [
    "Contact",
    "Excitation",
    "LAYOUT_FIELDS",
    "MeshTable",
    "Record",
    "Steps",
    "Vehicle",
    "WHEEL_PARAMETERS",
    "entry_accelerations",
    "entry_channels",
    "entry_order",
    "evaluate_batch",
    "evaluate_row",
    "excitation_offsets",
    "outputs_batch",
    "row_accelerations",
    "row_channels",
    "row_contact",
    "vehicle_entries",
    "row_lamellae",
    "zhai_advance",
    "zhai_steps",
]

LAYOUT_FIELDS = ("n", "n_pinions", "X", "V", "FC", "NF", "FL", "MZ", "FM", "KM", "A", "DFC",
                 "QC", "HZ", "LAT", "CR", "MD", "MR", "MX", "nq", "size", "FR", "TQ", "IN",
                 "LZ", "LZR", "PI", "FF", "SV", "SG", "TR", "n_actuators", "n_creep_parts",
                 "n_lamellae", "FJ", "EJ", "EJR", "KW", "n_kw")
"""Order of the integer layout vector (slice starts; HZ..MX, LZ..TR and EJ, EJR, KW are
offsets inside QC). Fields are only appended: the earlier ones keep their positions."""

# positions in the layout vector of the fields after ``size``
L_FR, L_TQ, L_IN, L_LZ, L_LZR, L_PI, L_FF, L_SV, L_SG, L_TR, L_NA, L_NSV = (
    LAYOUT_FIELDS.index(f) for f in ("FR", "TQ", "IN", "LZ", "LZR", "PI", "FF", "SV", "SG",
                                     "TR", "n_actuators", "n_creep_parts"))
# one mesh per lamella (rackdyn.rom.contact.lamella_mesh) and the rack's lateral offset
L_NJ, L_FJ, L_EJ, L_EJR, L_KW, L_NKW = (LAYOUT_FIELDS.index(f) for f in (
    "n_lamellae", "FJ", "EJ", "EJR", "KW", "n_kw"))

WHEEL_PARAMETERS = ("hertz_g", "reference_load", "f11", "f22", "f23", "f33", "friction",
                    "flange_clearance", "flange_stiffness", "relaxation_rate")
"""Order of the per-row contact parameter vector (SI: m/N^(2/3), N, N, N, N m, N m^2, -, m,
N/m, 1/s)."""

N_WHEELS = 8

RECORD_BLOCK = 64
"""Records :func:`zhai_steps` gathers before storing them channel by channel."""


class Vehicle(NamedTuple):
    """The vehicle's linear part for the compiled loops (built by
    rackdyn.rom.dynamics.system.BatchKernel.vehicle): the layout vector and the sparse B and Z.
    Per-row values lead with the batch index b.

    Attributes
    ----------
    li : (len(LAYOUT_FIELDS),) int -- the layout vector
    ch_ptr, ch_idx, ch_val : channels qc = [q, q'] B + offset, B by channel (ch_val (b, nnz))
    l_ptr, l_idx, l_val : the linear springs and dampers of Z by DOF (l_val (b, nnz, 2):
        (-K_ji, -C_ji) on q_j and q'_j)
    f_ptr, f_idx, f_val : the generalised-force columns of the nonlinear forces and creep
        states (f_val (b, nnz)), over the row entries from F_c on
    f0 : (b, n) N -- constant forces F_0
    inv_mass : (n,) 1/kg, 1/(kg m^2) -- M^-1 (diagonal)
    """

    li: np.ndarray
    ch_ptr: np.ndarray
    ch_idx: np.ndarray
    ch_val: np.ndarray
    l_ptr: np.ndarray
    l_idx: np.ndarray
    l_val: np.ndarray
    f_ptr: np.ndarray
    f_idx: np.ndarray
    f_val: np.ndarray
    f0: np.ndarray
    inv_mass: np.ndarray


class Contact(NamedTuple):
    """The contact laws' parameters: ``wp`` (b, len(WHEEL_PARAMETERS)) per row (SI, order of
    WHEEL_PARAMETERS), ``cm`` (b, P) mesh damping N s/m, ``side`` (8,) +1 left, -1 right,
    ``bn`` (b, P) the backlash along the line of action m (inf: one-sided mesh), ``sa`` (P,)
    sin of the pressure angle."""

    wp: np.ndarray
    cm: np.ndarray
    side: np.ndarray
    bn: np.ndarray
    sa: np.ndarray


class MeshTable(NamedTuple):
    """The mesh stiffness as periodic tables (rackdyn.rom.contact.mesh_force.LoopTable):
    period m, step m, ``values`` (J, points) N/m -- one row for the single mesh, one per
    lamella for one mesh per lamella (rackdyn.rom.contact.lamella_mesh.LamellaLoopTable) --
    and ``damping_share`` (J,) each lamella's part of the pinion's mesh damping; ``widths``
    (J,) m each table's contact width and ``overhang`` m the pinion face's past the rack
    (the rack's lateral offset, rackdyn.rom.contact.lamella_mesh.contact_width_factor);
    ``reverse`` (J,) int: the row whose mirror image k(-x) is each row's reverse flank
    (rackdyn.rom.contact.lamella_mesh.mirror_lamellae; [0] for the single mesh)."""

    period: float
    step: float
    values: np.ndarray
    damping_share: np.ndarray
    widths: np.ndarray
    overhang: float
    reverse: np.ndarray


class Record(NamedTuple):
    """Where and what the loops record: ``hist`` (b, n_out, records) channel-major, the
    output rows over the state row (``o_ptr``, ``o_idx``, ``o_val`` (b, nnz)) and their
    constant parts ``o_off`` (b, n_out)."""

    hist: np.ndarray
    o_ptr: np.ndarray
    o_idx: np.ndarray
    o_val: np.ndarray
    o_off: np.ndarray


class Steps(NamedTuple):
    """One chunk of a run: steps ``first`` .. first + m - 1 (m the offsets' length), the run's
    ``last`` step (evaluated and recorded, not advanced), ``dt`` s, records at steps
    ``record_start`` + k ``record_every`` from record index ``k_rec``, ``t_start`` the time of
    step 0 (s)."""

    first: int
    last: int
    dt: float
    record_start: int
    record_every: int
    k_rec: int
    t_start: float


class Excitation(NamedTuple):
    """Data of :func:`excitation_offsets` (rackdyn.rom.track.excitation; SI).

    Attributes
    ----------
    t_start, dt : s -- time of step 0, time step
    motion : (b, len(MOTION_FIELDS)) -- each row's reference motion
        (rackdyn.rom.vehicle.motion); wheel_x (8,), pin_x (P,) : m from the vehicle centre
    ramp_start, ramp_length : s -- the fade-in of the irregularity
    x0, dx, coef : the irregularity splines' grid and coefficients
    e_ptr, e_idx, e_val : E sparse by channel (e_val (b, nnz))
    c0 : (b, nq) constant offsets
    tr : int -- position of the channels TR in the channel vector
    """

    t_start: float
    dt: float
    motion: np.ndarray
    wheel_x: np.ndarray
    pin_x: np.ndarray
    ramp_start: float
    ramp_length: float
    x0: float
    dx: float
    coef: np.ndarray
    e_ptr: np.ndarray
    e_idx: np.ndarray
    e_val: np.ndarray
    c0: np.ndarray
    tr: int


@njit(cache=True, inline="always", error_model="numpy")
def row_channels(row, off, veh, b):
    """qc = [q, q'] B + offset (sparse B by channel; row b of ``veh``, a :class:`Vehicle`) into
    the QC part of the row."""
    li, ch_ptr, ch_idx, ch_val = veh.li, veh.ch_ptr, veh.ch_idx, veh.ch_val[b]
    qc0, nq = li[12], li[19]
    for c in range(nq):
        s = off[c]
        for k in range(ch_ptr[c], ch_ptr[c + 1]):
            s += ch_val[k] * row[ch_idx[k]]
        row[qc0 + c] = s


@njit(cache=True, inline="always", error_model="numpy")
def row_contact(row, li, wp, cm, side, mesh, bn, sa):
    """Contact, mesh and drive laws of one row from its channels (rackdyn.rom.contact,
    rackdyn.rom.vehicle.actuators): wheel parameters ``wp``, mesh damping ``cm`` and backlash
    ``bn`` of the row, ``sa`` sin of the pressure angles (:class:`Contact`), ``mesh`` a
    :class:`MeshTable`.

    Per wheel Hertz, flange and Kalker creep with the creepages at the reference speed
    (xi(v0) + f_v slip + f_g xi_geo, rackdyn.rom.vehicle.motion.speed_factors) and the lag's
    rate times r_f; per pinion both flanks (rackdyn.rom.contact.mesh_force.
    two_flank_mesh_force, k_m(x) and k_r(x) = k_m(-x); with the rack's lateral offset both
    flanks' stiffness and damping times the contact width factor), or for one mesh per
    lamella both flanks of every disc (:func:`row_lamellae`); per actuator T = FF - g_pi PI;
    the inputs a_x and w."""
    n_p, n_a = li[1], li[L_NA]
    fc0, nf0, fl0, mz0, fm0, km0, dfc0, qc0 = li[4], li[5], li[6], li[7], li[8], li[9], \
        li[11], li[12]
    hz, lat, cr, md, mr, mx = qc0 + li[13], qc0 + li[14], qc0 + li[15], qc0 + li[16], \
        qc0 + li[17], qc0 + li[18]
    lz, lzr, sv, sg, tr = qc0 + li[L_LZ], qc0 + li[L_LZR], qc0 + li[L_SV], qc0 + li[L_SG], \
        qc0 + li[L_TR]
    f_v, f_g, relax = row[tr + 4], row[tr + 5], wp[9] * row[tr + 6]
    parts = li[L_NSV] > 0  # the creepages' parts: only in a run whose speed varies
    inv_root0 = 1.0 / np.cbrt(wp[1])  # N_0^(-1/3): (N/N_0)^(1/3) from the Hertz root
    for w in range(N_WHEELS):
        normal, root = hertz_force_and_cube_root(row[hz + w], wp[0])
        row[nf0 + w] = normal
        row[fl0 + w] = flange_force(row[lat + w], side[w], wp[7], wp[8])
        c = 3 * w
        xi_x, xi_y, xi_sp = row[cr + c], row[cr + c + 1], row[cr + c + 2]
        if parts:
            xi_x += f_v * row[sv + c] + f_g * row[sg + c]
            xi_y += f_v * row[sv + c + 1] + f_g * row[sg + c + 1]
            xi_sp += f_v * row[sv + c + 2] + f_g * row[sg + c + 2]
        fx, fy, mz = creep_forces_at(xi_x, xi_y, xi_sp, normal, root * inv_root0, wp[2],
                                     wp[3], wp[4], wp[5], wp[6])
        row[mz0 + w] = mz
        row[dfc0 + 2 * w] = (fx - row[fc0 + 2 * w]) * relax
        row[dfc0 + 2 * w + 1] = (fy - row[fc0 + 2 * w + 1]) * relax
    fr0 = li[L_FR]
    n_l = mesh.values.shape[0]
    for j in range(n_p):
        if n_l > 1:  # one mesh per lamella
            row_lamellae(row, li, j, cm[j], bn[j], sa[j], mesh)
            continue
        c, f = cm[j], 1.0
        if li[L_NKW] > 0:  # the rack's lateral offset narrows the contact
            f = contact_width_factor(row[qc0 + li[L_KW] + j], mesh.overhang, mesh.widths[0])
            c = f * c
        row[fm0 + j], row[fr0 + j], row[km0 + j] = two_flank_mesh_force_tables(
            row[mx + j], row[md + j], row[mr + j], row[lz + j], row[lzr + j], c, bn[j],
            sa[j], (mesh.period, mesh.step, mesh.values[0]), mesh.values[0], f)
    tq0, pi, ff, g_pi = li[L_TQ], qc0 + li[L_PI], qc0 + li[L_FF], row[tr + 8]
    for k in range(n_a):
        row[tq0 + k] = row[ff + k] - g_pi * row[pi + k]
    in0 = li[L_IN]
    row[in0] = row[tr]
    row[in0 + 1] = row[tr + 3]


@njit(cache=True, inline="always", error_model="numpy")
def row_lamellae(row, li, j, cm, bn, sa, mesh):
    """Pinion j's meshes, one per lamella (rackdyn.rom.contact.lamella_mesh), each disc with
    both flanks and the backlash (rackdyn.rom.contact.mesh_force.two_flank_mesh_force_tables).

    Disc l's working-flank compression is the pinion's plus the lamella's rack error
    (channels EJ, EJR), delta_l = delta + e_l; its reverse flank's
    delta_r,l = -delta_l - 2 sin(alpha) dz - b_n with the pinion's lift dz (LZ, LZR: one hub,
    one lift for all discs); the working flank's stiffness f_l k_l(x), the reverse flank's
    f_l k_l'(-x) with l' = ``mesh.reverse[l]`` the lamella whose teeth are the mirror image of
    l's (rackdyn.rom.contact.lamella_mesh.mirror_lamellae), damping f_l w_l c_m on both (f_l
    the contact width left by the rack's lateral offset, channel KW, 1 without). The disc's
    working-flank force goes to FJ; the pinion's working and reverse forces FM, FR and its
    stiffness KM are the sums over its discs (the discs share the hub's kinematics, so the
    sums carry the generalised forces)."""
    n_l, qc0 = mesh.values.shape[0], li[12]
    x, d, r = row[qc0 + li[18] + j], row[qc0 + li[16] + j], row[qc0 + li[17] + j]
    lz, lzr = row[qc0 + li[L_LZ] + j], row[qc0 + li[L_LZR] + j]
    ej, ejr, fj = qc0 + li[L_EJ] + j * n_l, qc0 + li[L_EJR] + j * n_l, li[L_FJ] + j * n_l
    lateral = row[qc0 + li[L_KW] + j] if li[L_NKW] > 0 else 0.0
    k_sum, f_sum, r_sum = 0.0, 0.0, 0.0
    for m in range(n_l):
        w = contact_width_factor(lateral, mesh.overhang, mesh.widths[m])
        f_w, f_r, k = two_flank_mesh_force_tables(
            x, d + row[ej + m], r + row[ejr + m], lz, lzr, w * cm * mesh.damping_share[m], bn,
            sa, (mesh.period, mesh.step, mesh.values[m]), mesh.values[mesh.reverse[m]], w)
        row[fj + m] = f_w
        k_sum += k
        f_sum += f_w
        r_sum += f_r
    row[li[9] + j] = k_sum
    row[li[8] + j] = f_sum
    row[li[L_FR] + j] = r_sum


@njit(cache=True, inline="always", error_model="numpy")
def row_accelerations(row, veh, b):
    """q'' = M^-1 (F_0 + Z head) into the A part of the row (row b of ``veh``).

    Z in two sparse parts by DOF: the linear springs and dampers (-K, -C share one pattern:
    l_val[k] = (-K_ji, -C_ji) on q_j and q'_j) and the generalised-force columns of the
    nonlinear forces and creep states (f_*, over the head entries from F_c on).
    """
    li, l_ptr, l_idx, l_val = veh.li, veh.l_ptr, veh.l_idx, veh.l_val[b]
    f_ptr, f_idx, f_val, f0, inv_mass = veh.f_ptr, veh.f_idx, veh.f_val[b], veh.f0[b], \
        veh.inv_mass
    n, v0, a0 = li[0], li[3], li[10]
    for i in range(n):
        s = f0[i]
        for k in range(l_ptr[i], l_ptr[i + 1]):
            j = l_idx[k]
            s += l_val[k, 0] * row[j] + l_val[k, 1] * row[v0 + j]
        for k in range(f_ptr[i], f_ptr[i + 1]):
            s += f_val[k] * row[f_idx[k]]
        row[a0 + i] = s * inv_mass[i]


@njit(cache=True)
def entry_order(ptr):
    """The entries of a compressed pattern (ptr of length rows + 1) interleaved across rows:
    (rows, order), both (ptr[-1],) int64, ``order`` the entries' pattern indices and ``rows``
    the row of each: first every row's first entry (rows in turn), then every row's second,
    and so on.

    Each row's entries keep their pattern order, so a row's sum adds the same terms in the
    same order as the pattern's own (the same bits, tests/test_compiled.py). Why: the time
    loop's products accumulate into the row (``row[r] += v * row[j]``); in pattern order
    consecutive entries update the same row, a chain of dependent load-add-store steps the
    processor runs one after another (each waits for the last store), while interleaved
    rows' updates are independent and overlap. Measured on the default case's lumped step:
    2.16 against 1.83 us (docs/performance.md).
    """
    n_rows = ptr.size - 1
    longest = 0
    for i in range(n_rows):
        longest = max(longest, ptr[i + 1] - ptr[i])
    rows = np.empty(ptr[-1], np.int64)
    order = np.empty(ptr[-1], np.int64)
    k = 0
    for rank in range(longest):
        for i in range(n_rows):
            if ptr[i] + rank < ptr[i + 1]:
                order[k] = ptr[i] + rank
                rows[k] = i
                k += 1
    return rows, order


@njit(cache=True)
def vehicle_entries(veh):
    """The vehicle's three sparse products (a :class:`Vehicle`) by entries in
    :func:`entry_order`, as the time loops take them: ((rows, idx, val) of the channels B,
    of the springs and dampers, of the force columns), each ``val`` every row's values
    (b, nnz) or (b, nnz, 2) in that order (:func:`entry_channels`,
    :func:`entry_accelerations`)."""
    ch_rows, ch_ord = entry_order(veh.ch_ptr)
    l_rows, l_ord = entry_order(veh.l_ptr)
    f_rows, f_ord = entry_order(veh.f_ptr)
    return ((ch_rows, veh.ch_idx[ch_ord], veh.ch_val[:, ch_ord]),
            (l_rows, veh.l_idx[l_ord], veh.l_val[:, l_ord]),
            (f_rows, veh.f_idx[f_ord], veh.f_val[:, f_ord]))


@njit(cache=True, inline="always", error_model="numpy")
def entry_channels(row, off, li, ch_rows, ch_idx, ch_val):
    """:func:`row_channels` by entries: one flat loop over the nonzeros of B.

    Same sums in the same order as :func:`row_channels` (each channel starts at its offset and
    adds its entries in pattern order), so the same bits (tests/test_compiled.py). Why a
    second form: the compressed form's inner loops have 0-6 entries, and the exit of each
    short loop of varying length is a mispredicted branch; one loop over all entries with
    the row of each entry has none. Profiled: 13 % of the time loop. The entries come in
    :func:`entry_order` (interleaved across rows: ``ch_rows`` that order's rows, ``ch_idx``
    and ``ch_val`` the pattern's arrays taken in it) or in pattern order; either way each
    channel adds its entries in pattern order. The compressed form stays the interface
    (evaluate_row, the statics).
    """
    qc0, nq = li[12], li[19]
    for c in range(nq):
        row[qc0 + c] = off[c]
    for k in range(ch_rows.size):
        row[qc0 + ch_rows[k]] += ch_val[k] * row[ch_idx[k]]


@njit(cache=True, inline="always", error_model="numpy")
def entry_accelerations(row, li, l_rows, l_idx, l_val, f_rows, f_idx, f_val, f0, inv_mass):
    """:func:`row_accelerations` by entries (same sums in the same order, see
    :func:`entry_channels`); the A part of the row is the accumulator."""
    n, v0, a0 = li[0], li[3], li[10]
    for i in range(n):
        row[a0 + i] = f0[i]
    for k in range(l_rows.size):
        j = l_idx[k]
        row[a0 + l_rows[k]] += l_val[k, 0] * row[j] + l_val[k, 1] * row[v0 + j]
    for k in range(f_rows.size):
        row[a0 + f_rows[k]] += f_val[k] * row[f_idx[k]]
    for i in range(n):
        row[a0 + i] *= inv_mass[i]


@njit(cache=True, inline="always", error_model="numpy")
def evaluate_row(row, off, veh, con, mesh, b):
    """Channels, contact forces, q'' and F_c' of state row b, in place (``veh``
    :class:`Vehicle`, ``con`` :class:`Contact`, ``mesh`` :class:`MeshTable`)."""
    row_channels(row, off, veh, b)
    row_contact(row, veh.li, con.wp[b], con.cm[b], con.side, mesh, con.bn[b], con.sa)
    row_accelerations(row, veh, b)


@njit(cache=True)
def evaluate_batch(state, off, veh, con, mesh):
    """:func:`evaluate_row` for every row of state (batch, size) with offsets off (batch, nq)."""
    for b in range(state.shape[0]):
        evaluate_row(state[b], off[b], veh, con, mesh, b)


@njit(cache=True)
def outputs_batch(state, out, rec):
    """out[b, o] = o_off[b, o] + sum of the output row o over state[b] (the sparse rows of
    ``rec``, a :class:`Record`; its ``hist`` is not used)."""
    o_ptr, o_idx, o_val, o_off = rec.o_ptr, rec.o_idx, rec.o_val, rec.o_off
    for b in range(state.shape[0]):
        row = state[b]
        for o in range(out.shape[1]):
            s = o_off[b, o]
            for k in range(o_ptr[o], o_ptr[o + 1]):
                s += o_val[b, k] * row[o_idx[k]]
            out[b, o] = s


@njit(cache=True, error_model="numpy")
def zhai_steps(state, prev, offsets, run, rec, veh, con, mesh, forces):
    """Evaluate and advance the batch over the steps run.first .. run.first + m - 1.

    Parameters
    ----------
    state : (batch, size)
        Rows at step ``run.first`` (q, q', F_c set); left at the step after the chunk.
    prev : (batch, n + 16)
        [q'', F_c'] of the previous step (set from the first evaluation when run.first = 0:
        Zhai's first step uses psi = phi = 0).
    offsets : (m, batch, nq)
        Channel offsets of the chunk's steps.
    run : Steps
        The chunk: its first step, the run's last step (evaluated and recorded, not
        advanced), dt, the record schedule (steps record_start + k record_every into
        hist[b, :, k], from k = run.k_rec).
    rec : Record
        ``hist`` (batch, n_out, records), channel-major, so that each operating point's
        (records, n_out) history is one Fortran-ordered block that pandas takes without a
        copy (the transposing copy cost 0.1 s per point, a fifth of the time loop), and the
        sparse output rows.
    veh, con, mesh : Vehicle, Contact, MeshTable
    forces : (m, batch, n) or (0, batch, n)
        The constant force F_0 [N, N m] of each step of the chunk (a grade that varies along
        the track, rackdyn.rom.dynamics.alignment), or none: ``veh.f0`` at every step.

    Returns
    -------
    int
        The next record index.

    Notes
    -----
    Zhai (1996), psi = phi = 1/2: X += dt V + dt^2 (A_n - A_{n-1}/2),
    Y += dt (3/2 A_n - 1/2 A_{n-1}) for Y = [q', F_c] with derivatives [q'', F_c'].
    """
    # the sparse products by entries, interleaved across rows (entry_order), and the record's
    # buffer: made here, so that the loop allocates nothing and runs without reference counts
    o_rows, o_ord = entry_order(rec.o_ptr)
    outputs = (o_rows, rec.o_idx[o_ord], rec.o_val[:, o_ord])
    buf = np.empty((RECORD_BLOCK, rec.hist.shape[1]))
    return _zhai_chunk(state, prev, offsets, run, rec, veh, con, mesh, forces,
                       vehicle_entries(veh), outputs, buf)


@njit(cache=True, error_model="numpy", **NO_REFERENCE_COUNTS)
def _zhai_chunk(state, prev, offsets, run, rec, veh, con, mesh, forces, entries, outputs,
                buf):
    """:func:`zhai_steps`' loop, given the products by entries (:func:`vehicle_entries`), the
    output rows by entries (rows, idx, val (batch, nnz)) and a record buffer (RECORD_BLOCK,
    n_out); compiled without reference counts (rackdyn.rom.kernel_options: 23 a step with
    them)."""
    li = veh.li
    n = li[0]
    v0, a0 = li[3], li[10]
    ny = n + 2 * N_WHEELS
    n_batch = state.shape[0]
    hist = rec.hist
    n_out = hist.shape[1]
    first_step, last_step, dt = run.first, run.last, run.dt
    record_start, record_every, k_rec = run.record_start, run.record_every, run.k_rec
    (ch_rows, ch_idx, ch_val), (l_rows, l_idx, l_val), (f_rows, f_idx, f_val) = entries
    o_rows, o_idx, o_val = outputs
    # The operating points of the batch are independent: each runs the whole chunk in turn,
    # so that its views (row parts, parameters) are made once per chunk, not at every step.
    # Records gather record-major in buf and go to the channel-major hist RECORD_BLOCK at a
    # time: storing one record straight into hist touches n_out pages (one per channel),
    # which cost 0.30-0.35 us per step at 20 s simulated against 0.17-0.19 us.
    k_next = k_rec
    for b in range(n_batch):
        row, pb, hb = state[b], prev[b], hist[b]
        x, y, d = row[:n], row[v0:v0 + ny], row[a0:a0 + ny]
        off_b, chv, lv, fv, f0b = offsets[:, b], ch_val[b], l_val[b], f_val[b], veh.f0[b]
        wpb, cmb, bnb, ob, ov = con.wp[b], con.cm[b], con.bn[b], rec.o_off[b], o_val[b]
        k = k_buf = k_rec
        varying = forces.shape[0] > 0
        for i in range(offsets.shape[0]):
            s = first_step + i
            # evaluate_row by entries (entry_channels: the same sums, faster)
            entry_channels(row, off_b[i], li, ch_rows, ch_idx, chv)
            row_contact(row, li, wpb, cmb, con.side, mesh, bnb, con.sa)
            entry_accelerations(row, li, l_rows, l_idx, lv, f_rows, f_idx, fv,
                                forces[i, b] if varying else f0b, veh.inv_mass)
            if s >= record_start and (s - record_start) % record_every == 0:
                out = buf[k - k_buf]
                for o in range(n_out):
                    out[o] = ob[o]
                for e in range(o_rows.size):
                    out[o_rows[e]] += ov[e] * row[o_idx[e]]
                k += 1
                if k - k_buf == RECORD_BLOCK:
                    _flush_records(hb, buf, k_buf, k)
                    k_buf = k
            if s == last_step:
                break
            zhai_advance(x, y, d, pb, s == 0, dt)
        _flush_records(hb, buf, k_buf, k)
        k_next = k
    return k_next


@njit(cache=True, inline="always")
def _flush_records(hist, buf, k_from, k_to):
    """hist[o, k_from:k_to] = buf[:k_to - k_from, o] (channel by channel)."""
    for o in range(hist.shape[0]):
        h = hist[o]
        for r in range(k_to - k_from):
            h[k_from + r] = buf[r, o]


@njit(cache=True, inline="always")
def zhai_advance(x, y, a, prev, first, dt):
    """Zhai's explicit step (1996, psi = phi = 1/2) in place: x += (y + (a - prev/2) dt) dt on
    the first len(x) entries, y += (3/2 a - 1/2 prev) dt, prev = a; ``first`` takes prev = a
    (psi = phi = 0). As rackdyn.rom.dynamics.integrator.zhai_update (one pass over x: y is
    read before its update)."""
    if first:
        for m in range(a.size):
            prev[m] = a[m]
    nx = x.size
    for m in range(nx):
        d = a[m]
        h = d - 0.5 * prev[m]
        x[m] += (h * dt + y[m]) * dt
        y[m] += (d * 0.5 + h) * dt
        prev[m] = d
    for m in range(nx, a.size):
        d = a[m]
        y[m] += (d * 0.5 + (d - 0.5 * prev[m])) * dt
        prev[m] = d


@njit(cache=True, error_model="numpy")
def excitation_offsets(out, steps, rough, exc):
    """Channel offsets out[i, b, :] = c0[b] + e E at the steps (rackdyn.rom.track.excitation;
    ``exc`` an :class:`Excitation`), and the reference motion's signals in the channels TR.

    The excitation vector e of row b at t = t_start + step dt, the reference at
    (s, v, a_x) = rackdyn.rom.vehicle.motion.reference_at(t) (s = v t at constant speed): rail
    z and y irregularities under the 8 wheels (splines z_left/z_right, y_left/y_right at
    s + x_wheel, faded in by the ramp factor f), the rack's z_v, its rate
    f v dz_v/dx + (df/dt) z_v, the pinion's rack position s + x_pinion, and the feed-forward's
    g_ff, g_ff w, g_ff a_x (rackdyn.rom.vehicle.actuators). ``rough`` False: smooth track
    (f = 0). E is sparse by channel (e_ptr over nq, e_idx into e).
    """
    n_w, n_p = exc.wheel_x.size, exc.pin_x.size
    e = np.empty(2 * n_w + 3 * n_p + 3)
    e_rows, e_ord = entry_order(exc.e_ptr)  # by entries, as in zhai_steps (entry_channels)
    _excitation_chunk(out, steps, rough, exc, e, e_rows, exc.e_idx[e_ord],
                      exc.e_val[:, e_ord])


@njit(cache=True, error_model="numpy", **NO_REFERENCE_COUNTS)
def _excitation_chunk(out, steps, rough, exc, e, e_rows, e_idx, e_val):
    """:func:`excitation_offsets`' loop, given the work vector ``e`` and E by entries
    (:func:`entry_order`: rows, idx, val (batch, nnz)); compiled without reference counts
    (rackdyn.rom.kernel_options): the views of each step (a row of the output, of the
    motion, of E) counted references at every step."""
    t_start, dt, motion, wheel_x, pin_x = exc.t_start, exc.dt, exc.motion, exc.wheel_x, \
        exc.pin_x
    ramp_start, ramp_length, x0, dx, coef = exc.ramp_start, exc.ramp_length, exc.x0, exc.dx, \
        exc.coef
    c0, tr = exc.c0, exc.tr
    n_w = wheel_x.size
    n_p = pin_x.size
    ff = 2 * n_w + 3 * n_p
    for i in range(steps.size):
        t = t_start + steps[i] * dt
        fac, rate = ramp_scalar(t, ramp_start, ramp_length)
        if not rough:
            fac, rate = 0.0, 0.0
        for b in range(motion.shape[0]):
            p = motion[b]
            s, v, ax, g_ff, g_pi = reference_at(t, p)
            w_dir, f_v, f_g, r_f = speed_factors(v, p[1], p[7])
            for w in range(n_w):
                xw = s + wheel_x[w]
                side = w % 2  # 0 left, 1 right
                if fac != 0.0:
                    e[w] = fac * spline_value(xw, x0, dx, coef, side)
                    e[n_w + w] = fac * spline_value(xw, x0, dx, coef, 2 + side)
                else:
                    e[w] = 0.0
                    e[n_w + w] = 0.0
            for j in range(n_p):
                xp = s + pin_x[j]
                if fac != 0.0 or rate != 0.0:
                    zr = spline_value(xp, x0, dx, coef, 4)
                    e[2 * n_w + j] = fac * zr
                    e[2 * n_w + n_p + j] = fac * spline_slope(xp, x0, dx, coef, 4) * v + rate * zr
                else:
                    e[2 * n_w + j] = 0.0
                    e[2 * n_w + n_p + j] = 0.0
                e[2 * n_w + 2 * n_p + j] = xp
            e[ff] = g_ff
            e[ff + 1] = g_ff * w_dir
            e[ff + 2] = g_ff * ax
            ob, eb = out[i, b], e_val[b]
            for q in range(c0.shape[1]):
                ob[q] = c0[b, q]
            for k in range(e_rows.size):
                ob[e_rows[k]] += eb[k] * e[e_idx[k]]
            ob[tr] = ax
            ob[tr + 1] = v
            ob[tr + 2] = s
            ob[tr + 3] = w_dir
            ob[tr + 4] = f_v
            ob[tr + 5] = f_g
            ob[tr + 6] = r_f
            ob[tr + 7] = g_ff
            ob[tr + 8] = g_pi


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
