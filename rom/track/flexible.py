"""Flexible ballasted track with the rack on the sleepers, over a window that moves with the car.

Model (Zhai's vehicle-track coupled model, ballasted track; Zhai, Wang & Lin, J. Sound Vib.
270 (2004) 673-683; Zhai, *Vehicle-Track Coupled Dynamics*, 2020, ch. 2;
docs/theory/flexible_track.md)
------------------------------------------------------------------------------------------
* **Rails** (left, right): Euler-Bernoulli beams in vertical bending (w, w'), lateral bending
  (v, v') and axial extension (u) -- cubic Hermite elements for the bending, linear elements
  for the axial part, ``rail_elements_per_bay`` elements between two sleepers. Torsion is left
  out (the lateral contact acts at the rail axis). ``[track] rail_beam = "timoshenko"`` makes
  the bending elements Timoshenko beams (shear strain and rotary inertia:
  :func:`_beam_matrices`, :func:`timoshenko_shape`, :func:`clamped_compliance`).
* **Rail seats**: vertical pad (k_p, c_p) from the rail to the half sleeper under it, lateral
  and longitudinal fastening (k_fy, c_fy; k_fx, c_fx) from the rail to the sleeper.
* **Sleepers** (rigid): vertical motion of each half sleeper (Zhai's half-sleeper masses, which
  together carry the sleeper's heave and roll), one lateral and one longitudinal motion with
  the whole sleeper mass. Laterally and longitudinally the sleeper rests on the ballast
  (lateral and longitudinal ballast resistance, k_by c_by, k_bx c_bx, to the ground).
* **Ballast** blocks under each half sleeper (m_b; k_b c_b to the sleeper), with shear springs
  (k_w, c_w) to the neighbouring blocks on the same side and the subgrade (k_f, c_f) below.
* **Rack**: segments of ``rack.teeth`` pitches (2.4 m), axial bars and vertical beams with
  **one element per sleeper bay** (nodes on the rack supports = on every sleeper), bolted to
  the sleeper at every support node through the rack fastener: vertical (k_rz, c_rz) to the
  sleeper's centre (the mean of its two half sleepers), longitudinal (k_rx, c_rx) on the bar's
  bottom-fibre displacement u + (h/2) w' to the sleeper. Segments are separate bars (the joint
  gap is open; each end has its own fastener, so a joint sleeper carries two).

Nothing counted twice (the rack)
--------------------------------
The mesh stiffness k_m(x) (rackdyn.fem.analytical / fe_stiffness) already holds the rack bar's
deflection between *rigid* supports; its rigid support patches hold the bar's bottom fibre
(w and the axial displacement) over 80 mm, i.e. each bay is (almost) clamped at both ends. A
cubic Hermite / linear element is the exact static solution of a bay for *nodal* motion
(w, w', u at its ends), and the consistent nodal loads of a point load are the clamped bay's
end reactions. So the exact static displacement of the rack under a tooth force splits into

    (clamped-bay deflection: in k_m)  +  (Hermite interpolation of the nodal motion: here)

and the dynamic rack carries only the support motion and the axial dynamics, with no local
compliance of its own. ``tests/test_flexible.py`` proves it against the independent rack-bar
code (rackdyn.fem.rack_beam): compliance with elastic supports minus compliance with rigid ones
equals the track's point compliance W K^-1 W^T of this model.

The rails' deflection between sleepers is handled the same way, but here nothing else holds
it: the contact weights give the nodal (Hermite) part and :meth:`FlexibleTrack.
local_compliance` the clamped-element part a^3 b^3 / (3 EI l^3) (Roark, fixed-fixed beam,
point load), which the contact sees in series with its own spring. With it the static
deflection under a wheel is exact for any element size.

State, window and contacts
--------------------------
q_track is measured from the track's static equilibrium under its **own weight** (gravity on the
track's masses is then balanced inside the track and does not appear; the vehicle's loads
reach the track only through the contacts). Degrees of freedom are grouped in **blocks** of one
rack segment (``segment_bays`` sleeper bays): rails, sleepers, ballast and rack of that
length. The window holds ``n_blocks`` blocks; K, C and M depend only on block indices, so
moving the window forward by k segments is the explicit operation :func:`shift_state`: drop
the k rearmost blocks, renumber, and append k blocks at rest in their static state (zero).
Window-local x runs from the window's rear end; ``origin`` is its track position.

For the time loop the track is: a diagonal mass ``mass`` (lumped: translations m l / 2, rotations
m l^3 / 78 per element end, Hinton, Rock & Zienkiewicz 1976), sparse ``stiffness`` and
``damping`` (CSR), and contact weights (:meth:`FlexibleTrack.contact_weights`): for each
channel a fixed-width row of DOF indices and weights so that

    contact displacement d = W(x) q_track (+ local_compliance(x) F),   track load = W(x)^T F.

Channels: rail vertical and rail lateral under each wheel, rack longitudinal (at the contact
height above the bar axis: u - e w') and rack vertical under each pinion.

Coupling to the time loop (done for the NumPy kernel in rackdyn.rom.dynamics.flexible_coupling;
the interface for the compiled kernel)
-------------------------------------------------------------------------------------------
The track is linear; only the contact rows move. With the sign conventions of
rackdyn.rom.dynamics.system (z up, y left, x forward = uphill; wheel w, side s = +1 left):

1. DOFs: append q_track to q (``mass`` to the diagonal mass, ``stiffness``/``damping`` to the
   constant sparse rows of Z); drop the lumped columns (rom.track.lumped) when
   ``[track] model = "flexible"``; no gravity on q_track (self-weight state).
2. Every step, window positions x = x_track(contact, t) - origin of the 8 wheels (rail 0 left,
   1 right) and the pinions give ``W = contact_weights(x_w, rails, x_p)`` (n_ch x 6 indices,
   weights, slopes; a few Hermite values per contact, no table in memory). Channels:
   Hertz compression  += W_rz q  (z_r of the lumped rail; with ``local`` c_l in series:
   delta_H + c_l (delta_H / G)^(3/2) = delta, a scalar Newton solve per wheel, or the
   linearised c_l k_H correction), lateral offset  -= W_ry q, transmission error
   += cos(a) W_rx q + sin(a) W_rz,rack q, its rate += the same with ``rate(q, q', v)``.
3. Forces on the track (``load`` = W^T F): rail vertical -N_w; rail lateral
   s lambda N_w - F_cy,w + F_fl,w; rack longitudinal -cos(a) F_m; rack vertical -sin(a) F_m;
   rail longitudinal -F_cx,w, the wheel's creep force, on the axial DOFs of the rail element
   under it (:meth:`FlexibleTrack.rail_axial_load`; only its force: the rail's axial motion
   does not enter the creepages).
4. After each step: ``o = window_origin(x_rear)``; if it moved by k segments,
   ``shift_state`` on the track parts of q, q', and Zhai's stored previous q'' (the loop
   keeps A_{n-1}), and origin = o.
5. Statics: the vehicle's equilibrium with the track in series (``static_response`` under the
   static contact forces, two or three fixed-point passes); stability: the track alone has
   omega_max = 17.1e3 rad/s at one rail element per bay (dt < 1.17e-4 s), 66.6e3 at two; the
   mesh spring-damper on the rack's light contact point (~14 kg) needs dt < 9.0e-5 s
   (rackdyn.rom.dynamics.flexible_coupling.rack_contact_step_limit).
6. Outputs: W_rz q under each wheel (rail deflection), W_rx q and W_rz q under each pinion
   (rack), ``rack_fastener_forces`` and ``joint_openings``, the window's largest sleeper
   displacement along the track and its largest irreversible part.
7. The longitudinal ballast resistance (rackdyn.rom.track.ballast): K holds its elastic
   stiffness k_e per sleeper (``sleeper_kx``); with a finite limit F_y
   (``sleeper_x_limit``, UIC 774-3's law) each step adds k_e u - R(u, u_p) to every sleeper's
   longitudinal force (:meth:`FlexibleTrack.ballast_correction`: zero while the sleeper is
   elastic and has not slid), the irreversible displacements u_p one per sleeper of the
   window, moved with it (:func:`shift_sleepers`; new sleepers start at u_p = 0, those left
   behind are dropped). Statics and the stable step are those of the elastic track.

In the compiled loop (per-row sparse channel rows B and force rows Z) the moving part is
the contact rows: (n_ch x 6) index/weight/slope tables refreshed each step by a compiled
:func:`hermite` evaluation, read by the channel and force kernels, instead of a (steps, nnz)
table (20 s at 1e-4 s would need 0.4 GB).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import GEOMETRY_TOLERANCE, pinion_rack_geometry
from rackdyn.meshes.rack_systems import is_ladder, ladder_geometry
from rackdyn.rom.track.ballast import ballast_forces, ballast_law

__all__ = [
    "ContactWeights",
    "FlexibleTrack",
    "FlexibleTrackParameters",
    "RAIL_COMPONENTS",
    "build_flexible_track",
    "stored_flexible_track",
    "flexible_parameters",
    "hermite",
    "hermite_curvature",
    "clamped_compliance",
    "timoshenko_shape",
    "shift_sleepers",
    "shift_state",
    "window_blocks",
]

RAIL_COMPONENTS = ("w", "w'", "v", "v'", "u")
"""Rail node DOFs: vertical w (up), its slope, lateral v (left), its slope, axial u (forward)."""
SLEEPER_COMPONENTS = ("z_left", "z_right", "y", "x")
RACK_COMPONENTS = ("u", "w", "w'")
WIDTH = 12
"""Entries per contact-weight row (rack longitudinal: 2 axial + 4 bending, on two segments
while the pinion crosses a joint; rail rows use the first 4)."""


@dataclass(frozen=True)
class FlexibleTrackParameters:
    """Flexible-track data in SI (per rail seat unless stated). Build with
    :func:`flexible_parameters`; tests replace single fields (dataclasses.replace).

    Attributes
    ----------
    gauge, bay : m -- rail distance (lateral position +-gauge/2), sleeper spacing L
    rail_E : Pa; rail_area : m^2; rail_Iy, rail_Iz : m^4 (vertical, lateral bending);
    rail_mass : kg/m
    pad_k, pad_c : N/m, N s/m -- rail pad and fastening, vertical
    fast_ky, fast_cy, fast_kx, fast_cx : N/m, N s/m -- fastening, lateral and longitudinal
    half_sleeper_mass : kg (the lateral/longitudinal sleeper mass is twice this)
    ballast_mass, ballast_k, ballast_c : kg, N/m, N s/m -- block under a half sleeper
    shear_k, shear_c : N/m, N s/m -- between neighbouring ballast blocks
    subgrade_k, subgrade_c : N/m, N s/m -- under a ballast block
    sleeper_ky, sleeper_cy, sleeper_kx, sleeper_cx : N/m, N s/m -- lateral / longitudinal
        ballast resistance per sleeper (sleeper_kx: the longitudinal law's elastic stiffness)
    sleeper_x_limit : N -- the longitudinal resistance's limit F_y per sleeper (inf: linear;
        rackdyn.rom.track.ballast)
    rack_E : Pa; rack_area : m^2; rack_I : m^4; rack_mass : kg/m (bar and teeth)
    rack_fastener_offset : m -- fastener below the bar axis (h/2: the bottom face)
    rack_fastener_length : m -- fastener (support patch) length along the rack, l_f: its
        vertical stiffness spread over l_f resists the bar's rotation with k_rz l_f^2 / 12
    rack_contact_height : m -- tooth force above the bar axis (pitch line), e
    rack_load_spread : m -- length over which the tooth pairs in contact spread the pinion's
        load along the rack, epsilon_alpha p: the transition across a joint
    rack_kz, rack_cz, rack_kx, rack_cx : N/m, N s/m -- rack fastener per support
    segment_bays : bays per rack segment (= DOF block); joint_gap : m
    rail_elements : rail elements per bay
    window_margin : m -- track kept beyond the contacts
    rail_shear_vertical, rail_shear_lateral : N -- the rail's shear stiffness kappa G A in
        vertical and lateral bending (Timoshenko beam); inf: Euler-Bernoulli (no shear strain)
    rail_rotary_vertical, rail_rotary_lateral : kg m -- the rail section's rotary inertia per
        length rho I_y, rho I_z (Timoshenko beam; 0 for Euler-Bernoulli)
    """

    gauge: float
    bay: float
    rail_E: float
    rail_area: float
    rail_Iy: float
    rail_Iz: float
    rail_mass: float
    pad_k: float
    pad_c: float
    fast_ky: float
    fast_cy: float
    fast_kx: float
    fast_cx: float
    half_sleeper_mass: float
    ballast_mass: float
    ballast_k: float
    ballast_c: float
    shear_k: float
    shear_c: float
    subgrade_k: float
    subgrade_c: float
    sleeper_ky: float
    sleeper_cy: float
    sleeper_kx: float
    sleeper_cx: float
    rack_E: float
    rack_area: float
    rack_I: float
    rack_mass: float
    rack_fastener_offset: float
    rack_fastener_length: float
    rack_contact_height: float
    rack_load_spread: float
    rack_kz: float
    rack_cz: float
    rack_kx: float
    rack_cx: float
    segment_bays: int
    joint_gap: float
    rail_elements: int
    window_margin: float
    rail_shear_vertical: float = math.inf
    rail_shear_lateral: float = math.inf
    rail_rotary_vertical: float = 0.0
    rail_rotary_lateral: float = 0.0
    sleeper_x_limit: float = math.inf


def flexible_parameters(case: Case) -> FlexibleTrackParameters:
    """The flexible-track parameters of a case ([track] keys, rack from [rack]/[supports]).

    The sleeper spacing is the rack support spacing (the rack sits on every sleeper,
    docs/theory/flexible_track.md); the rack segment must span a whole number of bays from a
    support at its start.
    Rack bar: the solid bar below the root line (face width x base height) in bending and
    extension; its mass adds the teeth, counted as filling half the pitch over their depth.
    """
    t, sup, mat = case.track, case.supports, case.material
    geo = pinion_rack_geometry(case)
    bays = geo.rack_length / sup.spacing
    off = abs(bays - round(bays)) * sup.spacing  # m: the segment end against the last support
    if off > GEOMETRY_TOLERANCE or sup.first_support > GEOMETRY_TOLERANCE:
        raise ValueError(
            f"[track] model = 'flexible' needs the rack segment ({geo.rack_length * 1e3:.6g} "
            f"mm) to span a whole number of support bays ([supports] spacing_mm = "
            f"{sup.spacing * 1e3:g}; it ends {off * 1e3:.4g} mm from a support) from a support "
            f"at its start (first_support_mm = {sup.first_support * 1e3:g}; allowed: 0), "
            f"within {GEOMETRY_TOLERANCE * 1e3:g} mm, the geometry tolerance "
            "(rackdyn.meshes.geometry.GEOMETRY_TOLERANCE)"
        )
    elastic = {k: getattr(sup, k) for k in ("vertical_stiffness", "longitudinal_stiffness")
               if math.isfinite(getattr(sup, k))}
    if elastic:  # "Nothing counted twice" (module docstring)
        given = ", ".join(f"{k}_MN_per_m = {v / 1e6:g}" for k, v in elastic.items())
        raise ValueError(
            f"[supports] {given}: elastic rack supports in the mesh stiffness are not allowed "
            "with [track] model = 'flexible', whose rack fasteners are the supports' springs "
            "(k_m would count them twice); allowed: inf (rigid) with the flexible track, or "
            "[track] model = 'lumped' for a k_m with elastic supports (vary "
            "track.rack_fastener_vertical_stiffness_MN_per_m / _longitudinal_ instead)"
        )
    timoshenko = {}
    if t.rail_beam == "timoshenko":  # shear and rotary inertia (docs/theory/flexible_track.md)
        rho = t.rail_mass_per_length / t.rail_area  # kg/m^3
        timoshenko = dict(
            rail_shear_vertical=t.rail_shear_coefficient_vertical * t.rail_shear_modulus
            * t.rail_area,
            rail_shear_lateral=t.rail_shear_coefficient_lateral * t.rail_shear_modulus
            * t.rail_area,
            rail_rotary_vertical=rho * t.rail_vertical_inertia,
            rail_rotary_lateral=rho * t.rail_lateral_inertia)
    ballast = ballast_law(case)  # longitudinal: k_e and F_y (inf for the linear spring)
    rack = rack_beam_section(case, geo)
    return FlexibleTrackParameters(
        gauge=t.gauge, bay=sup.spacing,
        rail_E=t.rail_youngs_modulus, rail_area=t.rail_area, rail_Iy=t.rail_vertical_inertia,
        rail_Iz=t.rail_lateral_inertia, rail_mass=t.rail_mass_per_length,
        pad_k=t.seat_pad_stiffness, pad_c=t.seat_pad_damping,
        fast_ky=t.seat_fastening_lateral_stiffness, fast_cy=t.seat_fastening_lateral_damping,
        fast_kx=t.seat_fastening_longitudinal_stiffness,
        fast_cx=t.seat_fastening_longitudinal_damping,
        half_sleeper_mass=t.half_sleeper_mass,
        ballast_mass=t.ballast_block_mass, ballast_k=t.ballast_block_stiffness,
        ballast_c=t.ballast_block_damping, shear_k=t.ballast_shear_stiffness,
        shear_c=t.ballast_shear_damping, subgrade_k=t.subgrade_block_stiffness,
        subgrade_c=t.subgrade_block_damping,
        sleeper_ky=t.sleeper_lateral_resistance, sleeper_cy=t.sleeper_lateral_damping,
        sleeper_kx=ballast.stiffness, sleeper_x_limit=ballast.limit,
        sleeper_cx=t.sleeper_longitudinal_damping,
        rack_E=mat.youngs_modulus, rack_area=rack["area"], rack_I=rack["inertia"],
        rack_mass=rack["mass"],
        rack_fastener_offset=rack["fastener_offset"], rack_fastener_length=sup.patch_length,
        rack_contact_height=rack["contact_height"],
        rack_load_spread=geo.contact_ratio * geo.pitch,
        rack_kz=t.rack_fastener_vertical_stiffness, rack_cz=t.rack_fastener_vertical_damping,
        rack_kx=t.rack_fastener_longitudinal_stiffness,
        rack_cx=t.rack_fastener_longitudinal_damping,
        segment_bays=int(round(bays)), joint_gap=t.rack_joint_gap,
        rail_elements=t.rail_elements_per_bay, window_margin=t.track_window_margin,
        **timoshenko,
    )


def rack_beam_section(case: Case, geo=None) -> dict[str, float]:
    """The rack beam's section: ``area`` m^2, ``inertia`` m^4 (about its horizontal axis),
    ``mass`` kg/m, ``fastener_offset`` m (the bottom face below the axis, where the fasteners
    hold it) and ``contact_height`` m (the pitch line above the axis, where the tooth force
    acts).

    * A solid bar (Strub, Von Roll, Abt): the bar below the root line, face width b x
      ``base_height_mm`` h, its axis h/2 below the root line; the mass adds the teeth, counted
      as filling half the pitch over their depth. An Abt rack is **one beam carrying all its
      lamellae**: b is the sum of the lamella thicknesses. The lamellae sit side by side in one
      chair on each sleeper and are bolted together through it, so at every fastener they
      move together; between the fasteners each lamella's own bending under its disc is in
      its k_l(x) already (each lamella's bar on rigid supports,
      rackdyn.fem.lamellae), so separate beams joined at the fasteners would differ from the
      one beam only in that part, which the flexible track does not carry anyway (module
      docstring, "Nothing counted twice").
    * The ladder (Riggenbach): the two channels (rackdyn.meshes.rack_systems.LadderGeometry,
      the idealised section), their axis at mid-height, held at their bottom flanges; the mass
      adds the rungs (their section, rackdyn.fem.ladder.rung_section, over the clear span and
      both webs, one per pitch).
    """
    geo = geo or pinion_rack_geometry(case)
    rho = case.material.density
    if is_ladder(case):
        from rackdyn.fem.ladder import rung_section

        lad = ladder_geometry(case, geo)
        rung = rung_section(geo, lad)
        rungs = rho * rung.area * (lad.rung_span + 2.0 * lad.web_thickness) / geo.pitch
        return {"area": 2.0 * lad.cheek_area, "inertia": 2.0 * lad.cheek_inertia,
                "mass": rho * 2.0 * lad.cheek_area + rungs,
                "fastener_offset": 0.5 * lad.cheek_height,
                "contact_height": -lad.cheek_axis_y}
    b, h = geo.face_width, geo.rack_base_height
    depth = geo.addendum + geo.dedendum
    return {"area": b * h, "inertia": b * h**3 / 12.0, "mass": rho * b * (h + 0.5 * depth),
            "fastener_offset": h / 2.0, "contact_height": h / 2.0 - geo.rack_root_y}


def hermite(xi, length):
    """Cubic Hermite shape functions and their x-derivatives on an element of ``length`` (m).

    Returns ``(n, dn)``, each (..., 4), for the DOFs (w_1, w'_1, w_2, w'_2) at the local
    coordinate ``xi`` in [0, 1] (the exact Euler-Bernoulli deflection of a span loaded only
    at its ends; e.g. Przemieniecki, *Theory of Matrix Structural Analysis*, 1968, ch. 5).
    """
    xi = np.asarray(xi, dtype=float)
    l = length
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, l * (xi**3 - xi**2)], axis=-1)
    dn = np.stack([(6 * xi**2 - 6 * xi) / l, 1 - 4 * xi + 3 * xi**2,
                   (6 * xi - 6 * xi**2) / l, 3 * xi**2 - 2 * xi], axis=-1)
    return n, dn


def timoshenko_shape(xi, length, phi):
    """Shape functions and x-derivatives of the Timoshenko beam element (..., 4) for the DOFs
    (w_1, theta_1, w_2, theta_2) at xi in [0, 1], phi = 12 EI / (kappa G A l^2): the
    interdependent interpolation, the exact static deflection of a span loaded only at its
    ends with shear strain (Friedman & Kosmatka, Computers & Structures 47 (1993) 473-481);
    phi = 0 gives :func:`hermite`. theta is the section's rotation (w' less the shear
    strain)."""
    xi = np.asarray(xi, dtype=float)
    l, f = length, 1.0 / (1.0 + phi)
    x2, x3 = xi**2, xi**3
    n = np.stack([f * (2 * x3 - 3 * x2 - phi * xi + 1 + phi),
                  f * l * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
                  f * (-2 * x3 + 3 * x2 + phi * xi),
                  f * l * (x3 - (1 - phi / 2) * x2 - phi / 2 * xi)], axis=-1)
    dn = np.stack([f * (6 * x2 - 6 * xi - phi) / l,
                   f * (3 * x2 - (4 + phi) * xi + 1 + phi / 2),
                   f * (-6 * x2 + 6 * xi + phi) / l,
                   f * (3 * x2 - (2 - phi) * xi - phi / 2)], axis=-1)
    return n, dn


def clamped_compliance(xi, length, ei, shear):
    """Deflection (m/N) of a beam element clamped at both ends (w = theta = 0) under a unit
    point load at xi: a^3 b^3 / (3 EI l^3) for Euler-Bernoulli (shear inf; Roark's Formulas,
    fixed-fixed beam, point load), else the two Timoshenko elements of lengths a = xi l and
    b = l - a joined at the load, their middle node condensed (each element exact, so the sum
    is). The contact sees it in series with the nodal interpolation."""
    xi = np.asarray(xi, dtype=float)
    l = length
    if not math.isfinite(shear):
        return (xi * (1 - xi)) ** 3 * l**3 / (3.0 * ei)
    a = np.clip(xi, 1e-12, 1 - 1e-12) * l
    b = l - a
    kww = kwt = ktt = 0.0
    for s, sign in ((a, -1.0), (b, 1.0)):  # the node is the left element's end, right's start
        phi = 12.0 * ei / (shear * s * s)
        c = ei / ((1.0 + phi) * s**3)
        kww = kww + 12.0 * c
        kwt = kwt + sign * 6.0 * s * c
        ktt = ktt + (4.0 + phi) * s * s * c
    out = ktt / (kww * ktt - kwt * kwt)
    return np.where((xi <= 0.0) | (xi >= 1.0), 0.0, out)


def hermite_curvature(xi, length):
    """Second x-derivatives (..., 4) of :func:`hermite`'s shape functions (1/m^2, 1/m)."""
    xi = np.asarray(xi, dtype=float)
    l = length
    return np.stack([(12 * xi - 6) / l**2, (6 * xi - 4) / l, (6 - 12 * xi) / l**2,
                     (6 * xi - 2) / l], axis=-1)


