"""The track's alignment along distance in the dynamics: vertical curves and transitions run.

The run is assembled at one base grade theta_0 and one base curve (kappa_0, phi_0)
(rackdyn.rom.dynamics.system.build_system: gravity, the drives' statics, the controller, the
constant TrackCurve of rackdyn.rom.dynamics.curve); a :class:`TrackAlignment` gives the grade
angle theta(X), the curvature kappa(X) and the cant angle phi(X) along the run's track
coordinate X = s + x (s the reference motion's position, rackdyn.rom.vehicle.motion, x a
point's vehicle coordinate from the car-body centre; the model's +x points uphill). At every
step the loop takes the constant force F_0(s) and the channel offsets of the track under the
vehicle at that step (:class:`AlignmentTerms`), so a vertical curve of radius R_v
(d theta / dX = 1/R_v, + sag, - crest) and a transition (kappa and phi linear in X) are
passed in the run itself. With the base values everywhere every term vanishes and the run is
the base run; without an alignment the loops take F_0 of the system: bit for bit the old run.
The constant curve is the special case kappa(X) = kappa_0, phi(X) = phi_0: its terms here are
those of rackdyn.rom.dynamics.curve evaluated body by body (the same laws, linear in kappa and
phi, so a base curve plus the differences is the alignment's total).

Terms (small angles in the differences theta(X) - theta_0; each body in its **own**
track-following frame, as the horizontal curve of rackdyn.rom.dynamics.curve)
--------------------------------------------------------------------------------------
* **Gravity** on body i of mass m_i at X_i = s + x_i, the body's frame tilted with the track
  under it (rackdyn.rom.vehicle.bodies.VehicleModel.gravity_force at theta_i)::

      dF_x,i = -m_i g (sin theta_i - sin theta_0),   dF_z,i = -m_i g (cos theta_i - cos theta_0)

* **Centripetal force** of the vertical curve: the track curves each body's path at
  kappa_v,i = theta'(X_i); in the body's frame the inertial force on z is
  dF_z,i = -m_i v^2 kappa_v,i (a sag loads the wheels, a crest unloads them; Iwnicki (ed.),
  *Handbook of Railway Vehicle Dynamics*, 2006, ch. "Track geometry": the vertical
  acceleration v^2/R_v of a vertical curve).
* **Chord coordinates** (the vertical form of rackdyn.rom.dynamics.curve.chord_coordinates):
  a rigid, undeflected vehicle whose axis is the track's tangent at the car-body centre
  (X_c = s) has, in body i's own frame,

      z_i^c = -Z_i,   pitch_i^c = theta_i - theta_c,   x_i^c = (theta_i - theta_c) h_i,
      Z_i = int_{X_c}^{X_i} (theta(u) - theta_c) du

  (Z the track's rise above the car body's axis; h_i the body's centre-of-gravity height
  above the rail; pitch + nose down, so a uniform tilt is the rigid rotation z = beta x,
  pitch = -beta, x = -beta h of the vehicle model, on which the suspension does no work:
  tests/test_alignment_dynamics.py). Every suspension deflection D q becomes D (q - q^c),
  i.e. the force K_s q^c + C_s dq^c/dt with dq^c/dt = v dq^c/ds. On a constant vertical
  curve the bogie frame rides on the chord through its wheelsets: a frame pinion at the bogie centre
  sits a^2 / (2 R_v) shallower over a sag, deeper over a crest (axles at +-a; a^2 / (2 R_v) is the
  versine, rackdyn.rom.route.alignment.Alignment.depth_change), an axle-mounted pinion sits on its
  axle: no change of depth.
* A **frame pinion off its carrier's centre** (arm d): the rack sits Z_carrier(d) above the
  carrier's tangent, added as a rack height at the pinion (the rack's z_v column of the
  excitation, rackdyn.rom.dynamics.system: the lift and the transmission error) with its rate
  v dZ/ds.
* The **drives' feed-forward** follows the grade: T_g(theta) - T_g(theta_0) of each actuator
  (rackdyn.rom.vehicle.actuators, its derivative in sin theta taken from the law itself at
  theta_0 +- 1e-3 rad) times the mass-weighted mean of sin theta_i - sin theta_0, so that the
  speed controller does not carry the grade's change.

Horizontal terms (rackdyn.rom.dynamics.curve's, each body at its own kappa_i = kappa(X_i) and
phi_i = phi(X_i); minus the base curve's, which the system holds)
---------------------------------------------------------------------------------------
* **Unbalanced lateral force** dF_y,i = m_i (g (phi_i - phi_0) - v^2 (kappa_i - kappa_0)).
* **Lateral chord coordinates**: the track's offset from the car body's axis (its tangent at
  X_c = s) Y_i = int_{X_c}^{X_i} (H(u) - H(X_c)) du with the heading H = int kappa, the body's
  yaw to its own tangent psi_i^c = -(H_i - H_c), y_i^c = -Y_i (on a constant curve
  -kappa x^2 / 2 and -kappa x, rackdyn.rom.dynamics.curve.chord_coordinates).
* **Twist of the cant**: a body aligned with the car body's track plane is rolled by
  phi_i - phi_c in its own (roll + about +x: the left side up; cant phi + the left rail low),
  and its centre of gravity at h_i moves by -(phi_i - phi_c) h_i laterally (the rigid roll of
  the vehicle model about the track centre line at rail level: tested); on a transition the
  bogie frame on its two differently canted wheelsets deflects its primary springs (the wheel
  load changes of a twisted track).
* The **creepages' curvature terms** of each wheel at its wheelset's kappa
  (rackdyn.rom.dynamics.curve.curve_channel_offsets per wheel) and a frame pinion's lateral
  offset to the rack at arm d, the lateral chord height Y_carrier(d) (kappa d^2 / 2 on a
  constant curve).

Left out (second order or small, docs/theory/route.md): the longitudinal chord terms of the
arc against the chord (of order a^3 / R_v^2), the track masses' own weight on the changing
grade (the rails and sleepers stay at the base grade's cos theta_0: the difference is below
0.2 % of their weight over 200 to 250 permille) and on the changing cant, the cant's rotation
axis taken at the track centre line (raising the outer rail also lifts the centre line by
u / 2: left out), the wheelsets' gyroscopic moments and the Coriolis terms of the frame's
turning rate v dkappa/dX (zero on a constant curve, as in rackdyn.rom.dynamics.curve).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.route.alignment import PiecewiseLinear

__all__ = ["MAX_GRADE_ANGLE_RAD", "AlignmentTerms", "TrackAlignment", "chord_heights",
           "chord_offsets"]

MAX_GRADE_ANGLE_RAD = math.atan(0.5)
"""Largest |theta| accepted [rad] (500 permille, the range of build_system's grade)."""

SAMPLE_SPACING_M = 0.01
"""Largest distance [m] between the reference positions at which :meth:`AlignmentTerms.
step_forces` evaluates the force change, linear in the step between (the time step moves
the vehicle 0.1-1 mm: evaluating every step cost a fifth of the flexible track's loop; the
alignment's laws change over metres, and a curvature jump is spread over at most 1 cm)."""

FEED_FORWARD_STEP_RAD = 1e-3
"""Step of theta [rad] of the feed-forward's numerical derivative in sin theta."""


def _check_law(name: str, law, bound: float, unit: str) -> None:
    if law is None:
        return
    if not isinstance(law, PiecewiseLinear):
        raise ValueError(f"{name}={law!r} is not allowed; allowed: a "
                         f"rackdyn.rom.route.alignment.PiecewiseLinear of {name}(X) [{unit}]")
    v = law.values
    if not (np.all(np.isfinite(v)) and np.all(np.abs(v) <= bound)
            and np.all(np.isfinite(law.knots))):
        raise ValueError(f"{name} values {v!r} {unit} are not allowed; allowed: finite, "
                         f"|{name}| <= {bound:.4g} {unit}")


@dataclass(frozen=True, eq=False)
class TrackAlignment:
    """The track along the run's track coordinate X = s + x [m] (module docstring); each law
    linear between knots and constant beyond them, None: the base value all along.

    Attributes
    ----------
    grade_angle : rackdyn.rom.route.alignment.PiecewiseLinear or None
        theta(X) [rad] along the model's +x (uphill +); linear over a vertical curve
        (d theta/dX = 1/R_v, + sag).
    curvature : PiecewiseLinear or None
        kappa(X) [1/m] (+ to the left in the model's frame, rackdyn.rom.dynamics.curve);
        linear along a transition (a clothoid).
    cant : PiecewiseLinear or None
        phi(X) [rad] (+ banking towards the left, small angle u / b_c); linear along a
        transition.
    """

    grade_angle: PiecewiseLinear | None = None
    curvature: PiecewiseLinear | None = None
    cant: PiecewiseLinear | None = None

    def __post_init__(self):
        from rackdyn.rom.dynamics.curve import MAX_CANT_RAD, MAX_CURVATURE

        if self.grade_angle is None and self.curvature is None and self.cant is None:
            raise ValueError("TrackAlignment() without a law is not allowed; allowed: at least "
                             "one of grade_angle, curvature, cant")
        _check_law("grade_angle", self.grade_angle, MAX_GRADE_ANGLE_RAD, "rad")
        _check_law("curvature", self.curvature, MAX_CURVATURE, "1/m")
        _check_law("cant", self.cant, MAX_CANT_RAD, "rad")

    @classmethod
    def transition(cls, start: float, length: float, curvature: float, cant: float = 0.0,
                   *, curvature_before: float = 0.0, cant_before: float = 0.0
                   ) -> TrackAlignment:
        """A transition (clothoid) from X = ``start`` [m] over ``length`` [m]: kappa [1/m]
        and phi [rad] linear from their values before to ``curvature`` and ``cant``."""
        ln = float(length)
        if not (math.isfinite(ln) and ln > 0.0):
            raise ValueError(f"length={length!r} m is not allowed; allowed: a length > 0 m")
        k = np.array([float(start), float(start) + ln])
        return cls(None, PiecewiseLinear(k, np.array([curvature_before, curvature], float)),
                   PiecewiseLinear(k, np.array([cant_before, cant], float)))

    @classmethod
    def vertical_curve(cls, grade_before: float, grade_after: float, radius: float,
                       centre: float) -> TrackAlignment:
        """A circular vertical curve of radius R_v [m] centred at X = ``centre`` [m] between
        the grades i_1 = ``grade_before`` and i_2 = ``grade_after`` (tan theta, -): theta
        linear over the length R_v |theta_2 - theta_1| (rackdyn.meshes.route's rule)."""
        r = float(radius)
        if not (math.isfinite(r) and r > 0.0):
            raise ValueError(f"radius={radius!r} m is not allowed; allowed: a radius > 0 m")
        t1, t2 = math.atan(float(grade_before)), math.atan(float(grade_after))
        half = 0.5 * r * abs(t2 - t1)
        if half == 0.0:
            return cls(PiecewiseLinear(np.array([float(centre)]), np.array([t1])))
        return cls(PiecewiseLinear(np.array([centre - half, centre + half]), np.array([t1, t2])))

    def theta(self, x) -> np.ndarray:
        """theta(X) [rad] (requires ``grade_angle``)."""
        return self.grade_angle(x)

    def vertical_curvature(self, x) -> np.ndarray:
        """kappa_v = d theta / dX [1/m] (+ sag)."""
        return self.grade_angle.slope(x)


def _rise(heading, heading_integral, heading_rate, s, x):
    """(R, dR/ds) of the track's offset at X = s + x from its tangent at s, R = int_s^{s+x}
    (h(u) - h(s)) du for a heading h (its integral and its rate given), and
    dR/ds = h(s + x) - h(s) - x h'(s)."""
    s = np.asarray(s, float)
    x = np.asarray(x, float)
    h_c = heading(s)
    rise = heading_integral(s + x) - heading_integral(s) - x * h_c
    return rise, heading(s + x) - h_c - x * heading_rate(s)


def chord_heights(al: TrackAlignment, s, x) -> tuple[np.ndarray, np.ndarray]:
    """(Z, dZ/ds) [m, -] of points at vehicle coordinates x [m] (...,) for reference positions
    s [m] (m, 1): the track's rise at X = s + x above the tangent at s, Z = int_s^{s+x}
    (theta(u) - theta(s)) du (exact on the piecewise-linear theta), and its change with s,
    theta(s + x) - theta(s) - x kappa_v(s)."""
    g = al.grade_angle
    return _rise(g, g.integral, g.slope, s, x)


def chord_offsets(al: TrackAlignment, s, x) -> tuple[np.ndarray, np.ndarray]:
    """(Y, dY/ds) [m, -]: the track's lateral offset at X = s + x (+ left) from its tangent at
    s, Y = int_s^{s+x} (H(u) - H(s)) du with the heading H = int kappa (exact on the
    piecewise-linear kappa: kappa x^2 / 2 on a constant curve), and its change with s."""
    k = al.curvature
    return _rise(k.integral, k.double_integral, k, s, x)


class AlignmentTerms:
    """F_0(s) and the channel offsets of a :class:`TrackAlignment` for one assembled system
    (the plain NumPy form; module docstring for the terms).

    Parameters
    ----------
    system : rackdyn.rom.dynamics.system.CoupledSystem
        Assembled at the base grade theta_0 = arctan(system.grade) (the model's grade along
        +x is always |i|: theta(X) is given in the same frame) and the base curve
        ``system.curve`` (kappa_0, phi_0).
    alignment : TrackAlignment
    """

    def __init__(self, system, alignment: TrackAlignment):
        from rackdyn.rom.dynamics.curve import TrackCurve, curve_channel_offsets
        from rackdyn.rom.dynamics.layout import N_WHEELS
        from rackdyn.rom.vehicle.actuators import actuators

        if not isinstance(alignment, TrackAlignment):
            raise ValueError(f"alignment={alignment!r} is not allowed; allowed: a "
                             "rackdyn.rom.dynamics.alignment.TrackAlignment")
        veh = system.vehicle
        lay = system.layout
        self.alignment = alignment
        self.theta0 = math.atan(system.grade)
        self.kappa0, self.phi0 = system.curve.curvature, system.curve.cant
        self.nq = lay.nq
        self.n_veh = veh.n_dof
        self.mass = np.asarray(veh.body_mass, float)
        self.body_x = np.asarray(veh.body_x, float)
        self.height = np.asarray(veh.body_z, float)
        nb = self.mass.size
        self.dof = {name: np.array([veh.dof(i, name) for i in range(nb)])
                    for name in ("x", "y", "z", "roll", "pitch", "yaw")}
        self.stiffness = np.asarray(veh.stiffness, float)
        self.damping = np.asarray(veh.damping, float)
        # frame pinions off their carrier's centre: the rack's height there (columns of E)
        n_p = len(veh.pinions)
        self.arm = np.array([p.x - veh.body_x[p.carrier] for p in veh.pinions], float)
        self.carrier_x = np.array([veh.body_x[p.carrier] for p in veh.pinions], float)
        e = system.excitation_matrix
        self.rack_z = np.array(e[2 * N_WHEELS: 2 * N_WHEELS + n_p])  # (P, nq)
        self.rack_rate = np.array(e[2 * N_WHEELS + n_p: 2 * N_WHEELS + 2 * n_p])
        # per wheel, the creepages' offsets of a unit curvature (linear in kappa), and the
        # rack's lateral channel per frame pinion
        unit = 1e-2  # 1/m, within TrackCurve's range; the law is linear
        c_unit = curve_channel_offsets(veh, system.contact, lay, TrackCurve(unit, 0.0),
                                       system.direction, system.variable_speed) / unit
        self.creep = np.zeros((N_WHEELS, self.nq))
        rows = [lay.CR.start] + ([lay.SG.start] if system.variable_speed else [])
        for w in range(N_WHEELS):
            for r0 in rows:
                for c in (r0 + 3 * w, r0 + 3 * w + 2):
                    self.creep[w, c] = c_unit[c]
        self.wheel_x = np.repeat(np.asarray(veh.wheelset_x, float), 2)  # (8,) the wheel order
        self.kw = np.arange(lay.KW.start, lay.KW.stop) if lay.n_kw else np.zeros(0, int)
        # the feed-forward's d T_g / d sin(theta) per actuator (the actuators' own law)
        self.ff = np.arange(lay.FF.start, lay.FF.stop)
        self.dff = np.zeros(self.ff.size)
        if self.ff.size and alignment.grade_angle is not None:
            case, h = system.case, FEED_FORWARD_STEP_RAD
            t_lo = max(self.theta0 - h, 0.0)
            t_hi = t_lo + 2.0 * h if t_lo == 0.0 else self.theta0 + h
            lo = actuators(case, veh, math.tan(t_lo))
            hi = actuators(case, veh, math.tan(t_hi))
            self.dff = np.array([(b.feed_forward[0] - a.feed_forward[0])
                                 / (math.sin(t_hi) - math.sin(t_lo))
                                 for a, b in zip(lo, hi, strict=True)])

    def body_terms(self, s, v):
        """Per step (m,) and body the vertical terms: (theta_i, kappa_v,i, q^c parts x, z,
        pitch and their rates d/dt) [rad, 1/m, m, m, rad, m/s, m/s, rad/s] at the reference
        positions s [m] and speeds v [m/s] (module docstring)."""
        al = self.alignment
        s = np.asarray(s, float)[:, None]
        v = np.asarray(v, float)[:, None]
        xb = self.body_x[None, :]
        th = al.theta(s + xb)
        kv = al.vertical_curvature(s + xb)
        th_c, kv_c = al.theta(s), al.vertical_curvature(s)
        z_rise, dz_rise = chord_heights(al, s, xb)
        pitch = th - th_c
        dpitch = kv - kv_c
        h = self.height[None, :]
        return th, kv, (pitch * h, -z_rise, pitch), (v * dpitch * h, -v * dz_rise, v * dpitch)

    def lateral_terms(self, s, v):
        """Per step and body the horizontal terms: (kappa_i, phi_i, the differences of q^c parts
        y, roll, yaw from the base curve's and their rates d/dt) [1/m, rad, m, rad, rad, m/s,
        rad/s, rad/s] (module docstring)."""
        al = self.alignment
        s = np.asarray(s, float)[:, None]
        v = np.asarray(v, float)[:, None]
        xb = self.body_x[None, :]
        h = self.height[None, :]
        zero = np.zeros((s.shape[0], xb.shape[1]))
        kap = al.curvature(s + xb) if al.curvature is not None else zero + self.kappa0
        y, dy, yaw, dyaw = zero, zero, zero, zero
        if al.curvature is not None:
            k = al.curvature
            rise, drise = chord_offsets(al, s, xb)
            y = -(rise - 0.5 * self.kappa0 * xb * xb)  # less the base curve's chord
            dy = -v * drise
            yaw = -(k.integral(s + xb) - k.integral(s)) + self.kappa0 * xb
            dyaw = -v * (k(s + xb) - k(s))
        phi = al.cant(s + xb) if al.cant is not None else zero + self.phi0
        roll, droll = zero, zero
        if al.cant is not None:
            c = al.cant
            roll = phi - c(s)
            droll = v * (c.slope(s + xb) - c.slope(s))
            y = y - roll * h
            dy = dy - droll * h
        return kap, phi, (y, roll, yaw), (dy, droll, dyaw)

    def forces(self, s, v) -> np.ndarray:
        """dF_0 (m, n_veh) [N, N m] on the vehicle's DOFs at reference positions s [m] (m,) and
        speeds v [m/s] (m,): the gravity, centripetal and chord terms (module docstring)."""
        al = self.alignment
        s = np.asarray(s, float)
        vv = np.asarray(v, float)[:, None]
        m = s.size
        out = np.zeros((m, self.n_veh))
        q = np.zeros((m, self.n_veh))
        dq = np.zeros((m, self.n_veh))
        if al.grade_angle is not None:
            th, kv, qc, dqc = self.body_terms(s, v)
            mg = self.mass * GRAVITY
            out[:, self.dof["x"]] = -mg * (np.sin(th) - math.sin(self.theta0))
            out[:, self.dof["z"]] = (-mg * (np.cos(th) - math.cos(self.theta0))
                                     - self.mass * vv * vv * kv)
            for k, name in enumerate(("x", "z", "pitch")):
                q[:, self.dof[name]] = qc[k]
                dq[:, self.dof[name]] = dqc[k]
        if al.curvature is not None or al.cant is not None:
            kap, phi, qc, dqc = self.lateral_terms(s, v)
            out[:, self.dof["y"]] = self.mass * (GRAVITY * (phi - self.phi0)
                                                 - vv * vv * (kap - self.kappa0))
            for k, name in enumerate(("y", "roll", "yaw")):
                q[:, self.dof[name]] += qc[k]
                dq[:, self.dof[name]] += dqc[k]
        out += q @ self.stiffness.T + dq @ self.damping.T
        return out

    def step_forces(self, s, v, spacing: float = SAMPLE_SPACING_M) -> np.ndarray:
        """:meth:`forces` (m, n_veh) of a chunk's consecutive steps (s, v (m,)), evaluated at
        steps at most ``spacing`` [m] of travel apart (the first and last always) and linear in
        the step index between them (:data:`SAMPLE_SPACING_M`)."""
        s = np.asarray(s, float)
        v = np.asarray(v, float)
        m = s.size
        if m < 3:
            return self.forces(s, v)
        travel = float(np.max(np.abs(np.diff(s))))
        every = max(1, int(spacing / travel)) if travel > 0.0 else m
        idx = np.unique(np.concatenate([np.arange(0, m, every), [m - 1]]))
        if idx.size == m:
            return self.forces(s, v)
        f = self.forces(s[idx], v[idx])
        j = np.minimum(np.searchsorted(idx, np.arange(m), side="right") - 1, idx.size - 2)
        w = ((np.arange(m) - idx[j]) / (idx[j + 1] - idx[j]))[:, None]
        return f[j] + w * (f[j + 1] - f[j])

    def offsets(self, s, v, g_ff=None) -> np.ndarray:
        """Channel offsets (m, nq) at reference positions s [m] and speeds v [m/s] (m,): the
        rack's height at frame pinions off their carrier's centre, the feed-forward's change
        times the feed-forward switch g_ff (m,) (default 1), the creepages' curvature terms of
        each wheel and a frame pinion's lateral offset to the rack."""
        al = self.alignment
        s = np.asarray(s, float)
        v = np.asarray(v, float)
        out = np.zeros((s.size, self.nq))
        off_centre = self.arm.size and np.any(self.arm != 0.0)
        if al.grade_angle is not None:
            if off_centre:
                sc = s[:, None] + self.carrier_x[None, :]
                z, dz = chord_heights(al, sc, self.arm[None, :])
                out += z @ self.rack_z + (v[:, None] * dz) @ self.rack_rate
            if self.ff.size:
                th = al.theta(s[:, None] + self.body_x[None, :])
                mean_sin = (np.sin(th) * self.mass).sum(axis=1) / self.mass.sum()
                g = np.ones(s.size) if g_ff is None else np.asarray(g_ff, float)
                out[:, self.ff] += (g * (mean_sin - math.sin(self.theta0)))[:, None] * self.dff
        if al.curvature is not None:
            kw = al.curvature(s[:, None] + self.wheel_x[None, :]) - self.kappa0  # (m, 8)
            out += kw @ self.creep
            if self.kw.size and off_centre:
                sc = s[:, None] + self.carrier_x[None, :]
                y, _ = chord_offsets(al, sc, self.arm[None, :])
                out[:, self.kw] += y - 0.5 * self.kappa0 * self.arm[None, :] ** 2
        return out
