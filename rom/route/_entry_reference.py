"""The rack entry's step written with NumPy arrays over a batch of runs: the reference the
compiled loop of :mod:`rackdyn.rom.route.rack_entry` is tested against
(tests/test_rack_entry.py). Not used by the application."""

from __future__ import annotations

import math

import numpy as np
from rackdyn.rom.route.rack_entry import (
    SETTLE_TOLERANCE,
    SETTLE_WINDOW_S,
    EntryModel,
    EntryResult,
    run_ends,
)

__all__ = ["simulate_entry_reference"]


def simulate_entry_reference(model: EntryModel, speed, phase, duration: float | None = None,
                   dt: float = 2e-5, record_every: int = 0) -> EntryResult:
    """Run the entry (module docstring) for speeds v [m/s] and phases u [-] (broadcast).

    ``duration`` [s]: every run's length; default each run until the pinion is on the fixed
    rack and the mesh has had :data:`SETTLE_WINDOW_S` to settle (module docstring).
    ``record_every`` > 0 keeps every n-th step of the normal mesh force (NaN after a run's
    end).
    """
    v, u, t_end = run_ends(model, speed, phase, duration, dt)
    m = model
    on_piece = m.piece_length > 0.0
    l_tr = max(m.transfer_length, 0.0)
    gap = u * m.backlash
    ca = math.cos(m.pressure_angle)
    c_mesh = 2.0 * m.mesh_damping_ratio * math.sqrt(m.mesh_stiffness * m.effective_mass)
    x = np.zeros(v.shape)
    q = np.zeros(v.shape)
    w = np.zeros(v.shape)
    xd, qd, wd = v.copy(), v * (1.0 + m.synchronisation_slip), np.zeros(v.shape)
    t_contact = np.full(v.shape, np.inf)
    in_contact = np.zeros(v.shape, dtype=bool)
    strikes = np.zeros(v.shape, dtype=int)
    tr_strikes = np.zeros(v.shape, dtype=int)
    peak = np.zeros(v.shape)
    tr_peak = np.full(v.shape, np.nan if not on_piece else 0.0)
    unsettled = np.zeros(v.shape, dtype=bool)
    f_lo, f_hi = (1.0 - SETTLE_TOLERANCE) * m.steady_force, \
        (1.0 + SETTLE_TOLERANCE) * m.steady_force
    gain = m.pinion_mass / m.drive_time_constant
    n = int(math.ceil(float(np.max(t_end)) / dt))
    rec_t, rec_f = [], []
    for k in range(n):
        t = k * dt
        active = t < t_end
        if on_piece:  # the piece's share: 1 over it, 1 - lambda over the transfer, then 0
            share = np.clip((m.piece_length + l_tr - x) / l_tr, 0.0, 1.0) if l_tr > 0.0 \
                else (x < m.piece_length).astype(float)
            wk, wdk = share * w, share * wd
        else:
            share, wk, wdk = 0.0, 0.0, 0.0
        delta = (q - x + wk - gap) * ca
        rate = (qd - xd + wdk) * ca
        f = np.where(delta > 0.0, np.maximum(m.mesh_stiffness * delta + c_mesh * rate, 0.0),
                     0.0)
        # the reverse flank, j_t behind the working one
        back = -delta - m.backlash * ca
        f_rev = np.where(back > 0.0, np.maximum(m.mesh_stiffness * back - c_mesh * rate, 0.0),
                         0.0)
        touching = (f > 0.0) & active
        onset = touching & ~in_contact
        strikes += onset
        in_contact = touching
        if on_piece:
            transfer = active & (x >= m.piece_length)
            tr_strikes += onset & transfer
            tr_peak = np.where(transfer, np.maximum(tr_peak, f), tr_peak)
        late = active & (t >= t_end - SETTLE_WINDOW_S)
        unsettled |= late & (~touching | (f < f_lo) | (f > f_hi))
        t_contact = np.where(touching & np.isinf(t_contact), t, t_contact)
        peak = np.where(active, np.maximum(peak, f), peak)
        ft = (f - f_rev) * ca
        engaged = np.isfinite(t_contact)
        ramp = np.where(engaged, np.clip((t - t_contact) / m.handover_time, 0.0, 1.0), 0.0)
        f_adh = m.grade_load * (1.0 - ramp)
        # the pinion drive: pitch speed (1 + s) v before contact, then the vehicle's speed v
        speed_fb = np.where(engaged, v - xd, v * (1.0 + m.synchronisation_slip) - qd)
        f_drive = m.grade_load * ramp + gain * speed_fb
        xdd = (ft + f_adh - m.grade_load) / m.vehicle_mass
        qdd = (f_drive - ft) / m.pinion_mass
        wdd = (-share * ft - m.piece_stiffness * w - m.piece_damping * wd) / m.piece_mass \
            if on_piece else 0.0
        xd, qd, wd = xd + dt * xdd, qd + dt * qdd, wd + dt * wdd
        x, q, w = x + dt * xd, q + dt * qd, w + dt * wd
        if record_every and k % record_every == 0:
            rec_t.append(t)
            rec_f.append(np.where(active, f, np.nan))
    time = np.array(rec_t) if record_every else None
    force = np.moveaxis(np.array(rec_f), 0, -1) if record_every else None
    return EntryResult(peak, m.steady_force, strikes, ~unsettled, t_contact, time, force,
                       tr_peak, tr_strikes, t_end)
