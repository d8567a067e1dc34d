"""Potential-energy compliance of the Riggenbach ladder rack: the rungs and the cheeks.

The ladder (:class:`rackdyn.meshes.rack_systems.LadderGeometry`): rungs of the tooth's
trapezoidal section pass through the webs of two channels (the cheeks) and are riveted or
welded there; the cheeks stand on the supports. A pinion tooth loads a rung along its drive
flank, uniformly over the face width b, centred on the rung's clear span w. Unlike a milled
tooth, the rung is not a cantilever on a bar: it is a short beam between the cheeks, and the
cheeks carry it to the supports. Per pair, on the rack side (m/N, along the line of action):

    c_rack = c_section + c_beam + c_torsion,     and the ladder body (the cheeks) as the bar's.

All for a unit force F along -n = -(cos a, sin a) at the contact point on the drive flank at
height t_c above the rung's root (its bottom face, the rack root line), x_c = h(t_c) off its
centreline; the rung's trapezoid has width w(t) = w_b + (w_t - w_b) t / H (H its depth).

The rung as a beam between the cheeks (``c_beam``, ``c_torsion``)
-----------------------------------------------------------------
A prismatic beam of span w, both ends clamped in the webs (the connection taken rigid: the
rung is riveted or welded through a hole in the web; the webs' and the cheeks' own
flexibility at the joint is left out here, the FE model has it), loaded by q = F / b over the
middle b of the span. The work-conjugate displacement is the mean deflection over the loaded
length, ``2 U / F`` with U the strain energy (Castigliano). With the moment of the clamped
beam (by symmetry the redundant end moment follows from zero end slope), per unit F:

    bending  d_b = (15 w^4 - 30 w^2 b^2 + 24 w b^3 - 5 b^4) / (2880 w E I)
    shear    d_s = (3 w - 2 b) / (12 kappa G A)

(limits: b = w gives the uniformly loaded clamped beam, mean deflection w^3 / (720 E I) and
w / (12 kappa G A); b -> 0 the central point load, w^3 / (192 E I) and w / (4 kappa G A);
Timoshenko & Gere, *Mechanics of Materials*, the fixed-fixed beam tables). The load's
components bend the rung about its two principal axes (the section is symmetric about its
vertical axis): ``c_beam = cos^2 a [d_b(I_yy) + d_s] + sin^2 a [d_b(I_xx) + d_s]`` with
I_yy about the vertical axis (the longitudinal component, the larger), I_xx about the
horizontal centroidal axis, kappa Cowper's coefficient of a rectangle (Cowper 1966, as
:func:`rackdyn.fem.rack_beam.shear_coefficient`).

The line of action passes the section's shear centre (taken at the centroid (0, t_bar): the
section is symmetric about its vertical axis, and compact) at the arm
``e_T = (t_c - t_bar) cos a - x_c sin a``; the torque e_T F twists the rung, whose ends the
trapezoidal holes hold against turning ("damit sich die Stege nicht verdrehen können",
Museumsverein Appenzeller Bahnen): clamped-clamped torsion under a torque spread over b,
the same form as the shear term, ``c_torsion = e_T^2 (3 w - 2 b) / (12 G J)``. J by
Saint-Venant's approximation for compact solid sections, J = A^4 / (4 pi^2 I_p)
(I_p = I_xx + I_yy; exact for the ellipse; Timoshenko & Goodier, *Theory of Elasticity*,
3rd ed. 1970, ch. 10; about +6 % for a 2:1 rectangle against the exact series).

The rung's section (``c_section``: bending, shear and axial terms over its height)
-------------------------------------------------------------------------------
The beam terms hold the section rigid in its own plane. Within the section the load is
applied at the flank but taken up by the beam's shear stresses, whose change along the rung
acts on the section as in-plane body forces (equilibrium dsigma/dx + dsigma/dy +
dtau_z/dz = 0): the section is a short "tooth" along its height t, loaded by F at t_c and
held by those distributed forces, free at both its root and its tip. Its compliance is the
tooth's general beam form (Yang & Lin 1987; Chen & Shao 2011; the rack tooth of
:mod:`rackdyn.fem.tooth_compliance`) with the internal forces of that free body:

    c_section = int_0^H [M(t)^2 / (E I_t) + 1.2 V(t)^2 / (G A_t) + N(t)^2 / (E A_t)] dt,
    I_t = w(t)^3 b / 12,  A_t = w(t) b,

where, from the part above the cut at t (unit F):

    V(t) = -cos a [t < t_c] + cos a A_above(t) / A + e_T S(t) / I_p
    N(t) = -sin a [t < t_c] + sin a U(t) / I_xx
    M(t) = [t < t_c] ((t_c - t) cos a - x_c sin a) - cos a (R2(t) - t A_above(t)) / A
           - e_T (S2(t) - t S(t) + C3(t)) / I_p

with A_above = int_t^H w, R2 = int_t^H t' w, S = int_t^H (t' - t_bar) w (the first moment of
the area above t), U = int_t^H S, S2 = int_t^H t' (t' - t_bar) w, C3 = int_t^H w^3 / 12. The
reactions are: the longitudinal force spread uniformly over the section (the mean shear
stress; its resultant passes the centroid), the vertical force as Jourawski's shear flow
(S / I_xx per unit height), the torque as a field proportional to the distance from the
centroid (the circular shaft's). They balance F exactly (V, N, M vanish at the root and the
tip; tested). A cantilever clamped at the rung's root -- the milled tooth's model -- would
count the torque twice (as its root moment and as the rung's torsion) and hold the section
at an edge the rung does not have: it gives 35 pm/N near the root and 453 pm/N near the tip,
where the FE rung exceeds the beam terms by 67 to 93 pm/N all along the flank
(``docs/theory/rack_systems.md``).

The cheeks (the ladder body)
----------------------------
Each cheek carries half of the rung's load (the ladder is symmetric about the pinion face's
mid-plane): the two together are the bar of :mod:`rackdyn.fem.rack_beam` with twice one
channel's area, second moment and shear area (:class:`~rackdyn.meshes.rack_systems.
LadderGeometry`: the idealised channel, EN 1993-1-1 shear area), its axis at the channels'
mid-height, its bottom fibre held on the support patches. The contact force enters at the
contact point with its moment about that axis, as for the bar. The rungs add nothing to the
cheeks' bending (they are not continuous along the rack).

Everything is an array expression over contact heights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import (
    PinionRackGeometry,
    pinion_rack_geometry,
    rack_half_thickness,
)
from rackdyn.meshes.rack_systems import LadderGeometry, ladder_geometry

from .quadrature import gauss_unit
from .rack_beam import BeamSection, RackBeam, build_section_beam, shear_coefficient

__all__ = ["RungSection", "rung_section", "RungCompliance", "rung_compliance",
           "clamped_mean_bending", "clamped_mean_shear", "saint_venant_torsion_constant",
           "section_forces", "section_compliance", "ladder_body_beam"]

_GAUSS_N = 24


@dataclass(frozen=True)
class RungSection:
    """The rung: its trapezoidal section and its span.

    Attributes
    ----------
    depth : m -- H, root (bottom face) to tip
    root_width, tip_width : m -- w_b, w_t (the tooth's thickness at its root and tip lines)
    span : m -- w, clear width between the cheeks' webs
    loaded_width : m -- b, the pinion face width (the load's length along the rung)
    pressure_angle : rad -- flank angle a (the line of action's angle to the rack's x axis)
    area, centroid, inertia_horizontal, inertia_vertical : m^2, m (above the root), m^4 --
        A, t_bar, I_xx (horizontal centroidal axis), I_yy (vertical symmetry axis)
    """

    depth: float
    root_width: float
    tip_width: float
    span: float
    loaded_width: float
    pressure_angle: float
    area: float
    centroid: float
    inertia_horizontal: float
    inertia_vertical: float

    @property
    def width(self) -> Polynomial:
        """w(t) (m) at the height t (m) above the root."""
        return Polynomial([self.root_width, (self.tip_width - self.root_width) / self.depth])

    @property
    def polar_inertia(self) -> float:
        """I_p = I_xx + I_yy about the centroid (m^4)."""
        return self.inertia_horizontal + self.inertia_vertical

    @property
    def torsion_constant(self) -> float:
        """St Venant's J (m^4), Saint-Venant's approximation (module docstring)."""
        return saint_venant_torsion_constant(self.area, self.polar_inertia)


def rung_section(geo: PinionRackGeometry, lad: LadderGeometry) -> RungSection:
    """The case's rung: the rack tooth trapezoid of ``geo`` between the cheeks of ``lad``.

    Area, centroid and second moments are integrated exactly from w(t) (polynomials).
    """
    depth = lad.rung_depth
    root = 2.0 * float(rack_half_thickness(geo, 0.0))
    tip = 2.0 * float(rack_half_thickness(geo, depth))
    w = Polynomial([root, (tip - root) / depth])
    t = Polynomial([0.0, 1.0])

    def integral(p: Polynomial) -> float:
        q = p.integ()
        return float(q(depth) - q(0.0))

    area = integral(w)
    tbar = integral(t * w) / area
    ixx = integral((t - tbar) ** 2 * w)
    iyy = integral(w**3) / 12.0
    return RungSection(depth, root, tip, lad.rung_span, lad.face_width, geo.pressure_angle,
                       area, tbar, ixx, iyy)


def saint_venant_torsion_constant(area: float, polar_inertia: float) -> float:
    """J = A^4 / (4 pi^2 I_p) (m^4): Saint-Venant's approximation for compact solid sections
    (exact for the ellipse; Timoshenko & Goodier, *Theory of Elasticity*, 1970, ch. 10)."""
    return area**4 / (4.0 * math.pi**2 * polar_inertia)


def clamped_mean_bending(span: float, loaded: float, flexural_rigidity: float) -> float:
    """Mean bending deflection (m/N) over the loaded length of a clamped-clamped beam (span
    w) under a unit force spread uniformly over its middle ``loaded`` length b:
    (15 w^4 - 30 w^2 b^2 + 24 w b^3 - 5 b^4) / (2880 w E I) (module docstring)."""
    w, b = span, loaded
    return (15.0 * w**4 - 30.0 * w**2 * b**2 + 24.0 * w * b**3 - 5.0 * b**4) / (
        2880.0 * w * flexural_rigidity)


def clamped_mean_shear(span: float, loaded: float, shear_rigidity: float) -> float:
    """Mean shear deflection (m/N) of the same beam, (3 w - 2 b) / (12 kappa G A); with G J in
    place of kappa G A, the mean twist (rad/(N m)) under a unit torque spread alike."""
    return (3.0 * span - 2.0 * loaded) / (12.0 * shear_rigidity)


@dataclass(frozen=True)
class RungCompliance:
    """Rack-side compliances (m/N) of the pairs, arrays of the contact heights' shape.

    ``section_bending``, ``section_shear``, ``section_axial``: the section's own terms;
    ``beam``: the rung's bending and shear between the cheeks; ``torsion``: its twist.
    """

    section_bending: np.ndarray
    section_shear: np.ndarray
    section_axial: np.ndarray
    beam: np.ndarray
    torsion: np.ndarray

    @property
    def beam_total(self) -> np.ndarray:
        """The rung as a beam between the cheeks: bending, shear and torsion (m/N)."""
        return self.beam + self.torsion


def _torque_arm(rung: RungSection, height):
    """e_T (m): arm of the line of action about the centroid for contacts at ``height`` (m
    above the root) on the drive flank x_c = w(t_c) / 2."""
    a = rung.pressure_angle
    xc = 0.5 * rung.width(height)
    return (height - rung.centroid) * math.cos(a) - xc * math.sin(a)


def section_forces(rung: RungSection, height, y):
    """Internal forces (per unit load) of the section's free body at the cuts ``y`` (m above
    the root, shape (..., q)) for contacts at ``height`` (shape (...)): ``(V, N, M)``, the
    horizontal and vertical force (N/N) and the moment (N m/N) on the part above the cut
    (module docstring). They vanish at the root (y = 0) and the tip (y = H)."""
    tc = np.asarray(height, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)
    H, a = rung.depth, rung.pressure_angle
    ca, sa = math.cos(a), math.sin(a)
    w = rung.width
    t = Polynomial([0.0, 1.0])
    g = (t - rung.centroid) * w

    def above(p: Polynomial) -> Polynomial:  # t -> int_t^H p
        q = p.integ()
        return Polynomial([float(q(H))]) - q

    a_above, r2 = above(w), above(t * w)
    s = above(g)
    u, s2, c3 = above(s), above(t * g), above(w**3 / 12.0)
    eT = _torque_arm(rung, tc)
    xc = 0.5 * w(tc)
    ip, ixx, area = rung.polar_inertia, rung.inertia_horizontal, rung.area
    below = (y < tc).astype(float)
    V = -ca * below + ca * a_above(y) / area + eT * s(y) / ip
    N = -sa * below + sa * u(y) / ixx
    M = (below * ((tc - y) * ca - xc * sa) - ca * (r2(y) - y * a_above(y)) / area
         - eT * (s2(y) - y * s(y) + c3(y)) / ip)
    return V, N, M


def section_compliance(rung: RungSection, height, youngs_modulus: float,
                       poisson_ratio: float, n_gauss: int = _GAUSS_N):
    """The section's bending, shear and axial compliance (m/N) for unit loads at ``height``
    (m above the root, array): the free-body integrals of the module docstring, by
    Gauss-Legendre quadrature on [0, t_c] and [t_c, H] (the integrands are smooth on each)."""
    tc = np.asarray(height, dtype=float)
    H, L = rung.depth, rung.loaded_width
    if np.any(tc <= 0.0) or np.any(tc >= H):
        raise ValueError("contact heights must lie inside the rung, 0 < t_c < H (m)")
    E, G = youngs_modulus, youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    xi, wq = gauss_unit(n_gauss)
    out = np.zeros((3,) + tc.shape)
    for lo, hi in ((np.zeros_like(tc), tc), (tc, np.full_like(tc, H))):
        # points strictly inside each piece: the step at t_c is never sampled
        y = lo[..., None] + (hi - lo)[..., None] * xi
        dy = (hi - lo)[..., None] * wq
        V, N, M = section_forces(rung, tc, y)
        wy = rung.width(y)
        out[0] += np.sum(M**2 / (E * wy**3 * L / 12.0) * dy, axis=-1)
        out[1] += np.sum(1.2 * V**2 / (G * wy * L) * dy, axis=-1)
        out[2] += np.sum(N**2 / (E * wy * L) * dy, axis=-1)
    return out[0], out[1], out[2]


def rung_compliance(rung: RungSection, height, youngs_modulus: float,
                    poisson_ratio: float) -> RungCompliance:
    """All rack-side terms of a rung (m/N) for contacts at ``height`` (m above its root)."""
    E, nu = youngs_modulus, poisson_ratio
    G = E / (2.0 * (1.0 + nu))
    tc = np.asarray(height, dtype=float)
    cb, cs, cn = section_compliance(rung, tc, E, nu)
    a, w, b = rung.pressure_angle, rung.span, rung.loaded_width
    kGA = shear_coefficient(nu) * G * rung.area
    shear = clamped_mean_shear(w, b, kGA)
    beam = (math.cos(a) ** 2 * (clamped_mean_bending(w, b, E * rung.inertia_vertical) + shear)
            + math.sin(a) ** 2 * (clamped_mean_bending(w, b, E * rung.inertia_horizontal)
                                  + shear))
    twist = clamped_mean_shear(w, b, G * rung.torsion_constant)
    torsion = _torque_arm(rung, tc) ** 2 * twist
    return RungCompliance(cb, cs, cn, np.full_like(tc, beam), torsion)


def ladder_body_beam(case: Case, geo: PinionRackGeometry | None = None) -> RackBeam:
    """The two cheeks on the case's supports as one beam (twice one channel's section)."""
    geo = geo or pinion_rack_geometry(case)
    lad = ladder_geometry(case, geo)
    sup = case.supports
    section = BeamSection(2.0 * lad.cheek_area, 2.0 * lad.cheek_inertia,
                          lad.cheek_shear_area / lad.cheek_area, lad.cheek_height)
    return build_section_beam(
        geo.rack_length, section, lad.cheek_axis_y, geo.support_positions, sup.patch_length,
        case.material.youngs_modulus, case.material.poisson_ratio,
        vertical_stiffness=sup.vertical_stiffness,
        longitudinal_stiffness=sup.longitudinal_stiffness)
