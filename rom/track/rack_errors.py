"""The rack's geometric errors as an excitation of the mesh: the bar joints' pitch errors, the
bars' thermal expansion and the rack's height relative to the rails.

Everything here is a displacement of the rack's teeth from the ideal rack (the one the
stiffness curves are computed on), as the mesh sees it at the pinion's rack position x
(docs/theory/rack_systems.md, "The rack's geometric errors"). It enters the mesh compression
as the flexible rack's displacement does (rackdyn.rom.contact.mesh_force: a rack moved by
(u_x, u_z) compresses the mesh by cos(alpha) u_x + sin(alpha) u_z)::

    delta_l += cos(alpha) e_l(x) + sin(alpha) z_e(x)

Bars (``[rack] bar_length_mm``, L_b, a whole number of pitches). Lamella l's bars are laid end
to end, its joints at ``x = o_l + l L_b / J + k L_b`` (o_l its teeth's offset,
rackdyn.meshes.rack_systems.lamella_offsets; the joints of an Abt rack are staggered by
1/J of a bar). Within bar k of lamella l the teeth are displaced along the rack by

    u(x) = u_lk + alpha_T dT (x - c_lk)

* u_lk: the bar's position error, uniform in [-tau/2, tau/2] (tau: ``joint_pitch_tolerance_mm``),
  drawn from ``error_seed`` for lamella l and bar k (the same bar gets the same error whatever
  the run), so the pitch across a joint (a gap or an overlap) deviates by at most tau;
* alpha_T dT (x - c_lk): the bar's thermal expansion about its middle c_lk
  (``temperature_difference_K`` from the temperature at which the joints were set,
  ``thermal_expansion_um_per_m_K``): each joint closes by alpha_T dT L_b, the error a sawtooth
  of period L_b whatever the seed -- the excitation at v / L_b and its harmonics
  (amplitude alpha_T dT L_b / (pi n) of order n).

The mesh does not see u at one point: its load passes from tooth to tooth over about one pitch
of travel. The error it sees is the mean over one pitch about the pinion centre,

    e_l(x) = (1/p) integral_{x - p/2}^{x + p/2} u(xi) d xi,

so a joint's step becomes a ramp over one pitch (computed exactly from the bars' linear
pieces) and the thermal ramps within a bar pass unchanged.

Height: the rack's height relative to the rails at each joint of lamella 1, uniform in
[-tau_z, tau_z] (``height_tolerance_mm``), straight between (bars are straight and set on
their chairs at the ends); one field for all lamellae (one chair holds them). Positive: the
rack higher.

Lateral offset: the rack's offset relative to the rails (+y: left), drawn and laid like the
height (``lateral_tolerance_mm``). It does not compress the mesh: it moves the rack's edge
across the pinion face. The mesh loses the contact width the edge moves inside the face,
beyond the face's overhang o past the rack on each side (``pinion_face_overhang_mm``), and
its stiffness and damping scale with the width (rackdyn.rom.contact.lamella_mesh.
contact_width_factor): the offset goes to the channels KW (the rack's offset minus the
pinion's lateral displacement at its contact), read by the loop.

With every tolerance and dT zero, :func:`rack_errors` returns None and nothing is added: the
ideal rack, exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import GEOMETRY_TOLERANCE, pinion_rack_geometry
from rackdyn.meshes.rack_systems import lamella_offsets

__all__ = ["RackErrors", "add_rack_error_offsets", "rack_errors"]

BAR_INDEX_OFFSET = 100_000
"""Bars k >= -BAR_INDEX_OFFSET have errors (240 km behind the origin at 2.4 m)."""


@dataclass(frozen=True, eq=False)
class RackErrors:
    """The rack's geometric errors of one case (SI; see the module docstring).

    Attributes
    ----------
    bar_length : m -- L_b
    pitch : m -- p
    joint_origins : (J,) m -- x of a joint of each lamella (o_l + l L_b / J)
    tolerance : m -- tau, the joint pitch tolerance
    thermal_strain : - -- alpha_T dT
    height_tolerance : m -- tau_z
    seed : int
    lateral_tolerance : m -- tau_y
    """

    bar_length: float
    pitch: float
    joint_origins: tuple[float, ...]
    tolerance: float
    thermal_strain: float
    height_tolerance: float
    seed: int
    lateral_tolerance: float = 0.0

    @property
    def lamellae(self) -> int:
        return len(self.joint_origins)

    def _uniform(self, stream: int, lamella: int, k: np.ndarray) -> np.ndarray:
        """U[0, 1) of bar (or joint) k, reproducible per (seed, stream, lamella, k)."""
        k = np.asarray(k, np.int64)
        lo = int(k.min()) if k.size else 0
        if lo < -BAR_INDEX_OFFSET:
            raise ValueError(f"rack position {lo * self.bar_length:g} m is too far behind the "
                             "origin for the rack errors; allowed: within 240 km")
        n = int(k.max()) + BAR_INDEX_OFFSET + 1 if k.size else 0
        draws = np.random.default_rng([self.seed, stream, lamella]).random(max(n, 1))
        return draws[k + BAR_INDEX_OFFSET]

    def _bars(self, lamella: int, x: np.ndarray):
        """Bar index k, its start a_k and middle c_k (m) of each position (lamella's joints)."""
        L = self.bar_length
        x0 = self.joint_origins[lamella]
        k = np.floor((x - x0) / L).astype(np.int64)
        a = x0 + k * L
        return k, a, a + 0.5 * L

    def tooth_displacement(self, lamella: int, x) -> np.ndarray:
        """u(x) (m): the teeth's displacement along the rack at x (before the pitch mean)."""
        xs = np.asarray(x, float)
        k, _, c = self._bars(lamella, xs)
        u = self.tolerance * (self._uniform(0, lamella, k) - 0.5) if self.tolerance else 0.0
        return u + self.thermal_strain * (xs - c)

    def _integral(self, lamella: int, x: np.ndarray) -> np.ndarray:
        """I(x) = integral of u from the first bar's start (-BAR_INDEX_OFFSET) to x, up to a
        constant (m^2): whole bars add u_k L_b (the thermal part integrates to 0 over a bar),
        the bar at x its part u_k (x - a_k) + s ((x - c_k)^2 - (L_b / 2)^2) / 2."""
        L = self.bar_length
        k, a, c = self._bars(lamella, x)
        if self.tolerance:
            kk = np.arange(int(k.min()), int(k.max()) + 1)
            u_all = self.tolerance * (self._uniform(0, lamella, kk) - 0.5)
            cum = np.concatenate([[0.0], np.cumsum(u_all * L)])  # before bar kk[i]
            u = u_all[k - kk[0]]
            before = cum[k - kk[0]]
        else:
            u, before = 0.0, 0.0
        s = self.thermal_strain
        return before + u * (x - a) + 0.5 * s * ((x - c) ** 2 - (0.5 * L) ** 2)

    def pitch_error(self, lamella: int, x) -> tuple[np.ndarray, np.ndarray]:
        """(e_l(x) m, de_l/dx -): the displacement the mesh of ``lamella`` sees, the mean of u
        over one pitch about x (module docstring), and its slope."""
        xs = np.asarray(x, float)
        h = 0.5 * self.pitch
        both = np.concatenate([(xs - h).ravel(), (xs + h).ravel()])
        ii = self._integral(lamella, both)
        n = xs.size
        e = (ii[n:] - ii[:n]) / self.pitch
        du = (self.tooth_displacement(lamella, both[n:])
              - self.tooth_displacement(lamella, both[:n])) / self.pitch
        return e.reshape(xs.shape), np.broadcast_to(du, (n,)).reshape(xs.shape)

    def height(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(z_e(x) m, dz_e/dx -): the rack's height error, straight between lamella 1's
        joints."""
        return self._joint_field(x, self.height_tolerance, 1)

    def lateral(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(y_e(x) m, dy_e/dx -): the rack's lateral offset (+y left), straight between lamella
        1's joints."""
        return self._joint_field(x, self.lateral_tolerance, 2)

    def _joint_field(self, x, tolerance: float, stream: int):
        """A field uniform in +-tolerance at lamella 1's joints, straight between."""
        xs = np.asarray(x, float)
        if not tolerance:
            return np.zeros(xs.shape), np.zeros(xs.shape)
        k, a, _ = self._bars(0, xs)
        kk = np.arange(int(k.min()), int(k.max()) + 2)
        z = tolerance * (2.0 * self._uniform(stream, 0, kk) - 1.0)
        z0, z1 = z[k - kk[0]], z[k + 1 - kk[0]]
        slope = (z1 - z0) / self.bar_length
        return z0 + slope * (xs - a), slope


def rack_errors(case: Case) -> RackErrors | None:
    """The case's rack errors (``[rack]`` keys, module docstring); None for the ideal rack
    (every tolerance and the temperature difference zero).

    Raises ValueError on the flexible track when the bar length is not the rack segment's
    (the flexible track's joints are the segments' ends: the two must be the same bars).
    """
    rk = case.rack
    strain = rk.thermal_expansion * rk.temperature_difference
    if not (rk.joint_pitch_tolerance or strain or rk.height_tolerance
            or rk.lateral_tolerance):
        return None
    geo = pinion_rack_geometry(case)
    p = geo.pitch
    teeth = round(rk.bar_length / p)
    L = teeth * p  # a whole number of pitches (checked by the case within the tolerance)
    if case.track.model == "flexible" and abs(L - geo.rack_length) > GEOMETRY_TOLERANCE:
        raise ValueError(
            f"[rack] bar_length_mm = {rk.bar_length * 1e3:g} is not allowed with [track] model "
            f"= 'flexible' and a rack segment of {geo.rack_length * 1e3:g} mm ([rack] teeth = "
            f"{rk.teeth}): the flexible track's joints are the segments' ends; allowed: "
            f"bar_length_mm = {geo.rack_length * 1e3:g} (within "
            f"{GEOMETRY_TOLERANCE * 1e3:g} mm, the geometry tolerance), or the lumped track")
    n = rk.lamellae
    origins = tuple(o + j * L / n for j, o in enumerate(lamella_offsets(case)))
    return RackErrors(L, p, origins, rk.joint_pitch_tolerance, strain, rk.height_tolerance,
                      int(rk.error_seed), rk.lateral_tolerance)


def add_rack_error_offsets(out: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                           pinion_x: np.ndarray, errors: RackErrors, alpha: float,
                           channels: dict, ramp: tuple[np.ndarray, np.ndarray],
                           alignment=None) -> None:
    """Add the rack errors to channel offsets ``out`` (steps, batch, nq) in place.

    Parameters
    ----------
    positions, velocities : (steps, batch) m, m/s -- the reference motion's s(t) and v(t) of
        each row (rackdyn.rom.vehicle.motion.reference_at; s = v t at a steady speed): the
        pinion's rack position is x = s(t) + pinion_x, as the irregularity's
    pinion_x : (P,) m from the vehicle centre
    alpha : rad -- the pressure angle
    channels : {"MD", "MR", "EJ", "EJR", "KW", "n_kw", "lamellae"} and optionally "LZ",
        "LZR": the starts of the channels (rackdyn.rom.dynamics.system.Layout); with one
        mesh per lamella (lamellae > 1) each lamella's pitch error goes to EJ/EJR
        (pinion-major), else the lamellae's mean to the pinion's MD/MR; the height also to
        the pinion's lift dz = z_c - z_rack and its rate (LZ, LZR: minus the rack's rise, as
        the rack's vertical irregularity enters them, rackdyn.rom.contact.mesh_force); the
        lateral offset to KW (n_kw > 0: the layout has them)
    ramp : (factor (steps,), its rate (steps,) 1/s) -- the fade-in of the irregularity
        (rackdyn.rom.track.excitation.ramp)
    alignment : x -> the track's lateral irregularity at the rack [m]
        (rackdyn.rom.track.excitation.TrackExcitation.rack_alignment), added to KW with the
        fade-in: the rack follows the track's alignment as it follows its vertical profile
        (None: a smooth track)
    """
    ca, sa = math.cos(alpha), math.sin(alpha)
    fac, rate = ramp
    n_p, n_l = pinion_x.size, errors.lamellae
    per_lamella = channels["lamellae"] > 1
    x = np.asarray(positions, float)[:, :, None] + pinion_x[None, None, :]  # (s, b, P)
    v = np.asarray(velocities, float)[:, :, None]
    f, r = fac[:, None, None], rate[:, None, None]
    z, dz = errors.height(x)
    md, mr = channels["MD"], channels["MR"]
    if channels.get("n_kw", 0):
        kw = channels["KW"]
        y = errors.lateral(x)[0] if alignment is None else errors.lateral(x)[0] + alignment(x)
        out[:, :, kw:kw + n_p] += f * y
    out[:, :, md:md + n_p] += f * sa * z
    out[:, :, mr:mr + n_p] += sa * (f * dz * v + r * z)
    if "LZ" in channels:  # dz = z_c - z_rack: the rack's rise lowers it
        lz, lzr = channels["LZ"], channels["LZR"]
        out[:, :, lz:lz + n_p] -= f * z
        out[:, :, lzr:lzr + n_p] -= f * dz * v + r * z
    for m in range(n_l):
        e, de = errors.pitch_error(m, x)
        val, rt = f * ca * e, ca * (f * de * v + r * e)
        if per_lamella:
            ej, ejr = channels["EJ"] + m, channels["EJR"] + m
            out[:, :, ej:ej + n_l * n_p:n_l] += val
            out[:, :, ejr:ejr + n_l * n_p:n_l] += rt
        else:  # one mesh for the pinion: the lamellae's mean (equal shares)
            out[:, :, md:md + n_p] += val / n_l
            out[:, :, mr:mr + n_p] += rt / n_l
