"""The rack entry: a pinion meeting a sprung and damped entry piece, a short simulation along
the rack.

A reduced model of its own, along the rack only (not the coupled vehicle-track model of
:mod:`rackdyn.rom.dynamics`): what the entry's first tooth strikes do to the mesh force, and how
that depends on the speed and the arrival tooth phase.

Degrees of freedom (x forwards = uphill, SI)
-------------------------------------------
* the vehicle, x: mass M (the case's vehicle, :func:`rackdyn.rom.vehicle.bodies.build_vehicle`);
* the pinion's pitch-line displacement q = r phi: mass m_p = J / r^2 (J the pinion with the
  reflected drive, ``[vehicle] pinion_inertia_kg_m2``; r the pitch radius);
* the entry piece, w: the first ``entry_teeth`` teeth of the rack on a carrier of mass m_e held
  by a spring k_e and a damper c_e along the rack (``[rack_entry]``, typical values). Beyond the
  entry piece the rack is fixed.

The working flanks close when the pinion has turned more than it rolled by the arrival gap g:
xi = q - x + w (the pinion's pitch point falls back by q - x, the piece's tooth comes
forward by w; w only while the pinion is over the entry piece), normal deflection
delta = (xi - g) cos(alpha), normal force F = k_m delta + c_m d(delta)/dt while positive, else 0
(contact lost), and on the reverse flank, j_t behind, F_r = k_m delta_r - c_m d(delta)/dt
with delta_r = -delta - j_t cos(alpha) while positive (j_t the backlash);
c_m = 2 zeta sqrt(k_m m_eff) with zeta the case's ``mesh_damping_ratio`` and
1/m_eff = cos^2(alpha) (1/m_p + 1/M). With F_t = (F - F_r) cos(alpha):

    M x'' = F_t + F_a(t) - m g sin(theta) - W
    m_p q'' = F_d(t) - F_t
    m_e w'' = -F_t - k_e w - c_e w'              (while the pinion is over the entry piece)

Drive and handover: until the first contact the adhesion drive holds the vehicle at its speed v
(F_a = m g sin(theta) + W) and the pinion drive holds the pinion's pitch speed at (1 + s) v
(``synchronisation_slip`` s: the pinion turns a little faster, so that it closes the gap); from
the first contact the adhesion force ramps down to 0 over ``handover_time_s`` while the pinion
drive's feed-forward ramps up to the grade load and its speed feedback (gain K = the pinion
mass over ``drive_time_constant_s``) holds the vehicle's speed v.

The arrival phase
-----------------
The arrival tooth phase u in [0, 1) is the position of the pinion's tooth in the rack's tooth
space when it comes over the entry: the working flanks are g = u j_t apart (j_t the
circumferential backlash, ``[gear] backlash_mm``). Drawn from the seed
(:func:`arrival_phase`). **Not modelled:** an arrival tip on tip (outside the play), which real
entry pieces take up by yielding vertically; here the piece yields along the rack.

The transfer onto the fixed rack
--------------------------------
Beyond the entry piece the rack is fixed. While the pinion's centre runs over the transfer
length L_tr = (eps_alpha - 1) p past the piece's end (eps_alpha the transverse contact ratio,
:func:`rackdyn.meshes.geometry.pinion_rack_geometry`: the stretch where two tooth pairs are in
contact, the piece's last tooth and the fixed rack's first), the load passes from one to the
other: with the share lambda = (x - L) / L_tr (0 to 1) the mesh deflection is
delta = (q - x + (1 - lambda) w - g) cos(alpha) -- the two tooth pairs in parallel with the
stiffness shares 1 - lambda and lambda (a linear load share over the double-contact stretch:
an idealisation, the real share follows each pair's stiffness over the path of contact) --
and the piece carries (1 - lambda) F_t; afterwards it swings free (no contact) and the pinion
runs on the fixed rack alone, where the piece's deflection under load, F_t / k_e, no longer
shortens the mesh: the transfer's own strike.

Reported (:class:`EntryResult`): the peak normal mesh force, its ratio to the steady force
after the handover (m g sin(theta) + W) / cos(alpha) (the first pinion alone takes the load;
the second is still on the approach), the number of tooth strikes (contact onsets) over the
whole run -- arrival, the piece and the transfer -- and whether the mesh has settled: over the
last :data:`SETTLE_WINDOW_S` of the run the contact stayed closed and the force stayed within
:data:`SETTLE_TOLERANCE` of the steady force. **The run goes on until the pinion is on the
fixed rack and the mesh force has had time to settle**: to the later of the transfer's end
((L + L_tr) / v) and the handover's end (the first contact, u j_t / (s v) by hand, plus
``handover_time_s``), plus :data:`SETTLE_WINDOW_S` (without a piece, ``entry_teeth = 0``: a
rigid entry, the handover's end plus the window). The peak and strikes of the transfer alone
are ``transfer_peak_force`` and ``transfer_strikes``. **Not modelled:** an arrival tip on tip
(outside the play), which real entry pieces take up by yielding vertically; here the piece
yields along the rack. Integrated by the semi-implicit Euler method at ``dt`` (stable for
omega dt < 2; the default 2e-5 s gives omega dt < 0.08 for the stiffest mode, the mesh on the
entry piece's mass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.vehicle.bodies import build_vehicle
from rackdyn.rom.vehicle.traction import grade_force, running_resistance

__all__ = ["ENTRY_FIELDS", "SETTLE_TOLERANCE", "SETTLE_WINDOW_S", "EntryModel", "EntryResult",
           "arrival_phase", "entry_model", "run_ends", "simulate_entry"]

SETTLE_WINDOW_S = 0.3
"""Time at the end of the run over which the mesh must have settled [s] (several periods of
the vehicle-pinion mode on the drive's speed loop, ``drive_time_constant_s`` = 0.2 s
typical)."""
SETTLE_TOLERANCE = 0.1
"""Largest |F / F_steady - 1| over :data:`SETTLE_WINDOW_S` for a settled mesh [-]."""


@dataclass(frozen=True)
class EntryModel:
    """Parameters of the entry simulation (SI; module docstring)."""

    vehicle_mass: float
    pinion_mass: float
    mesh_stiffness: float
    mesh_damping_ratio: float
    pressure_angle: float
    backlash: float
    piece_mass: float
    piece_stiffness: float
    piece_damping: float
    piece_length: float
    grade_load: float
    synchronisation_slip: float
    handover_time: float
    drive_time_constant: float
    transfer_length: float = 0.0

    @property
    def effective_mass(self) -> float:
        """m_eff along the line of action [kg]: 1 / (cos^2(alpha) (1/m_p + 1/M))."""
        c = math.cos(self.pressure_angle)
        return 1.0 / (c * c * (1.0 / self.pinion_mass + 1.0 / self.vehicle_mass))

    @property
    def steady_force(self) -> float:
        """Normal mesh force after the handover [N]: grade load / cos(alpha)."""
        return self.grade_load / math.cos(self.pressure_angle)


@dataclass(frozen=True)
class EntryResult:
    """One entry (or a sweep, arrays of the same shape as the speeds and phases).

    Attributes
    ----------
    peak_force : numpy.ndarray
        Largest normal mesh force on the working flank [N].
    steady_force : float
        [N] (:attr:`EntryModel.steady_force`).
    strikes : numpy.ndarray
        Contact onsets in the run [-] (the last one the lasting contact when ``settled``).
    settled : numpy.ndarray of bool
        Over the last :data:`SETTLE_WINDOW_S` of the run the contact stayed closed and the
        force within :data:`SETTLE_TOLERANCE` of the steady force.
    first_contact : numpy.ndarray
        Time of the first contact [s].
    transfer_peak_force : numpy.ndarray
        Largest normal mesh force from the start of the transfer onto the fixed rack on [N]
        (NaN without a piece).
    transfer_strikes : numpy.ndarray
        Contact onsets from the start of the transfer on [-].
    end_time : numpy.ndarray
        Each run's length [s].
    time, force : numpy.ndarray or None
        Recorded time [s] and normal mesh force [N] (..., n) when asked for.
    """

    peak_force: np.ndarray
    steady_force: float
    strikes: np.ndarray
    settled: np.ndarray
    first_contact: np.ndarray
    time: np.ndarray | None = None
    force: np.ndarray | None = None
    transfer_peak_force: np.ndarray | None = None
    transfer_strikes: np.ndarray | None = None
    end_time: np.ndarray | None = None

    @property
    def peak_ratio(self) -> np.ndarray:
        """peak_force / steady_force [-]."""
        return self.peak_force / self.steady_force


def entry_model(case: Case, mesh_stiffness: float, grade: float) -> EntryModel:
    """The entry parameters of a case on the grade tan(theta) [-] with the dynamics' mean mesh
    stiffness [N/m]."""
    geo = pinion_rack_geometry(case)
    e = case.rack_entry
    mass = build_vehicle(case).total_mass
    return EntryModel(
        vehicle_mass=mass, pinion_mass=case.vehicle.pinion_inertia / geo.pitch_radius**2,
        mesh_stiffness=float(mesh_stiffness), mesh_damping_ratio=case.vehicle.mesh_damping_ratio,
        pressure_angle=geo.pressure_angle, backlash=case.gear.backlash,
        piece_mass=e.piece_mass, piece_stiffness=e.piece_stiffness,
        piece_damping=e.piece_damping, piece_length=e.entry_teeth * geo.pitch,
        grade_load=grade_force(mass, grade) + running_resistance(case, mass, grade),
        synchronisation_slip=e.synchronisation_slip, handover_time=e.handover_time,
        drive_time_constant=e.drive_time_constant,
        transfer_length=(geo.contact_ratio - 1.0) * geo.pitch)


def arrival_phase(seed: int, n: int = 1) -> np.ndarray:
    """Arrival tooth phases u in [0, 1) drawn from ``seed`` (NumPy's default generator)."""
    return np.random.default_rng(int(seed)).uniform(0.0, 1.0, size=n)


def run_ends(model: EntryModel, speed, phase, duration, dt):
    """(v, u, t_end) broadcast [m/s, -, s]: each run's length (module docstring; ``duration``
    [s] overrides it), checked."""
    v, u = np.broadcast_arrays(np.asarray(speed, dtype=float), np.asarray(phase, dtype=float))
    if np.any(v <= 0.0) or np.any((u < 0.0) | (u >= 1.0)):
        raise ValueError(f"speed must be > 0 m/s and phase in [0, 1); got {speed!r}, {phase!r}")
    m = model
    if duration is None:
        gap = u * m.backlash
        contact = gap / (m.synchronisation_slip * v) if m.synchronisation_slip > 0 else 0.0
        t_end = np.maximum((m.piece_length + max(m.transfer_length, 0.0)) / v
                           if m.piece_length > 0.0 else 0.0,
                           contact + m.handover_time) + SETTLE_WINDOW_S
    else:
        t_end = np.full(v.shape, float(duration))
    if not (dt > 0.0 and float(np.min(t_end)) > dt):
        raise ValueError(f"dt = {dt!r} and duration = {duration!r}: need 0 < dt < duration")
    return v, u, np.broadcast_to(t_end, v.shape).astype(float)


ENTRY_FIELDS = ("vehicle_mass", "pinion_mass", "mesh_stiffness", "mesh_damping",
                "pressure_angle", "backlash", "piece_mass", "piece_stiffness", "piece_damping",
                "piece_length", "grade_load", "synchronisation_slip", "handover_time",
                "drive_gain", "transfer_length", "steady_force")
"""Order of the compiled loop's parameter vector (:func:`_parameters`; SI)."""


def _parameters(m: EntryModel) -> np.ndarray:
    """The parameter vector of :data:`ENTRY_FIELDS` (c_m and the drive gain evaluated)."""
    c_mesh = 2.0 * m.mesh_damping_ratio * math.sqrt(m.mesh_stiffness * m.effective_mass)
    return np.array([m.vehicle_mass, m.pinion_mass, m.mesh_stiffness, c_mesh,
                     m.pressure_angle, m.backlash, m.piece_mass, m.piece_stiffness,
                     m.piece_damping, m.piece_length, m.grade_load, m.synchronisation_slip,
                     m.handover_time, m.pinion_mass / m.drive_time_constant,
                     max(m.transfer_length, 0.0), m.steady_force])


@njit(cache=True)
def _entry_run(p, v, u, t_end, dt, record_every, force):
    """One entry run (module docstring) of speed v [m/s], phase u [-] and length t_end [s]
    at the step dt [s] with the parameters p (:data:`ENTRY_FIELDS`); every record_every-th
    step's normal mesh force into ``force`` (when record_every > 0). Returns (peak [N],
    strikes, settled, first contact [s], transfer peak [N], transfer strikes)."""
    m_v, m_p, k_m, c_m, alpha, j_t = p[0], p[1], p[2], p[3], p[4], p[5]
    m_e, k_e, c_e, length, load, slip = p[6], p[7], p[8], p[9], p[10], p[11]
    t_h, gain, l_tr, f_s = p[12], p[13], p[14], p[15]
    ca = math.cos(alpha)
    on_piece = length > 0.0
    gap = u * j_t
    f_lo, f_hi = (1.0 - SETTLE_TOLERANCE) * f_s, (1.0 + SETTLE_TOLERANCE) * f_s
    x = q = w = 0.0
    xd, qd, wd = v, v * (1.0 + slip), 0.0
    t_contact = math.inf
    in_contact, unsettled = False, False
    strikes, tr_strikes = 0, 0
    peak = 0.0
    tr_peak = 0.0 if on_piece else math.nan
    n = int(math.ceil(t_end / dt))
    for k in range(n):
        t = k * dt
        if t >= t_end:
            break
        share = 0.0
        if on_piece:  # the piece's share: 1 over it, 1 - lambda over the transfer, then 0
            if l_tr > 0.0:
                share = min(max((length + l_tr - x) / l_tr, 0.0), 1.0)
            else:
                share = 1.0 if x < length else 0.0
        delta = (q - x + share * w - gap) * ca
        rate = (qd - xd + share * wd) * ca
        f = max(k_m * delta + c_m * rate, 0.0) if delta > 0.0 else 0.0
        back = -delta - j_t * ca  # the reverse flank, j_t behind the working one
        f_rev = max(k_m * back - c_m * rate, 0.0) if back > 0.0 else 0.0
        touching = f > 0.0
        onset = touching and not in_contact
        strikes += onset
        in_contact = touching
        if on_piece and x >= length:
            tr_strikes += onset
            tr_peak = max(tr_peak, f)
        if t >= t_end - SETTLE_WINDOW_S and (not touching or f < f_lo or f > f_hi):
            unsettled = True
        if touching and math.isinf(t_contact):
            t_contact = t
        peak = max(peak, f)
        ft = (f - f_rev) * ca
        engaged = not math.isinf(t_contact)
        ramp = min(max((t - t_contact) / t_h, 0.0), 1.0) if engaged else 0.0
        f_adh = load * (1.0 - ramp)
        # the pinion drive: pitch speed (1 + s) v before contact, then the vehicle's speed v
        speed_fb = (v - xd) if engaged else (v * (1.0 + slip) - qd)
        f_drive = load * ramp + gain * speed_fb
        xdd = (ft + f_adh - load) / m_v
        qdd = (f_drive - ft) / m_p
        wdd = (-share * ft - k_e * w - c_e * wd) / m_e if on_piece else 0.0
        xd, qd, wd = xd + dt * xdd, qd + dt * qdd, wd + dt * wdd
        x, q, w = x + dt * xd, q + dt * qd, w + dt * wd
        if record_every > 0 and k % record_every == 0:
            force[k // record_every] = f
    return peak, strikes, not unsettled, t_contact, tr_peak, tr_strikes


def simulate_entry(model: EntryModel, speed, phase, duration: float | None = None,
                   dt: float = 2e-5, record_every: int = 0) -> EntryResult:
    """Run the entry (module docstring) for speeds v [m/s] and phases u [-] (broadcast).

    ``duration`` [s]: every run's length; default each run until the pinion is on the fixed
    rack and the mesh has had :data:`SETTLE_WINDOW_S` to settle (module docstring).
    ``record_every`` > 0 keeps every n-th step of the normal mesh force (NaN after a run's
    end). Each run is one call of the compiled loop (:func:`_entry_run`; its NumPy reference
    over a batch is rackdyn.rom.route._entry_reference).
    """
    v, u, t_end = run_ends(model, speed, phase, duration, dt)
    p = _parameters(model)
    n_max = int(math.ceil(float(np.max(t_end)) / dt))
    every = int(record_every)
    n_rec = len(range(0, n_max, every)) if every > 0 else 0
    shape = v.shape
    out = {k: np.empty(shape) for k in ("peak", "settled", "contact", "tr_peak")}
    strikes, tr_strikes = np.empty(shape, dtype=int), np.empty(shape, dtype=int)
    force = np.full(shape + (max(n_rec, 1),), np.nan)
    for idx in np.ndindex(shape):
        row = force[idx]
        pk, st, ok, tc, tp, ts = _entry_run(p, float(v[idx]), float(u[idx]), float(t_end[idx]),
                                            float(dt), every, row)
        out["peak"][idx], out["settled"][idx], out["contact"][idx] = pk, ok, tc
        out["tr_peak"][idx], strikes[idx], tr_strikes[idx] = tp, st, ts
    time = dt * np.arange(0, n_max, every) if every > 0 else None
    return EntryResult(out["peak"], model.steady_force, strikes, out["settled"].astype(bool),
                       out["contact"], time, force if every > 0 else None, out["tr_peak"],
                       tr_strikes, t_end)


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
