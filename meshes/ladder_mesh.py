"""All-hexahedral mesh of the Riggenbach ladder rack: rungs between two cheeks on the supports.

Frame and geometry (SI, m)
--------------------------
The track frame of :mod:`rackdyn.meshes.geometry` (``x`` along the rack, ``y`` up from the
working pitch line, ``z`` across, the pinion face on ``0 <= z <= b``) and the ladder of
:class:`rackdyn.meshes.rack_systems.LadderGeometry`. Rung k is the rack tooth k of
:mod:`rackdyn.meshes.rack_mesh` (centred at ``x = (k + 1/2) p``, the straight-flanked
trapezoid from the root line to the tip line, sharp corners), spanning the clear width
between the cheeks' webs, ``z0 <= z <= z0 + w`` (``z0 = (b - w) / 2``), and passing through
the webs. Each cheek is a channel, web vertical, flanges outward, its section idealised as
three rectangles: the web ``t_w`` thick over the cheek's whole height, the two flanges
``t_f`` thick standing ``b_f - t_w`` out of it; the rung tips lie under the top flanges.

Construction
------------
Every part is a prism along z of a region of one plane section, the cheek's side view
(``0 <= x <= teeth p``, from the cheek bottom to its top), divided into: the bottom flange
strip, the top flange strip, the rungs and the rest of the web. That section is meshed once
with quadrilaterals (gmsh, the regions sharing their boundary curves, so the mesh is
conforming across them), and the ladder is the stack of z slabs

    flange | web | rung span (split at z = 0 and z = b) | web | flange

each slab sweeping the regions present in it (flanges: the flange strips; webs: every
region, the rungs passing through; span: the rungs), one hexahedron per quadrilateral and
layer. Slabs share the nodes of their common plane, so the hexahedra conform everywhere.
The stack is symmetric about the pinion face's mid-plane, so the FE method solves it on its
half (:mod:`rackdyn.fem.mirror_symmetry`).

Physical groups
---------------
``volume``; ``support_<j>``: the cheeks' bottom faces (flange and web slabs) within the
patch of support j; ``bottom``: the rest of the cheeks' bottom faces; ``drive_flank_<k>``:
rung k's drive (+x-facing) flank between the webs. The segment ends ``x = 0`` and
``x = teeth p`` lie in the middle of a tooth space, as the bar's.

Mesh size
---------
As :mod:`rackdyn.meshes.rack_mesh`: ``h`` at the drive flanks of the refined rungs, growing to
``TOOTH_FACTOR h`` across them, ``COARSE_TOOTH_FACTOR h`` on the other rungs and
``BODY_FACTOR h`` in the cheeks far from them; z layers about ``Z_FACTOR h`` thick in the
span, ``WEB_LAYERS`` through a web, ``Z_FACTOR BODY_FACTOR h / 2`` in a flange.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshio
import numpy as np

from .case import Case
from .geometry import PinionRackGeometry, pinion_rack_geometry, rack_half_thickness
from .hexcheck import MeshError, check_size, gmsh_errors
from .mesh_io import (
    _outward,
    _signed_areas,
    all_quads,
    gmsh_session,
    mesh_all_quad,
    quad_scaled_jacobians,
    threshold_field,
)
from .rack_mesh import (
    BODY_FACTOR,
    COARSE_TOOTH_FACTOR,
    FLANK_BAND,
    GROWTH_DISTANCE,
    TOOTH_FACTOR,
    Z_FACTOR,
    bay_teeth,
    support_patches,
    z_layers,
)
from .rack_systems import LadderGeometry, ladder_geometry

__all__ = ["build_ladder_mesh", "LadderSection", "ladder_slabs", "WEB_LAYERS",
           "FLANGE_LAYER_FACTOR", "SIDE_LAYER_FACTOR", "MAX_ESTIMATED_CELLS"]

#: Hexahedron layers through a web (quadratic elements: one layer carries its plate bending).
#: Measured on the default ladder at 6 mm (the rack's mean pair compliance over a bay):
#: 2 layers +0.14 %, 3 layers (and the flanges and span sides twice as fine) +0.22 %, at 1.25
#: and 1.8 times the dofs.
WEB_LAYERS = 1
#: Thickness of a z layer in a flange and between a web and the pinion face, in units of h.
FLANGE_LAYER_FACTOR = 0.5 * Z_FACTOR * BODY_FACTOR
SIDE_LAYER_FACTOR = Z_FACTOR
#: Refuse sizes whose estimated cell count exceeds this.
MAX_ESTIMATED_CELLS = 3_000_000

_REGIONS = ("flange_bottom", "flange_top", "web", "rungs")


@dataclass(frozen=True)
class LadderSection:
    """The meshed side view: quadrilaterals of each region and the named boundary segments.

    Attributes
    ----------
    points : (n, 2) m -- node coordinates (x, y)
    quads : region name -> (q, 4) counter-clockwise quadrilaterals ("flange_bottom",
        "flange_top", "web", "rungs")
    lines : group name -> (l, 2) boundary segments ("support_<j>", "bottom",
        "drive_flank_<k>")
    algorithm : how the all-quad mesh was obtained
    """

    points: np.ndarray
    quads: dict
    lines: dict
    algorithm: str

    @property
    def min_quality(self) -> float:
        """Smallest corner sine over all quadrilaterals (1 = rectangles)."""
        return float(min(quad_scaled_jacobians(self.points, q).min()
                         for q in self.quads.values() if len(q)))


def ladder_slabs(lad: LadderGeometry, size: float) -> list[tuple[float, float, int, tuple]]:
    """The z slabs of the ladder: ``(z_start, z_end, layers, regions)`` from one outer flange
    tip to the other, symmetric about z = b / 2."""
    z0, b = lad.rung_z0, lad.face_width
    tw, out = lad.web_thickness, lad.flange_width - lad.web_thickness
    flange = max(2, math.ceil(out / (FLANGE_LAYER_FACTOR * size) - 1e-9))
    side = max(1, math.ceil(-z0 / (SIDE_LAYER_FACTOR * size) - 1e-9))
    span = z_layers(b, size)
    flanges = ("flange_bottom", "flange_top")
    left = [(z0 - tw - out, z0 - tw, flange, flanges), (z0 - tw, z0, WEB_LAYERS, _REGIONS),
            (z0, 0.0, side, ("rungs",))]
    right = [(b - hi, b - lo, n, reg) for lo, hi, n, reg in reversed(left)]
    return left + [(0.0, b, span, ("rungs",))] + right


def _largest_size(geo: PinionRackGeometry) -> float:
    return 0.5 * geo.rack_tip_thickness


def _estimated_cells(geo: PinionRackGeometry, lad: LadderGeometry, size: float) -> float:
    """Upper estimate of the hexahedron count (region area / (1.5 h)^2 x layers)."""
    depth = lad.rung_depth
    rung = 0.5 * (geo.rack_tip_thickness + 2 * float(rack_half_thickness(geo, 0.0))) * depth
    rungs = geo.rack_teeth * rung
    cheek = geo.rack_length * lad.cheek_height
    flanges = 2.0 * geo.rack_length * lad.flange_thickness
    area = {"rungs": rungs, "web": cheek, "flange_bottom": flanges / 2,
            "flange_top": flanges / 2}
    total = 0.0
    for _, _, n, regions in ladder_slabs(lad, size):
        total += n * sum(area[r] for r in regions if r != "web") + (
            n * (cheek - rungs - flanges) if "web" in regions else 0.0)
    return total / (1.5 * size) ** 2


def build_ladder_mesh(case: Case, size: float | None = None, refine_bay: int | None = None,
                      *, verbose: bool = False) -> meshio.Mesh:
    """All-hexahedral mesh of the supported ladder rack segment.

    Parameters
    ----------
    case : a case with ``[rack] system = "riggenbach"`` (the ladder of its ``[rack]`` keys)
    size : m, optional -- element size at the refined drive flanks (default
        ``case.stiffness.fe_mesh_size``)
    refine_bay : int, optional -- refine only the rungs of support bay ``refine_bay`` and the
        next rung on each side (as :func:`rackdyn.meshes.rack_mesh.build_rack_mesh`)
    verbose : print gmsh's log

    Returns
    -------
    meshio.Mesh -- points in m, one ``hexahedron`` block, one outward ``quad`` block per
    boundary group, named cell_sets (the module docstring).

    Raises
    ------
    MeshError
        for a bad size, a bad ``refine_bay``, a model beyond :data:`MAX_ESTIMATED_CELLS`, or a
        gmsh failure.
    """
    geo = pinion_rack_geometry(case)
    lad = ladder_geometry(case, geo)
    h = check_size(case.stiffness.fe_mesh_size if size is None else size,
                   _largest_size(geo), "the rung")
    if _estimated_cells(geo, lad, h) > MAX_ESTIMATED_CELLS:
        raise MeshError(
            f"mesh size {h * 1e3:g} mm is too small for the ladder segment: about "
            f"{_estimated_cells(geo, lad, h):,.0f} cells (limit {MAX_ESTIMATED_CELLS:,}); use a "
            f"larger size or refine_bay")
    refined = (np.arange(geo.rack_teeth) if refine_bay is None
               else bay_teeth(geo, refine_bay))
    with gmsh_errors("ladder section", h), gmsh_session("ladder", verbose) as gmsh:
        surfaces, groups, rung_curves = _section(gmsh, geo, lad)
        _size_field(gmsh, groups, rung_curves, refined, geo.module, h)
        section = _mesh_section(gmsh, surfaces, groups)
    return _stack(section, ladder_slabs(lad, h))


# ----------------------------------------------------------------------------- section


def _section(gmsh, geo: PinionRackGeometry, lad: LadderGeometry):
    """The side view in the geo kernel: four regions sharing their boundary curves.

    Returns ``({region: [surface tags]}, {group: [curve tags]}, [[drive, tip, coast] per
    rung])``.
    """
    g = gmsh.model.geo
    L = geo.rack_length
    yb, yt, ytop = lad.cheek_bottom_y, lad.rung_tip_y, lad.cheek_top_y
    yb2, yr = yb + lad.flange_thickness, lad.rung_root_y
    wr = float(rack_half_thickness(geo, 0.0))
    wt = float(rack_half_thickness(geo, lad.rung_depth))
    xc = (np.arange(geo.rack_teeth) + 0.5) * geo.pitch
    patches = support_patches(geo)
    bx = np.unique(np.round(np.concatenate([[0.0, L], patches.ravel()]), 12))

    def pt(x, y):
        return g.addPoint(float(x), float(y), 0.0)

    # bottom flange strip
    bottom_pts = [pt(x, yb) for x in bx]
    bottom = [g.addLine(a, b) for a, b in zip(bottom_pts[:-1], bottom_pts[1:], strict=True)]
    b2_left, b2_right = pt(0.0, yb2), pt(L, yb2)
    fb_right = g.addLine(bottom_pts[-1], b2_right)
    fb_top = g.addLine(b2_right, b2_left)  # right to left
    fb_left = g.addLine(b2_left, bottom_pts[0])
    s_fb = g.addPlaneSurface([g.addCurveLoop(bottom + [fb_right, fb_top, fb_left])])
    # rungs and the comb along the tip line y = yt (shared by web and top flange)
    t_left, t_right = pt(0.0, yt), pt(L, yt)
    rung_curves, rung_surfaces, tips, drives = [], [], [], []
    corners = []
    for x in xc:
        cr, ct, dt, dr = pt(x - wr, yr), pt(x - wt, yt), pt(x + wt, yt), pt(x + wr, yr)
        corners.append((cr, ct, dt, dr))
    gaps = []  # tip-line segments between rungs, left to right
    prev = t_left
    for _cr, ct, dt, _dr in corners:
        gaps.append(g.addLine(prev, ct))
        prev = dt
    gaps.append(g.addLine(prev, t_right))
    for cr, ct, dt, dr in corners:
        root = g.addLine(cr, dr)
        drive = g.addLine(dr, dt)
        tip = g.addLine(dt, ct)
        coast = g.addLine(ct, cr)
        rung_surfaces.append(g.addPlaneSurface([g.addCurveLoop([root, drive, tip, coast])]))
        rung_curves.append([drive, tip, coast, root])
        tips.append(tip)
        drives.append(drive)
    # web rest: bottom flange's top edge, right side, the comb right to left, left side
    w_right = g.addLine(b2_right, t_right)
    w_left = g.addLine(t_left, b2_left)
    loop = [-fb_top, w_right, -gaps[-1]]
    for k in range(geo.rack_teeth - 1, -1, -1):
        drive, tip, coast, root = rung_curves[k]
        loop += [-drive, -root, -coast, -gaps[k]]
    loop += [w_left]
    s_web = g.addPlaneSurface([g.addCurveLoop(loop)])
    # top flange strip: the tip line left to right, right side, top, left side
    top_left, top_right = pt(0.0, ytop), pt(L, ytop)
    ft_bottom = []
    for k in range(geo.rack_teeth):
        ft_bottom += [gaps[k], -tips[k]]
    ft_bottom.append(gaps[-1])
    ft_right = g.addLine(t_right, top_right)
    ft_top = g.addLine(top_right, top_left)
    ft_left = g.addLine(top_left, t_left)
    s_ft = g.addPlaneSurface([g.addCurveLoop(ft_bottom + [ft_right, ft_top, ft_left])])
    g.synchronize()
    groups: dict[str, list[int]] = {}
    mids = 0.5 * (bx[:-1] + bx[1:])
    owner = [np.nonzero((patches[:, 0] <= m) & (m <= patches[:, 1]))[0] for m in mids]
    for j in range(len(patches)):
        groups[f"support_{j}"] = [c for c, o in zip(bottom, owner, strict=True) if j in o]
    groups["bottom"] = [c for c, o in zip(bottom, owner, strict=True) if len(o) == 0]
    for k, d in enumerate(drives):
        groups[f"drive_flank_{k}"] = [d]
    groups = {k: v for k, v in groups.items() if v}
    surfaces = {"flange_bottom": [s_fb], "flange_top": [s_ft], "web": [s_web],
                "rungs": rung_surfaces}
    return surfaces, groups, [c[:3] for c in rung_curves]


def _size_field(gmsh, groups, rung_curves, refined, module: float, h: float) -> None:
    """Background size: ``h`` at refined drive flanks, graded to ``BODY_FACTOR h``."""
    f = gmsh.model.mesh.field
    fields = []
    drive = [groups[f"drive_flank_{k}"][0] for k in refined]
    fields.append(threshold_field(f, drive, h, BODY_FACTOR * h, FLANK_BAND * module,
                                  GROWTH_DISTANCE * module))
    rungs = [c for k in refined for c in rung_curves[k]]
    fields.append(threshold_field(f, rungs, TOOTH_FACTOR * h, BODY_FACTOR * h, 0.0,
                                  GROWTH_DISTANCE * module))
    others = sorted(set(range(len(rung_curves))) - set(int(k) for k in refined))
    if others:
        coarse = [c for k in others for c in rung_curves[k]]
        fields.append(threshold_field(f, coarse, COARSE_TOOTH_FACTOR * h, BODY_FACTOR * h,
                                      0.0, GROWTH_DISTANCE * module))
    fmin = f.add("Min")
    f.setNumbers(fmin, "FieldsList", fields)
    f.setAsBackgroundMesh(fmin)


def _all_surfaces(surfaces) -> list[int]:
    return [s for tags in surfaces.values() for s in tags]


def _even_curves(gmsh, tags: list[int]) -> None:
    """Mesh every curve with an even number of segments (full-quad recombination halves
    them), as :func:`rackdyn.meshes.mesh_io.mesh_quad_section` does for one surface."""
    gmsh.model.mesh.generate(1)
    curves = {abs(c) for s in tags
              for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False)}
    odd = []
    for c in sorted(curves):
        _, etags, _ = gmsh.model.mesh.getElements(1, c)
        n = sum(len(t) for t in etags)
        if n % 2:
            odd.append((c, n))
    if odd:
        for c, n in odd:
            gmsh.model.mesh.setTransfiniteCurve(c, n + 2)
        gmsh.model.mesh.clear()


def _mesh_section(gmsh, surfaces, groups) -> LadderSection:
    """Mesh all regions with quadrilaterals (the algorithms of
    :func:`rackdyn.meshes.mesh_io.mesh_quad_section`, the subdivision as the fallback)."""
    tags = _all_surfaces(surfaces)
    return mesh_all_quad(gmsh, lambda: _even_curves(gmsh, tags), lambda: all_quads(gmsh, tags),
                         lambda algorithm: _read(gmsh, surfaces, groups, algorithm),
                         "the ladder section")


def _read(gmsh, surfaces, groups, algorithm: str) -> LadderSection:
    """The section's nodes (renumbered to those quads use), quads per region, group lines."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    xy_all = coords.reshape(-1, 3)[:, :2]
    quads = {}
    for region, stags in surfaces.items():
        blocks = []
        for s in stags:
            types, _, nodes = gmsh.model.mesh.getElements(2, s)
            blocks += [np.asarray(n, np.int64) for t, n in zip(types, nodes, strict=True)
                       if t == 3]
        quads[region] = index[np.concatenate(blocks).reshape(-1, 4)]
    lines = {}
    for name, curves in groups.items():
        segs = []
        for c in curves:
            ctypes, _, cnodes = gmsh.model.mesh.getElements(1, int(c))
            segs += [index[np.asarray(n, np.int64).reshape(-1, 2)]
                     for t, n in zip(ctypes, cnodes, strict=True) if t == 1]
        lines[name] = np.concatenate(segs) if segs else np.zeros((0, 2), np.int64)
    used = np.unique(np.concatenate([q.ravel() for q in quads.values()]))
    renumber = np.full(len(tags), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    xy = xy_all[used]
    for region, q in quads.items():
        q = renumber[q]
        area = _signed_areas(xy, q)
        if np.all(area < 0.0):
            q = q[:, ::-1]
        elif np.any(area <= 0.0):
            raise MeshError(f"{int((area <= 0).sum()):,} of {len(q):,} quadrilaterals of the "
                            f"ladder's {region} are inverted or folded; try a smaller size")
        quads[region] = q
    lines = {k: renumber[v] for k, v in lines.items()}
    if any((v < 0).any() for v in lines.values()):
        raise MeshError("a boundary curve of the ladder section has nodes no quadrilateral uses")
    return LadderSection(xy, quads, lines, algorithm)


# ----------------------------------------------------------------------------- stack


def _on_boundary(name: str, regions: tuple) -> bool:
    """Whether the section segments of group ``name`` are boundary faces in a slab of
    ``regions``: a rung's drive flank between the webs only (inside a web it is interior),
    the bottom flange's bottom edge (supports, bottom) in the flange and web slabs."""
    if name.startswith("drive_flank_"):
        return "rungs" in regions and "web" not in regions
    return "flange_bottom" in regions


def _stack(section: LadderSection, slabs) -> meshio.Mesh:
    """Sweep the section's regions through the slabs into one conforming hexahedral mesh."""
    planes = [slabs[0][0]]
    layer_regions = []
    for z_lo, z_hi, n, regions in slabs:
        planes += list(np.linspace(z_lo, z_hi, n + 1)[1:])
        layer_regions += [regions] * n
    planes = np.asarray(planes)
    n2, nl = len(section.points), len(layer_regions)
    node_used = [{r: np.unique(section.quads[r]) for r in regs} for regs in layer_regions]
    need = np.zeros((nl + 1, n2), dtype=bool)
    for i, used in enumerate(node_used):
        for nodes in used.values():
            need[i, nodes] = True
            need[i + 1, nodes] = True
    ids = np.full((nl + 1, n2), -1, dtype=np.int64)
    ids[need] = np.arange(int(need.sum()))
    plane, node = np.nonzero(need)
    points = np.column_stack([section.points[node], planes[plane]])
    hexes = []
    for i, regs in enumerate(layer_regions):
        for r in regs:
            q = section.quads[r]
            hexes.append(np.concatenate([ids[i][q], ids[i + 1][q]], axis=1))
    hexes = np.concatenate(hexes)
    cells = [meshio.CellBlock("hexahedron", hexes)]
    physical, geometrical = [np.ones(len(hexes), np.int64)], [np.ones(len(hexes), np.int64)]
    field_data = {"volume": np.array([1, 3])}
    facets, tags = [], []
    for tag, (name, seg) in enumerate(section.lines.items(), start=2):
        parts = []
        for i, regs in enumerate(layer_regions):
            if _on_boundary(name, regs):
                a, b = ids[i][seg[:, 0]], ids[i][seg[:, 1]]
                c, d = ids[i + 1][seg[:, 1]], ids[i + 1][seg[:, 0]]
                parts.append(np.column_stack([a, b, c, d]))
        if not parts:
            continue
        facets.append(np.concatenate(parts))
        tags.append(tag)
        field_data[name] = np.array([tag, 2])
    counts = np.cumsum([len(f) for f in facets])[:-1]
    oriented = np.split(_outward(hexes, np.concatenate(facets)), counts) if facets else []
    for quads, tag in zip(oriented, tags, strict=True):
        cells.append(meshio.CellBlock("quad", quads))
        physical.append(np.full(len(quads), tag))
        geometrical.append(np.full(len(quads), tag))
    cell_sets = {}
    for b, name in enumerate(field_data):
        sets = [np.zeros(0, dtype=np.int64) for _ in cells]
        sets[b] = np.arange(len(cells[b].data))
        cell_sets[name] = sets
    return meshio.Mesh(points, cells,
                       cell_data={"gmsh:physical": physical, "gmsh:geometrical": geometrical},
                       field_data=field_data, cell_sets=cell_sets)
