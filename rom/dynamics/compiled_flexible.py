"""The compiled flexible-track time loop (numba): vehicle and windowed track in one step.

The NumPy reference is rackdyn.rom.dynamics._reference.FlexibleKernel (the coupling is
written down in rackdyn.rom.dynamics.flexible_coupling's and rackdyn.rom.track.flexible's
docstrings); this module runs the same step without leaving compiled code. Per operating
point (row b), each running the whole chunk in turn, and step:

1. the window follows the rearmost contact by whole rack segments (``window_origin``: the
   last joint ``window_margin`` behind it); when it moves by k segments the track's q, q' and
   stored previous q'' shift by k blocks (rackdyn.rom.track.flexible.shift_state);
2. the contact rows W(x) (rackdyn.rom.track.flexible_compiled.contact_rows, the compiled form
   of ``FlexibleTrack.contact_weights``), with the clamped-element compliance of the rails in
   series with the previous step's force;
3. the channel offsets: the frozen rail DOFs' rows of B times d = W q + c_l F, and the
   transmission error and its rate shifted by cos(a) W_x q + sin(a) W_z q and the same of
   d/dt (W q) = W q' + v (dW/dx) q; each wheel's lateral creep-force state gains the rail's
   share of the rail's lateral step W_y q since the last step (:func:`rail_creep_share`);
4. the vehicle by rackdyn.rom.dynamics.compiled's row functions (called, not copied:
   entry_channels, row_contact, entry_accelerations, as zhai_steps runs them);
5. the contact forces on the track (the frozen rail DOFs' generalised forces; -(cos a, sin a)
   F_m on the rack) and the track's q'' = -M^-1 (K q + C q') + M^-1 W^T F
   (track_accelerations' stencil_accelerations, track_load), the wheels' longitudinal creep
   forces -F_cx on the rails (rail_axial_load), with the longitudinal ballast law's
   correction on the sleepers (ballast_step: k_e u - R(u, u_p), the irreversible
   displacements u_p updated; rackdyn.rom.track.ballast; not called for the linear law);
6. recording (base outputs, then the track outputs) and Zhai's update (Zhai 1996,
   psi = phi = 1/2; the first step psi = phi = 0) of vehicle and track.

Arguments: the vehicle's structures of rackdyn.rom.dynamics.compiled (:class:`Steps`,
:class:`Record`, :class:`Vehicle`, :class:`Contact`, :class:`MeshTable`), the track
(rackdyn.rom.track.flexible_compiled.TrackArrays), its state (:class:`TrackState`) and the
vehicle-track coupling (:class:`TrackCoupling`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.rom.contact.wheel_rail import saturation_rest
from rackdyn.rom.dynamics.compiled import (
    L_FR,
    L_LZ,
    L_LZR,
    L_TR,
    N_WHEELS,
    entry_accelerations,
    entry_channels,
    row_contact,
    vehicle_entries,
    zhai_advance,
)
from rackdyn.rom.track.flexible_compiled import (
    WIDTH,
    ContactRows,
    ballast_elastic_plastic,
    ballast_step,
    contact_rows,
    rail_axial_load,
    shift_sleepers,
    shift_window,
    sleeper_extremes,
    stencil_accelerations,
    track_load,
    track_outputs,
    window_origin,
)

__all__ = ["TrackCoupling", "TrackState", "flexible_steps", "rail_creep_share"]


class TrackState(NamedTuple):
    """The track's state per row b (work and output of :func:`flexible_steps`).

    Attributes
    ----------
    q, v, prev, acc : (batch, size) -- track q (m, rad), q', previous q'' and q'' (work),
        DOF-type major (rackdyn.rom.track.flexible_compiled.permute, track_vectors)
    origin : (batch,) m -- track position of each window's rear end
    forces : (batch, n_ch) N -- contact forces on the track of the last step (the local
        compliance's lag)
    disp : (batch, n_ch) m -- contact displacements d = W q + c_l F of the last evaluated step
    plastic : (batch, n_sleepers) m -- the sleepers' irreversible longitudinal displacements
        u_p (rackdyn.rom.track.ballast; zero with the linear law)
    lateral : (batch, n_w) m -- the rails' lateral displacement W_y q at each wheel's contact
        at the last evaluated step (NaN: none yet), for the rail's share of the lateral creep
        force (:func:`rail_creep_share`)
    """

    q: np.ndarray
    v: np.ndarray
    prev: np.ndarray
    acc: np.ndarray
    origin: np.ndarray
    forces: np.ndarray
    disp: np.ndarray
    plastic: np.ndarray
    lateral: np.ndarray


class TrackCoupling(NamedTuple):
    """How vehicle and track meet (rackdyn.rom.dynamics.flexible_coupling.FlexibleCoupling).

    Attributes
    ----------
    speeds : (batch,) m/s; wheel_x (8,), pinion_x (P,) : m from the vehicle centre
    wheel_rails : (8,) int -- rail of each wheel (0 left, 1 right)
    cos_a, sin_a : (P,) -- pinion pressure angle
    rk_ptr, rk_idx, rk_val : the frozen rail DOFs' displacement rows of B (compressed over the
        16 rail channels; rk_val (batch, nnz))
    rv_ptr, rv_idx, rv_val : their velocity rows of B
    rf_ptr, rf_idx, rf_val : their generalised-force rows of Z over the state row from F_c:
        the contact forces on the rails
    creep_lateral_stiffness : (batch,) N/m -- f22 / l at the reference load N_0, the lag's
        tangential contact spring (:func:`rail_creep_share`)
    """

    speeds: np.ndarray
    wheel_x: np.ndarray
    pinion_x: np.ndarray
    wheel_rails: np.ndarray
    cos_a: np.ndarray
    sin_a: np.ndarray
    rk_ptr: np.ndarray
    rk_idx: np.ndarray
    rk_val: np.ndarray
    rv_ptr: np.ndarray
    rv_idx: np.ndarray
    rv_val: np.ndarray
    rf_ptr: np.ndarray
    rf_idx: np.ndarray
    rf_val: np.ndarray
    creep_lateral_stiffness: np.ndarray


@njit(cache=True, inline="always")
def rail_creep_share(stiffness, normal, reference_load, friction, creep, lateral, previous):
    """The change [N] of a wheel's lateral creep-force state over one step from its rail's
    lateral motion: (f22 / l) (N / N_0)^(2/3) t (y_r - y_r,prev), 0 without a previous step.

    The lag tau F' + F = F_ss (tau = l / v, rackdyn.rom.contact.wheel_rail) with the rail's
    lateral velocity in the lateral creepage, xi_y = (dy_w + R dphi_w - dy_r) / v - psi_w,
    gives F' = ... + (f22 / l) t dy_r, independent of the speed: the tangential contact
    spring between wheel and rail. Integrated over the step as a displacement increment (y_r
    the rail's lateral displacement W_y q at the moving contact: the rail's material velocity
    and its local yaw v dW/dx q both counted) rather than by the creep state's two-step
    velocity formula, the spring is a displacement force Zhai's scheme carries up to
    omega dt < 2; through the velocity formula it is unstable on the rail's 17-30 kg contact
    point below about 10 km/h at 6e-5 s (docs/theory/flexible_track.md). The relaxation
    -(v / l) F of the whole state still acts on it (with the spring: a Maxwell element).
    f22 scales with the normal load as in Kalker's law (wheel_rail.creep_forces_at:
    f22 ~ (N/N_0)^(2/3), N of the last evaluation) and t is the saturation law's tangent at
    the state's resultant ``creep`` [N] against ``friction`` mu N
    (wheel_rail.saturation_tangent): the rail's slip meets the contact the wheel's own slip
    meets, soft once the creep force nears mu N (without t a curve's saturated contact kept
    the full spring and the flange force oscillated)."""
    if not np.isfinite(previous):
        return 0.0
    load = max(normal, 0.0)
    # (N/N_0)^(2/3) t = ((N/N_0) (1 - F/(mu N)))^(2/3): one cube root instead of two (with
    # the resultant by sqrt instead of hypot, 4.88 against 5.03 us a step, alternately on a
    # mid-run chunk, least of 21; the values differ in the last bits)
    root = np.cbrt(load / reference_load * saturation_rest(creep, friction * load))
    return stiffness * root * root * (lateral - previous)


@njit(cache=True, error_model="numpy")
def flexible_steps(state, prev, offsets, run, rec, veh, con, mesh, trk, ts, cp, fz):
    """Evaluate and advance vehicle and track over the steps run.first .. run.first + m - 1.

    Parameters
    ----------
    state, prev, offsets, run, rec, veh, con, mesh
        As rackdyn.rom.dynamics.compiled.zhai_steps (the vehicle with its lumped track
        frozen); ``rec.hist`` has the base outputs then the track outputs
        (rackdyn.rom.track.flexible_compiled.track_outputs, then the window's largest sleeper
        displacement and irreversible displacement before this step's update); contacts at
        s(t) + x_contact with the reference's position s(t) and speed from the offsets'
        channels TR (rackdyn.rom.vehicle.motion).
    trk : rackdyn.rom.track.flexible_compiled.TrackArrays
        The track (vectors DOF-type major).
    ts : TrackState
        The track's state, advanced in place.
    cp : TrackCoupling
        Speeds, contact positions, pinion angles and the frozen rail DOFs' rows of B and Z.
    fz : (m, batch, n) or (0, batch, n)
        F_0 of each step (rackdyn.rom.dynamics.compiled.zhai_steps' ``forces``) or none.

    Returns
    -------
    int
        The next record index.
    """
    li, ti, tf = veh.li, trk.ti, trk.tf
    first_step, last_step, dt = run.first, run.last, run.dt
    record_start, record_every, k_rec = run.record_start, run.record_every, run.k_rec
    hist = rec.hist
    o_ptr, o_idx, o_val, o_off = rec.o_ptr, rec.o_idx, rec.o_val, rec.o_off
    f0, inv_mass = veh.f0, veh.inv_mass
    wp, cm, side = con.wp, con.cm, con.side
    tq, tv, tp, ta, origin, forces, disp = ts.q, ts.v, ts.prev, ts.acc, ts.origin, \
        ts.forces, ts.disp
    wheel_x, pinion_x, wheel_rails = cp.wheel_x, cp.pinion_x, cp.wheel_rails
    cos_a, sin_a = cp.cos_a, cp.sin_a
    rk_ptr, rk_idx, rk_val = cp.rk_ptr, cp.rk_idx, cp.rk_val
    rv_ptr, rv_idx, rv_val = cp.rv_ptr, cp.rv_idx, cp.rv_val
    rf_ptr, rf_idx, rf_val = cp.rf_ptr, cp.rf_idx, cp.rf_val
    k_creep, lat_prev, nf0 = cp.creep_lateral_stiffness, ts.lateral, li[5]
    n = li[0]
    v0, a0, fc0, fm0 = li[3], li[10], li[4], li[8]
    md, mr, lz, lzr, tr, fr0 = li[16], li[17], li[L_LZ], li[L_LZR], li[L_TR], li[L_FR]
    ny = n + 2 * N_WHEELS
    n_w, n_p = wheel_x.size, pinion_x.size
    n_r = 2 * n_w
    n_ch = n_r + 2 * n_p
    nb, stride, nsb = ti[0], ti[7], ti[3]
    seg = tf[2]
    n_track_out = n_w + 4 * n_p + 1  # track_outputs' entries before the sleepers' two
    n_base = o_ptr.size - 1
    rows = ContactRows(np.zeros((n_ch, WIDTH), np.int64), np.zeros((n_ch, WIDTH)),
                       np.zeros((n_ch, WIDTH)), np.zeros(n_ch))
    idx, wt, sl, local = rows.idx, rows.wt, rows.sl, rows.local
    rate = np.zeros(n_ch)
    off = np.empty(offsets.shape[2])
    xw = np.empty(n_w)
    xp = np.empty(n_p)
    f_rail = np.empty(n_w)
    out = np.empty(hist.shape[1])
    # the sparse products by entries, interleaved across rows (compiled.entry_order)
    (ch_rows, ch_i, ch_v), (l_rows, l_i, l_v), (f_rows, f_i, f_v) = vehicle_entries(veh)
    varying = fz.shape[0] > 0
    # the arrays the step's calls take, not the TrackArrays struct (each array a call is given
    # counts a reference up and down: flexible_compiled.stencil_accelerations)
    g_idx, g_val, g_kind = trk.g_idx, trk.g_val, trk.g_kind
    e_rows, e_ptr, e_idx, e_val = trk.e_rows, trk.e_ptr, trk.e_idx, trk.e_val
    t_inv_mass, sleeper_pos = trk.inv_mass, trk.sleeper_pos
    elastic_plastic = ballast_elastic_plastic(tf)
    k_next = k_rec
    # The operating points are independent: each runs the whole chunk in turn, so that its
    # views (its rows of the state, the track's vectors, the parameters) are made once per
    # chunk, not at every step (as zhai_steps does; about 1 % of the step, measured: the
    # reference counts perf put at a fifth of the loop's time were the struct's, above).
    for b in range(state.shape[0]):
        row, pb = state[b], prev[b]
        x, y, dd = row[:n], row[v0:v0 + ny], row[a0:a0 + ny]
        q, v, pq, acc = tq[b], tv[b], tp[b], ta[b]
        fb, d, plastic, lat_b = forces[b], disp[b], ts.plastic[b], lat_prev[b]
        wpb, cmb, bnb, f0b = wp[b], cm[b], con.bn[b], f0[b]
        chv, lv, fv = ch_v[b], l_v[b], f_v[b]
        rkv, rvv, rfv = rk_val[b], rv_val[b], rf_val[b]
        ob, ov, hb = o_off[b], o_val[b], hist[b]
        kc = k_creep[b]
        k = k_rec
        for i in range(offsets.shape[0]):
            s_i = first_step + i
            keep = s_i >= record_start and (s_i - record_start) % record_every == 0
            # the reference motion's position and speed (rackdyn.rom.vehicle.motion), from
            # the channels TR of the offsets (s = v t at constant speed)
            speed = offsets[i, b, tr + 1]
            s = offsets[i, b, tr + 2]
            rear = np.inf
            for w in range(n_w):
                rear = min(rear, s + wheel_x[w])
            for j in range(n_p):
                rear = min(rear, s + pinion_x[j])
            org = window_origin(rear, tf)
            if org != origin[b]:
                kk = int(np.rint((org - origin[b]) / seg))
                shift_window(q, kk, nb, stride)
                shift_window(v, kk, nb, stride)
                shift_window(pq, kk, nb, stride)
                shift_sleepers(plastic, kk, nsb)
                origin[b] = org
            for w in range(n_w):
                xw[w] = s + wheel_x[w] - org
            for j in range(n_p):
                xp[j] = s + pinion_x[j] - org
            contact_rows(xw, wheel_rails, xp, ti, tf, stride, rows)
            for c in range(n_ch):
                dc = 0.0
                rc = 0.0
                for e in range(4 if c < n_r else WIDTH):  # rail rows use 4 entries
                    g = idx[c, e]
                    dc += wt[c, e] * q[g]
                    rc += wt[c, e] * v[g] + speed * sl[c, e] * q[g]
                if n_w <= c < n_r:  # the rail's share of the wheel's lateral creep force
                    w = c - n_w
                    row[fc0 + 2 * w + 1] += rail_creep_share(
                        kc, row[nf0 + w], wpb[1], wpb[6],
                        math.sqrt(row[fc0 + 2 * w] ** 2 + row[fc0 + 2 * w + 1] ** 2), dc, lat_b[w])
                    lat_b[w] = dc
                d[c] = dc + local[c] * fb[c]
                rate[c] = rc
            for m in range(off.size):
                off[m] = offsets[i, b, m]
            for c in range(n_r):
                for e in range(rk_ptr[c], rk_ptr[c + 1]):
                    off[rk_idx[e]] += rkv[e] * d[c]
                for e in range(rv_ptr[c], rv_ptr[c + 1]):
                    off[rv_idx[e]] += rvv[e] * rate[c]
            for j in range(n_p):
                cx, cz = n_r + j, n_r + n_p + j
                off[md + j] += cos_a[j] * d[cx] + sin_a[j] * d[cz]
                off[mr + j] += cos_a[j] * rate[cx] + sin_a[j] * rate[cz]
                off[lz + j] -= d[cz]  # the pinion's lift relative to the displaced rack
                off[lzr + j] -= rate[cz]
            # compiled.evaluate_row in its entry-ordered form (the same sums in the same
            # order as zhai_steps runs them: channels, contact laws, accelerations)
            entry_channels(row, off, li, ch_rows, ch_i, chv)
            row_contact(row, li, wpb, cmb, side, mesh, bnb, con.sa)
            if varying:
                entry_accelerations(row, li, l_rows, l_i, lv, f_rows, f_i, fv, fz[i, b],
                                    inv_mass)
            else:
                entry_accelerations(row, li, l_rows, l_i, lv, f_rows, f_i, fv, f0b, inv_mass)
            if keep:
                for o in range(n_base):
                    a = ob[o]
                    for e in range(o_ptr[o], o_ptr[o + 1]):
                        a += ov[e] * row[o_idx[e]]
                    out[o] = a
                track_outputs(out, n_base, q, d, s, pinion_x, org, ti, tf, n_w)
                u_max, p_max = sleeper_extremes(q, plastic, sleeper_pos)
                out[n_base + n_track_out] = u_max
                out[n_base + n_track_out + 1] = p_max
                for o in range(out.size):
                    hb[o, k] = out[o]
                k += 1
            # contact forces on the track and the track's q''
            for c in range(n_r):
                f = 0.0
                for e in range(rf_ptr[c], rf_ptr[c + 1]):
                    f += rfv[e] * row[fc0 + rf_idx[e]]
                fb[c] = f
            for j in range(n_p):  # both flanks (rackdyn.rom.contact.mesh_force)
                fb[n_r + j] = -cos_a[j] * (row[fm0 + j] - row[fr0 + j])
                fb[n_r + n_p + j] = -sin_a[j] * (row[fm0 + j] + row[fr0 + j])
            stencil_accelerations(acc, q, v, g_idx, g_val, g_kind, e_rows, e_ptr, e_idx,
                                  e_val, nb)
            track_load(acc, rows, fb, n_r, t_inv_mass)
            for w in range(n_w):  # the creep force on the wheel is F_cx; on the rail -F_cx
                f_rail[w] = -row[fc0 + 2 * w]
            rail_axial_load(acc, xw, wheel_rails, f_rail, ti, tf, t_inv_mass)
            if elastic_plastic:
                ballast_step(acc, q, plastic, tf, sleeper_pos, t_inv_mass)
            if s_i == last_step:
                break
            zhai_advance(x, y, dd, pb, s_i == 0, dt)
            zhai_advance(q, v, acc, pq, s_i == 0, dt)
        k_next = k
    return k_next


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
