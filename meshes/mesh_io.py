"""Hexahedral meshes out of gmsh, into meshio and files; lookup of physical groups.

From gmsh to hexahedra
----------------------
The mesh builders (:mod:`rackdyn.meshes.pinion_mesh`, :mod:`rackdyn.meshes.rack_mesh`) describe a
transverse
section (``z = 0``) in gmsh's built-in ("geo") kernel with a background size field, inside a
:func:`gmsh_session`. :func:`mesh_quad_section` meshes it with quadrilaterals only and
:func:`extrude_section` sweeps it along ``+z`` into equal layers of hexahedra (one per
quadrilateral and layer), the boundary curves into the boundary facets of their groups.

The sweep is done here, exactly, rather than by ``gmsh.model.geo.extrude(..., recombine=
True)``: the result is the same structured layering, but gmsh's extrusion turns the
triangles of a section into prisms, and it cannot follow the all-quad subdivision
(``Mesh.SubdivisionAlgorithm = 1``) that is the guaranteed fallback when the Blossom
full-quad recombination leaves a triangle (it does at coarse sizes).

The meshio.Mesh of a builder
----------------------------
* ``points``: (N, 3) node coordinates in metres; every node is used by a hexahedron.
* ``cells[0]``: the ``"hexahedron"`` block (VTK / gmsh node order, positive Jacobians).
* ``cells[1:]``: one ``"quad"`` block per named boundary group, the facets ordered so that
  their right-hand normal points OUT of the body (nodes 0-1-2-3 counter-clockwise seen from
  outside). Groups never overlap, so each boundary facet is in at most one group.
* ``cell_sets``: ``{name: [indices per block]}`` for every group, including ``"volume"``
  (all hexahedra). :func:`skfem.io.meshio.from_meshio` turns these into ``mesh.boundaries``
  and ``mesh.subdomains`` (pass ``ignore_orientation=True``: scikit-fem cannot orient quad
  facets and only logs a warning otherwise).
* ``cell_data["gmsh:physical"]``: the group tag of each cell (``volume`` is 1, the boundary
  groups 2, 3, ... in the builder's order: tags are unique across dimensions);
  ``cell_data["gmsh:geometrical"]``: 1 for the hexahedra, the section curve's gmsh tag for a
  facet; ``field_data``: ``{name: [tag, dim]}`` (dim 3 volume, 2 surface).
* scikit-fem: ``from_meshio`` gives a ``MeshHex1``. Its own unit cube ``MeshHex()`` has
  ``mapping().detDF < 0`` (a left-handed reference); converted builder meshes have that same
  sign in every cell at every point, and scikit-fem integrates ``|detDF|``.

Files
-----
:func:`write_mesh` writes ``.msh`` as gmsh format 2.2 (ASCII; read by gmsh, meshio and
scikit-fem; meshio's 4.1 writer needs gmsh's node-entity data that a meshio.Mesh lacks) or
``.vtu`` (XML VTK for ParaView, with the cell-data arrays ``gmsh:physical`` and
``gmsh:geometrical`` and the group names as field data), always through a temporary file and
an atomic rename. :func:`read_mesh` reads either back with the named groups restored.

gmsh is a process-wide singleton: build meshes from one thread at a time (processes are
fine). If the caller already has gmsh initialised, a new model is added and removed again and
gmsh is left initialised (with the meshing options set here); otherwise gmsh is initialised
quietly and always finalised.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from .files import atomic_write
from .hexcheck import HEX_FACES, MeshError

__all__ = [
    "PhysicalGroup",
    "gmsh_session",
    "threshold_field",
    "QuadSection",
    "mesh_quad_section",
    "extrude_section",
    "build_extruded_mesh",
    "quad_scaled_jacobians",
    "write_mesh",
    "read_mesh",
    "group_names",
    "physical_group",
    "group_facets",
    "group_cells",
]

#: Quadrilateral meshing of the section: Blossom full-quad recombination, a little smoothing,
#: sizes from the background field only.
_QUAD_OPTIONS = {
    "Mesh.Algorithm": 5,
    "Mesh.RecombineAll": 1,
    "Mesh.RecombinationAlgorithm": 3,
    "Mesh.SubdivisionAlgorithm": 0,
    "Mesh.MeshSizeFactor": 1.0,
    "Mesh.Smoothing": 5,
    "Mesh.MeshSizeExtendFromBoundary": 0,
    "Mesh.MeshSizeFromPoints": 0,
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.ElementOrder": 1,
    "Mesh.SaveAll": 0,
}


@contextmanager
def gmsh_session(name: str, verbose: bool = False) -> Iterator[object]:
    """A fresh gmsh model named ``name``; yields the ``gmsh`` module.

    Initialises gmsh (terminal output off unless ``verbose``, no user configuration files,
    no signal handler so it works outside the main thread) and finalises it on exit, even on
    error. If gmsh is already initialised by the caller, only the model is added and removed.
    """
    import gmsh

    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        gmsh.model.add(name)
        yield gmsh
    finally:
        if owner:
            gmsh.finalize()
        else:
            gmsh.model.remove()


def threshold_field(field, curves: Sequence[int], size_min: float, size_max: float,
                    dist_min: float, dist_max: float) -> int:
    """A gmsh Distance + Threshold size field; returns the Threshold field's tag.

    Size ``size_min`` (m) within ``dist_min`` (m) of the curves, growing linearly to
    ``size_max`` at ``dist_max`` and beyond. ``field`` is ``gmsh.model.mesh.field``.
    """
    dist = field.add("Distance")
    field.setNumbers(dist, "CurvesList", [int(c) for c in curves])
    field.setNumber(dist, "Sampling", 40)
    thr = field.add("Threshold")
    field.setNumber(thr, "InField", dist)
    field.setNumber(thr, "SizeMin", size_min)
    field.setNumber(thr, "SizeMax", size_max)
    field.setNumber(thr, "DistMin", dist_min)
    field.setNumber(thr, "DistMax", dist_max)
    return thr


@dataclass(frozen=True)
class QuadSection:
    """A quadrilateral mesh of a plane section (z = 0).

    Attributes
    ----------
    points : (n, 2) m -- node coordinates
    quads : (q, 4) -- counter-clockwise quadrilaterals (node indices)
    lines : name -> (l, 2) boundary segments of each named curve group
    entities : name -> (l,) gmsh curve tag of each segment
    algorithm : how the all-quad mesh was obtained ("full-quad (5)", "subdivision", ...)
    """

    points: np.ndarray
    quads: np.ndarray
    lines: dict[str, np.ndarray]
    entities: dict[str, np.ndarray]
    algorithm: str

    @property
    def min_quality(self) -> float:
        """Smallest corner sine over all quadrilaterals (1 = rectangles, <= 0 inverted)."""
        return float(quad_scaled_jacobians(self.points, self.quads).min())


#: 2D algorithms tried in turn (5 Delaunay, 6 Frontal-Delaunay, 8 Frontal-Delaunay for quads)
#: with full-quad recombination; the first whose worst quadrilateral is good enough is kept.
QUAD_ALGORITHMS = (5, 6, 8)
#: A section mesh whose smallest corner sine (scaled Jacobian) reaches this is accepted.
GOOD_QUAD = 0.3


def mesh_quad_section(gmsh, surface: int, curve_groups: Mapping[str, Sequence[int]],
                      ) -> QuadSection:
    """Mesh the plane surface ``surface`` with quadrilaterals only.

    The caller has defined the surface (in ``z = 0``, geo kernel, synchronised) and its
    background size field. Each algorithm of :data:`QUAD_ALGORITHMS` is tried with Blossom
    full-quad recombination (every curve meshed with an even number of segments); the first
    all-quad mesh whose worst scaled Jacobian reaches :data:`GOOD_QUAD` is kept, else the
    best all-quad one. If none is all-quad (or gmsh fails), the section is meshed at twice
    the size, recombined and every element subdivided (``Mesh.SubdivisionAlgorithm = 1``:
    all-quad by construction, same final size).
    """
    return mesh_all_quad(
        gmsh, lambda: _even_curve_meshes(gmsh, surface), lambda: all_quads(gmsh, [surface]),
        lambda algorithm: _read_section(gmsh, surface, curve_groups, algorithm),
        "the section mesh")


def mesh_all_quad(gmsh, even_curves: Callable[[], None], quads_only: Callable[[], bool],
                  read: Callable[[str], QuadSection], what: str):
    """The all-quadrilateral meshing strategy shared by every section mesh.

    Each algorithm of :data:`QUAD_ALGORITHMS` is tried with Blossom full-quad recombination
    (``even_curves`` first meshes every curve with an even number of segments); a try that
    gmsh refuses, that leaves a triangle (``quads_only`` false) or whose read-out is folded
    (``read`` raising :class:`MeshError`) is skipped. The first section whose worst scaled
    Jacobian reaches :data:`GOOD_QUAD` is kept, else the best one with a positive worst
    Jacobian. Failing that, the surfaces are meshed at twice the size, recombined and every
    element subdivided (``Mesh.SubdivisionAlgorithm = 1``: all-quad by construction, the
    same final size).

    Parameters
    ----------
    gmsh : module
        The initialised gmsh module, the geometry defined and synchronised.
    even_curves, quads_only : callable
        The curve meshing and the all-quad test of the caller's surfaces.
    read : callable
        ``read(algorithm_label)`` returns the meshed section (with ``min_quality``).
    what : str
        The section's name in the error message.

    Raises
    ------
    MeshError
        Not all-quadrilateral even after subdivision.
    """
    for key, value in _QUAD_OPTIONS.items():
        gmsh.option.setNumber(key, value)
    best = None
    for algorithm in QUAD_ALGORITHMS:
        gmsh.model.mesh.clear()
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        try:
            even_curves()
            gmsh.model.mesh.generate(2)
        except Exception:  # gmsh: "1D mesh cannot be divided by 2" and the like
            continue
        if not quads_only():
            continue
        try:
            section = read(f"full-quad ({algorithm})")
        except MeshError:  # a folded quadrilateral: try the next algorithm
            continue
        if best is None or section.min_quality > best.min_quality:
            best = section
        if best.min_quality >= GOOD_QUAD:
            break
    if best is not None and best.min_quality > 0.0:
        return best
    gmsh.model.mesh.clear()
    gmsh.option.setNumber("Mesh.Algorithm", 8)
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)
    gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1)
    gmsh.option.setNumber("Mesh.MeshSizeFactor", 2.0)
    gmsh.model.mesh.generate(2)
    if not quads_only():
        raise MeshError(f"{what} is not all-quadrilateral even after subdivision")
    return read("subdivision")


def _even_curve_meshes(gmsh, surface: int) -> None:
    """Mesh the section's curves with an even number (>= 2) of segments each.

    Full-quad recombination halves every curve mesh; gmsh rounds counts up to even itself
    except a curve meshed with a single segment (a root land shorter than the size).
    """
    gmsh.model.mesh.generate(1)
    odd = []
    for _, curve in gmsh.model.getBoundary([(2, surface)], combined=False, oriented=False):
        _, tags, _ = gmsh.model.mesh.getElements(1, abs(curve))
        n = sum(len(t) for t in tags)
        if n % 2:
            odd.append((abs(curve), n))
    if odd:
        for curve, n in odd:
            gmsh.model.mesh.setTransfiniteCurve(curve, n + 2)
        gmsh.model.mesh.clear()


def all_quads(gmsh, surfaces: Sequence[int]) -> bool:
    """Whether every 2D element of ``surfaces`` is a quadrilateral (gmsh element type 3)."""
    for surface in surfaces:
        types, tags, _ = gmsh.model.mesh.getElements(2, surface)
        if any(t != 3 for t, tg in zip(types, tags, strict=True) if len(tg)):
            return False
    return True


def _read_section(gmsh, surface: int, curve_groups: Mapping[str, Sequence[int]],
                  algorithm: str) -> QuadSection:
    tags, coords, _ = gmsh.model.mesh.getNodes(2, surface, includeBoundary=True)
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    types, _, node_tags = gmsh.model.mesh.getElements(2, surface)
    blocks = [np.asarray(n, np.int64) for t, n in zip(types, node_tags, strict=True) if t == 3]
    quads = index[np.concatenate(blocks).reshape(-1, 4)]
    lines, entities = {}, {}
    for name, curves in curve_groups.items():
        segs, ents = [], []
        for c in curves:
            ctypes, _, cnodes = gmsh.model.mesh.getElements(1, int(c))
            for t, n in zip(ctypes, cnodes, strict=True):
                if t == 1:  # 2-node line
                    segs.append(index[np.asarray(n, np.int64).reshape(-1, 2)])
                    ents.append(np.full(len(segs[-1]), int(c)))
        lines[name] = np.concatenate(segs) if segs else np.zeros((0, 2), np.int64)
        entities[name] = np.concatenate(ents) if ents else np.zeros(0, np.int64)
    used, inverse = np.unique(quads, return_inverse=True)
    renumber = np.full(len(tags), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    xy = coords.reshape(-1, 3)[used, :2]
    quads = inverse.reshape(quads.shape)
    area = _signed_areas(xy, quads)
    if np.all(area < 0.0):
        quads = quads[:, ::-1]
    elif np.any(area <= 0.0):
        raise MeshError(f"{int((area <= 0).sum()):,} of {len(quads):,} section quadrilaterals "
                        "are inverted or folded; try a smaller size")
    lines = {k: renumber[v] for k, v in lines.items()}
    if any((v < 0).any() for v in lines.values()):
        raise MeshError("a boundary curve has nodes that no quadrilateral uses")
    return QuadSection(xy, quads, lines, entities, algorithm)


def quad_scaled_jacobians(xy: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Scaled Jacobian of each quadrilateral: the smallest sine of its corner angles
    (signed: negative at a reflex or inverted corner), shape (q,)."""
    p = xy[quads]  # (q, 4, 2)
    e1 = np.roll(p, -1, axis=1) - p
    e2 = np.roll(p, 1, axis=1) - p
    cross = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]
    norm = np.linalg.norm(e1, axis=-1) * np.linalg.norm(e2, axis=-1)
    return (cross / np.where(norm > 0.0, norm, 1.0)).min(axis=1)


