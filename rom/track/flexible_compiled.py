"""The flexible track's compiled numerics (numba): the track's accelerations, contact rows,
window shift and outputs, for the coupled loop rackdyn.rom.dynamics.compiled_flexible.

The plain formulas are rackdyn.rom.track.flexible's (``FlexibleTrack.contact_weights``,
``hermite``, ``shift_state``, ``accelerations``; the model in that module's docstring); the
functions here are their compiled forms on the loop's vector layout, each tested against the
plain formula (tests/test_compiled_track.py):

* :func:`track_arrays` -- the track as a :class:`TrackArrays`: integer and float data
  (``TRACK_INTS``, ``TRACK_FLOATS``), the masses and M^-1 K, M^-1 C as a block stencil in row
  groups plus the end blocks' sparse remainder;
* :func:`track_accelerations` -- -M^-1 (K q + C q') on DOF-type-major vectors with ghosts;
* :func:`contact_rows` -- the contact rows W(x) into a :class:`ContactRows`: rail vertical and
  lateral under the 8 wheels (cubic Hermite, plus the clamped-element compliance
  a^3 b^3 / (3 EI l^3) in series), rack longitudinal (u - e w') and vertical under each
  pinion with the joint blend over epsilon_alpha p;
* :func:`track_load` -- M^-1 W^T F; :func:`rail_axial_load` -- the wheels' longitudinal
  creep forces on the rails' axial DOFs (FlexibleTrack.rail_axial_load);
* :func:`window_origin`, :func:`shift_window` -- the window following the rearmost contact by
  whole rack segments;
* :func:`track_outputs` -- rail deflection, rack displacement and fastener forces, joint
  opening;
* :func:`ballast_step`, :func:`shift_sleepers`, :func:`sleeper_extremes` -- the longitudinal
  ballast law's correction k_e u - R(u, u_p) on the sleepers (FlexibleTrack.
  ballast_correction), the irreversible displacements moved with the window, the window's
  largest sleeper displacement and irreversible displacement.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.rom.kernel_options import NO_REFERENCE_COUNTS
from rackdyn.rom.track.ballast import elastic_plastic_force
from rackdyn.rom.track.flexible import WIDTH  # entries per contact row

__all__ = ["ballast_step", "rail_axial_load", "shift_sleepers", "sleeper_extremes",
           "ContactRows", "ROW_ALIGN", "ROW_START", "TRACK_FLOATS", "TRACK_INTS", "TrackArrays",
           "WIDTH",
           "ballast_elastic_plastic", "contact_rows", "hermite_values", "new_contact_rows",
           "permute", "row_stride", "shift_window", "stencil_accelerations",
           "track_accelerations", "track_arrays", "track_load",
           "timoshenko_values", "track_outputs", "track_vectors", "window_origin"]


class TrackArrays(NamedTuple):
    """The flexible track for the compiled loop (:func:`track_arrays`).

    Attributes
    ----------
    ti : (len(TRACK_INTS),) int; tf : (len(TRACK_FLOATS),) float (SI)
    inv_mass : (size,) 1/kg -- M^-1 in the loop's order, 0 on the ghosts
    g_idx, g_val, g_kind : the stencil's row groups (:func:`track_arrays`)
    e_rows, e_ptr, e_idx, e_val : the end blocks' sparse remainder, compressed rows
    sleeper_pos : (n_sleepers,) int -- each sleeper's longitudinal DOF in the loop's order
    """

    ti: np.ndarray
    tf: np.ndarray
    inv_mass: np.ndarray
    g_idx: np.ndarray
    g_val: np.ndarray
    g_kind: np.ndarray
    e_rows: np.ndarray
    e_ptr: np.ndarray
    e_idx: np.ndarray
    e_val: np.ndarray
    sleeper_pos: np.ndarray


class ContactRows(NamedTuple):
    """The contact rows W(x) of one step (:func:`contact_rows`): DOF indices ``idx`` and
    weights ``wt`` (n_ch, WIDTH), slopes ``sl`` dW/dx (1/m), clamped-element compliance
    ``local`` (n_ch,) m/N."""

    idx: np.ndarray
    wt: np.ndarray
    sl: np.ndarray
    local: np.ndarray


def new_contact_rows(n_channels: int) -> ContactRows:
    """Zeroed :class:`ContactRows` for ``n_channels`` channels (weight 0 at index 0)."""
    return ContactRows(np.zeros((n_channels, WIDTH), np.int64), np.zeros((n_channels, WIDTH)),
                       np.zeros((n_channels, WIDTH)), np.zeros(n_channels))

TRACK_INTS = ("n_blocks", "block_size", "nodes_per_block", "segment_bays", "n_sleepers",
              "n_dof", "n_pinions", "row_stride")
"""Order of the integer track vector ``ti`` (row_stride: :func:`row_stride`)."""

ROW_ALIGN = 8
"""Alignment of the rows of the loop's vectors, in doubles: 8 (64 bytes, one cache line and
one 512-bit vector). numba's LLVM compiles the stencil's group loops to 8-wide vectors on
a processor with AVX-512; a row starting 32 bytes off a line makes every vector load and
store of it span two lines. Against 4 (32 bytes, the width of AVX2), measured on this
machine (AMD EPYC, AVX-512): the stencil alone on the default track 1.71 against 2.01 us
(both layouts alternately in one process, least of 21 runs of 20,000 calls; 2.24 against
2.51 in a slower spell), the same values; ``rackdyn simulate`` on the default case 0.102
against 0.107 s per simulated second (benchmarks/bench_command.py --before, least of 5
alternations; the machine's noise is of the same size). The vectors are 9 % longer (stride
48 instead of 44 at 40 blocks). On an AVX2 processor the 64-byte rows are 32-byte aligned
too."""
ROW_START = ROW_ALIGN
"""Position of block 0 in each DOF type's row of the loop's vectors (the ghost block before
it at ROW_START - 1): with a row stride that is a multiple of :data:`ROW_ALIGN` every row
starts aligned. The first alignment (32 bytes) took the stencil from 3.3-3.4 to 2.8 us per
step against rows of n_blocks + 2 starting at 1 (benchmarks/bench_flexible_step.py; 3.1-3.2
to 2.6-2.7 in a layout test of the stencil alone)."""
TRACK_FLOATS = ("element_length", "bay", "block_length", "length", "window_margin",
                "rail_EI_vertical", "rail_EI_lateral", "rack_contact_height",
                "rack_load_spread", "rack_kx", "rack_kz", "rack_fastener_offset", "joint_gap",
                "rail_phi_vertical", "rail_phi_lateral", "rail_shear_vertical",
                "rail_shear_lateral", "sleeper_kx", "sleeper_x_limit")
"""Order of the float track vector ``tf`` (SI: m, N m^2, N/m)."""


def track_arrays(track, n_pinions: int) -> TrackArrays:
    """Data of a FlexibleTrack for the compiled loop, a :class:`TrackArrays`.

    Inside the compiled loop the track's vectors are held **DOF-type major** with a ghost block
    at each end: track DOF g sits at ``(g % block_size) stride + g // block_size + ROW_START``
    (:func:`permute`, :func:`row_stride`), so one DOF type runs contiguously over the blocks,
    each row 64-byte aligned, and the ghosts (always 0, like the padding between rows) stand
    for the track beyond the window. K, C and the mass depend only on block indices
    in the window's interior (rackdyn.rom.track.flexible), so the interior block rows of
    M^-1 K and M^-1 C are one **stencil** -- (local row, local column, block offset; values)
    read off a middle block row -- and -M^-1 (K q + C q') is one contiguous loop over all
    blocks per stencil group (vectorised), plus the sparse remainder M^-1 K - S, M^-1 C - S'
    (S the stencil on the whole window: only the end blocks' rows, e.g. the free rail end and
    the end blocks' own masses) as compressed rows (:func:`track_accelerations`).

    The stencil is stored as **row groups** (``g_idx`` (n, 7): the first vector position of
    the row and of up to six columns, ``g_val`` (n, 12): k, c of -M^-1 K, -M^-1 C for each
    column, ``g_kind`` (n,): the bits of :func:`_row_groups`): each local row's entries in
    pairs, undamped ones first (a single entry is paired with a zero of its own column), and
    a row's pairs joined into groups -- a row of three pairs one group, otherwise two pairs a
    group -- so that a group loop reads and writes its row once for up to six entries; the
    first group of a row writes it, the others add to it. The terms of a row are summed in
    the same order whatever the grouping (left to right, each product fused into the sum),
    so the grouping changes no bit of the result. Measured against one loop per entry
    (benchmarks/bench_flexible_step.py): the pairs and the mass folded into the stencil
    take the product from 5.6 to 3.7 us per step at 40 blocks, fused multiply-adds to 3.1-3.4,
    the aligned rows (:data:`ROW_START`) to 2.8; the groups of two and three pairs (86 group
    loops on the default track instead of 222 pairs) from 3.3 to 2.6 and 2.2 us (the three
    layouts alternately in one process, least of 21).
    ``inv_mass`` (0 on the ghosts, in the loop's order) scales the contact loads
    (:func:`track_load`).
    """
    p = track.params
    nb, bs, n = track.n_blocks, track.block_size, track.n_dof
    if nb < 3:
        raise ValueError(f"n_blocks = {nb}: the compiled flexible loop needs at least 3")
    stride = row_stride(nb)
    ti = np.array([nb, bs, p.segment_bays * p.rail_elements, p.segment_bays,
                   track.n_sleepers, n, n_pinions, stride], np.int64)
    l = track.element_length
    phi = [0.0 if not math.isfinite(s) else 12.0 * p.rail_E * i / (s * l * l)
           for s, i in ((p.rail_shear_vertical, p.rail_Iy), (p.rail_shear_lateral, p.rail_Iz))]
    tf = np.array([l, p.bay, track.block_length, track.length,
                   p.window_margin, p.rail_E * p.rail_Iy, p.rail_E * p.rail_Iz,
                   p.rack_contact_height, p.rack_load_spread, p.rack_kx, p.rack_kz,
                   p.rack_fastener_offset, p.joint_gap, *phi, p.rail_shear_vertical,
                   p.rail_shear_lateral, p.sleeper_kx, p.sleeper_x_limit])
    perm = permute(np.arange(n), bs, nb)
    size = _vector_size(bs, nb)
    scale = sp.diags(1.0 / track.mass)
    k, c = sp.csr_matrix(scale @ track.stiffness), sp.csr_matrix(scale @ track.damping)
    both = sp.coo_matrix(abs(k) + abs(c))
    middle = nb // 2
    sel = both.row // bs == middle
    rows, cols = both.row[sel], both.col[sel]
    sten = np.stack([rows % bs, cols % bs, cols // bs - middle], axis=-1).astype(np.int64)
    if np.unique(sten[:, 0]).size != bs:  # each row's first group writes it (no zeroing)
        raise ValueError("a track DOF without stiffness or damping: the stencil needs every "
                         "local row")
    if np.abs(sten[:, 2]).max() > 1:  # one ghost block at each end
        raise ValueError("the track couples blocks further apart than neighbours")
    val = np.stack([np.asarray(m[rows, cols]).ravel() for m in (k, c)], axis=-1)
    # the stencil on every block of the window (columns outside it dropped), as matrices
    blocks = np.arange(nb)
    r = (blocks[:, None] * bs + sten[None, :, 0]).ravel()
    cb = blocks[:, None] + sten[None, :, 2]
    cc = (cb * bs + sten[None, :, 1]).ravel()
    inside = ((cb >= 0) & (cb < nb)).ravel()
    rest = []
    for m, v in ((k, val[:, 0]), (c, val[:, 1])):
        s_mat = sp.csr_matrix((np.tile(v, nb)[inside], (r[inside], cc[inside])), shape=(n, n))
        d = sp.coo_matrix(m - s_mat)
        d.data[np.abs(d.data) <= 1e-14 * abs(m).max()] = 0.0  # round-off of equal sums
        d.eliminate_zeros()
        rest.append(sp.csr_matrix((d.data, (perm[d.row], perm[d.col])), shape=(size, size)))
    pattern = sp.csr_matrix(abs(rest[0]) + abs(rest[1]))
    pattern.sort_indices()
    e_rows = np.flatnonzero(np.diff(pattern.indptr))
    ptr = np.append(pattern.indptr[e_rows], pattern.indptr[-1]).astype(np.int64)
    rr = np.repeat(e_rows, np.diff(ptr))
    e_val = np.stack([np.asarray(m[rr, pattern.indices]).ravel() for m in rest], axis=-1)
    inv_mass = np.zeros(size)
    inv_mass[perm] = 1.0 / track.mass
    sleeper_pos = perm[track.sleeper_dof(np.arange(track.n_sleepers), 3)].astype(np.int64)
    return TrackArrays(ti, tf, inv_mass, *_row_groups(sten, val, stride),
                       e_rows.astype(np.int64), ptr, pattern.indices.astype(np.int64),
                       np.ascontiguousarray(e_val), sleeper_pos)


def _row_groups(sten, val, stride: int) -> tuple:
    """The stencil (local row, local column, block offset; k, c) as the row groups of
    :func:`track_arrays` (``g_idx``, ``g_val``, ``g_kind``) for rows of ``stride``
    positions: each row's entries in pairs (undamped entries first; a single entry paired
    with a zero of its own column), and consecutive pairs of a row joined into one group
    (``g_idx`` (n, 7): the row and six columns; ``g_val`` (n, 12): k, c of each column;
    ``g_kind`` bit 0 the first pair damped, bit 1 the row's first group, bits 2 and 4 a
    second and third pair, bits 3 and 5 the second and third pair damped; unused columns are
    zero). A row of three pairs is one group, other rows are grouped two pairs at a time
    (the rows of the default track have two to four pairs; the loop's branches are those
    kinds): fewer passes over the row, the same terms in the same order."""
    order = np.lexsort((sten[:, 2], sten[:, 1], val[:, 1] != 0.0, sten[:, 0]))
    sten, val = sten[order], val[order]
    g_idx, g_val, g_kind = [], [], []
    for i in np.unique(sten[:, 0]):
        mine = np.flatnonzero(sten[:, 0] == i)
        pairs = []
        for a in range(0, mine.size, 2):
            pair = mine[a:a + 2]
            cols = sten[pair, 1] * stride + sten[pair, 2] + ROW_START
            kc = val[pair].ravel()
            if pair.size == 1:  # a zero entry of the same column
                cols = np.append(cols, cols[0])
                kc = np.append(kc, [0.0, 0.0])
            pairs.append((list(cols), list(-kc), int(np.any(kc[1::2] != 0.0))))
        # a row of three pairs is one group; otherwise pairs two by two
        size = 3 if len(pairs) == 3 else 2
        for a in range(0, len(pairs), size):
            cols, kc, kind = [], [], 2 * (a == 0)
            for p, (pc, pk, damped) in enumerate(pairs[a:a + size]):
                cols += pc
                kc += pk
                kind += (4 ** p) * ((2 if p else 1) * damped + (1 if p else 0))
            cols += [0] * (6 - len(cols))
            kc += [0.0] * (12 - len(kc))
            g_idx.append([i * stride + ROW_START, *cols])
            g_val.append(kc)
            g_kind.append(kind)
    return (np.array(g_idx, np.int64), np.ascontiguousarray(g_val, dtype=float),
            np.array(g_kind, np.int64))


def row_stride(n_blocks: int) -> int:
    """Positions per DOF type in the loop's vectors: the n_blocks blocks from ROW_START, the
    ghost blocks before and after them (the one after may be the next row's first, padding,
    position), rounded up to a multiple of :data:`ROW_ALIGN` doubles (64 bytes)."""
    return ROW_ALIGN * ((ROW_START + n_blocks + ROW_ALIGN - 1) // ROW_ALIGN)


def _vector_size(block_size: int, n_blocks: int) -> int:
    """Length of the loop's track vectors: block_size rows of :func:`row_stride` and the last
    row's ghost after it, rounded to a multiple of :data:`ROW_ALIGN`."""
    return block_size * row_stride(n_blocks) + ROW_ALIGN


def permute(g, block_size: int, n_blocks: int):
    """Position of track DOF g (block-major numbering) in the compiled loop's DOF-type-major
    vectors (:func:`track_vectors`): (g % block_size) stride + g // block_size + ROW_START
    (stride = :func:`row_stride`; a ghost block at each end of each row)."""
    return (g % block_size) * row_stride(n_blocks) + g // block_size + ROW_START


def track_vectors(n_rows: int, block_size: int, n_blocks: int, count: int = 4) -> list:
    """``count`` zero arrays (n_rows, size) for the loop's track vectors (q, q', previous q'',
    q''), the first row on a 64-byte boundary, so that every row of every DOF type starts
    64-byte aligned (:data:`ROW_START`; the size is a multiple of :data:`ROW_ALIGN`)."""
    size = _vector_size(block_size, n_blocks)
    out = []
    for _ in range(count):
        buf = np.zeros(n_rows * size + 8)
        lead = (-buf.ctypes.data % 64) // 8
        out.append(buf[lead:lead + n_rows * size].reshape(n_rows, size))
    return out


@njit(cache=True)
def track_accelerations(acc, q, v, trk):
    """acc = -M^-1 (K q + C q') on the window's DOFs (all vectors DOF-type major with ghosts,
    ``trk`` a :class:`TrackArrays`; the ghosts of acc are not written: they stay 0): the
    stencil's arrays passed to :func:`stencil_accelerations`. The contact loads M^-1 W^T F
    are added after it (:func:`track_load`)."""
    stencil_accelerations(acc, q, v, trk.g_idx, trk.g_val, trk.g_kind, trk.e_rows,
                          trk.e_ptr, trk.e_idx, trk.e_val, trk.ti[0])


@njit(cache=True, fastmath={"contract"}, **NO_REFERENCE_COUNTS)
def stencil_accelerations(acc, q, v, g_idx, g_val, g_kind, e_rows, e_ptr, e_idx, e_val,
                          n_blocks):
    """:func:`track_accelerations` on the arrays of a :class:`TrackArrays` (``n_blocks`` its
    ``ti[0]``), the form the time loop calls at every step: a compiled function counts a
    reference up and down (numba's NRT, atomic) for every array it is given, 14 of them in
    a TrackArrays, and passing the struct cost the step 0.2 us (4 %, measured alternately,
    benchmarks/bench_flexible_step.py's chunk; the same bits). Compiled without reference
    counts (rackdyn.rom.kernel_options: 10 a step of its own with them).

    The group loops are sums of products of the negated stencil values; ``fastmath`` allows
    only ``contract`` (a * b + c as one fused multiply-add, rounded once): the loops are bound
    by the floating-point ports, and the fused form takes them from 3.7 to 3.1 us per step
    (benchmarks/bench_flexible_step.py). No reassociation: the sums keep their order. Each
    branch is one kind of group (:func:`_row_groups`: g_kind's bits); a kind the builder does
    not make (a damped pair before an undamped one) is refused.
    """
    last = np.uint64(n_blocks)  # unsigned: no negative-index wraparound, so the inner
    zero = np.uint64(0)      # loops vectorise (3-4x)
    for g in range(g_kind.size):
        i0 = np.uint64(g_idx[g, 0])
        j1, j2 = np.uint64(g_idx[g, 1]), np.uint64(g_idx[g, 2])
        j3, j4 = np.uint64(g_idx[g, 3]), np.uint64(g_idx[g, 4])
        j5, j6 = np.uint64(g_idx[g, 5]), np.uint64(g_idx[g, 6])
        k1, c1, k2, c2 = g_val[g, 0], g_val[g, 1], g_val[g, 2], g_val[g, 3]
        k3, c3, k4, c4 = g_val[g, 4], g_val[g, 5], g_val[g, 6], g_val[g, 7]
        k5, c5, k6, c6 = g_val[g, 8], g_val[g, 9], g_val[g, 10], g_val[g, 11]
        kind = g_kind[g]
        if kind == 0:
            for b in range(zero, last):
                acc[i0 + b] = acc[i0 + b] + k1 * q[j1 + b] + k2 * q[j2 + b]
        elif kind == 1:
            for b in range(zero, last):
                acc[i0 + b] = (acc[i0 + b] + k1 * q[j1 + b] + c1 * v[j1 + b]
                               + k2 * q[j2 + b] + c2 * v[j2 + b])
        elif kind == 2:
            for b in range(zero, last):
                acc[i0 + b] = k1 * q[j1 + b] + k2 * q[j2 + b]
        elif kind == 3:
            for b in range(zero, last):
                acc[i0 + b] = k1 * q[j1 + b] + c1 * v[j1 + b] + k2 * q[j2 + b] + c2 * v[j2 + b]
        elif kind == 4:
            for b in range(zero, last):
                acc[i0 + b] = (acc[i0 + b] + k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + k4 * q[j4 + b])
        elif kind == 5 + 8:
            for b in range(zero, last):
                acc[i0 + b] = (acc[i0 + b] + k1 * q[j1 + b] + c1 * v[j1 + b]
                               + k2 * q[j2 + b] + c2 * v[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b])
        elif kind == 4 + 8:
            for b in range(zero, last):
                acc[i0 + b] = (acc[i0 + b] + k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b])
        elif kind == 6:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + k4 * q[j4 + b])
        elif kind == 7 + 8:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + c1 * v[j1 + b]
                               + k2 * q[j2 + b] + c2 * v[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b])
        elif kind == 6 + 8:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b])
        elif kind == 6 + 16:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + k4 * q[j4 + b]
                               + k5 * q[j5 + b] + k6 * q[j6 + b])
        elif kind == 6 + 16 + 32:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + k4 * q[j4 + b]
                               + k5 * q[j5 + b] + c5 * v[j5 + b]
                               + k6 * q[j6 + b] + c6 * v[j6 + b])
        elif kind == 6 + 8 + 16 + 32:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + k2 * q[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b]
                               + k5 * q[j5 + b] + c5 * v[j5 + b]
                               + k6 * q[j6 + b] + c6 * v[j6 + b])
        elif kind == 7 + 8 + 16 + 32:
            for b in range(zero, last):
                acc[i0 + b] = (k1 * q[j1 + b] + c1 * v[j1 + b]
                               + k2 * q[j2 + b] + c2 * v[j2 + b]
                               + k3 * q[j3 + b] + c3 * v[j3 + b]
                               + k4 * q[j4 + b] + c4 * v[j4 + b]
                               + k5 * q[j5 + b] + c5 * v[j5 + b]
                               + k6 * q[j6 + b] + c6 * v[j6 + b])
        else:  # a damped pair before an undamped one: not made by _row_groups
            raise ValueError("track stencil: a damped pair before an undamped one")
    for r in range(e_rows.size):
        m = e_rows[r]
        a = acc[m]
        for k in range(e_ptr[r], e_ptr[r + 1]):
            g = e_idx[k]
            a -= e_val[k, 0] * q[g] + e_val[k, 1] * v[g]
        acc[m] = a


