"""Pinion-rack geometry: involute pinion with profile shift, straight-flanked rack, path of
contact, contact ratio, undercut and interference, and the contact point of every tooth pair
as a function of the rack position of the pinion.

Coordinates and conventions (all SI: m, rad)
--------------------------------------------
* Track frame: ``x`` along the rack (uphill positive), ``y`` up. The rack's *working pitch
  line* (the line the pinion reference circle rolls on) is ``y = 0``; the pinion centre is at
  ``(X, r)``. With a pinion profile shift ``x_shift`` the rack datum line lies at
  ``y = -x_shift m`` (the shift moves the rack away from the pinion centre).
* The pinion drives uphill: its loaded flanks push the rack flanks that face ``+x``. The
  line of action passes through the pitch point ``(X, 0)`` with unit direction
  ``n = (cos a, sin a)``; a point on it is ``(X, 0) + s n``. ``s > 0`` lies on the pinion-root /
  rack-tip side, ``s < 0`` on the pinion-tip / rack-root side. The tangent point of the pinion
  base circle is at ``s = r sin a``.
* Rack tooth ``k`` (``k = 0 .. teeth-1`` on the segment, any integer beyond it) is centred at
  ``(k + 1/2) p``; its loaded flank crosses ``y = 0`` at ``x_k = (k + 1/2) p + w0`` with
  ``w0 = p/4 - x_shift m tan a``. Its contact lies at ``s = (x_k - X) cos a`` (so ``ds/dX =
  -cos a``: a pair enters at the top of the path, ``s_start``, and leaves at ``s_end``).

Sources: ISO 21771 (cylindrical gear geometry), Niemann/Winter "Maschinenelemente II"
(undercut limit z_min = 2 h_a*/sin^2 a, limit shift x_min = h_a* - z sin^2 a / 2), Litvin &
Fuentes "Gear Geometry and Applied Theory" (generation of the root by the rack cutter).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from .errors import CaseError

if TYPE_CHECKING:  # only for annotations: case.py imports this module
    from .case import Case

__all__ = [
    "PinionRackGeometry",
    "ContactState",
    "ActiveProfile",
    "CONTACT_PATHS",
    "active_profile",
    "cutter_tip_round",
    "fillet_curve",
    "pinion_form_point",
    "pinion_rack_geometry",
    "check_gear_geometry",
    "contact_states",
    "pinion_contact_radius",
    "involute",
    "pinion_half_angle",
    "generated_tooth_profile",
    "rack_half_thickness",
    "geometry_summary",
    "GEOMETRY_TOLERANCE",
    "combined_contact",
]

#: Tolerance (m) of the geometry checks that compare lengths (a support against the segment
#: end, the face width against the sum of the lamella thicknesses): 0.1 mm. Rounding stays
#: well below it (a module written to three decimals, +-0.0005 mm, moves the end of a
#: 25-tooth segment by at most 25 pi 0.0005 = 0.039 mm; 120 mm written as module_mm = 38.197
#: ends a 25-tooth segment 0.015 mm short of 3 m), and it is below what a rack is made and
#: laid to: the joint gap between bars is millimetres ([track] rack_joint_gap_mm, 3 mm by
#: default) and ISO 1328-1:2013 allows a cumulative pitch deviation
#: F_p = (0.3 m + 1.25 sqrt(d) + 7) sqrt(2)^(A - 5) um = 70 um to a module-32 gear of
#: d = 700 mm even in its fine class A = 6 (the standard's formula as recalled).
GEOMETRY_TOLERANCE = 1.0e-4


def involute(alpha):
    """Involute function inv(a) = tan a - a (a in rad)."""
    return np.tan(alpha) - alpha


@dataclass(frozen=True)
class PinionRackGeometry:
    """Derived geometry of the pinion-rack pair (SI units: m, rad).

    Attributes
    ----------
    module, pressure_angle, face_width : m, rad, m
    pitch, base_pitch : m -- p = pi m, p_b = p cos a
    teeth : pinion tooth count z
    profile_shift : x (-)
    pitch_radius, base_radius, tip_radius, root_radius, bore_radius : m
    addendum, dedendum : m -- h_a = h_a* m, h_f = (h_a* + c*) m (pinion and rack)
    rack_tip_y, rack_datum_y, rack_root_y, rack_bottom_y : m -- heights in the track frame
    reference_tooth_thickness : m -- pinion s = m (pi/2 + 2 x tan a)
    base_half_angle : rad -- psi_b = s / (2 r) + inv a
    tip_thickness : m -- pinion chordal... arc thickness at the tip circle
    rack_tip_thickness : m
    s_base_tangent : m -- LOA coordinate of the base-circle tangent point (r sin a)
    s_rack_tip : m -- LOA coordinate where the rack tip line crosses it
    s_start, s_end : m -- the path of contact used (s_start > 0 > s_end)
    contact_ratio : transverse contact ratio used (s_start - s_end) / p_b
    contact_ratio_full_addendum : with the whole rack addendum
    undercut : True if the rack cutter undercuts the pinion
    interference : True if the rack tip passes the interference (base tangent) point
    min_shift_no_undercut : x that just removes the undercut
    limited : True if the path of contact is cut short of the rack tip line (at the pinion's
        form circle, or at the base-tangent point with ``contact_path = "limit_at_base_tangent"``)
    form_radius : m -- pinion form circle r_F (lowest point of the involute, from the cutter)
    s_pinion_form : m -- LOA coordinate of the form circle, r sin a - sqrt(r_F^2 - r_b^2)
    s_rack_root : m -- LOA coordinate of the lower end of the rack's straight flank
    start_reason, end_reason : what limits the path of contact at each end (plain words)
    rack_length : m -- teeth * p
    support_positions : m -- along the rack segment
    notes : plain-language findings (undercut, interference, resolution)
    """

    module: float
    pressure_angle: float
    face_width: float
    pitch: float
    base_pitch: float
    teeth: int
    profile_shift: float
    helix_angle: float
    pitch_radius: float
    base_radius: float
    tip_radius: float
    root_radius: float
    bore_radius: float
    addendum: float
    dedendum: float
    cutter_tip_radius: float
    rack_tip_y: float
    rack_datum_y: float
    rack_root_y: float
    rack_bottom_y: float
    reference_tooth_thickness: float
    base_half_angle: float
    tip_thickness: float
    rack_tip_thickness: float
    rack_flank_offset: float
    s_base_tangent: float
    s_rack_tip: float
    s_pinion_tip: float
    s_start: float
    s_end: float
    contact_ratio: float
    contact_ratio_full_addendum: float
    undercut: bool
    interference: bool
    min_shift_no_undercut: float
    limited: bool
    rack_teeth: int
    rack_length: float
    rack_base_height: float
    support_positions: np.ndarray = field(repr=False)
    support_patch_length: float = 0.0
    notes: tuple[str, ...] = ()
    form_radius: float = math.nan
    s_pinion_form: float = math.nan
    s_rack_root: float = math.nan
    start_reason: str = ""
    end_reason: str = ""
    rack_system: str = "strub"
    lamella_thickness: tuple[float, ...] = ()
    lamella_offsets: tuple[float, ...] = (0.0,)

    @property
    def lamellae(self) -> int:
        """Number of lamellae (plates with their own pinion disc) of the rack."""
        return len(self.lamella_offsets)

    @property
    def max_pairs(self) -> int:
        """Largest number of tooth pairs that can be in contact at once."""
        return int(math.floor(self.contact_ratio + 1e-12)) + 1

    @property
    def tooth_depth(self) -> float:
        """Rack tooth height from root to tip (m)."""
        return self.rack_tip_y - self.rack_root_y


CONTACT_PATHS = ("form_circle", "limit_at_base_tangent", "full_addendum")
"""Accepted values of ``[gear] contact_path`` (see :func:`active_profile`)."""


def pinion_rack_geometry(case: Case) -> PinionRackGeometry:
    """Compute the geometry of the case's pinion-rack pair.

    The pinion tip radius is ``r + (h_a* + x) m``, the root radius ``r + (x - h_a* - c*) m``
    (generated by the mating rack profile used as cutter). The path of contact is the active
    profile of :func:`active_profile` (by default: from the pinion's form circle or the
    rack's usable tip, whichever the pair reaches last, to the pinion tip circle or the lower
    end of the rack flank).

    The geometry depends only on the case's [gear], [rack] and [supports] sections (frozen,
    hashable): it is computed once per distinct triple and shared (a run asked for it ten
    times in its set-up, 2 ms each).
    """
    return _geometry(case.gear, case.rack, case.supports)


@functools.lru_cache(maxsize=64)
def _geometry(g, rk, sup) -> PinionRackGeometry:
    """:func:`pinion_rack_geometry` of the sections [gear] ``g``, [rack] ``rk`` and
    [supports] ``sup``."""
    m, a, z, x = g.module, g.pressure_angle, g.pinion_teeth, g.profile_shift_coefficient
    ha, hf = g.addendum_coefficient * m, (g.addendum_coefficient + g.clearance_coefficient) * m
    p = math.pi * m
    pb = p * math.cos(a)
    r = z * m / 2.0
    rb = r * math.cos(a)
    ra = r + ha + x * m
    rf = r + x * m - hf
    s_ref = m * (math.pi / 2.0 + 2.0 * x * math.tan(a))
    psi_b = s_ref / (2.0 * r) + float(involute(a))
    alpha_a = math.acos(min(1.0, rb / ra))
    tip_thickness = 2.0 * ra * (psi_b - float(involute(alpha_a)))
    rack_tip_y = ha - x * m
    rack_root_y = -x * m - hf
    s_bt = r * math.sin(a)
    s_rack_tip = rack_tip_y / math.sin(a)
    s_pinion_tip = -(math.sqrt(max(ra**2 - rb**2, 0.0)) - rb * math.tan(a))
    supports = sup.first_support + sup.spacing * np.arange(sup.count)
    # the radii and the cutter first: the form circle needs them; the path follows from it
    supports = np.array(supports, dtype=float)
    supports.flags.writeable = False  # shared by every caller (the geometry is cached)
    base = PinionRackGeometry(
        module=m, pressure_angle=a, face_width=g.face_width, pitch=p, base_pitch=pb, teeth=z,
        profile_shift=x, helix_angle=g.helix_angle, pitch_radius=r, base_radius=rb,
        tip_radius=ra, root_radius=rf, bore_radius=g.pinion_bore_radius, addendum=ha,
        dedendum=hf, cutter_tip_radius=g.cutter_tip_radius_coefficient * m,
        rack_tip_y=rack_tip_y, rack_datum_y=-x * m, rack_root_y=rack_root_y,
        rack_bottom_y=rack_root_y - rk.base_height, reference_tooth_thickness=s_ref,
        base_half_angle=psi_b, tip_thickness=tip_thickness,
        rack_tip_thickness=p / 2.0 - 2.0 * ha * math.tan(a),
        rack_flank_offset=p / 4.0 - x * m * math.tan(a), s_base_tangent=s_bt,
        s_rack_tip=s_rack_tip, s_pinion_tip=s_pinion_tip, s_start=s_rack_tip,
        s_end=s_pinion_tip, contact_ratio=math.nan, contact_ratio_full_addendum=math.nan,
        undercut=False, interference=False, min_shift_no_undercut=math.nan, limited=False,
        rack_teeth=rk.teeth, rack_length=rk.teeth * p, rack_base_height=rk.base_height,
        support_positions=supports, support_patch_length=sup.patch_length,
        rack_system=rk.system, lamella_thickness=tuple(rk.lamella_thickness),
        lamella_offsets=tuple(j * rk.lamella_stagger * p for j in range(rk.lamellae)),
    )
    act = active_profile(base, g.contact_path)
    eps = (act.s_start - act.s_end) / pb
    eps_full = (s_rack_tip - s_pinion_tip) / pb
    interference = s_rack_tip > s_bt + 1e-12
    undercut = (g.addendum_coefficient - x) * m > r * math.sin(a) ** 2 + 1e-12
    x_min = g.addendum_coefficient - z * math.sin(a) ** 2 / 2.0
    notes = []
    if undercut:
        notes.append(
            f"UNDERCUT: with z = {z} teeth at {math.degrees(a):g} deg and profile shift x = {x:g},"
            f" the rack cutter undercuts the pinion root (no undercut needs z >= "
            f"{2 * g.addendum_coefficient / math.sin(a) ** 2:.1f} or x >= {x_min:.3f})."
        )
    if interference:
        notes.append(
            f"INTERFERENCE: the rack addendum reaches {rack_tip_y * 1e3:.2f} mm above the pitch "
            f"line, past the interference point at r sin^2(a) = {r * math.sin(a) ** 2 * 1e3:.2f} "
            f"mm; the rack tip would meet the pinion below its base circle."
        )
    if (undercut or interference) and g.contact_path == "form_circle":
        notes.append(
            f"RESOLUTION: the path of contact starts at the pinion's form circle r_F = "
            f"{act.form_radius * 1e3:.2f} mm (contact_path = 'form_circle'), "
            f"{(s_bt - act.s_pinion_form) * 1e3:.1f} mm before the base-tangent point: below "
            f"r_F the flank is the trochoid cut by the cutter tip, not an involute, and carries "
            f"no conjugate contact. Contact ratio {eps:.3f} instead of {eps_full:.3f} for the "
            f"full rack addendum; the rack tip above {act.s_start * math.sin(a) * 1e3:.2f} mm "
            f"carries no load."
        )
    elif interference and g.contact_path == "limit_at_base_tangent":
        notes.append(
            f"RESOLUTION: the path of contact is limited at the tangent point of the pinion "
            f"base circle (contact_path = 'limit_at_base_tangent'): contact ratio "
            f"{eps:.3f} instead of {eps_full:.3f} for the full rack addendum. WARNING: the "
            f"pinion's involute starts at its form circle r_F = {act.form_radius * 1e3:.2f} mm"
            f", so the last {(s_bt - act.s_pinion_form) * 1e3:.1f} mm of this path run on the "
            f"undercut trochoid (contact_path = 'form_circle' is the physical limit)."
        )
    elif interference:
        notes.append(
            f"WARNING: contact_path = 'full_addendum' keeps the whole rack addendum "
            f"(contact ratio {eps_full:.3f}) although it passes the interference point; "
            f"this is only physical with a profile shift x >= {x_min:.3f}."
        )
    return replace(
        base, s_start=act.s_start, s_end=act.s_end, contact_ratio=eps,
        contact_ratio_full_addendum=eps_full, undercut=undercut, interference=interference,
        min_shift_no_undercut=x_min, limited=act.s_start < s_rack_tip - 1e-12,
        notes=tuple(notes), form_radius=act.form_radius, s_pinion_form=act.s_pinion_form,
        s_rack_root=act.s_rack_root, start_reason=act.start_reason, end_reason=act.end_reason,
    )


@dataclass(frozen=True)
class ActiveProfile:
    """Where active (conjugate) contact starts and ends along the line of action (m).

    Attributes
    ----------
    s_start, s_end : m -- the path of contact used (pair enters at s_start, leaves at s_end)
    form_radius : m -- pinion form circle r_F (from the generating cutter)
    s_pinion_form : m -- LOA coordinate of r_F (pinion-root end of the pinion's involute)
    s_rack_usable_tip : m -- LOA coordinate where the rack's straight flank meets its tip
        round (the rack tip line for a sharp rack tooth)
    s_pinion_tip : m -- LOA coordinate of the pinion tip circle
    s_rack_root : m -- LOA coordinate of the lower end of the rack's straight flank
    start_reason, end_reason : str -- which limit is active at each end
    """

    s_start: float
    s_end: float
    form_radius: float
    s_pinion_form: float
    s_rack_usable_tip: float
    s_pinion_tip: float
    s_rack_root: float
    start_reason: str
    end_reason: str


def active_profile(geo: PinionRackGeometry, contact_path: str = "form_circle",
                   rack_tip_round: float = 0.0) -> ActiveProfile:
    """Start and end of active contact from the form and tip circles of both bodies.

    A pair touches only where both flanks are conjugate profiles: the pinion's involute runs
    from its form circle r_F (:func:`pinion_form_point`) to its tip circle, the rack's
    straight flank from its root line to where its tip round (radius ``rack_tip_round``, m;
    0 for the sharp rack tooth that :mod:`rackdyn.meshes.rack_mesh` and the analytical
    trapezoid model) begins, at height ``h_a - rho (1 - sin a)`` above the working pitch
    line. On the line of action (coordinate s, pitch point s = 0, base-tangent point
    s = r sin a) the pinion radius is sqrt(r_b^2 + (r sin a - s)^2) and the rack height
    s sin a, so (ISO 21771; Litvin & Fuentes ch. 10):

        s_start = min(r sin a - sqrt(r_F^2 - r_b^2), y_rack_usable_tip / sin a)
        s_end   = max(-(sqrt(r_a^2 - r_b^2) - r_b tan a), y_rack_root / sin a)

    ``contact_path``: ``"form_circle"`` (default, the physical limit), or the two earlier
    conventions kept as options: ``"limit_at_base_tangent"`` (start at min(rack tip, base-
    tangent point), which runs into the undercut where r_F > r_b) and ``"full_addendum"``
    (start at the rack tip line).
    """
    if contact_path not in CONTACT_PATHS:
        raise ValueError(f"contact_path = {contact_path!r}: must be one of {CONTACT_PATHS}")
    if not rack_tip_round >= 0.0:
        raise ValueError(f"rack_tip_round = {rack_tip_round!r} m: must be >= 0")
    a = geo.pressure_angle
    sa = math.sin(a)
    _, r_form, _ = pinion_form_point(geo)
    s_form = geo.s_base_tangent - math.sqrt(max(r_form**2 - geo.base_radius**2, 0.0))
    s_rack_usable = (geo.rack_tip_y - rack_tip_round * (1.0 - sa)) / sa
    s_rack_root = geo.rack_root_y / sa
    mm = 1e3
    if contact_path == "form_circle":
        if s_form <= s_rack_usable:
            s_start = s_form
            why = (f"the pinion's form circle r_F = {r_form * mm:.2f} mm (the involute starts "
                   f"there; below it the cutter tip generated the fillet/trochoid)")
        else:
            s_start = s_rack_usable
            why = ("the rack tip line" if rack_tip_round == 0.0 else
                   "the start of the rack's tip round") + " (end of the rack's straight flank)"
    elif contact_path == "limit_at_base_tangent":
        s_start = min(geo.s_rack_tip, geo.s_base_tangent)
        why = ("the base-tangent point of the pinion (contact_path = 'limit_at_base_tangent')"
               if geo.s_base_tangent < geo.s_rack_tip else "the rack tip line")
    else:
        s_start = geo.s_rack_tip
        why = "the rack tip line (contact_path = 'full_addendum')"
    if geo.s_pinion_tip >= s_rack_root:
        s_end, why_end = geo.s_pinion_tip, "the pinion tip circle"
    else:
        s_end, why_end = s_rack_root, "the rack root line (lower end of the rack flank)"
    return ActiveProfile(s_start, s_end, r_form, s_form, s_rack_usable, geo.s_pinion_tip,
                         s_rack_root, why, why_end)


def cutter_tip_round(geo: PinionRackGeometry) -> tuple[float, float, float]:
    """Tip round of the generating rack cutter: centre ``(u_c, v_c)`` and radius rho_fP (m).

    Cutter frame of :func:`generated_tooth_profile` (``u`` along the datum, ``v`` depth below
    it): the round touches the tip line ``v = h_fP`` and the straight flank
    ``u = p/4 + v tan a``.
    """
    a, rho = geo.pressure_angle, geo.cutter_tip_radius
    vc = geo.dedendum - rho
    uc = geo.pitch / 4.0 + vc * math.tan(a) + rho / math.cos(a)
    return uc, vc, rho


def fillet_curve(geo: PinionRackGeometry, phi) -> tuple[np.ndarray, np.ndarray]:
    """Points generated by the cutter's tip round at roll angles ``phi`` (rad).

    The round (centre ``C``, radius ``rho``) touches the tooth where the common normal
    passes through the pitch point ``I = (r phi, x m)`` of the rolling motion:
    ``P = C + rho (C - I) / |C - I|`` in the cutter frame, turned into the pinion frame as in
    :func:`generated_tooth_profile` (Litvin & Fuentes, ch. 10). Valid between
    ``phi0 = u_c / r`` (root circle) and the roll angle where the normal turns into the
    straight flank's.

    Returns
    -------
    (radius, half_angle) -- arrays like ``phi`` (m, rad)
    """
    phi = np.asarray(phi, dtype=float)
    r, xm = geo.pitch_radius, geo.profile_shift * geo.module
    uc, vc, rho = cutter_tip_round(geo)
    du, dv = uc - r * phi, vc - xm
    dist = np.hypot(du, dv)
    pu = uc + rho * du / dist
    pv = vc + rho * dv / dist
    u, y = pu - r * phi, r + xm - pv
    c, s = np.cos(phi), np.sin(phi)
    x_t, y_t = c * u + s * y, -s * u + c * y
    return np.hypot(x_t, y_t), np.arctan2(x_t, y_t)


def pinion_form_point(geo: PinionRackGeometry) -> tuple[float, float, bool]:
    """Form point of the generated pinion tooth: ``(roll angle phi_F, form radius r_F, undercut)``.

    Where the cutter's tip round generates the fillet (its centre below the rolling line,
    v_c > x m), r_F is where the fillet crosses the involute above the base circle
    (undercut), or else where the round's envelope joins the involute tangentially (roll
    angle ``(u_c + (v_c - x m) / tan a) / r``). With the round above the rolling line the
    straight cutter flank generates the involute down to its tangent point with the round,
    depth v_t = v_c + rho sin a, i.e. s_F = (v_t - x m) / sin a on the line of action and
    r_F = sqrt(r_b^2 + (r sin a - s_F)^2); phi_F is then NaN.
    """
    from .roots import bisect

    uc, vc, rho = cutter_tip_round(geo)
    a, r, rb = geo.pressure_angle, geo.pitch_radius, geo.base_radius
    xm = geo.profile_shift * geo.module
    if vc <= xm:
        s_f = (vc + rho * math.sin(a) - xm) / math.sin(a)
        return math.nan, math.hypot(rb, geo.s_base_tangent - s_f), False
    phi0, phi1 = uc / r, (uc + (vc - xm) / math.tan(a)) / r

    def gap(phi):
        rad, psi = fillet_curve(geo, phi)
        return psi - pinion_half_angle(geo, np.maximum(rad, rb))

    phi = np.linspace(phi0, phi1, 4001)
    rad, _ = fillet_curve(geo, phi)
    g = gap(phi)
    cross = np.nonzero((rad[1:] >= rb) & (g[:-1] < 0.0) & (g[1:] >= 0.0))[0]
    if len(cross):
        i = cross[0]
        phi_f = bisect(lambda v: float(gap(v)), phi[i], phi[i + 1], xtol=1e-14,
                       what="the fillet-involute gap")
        return float(phi_f), float(fillet_curve(geo, phi_f)[0]), True
    return float(phi1), float(fillet_curve(geo, phi1)[0]), False


def check_gear_geometry(case: Case) -> PinionRackGeometry:
    """Refuse geometry that cannot work; return the geometry otherwise.

    Raises :class:`~rackdyn.meshes.case.CaseError` for a pointed pinion tooth, a rack tooth with no
    tip, a root circle inside the bore, a contact ratio below 1 (the next pair would not
    engage before the last one leaves), or a pinion too small to carry its teeth.
    """
    geo = pinion_rack_geometry(case)
    g = case.gear
    z = g.pinion_teeth
    if geo.tip_thickness <= 0.0:
        raise CaseError(
            f"[gear] pinion_teeth = {z}, profile_shift_coefficient = "
            f"{g.profile_shift_coefficient:g}: the pinion tooth is pointed (tip thickness "
            f"{geo.tip_thickness * 1e3:.2f} mm); use more teeth, a smaller profile shift or a "
            f"smaller addendum_coefficient"
        )
    if geo.rack_tip_thickness <= 0.0:
        raise CaseError(
            f"[gear] addendum_coefficient = {g.addendum_coefficient:g}: the rack tooth is "
            f"pointed at {math.degrees(g.pressure_angle):g} deg (tip thickness "
            f"{geo.rack_tip_thickness * 1e3:.2f} mm)"
        )
    if geo.root_radius <= geo.bore_radius + 0.5 * geo.module:
        raise CaseError(
            f"[gear] pinion_bore_radius_mm = {geo.bore_radius * 1e3:g}: the rim below the root "
            f"circle (root radius {geo.root_radius * 1e3:.1f} mm) must be at least half a "
            f"module ({0.5 * geo.module * 1e3:.1f} mm) thick"
        )
    if geo.s_start <= 0.0 or geo.s_end >= 0.0:
        raise CaseError(
            f"[gear] the path of contact does not pass through the pitch point "
            f"(s_start {geo.s_start * 1e3:.1f} mm, s_end {geo.s_end * 1e3:.1f} mm)"
        )
    if geo.contact_ratio < 1.0:
        raise CaseError(
            f"[gear] contact ratio {geo.contact_ratio:.3f} is below 1 for pinion_teeth = {z}, "
            f"addendum_coefficient = {g.addendum_coefficient:g}, pressure_angle_deg = "
            f"{math.degrees(g.pressure_angle):g}: the next tooth pair would not engage before "
            f"the last one leaves; use more teeth, a larger addendum or a profile shift"
        )
    return geo


@dataclass(frozen=True)
class ContactState:
    """Contact of every tooth pair that can be loaded, for an array of pinion positions.

    All arrays have shape ``(n_positions, n_pairs)``; pair columns are ordered by rack tooth
    index (the pair that entered first comes first). Inactive entries (``active == False``)
    hold the geometry the pair would have, extrapolated along the line of action.

    Attributes
    ----------
    position : (n,) m -- pinion centre position X along the rack
    tooth : int -- rack tooth index k
    s : m -- contact coordinate along the line of action (from the pitch point)
    active : bool -- the pair is on the path of contact
    contact_x : m -- track-frame x of the contact point (on the rack flank)
    contact_y : m -- track-frame y of the contact point
    rack_height : m -- contact height above the rack root line
    pinion_radius : m -- distance from the pinion centre to the contact point
    """

    position: np.ndarray
    tooth: np.ndarray
    s: np.ndarray
    active: np.ndarray
    contact_x: np.ndarray
    contact_y: np.ndarray
    rack_height: np.ndarray
    pinion_radius: np.ndarray

    @property
    def pairs_in_contact(self) -> np.ndarray:
        """Number of loaded pairs at each position."""
        return self.active.sum(axis=1)


def contact_states(geo: PinionRackGeometry, positions) -> ContactState:
    """Contact points of all pairs for pinion centre positions ``positions`` (m), vectorised.

    A rack flank ``k`` is in contact when ``s_end <= (x_k - X) cos a <= s_start``.
    """
    X = np.atleast_1d(np.asarray(positions, dtype=float))
    if not np.all(np.isfinite(X)):
        raise ValueError("positions must be finite numbers (m)")
    a, p = geo.pressure_angle, geo.pitch
    ca = math.cos(a)
    # Smallest tooth index whose flank is still on the path (s <= s_start):
    # x_k = (k + 1/2) p + w0 <= X + s_start / cos a.
    w0 = geo.rack_flank_offset
    k_max = np.floor((X + geo.s_start / ca - w0) / p - 0.5).astype(int)
    n_pairs = geo.max_pairs
    k = k_max[:, None] - np.arange(n_pairs)[None, :]
    k = k[:, ::-1]
    xk = (k + 0.5) * p + w0
    s = (xk - X[:, None]) * ca
    tol = 1e-12
    active = (s <= geo.s_start + tol) & (s >= geo.s_end - tol)
    cx = X[:, None] + s * ca
    cy = s * math.sin(a)
    rack_h = cy - geo.rack_root_y
    return ContactState(X, k, s, active, cx, cy, rack_h, pinion_contact_radius(geo, s))


def pinion_contact_radius(geo: PinionRackGeometry, s):
    """Distance (m) from the pinion centre to the line-of-action point at ``s`` (m).

    rho = sqrt(r_b^2 + (r sin a - s)^2): the base-tangent point is at s = r sin a.
    """
    return np.sqrt(geo.base_radius**2 + (geo.s_base_tangent - np.asarray(s, float)) ** 2)


def pinion_half_angle(geo: PinionRackGeometry, radius):
    """Half-angle (rad) of the involute pinion tooth at ``radius`` (m), radius >= r_b.

    psi(rho) = psi_b - inv(a_rho), cos a_rho = r_b / rho (ISO 21771).
    """
    rho = np.asarray(radius, dtype=float)
    alpha = np.arccos(np.clip(geo.base_radius / rho, -1.0, 1.0))
    return geo.base_half_angle - involute(alpha)


def rack_half_thickness(geo: PinionRackGeometry, height):
    """Rack tooth half-thickness (m) at ``height`` (m) above the rack root line.

    Straight flanks: h(y) = p/4 + (h_f - y) tan a, with h_f the datum height above the root.
    """
    y = np.asarray(height, dtype=float)
    return geo.pitch / 4.0 + (geo.dedendum - y) * math.tan(geo.pressure_angle)


def _cutter_boundary(geo: PinionRackGeometry, n: int = 400) -> np.ndarray:
    """Boundary of one generating-rack tooth (the one right of the space centred at u = 0).

    Cutter frame: ``u`` along the datum line, ``v`` depth below the datum toward the pinion
    centre. Straight flank ``u = p/4 + v tan a`` from the datum down to the tip round of
    radius rho_fP, then the tip line ``v = h_fP``. Returns (m, 2) points (u, v).
    """
    a, p, hf = geo.pressure_angle, geo.pitch, geo.dedendum
    ta = math.tan(a)
    uc, vc, rho = cutter_tip_round(geo)
    v_tan = vc + rho * math.sin(a)  # flank/round tangent point depth
    v_flank = np.linspace(-geo.addendum, v_tan, n)
    flank = np.column_stack([p / 4.0 + v_flank * ta, v_flank])
    ang = np.linspace(math.pi + a, 1.5 * math.pi, n // 2)  # round from flank to tip line
    # direction from centre to boundary: flank normal (-cos a, sin a) ... tip (0, 1) in (u, v)
    t = np.linspace(0.0, 1.0, n // 2)
    start = math.atan2(math.sin(a), -math.cos(a))
    stop = math.pi / 2.0
    theta = start + (stop - start) * t
    del ang
    rnd = np.column_stack([uc + rho * np.cos(theta), vc + rho * np.sin(theta)])
    u_end = p / 2.0
    tip = np.column_stack([np.linspace(uc, u_end, n // 4), np.full(n // 4, hf)])
    return np.vstack([flank, rnd, tip])


def generated_tooth_profile(geo: PinionRackGeometry, n_radii: int = 1000,
                            n_roll: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Half-angle of the pinion tooth as generated by the rack cutter, from root to tip.

    The rack cutter (the mating rack profile with tip round rho_fP) rolls on the reference
    circle; the tooth is what no cutter position removes (Litvin & Fuentes, ch. 10). Returns
    ``(radius, half_angle)``: for each radius from the root to the tip circle, the polar
    half-angle of the tooth (rad), measured from its centreline. Where the cutter undercuts,
    the half-angle falls below the involute value; above the form circle it equals
    :func:`pinion_half_angle`.
    """
    r, xm = geo.pitch_radius, geo.profile_shift * geo.module
    bnd = _cutter_boundary(geo)
    span = 2.5 * geo.pitch / r
    phi = np.linspace(-span, span, n_roll)
    u = bnd[None, :, 0] - r * phi[:, None]
    yv = r + xm - bnd[None, :, 1]
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    # rotate by -phi into the pinion frame (tooth centreline along +y at phi = 0)
    X = c * u + s * yv
    Y = -s * u + c * yv
    rad = np.hypot(X, Y).ravel()
    ang = np.arctan2(X, Y).ravel()
    radii = np.linspace(geo.root_radius, geo.tip_radius, n_radii)
    dr = radii[1] - radii[0]
    idx = np.rint((rad - radii[0]) / dr).astype(int)
    keep = (idx >= 0) & (idx < n_radii) & (ang > -0.05)
    half = np.full(n_radii, np.inf)
    np.minimum.at(half, idx[keep], ang[keep])
    # cap by the involute where the cutter samples are sparse (never thicker than the involute)
    inv_half = np.where(radii >= geo.base_radius,
                        pinion_half_angle(geo, np.maximum(radii, geo.base_radius)), np.inf)
    return radii, np.minimum(half, inv_half)


