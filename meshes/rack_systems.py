"""Rack systems: the presets of ``[rack] system`` and the lamellae of a staggered (Abt) rack.

A rack is modelled as ``lamellae`` plates side by side (``1 .. 3``), each with the case's tooth
profile, its own thickness ``t_j`` (``[rack] lamella_thickness_mm``) and its teeth offset by
``j s p`` along the rack (``s``: ``[rack] lamella_stagger_pitch``, a fraction of the pitch p;
``j = 0 .. lamellae - 1``). Each lamella meshes its own pinion disc of its width; the discs sit on
one shaft (:mod:`rackdyn.fem.load_sharing`). A single-bar rack (Strub, Von Roll) is one lamella
of the full face width: ``[gear] face_width_mm`` is always the sum of the lamella thicknesses.

Presets (file values, units of the key names; sources in ``docs/theory/rack_systems.md``)
----------------------------------------------------------------------------------------
``system = NAME`` fills every key of :data:`PRESETS` ``[NAME]`` that the case file does not
give itself (so a file may choose a system and change a single key of it); keys the preset
leaves out keep the default case's value. A rack system is named by its pitch, so presets give
``pitch_mm`` (Strub: the study's ``module_mm = 31.831``, unchanged bit for bit).

* ``strub``: the study's rack (default): teeth milled into a broad-foot rail, p = 100 mm
  (module 31.831 mm), 14 deg, h_a* = 0.9, c* = 0.166, 60 mm wide, 60 mm of bar below the root
  line, 24 teeth (2.4 m). All from the study.
* ``riggenbach``: ladder rack. Two channels ("]-förmige Wangen aus Walzstahl", flanges
  outward) stand on the sleepers; rolled bars of trapezoidal section, the rungs ("Sprossen",
  "Stege"), pass through trapezoidal holes in the channels' webs and are riveted (today
  welded), so that they cannot twist (Museumsverein Appenzeller Bahnen, "Zahnstangen, die
  Kletterseile der Bahnen"; Verkehrshaus der Schweiz, collection object VHS-109.1; the
  channels open outward: Wiener Zeitung, "Zähneknirschend den Berg hinauf"). The rung's
  section is the tooth: flat flanks, involute pinion teeth (startbilder.de rack-system
  gallery). Pitch and flank as Strub: one pinion serves both where both are laid
  (Appenzell: "Teilung und Höhenlage beider Zahnstangen identisch", same gallery), so
  p = 100 mm, 14 deg, h_a* 0.9, c* 0.166 (derived from that fact). Typical (no public
  dimension found): the rung's section is the tooth trapezoid from the rack root line to
  its tip line (62.6 mm deep; nothing below: the ladder is open between the rungs); the
  clear width between the webs ``rung_span_mm`` = 100 mm (the 60 mm pinion face and 20 mm
  of lateral play on each side); the cheeks are UPN 140 channels (DIN 1026-1: h 140, b 60,
  web 7, flange 10 mm), the rungs' tips under their top flanges. See :class:`LadderGeometry`
  for the derived heights and the idealised channel section.
* ``von_roll``: one flat lamella of a thickness chosen per line ("variable Lamellendicke"),
  built from the 1960s to replace Riggenbach and Strub racks and run by their pinions
  (Museumsverein Appenzeller Bahnen): p = 100 mm and the Strub flank (derived from running the
  same pinions); 60 mm thick (typical: the Strub width, so the same pinion face bears), 60 mm
  below the root (typical).
* ``abt``: two (or three) lamellae offset by p/2 (or p/3) (Abt 1882; Museumsverein Appenzeller
  Bahnen: "in der Laengsachse um eine halbe Teilung versetzt"), p = 120 mm (Gornergrat: 9,339 m
  x 2 lamellae / 0.120 m = 155,650 teeth, derived; the operator quotes about 155,000), lamella
  25 mm thick (Furka mountain line, original 1925 track: "Zahnlamelle 25 mm: 36 kg/m",
  dfb-rollmaterial.ch). Tooth coefficients and pressure angle as the study's rack (typical);
  20 teeth = 2.4 m bars (typical: bars are 2.1-3.6 m, Gornergrat 2.1 m originally, 2.64 m
  today). Bar below the root line, derived from the Furka mass: A = 36 kg/m / 7850 kg/m^3 =
  4.586e-3 m^2, over 25 mm a solid height of 183.4 mm; the teeth (depth (2 h_a* + c*) m =
  1.966 x 38.197 = 75.10 mm) fill 1/2 + c* tan(a) / pi = 0.5132 of their depth (a trapezoid
  p/2 thick at the datum), so the bar is 183.4 - 0.5132 x 75.10 = 144.9 mm -> 145 mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .geometry import PinionRackGeometry, pinion_rack_geometry

if TYPE_CHECKING:  # only for annotations: case.py imports this module
    from .case import Case

__all__ = ["RACK_SYSTEMS", "PRESETS", "RackPreset", "preset_values", "lamella_offsets",
           "LamellaCase", "lamella_case", "lamella_cases", "check_stiffness_model",
           "MAX_LAMELLAE", "LADDER_KEYS", "LadderGeometry", "ladder_geometry", "is_ladder",
           "check_ladder"]

#: Values of ``[rack] system``.
RACK_SYSTEMS = ("strub", "riggenbach", "von_roll", "abt")

#: Most lamellae a rack may have (Abt: two, or three on the steepest lines, e.g. the MRS line).
MAX_LAMELLAE = 3


@dataclass(frozen=True)
class RackPreset:
    """File values of one rack system (units of the key names).

    ``lamellae``: the allowed lamella counts (the first is the preset's own);
    ``stagger_per_lamella``: True if the stagger is 1 / lamellae (Abt), else 0.
    """

    gear: dict[str, Any]
    rack: dict[str, Any]
    lamellae: tuple[int, ...]
    lamella_thickness_mm: float
    stagger_per_lamella: bool


PRESETS: dict[str, RackPreset] = {
    "strub": RackPreset(
        gear={"module_mm": 31.831, "pressure_angle_deg": 14.0, "addendum_coefficient": 0.9,
              "clearance_coefficient": 0.166},
        rack={"teeth": 24, "base_height_mm": 60.0},
        lamellae=(1,), lamella_thickness_mm=60.0, stagger_per_lamella=False),
    "riggenbach": RackPreset(
        gear={"pitch_mm": 100.0, "pressure_angle_deg": 14.0, "addendum_coefficient": 0.9,
              "clearance_coefficient": 0.166},
        rack={"teeth": 24, "base_height_mm": 60.0, "rung_span_mm": 100.0,
              "cheek_height_mm": 140.0, "cheek_flange_width_mm": 60.0,
              "cheek_web_thickness_mm": 7.0, "cheek_flange_thickness_mm": 10.0},
        lamellae=(1,), lamella_thickness_mm=60.0, stagger_per_lamella=False),
    "von_roll": RackPreset(
        gear={"pitch_mm": 100.0, "pressure_angle_deg": 14.0, "addendum_coefficient": 0.9,
              "clearance_coefficient": 0.166},
        rack={"teeth": 24, "base_height_mm": 60.0},
        lamellae=(1,), lamella_thickness_mm=60.0, stagger_per_lamella=False),
    "abt": RackPreset(
        gear={"pitch_mm": 120.0, "pressure_angle_deg": 14.0, "addendum_coefficient": 0.9,
              "clearance_coefficient": 0.166},
        rack={"teeth": 20, "base_height_mm": 145.0},
        lamellae=(2, 1, 3), lamella_thickness_mm=25.0, stagger_per_lamella=True),
}


def preset_values(system: str, lamellae: int | None = None) -> dict[str, dict[str, Any]]:
    """File values (``{"gear": {...}, "rack": {...}}``) of ``system`` with ``lamellae`` lamellae
    (default: the preset's own count): tooth data, bar, lamella thicknesses and stagger."""
    pre = PRESETS[system]
    n = pre.lamellae[0] if lamellae is None else int(lamellae)
    rack = dict(pre.rack)
    rack["lamellae"] = n
    rack["lamella_thickness_mm"] = [pre.lamella_thickness_mm] * n
    rack["lamella_stagger_pitch"] = 1.0 / n if (pre.stagger_per_lamella and n > 1) else 0.0
    return {"gear": dict(pre.gear), "rack": rack}


def lamella_offsets(case: Case) -> tuple[float, ...]:
    """Offset (m) of each lamella's teeth along the rack: ``j s p`` for lamella ``j``."""
    p = math.pi * case.gear.module
    return tuple(j * case.rack.lamella_stagger * p for j in range(case.rack.lamellae))


@dataclass(frozen=True)
class LamellaCase:
    """One lamella and its pinion disc as a single-bar case, in the lamella's own frame.

    Attributes
    ----------
    index : lamella j (0 = the lamella whose teeth the case's geometry places)
    case : the single-lamella case: face width and bar width ``t_j``, the case's supports,
        positions measured from this lamella's segment start
    offset : m -- track x of the lamella's segment start (its frame is x' = x - offset; a
        pinion at track position X is at X - offset on it); its teeth are offset by o_j
    first_support_index : index, among the case's supports, of this lamella's first support
        (support bay b of the case is this lamella's bay b - first_support_index)
    """

    index: int
    case: Case
    offset: float
    first_support_index: int

    def local_bay(self, bay: int) -> int:
        """This lamella's index of the case's support bay ``bay``."""
        return int(bay) - self.first_support_index


def lamella_case(case: Case, index: int) -> LamellaCase:
    """Lamella ``index`` of the case's rack as a one-lamella case (see :class:`LamellaCase`).

    Lamella j's teeth are the case's shifted by o_j = j s p along the rack; the supports stay
    where they are (on the sleepers), so the lamellae differ in where their teeth stand over
    the supports. Each lamella's bar carries all of the case's supports, as lamella 0's does:
    it starts ``q_j p - o_j`` before the first support (q_j = ceil(o_j / p), the teeth it gains
    there) and ends o_j beyond the last (``teeth + q_j`` teeth), its ends in tooth spaces like
    every segment's. So a bar's ends stay within a pitch of a support: the stagger moves the
    joints, it does not leave a bar overhanging a bay. In the lamella's frame (x' = x - e_j
    with e_j = o_j - q_j p, :attr:`LamellaCase.offset`) its first support is at q_j p - o_j.
    """
    n = case.rack.lamellae
    if not 0 <= int(index) < n:
        raise ValueError(f"lamella index {index!r}: must be 0 .. {n - 1} ([rack] lamellae = {n})")
    j = int(index)
    o = lamella_offsets(case)[j]
    p = math.pi * case.gear.module
    q = math.ceil(o / p - 1e-9)
    start = o - q * p  # track x of the lamella's segment start (<= 0)
    sup = case.supports
    thickness = case.rack.lamella_thickness[j]
    rack = {"lamellae": 1, "lamella_thickness": (thickness,), "lamella_stagger": 0.0,
            "disc_torsional_stiffness": math.inf, "teeth": case.rack.teeth + q}
    one = case.replace_sections({
        "rack": rack, "gear": {"face_width": thickness},
        "supports": {"first_support": sup.first_support - start}})
    return LamellaCase(j, one, start, 0)


def lamella_cases(case: Case) -> tuple[LamellaCase, ...]:
    """Every lamella of the case (:func:`lamella_case`)."""
    return tuple(lamella_case(case, j) for j in range(case.rack.lamellae))


#: ``[rack]`` keys of the ladder rack (``system = "riggenbach"``; the other systems ignore
#: them), in the units of their names.
LADDER_KEYS = ("rung_span_mm", "cheek_height_mm", "cheek_flange_width_mm",
               "cheek_web_thickness_mm", "cheek_flange_thickness_mm")


def is_ladder(case: Case) -> bool:
    """True for a Riggenbach ladder rack (rungs between two channels)."""
    return case.rack.system == "riggenbach"


@dataclass(frozen=True)
class LadderGeometry:
    """The Riggenbach ladder rack in the track frame (m; x along the rack, y up from the working
    pitch line, z across, the pinion face on ``0 <= z <= face_width``).

    Rung k (k = 0 .. teeth - 1) is the rack tooth k of :mod:`rackdyn.meshes.geometry`: centred at
    ``x = (k + 1/2) p``, its section the tooth trapezoid from ``rung_root_y`` (the rack root
    line: nothing below it, the ladder is open between the rungs) to ``rung_tip_y``. It spans
    the clear width ``rung_span`` between the inner faces of the cheeks' webs, centred on the
    pinion face: ``rung_z0 <= z <= rung_z0 + rung_span`` with ``rung_z0 = (b - w) / 2 < 0``, and
    passes through the webs (``web_thickness`` thick). The cheeks are channels with their webs
    vertical and their flanges pointing outward (``flange_width`` is the channel's width b,
    web included: a flange stands ``b - t_w`` out of the web); the rungs' tips lie
    under the top flanges, so the cheek top is ``rung_tip_y + flange_thickness`` and its
    bottom ``cheek_height`` lower; the bottom flanges sit on the supports.

    The channel is idealised as three rectangles (no flange taper or root radius), as the FE
    model meshes it. Per cheek (about its horizontal centroidal axis, at mid-height):
    ``A = h t_w + 2 (b_f - t_w) t_f``, ``I = t_w h^3 / 12 + 2 [(b_f - t_w) t_f^3 / 12 +
    (b_f - t_w) t_f (h - t_f)^2 / 4]``, shear area parallel to the web
    ``A_v = A - 2 b_f t_f + t_w t_f`` (EN 1993-1-1:2005, 6.2.6(3), rolled channels, without the
    root radius). UPN 140 (h 140, b 60, t_w 7, t_f 10 mm): A = 20.40 cm^2 (DIN 1026-1 table:
    20.4), I = 608.8 cm^4 (table, with the flange taper and radii: 605), A_v = 9.10 cm^2.
    """

    face_width: float
    rung_span: float
    rung_root_y: float
    rung_tip_y: float
    cheek_height: float
    flange_width: float
    web_thickness: float
    flange_thickness: float

    @property
    def rung_z0(self) -> float:
        """z of the first web's inner face (m): the rung span centred on the pinion face."""
        return 0.5 * (self.face_width - self.rung_span)

    @property
    def rung_depth(self) -> float:
        """Height of the rung section (m), root to tip."""
        return self.rung_tip_y - self.rung_root_y

    @property
    def cheek_top_y(self) -> float:
        """Top face of the cheeks (m): the rung tips lie under the top flanges."""
        return self.rung_tip_y + self.flange_thickness

    @property
    def cheek_bottom_y(self) -> float:
        """Bottom face of the cheeks (m), on the supports."""
        return self.cheek_top_y - self.cheek_height

    @property
    def cheek_axis_y(self) -> float:
        """The cheeks' centroidal axis (m): mid-height, the channel being symmetric about it."""
        return self.cheek_top_y - 0.5 * self.cheek_height

    @property
    def cheek_area(self) -> float:
        """Section area of one cheek (m^2), see the class docstring."""
        h, tw, tf, bf = (self.cheek_height, self.web_thickness, self.flange_thickness,
                         self.flange_width)
        return h * tw + 2.0 * (bf - tw) * tf

    @property
    def cheek_inertia(self) -> float:
        """Second moment of one cheek about its horizontal centroidal axis (m^4)."""
        h, tw, tf, bf = (self.cheek_height, self.web_thickness, self.flange_thickness,
                         self.flange_width)
        flange = (bf - tw) * tf
        return tw * h**3 / 12.0 + 2.0 * (flange * tf**2 / 12.0 + flange * (h - tf) ** 2 / 4.0)

    @property
    def cheek_shear_area(self) -> float:
        """Shear area of one cheek for a load parallel to its web (m^2), EN 1993-1-1 6.2.6(3)."""
        return (self.cheek_area - 2.0 * self.flange_width * self.flange_thickness
                + self.web_thickness * self.flange_thickness)


def ladder_geometry(case: Case, geo: PinionRackGeometry | None = None) -> LadderGeometry:
    """The ladder of the case's ``[rack]`` keys (:data:`LADDER_KEYS`) and tooth profile."""
    geo = geo or pinion_rack_geometry(case)
    rk = case.rack
    return LadderGeometry(
        face_width=geo.face_width, rung_span=rk.rung_span, rung_root_y=geo.rack_root_y,
        rung_tip_y=geo.rack_tip_y, cheek_height=rk.cheek_height,
        flange_width=rk.cheek_flange_width, web_thickness=rk.cheek_web_thickness,
        flange_thickness=rk.cheek_flange_thickness)


def check_ladder(case: Case) -> None:
    """Cross-field checks of a ladder rack (raises ``CaseError`` naming the keys).

    * the pinion face fits between the cheeks: ``rung_span_mm > [gear] face_width_mm``;
    * the rung fits in the web between the flanges:
      ``cheek_height_mm >= tooth depth + 2 cheek_flange_thickness_mm``;
    * the flanges stand out of the web: ``cheek_flange_width_mm > cheek_web_thickness_mm``.
    """
    from .errors import CaseError

    lad, mm = ladder_geometry(case), 1e3
    if lad.rung_span <= lad.face_width:
        raise CaseError(
            f"[rack] rung_span_mm = {lad.rung_span * mm:g} must exceed [gear] face_width_mm = "
            f"{lad.face_width * mm:g}: the pinion runs between the ladder's cheeks")
    need = lad.rung_depth + 2.0 * lad.flange_thickness
    if lad.cheek_height < need - 1e-12:
        raise CaseError(
            f"[rack] cheek_height_mm = {lad.cheek_height * mm:g} is too low to hold the rungs: "
            f"allowed: >= {need * mm:.2f} (the tooth depth {lad.rung_depth * mm:.2f} mm plus "
            f"two flanges of cheek_flange_thickness_mm = {lad.flange_thickness * mm:g})")
    if lad.flange_width <= lad.web_thickness:
        raise CaseError(
            f"[rack] cheek_flange_width_mm = {lad.flange_width * mm:g} must exceed "
            f"cheek_web_thickness_mm = {lad.web_thickness * mm:g} (a channel's flanges stand "
            "out of its web)")


def check_stiffness_model(case: Case) -> None:
    """Refuse a case the stiffness methods do not model (raises ``CaseError``).

    Several lamellae on elastic supports: the lamellae share each chair (support), so its
    spring couples them; the per-lamella models hold each lamella on its own supports.
    (The ladder rack, ``system = "riggenbach"``, is modelled: :mod:`rackdyn.fem.ladder`,
    :mod:`rackdyn.meshes.ladder_mesh`.)
    """
    from .errors import CaseError

    sup = case.supports
    if case.rack.lamellae > 1 and not (math.isinf(sup.vertical_stiffness)
                                       and math.isinf(sup.longitudinal_stiffness)):
        raise CaseError(
            f"[supports] vertical_stiffness_MN_per_m = {sup.vertical_stiffness / 1e6:g}, "
            f"longitudinal_stiffness_MN_per_m = {sup.longitudinal_stiffness / 1e6:g}: elastic "
            f"supports are not allowed with [rack] lamellae = {case.rack.lamellae} (the "
            "lamellae share each support's spring, which the per-lamella models do not "
            "couple); allowed: inf (rigid), or lamellae = 1"
        )
