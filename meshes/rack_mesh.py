"""All-hexahedral mesh of the supported rack segment (replaces the study's ABAQUS C3D8R model).

Frame and geometry (SI, m)
--------------------------
The track frame of :mod:`rackdyn.meshes.geometry`: ``x`` along the rack from 0 to ``teeth * p``
(uphill positive), ``y`` up with ``y = 0`` the working pitch line, ``z`` across the face
width from 0 to ``b``. Rack tooth ``k`` (0 .. teeth-1) is centred at ``x = (k + 1/2) p``: a
straight-flanked trapezoid from the root line ``y = rack_root_y`` to the tip line
``y = rack_tip_y`` with half-thickness :func:`~rackdyn.meshes.geometry.rack_half_thickness`,
standing
on a solid bar of height ``rack_base_height`` down to ``y = rack_bottom_y``. The segment ends
``x = 0`` and ``x = teeth * p`` are in the middle of a tooth space. The root corners are
sharp (no fillet): the section is exactly the trapezoids plus the bar, as in the analytical
rack-tooth model of docs/theory/stiffness.md (a reentrant corner meshes fine with quadrilaterals).

Flanks: the DRIVE flank of tooth ``k`` is its ``+x``-facing flank (the one the driving pinion
loads when it climbs towards ``+x``; it crosses ``y = 0`` at ``x_k = (k + 1/2) p + w0``, see
:mod:`rackdyn.meshes.geometry`), the COAST flank faces ``-x``.

Physical groups
---------------
``volume``; ``drive_flank_<k>``, ``coast_flank_<k>`` for k = 0 .. teeth-1; ``support_<j>``:
the bottom patch of length ``case.supports.patch_length`` centred on support ``j`` (clipped to
the segment at its ends); ``bottom``: the rest of the bottom face, between the patches (the
whole bottom face is ``bottom`` plus all ``support_<j>``); ``ends``: the two end faces
``x = 0`` and ``x = teeth * p``. Tips and root lands are in no group.

Mesh size
---------
One size ``h`` (m) scales everything: ``h`` at the drive flanks of the refined teeth,
growing to ``TOOTH_FACTOR h`` across those teeth and to ``BODY_FACTOR h`` in the bar far
from them; unrefined teeth (with ``refine_bay``) get ``COARSE_TOOTH_FACTOR h``; z layers are
``Z_FACTOR h`` thick. Halving ``h`` multiplies the cell count by about 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshio
import numpy as np

from .case import Case
from .geometry import PinionRackGeometry, pinion_rack_geometry, rack_half_thickness
from .hexcheck import MeshError, check_size, gmsh_errors
from .mesh_io import build_extruded_mesh, gmsh_session, threshold_field

__all__ = [
    "build_rack_mesh",
    "rack_outline",
    "support_patches",
    "bay_teeth",
    "z_layers",
    "RackOutline",
    "FLANK_BAND",
    "GROWTH_DISTANCE",
    "TOOTH_FACTOR",
    "COARSE_TOOTH_FACTOR",
    "BODY_FACTOR",
    "Z_FACTOR",
    "MAX_ESTIMATED_CELLS",
]

#: Distance from a refined drive flank (in modules) within which the size is ``h``.
FLANK_BAND = 0.25
#: Distance from a refined drive flank (in modules) over which the size grows to the body size.
GROWTH_DISTANCE = 2.5
#: Size across the refined teeth (tips, coast flanks), in units of ``h``.
TOOTH_FACTOR = 1.5
#: Size in the teeth that are not refined (``refine_bay``), in units of ``h``.
COARSE_TOOTH_FACTOR = 2.5
#: Largest size, in the bar far from the refined teeth, in units of ``h``.
BODY_FACTOR = 4.0
#: Thickness of a z layer, in units of ``h``.
Z_FACTOR = 2.0
#: Refuse sizes whose estimated cell count exceeds this.
MAX_ESTIMATED_CELLS = 3_000_000


@dataclass(frozen=True)
class RackOutline:
    """Corner points of the rack section (track frame, m).

    Attributes
    ----------
    teeth : (k, 4, 2) -- per tooth: coast root, coast tip, drive tip, drive root corners
    bottom_x : (q,) -- x of the bottom-face break points, from 0 to the segment length
        (segment ends and support-patch ends)
    length, root_y, tip_y, bottom_y : m
    """

    teeth: np.ndarray
    bottom_x: np.ndarray
    length: float
    root_y: float
    tip_y: float
    bottom_y: float


def support_patches(geo: PinionRackGeometry) -> np.ndarray:
    """Support patches ``(x_start, x_end)`` (m), one row per support, clipped to the segment."""
    half = 0.5 * geo.support_patch_length
    s = np.asarray(geo.support_positions, dtype=float)
    return np.column_stack([np.clip(s - half, 0.0, geo.rack_length),
                            np.clip(s + half, 0.0, geo.rack_length)])


def rack_outline(geo: PinionRackGeometry) -> RackOutline:
    """The section's corner points: tooth trapezoids, root and tip lines, bottom breaks."""
    p = geo.pitch
    depth = geo.rack_tip_y - geo.rack_root_y
    w_root = float(rack_half_thickness(geo, 0.0))
    w_tip = float(rack_half_thickness(geo, depth))
    xc = (np.arange(geo.rack_teeth) + 0.5) * p
    yr, yt = geo.rack_root_y, geo.rack_tip_y
    teeth = np.stack([
        np.column_stack([xc - w_root, np.full_like(xc, yr)]),
        np.column_stack([xc - w_tip, np.full_like(xc, yt)]),
        np.column_stack([xc + w_tip, np.full_like(xc, yt)]),
        np.column_stack([xc + w_root, np.full_like(xc, yr)]),
    ], axis=1)
    breaks = np.concatenate([[0.0, geo.rack_length], support_patches(geo).ravel()])
    breaks = np.unique(np.round(breaks, 12))
    return RackOutline(teeth, breaks, geo.rack_length, yr, yt, geo.rack_bottom_y)