def combined_contact(geo: PinionRackGeometry, samples: int = 2000) -> tuple[float, int, int]:
    """Contact of all lamellae together: ``(combined contact ratio, fewest, most pairs)``.

    Every lamella has the same profile, so its contact ratio is ``eps_alpha``; the combined
    contact ratio is the mean number of pairs in contact over all discs, ``lamellae x
    eps_alpha`` (the transverse ratios add as the discs carry the load side by side). The
    fewest and most pairs in contact at once are counted from the lamellae's contacts over
    one pitch (``samples`` positions): staggered lamellae keep at least one pair engaged.
    """
    X = np.arange(samples) * geo.pitch / samples
    pairs = sum(contact_states(geo, X - o).pairs_in_contact for o in geo.lamella_offsets)
    return geo.lamellae * geo.contact_ratio, int(pairs.min()), int(pairs.max())


def geometry_summary(geo: PinionRackGeometry) -> str:
    """Plain-text summary of radii, path of contact, contact ratio and checks."""
    mm = 1e3
    lines = [
        "Pinion-rack geometry",
        f"  module                 {geo.module * mm:9.3f} mm   (pitch p = {geo.pitch * mm:.2f} mm,"
        f" base pitch p_b = {geo.base_pitch * mm:.2f} mm)",
        f"  pressure angle         {math.degrees(geo.pressure_angle):9.3f} deg",
        f"  face width             {geo.face_width * mm:9.3f} mm",
        f"  pinion teeth           {geo.teeth:9d}      profile shift x = {geo.profile_shift:g}",
        f"  pitch radius           {geo.pitch_radius * mm:9.3f} mm",
        f"  base radius            {geo.base_radius * mm:9.3f} mm",
        f"  tip radius             {geo.tip_radius * mm:9.3f} mm",
        f"  root radius            {geo.root_radius * mm:9.3f} mm"
        f"   ({'below' if geo.root_radius < geo.base_radius else 'above'} the base circle)",
        f"  bore radius            {geo.bore_radius * mm:9.3f} mm",
        f"  tooth thickness (ref.) {geo.reference_tooth_thickness * mm:9.3f} mm,"
        f" at tip {geo.tip_thickness * mm:.3f} mm",
        f"  addendum / dedendum    {geo.addendum * mm:9.3f} / {geo.dedendum * mm:.3f} mm",
        f"  rack: {geo.rack_teeth} teeth, {geo.rack_length * mm:.1f} mm long, "
        + ("a ladder (the rungs between two channels, no bar below the root line)"
           if geo.rack_system == "riggenbach" else f"base {geo.rack_base_height * mm:.1f} mm")
        + f", tip thickness {geo.rack_tip_thickness * mm:.2f} mm",
        f"  supports at            {', '.join(f'{s * mm:.0f}' for s in geo.support_positions)}"
        " mm",
        "Path of contact (along the line of action, from the pitch point)",
        f"  rack tip line at       {geo.s_rack_tip * mm:9.3f} mm",
        f"  base tangent point at  {geo.s_base_tangent * mm:9.3f} mm",
        f"  pinion tip circle at   {geo.s_pinion_tip * mm:9.3f} mm",
        f"  pinion form circle     {geo.form_radius * mm:9.3f} mm"
        f"   (on the line of action at {geo.s_pinion_form * mm:.3f} mm)",
        f"  used: {geo.s_start * mm:.3f} to {geo.s_end * mm:.3f} mm "
        f"(length {(geo.s_start - geo.s_end) * mm:.3f} mm)",
        f"  starts at              {geo.start_reason}",
        f"  ends at                {geo.end_reason}",
        f"  contact ratio          {geo.contact_ratio:9.4f}"
        f"   (full rack addendum: {geo.contact_ratio_full_addendum:.4f})",
        f"  pairs in contact       {geo.max_pairs - 1} or {geo.max_pairs}",
        *_lamella_lines(geo),
        "Checks",
        f"  undercut               {'yes' if geo.undercut else 'no'}"
        f"   (x needed to avoid it: {geo.min_shift_no_undercut:.3f})",
        f"  interference           {'yes' if geo.interference else 'no'}",
    ]
    lines.extend("  " + note for note in geo.notes)
    return "\n".join(lines)


def _lamella_lines(geo: PinionRackGeometry) -> list[str]:
    """The rack system block of :func:`geometry_summary`: each lamella and the combined contact."""
    mm = 1e3
    eps, lo, hi = combined_contact(geo)
    lines = [f"Rack system {geo.rack_system!r}: {geo.lamellae} lamella(e)"]
    for j, (t, o) in enumerate(zip(geo.lamella_thickness, geo.lamella_offsets, strict=True)):
        lines.append(f"  lamella {j}: {t * mm:7.2f} mm thick, teeth offset {o * mm:7.3f} mm"
                     f" ({o / geo.pitch:.4f} p), contact ratio {geo.contact_ratio:.4f}")
    lines.append(f"  combined contact ratio {eps:9.4f}   (pairs in contact, all lamellae: "
                 f"{lo} to {hi})")
    return lines