@njit(cache=True)
def track_load(acc, rows, forces, n_rail, inv_mass):
    """acc += M^-1 W^T F: each contact row's entries (``rows``, :func:`contact_rows`; the rail
    rows' first 4) times its force on the track (N), divided by the DOF's mass."""
    idx, wt = rows.idx, rows.wt
    for c in range(forces.size):
        for k in range(4 if c < n_rail else WIDTH):
            g = idx[c, k]
            acc[g] += wt[c, k] * forces[c] * inv_mass[g]


@njit(cache=True)
def rail_axial_load(acc, xw, wheel_rails, forces, ti, tf, inv_mass):
    """acc += M^-1 of the longitudinal forces ``forces`` (8,) N on the rails at the wheels'
    window positions ``xw`` (8,) m (rails ``wheel_rails``), shared between the axial DOFs of
    the two nodes of the element by (1 - xi, xi): the compiled form of
    rackdyn.rom.track.flexible.FlexibleTrack.rail_axial_load (its rail_dof and permute)."""
    l, npb, nb, stride = tf[0], ti[2], ti[0], ti[7]
    n_nodes = nb * npb
    for w in range(xw.size):
        el = min(max(int(math.floor(xw[w] / l)), 0), n_nodes - 2)
        xi = xw[w] / l - el
        rail = wheel_rails[w]
        for node, share in ((el, 1.0 - xi), (el + 1, xi)):
            # the DOF u of the node: local index (rail npb + node mod npb) 5 + 4 in block
            # node // npb (rail_dof), at _index's DOF-type-major place; one integer division
            # (the block's index and the local one, from the block-major index, took four)
            block, in_block = divmod(node, npb)
            pos = _index(ti, stride, block, (rail * npb + in_block) * 5 + 4)
            acc[pos] += share * forces[w] * inv_mass[pos]


