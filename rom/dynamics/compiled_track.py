"""The compiled flexible-track time loop (numba): vehicle and windowed track in one step.

The NumPy reference is rackdyn.rom.dynamics.flexible_coupling.FlexibleKernel (the coupling is
written down in that module's and rackdyn.rom.track.flexible's docstrings); this module runs
the same step without leaving compiled code. Per step and operating point (row b):

1. the window follows the rearmost contact by whole rack segments (``window_origin``: the
   last joint ``window_margin`` behind it); when it moves by k segments the track's q, q' and
   stored previous q'' shift by k blocks (rackdyn.rom.track.flexible.shift_state);
2. the contact rows W(x) (:func:`contact_rows`, the compiled form of
   ``FlexibleTrack.contact_weights``): rail vertical and lateral under the 8 wheels (cubic
   Hermite, plus the clamped-element compliance a^3 b^3 / (3 EI l^3) in series with the
   previous step's force), rack longitudinal (u - e w') and vertical under each pinion with the
   joint blend over epsilon_alpha p;
3. the channel offsets: the frozen rail DOFs' rows of B times d = W q + c_l F, and the
   transmission error and its rate shifted by cos(a) W_x q + sin(a) W_z q and the same of
   d/dt (W q) = W q' + v (dW/dx) q;
4. the vehicle by rackdyn.rom.dynamics.compiled.evaluate_row (called, not copied);
5. the contact forces on the track (the frozen rail DOFs' generalised forces; -(cos a, sin a)
   F_m on the rack) and the track's q'' = M^-1 (W^T F - K q - C q') over one CSR pattern
   holding K and C as paired values;
6. recording (base outputs, then the track outputs of FlexibleKernel) and Zhai's update
   (Zhai 1996, psi = phi = 1/2; the first step psi = phi = 0) of vehicle and track.

Integer and float track data travel as two small vectors (``TRACK_INTS``, ``TRACK_FLOATS``,
built by :func:`track_arrays`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numba import njit
from rackdyn.rom.dynamics.compiled import N_WHEELS, evaluate_row

__all__ = ["TRACK_FLOATS", "TRACK_INTS", "contact_rows", "flexible_steps", "hermite_values",
           "track_arrays", "window_origin", "zhai_advance"]

TRACK_INTS = ("n_blocks", "block_size", "nodes_per_block", "segment_bays", "n_sleepers",
              "n_dof", "n_pinions")
"""Order of the integer track vector ``ti``."""
TRACK_FLOATS = ("element_length", "bay", "block_length", "length", "window_margin",
                "rail_EI_vertical", "rail_EI_lateral", "rack_contact_height",
                "rack_load_spread", "rack_kx", "rack_kz", "rack_fastener_offset", "joint_gap")
"""Order of the float track vector ``tf`` (SI: m, N m^2, N/m)."""
WIDTH = 12
"""Entries per contact row (as rackdyn.rom.track.flexible.WIDTH)."""


def track_arrays(track, n_pinions: int) -> tuple:
    """(ti, tf, k_ptr, k_idx, k_val, inv_mass) of a FlexibleTrack for :func:`flexible_steps`.

    K and C on one CSR pattern (the union; C's is a subset of K's): k_val[k] = (K_ij, C_ij).
    """
    p = track.params
    ti = np.array([track.n_blocks, track.block_size, p.segment_bays * p.rail_elements,
                   p.segment_bays, track.n_sleepers, track.n_dof, n_pinions], np.int64)
    tf = np.array([track.element_length, p.bay, track.block_length, track.length,
                   p.window_margin, p.rail_E * p.rail_Iy, p.rail_E * p.rail_Iz,
                   p.rack_contact_height, p.rack_load_spread, p.rack_kx, p.rack_kz,
                   p.rack_fastener_offset, p.joint_gap])
    k, c = sp.csr_matrix(track.stiffness), sp.csr_matrix(track.damping)
    pattern = (abs(k) + abs(c)).tocsr()
    pattern.sort_indices()
    rows = np.repeat(np.arange(track.n_dof), np.diff(pattern.indptr))
    cols = pattern.indices
    val = np.stack([np.asarray(k[rows, cols]).ravel(), np.asarray(c[rows, cols]).ravel()],
                   axis=-1)
    return (ti, tf, pattern.indptr.astype(np.int64), cols.astype(np.int64),
            np.ascontiguousarray(val), 1.0 / track.mass)


@njit(cache=True, inline="always")
def hermite_values(xi, length):
    """Cubic Hermite shape functions, their first and second x-derivatives at xi in [0, 1]
    (12 values: n1..n4, dn1..dn4, ddn1..ddn4): rackdyn.rom.track.flexible.hermite and
    hermite_curvature (Przemieniecki 1968, ch. 5)."""
    l = length
    x2, x3 = xi * xi, xi * xi * xi
    return (1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, l * (x3 - x2),
            (6 * x2 - 6 * xi) / l, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi,
            (12 * xi - 6) / (l * l), (6 * xi - 4) / l, (6 - 12 * xi) / (l * l),
            (6 * xi - 2) / l)


@njit(cache=True, inline="always")
def _rail_dof(ti, rail, node, comp):
    npb = ti[2]
    return (node // npb) * ti[1] + (rail * npb + node % npb) * 5 + comp


@njit(cache=True, inline="always")
def _sleeper_dof(ti, sleeper, comp):
    nsb, npb = ti[3], ti[2]
    return (sleeper // nsb) * ti[1] + 10 * npb + 4 * (sleeper % nsb) + comp


@njit(cache=True, inline="always")
def _rack_dof(ti, block, node, comp):
    return block * ti[1] + 10 * ti[2] + 6 * ti[3] + 3 * node + comp


@njit(cache=True, inline="always")
def window_origin(rear, tf):
    """Track position (m) of the window's rear end for the rearmost contact at ``rear`` (m):
    FlexibleTrack.window_origin."""
    seg = tf[2]
    return math.floor((rear - tf[4]) / seg + 1e-12) * seg


@njit(cache=True)
def _rail_row(x, rail, lateral, ti, tf, idx, wt, sl, c):
    """Row c: the rail's vertical (lateral) displacement at window position x (m); returns
    the clamped-element compliance (m/N). FlexibleTrack.rail_weights."""
    l = tf[0]
    n_nodes = ti[0] * ti[2]
    el = int(math.floor(x / l))
    el = min(max(el, 0), n_nodes - 2)
    xi = x / l - el
    h = hermite_values(xi, l)
    c0 = 2 if lateral else 0
    for k in range(4):
        idx[c, k] = _rail_dof(ti, rail, el + k // 2, c0 + k % 2)
        wt[c, k] = h[k]
        sl[c, k] = h[4 + k]
    for k in range(4, WIDTH):
        idx[c, k] = 0
        wt[c, k] = 0.0
        sl[c, k] = 0.0
    ei = tf[6] if lateral else tf[5]
    a = xi * (1 - xi)
    return a * a * a * l * l * l / (3.0 * ei)


@njit(cache=True)
def _rack_segment(x, longitudinal, ti, tf, idx, wt, sl, c, k0):
    """Entries k0..k0+5 of row c: the rack element holding x (unblended).
    FlexibleTrack._rack_segment_weights."""
    bay_l = tf[1]
    nsb = ti[3]
    bay = int(math.floor(x / bay_l))
    bay = min(max(bay, 0), ti[4] - 1)
    xi = x / bay_l - bay
    block, j = bay // nsb, bay % nsb
    h = hermite_values(xi, bay_l)
    e = tf[7]
    for k in range(4):
        idx[c, k0 + k] = _rack_dof(ti, block, j + k // 2, 1 + k % 2)
        if longitudinal:
            wt[c, k0 + k] = -e * h[4 + k]
            sl[c, k0 + k] = -e * h[8 + k]
        else:
            wt[c, k0 + k] = h[k]
            sl[c, k0 + k] = h[4 + k]
    if longitudinal:
        idx[c, k0 + 4] = _rack_dof(ti, block, j, 0)
        idx[c, k0 + 5] = _rack_dof(ti, block, j + 1, 0)
        wt[c, k0 + 4] = 1.0 - xi
        wt[c, k0 + 5] = xi
        sl[c, k0 + 4] = -1.0 / bay_l
        sl[c, k0 + 5] = 1.0 / bay_l
    else:
        for k in range(4, 6):
            idx[c, k0 + k] = 0
            wt[c, k0 + k] = 0.0
            sl[c, k0 + k] = 0.0


@njit(cache=True)
def _rack_row(x, longitudinal, ti, tf, idx, wt, sl, c):
    """Row c: the rack's longitudinal (vertical) displacement under a pinion at window
    position x (m), blended across a joint over the load spread (FlexibleTrack.rack_weights:
    fraction lambda = (x - J) / spread + 1/2 on the segment ahead, clipped to 0..1)."""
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
    xa = min(x, joint - 1e-9) if lam < 1.0 else x
    xb = max(x, joint) if lam > 0.0 else x
    _rack_segment(min(max(xa, 0.0), length), longitudinal, ti, tf, idx, wt, sl, c, 0)
    _rack_segment(min(max(xb, 0.0), length), longitudinal, ti, tf, idx, wt, sl, c, 6)
    inside = 1.0 / max(spread, 1e-300) if 0.0 < lam < 1.0 else 0.0
    behind = 1.0 if x < joint else 0.0
    la, lb = 1.0 - lam, lam
    for k in range(6):
        wa, wb = wt[c, k], wt[c, 6 + k]
        sl[c, k] = la * sl[c, k] * behind - inside * wa
        sl[c, 6 + k] = lb * sl[c, 6 + k] * (1.0 - behind) + inside * wb
        wt[c, k] = la * wa
        wt[c, 6 + k] = lb * wb


@njit(cache=True)
def contact_rows(x_wheels, wheel_rails, x_pinions, ti, tf, idx, wt, sl, local):
    """All contact rows at window positions (m), in place: rows (n_ch, WIDTH) of DOF indices,
    weights and slopes (1/m), ``local`` (n_ch,) m/N. Channels as
    FlexibleTrack.contact_weights: rail vertical per wheel, rail lateral per wheel, rack
    longitudinal per pinion, rack vertical per pinion."""
    n_w, n_p = x_wheels.size, x_pinions.size
    for w in range(n_w):
        local[w] = _rail_row(x_wheels[w], wheel_rails[w], False, ti, tf, idx, wt, sl, w)
        local[n_w + w] = _rail_row(x_wheels[w], wheel_rails[w], True, ti, tf, idx, wt, sl,
                                   n_w + w)
    for j in range(n_p):
        c = 2 * n_w + j
        _rack_row(x_pinions[j], True, ti, tf, idx, wt, sl, c)
        local[c] = 0.0
        _rack_row(x_pinions[j], False, ti, tf, idx, wt, sl, c + n_p)
        local[c + n_p] = 0.0


@njit(cache=True, inline="always")
def zhai_advance(x, y, a, prev, first, dt):
    """Zhai's explicit step (1996, psi = phi = 1/2) in place: x += (y + (a - prev/2) dt) dt on
    the first len(x) entries, y += (3/2 a - 1/2 prev) dt, prev = a; ``first`` takes prev = a
    (psi = phi = 0). As rackdyn.rom.dynamics.integrator.zhai_update."""
    if first:
        for m in range(a.size):
            prev[m] = a[m]
    for m in range(x.size):
        x[m] += ((a[m] - 0.5 * prev[m]) * dt + y[m]) * dt
    for m in range(a.size):
        d = a[m]
        y[m] += (d * 0.5 + (d - 0.5 * prev[m])) * dt
        prev[m] = d


@njit(cache=True, inline="always")
def _shift(arr, cut):
    """shift_state in place on one row: drop the first ``cut`` entries, zeros at the end."""
    n = arr.size
    for m in range(n - cut):
        arr[m] = arr[m + cut]
    for m in range(max(n - cut, 0), n):
        arr[m] = 0.0


@njit(cache=True)
def _track_outputs(out, col, q, d, s, pinion_x, origin, ti, tf, n_w):
    """Track outputs into out[col:]: rail deflection per wheel, per pinion the rack's
    longitudinal and vertical displacement and the fastener forces (longitudinal, vertical)
    at the support nearest to it, then the smallest joint opening (FlexibleKernel.outputs)."""
    n_p, nsb, n_blocks = pinion_x.size, ti[3], ti[0]
    for w in range(n_w):
        out[col + w] = d[w]
    col += n_w
    for j in range(n_p):
        bay = int(np.rint((s + pinion_x[j] - origin) / tf[1]))
        blk = min(bay // nsb, n_blocks - 1)
        node = bay - blk * nsb
        sl = blk * nsb + node
        fx = 0.0
        fz = 0.0
        if sl < ti[4]:
            ub = q[_rack_dof(ti, blk, node, 0)] + tf[11] * q[_rack_dof(ti, blk, node, 2)]
            fx = tf[9] * (ub - q[_sleeper_dof(ti, sl, 3)])
            zs = 0.5 * (q[_sleeper_dof(ti, sl, 0)] + q[_sleeper_dof(ti, sl, 1)])
            fz = tf[10] * (q[_rack_dof(ti, blk, node, 1)] - zs)
        out[col] = d[2 * n_w + j]
        out[col + 1] = d[2 * n_w + n_p + j]
        out[col + 2] = fx
        out[col + 3] = fz
        col += 4
    low = np.inf
    for blk in range(n_blocks - 1):
        o = tf[12] + q[_rack_dof(ti, blk + 1, 0, 0)] - q[_rack_dof(ti, blk, nsb, 0)]
        low = min(low, o)
    out[col] = low


@njit(cache=True, error_model="numpy")
def flexible_steps(state, prev, offsets, first_step, last_step, dt, t_start, record_start,
                   record_every, hist, k_rec, o_ptr, o_idx, o_val, o_off, li, ch_ptr, ch_idx,
                   ch_val, l_ptr, l_idx, l_val, f_ptr, f_idx, f_val, f0, inv_mass, wp, cm,
                   side, period, step, values, tq, tv, tp, ta, origin, forces, disp, speeds,
                   wheel_x, pinion_x, wheel_rails, cos_a, sin_a, ti, tf, k_ptr, k_idx, k_val,
                   t_inv_mass, rk_ptr, rk_idx, rk_val, rv_ptr, rv_idx, rv_val, rf_ptr, rf_idx,
                   rf_val):
    """Evaluate and advance vehicle and track over the steps first_step .. first_step + m - 1.

    Parameters
    ----------
    state, prev, offsets, first_step, last_step, dt, record_start, record_every, hist,
    k_rec, o_* and li .. values
        As rackdyn.rom.dynamics.compiled.zhai_steps (the vehicle with its lumped track
        frozen); ``hist`` has the base outputs then the track outputs (:func:`_track_outputs`).
    t_start : float
        Time of step 0 (s): contacts at s = v (t_start + step dt) + x_contact.
    tq, tv, tp, ta : (batch, n_dof)
        Track q, q', previous q'' and q'' (work), in the window of ``origin`` (batch,) m.
    forces : (batch, n_ch)
        Contact forces on the track of the last step (N; the local compliance's lag).
    disp : (batch, n_ch)
        Contact displacements d = W q + c_l F of the last evaluated step (m; work/output).
    speeds, wheel_x, pinion_x, wheel_rails, cos_a, sin_a
        Row speeds (m/s), contact positions from the vehicle centre (m), wheels' rails,
        pinion pressure angle.
    ti, tf, k_ptr, k_idx, k_val, t_inv_mass
        :func:`track_arrays`.
    rk_*, rv_*
        Frozen rail DOFs' displacement and velocity rows of B (compressed over the 16 rail
        channels; values per row b) -- the channel offsets of d and of the rates.
    rf_*
        Their generalised-force rows of Z over the state row from F_c (compressed over the
        16 rail channels): the contact forces on the rails.

    Returns
    -------
    int
        The next record index.
    """
    n = li[0]
    v0, a0, fc0, fm0 = li[3], li[10], li[4], li[8]
    md, mr = li[16], li[17]
    ny = n + 2 * N_WHEELS
    n_w, n_p = wheel_x.size, pinion_x.size
    n_r = 2 * n_w
    n_ch = n_r + 2 * n_p
    nt = ti[5]
    bs = ti[1]
    seg = tf[2]
    n_base = o_ptr.size - 1
    idx = np.zeros((n_ch, WIDTH), np.int64)
    wt = np.zeros((n_ch, WIDTH))
    sl = np.zeros((n_ch, WIDTH))
    local = np.zeros(n_ch)
    rate = np.zeros(n_ch)
    off = np.empty(offsets.shape[2])
    xw = np.empty(n_w)
    xp = np.empty(n_p)
    out = np.empty(hist.shape[1])
    for i in range(offsets.shape[0]):
        s_i = first_step + i
        rec = s_i >= record_start and (s_i - record_start) % record_every == 0
        for b in range(state.shape[0]):
            row = state[b]
            q, v, pq, acc = tq[b], tv[b], tp[b], ta[b]
            fb, d = forces[b], disp[b]
            speed = speeds[b]
            s = (t_start + s_i * dt) * speed
            rear = np.inf
            for w in range(n_w):
                rear = min(rear, s + wheel_x[w])
            for j in range(n_p):
                rear = min(rear, s + pinion_x[j])
            org = window_origin(rear, tf)
            if org != origin[b]:
                cut = int(np.rint((org - origin[b]) / seg)) * bs
                _shift(q, cut)
                _shift(v, cut)
                _shift(pq, cut)
                origin[b] = org
            for w in range(n_w):
                xw[w] = s + wheel_x[w] - org
            for j in range(n_p):
                xp[j] = s + pinion_x[j] - org
            contact_rows(xw, wheel_rails, xp, ti, tf, idx, wt, sl, local)
            for c in range(n_ch):
                dc = local[c] * fb[c]
                rc = 0.0
                for k in range(WIDTH):
                    g = idx[c, k]
                    dc += wt[c, k] * q[g]
                    rc += wt[c, k] * v[g] + speed * sl[c, k] * q[g]
                d[c] = dc
                rate[c] = rc
            for m in range(off.size):
                off[m] = offsets[i, b, m]
            for c in range(n_r):
                for k in range(rk_ptr[c], rk_ptr[c + 1]):
                    off[rk_idx[k]] += rk_val[b, k] * d[c]
                for k in range(rv_ptr[c], rv_ptr[c + 1]):
                    off[rv_idx[k]] += rv_val[b, k] * rate[c]
            for j in range(n_p):
                cx, cz = n_r + j, n_r + n_p + j
                off[md + j] += cos_a[j] * d[cx] + sin_a[j] * d[cz]
                off[mr + j] += cos_a[j] * rate[cx] + sin_a[j] * rate[cz]
            evaluate_row(row, off, li, ch_ptr, ch_idx, ch_val[b], l_ptr, l_idx, l_val[b],
                         f_ptr, f_idx, f_val[b], f0[b], inv_mass, wp[b], cm[b], side, period,
                         step, values)
            if rec:
                for o in range(n_base):
                    a = o_off[b, o]
                    for k in range(o_ptr[o], o_ptr[o + 1]):
                        a += o_val[b, k] * row[o_idx[k]]
                    out[o] = a
                _track_outputs(out, n_base, q, d, s, pinion_x, org, ti, tf, n_w)
                for o in range(out.size):
                    hist[b, o, k_rec] = out[o]
            # contact forces on the track and the track's q''
            for c in range(n_r):
                f = 0.0
                for k in range(rf_ptr[c], rf_ptr[c + 1]):
                    f += rf_val[b, k] * row[fc0 + rf_idx[k]]
                fb[c] = f
            for j in range(n_p):
                fb[n_r + j] = -cos_a[j] * row[fm0 + j]
                fb[n_r + n_p + j] = -sin_a[j] * row[fm0 + j]
            for m in range(nt):
                acc[m] = 0.0
            for c in range(n_ch):
                for k in range(WIDTH):
                    acc[idx[c, k]] += wt[c, k] * fb[c]
            for m in range(nt):
                a = acc[m]
                for k in range(k_ptr[m], k_ptr[m + 1]):
                    g = k_idx[k]
                    a -= k_val[k, 0] * q[g] + k_val[k, 1] * v[g]
                acc[m] = a * t_inv_mass[m]
            if s_i == last_step:
                continue
            zhai_advance(row[:n], row[v0:v0 + ny], row[a0:a0 + ny], prev[b], s_i == 0, dt)
            zhai_advance(q, v, acc, pq, s_i == 0, dt)
        if rec:
            k_rec += 1
        if s_i == last_step:
            break
    return k_rec