def _beam_matrices(EI, EA, m, l, shear=math.inf, rotary=0.0):
    """Element stiffness (w1, w'1, w2, w'2) and (u1, u2), and the lumped (HRZ) masses.

    With a finite shear stiffness ``shear`` = kappa G A (N) the bending stiffness is the
    Timoshenko element's, phi = 12 EI / (kappa G A l^2) (Przemieniecki, *Theory of Matrix
    Structural Analysis*, 1968, sec. 5.6; phi = 0 is Euler-Bernoulli), and ``rotary`` = rho I
    (kg m) adds the section's rotary inertia rho I l / 2 to each end's rotation.
    """
    phi = 0.0 if not math.isfinite(shear) else 12.0 * EI / (shear * l * l)
    a, b = (4.0 + phi) * l * l, (2.0 - phi) * l * l
    kb = EI / ((1.0 + phi) * l**3) * np.array([[12, 6 * l, -12, 6 * l], [6 * l, a, -6 * l, b],
                                               [-12, -6 * l, 12, -6 * l], [6 * l, b, -6 * l, a]])
    ka = EA / l * np.array([[1.0, -1.0], [-1.0, 1.0]])
    # Hinton-Rock-Zienkiewicz lumping: consistent diagonal (156, 4 l^2) scaled to m l
    mb = m * l / 2.0 * np.array([1.0, l * l / 39.0, 1.0, l * l / 39.0])
    mb[[1, 3]] += rotary * l / 2.0
    return kb, ka, mb