@njit(cache=True, inline="always")
def hermite_values(xi, length):
    """Cubic Hermite shape functions, their first and second x-derivatives at xi in [0, 1]
    (12 values: n1..n4, dn1..dn4, ddn1..ddn4): rackdyn.rom.track.flexible.hermite and
    hermite_curvature (Przemieniecki 1968, ch. 5); divisions by the length as products with
    its reciprocal (to the last bit or two the same)."""
    l = length
    il = 1.0 / l
    il2 = il * il
    x2, x3 = xi * xi, xi * xi * xi
    return (1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, l * (x3 - x2),
            (6 * x2 - 6 * xi) * il, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) * il, 3 * x2 - 2 * xi,
            (12 * xi - 6) * il2, (6 * xi - 4) * il, (6 - 12 * xi) * il2, (6 * xi - 2) * il)


@njit(cache=True, inline="always")
def timoshenko_values(xi, length, phi):
    """The Timoshenko element's shape functions and their x-derivatives at xi (8 values:
    n1..n4, dn1..dn4): rackdyn.rom.track.flexible.timoshenko_shape (Friedman & Kosmatka
    1993); phi = 0 takes :func:`hermite_values` (bit for bit the Euler-Bernoulli rows)."""
    if phi == 0.0:
        h = hermite_values(xi, length)
        return h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7]
    l = length
    f = 1.0 / (1.0 + phi)
    il = 1.0 / l
    x2, x3 = xi * xi, xi * xi * xi
    return (f * (2 * x3 - 3 * x2 - phi * xi + 1 + phi),
            f * l * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
            f * (-2 * x3 + 3 * x2 + phi * xi),
            f * l * (x3 - (1 - phi / 2) * x2 - phi / 2 * xi),
            f * (6 * x2 - 6 * xi - phi) * il,
            f * (3 * x2 - (4 + phi) * xi + 1 + phi / 2),
            f * (-6 * x2 + 6 * xi + phi) * il,
            f * (3 * x2 - (2 - phi) * xi - phi / 2))