def bay_teeth(geo: PinionRackGeometry, bay: int) -> np.ndarray:
    """Rack teeth refined for support bay ``bay``: those centred between supports ``bay`` and
    ``bay + 1``, plus the next tooth on each side (where the segment has one)."""
    s = np.asarray(geo.support_positions, dtype=float)
    if not (0 <= int(bay) < len(s) - 1) or int(bay) != bay:
        raise MeshError(f"refine_bay = {bay!r}: must be a support bay index 0 .. {len(s) - 2} "
                        f"(bay j lies between supports j and j+1)")
    xc = (np.arange(geo.rack_teeth) + 0.5) * geo.pitch
    inside = np.nonzero((xc >= s[bay] - 1e-12) & (xc <= s[bay + 1] + 1e-12))[0]
    if len(inside) == 0:
        raise MeshError(f"refine_bay = {bay}: no rack tooth lies between the supports")
    lo, hi = max(inside[0] - 1, 0), min(inside[-1] + 1, geo.rack_teeth - 1)
    return np.arange(lo, hi + 1)


def z_layers(face_width: float, size: float) -> int:
    """Number of hexahedron layers across the face width: about ``b / (Z_FACTOR h)``, >= 2."""
    return max(2, math.ceil(face_width / (Z_FACTOR * size) - 1e-9))


def _largest_size(geo: PinionRackGeometry) -> float:
    return 0.5 * geo.rack_tip_thickness


def _estimated_cells(geo: PinionRackGeometry, size: float) -> float:
    """Upper estimate of the hexahedron count (section area / (1.5 h)^2 x layers)."""
    depth = geo.rack_tip_y - geo.rack_root_y
    tooth = 0.5 * (geo.rack_tip_thickness + 2 * float(rack_half_thickness(geo, 0.0))) * depth
    area = geo.rack_length * geo.rack_base_height + geo.rack_teeth * tooth
    return area / (1.5 * size) ** 2 * z_layers(geo.face_width, size)


def build_rack_mesh(case: Case, size: float | None = None, refine_bay: int | None = None,
                    *, verbose: bool = False) -> meshio.Mesh:
    """All-hexahedral mesh of the supported rack segment.

    Parameters
    ----------
    case : the case (geometry from :func:`~rackdyn.meshes.geometry.pinion_rack_geometry`)
    size : m, optional -- element size at the refined drive flanks (default
        ``case.stiffness.fe_mesh_size``); every other size in the model is a fixed multiple
    refine_bay : int, optional -- refine only the teeth of support bay ``refine_bay`` (between
        supports ``refine_bay`` and ``refine_bay + 1``) and the next tooth on each side; the
        other teeth and the bar far from them stay coarse. None refines all teeth.
    verbose : print gmsh's log

    Returns
    -------
    meshio.Mesh -- points in m, one ``hexahedron`` block, one outward ``quad`` block per
    boundary group, named cell_sets (see :mod:`rackdyn.meshes.mesh_io` and the module docstring).

    Raises
    ------
    MeshError
        for a bad size (not positive, larger than half the rack tip thickness, or so small the
        model would exceed :data:`MAX_ESTIMATED_CELLS`), a bad ``refine_bay``, or a gmsh
        failure.
    """
    geo = pinion_rack_geometry(case)
    h = check_size(case.stiffness.fe_mesh_size if size is None else size,
                   _largest_size(geo), "the rack tooth")
    if _estimated_cells(geo, h) > MAX_ESTIMATED_CELLS:
        raise MeshError(
            f"mesh size {h * 1e3:g} mm is too small for the rack segment: about "
            f"{_estimated_cells(geo, h):,.0f} cells (limit {MAX_ESTIMATED_CELLS:,}); use a "
            f"larger size or refine_bay"
        )
    refined = (np.arange(geo.rack_teeth) if refine_bay is None
               else bay_teeth(geo, refine_bay))
    outline = rack_outline(geo)
    with gmsh_errors("rack section", h), gmsh_session("rack", verbose) as gmsh:
        surface, groups, tooth_curves = _section(gmsh, outline, geo)
        _size_field(gmsh, groups, tooth_curves, refined, geo.module, h)
        return build_extruded_mesh(gmsh, surface, groups, geo.face_width,
                                   z_layers(geo.face_width, h))