@dataclass(frozen=True)
class ContactWeights:
    """Contact rows: displacement d_c = sum_k weight[c, k] q[index[c, k]] (m).

    Attributes
    ----------
    index : (n_ch, 6) int; weight : (n_ch, 6) float -- unused entries have weight 0
    local : (n_ch,) m/N -- the contact point's compliance within its element (series)
    slope : (n_ch, 6) 1/m -- d weight / dx at the contact point: a contact moving at speed
        v_c sees the rate d/dt (W q) = W q' + v_c (dW/dx) q (the convective term)
    """

    index: np.ndarray
    weight: np.ndarray
    local: np.ndarray
    slope: np.ndarray

    def displacement(self, q) -> np.ndarray:
        """Contact displacements W q (n_ch,) of the track state q (m)."""
        return np.einsum("ck,ck->c", self.weight, np.asarray(q)[self.index])

    def rate(self, q, v, contact_speed) -> np.ndarray:
        """Rates d/dt (W(x(t)) q) = W q' + v_c (dW/dx) q (n_ch,) for contacts moving along the
        track at ``contact_speed`` (m/s, scalar or (n_ch,))."""
        q, v = np.asarray(q), np.asarray(v)
        return (np.einsum("ck,ck->c", self.weight, v[self.index])
                + contact_speed * np.einsum("ck,ck->c", self.slope, q[self.index]))

    def load(self, forces, n_dof: int) -> np.ndarray:
        """Generalised track load W^T F (n_dof,) of contact forces F (n_ch,) along the
        channels (N)."""
        f = self.weight * np.asarray(forces, dtype=float)[:, None]
        return np.bincount(self.index.ravel(), weights=f.ravel(), minlength=n_dof)

    def matrix(self, n_dof: int) -> sp.csr_matrix:
        """W as a sparse (n_ch, n_dof) matrix."""
        n_ch = self.index.shape[0]
        rows = np.repeat(np.arange(n_ch), self.index.shape[1])
        return sp.csr_matrix((self.weight.ravel(), (rows, self.index.ravel())),
                             shape=(n_ch, n_dof))


