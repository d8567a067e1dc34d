"""Tests of rackdyn.rom.track.flexible_compiled and rackdyn.rom.dynamics.compiled_flexible: the
compiled contact rows against the NumPy ``contact_weights``/``hermite`` (the plain formula),
Zhai's compiled step against integrator.zhai_update, and the whole compiled flexible loop
against the NumPy FlexibleKernel (rackdyn.rom.dynamics._reference), window shifts included."""

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics._reference import reference_kernel
from rackdyn.rom.dynamics.compiled import zhai_advance
from rackdyn.rom.dynamics.flexible_coupling import CompiledFlexibleKernel
from rackdyn.rom.dynamics.integrator import integrate, zhai_update
from rackdyn.rom.dynamics.simulate import prepare
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.rom.track.flexible import (
    build_flexible_track,
    flexible_parameters,
    hermite,
    hermite_curvature,
)
from rackdyn.rom.track.flexible_compiled import (
    ROW_START,
    contact_rows,
    hermite_values,
    new_contact_rows,
    permute,
    row_stride,
    track_accelerations,
    track_arrays,
    track_load,
    track_vectors,
    window_origin,
)

CASE = default_case().replace("track", model="flexible")
DT = 5e-5  # s, below the flexible track's limit (9.0e-5 s)


@pytest.fixture(scope="module")
def track():
    return build_flexible_track(flexible_parameters(CASE), 8)


def test_hermite_values_are_the_shape_functions():
    xi = np.linspace(0.0, 1.0, 37)
    n, dn = hermite(xi, 0.6)
    ddn = hermite_curvature(xi, 0.6)
    got = np.array([hermite_values(x, 0.6) for x in xi])
    assert np.allclose(got, np.concatenate([n, dn, ddn], axis=1), rtol=1e-14, atol=1e-14)


def _dense(index, weight, n_dof):
    out = np.zeros((index.shape[0], n_dof))
    for c in range(index.shape[0]):
        np.add.at(out[c], index[c], weight[c])
    return out


def test_contact_rows_equal_the_numpy_contact_weights(track):
    """Rail (vertical, lateral), rack (longitudinal, vertical) rows, their slopes and the
    local compliance at positions over element ends, mid-bay and across the rack joints'
    blend (the first joint in the window, at 2.4 m, and joints further on), and for axles
    (two wheels at one position)."""
    seg = track.block_length
    rng = np.random.default_rng(3)
    ti, tf = track_arrays(track, 2)[:2]
    rails = np.array([w % 2 for w in range(8)], np.int64)
    positions = [np.concatenate([[0.0, 0.3, 0.6, seg], rng.uniform(0.0, track.length - 0.7, 4)])
                 for _ in range(3)]
    for j in range(1, 6):  # a pinion around each joint, inside and outside the blend
        positions.append(np.full(8, j * seg) + np.linspace(-0.2, 0.2, 8))
    # axles: each wheel pair at one position on rails 0 and 1 (the second reuses the first's
    # element and shape functions), one pair on a node, one on a block boundary
    positions.append(np.repeat([0.15, seg, rng.uniform(0.0, track.length - 0.7), 5.1], 2))
    for xw in positions:
        xp = np.array([xw[3], xw[6]])
        ref = track.contact_weights(xw, rails, xp)
        rows = new_contact_rows(20)
        idx, wt, sl, local = rows
        contact_rows(xw, rails, xp, ti, tf, 0, rows)
        n = track.n_dof
        assert np.allclose(_dense(idx, wt, n), _dense(ref.index, ref.weight, n), atol=1e-13)
        assert np.allclose(_dense(idx, sl, n), _dense(ref.index, ref.slope, n), atol=1e-11)
        assert np.allclose(local, ref.local, rtol=1e-13, atol=0.0)
        # the loop's numbering (DOF-type major with ghosts) is the same rows permuted
        rows_p = rows._replace(idx=np.zeros_like(idx))
        contact_rows(xw, rails, xp, ti, tf, ti[7], rows_p)
        idx_p = rows_p.idx
        perm = permute(np.arange(n), track.block_size, track.n_blocks)
        assert np.array_equal(idx_p[wt != 0], perm[idx[wt != 0]])
    # the window's rear end: the last joint at least the margin behind the rear contact
    assert window_origin(100.0, tf) == track.window_origin(100.0)
    assert window_origin(3 * seg + track.params.window_margin, tf) == pytest.approx(3 * seg)