@njit(cache=True, inline="always")
def _index(ti, nbp, block, local):
    """Index of the DOF ``local`` of ``block``: block-major (FlexibleTrack's numbering) for
    nbp = 0, else DOF-type major with ghosts (:func:`permute`, nbp = the row stride ti[7])."""
    if nbp == 0:
        return block * ti[1] + local
    return local * nbp + block + ROW_START


@njit(cache=True, inline="always")
def _rack_local(ti, node, comp):
    """Local index in its block of rack DOF ``comp`` at node 0..segment_bays (rack_dof)."""
    return 10 * ti[2] + 6 * ti[3] + 3 * node + comp


@njit(cache=True, inline="always")
def _sleeper_local(ti, sleeper_in_block, comp):
    """Local index of sleeper DOF ``comp`` (sleeper_dof)."""
    return 10 * ti[2] + 4 * sleeper_in_block + comp


@njit(cache=True, inline="always")
def window_origin(rear, tf):
    """Track position (m) of the window's rear end for the rearmost contact at ``rear`` (m):
    FlexibleTrack.window_origin."""
    seg = tf[2]
    return math.floor((rear - tf[4]) / seg + 1e-12) * seg


@njit(cache=True, inline="always")
def _rail_element(x, ti, tf):
    """(element, xi): the rail's Hermite element holding window position x (m), clipped to
    the window, and the local coordinate in it (FlexibleTrack.rail_weights)."""
    l = tf[0]
    el = int(math.floor(x / l))
    el = min(max(el, 0), ti[0] * ti[2] - 2)
    return el, x / l - el