def _signed_areas(xy: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Signed areas (m^2) of quadrilaterals (positive counter-clockwise)."""
    d1 = xy[quads[:, 2]] - xy[quads[:, 0]]
    d2 = xy[quads[:, 3]] - xy[quads[:, 1]]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def extrude_section(section: QuadSection, thickness: float, layers: int) -> meshio.Mesh:
    """Extrude a quadrilateral section along +z into hexahedra (one per quad and layer).

    Parameters
    ----------
    section : from :func:`mesh_quad_section`
    thickness : m -- extrusion length (the face width); the mesh spans ``0 <= z <= thickness``
    layers : number of equal hexahedron layers through the thickness

    Returns
    -------
    meshio.Mesh -- see the module docstring; the volume group is ``"volume"``, each curve
    group becomes the surface group of the faces its segments sweep.
    """
    n2, nl = len(section.points), int(layers)
    z = np.linspace(0.0, thickness, nl + 1)
    points = np.column_stack([np.tile(section.points, (nl + 1, 1)), np.repeat(z, n2)])
    k = (np.arange(nl) * n2)[:, None, None]
    q = section.quads[None, :, :]
    hexes = np.concatenate([q + k, q + k + n2], axis=2).reshape(-1, 8)
    cells = [meshio.CellBlock("hexahedron", hexes)]
    physical, geometrical = [np.ones(len(hexes), np.int64)], [np.ones(len(hexes), np.int64)]
    field_data = {"volume": np.array([1, 3])}
    facets, tags, ents = [], [], []
    for tag, (name, seg) in enumerate(section.lines.items(), start=2):
        a, b = seg[None, :, 0] + k[:, :, 0], seg[None, :, 1] + k[:, :, 0]
        facets.append(np.stack([a, b, b + n2, a + n2], axis=2).reshape(-1, 4))
        tags.append(np.full(len(facets[-1]), tag))
        ents.append(np.tile(section.entities[name], nl))
        field_data[name] = np.array([tag, 2])
    counts = np.cumsum([len(f) for f in facets])[:-1]
    oriented = np.split(_outward(hexes, np.concatenate(facets)), counts) if facets else []
    for quads, tag, ent in zip(oriented, tags, ents, strict=True):
        cells.append(meshio.CellBlock("quad", quads))
        physical.append(tag)
        geometrical.append(ent)
    names = list(field_data)
    cell_sets = {}
    for b, name in enumerate(names):
        sets = [np.zeros(0, dtype=np.int64) for _ in cells]
        sets[b] = np.arange(len(cells[b].data))
        cell_sets[name] = sets
    return meshio.Mesh(
        points, cells,
        cell_data={"gmsh:physical": physical, "gmsh:geometrical": geometrical},
        field_data=field_data, cell_sets=cell_sets,
    )


def build_extruded_mesh(gmsh, surface: int, curve_groups: Mapping[str, Sequence[int]],
                        thickness: float, layers: int) -> meshio.Mesh:
    """:func:`mesh_quad_section` then :func:`extrude_section`."""
    return extrude_section(mesh_quad_section(gmsh, surface, curve_groups), thickness, layers)


def _face_owner(hexes: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Index into the hexahedra's faces (6 per cell, :data:`HEX_FACES` order) of the face with
    the same nodes as each quad; -1 where no face matches. Vectorised: O(n log n)."""
    if len(quads) == 0:
        return np.zeros(0, dtype=np.int64)
    n = int(max(hexes.max(), quads.max())) + 1
    faces = np.sort(hexes[:, HEX_FACES].reshape(-1, 4), axis=1)
    f1, f2 = faces[:, 0] * n + faces[:, 1], faces[:, 2] * n + faces[:, 3]
    order = np.lexsort((f2, f1))
    f1, f2 = f1[order], f2[order]
    q = np.sort(quads, axis=1)
    q1, q2 = q[:, 0] * n + q[:, 1], q[:, 2] * n + q[:, 3]
    lo = np.searchsorted(f1, q1, side="left")
    run = np.searchsorted(f1, q1, side="right") - lo
    found = np.full(len(quads), -1, dtype=np.int64)
    for j in range(int(run.max()) if len(run) else 0):
        pos = np.minimum(lo + j, len(f1) - 1)
        hit = (found < 0) & (j < run) & (f2[pos] == q2)
        found[hit] = order[pos[hit]]
    return found


def _outward(hexes: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """The quads, each renumbered as the outward-oriented face of the hexahedron owning it."""
    if len(quads) == 0:
        return quads.reshape(0, 4)
    face = _face_owner(hexes, quads)
    if (face < 0).any() or (quads < 0).any():
        raise MeshError(f"{int((face < 0).sum()):,} boundary facets are not faces of any "
                        "hexahedron (non-conforming mesh)")
    return hexes[:, HEX_FACES].reshape(-1, 4)[face]


# --------------------------------------------------------------------------- groups


@dataclass(frozen=True)
class PhysicalGroup:
    """The cells of one named physical group.

    Attributes
    ----------
    name : group name
    dim : 3 for a volume group, 2 for a boundary (surface) group
    nodes : (n, 8) hexahedra or (n, 4) facets as indices into ``mesh.points``; facets are
        ordered outward (right-hand normal out of the body)
    hexahedra : (n,) index into the hexahedron block of each cell, or of the hexahedron that
        owns each facet
    """

    name: str
    dim: int
    nodes: np.ndarray
    hexahedra: np.ndarray


def group_names(mesh: meshio.Mesh) -> list[str]:
    """Names of the mesh's physical groups (from ``cell_sets`` or ``field_data``)."""
    if mesh.cell_sets:
        return [k for k in mesh.cell_sets if not k.startswith("gmsh:")]
    return list(mesh.field_data)


def physical_group(mesh: meshio.Mesh, name: str) -> PhysicalGroup:
    """The facets (surface group) or hexahedra (volume group) of group ``name``.

    Raises
    ------
    KeyError naming the groups that exist.
    """
    sets = _cell_sets(mesh)
    if name not in sets:
        raise KeyError(f"no physical group {name!r}; the mesh has: {', '.join(group_names(mesh))}")
    hexes = _hexes(mesh)
    members = sets[name]
    if "hexahedron" in members:
        idx = np.asarray(members["hexahedron"], dtype=np.int64)
        return PhysicalGroup(name, 3, hexes[idx], idx)
    if "quad" in members:
        quads = mesh.cells_dict["quad"][np.asarray(members["quad"], np.int64)]
    else:
        quads = np.zeros((0, 4), dtype=np.int64)
    face = _face_owner(hexes, quads) if len(quads) else np.zeros(0, dtype=np.int64)
    return PhysicalGroup(name, 2, quads.astype(np.int64), face // 6)


def group_facets(mesh: meshio.Mesh, *names: str) -> np.ndarray:
    """Outward facets (n, 4) of one or more surface groups (their union, e.g. all supports)."""
    parts = [physical_group(mesh, n) for n in names]
    wrong = [p.name for p in parts if p.dim != 2]
    if wrong:
        raise ValueError(f"{', '.join(wrong)} is a volume group, not a boundary group")
    return np.concatenate([p.nodes for p in parts]) if parts else np.zeros((0, 4), np.int64)


def group_cells(mesh: meshio.Mesh, name: str = "volume") -> np.ndarray:
    """Hexahedra (n, 8) of a volume group."""
    group = physical_group(mesh, name)
    if group.dim != 3:
        raise ValueError(f"{name} is a boundary group, not a volume group")
    return group.nodes


def _hexes(mesh: meshio.Mesh) -> np.ndarray:
    if "hexahedron" not in mesh.cells_dict:
        raise MeshError("the mesh has no hexahedron cells")
    return np.asarray(mesh.cells_dict["hexahedron"], dtype=np.int64)


def _cell_sets(mesh: meshio.Mesh) -> dict[str, dict[str, np.ndarray]]:
    """Group name -> {cell type: indices into cells_dict[type]}, from cell_sets or tags."""
    if mesh.cell_sets:
        return mesh.cell_sets_dict
    if "gmsh:physical" not in mesh.cell_data or not mesh.field_data:
        return {}
    out: dict[str, dict[str, list]] = {}
    offsets: dict[str, int] = {}
    by_tag = {(int(np.ravel(v)[1]), int(np.ravel(v)[0])): k for k, v in mesh.field_data.items()}
    for block, tags in zip(mesh.cells, mesh.cell_data["gmsh:physical"], strict=True):
        start = offsets.get(block.type, 0)
        offsets[block.type] = start + len(block.data)
        dim = 3 if block.type == "hexahedron" else 2
        tags = np.asarray(tags)
        for tag in np.unique(tags):
            name = by_tag.get((dim, int(tag)))
            if name is not None:
                idx = start + np.nonzero(tags == tag)[0]
                out.setdefault(name, {}).setdefault(block.type, []).append(idx)
    return {k: {t: np.concatenate(v) for t, v in d.items()} for k, d in out.items()}


# --------------------------------------------------------------------------- files


def write_mesh(mesh: meshio.Mesh, path: str | os.PathLike) -> Path:
    """Write ``mesh`` to ``path`` (``.msh``: gmsh 2.2 ASCII, ``.vtu``: VTK XML), atomically.

    The file is written to a temporary file in the same folder and renamed over ``path``, so
    ``path`` is never half-written. Physical groups are kept as the cell-data arrays
    ``gmsh:physical`` / ``gmsh:geometrical`` with their names in the field data.

    Returns
    -------
    pathlib.Path -- the path written.
    """
    path = Path(path)
    fmt = {".msh": "gmsh22", ".vtu": "vtu"}.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(f"cannot write {str(path)!r}: the suffix must be .msh or .vtu")
    out = _file_mesh(mesh, fmt)
    def write(tmp):
        if fmt == "gmsh22":
            meshio.write(tmp, out, file_format="gmsh22", binary=False)
        else:
            meshio.write(tmp, out, file_format="vtu", binary=True, compression="zlib")
            _add_vtu_field_data(tmp, out.field_data)

    atomic_write(path, write)
    return path


def _add_vtu_field_data(path: str, field_data: Mapping[str, np.ndarray]) -> None:
    """Insert the group names as VTK FieldData (meshio's VTU writer drops field data)."""
    if not field_data:
        return
    arrays = "".join(
        f'<DataArray type="Int64" Name={quoteattr(name)} NumberOfTuples="1" '
        f'NumberOfComponents="{len(v)}" format="ascii">{" ".join(str(int(x)) for x in v)}'
        "</DataArray>\n"
        for name, v in field_data.items()
    )
    text = Path(path).read_text(encoding="ascii")
    head, sep, tail = text.partition("<UnstructuredGrid>\n")
    if not sep:
        raise MeshError("unexpected VTU layout from meshio: cannot add the group names")
    Path(path).write_text(f"{head}{sep}<FieldData>\n{arrays}</FieldData>\n{tail}",
                          encoding="ascii")


def _file_mesh(mesh: meshio.Mesh, fmt: str) -> meshio.Mesh:
    """A copy of ``mesh`` ready for the writer (tags present, no cell_sets)."""
    cell_data = {k: [np.asarray(a) for a in v] for k, v in mesh.cell_data.items()}
    if "gmsh:physical" not in cell_data:
        cell_data["gmsh:physical"] = [np.zeros(len(b.data), np.int64) for b in mesh.cells]
    if "gmsh:geometrical" not in cell_data:
        cell_data["gmsh:geometrical"] = [np.asarray(a) for a in cell_data["gmsh:physical"]]
    if fmt == "gmsh22":
        cell_data = {k: [a.astype(np.int32) for a in v] for k, v in cell_data.items()
                     if k in ("gmsh:physical", "gmsh:geometrical")}
    field_data = {k: np.asarray(v, dtype=np.int64) for k, v in mesh.field_data.items()}
    return meshio.Mesh(np.asarray(mesh.points, float), list(mesh.cells), cell_data=cell_data,
                       field_data=field_data)


def read_mesh(path: str | os.PathLike) -> meshio.Mesh:
    """Read a ``.msh`` or ``.vtu`` written by :func:`write_mesh`, with named cell_sets.

    The groups are rebuilt from ``gmsh:physical`` and the field data, so that
    :func:`physical_group` and :func:`skfem.io.meshio.from_meshio` find them by name.
    """
    mesh = meshio.read(Path(path))
    mesh.field_data = {k: np.ravel(v).astype(np.int64) for k, v in mesh.field_data.items()}
    if not mesh.cell_sets and mesh.field_data and "gmsh:physical" in mesh.cell_data:
        mesh.cell_sets = _sets_per_block(mesh, _cell_sets(mesh))
    return mesh


def _sets_per_block(mesh: meshio.Mesh, sets: dict[str, dict[str, np.ndarray]]):
    """Convert {name: {type: indices into cells_dict[type]}} to meshio's per-block lists."""
    starts, seen = [], {}
    for block in mesh.cells:
        starts.append(seen.get(block.type, 0))
        seen[block.type] = starts[-1] + len(block.data)
    out = {}
    for name, members in sets.items():
        per_block = []
        for block, start in zip(mesh.cells, starts, strict=True):
            idx = np.asarray(members.get(block.type, np.zeros(0, np.int64)), dtype=np.int64)
            keep = (idx >= start) & (idx < start + len(block.data))
            per_block.append(idx[keep] - start)
        out[name] = per_block
    return out
