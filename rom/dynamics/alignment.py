"""A grade that varies along the track in the dynamics: vertical curves run, not stepped.

The run is assembled at one base grade theta_0 (rackdyn.rom.dynamics.system.build_system:
gravity, the drives' statics, the controller); a :class:`TrackAlignment` gives the grade angle
theta(X) along the run's track coordinate X = s + x (s the reference motion's position,
rackdyn.rom.vehicle.motion, x a point's vehicle coordinate from the car-body centre; the
model's +x points uphill). At every step the loop takes the constant force F_0(s) and the
channel offsets of the track under the vehicle at that step (:class:`AlignmentTerms`), so a
vertical curve of radius R_v (d theta / dX = 1/R_v, + sag, - crest) is passed in the run
itself. With theta(X) = theta_0 everywhere every term vanishes and the run is the base run;
without an alignment the loops take F_0 of the system: bit for bit the old run.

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
  tests/test_alignment.py). Every suspension deflection D q becomes D (q - q^c), i.e. the force
  K_s q^c + C_s dq^c/dt with dq^c/dt = v dq^c/ds. On a constant vertical curve the bogie
  frame rides on the chord through its wheelsets: a frame pinion at the bogie centre sits
  a^2 / (2 R_v) shallower over a sag, deeper over a crest (axles at +-a; a^2 / (2 R_v) is the
  versine, rackdyn.rom.route.alignment.Alignment.depth_change), an axle-mounted pinion sits
  on its axle: no change of depth.
* A **frame pinion off its carrier's centre** (arm d): the rack sits Z_carrier(d) above the
  carrier's tangent, added as a rack height at the pinion (the rack's z_v column of the
  excitation, rackdyn.rom.dynamics.system: the lift and the transmission error) with its rate
  v dZ/ds.
* The **drives' feed-forward** follows the grade: T_g(theta) - T_g(theta_0) of each actuator
  (rackdyn.rom.vehicle.actuators, its derivative in sin theta taken from the law itself at
  theta_0 +- 1e-3 rad) times the mass-weighted mean of sin theta_i - sin theta_0, so that the
  speed controller does not carry the grade's change.

Left out (second order or small, docs/theory/route.md): the longitudinal chord terms of the
arc against the chord (of order a^3 / R_v^2), the track masses' own weight on the changing
grade (the rails and sleepers stay at the base grade's cos theta_0: the difference is below
0.2 % of their weight over 200 to 250 permille), the wheelsets' gyroscopic moments. The
horizontal curve stays the constant TrackCurve of the run: transitions are not run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.route.alignment import PiecewiseLinear

__all__ = ["MAX_GRADE_ANGLE_RAD", "AlignmentTerms", "TrackAlignment", "chord_heights"]

MAX_GRADE_ANGLE_RAD = math.atan(0.5)
"""Largest |theta| accepted [rad] (500 permille, the range of build_system's grade)."""

FEED_FORWARD_STEP_RAD = 1e-3
"""Step of theta [rad] of the feed-forward's numerical derivative in sin theta."""


@dataclass(frozen=True, eq=False)
class TrackAlignment:
    """The grade angle along the run's track coordinate X = s + x [m] (module docstring).

    Attributes
    ----------
    grade_angle : rackdyn.rom.route.alignment.PiecewiseLinear
        theta(X) [rad] along the model's +x (uphill +); linear over a vertical curve
        (d theta/dX = 1/R_v, + sag), constant beyond the knots.
    """

    grade_angle: PiecewiseLinear

    def __post_init__(self):
        if not isinstance(self.grade_angle, PiecewiseLinear):
            raise ValueError(f"grade_angle={self.grade_angle!r} is not allowed; allowed: a "
                             "rackdyn.rom.route.alignment.PiecewiseLinear of theta(X) [rad]")
        v = self.grade_angle.values
        if not (np.all(np.isfinite(v)) and np.all(np.abs(v) <= MAX_GRADE_ANGLE_RAD)
                and np.all(np.isfinite(self.grade_angle.knots))):
            raise ValueError(f"grade_angle values {v!r} rad are not allowed; allowed: finite, "
                             f"|theta| <= {MAX_GRADE_ANGLE_RAD:.4g} rad (500 permille)")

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
        """theta(X) [rad]."""
        return self.grade_angle(x)

    def vertical_curvature(self, x) -> np.ndarray:
        """kappa_v = d theta / dX [1/m] (+ sag)."""
        return self.grade_angle.slope(x)


def chord_heights(al: TrackAlignment, s, x) -> tuple[np.ndarray, np.ndarray]:
    """(Z, dZ/ds) [m, -] of points at vehicle coordinates x [m] (...,) for reference positions
    s [m] (m, 1): the track's rise at X = s + x above the tangent at s, Z = int_s^{s+x}
    (theta(u) - theta(s)) du (exact on the piecewise-linear theta), and its change with s,
    theta(s + x) - theta(s) - x kappa_v(s)."""
    s = np.asarray(s, float)
    x = np.asarray(x, float)
    g = al.grade_angle
    th_c = g(s)
    z = g.integral(s + x) - g.integral(s) - x * th_c
    dz = g(s + x) - th_c - x * g.slope(s)
    return z, dz


class AlignmentTerms:
    """F_0(s) and the channel offsets of a :class:`TrackAlignment` for one assembled system
    (the plain NumPy form; module docstring for the terms).

    Parameters
    ----------
    system : rackdyn.rom.dynamics.system.CoupledSystem
        Assembled at the base grade theta_0 = arctan(system.grade) (climbing) or its mirror
        (the model's grade along +x is always |i|: theta(X) is given in the same frame).
    alignment : TrackAlignment
    """

    def __init__(self, system, alignment: TrackAlignment):
        from rackdyn.rom.vehicle.actuators import actuators

        if not isinstance(alignment, TrackAlignment):
            raise ValueError(f"alignment={alignment!r} is not allowed; allowed: a "
                             "rackdyn.rom.dynamics.alignment.TrackAlignment")
        veh = system.vehicle
        self.alignment = alignment
        self.theta0 = math.atan(system.grade)
        self.n = system.layout.n
        self.nq = system.layout.nq
        self.n_veh = veh.n_dof
        self.mass = np.asarray(veh.body_mass, float)
        self.body_x = np.asarray(veh.body_x, float)
        self.height = np.asarray(veh.body_z, float)
        nb = self.mass.size
        self.dof = {name: np.array([veh.dof(i, name) for i in range(nb)])
                    for name in ("x", "z", "pitch")}
        self.stiffness = np.asarray(veh.stiffness, float)
        self.damping = np.asarray(veh.damping, float)
        # frame pinions off their carrier's centre: the rack's height there (columns of E)
        lay = system.layout
        n_p = len(veh.pinions)
        self.arm = np.array([p.x - veh.body_x[p.carrier] for p in veh.pinions], float)
        self.carrier_x = np.array([veh.body_x[p.carrier] for p in veh.pinions], float)
        e = system.excitation_matrix
        from rackdyn.rom.dynamics.layout import N_WHEELS

        self.rack_z = np.array(e[2 * N_WHEELS: 2 * N_WHEELS + n_p])  # (P, nq)
        self.rack_rate = np.array(e[2 * N_WHEELS + n_p: 2 * N_WHEELS + 2 * n_p])
        # the feed-forward's d T_g / d sin(theta) per actuator (the actuators' own law)
        self.ff = np.arange(lay.FF.start, lay.FF.stop)
        self.dff = np.zeros(self.ff.size)
        if self.ff.size:
            case, h = system.case, FEED_FORWARD_STEP_RAD
            t_lo = max(self.theta0 - h, 0.0)
            t_hi = t_lo + 2.0 * h if t_lo == 0.0 else self.theta0 + h
            lo = actuators(case, veh, math.tan(t_lo))
            hi = actuators(case, veh, math.tan(t_hi))
            self.dff = np.array([(b.feed_forward[0] - a.feed_forward[0])
                                 / (math.sin(t_hi) - math.sin(t_lo)) for a, b in zip(lo, hi,
                                                                                    strict=True)])
        self.tr = lay.TR.start

    def body_terms(self, s, v):
        """Per step (m,) and body: (theta_i, kappa_v,i, q^c parts x, z, pitch and their rates
        d/dt) [rad, 1/m, m, m, rad, m/s, m/s, rad/s] of the reference positions s [m] and speeds
        v [m/s] (module docstring)."""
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

    def forces(self, s, v) -> np.ndarray:
        """dF_0 (m, n_veh) [N, N m] on the vehicle's DOFs at reference positions s [m] (m,) and
        speeds v [m/s] (m,): the gravity, centripetal and chord terms (module docstring)."""
        th, kv, qc, dqc = self.body_terms(s, v)
        m = th.shape[0]
        out = np.zeros((m, self.n_veh))
        mg = self.mass * GRAVITY
        out[:, self.dof["x"]] = -mg * (np.sin(th) - math.sin(self.theta0))
        vv = np.asarray(v, float)[:, None]
        out[:, self.dof["z"]] = (-mg * (np.cos(th) - math.cos(self.theta0))
                                 - self.mass * vv * vv * kv)
        q = np.zeros((m, self.n_veh))
        dq = np.zeros((m, self.n_veh))
        for k, name in enumerate(("x", "z", "pitch")):
            q[:, self.dof[name]] = qc[k]
            dq[:, self.dof[name]] = dqc[k]
        out += q @ self.stiffness.T + dq @ self.damping.T
        return out

    def offsets(self, s, v, g_ff=None) -> np.ndarray:
        """Channel offsets (m, nq) at reference positions s [m] and speeds v [m/s] (m,): the
        rack's height at frame pinions off their carrier's centre, and the feed-forward's
        change times the feed-forward switch g_ff (m,) (default 1)."""
        s = np.asarray(s, float)
        v = np.asarray(v, float)
        out = np.zeros((s.size, self.nq))
        if self.arm.size and np.any(self.arm != 0.0):
            al = self.alignment
            sc = s[:, None] + self.carrier_x[None, :]
            z, dz = chord_heights(al, sc, self.arm[None, :])
            out += z @ self.rack_z + (v[:, None] * dz) @ self.rack_rate
        if self.ff.size:
            th = self.alignment.theta(s[:, None] + self.body_x[None, :])
            mean_sin = (np.sin(th) * self.mass).sum(axis=1) / self.mass.sum()
            g = np.ones(s.size) if g_ff is None else np.asarray(g_ff, float)
            out[:, self.ff] += (g * (mean_sin - math.sin(self.theta0)))[:, None] * self.dff
        return out