@njit(cache=True, inline="always")
def _rail_rows(el, hz, hy, rail, ti, nbp, rows, cz, cy):
    """Rows cz (vertical) and cy (lateral), entries 0..3: the rail's displacement in element
    ``el`` (:func:`_rail_element`; hz, hy = :func:`timoshenko_values` at its xi;
    FlexibleTrack.rail_weights). One integer division per row (the element's block; its
    second node may sit in the next block)."""
    idx, wt, sl = rows.idx, rows.wt, rows.sl
    npb = ti[2]
    blk = el // npb
    first = el - blk * npb
    for k in range(4):
        node, block = first + k // 2, blk
        if node == npb:
            node, block = 0, blk + 1
        local = (rail * npb + node) * 5 + k % 2
        idx[cz, k], wt[cz, k], sl[cz, k] = _index(ti, nbp, block, local), hz[k], hz[4 + k]
        idx[cy, k], wt[cy, k], sl[cy, k] = _index(ti, nbp, block, local + 2), hy[k], hy[4 + k]


@njit(cache=True, inline="always")
def _rail_compliance(xi, tf):
    """The clamped-element compliances (m/N) at xi = a / l of the rail element, vertical and
    lateral: a^3 b^3 / (3 EI l^3) (Roark, fixed-fixed beam), or with shear
    (:func:`_clamped_timoshenko`; rackdyn.rom.track.flexible.clamped_compliance)."""
    l = tf[0]
    if tf[15] == np.inf and tf[16] == np.inf:
        a = xi * (1 - xi)
        a = a * a * a * l * l * l / 3.0
        return a / tf[5], a / tf[6]
    return _clamped_timoshenko(xi, l, tf[5], tf[15]), _clamped_timoshenko(xi, l, tf[6], tf[16])