def test_track_accelerations_are_m_inverse_of_load_minus_kq_minus_cv(track):
    """The block stencil in row groups (interior blocks) and the end rows, on DOF-type-major
    vectors, then the contact loads of the compiled contact rows, give M^-1 (W^T F - K q -
    C q') of the assembled sparse K, C and M and the NumPy rows (``contact_weights``), with a
    stale acc on entry (every DOF is written) and the ghosts left 0."""
    trk = track_arrays(track, 2)
    ti, tf, inv_mass = trk.ti, trk.tf, trk.inv_mass
    perm = permute(np.arange(track.n_dof), track.block_size, track.n_blocks)
    rng = np.random.default_rng(0)
    q, v = (rng.normal(size=track.n_dof) for _ in range(2))
    xw = rng.uniform(0.0, track.length - 0.7, 8)
    rails = np.array([w % 2 for w in range(8)], np.int64)
    xp = np.array([xw[3], track.block_length + 0.01])
    forces = rng.normal(size=20) * 1e4
    ref = track.contact_weights(xw, rails, xp)
    load = _dense(ref.index, ref.weight, track.n_dof).T @ forces
    want = (load - track.stiffness @ q - track.damping @ v) / track.mass
    acc, qp, vp = (a[0] for a in track_vectors(1, track.block_size, track.n_blocks, 3))
    size = acc.size
    ghosts = np.setdiff1d(np.arange(size), perm)
    acc[perm] = rng.normal(size=track.n_dof)  # last step's values: overwritten
    qp[perm], vp[perm] = q, v
    track_accelerations(acc, qp, vp, trk)
    rows = new_contact_rows(20)
    contact_rows(xw, rails, xp, ti, tf, ti[7], rows)
    track_load(acc, rows, forces, 16, inv_mass)
    scale = np.abs(track.stiffness @ q / track.mass).max()
    assert np.max(np.abs(acc[perm] - want)) < 6e-16 * scale  # measured 1.1e-16
    assert len(set(perm)) == track.n_dof and np.all(acc[ghosts] == 0)


def test_every_dof_types_row_starts_on_a_cache_line(track):
    """The loop's vectors hold each DOF type's blocks contiguously from a 64-byte boundary
    (a cache line, one 512-bit vector: ROW_ALIGN's measured reason), in every row of a batch,
    and the permutation puts block 0 of each DOF type there."""
    stride = row_stride(track.n_blocks)
    for vec in track_vectors(3, track.block_size, track.n_blocks, 2):
        for b in range(3):
            starts = [vec[b, ROW_START + t * stride:].ctypes.data
                      for t in range(track.block_size)]
            assert all(a % 64 == 0 for a in starts), [a % 64 for a in starts]
    first = permute(np.arange(track.block_size), track.block_size, track.n_blocks)
    assert np.array_equal(first, ROW_START + np.arange(track.block_size) * stride)
    assert stride >= ROW_START + track.n_blocks  # the ghost after a row is padding