def _section(gmsh, outline: RackOutline, geo: PinionRackGeometry):
    """Define the section (counter-clockwise loop) in the geo kernel.

    Returns the surface tag, the named curve groups and, per tooth, its curves.
    """
    g = gmsh.model.geo
    x_patch = support_patches(geo)
    bx = outline.bottom_x
    bottom_pts = [g.addPoint(x, outline.bottom_y, 0.0) for x in bx]
    bottom = [g.addLine(a, b) for a, b in zip(bottom_pts[:-1], bottom_pts[1:], strict=True)]
    top_right = g.addPoint(outline.length, outline.root_y, 0.0)
    right = g.addLine(bottom_pts[-1], top_right)
    curves = list(bottom) + [right]
    groups: dict[str, list[int]] = {}
    tooth_curves: list[list[int]] = [[] for _ in range(len(outline.teeth))]
    prev = top_right
    for k in range(len(outline.teeth) - 1, -1, -1):  # right to left along the top
        c_root, c_tip, d_tip, d_root = (g.addPoint(x, y, 0.0) for x, y in outline.teeth[k])
        land = g.addLine(prev, d_root)
        drive = g.addLine(d_root, d_tip)
        tip = g.addLine(d_tip, c_tip)
        coast = g.addLine(c_tip, c_root)
        curves += [land, drive, tip, coast]
        groups[f"drive_flank_{k}"] = [drive]
        groups[f"coast_flank_{k}"] = [coast]
        tooth_curves[k] = [drive, tip, coast]
        prev = c_root
    top_left = g.addPoint(0.0, outline.root_y, 0.0)
    curves += [g.addLine(prev, top_left), g.addLine(top_left, bottom_pts[0])]
    groups["ends"] = [right, curves[-1]]
    mids = 0.5 * (bx[:-1] + bx[1:])
    owner = [np.nonzero((x_patch[:, 0] <= m) & (m <= x_patch[:, 1]))[0] for m in mids]
    for j in range(len(x_patch)):
        groups[f"support_{j}"] = [c for c, o in zip(bottom, owner, strict=True) if j in o]
    groups["bottom"] = [c for c, o in zip(bottom, owner, strict=True) if len(o) == 0]
    groups = {k: v for k, v in groups.items() if v}
    loop = g.addCurveLoop(curves)
    surface = g.addPlaneSurface([loop])
    g.synchronize()
    return surface, dict(sorted(groups.items(), key=lambda kv: _group_order(kv[0]))), \
        tooth_curves


def _group_order(name: str):
    stem, _, num = name.rpartition("_")
    return (stem, int(num)) if num.lstrip("-").isdigit() else (name, 0)


def _size_field(gmsh, groups, tooth_curves, refined, module: float, h: float) -> None:
    """Background size: ``h`` at refined drive flanks, graded to ``BODY_FACTOR h``."""
    f = gmsh.model.mesh.field
    fields = []
    drive = [groups[f"drive_flank_{k}"][0] for k in refined]
    fields.append(threshold_field(f, drive, h, BODY_FACTOR * h, FLANK_BAND * module,
                             GROWTH_DISTANCE * module))
    teeth = [c for k in refined for c in tooth_curves[k]]
    fields.append(threshold_field(f, teeth, TOOTH_FACTOR * h, BODY_FACTOR * h, 0.0,
                             GROWTH_DISTANCE * module))
    others = sorted(set(range(len(tooth_curves))) - set(int(k) for k in refined))
    if others:
        coarse = [c for k in others for c in tooth_curves[k]]
        fields.append(threshold_field(f, coarse, COARSE_TOOTH_FACTOR * h, BODY_FACTOR * h, 0.0,
                                 GROWTH_DISTANCE * module))
    fmin = f.add("Min")
    f.setNumbers(fmin, "FieldsList", fields)
    f.setAsBackgroundMesh(fmin)