@njit(cache=True, inline="always")
def _clamped_timoshenko(xi, l, ei, shear):
    """rackdyn.rom.track.flexible.clamped_compliance: two elements of lengths a, b joined at
    the load, the middle node condensed (Euler-Bernoulli for shear = inf)."""
    if xi <= 0.0 or xi >= 1.0:
        return 0.0
    if shear == np.inf:
        a = xi * (1 - xi)
        return a * a * a * l * l * l / (3.0 * ei)
    a = xi * l
    kww = 0.0
    kwt = 0.0
    ktt = 0.0
    for s, sign in ((a, -1.0), (l - a, 1.0)):
        phi = 12.0 * ei / (shear * s * s)
        c = ei / ((1.0 + phi) * s * s * s)
        kww += 12.0 * c
        kwt += sign * 6.0 * s * c
        ktt += (4.0 + phi) * s * s * c
    return ktt / (kww * ktt - kwt * kwt)


@njit(cache=True, inline="always")
def _rack_segment(x, ti, tf, nbp, idx, wt, sl, cx, cz, k0):
    """Entries k0..k0+5 of rows cx (longitudinal, u - e w') and cz (vertical, w): the rack
    element holding x, unblended (FlexibleTrack._rack_segment_weights)."""
    bay_l = tf[1]
    nsb = ti[3]
    bay = int(math.floor(x / bay_l))
    bay = min(max(bay, 0), ti[4] - 1)
    xi = x / bay_l - bay
    block, j = bay // nsb, bay % nsb
    h = hermite_values(xi, bay_l)
    e = tf[7]
    for k in range(4):
        g = _index(ti, nbp, block, _rack_local(ti, j + k // 2, 1 + k % 2))
        idx[cx, k0 + k], wt[cx, k0 + k], sl[cx, k0 + k] = g, -e * h[4 + k], -e * h[8 + k]
        idx[cz, k0 + k], wt[cz, k0 + k], sl[cz, k0 + k] = g, h[k], h[4 + k]
    for k in range(2):
        idx[cx, k0 + 4 + k] = _index(ti, nbp, block, _rack_local(ti, j + k, 0))
        idx[cz, k0 + 4 + k] = idx[cz, k0]
        wt[cz, k0 + 4 + k] = 0.0
        sl[cz, k0 + 4 + k] = 0.0
    wt[cx, k0 + 4] = 1.0 - xi
    wt[cx, k0 + 5] = xi
    sl[cx, k0 + 4] = -1.0 / bay_l
    sl[cx, k0 + 5] = 1.0 / bay_l


@njit(cache=True, inline="always")
def _rack_rows(x, ti, tf, nbp, idx, wt, sl, cx, cz):
    """Rows cx, cz: the rack's longitudinal and vertical displacement under a pinion at window
    position x (m), blended across a joint over the load spread (FlexibleTrack.rack_weights:
    fraction lambda = (x - J) / spread + 1/2 on the segment ahead, clipped to 0..1). Outside
    the blend (lambda 0 or 1) the one segment under x fills entries 0..5 and entries 6..11
    get weight 0."""
    seg, length, spread = tf[2], tf[3], tf[8]
    joint = np.rint(x / seg) * seg
    if spread > 0:
        lam = min(max((x - joint) / spread + 0.5, 0.0), 1.0)
    else:
        lam = 1.0 if x >= joint else 0.0
    if joint <= 0.0:
        lam = 1.0
    elif joint >= length:
        lam = 0.0
    if lam == 0.0 or lam == 1.0:  # outside the blend (most steps): one segment, at x
        _rack_segment(min(max(x, 0.0), length), ti, tf, nbp, idx, wt, sl, cx, cz, 0)
        keep = (1.0 if x < joint else 0.0) if lam == 0.0 else (0.0 if x < joint else 1.0)
        for c in (cx, cz):
            for k in range(6):
                sl[c, k] *= keep  # the blend's slope factor, (1 - lambda) behind or lambda ahead
                idx[c, 6 + k] = idx[c, k]
                wt[c, 6 + k] = 0.0
                sl[c, 6 + k] = 0.0
        return
    xa = min(x, joint - 1e-9)
    xb = max(x, joint)
    _rack_segment(min(max(xa, 0.0), length), ti, tf, nbp, idx, wt, sl, cx, cz, 0)
    _rack_segment(min(max(xb, 0.0), length), ti, tf, nbp, idx, wt, sl, cx, cz, 6)
    inside = 1.0 / max(spread, 1e-300) if 0.0 < lam < 1.0 else 0.0
    behind = 1.0 if x < joint else 0.0
    la, lb = 1.0 - lam, lam
    for c in (cx, cz):
        for k in range(6):
            wa, wb = wt[c, k], wt[c, 6 + k]
            sl[c, k] = la * sl[c, k] * behind - inside * wa
            sl[c, 6 + k] = lb * sl[c, 6 + k] * (1.0 - behind) + inside * wb
            wt[c, k] = la * wa
            wt[c, 6 + k] = lb * wb


@njit(cache=True, **NO_REFERENCE_COUNTS)
def contact_rows(x_wheels, wheel_rails, x_pinions, ti, tf, nbp, rows):
    """All contact rows at window positions (m), in place into ``rows`` (:class:`ContactRows`):
    (n_ch, WIDTH) DOF indices (block-major for nbp = 0, else DOF-type major, :func:`_index`),
    weights and slopes (1/m), ``local`` (n_ch,) m/N. Channels as
    FlexibleTrack.contact_weights: rail vertical per wheel, rail lateral per wheel, rack
    longitudinal per pinion, rack vertical per pinion. A rail row has 4 entries: its entries
    4.. are not written (pass zeroed arrays: weight 0 at index 0); the rack rows' unused
    entries have weight 0 and a valid index. Wheels at the same position as the wheel before
    them (an axle's two wheels) reuse its element and shape functions. Compiled without
    reference counts (rackdyn.rom.kernel_options: 61 a step with them)."""
    idx, wt, sl, local = rows.idx, rows.wt, rows.sl, rows.local
    n_w, n_p = x_wheels.size, x_pinions.size
    el, xi = 0, 0.0
    hz = timoshenko_values(0.0, tf[0], tf[13])
    hy = timoshenko_values(0.0, tf[0], tf[14])
    lz, ly = 0.0, 0.0
    for w in range(n_w):
        if w == 0 or x_wheels[w] != x_wheels[w - 1]:
            el, xi = _rail_element(x_wheels[w], ti, tf)
            hz = timoshenko_values(xi, tf[0], tf[13])
            hy = hz if tf[14] == tf[13] else timoshenko_values(xi, tf[0], tf[14])
            lz, ly = _rail_compliance(xi, tf)
        _rail_rows(el, hz, hy, wheel_rails[w], ti, nbp, rows, w, n_w + w)
        local[w], local[n_w + w] = lz, ly
    for j in range(n_p):
        c = 2 * n_w + j
        _rack_rows(x_pinions[j], ti, tf, nbp, idx, wt, sl, c, c + n_p)
        local[c] = 0.0
        local[c + n_p] = 0.0


@njit(cache=True, inline="always")
def shift_window(arr, k, nb, stride):
    """shift_state in place on a DOF-type-major vector with ghosts: every DOF type moves back
    by k blocks, the k front blocks start at 0; k < 0 (a window following a vehicle running
    downhill) moves them forward by -k blocks, the -k rear blocks starting at 0."""
    for i0 in range(ROW_START, arr.size - ROW_ALIGN, stride):
        if k >= 0:
            for b in range(nb - k):
                arr[i0 + b] = arr[i0 + b + k]
            for b in range(max(nb - k, 0), nb):
                arr[i0 + b] = 0.0
        else:
            for b in range(nb - 1, -k - 1, -1):
                arr[i0 + b] = arr[i0 + b + k]
            for b in range(min(-k, nb)):
                arr[i0 + b] = 0.0


@njit(cache=True)
def track_outputs(out, col, q, d, s, pinion_x, origin, ti, tf, n_w):
    """Track outputs into out[col:]: rail deflection per wheel, per pinion the rack's
    longitudinal and vertical displacement and the fastener forces (longitudinal, vertical)
    at the support nearest to it, then the smallest joint opening (the plain forms:
    FlexibleTrack.rack_fastener_forces and joint_openings; q DOF-type major)."""
    n_p, nsb, n_blocks = pinion_x.size, ti[3], ti[0]
    nbp = ti[7]
    for w in range(n_w):
        out[col + w] = d[w]
    col += n_w
    for j in range(n_p):
        bay = int(np.rint((s + pinion_x[j] - origin) / tf[1]))
        blk = min(bay // nsb, n_blocks - 1)
        node = bay - blk * nsb
        fx = 0.0
        fz = 0.0
        if blk * nsb + node < ti[4]:  # a sleeper under it (none at the window's front end)
            sb, sn = blk + node // nsb, node % nsb  # the sleeper's block and place in it
            ub = q[_index(ti, nbp, blk, _rack_local(ti, node, 0))] + tf[11] * q[
                _index(ti, nbp, blk, _rack_local(ti, node, 2))]
            fx = tf[9] * (ub - q[_index(ti, nbp, sb, _sleeper_local(ti, sn, 3))])
            zs = 0.5 * (q[_index(ti, nbp, sb, _sleeper_local(ti, sn, 0))]
                        + q[_index(ti, nbp, sb, _sleeper_local(ti, sn, 1))])
            fz = tf[10] * (q[_index(ti, nbp, blk, _rack_local(ti, node, 1))] - zs)
        out[col] = d[2 * n_w + j]
        out[col + 1] = d[2 * n_w + n_p + j]
        out[col + 2] = fx
        out[col + 3] = fz
        col += 4
    low = np.inf
    ahead = _rack_local(ti, 0, 0) * nbp + ROW_START
    behind = _rack_local(ti, nsb, 0) * nbp + ROW_START
    for blk in range(n_blocks - 1):
        low = min(low, tf[12] + q[ahead + blk + 1] - q[behind + blk])
    out[col] = low




@njit(cache=True, inline="always")
def ballast_elastic_plastic(tf) -> bool:
    """True if the sleepers' longitudinal law has a finite limit (``tf``'s F_y, the UIC
    774-3 law: :func:`ballast_step` corrects the spring), False for the linear law (nothing
    to correct: the time loop then does not call it)."""
    return math.isfinite(tf[18])


@njit(cache=True)
def ballast_step(acc, q, plastic, tf, pos, inv_mass):
    """The longitudinal ballast law on the window's sleepers (compiled form of
    FlexibleTrack.ballast_correction): acc += M^-1 (k_e u - R(u, u_p)) on each sleeper's
    longitudinal DOF, u_p (``plastic``, (n_sleepers,) m) updated in place by
    rackdyn.rom.track.ballast.elastic_plastic_force. ``tf``, ``pos`` and ``inv_mass`` are a
    :class:`TrackArrays`' ``tf``, ``sleeper_pos`` and ``inv_mass`` (arrays, not the struct:
    see :func:`stencil_accelerations`). Nothing for the linear law
    (:func:`ballast_elastic_plastic` False)."""
    k_e = tf[17]
    limit = tf[18]
    if not ballast_elastic_plastic(tf):
        return
    for i in range(pos.size):
        g = pos[i]
        u = q[g]
        r, plastic[i] = elastic_plastic_force(u, plastic[i], k_e, limit)
        acc[g] += (k_e * u - r) * inv_mass[g]


@njit(cache=True)
def shift_sleepers(plastic, k, nsb):
    """rackdyn.rom.track.flexible.shift_sleepers in place: the window moved by k segments of
    ``nsb`` sleepers (k < 0: back); new sleepers start at u_p = 0."""
    n = plastic.size
    cut = k * nsb
    if cut >= 0:
        for i in range(n):
            plastic[i] = plastic[i + cut] if i + cut < n else 0.0
    else:
        for i in range(n - 1, -1, -1):
            plastic[i] = plastic[i + cut] if i + cut >= 0 else 0.0


@njit(cache=True)
def sleeper_extremes(q, plastic, pos):
    """(max |u|, max |u_p|) [m] over the window's sleepers (``pos``: a :class:`TrackArrays`'
    ``sleeper_pos``): the longitudinal displacement and its irreversible part."""
    u_max = 0.0
    p_max = 0.0
    for i in range(pos.size):
        u_max = max(u_max, abs(q[pos[i]]))
        p_max = max(p_max, abs(plastic[i]))
    return u_max, p_max


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