def test_row_groups_sum_each_row_in_the_order_of_single_pairs(track):
    """The stencil's row groups of two and three pairs give the same bits as the same
    stencil one pair per group loop (each row's first pair writing it, every other pair
    adding to it: the terms in the same order), and every row of the default track is
    covered by the joined kinds (fewer group loops than pairs)."""
    trk = track_arrays(track, 2)
    gi, gv, gk = [], [], []  # the groups split back into single pairs
    for g in range(trk.g_kind.size):
        i, v, k = trk.g_idx[g], trk.g_val[g], int(trk.g_kind[g])
        gi.append([i[0], i[1], i[2], 0, 0, 0, 0])
        gv.append([*v[:4], *[0.0] * 8])
        gk.append(k & 3)
        for p in (1, 2):
            if k & (1 << 2 * p):
                gi.append([i[0], i[2 * p + 1], i[2 * p + 2], 0, 0, 0, 0])
                gv.append([*v[4 * p:4 * p + 4], *[0.0] * 8])
                gk.append((k >> (2 * p + 1)) & 1)
    pairs = trk._replace(g_idx=np.array(gi, np.int64), g_val=np.array(gv),
                         g_kind=np.array(gk, np.int64))
    assert trk.g_kind.size < pairs.g_kind.size  # measured 86 against 222 on this track
    rng = np.random.default_rng(1)
    perm = permute(np.arange(track.n_dof), track.block_size, track.n_blocks)
    acc, acc_pairs, qp, vp = (a[0] for a in track_vectors(1, track.block_size,
                                                           track.n_blocks, 4))
    qp[perm], vp[perm] = (rng.normal(size=track.n_dof) for _ in range(2))
    track_accelerations(acc, qp, vp, trk)
    track_accelerations(acc_pairs, qp, vp, pairs)
    assert np.array_equal(acc.view(np.uint64), acc_pairs.view(np.uint64))


def test_zhai_advance_is_the_scheme():
    """The compiled step against integrator.zhai_update (first step and a later one)."""
    rng = np.random.default_rng(1)
    x, y, a = rng.normal(size=3), rng.normal(size=5), rng.normal(size=5)
    prev = rng.normal(size=5)
    for first in (True, False):
        xr, yr = x.copy(), y[:3].copy()
        zhai_update(xr, yr, a[:3], None if first else prev[:3].copy(), 1e-3)
        xc, yc, pc = x.copy(), y.copy(), prev.copy()
        zhai_advance(xc, yc, a, pc, first, 1e-3)
        assert np.allclose(xc, xr, rtol=1e-15) and np.allclose(yc[:3], yr, rtol=1e-15)
        assert np.array_equal(pc, a)


def _series():
    x = np.arange(0.0, 0.6, 0.6 / 1200)
    k = 8e8 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
    return fit_fourier(x, k, 0.1, 0.6)


def test_compiled_flexible_loop_equals_the_numpy_kernel():
    """0.6 s simulated (0.1 s settling) on rough track, a batch of two operating points at 30
    and 35 km/h (each window moves by two rack segments): the compiled loop's outputs -- the
    vehicle's and the track's -- agree with FlexibleKernel's NumPy step to 1e-9 relative to
    each channel's range, and both windows end at the same place."""
    runs, kernels = [], []
    for reference in (False, True):
        prep = prepare(CASE, _series(), [0.1, 0.2], [30 / 3.6, 35 / 3.6], duration=0.5,
                       settling_time=0.1, time_step=DT)
        assert isinstance(prep.kernel, CompiledFlexibleKernel)
        kernel = reference_kernel(prep.kernel) if reference else prep.kernel
        start = kernel.origin.copy()
        state = np.stack([eq.state for eq in prep.equilibria])
        _, out = integrate(kernel, state, prep.time_step, prep.n_steps, prep.offsets,
                           prep.record_start, prep.record_every)
        shifts = (kernel.origin - start) / kernel.couplings[0].track.block_length
        assert np.all(np.rint(shifts) >= 2)
        runs.append(out)
        kernels.append(kernel)
    fast, ref = runs
    assert fast.shape == ref.shape and fast.shape[2] == len(
        prep.systems[0].output_names) + len(prep.kernel.track_output_names)
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-30
    assert np.max(np.abs(fast - ref) / scale) < 3.5e-12  # measured 7.1e-13
    assert np.array_equal(kernels[0].origin, kernels[1].origin)