@dataclass(frozen=True, eq=False)
class FlexibleTrack:
    """The windowed flexible track (SI). Build with :func:`build_flexible_track`.

    Attributes
    ----------
    params : FlexibleTrackParameters
    n_blocks, block_size : window length in rack segments; DOFs per segment
    n_dof : int
    mass : (n_dof,) kg or kg m^2 -- diagonal
    stiffness, damping : CSR (n_dof, n_dof) N/m, N s/m
    dof_names : tuple of str
    """

    params: FlexibleTrackParameters
    n_blocks: int
    block_size: int
    n_dof: int
    mass: np.ndarray
    stiffness: sp.csr_matrix
    damping: sp.csr_matrix
    dof_names: tuple[str, ...]

    # ---- layout -------------------------------------------------------------------------
    @property
    def block_length(self) -> float:
        """Length of one block (a rack segment), m."""
        return self.params.segment_bays * self.params.bay

    @property
    def length(self) -> float:
        """Window length, m (the rails end at the last rail node, one element short of it)."""
        return self.n_blocks * self.block_length

    @property
    def element_length(self) -> float:
        return self.params.bay / self.params.rail_elements

    @property
    def n_sleepers(self) -> int:
        return self.n_blocks * self.params.segment_bays

    def _nodes_per_block(self) -> int:
        return self.params.segment_bays * self.params.rail_elements

    def rail_dof(self, rail, node, comp):
        """Global index of rail DOF ``comp`` (index in RAIL_COMPONENTS) at rail node ``node``."""
        npb = self._nodes_per_block()
        node = np.asarray(node)
        return (node // npb) * self.block_size + (rail * npb + node % npb) * 5 + comp

    def sleeper_dof(self, sleeper, comp):
        """Global index of sleeper DOF ``comp`` (SLEEPER_COMPONENTS index)."""
        nsb, npb = self.params.segment_bays, self._nodes_per_block()
        sleeper = np.asarray(sleeper)
        return (sleeper // nsb) * self.block_size + 10 * npb + 4 * (sleeper % nsb) + comp

    def ballast_dof(self, sleeper, side):
        """Global index of the ballast block under sleeper ``sleeper``, side 0 left / 1 right."""
        nsb, npb = self.params.segment_bays, self._nodes_per_block()
        sleeper = np.asarray(sleeper)
        return (sleeper // nsb) * self.block_size + 10 * npb + 4 * nsb + 2 * (sleeper % nsb) \
            + side

    def rack_dof(self, block, node, comp):
        """Global index of rack DOF ``comp`` (RACK_COMPONENTS) at node 0..segment_bays of block."""
        nsb, npb = self.params.segment_bays, self._nodes_per_block()
        return np.asarray(block) * self.block_size + 10 * npb + 6 * nsb + 3 * np.asarray(node) \
            + comp

    # ---- contacts -----------------------------------------------------------------------
    def _check_inside(self, x, what, hi):
        x = np.asarray(x, dtype=float)
        if np.any(x < 0.0) or np.any(x > hi):
            raise ValueError(
                f"{what} contact at window position {np.min(x):.3f}..{np.max(x):.3f} m lies "
                f"outside the track window [0, {hi:.3f}] m (shift the window: shift_state)"
            )
        return x

    def rail_weights(self, x, rail, lateral=False) -> ContactWeights:
        """Rows for the rail's vertical (or lateral) displacement at window positions ``x`` (m).

        ``rail``: 0 left, 1 right (array like ``x``). Hermite interpolation of the element
        holding x (:func:`timoshenko_shape` for a Timoshenko rail); ``local`` the clamped
        element's deflection under a unit point load (:func:`clamped_compliance`).
        """
        p = self.params
        l = self.element_length
        n_nodes = self.n_blocks * self._nodes_per_block()
        x = self._check_inside(x, "rail", (n_nodes - 1) * l)
        rail = np.broadcast_to(np.asarray(rail), x.shape)
        el = np.clip(np.floor(x / l).astype(int), 0, n_nodes - 2)
        xi = x / l - el
        c0 = 2 if lateral else 0
        EI = p.rail_E * (p.rail_Iz if lateral else p.rail_Iy)
        shear = p.rail_shear_lateral if lateral else p.rail_shear_vertical
        if math.isfinite(shear):
            n, dn = timoshenko_shape(xi, l, 12.0 * EI / (shear * l * l))
        else:
            n, dn = hermite(xi, l)
        idx = np.zeros((*x.shape, WIDTH), dtype=np.int64)
        wt = np.zeros((*x.shape, WIDTH))
        sl = np.zeros((*x.shape, WIDTH))
        for k, (node_off, comp) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            idx[..., k] = self.rail_dof(rail, el + node_off, c0 + comp)
            wt[..., k] = n[..., k]
            sl[..., k] = dn[..., k]
        local = clamped_compliance(xi, l, EI, shear)
        return ContactWeights(idx, wt, local, sl)

    def _rack_segment_weights(self, x, longitudinal):
        """Rows (..., 6) of the rack element holding x, (index, weight, slope)."""
        p = self.params
        bay = np.clip(np.floor(x / p.bay).astype(int), 0, self.n_sleepers - 1)
        xi = x / p.bay - bay
        block, j = bay // p.segment_bays, bay % p.segment_bays
        n, dn = hermite(xi, p.bay)
        ddn = hermite_curvature(xi, p.bay)
        idx = np.zeros((*x.shape, 6), dtype=np.int64)
        wt = np.zeros((*x.shape, 6))
        sl = np.zeros((*x.shape, 6))
        e = p.rack_contact_height
        bend = ((0, 1), (0, 2), (1, 1), (1, 2))  # (node offset, comp): w1, w'1, w2, w'2
        for k, (off, comp) in enumerate(bend):
            idx[..., k] = self.rack_dof(block, j + off, comp)
            wt[..., k] = -e * dn[..., k] if longitudinal else n[..., k]
            sl[..., k] = -e * ddn[..., k] if longitudinal else dn[..., k]
        if longitudinal:
            for k, off in ((4, 0), (5, 1)):
                idx[..., k] = self.rack_dof(block, j + off, 0)
            wt[..., 4] = 1.0 - xi
            wt[..., 5] = xi
            sl[..., 4] = -1.0 / p.bay
            sl[..., 5] = 1.0 / p.bay
        return idx, wt, sl

    def rack_weights(self, x, longitudinal) -> ContactWeights:
        """Rows for the rack's displacement under the pinion at window positions ``x`` (m).

        Longitudinal (forward) at the contact height e above the bar axis: u - e w', or
        vertical (up) w; both interpolated in the bay (one element per bay) holding x. No local
        compliance: the bay's own deflection is in k_m(x) (see the module docstring).

        Crossing a joint J, the tooth pairs in contact (spread over ``rack_load_spread`` =
        epsilon_alpha p along the rack) sit on both segments: the load passes linearly from
        the end of one to the start of the next, fraction lambda = (x - J) / spread + 1/2 on
        the next (clipped to 0..1), and the displacement is the same blend (virtual work).
        """
        p = self.params
        x = self._check_inside(x, "rack", self.length)
        seg = self.block_length
        joint = np.round(x / seg) * seg
        spread = p.rack_load_spread
        if spread > 0:
            lam = np.clip((x - joint) / spread + 0.5, 0.0, 1.0)
        else:
            lam = (x >= joint).astype(float)
        lam = np.where(joint <= 0.0, 1.0, np.where(joint >= self.length, 0.0, lam))
        xa = np.where(lam < 1.0, np.minimum(x, joint - 1e-9), x)  # on the segment behind
        xb = np.where(lam > 0.0, np.maximum(x, joint), x)  # on the segment ahead
        ia, wa, sa = self._rack_segment_weights(np.clip(xa, 0.0, self.length), longitudinal)
        ib, wb, sb = self._rack_segment_weights(np.clip(xb, 0.0, self.length), longitudinal)
        inside = ((lam > 0.0) & (lam < 1.0)).astype(float) / max(spread, 1e-300)
        la, lb = (1.0 - lam)[..., None], lam[..., None]
        slope_a = la * sa * (x < joint)[..., None] - inside[..., None] * wa
        slope_b = lb * sb * (x >= joint)[..., None] + inside[..., None] * wb
        return ContactWeights(np.concatenate([ia, ib], axis=-1),
                              np.concatenate([la * wa, lb * wb], axis=-1),
                              np.zeros(x.shape), np.concatenate([slope_a, slope_b], axis=-1))

    def rail_axial_load(self, x_wheels, wheel_rails, forces) -> np.ndarray:
        """The load vector (n_dof,) [N] of longitudinal forces ``forces`` (8,) on the rails at
        the wheels' window positions ``x_wheels`` [m] (rails ``wheel_rails``): each shared
        between the axial DOFs u of the two nodes of the rail element holding it by the bar
        element's linear shape functions (1 - xi, xi), the rail's axial interpolation in K.
        The wheels' longitudinal creep forces load the rails through it (point 3 of the
        module docstring)."""
        l = self.element_length
        n_nodes = self.n_blocks * self._nodes_per_block()
        x = self._check_inside(np.asarray(x_wheels, float), "rail", (n_nodes - 1) * l)
        el = np.clip(np.floor(x / l).astype(int), 0, n_nodes - 2)
        xi = x / l - el
        load = np.zeros(self.n_dof)
        rails = np.asarray(wheel_rails)
        f = np.asarray(forces, float)
        np.add.at(load, self.rail_dof(rails, el, 4), (1.0 - xi) * f)
        np.add.at(load, self.rail_dof(rails, el + 1, 4), xi * f)
        return load

    def contact_weights(self, x_wheels, wheel_rails, x_pinions) -> ContactWeights:
        """All channels, in this order: rail vertical under each wheel, rail lateral under each
        wheel, rack longitudinal under each pinion, rack vertical under each pinion. Positions
        may carry leading axes (e.g. steps): rows (..., n_ch, 6), local (..., n_ch)."""
        parts = [self.rail_weights(x_wheels, wheel_rails), self.rail_weights(
            x_wheels, wheel_rails, lateral=True), self.rack_weights(x_pinions, True),
            self.rack_weights(x_pinions, False)]
        return ContactWeights(*(np.concatenate([getattr(w, f) for w in parts], axis=ax)
                                for f, ax in (("index", -2), ("weight", -2), ("local", -1),
                                              ("slope", -2))))

    # ---- time loop ----------------------------------------------------------------------
    @cached_property
    def _inv_mass_kc(self) -> sp.csr_matrix:
        """M^-1 [K C] as one sparse matrix (one product per step)."""
        return (sp.diags(1.0 / self.mass) @ sp.hstack([self.stiffness, self.damping])).tocsr()

    def accelerations(self, q, v, weights: ContactWeights, forces) -> np.ndarray:
        """q'' = M^-1 (W^T F - K q - C q') of the track alone under contact forces F (N)."""
        load = weights.load(forces, self.n_dof)
        return load / self.mass - self._inv_mass_kc @ np.concatenate([q, v])

    def window_origin(self, x_rear: float) -> float:
        """Track position (m) of the window's rear end for the rearmost contact at track
        position ``x_rear``: the last rack joint at least ``window_margin`` behind it (the
        window's segments are the rack's real segments, joints at multiples of the segment
        length from the rack's start, x = 0). Moving the window from origin a to origin b is
        ``shift_state(..., round((b - a) / block_length), block_size)``."""
        seg = self.block_length
        return math.floor((x_rear - self.params.window_margin) / seg + 1e-12) * seg

    # ---- statics and forces -------------------------------------------------------------
    def static_response(self, weights: ContactWeights, forces, extra_load=None) -> np.ndarray:
        """Static q (m, rad) under contact forces (N, along each channel) and an optional
        further load vector (n_dof,) N (the rails' axial load, :meth:`rail_axial_load`):
        K q = W^T F + extra."""
        load = weights.matrix(self.n_dof).T @ np.asarray(forces, dtype=float)
        if extra_load is not None:
            load = load + extra_load
        return spla.spsolve(self.stiffness.tocsc(), load)

    def subgrade_forces(self, q, v=None) -> np.ndarray:
        """Force of each ballast block on the subgrade (N, down positive), (n_sleepers, 2)."""
        p = self.params
        s = np.arange(self.n_sleepers)
        idx = np.stack([self.ballast_dof(s, 0), self.ballast_dof(s, 1)], axis=-1)
        f = -p.subgrade_k * q[idx]
        return f if v is None else f - p.subgrade_c * v[idx]

    def ballast_forces(self, q, v=None) -> np.ndarray:
        """Force of each half sleeper on its ballast block (N, down positive), (n_sleepers, 2)."""
        p = self.params
        s = np.arange(self.n_sleepers)
        zs = np.stack([self.sleeper_dof(s, 0), self.sleeper_dof(s, 1)], axis=-1)
        zb = np.stack([self.ballast_dof(s, 0), self.ballast_dof(s, 1)], axis=-1)
        f = -p.ballast_k * (q[zs] - q[zb])
        return f if v is None else f - p.ballast_c * (v[zs] - v[zb])

    def sleeper_longitudinal_forces(self, q, v=None, plastic=None) -> np.ndarray:
        """Force of each sleeper on the ballast along the track (N, forward), (n_sleepers,):
        the elastic k_e u, or with the irreversible displacements ``plastic`` u_p
        (n_sleepers,) m the law's R = k_e (u - u_p) (within its limit by construction), plus
        the damping c u' with ``v``."""
        p = self.params
        ix = self.sleeper_dof(np.arange(self.n_sleepers), 3)
        u = q[ix] if plastic is None else q[ix] - plastic
        f = p.sleeper_kx * u
        return f if v is None else f + p.sleeper_cx * v[ix]

    def ballast_correction(self, q, plastic) -> np.ndarray:
        """The longitudinal ballast law's correction to the elastic track (point 7 of the
        module docstring): k_e u - R(u, u_p) [N] on every sleeper's longitudinal DOF
        (n_sleepers,), with R and the update of u_p (``plastic``, in place, m) by
        rackdyn.rom.track.ballast.ballast_forces (the return mapping); zeros for the linear
        law (F_y = inf)."""
        p = self.params
        if not math.isfinite(p.sleeper_x_limit):
            return np.zeros(self.n_sleepers)
        u = np.ascontiguousarray(q[self.sleeper_dof(np.arange(self.n_sleepers), 3)], float)
        r = np.empty_like(u)
        ballast_forces(u, plastic, p.sleeper_kx, p.sleeper_x_limit, r)
        return p.sleeper_kx * u - r

    def rack_fastener_forces(self, q, v=None, blocks=None, nodes=None):
        """Forces of the rack on its fasteners (N): (longitudinal forward, vertical up).

        All fasteners, each array (n_blocks, segment_bays + 1), or those at ``blocks``,
        ``nodes`` (arrays of equal shape); a node without a sleeper (window front) gives 0.
        """
        p = self.params
        nsb = p.segment_bays
        if blocks is None:
            blocks, nodes = np.meshgrid(np.arange(self.n_blocks), np.arange(nsb + 1),
                                        indexing="ij")
        blk, node = np.asarray(blocks), np.asarray(nodes)
        sl = blk * nsb + node
        has = sl < self.n_sleepers
        slc = np.minimum(sl, self.n_sleepers - 1)
        fx = np.zeros(blk.shape)
        fz = np.zeros(blk.shape)
        for vec, kx, kz in ((q, p.rack_kx, p.rack_kz), (v, p.rack_cx, p.rack_cz)):
            if vec is None:
                continue
            ub = vec[self.rack_dof(blk, node, 0)] + p.rack_fastener_offset * vec[
                self.rack_dof(blk, node, 2)]
            fx += kx * (ub - vec[self.sleeper_dof(slc, 3)])
            zs = 0.5 * (vec[self.sleeper_dof(slc, 0)] + vec[self.sleeper_dof(slc, 1)])
            fz += kz * (vec[self.rack_dof(blk, node, 1)] - zs)
        return np.where(has, fx, 0.0), np.where(has, fz, 0.0)

    def joint_openings(self, q) -> np.ndarray:
        """Opening of each rack joint (m), (n_blocks - 1,): the gap plus the relative axial
        displacement of the two bar ends. The joints are modelled open (separate bars); an
        opening at or below 0 means the gap has closed and the model no longer holds there."""
        nsb = self.params.segment_bays
        blocks = np.arange(self.n_blocks - 1)
        ahead = q[..., self.rack_dof(blocks + 1, 0, 0)]
        behind = q[..., self.rack_dof(blocks, nsb, 0)]
        return self.params.joint_gap + ahead - behind

    def highest_frequency(self) -> float:
        """Largest undamped natural frequency omega_max (rad/s) of the track alone: Zhai's
        explicit scheme needs dt < 2 / omega_max (rackdyn.rom.dynamics.integrator)."""
        return self._omega_max

    @cached_property
    def _omega_max(self) -> float:
        """:meth:`highest_frequency`, computed once per track (an ARPACK solve, ~0.3 s)."""
        minv = sp.diags(1.0 / np.sqrt(self.mass))
        a = (minv @ self.stiffness @ minv).tocsc()
        # a fixed start vector: ARPACK's random one changed the last digits from run to run
        # (and with them the run's metadata, tests/test_determinism.py)
        v0 = np.linspace(1.0, 2.0, a.shape[0])
        lam = spla.eigsh(a, k=1, which="LA", return_eigenvectors=False, tol=1e-6, v0=v0)
        return float(math.sqrt(lam[0]))


class _Assembly:
    """Triplet lists for K and C and a mass vector.

    The triplets are plain Python lists, extended per element and turned into arrays once in
    :meth:`build`: the window's few thousand 2-4 dof elements cost 65 ms with a NumPy
    meshgrid per element against 30 ms so (the same triplets in the same order, so the same
    matrices), a part of every run's set-up."""

    def __init__(self, n):
        self.rows, self.cols, self.k, self.c = [], [], [], []
        self.mass = np.zeros(n)

    def matrix(self, dofs, kmat, cmat=None):
        d = [int(i) for i in dofs]
        size = len(d)
        self.rows.extend([i for i in d for _ in range(size)])
        self.cols.extend(d * size)
        self.k.extend(np.asarray(kmat, dtype=float).ravel().tolist())
        self.c.extend([0.0] * (size * size) if cmat is None
                      else np.asarray(cmat, float).ravel().tolist())

    def link(self, dofs, coeffs, k, c):
        """A spring-damper on the relative coordinate a = sum(coeffs * q[dofs])."""
        g = [float(x) for x in coeffs]
        gg = [a * b for a in g for b in g]  # the outer product g g^T, row by row
        self.matrix(dofs, [k * x for x in gg], [c * x for x in gg])

    def build(self, n):
        r, c = np.array(self.rows, dtype=np.intp), np.array(self.cols, dtype=np.intp)
        k = sp.csr_matrix((np.array(self.k), (r, c)), shape=(n, n))
        d = sp.csr_matrix((np.array(self.c), (r, c)), shape=(n, n))
        k.eliminate_zeros()
        d.eliminate_zeros()
        return k, d


def window_blocks(params: FlexibleTrackParameters, contact_span: float) -> int:
    """Blocks (rack segments) in a window that keeps ``params.window_margin`` of track behind
    the rearmost and ahead of the foremost contact (``contact_span`` m apart), for any shift
    phase: ceil((span + 2 margin) / segment) + 1."""
    seg = params.segment_bays * params.bay
    return int(math.ceil((contact_span + 2.0 * params.window_margin) / seg - 1e-12)) + 1


def build_flexible_track(params: FlexibleTrackParameters, n_blocks: int) -> FlexibleTrack:
    """Assemble the flexible track over ``n_blocks`` rack segments (see the module docstring).

    Parameters
    ----------
    params : FlexibleTrackParameters
    n_blocks : int -- window length in segments (:func:`window_blocks`)
    """
    p = params
    if n_blocks < 2:
        raise ValueError(f"n_blocks = {n_blocks!r}: the window needs at least 2 rack segments")
    if p.rail_elements < 1 or p.segment_bays < 1:
        raise ValueError("rail_elements and segment_bays must be >= 1")
    nsb, ne = p.segment_bays, p.rail_elements
    npb = nsb * ne
    block_size = 10 * npb + 4 * nsb + 2 * nsb + 3 * (nsb + 1)
    n = n_blocks * block_size
    trk = FlexibleTrack(p, n_blocks, block_size, n, np.zeros(n), None, None, ())
    asm = _Assembly(n)
    l = p.bay / ne
    n_nodes = n_blocks * npb
    n_sl = n_blocks * nsb
    # rails: vertical (w, w'), lateral (v, v'), axial (u)
    for rail in (0, 1):
        for EI, c0, shear, rotary in ((p.rail_E * p.rail_Iy, 0, p.rail_shear_vertical,
                                       p.rail_rotary_vertical),
                                      (p.rail_E * p.rail_Iz, 2, p.rail_shear_lateral,
                                       p.rail_rotary_lateral)):
            kb, ka, mb = _beam_matrices(EI, p.rail_E * p.rail_area, p.rail_mass, l, shear,
                                        rotary)
            for e in range(n_nodes - 1):
                dofs = [trk.rail_dof(rail, e, c0), trk.rail_dof(rail, e, c0 + 1),
                        trk.rail_dof(rail, e + 1, c0), trk.rail_dof(rail, e + 1, c0 + 1)]
                asm.matrix(dofs, kb)
                asm.mass[dofs] += mb
        for e in range(n_nodes - 1):
            dofs = [trk.rail_dof(rail, e, 4), trk.rail_dof(rail, e + 1, 4)]
            asm.matrix(dofs, ka)
            asm.mass[dofs] += p.rail_mass * l / 2.0
    # rail seats, sleepers, ballast
    for s in range(n_sl):
        for rail in (0, 1):
            node = s * ne
            asm.link([trk.rail_dof(rail, node, 0), trk.sleeper_dof(s, rail)], [1, -1],
                     p.pad_k, p.pad_c)
            asm.link([trk.rail_dof(rail, node, 2), trk.sleeper_dof(s, 2)], [1, -1],
                     p.fast_ky, p.fast_cy)
            asm.link([trk.rail_dof(rail, node, 4), trk.sleeper_dof(s, 3)], [1, -1],
                     p.fast_kx, p.fast_cx)
            zb = trk.ballast_dof(s, rail)
            asm.link([trk.sleeper_dof(s, rail), zb], [1, -1], p.ballast_k, p.ballast_c)
            asm.link([zb], [1], p.subgrade_k, p.subgrade_c)
            if s + 1 < n_sl:
                asm.link([zb, trk.ballast_dof(s + 1, rail)], [1, -1], p.shear_k, p.shear_c)
            asm.mass[trk.sleeper_dof(s, rail)] += p.half_sleeper_mass
            asm.mass[zb] += p.ballast_mass
        asm.link([trk.sleeper_dof(s, 2)], [1], p.sleeper_ky, p.sleeper_cy)
        asm.link([trk.sleeper_dof(s, 3)], [1], p.sleeper_kx, p.sleeper_cx)
        asm.mass[trk.sleeper_dof(s, 2)] += 2 * p.half_sleeper_mass
        asm.mass[trk.sleeper_dof(s, 3)] += 2 * p.half_sleeper_mass
    # rack segments: one element per bay, a fastener at every node that has a sleeper
    kb, ka, mb = _beam_matrices(p.rack_E * p.rack_I, p.rack_E * p.rack_area, p.rack_mass, p.bay)
    for b in range(n_blocks):
        for j in range(nsb):
            bend = [trk.rack_dof(b, j, 1), trk.rack_dof(b, j, 2), trk.rack_dof(b, j + 1, 1),
                    trk.rack_dof(b, j + 1, 2)]
            asm.matrix(bend, kb)
            asm.mass[bend] += mb
            ax = [trk.rack_dof(b, j, 0), trk.rack_dof(b, j + 1, 0)]
            asm.matrix(ax, ka)
            asm.mass[ax] += p.rack_mass * p.bay / 2.0
        for j in range(nsb + 1):
            s = b * nsb + j
            if s >= n_sl:
                continue
            asm.link([trk.rack_dof(b, j, 1), trk.sleeper_dof(s, 0), trk.sleeper_dof(s, 1)],
                     [1.0, -0.5, -0.5], p.rack_kz, p.rack_cz)
            asm.link([trk.rack_dof(b, j, 0), trk.rack_dof(b, j, 2), trk.sleeper_dof(s, 3)],
                     [1.0, p.rack_fastener_offset, -1.0], p.rack_kx, p.rack_cx)
            # the vertical stiffness spread over the patch resists rotation (sleeper pitch in
            # the ballast is not a DOF: the patch's rotation is taken against the ground)
            arm = p.rack_fastener_length**2 / 12.0
            asm.link([trk.rack_dof(b, j, 2)], [1.0], p.rack_kz * arm, p.rack_cz * arm)
    # the last rail node of the window has no element ahead: it stays as it is (free end)
    k, c = asm.build(n)
    return replace(trk, mass=asm.mass, stiffness=k, damping=c, dof_names=_names(trk))


_STORED_MATRICES = ("stiffness", "damping")


def _stored_track_key(params: FlexibleTrackParameters, n_blocks: int) -> str:
    """The result cache's key of a window: its parameters, its length, the source of this
    module (the assembly and :meth:`FlexibleTrack.highest_frequency`) and the versions of
    NumPy and SciPy (the sparse conversion that sums the triplets, ARPACK)."""
    import scipy
    from rackdyn.meshes.provenance import code_version, stable_hash

    return stable_hash({"what": "flexible track window", "params": params,
                        "n_blocks": int(n_blocks), "code": code_version(files=(__file__,)),
                        "numpy": np.__version__, "scipy": scipy.__version__})


def stored_flexible_track(params: FlexibleTrackParameters, n_blocks: int) -> FlexibleTrack:
    """:func:`build_flexible_track` with its :meth:`~FlexibleTrack.highest_frequency`, kept in
    the result cache (rackdyn.fem.fe_cache: ``$RACKDYN_CACHE_DIR``, else ~/.cache/rackdyn).

    The window of the default case (40 segments, 3160 DOFs) took 75 ms to assemble (Python
    loops over its elements) and 25 ms for ARPACK's highest frequency in every run on the
    flexible track, a tenth of the command's fixed cost; loading the stored matrices (their
    CSR arrays and the mass vector, 0.4 MB) takes about 3 ms. The key
    (:func:`_stored_track_key`) holds every parameter, the window length, this module's source
    and NumPy's and SciPy's versions, so that any change computes the window again; the arrays
    are the built ones, so a loaded window is the built one bit for bit
    (tests/test_flexible_track.py)."""
    from rackdyn.fem import fe_cache

    key = _stored_track_key(params, n_blocks)
    hit = fe_cache.load(key)
    names = ("mass", "omega_max", *(f"{m}_{a}" for m in _STORED_MATRICES
                                     for a in ("data", "indices", "indptr")))
    if hit is not None and set(hit) == set(names):
        n = int(hit["mass"].size)
        mats = {m: sp.csr_matrix((hit[f"{m}_data"], hit[f"{m}_indices"], hit[f"{m}_indptr"]),
                                 shape=(n, n)) for m in _STORED_MATRICES}
        trk = FlexibleTrack(params, int(n_blocks), n // int(n_blocks), n, hit["mass"],
                            mats["stiffness"], mats["damping"], ())
        trk = replace(trk, dof_names=_names(trk))
        trk.__dict__["_omega_max"] = float(hit["omega_max"])  # the cached_property's value
        return trk
    trk = build_flexible_track(params, n_blocks)
    arrays = {"mass": trk.mass, "omega_max": np.array(trk.highest_frequency())}
    for m in _STORED_MATRICES:
        mat = getattr(trk, m)
        arrays.update({f"{m}_data": mat.data, f"{m}_indices": mat.indices,
                       f"{m}_indptr": mat.indptr})
    try:
        fe_cache.store(key, arrays)
    except OSError:  # a read-only or full cache costs only the next run
        pass
    return trk


def _names(trk: FlexibleTrack) -> tuple[str, ...]:
    names = [""] * trk.n_dof
    ne, nsb = trk.params.rail_elements, trk.params.segment_bays
    for rail, side in ((0, "left"), (1, "right")):
        for node in range(trk.n_blocks * nsb * ne):
            for c, comp in enumerate(RAIL_COMPONENTS):
                names[int(trk.rail_dof(rail, node, c))] = f"rail_{side}[{node}].{comp}"
    for s in range(trk.n_sleepers):
        for c, comp in enumerate(SLEEPER_COMPONENTS):
            names[int(trk.sleeper_dof(s, c))] = f"sleeper[{s}].{comp}"
        for side, name in ((0, "left"), (1, "right")):
            names[int(trk.ballast_dof(s, side))] = f"ballast_{name}[{s}].z"
    for b in range(trk.n_blocks):
        for j in range(nsb + 1):
            for c, comp in enumerate(RACK_COMPONENTS):
                names[int(trk.rack_dof(b, j, c))] = f"rack[{b}][{j}].{comp}"
    return tuple(names)


def shift_sleepers(plastic, n_shift: int, segment_bays: int) -> np.ndarray:
    """The sleepers' irreversible displacements (..., n_sleepers) after the window moved by
    ``n_shift`` rack segments: :func:`shift_state` with a block of ``segment_bays`` sleepers
    (the new sleepers start at u_p = 0, the ones left behind are dropped)."""
    return shift_state(plastic, n_shift, segment_bays)


def shift_state(arr, n_shift: int, block_size: int) -> np.ndarray:
    """The window moved forward by ``n_shift`` rack segments (back for n_shift < 0): the
    explicit state operation.

    Along the last axis (the track DOFs) the first ``n_shift`` blocks are dropped, the rest
    move back by ``n_shift`` blocks, and ``n_shift`` new blocks at the front start at 0 (the
    static state under the track's own weight, at rest). Works for q, q', q'' and any stored
    previous acceleration alike; the window origin advances by n_shift segments.
    """
    arr = np.asarray(arr)
    out = np.zeros_like(arr)
    cut = abs(n_shift) * block_size
    if cut < arr.shape[-1]:
        if n_shift >= 0:
            out[..., : arr.shape[-1] - cut] = arr[..., cut:]
        else:  # the window moved back (a vehicle running downhill): new blocks at the rear
            out[..., cut:] = arr[..., : arr.shape[-1] - cut]
    return out
