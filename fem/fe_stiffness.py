"""3D finite-element mesh stiffness: Gmsh hexahedral meshes of the pinion sector and the
supported rack segment, scikit-fem elasticity, compliance at every mesh position.

What is computed
----------------
For each body the stiffness matrix is assembled and factored **once**; every contact load
is a right-hand side of that one factorisation (:mod:`rackdyn.fem.solvers`).

* Rack: for every pinion position and every pair that can carry load, a unit line load on the
  loaded (+x-facing) flank of its rack tooth, along the whole face width, in the direction
  ``-n`` of the line of action. Support patches clamped (rigid, default) or on springs (case
  ``[supports]`` stiffnesses, spread over the patch as a Winkler layer; the lateral direction
  stays held). The rack compliance matrix couples all pairs loaded at a position (the rack
  body carries them together).
* Pinion: a sector of :func:`pinion_sector_teeth` teeth (11 for the default case) clamped at
  its bore, the sector cuts free, the teeth ``|i| <= max_pairs`` meshed fine, the others
  coarse. Unit line loads along ``+n`` on the drive flank of the MIDDLE tooth only, at
  ``n_radii`` contact radii from the pinion tip circle down to the form circle (the whole
  active flank, no clamping), read out on the middle tooth and on the ``max_pairs - 1``
  teeth on each side. By the pinion's rotational symmetry the compliance between a pair on
  pinion tooth p and a pair on tooth q depends only on q - p, so every tooth, whichever pair
  it carries, is represented by the middle tooth; the read-out teeth have ``SECTOR_MARGIN``
  teeth on each side before a free cut.
  (A three-tooth sector loaded on its outer teeth made them 17-35 % softer than the middle
  one, with steps in k_m where pairs changed teeth; the sector-independence is tested in
  ``tests/test_fe_stiffness.py``.) The grid is interpolated to the contact points of each
  position: the self-compliance of a pair along the diagonal of the grid (a cubic spline
  through the diagonal entries, exact at the nodes), the coupling between pairs on different
  teeth bilinearly.
* Mesh: ``C = C_rack + C_pinion + I / k_h`` over the pairs in contact and
  ``k_mesh = 1^T C^-1 1`` (:mod:`rackdyn.fem.load_sharing`).

The contact term (why the displacement is not read at the load)
----------------------------------------------------------------
Under a line load the 3D displacement at the load grows like the log of the mesh size, so a
compliance read there never converges. The displacement is therefore read on the tooth's
transverse chord through the contact point (from the loaded flank straight across to the
opposite flank at the same height above the root, for the pinion perpendicular to the tooth
centreline), over the whole face width: the displacement along the chord is fitted by a
straight line (rigid motion of the section: translation and rotation) and the fit is
evaluated at the contact point. For a uniform sampling of the chord ``xi in [0, 1]`` (0 at the
contact) the least-squares intercept is the weighted mean ``int (4 - 6 xi) u(xi) dxi``; the
log singularity at ``xi = 0`` is integrable, so the measure converges with mesh refinement.
This is the beam-section displacement that the potential-energy method's bending, shear and
axial terms describe; the local indentation under the load is left out of the FE number and
the Hertz term k_h = pi E L / (4 (1 - nu^2)) of docs/theory/stiffness.md is added analytically, as
in
the analytical method, so the contact is counted once. (The far field of the local
compression, the part that reaches the chord, stays in the FE number.) The measure is not the
load's work-conjugate, so the compliance matrix is symmetrised, (C + C^T)/2.

The results are cached (:mod:`rackdyn.fem.fe_cache`): the same case, mesh size, element and
positions
read the compliances back.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from rackdyn.meshes.case import Case, CaseError
from rackdyn.meshes.geometry import (
    PinionRackGeometry,
    contact_states,
    pinion_contact_radius,
    pinion_rack_geometry,
)

from . import fe_cache
from .curve import StiffnessCurve, curve_positions, default_bay
from .load_sharing import mesh_stiffness_from_compliance
from .mirror_symmetry import MirrorSymmetry
from .quadrature import gauss_unit as _gauss_segments
from .tooth_compliance import hertz_compliance

__all__ = ["FeBody", "build_rack_body", "build_pinion_body", "chord_measure_matrix",
           "line_load_matrix", "rack_compliance", "pinion_compliance_grid",
           "pinion_compliance_at", "pinion_sector_teeth", "fe_curve", "FeTimings"]

#: Samples along the face width (per line) and along a chord; Gauss points per segment.
N_WIDTH = 12
N_CHORD = 16

#: Identifies the FE model in the cache key (bump when the model changes its numbers).
FE_MODEL = "pinion-middle-tooth-sector-1"


#: Solve each body on its symmetric half when mesh, supports and loads are mirror-symmetric
#: about the mid-plane of the face width (:mod:`rackdyn.fem.mirror_symmetry`; exact, the same
#: numbers to rounding). False solves every body whole (the tests compare both).
USE_MIRROR_SYMMETRY = True

#: Gmsh keeps one global state: one body is meshed at a time (the bodies may be built in
#: threads, :data:`OVERLAP_BODIES`).
_MESHING = threading.Lock()

#: Build and solve the pinion in a second thread while the rack is built and solved: the two
#: models are independent, and gmsh, the compiled assembly and PARDISO release the GIL. The
#: pinion's PARDISO calls run on one thread (:func:`rackdyn.fem.solvers.pardiso_threads`), the
#: rack's on all. The numbers are the same bit for bit (tested). Measured on the default curve
#: (2 cores, quiet machine, 13 alternate runs): least 3.9 s against 4.3 s one after the other,
#: faster in 11 of 13 pairs; 4.2 s with both bodies' PARDISO on every thread; peak memory
#: 1.38 against 1.22 GiB. False runs the bodies one after the other: then each stage's CPU
#: time is its own (``benchmarks/bench_fe.py`` mode ``serial``).
OVERLAP_BODIES = True

STAGES = ("mesh", "assembly", "factorisation", "loads", "solves")
"""The timed stages of a body: meshing, assembly (constraints included), factorisation,
building the load and read-out vectors (locating their points), the solves."""


@dataclass
class FeTimings:
    """Wall and CPU time of each stage (s), summed over the bodies and per body, and the
    model sizes.

    The CPU time is the process's (all threads: PARDISO runs on every core), so on a shared
    machine it is the steadier figure; with the bodies built side by side
    (:data:`OVERLAP_BODIES`) a stage's CPU time also counts the other body's thread meanwhile.
    Use :meth:`stage` to time one.
    """

    mesh: float = 0.0
    assembly: float = 0.0
    factorisation: float = 0.0
    solves: float = 0.0
    n_rhs: int = 0
    dofs: dict = field(default_factory=dict)  # free dofs of each body (the model's size)
    solved_dofs: dict = field(default_factory=dict)  # of the system factored (the half)
    loads: float = 0.0  # building the load and read-out vectors (locating their points)
    cpu: dict = field(default_factory=dict)
    per_body: dict = field(default_factory=dict)  # (body, stage) -> [wall s, CPU s]

    @contextlib.contextmanager
    def stage(self, name: str, body: str):
        """Add the wall and CPU time of the ``with`` block to stage ``name`` of ``body``."""
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            setattr(self, name, getattr(self, name) + wall)
            self.cpu[name] = self.cpu.get(name, 0.0) + cpu
            entry = self.per_body.setdefault((body, name), [0.0, 0.0])
            entry[0] += wall
            entry[1] += cpu

    def merge(self, other: FeTimings) -> None:
        """Add the stages, sizes and loads of ``other`` (e.g. a body timed in a thread)."""
        for (body, name), (wall, cpu) in other.per_body.items():
            setattr(self, name, getattr(self, name) + wall)
            self.cpu[name] = self.cpu.get(name, 0.0) + cpu
            entry = self.per_body.setdefault((body, name), [0.0, 0.0])
            entry[0] += wall
            entry[1] += cpu
        self.dofs.update(other.dofs)
        self.solved_dofs.update(other.solved_dofs)
        self.n_rhs += other.n_rhs

    def as_dict(self) -> dict:
        """Flat figures: ``<stage>_s`` and ``cpu_<stage>_s`` summed over the bodies,
        ``<body>_<stage>_s`` and ``<body>_<stage>_cpu_s`` per body, ``rhs``, ``dofs_<body>``
        (free dofs of the body) and ``solved_dofs_<body>`` (of the system factored: its
        symmetric half, or the body)."""
        out = {"mesh_s": self.mesh, "assembly_s": self.assembly,
               "factorisation_s": self.factorisation, "loads_s": self.loads,
               "solves_s": self.solves,
               **{f"cpu_{k}_s": self.cpu.get(k, 0.0) for k in STAGES}}
        for (body, name), (wall, cpu) in self.per_body.items():
            out[f"{body}_{name}_s"] = wall
            out[f"{body}_{name}_cpu_s"] = cpu
        return {**out, "rhs": self.n_rhs, **{f"dofs_{k}": v for k, v in self.dofs.items()},
                **{f"solved_dofs_{k}": v for k, v in self.solved_dofs.items()}}


@dataclass
class FeBody:
    """One assembled, constrained and factored body.

    ``free`` are the free dofs of the matrix that was factored: the body's, or with
    ``mirror`` those of its symmetric half (:mod:`rackdyn.fem.mirror_symmetry`); loads and
    read-outs are given on the body's dofs and folded onto the half here.
    """

    name: str
    basis: object
    free: np.ndarray
    factor: object
    n_dofs: int
    mirror: MirrorSymmetry | None = None

    def _on_free(self, a) -> np.ndarray:
        """Load or read-out columns (N x m) as a dense block on the factored free dofs."""
        if self.mirror is not None:
            a = self.mirror.fold(a)
        B = a[self.free] if sp.issparse(a) else np.asarray(a)[self.free]
        # Fortran order: the solver passes column blocks to PARDISO without copying them
        return B.toarray(order="F") if sp.issparse(B) else np.asfortranarray(B)

    def solve(self, loads: sp.spmatrix | np.ndarray) -> np.ndarray:
        """Displacements (N x m) for load columns (N x m), constrained dofs zero (for a
        body solved on its half, the loads must be mirror-symmetric)."""
        B = self._on_free(loads)
        if self.mirror is None:
            u = np.zeros((self.basis.N, B.shape[1]))
            u[self.free] = self.factor.solve(B)
            return u
        v = np.zeros((self.mirror.n_half_dofs, B.shape[1]))
        v[self.free] = self.factor.solve(B)
        return self.mirror.expand(v)

    def readouts(self, measures: sp.spmatrix, loads: sp.spmatrix, progress=None) -> np.ndarray:
        """``measures^T K^-1 loads`` (m_measures x m_loads) over the free dofs, in m/N for unit
        loads (:meth:`rackdyn.fem.solvers.Factorization.bilinear`)."""
        return self.factor.bilinear(self._on_free(measures), self._on_free(loads),
                                    progress=progress)


def _width_rule(half: bool) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points in z / b and weights (``N_WIDTH``); with ``half`` only those
    below the mid-plane, with doubled weights (the rule is symmetric and ``N_WIDTH`` even)."""
    zq, wq = _gauss_segments(N_WIDTH)
    if not half:
        return zq, wq
    below = zq < 0.5
    return zq[below], 2.0 * wq[below]


def line_load_matrix(basis, points, directions, face_width, tolerance, half: bool = False):
    """Consistent load vectors (N x m) of unit forces spread along z over the face width.

    ``points`` (m, 2): the contact point in the transverse (x, y) plane; ``directions``
    (m, 3): unit force directions. Gauss-Legendre in z (``N_WIDTH`` points). ``half``: the
    points below the mid-plane z = b / 2 only, weighted twice: for a body mirror-symmetric
    about that plane this is the same load once folded onto the symmetric half
    (:meth:`rackdyn.fem.mirror_symmetry.MirrorSymmetry.fold`), at half the point location.
    """
    from .loads import point_load_matrix

    pts = np.asarray(points, dtype=float)
    dirs = np.asarray(directions, dtype=float)
    zq, wq = _width_rule(half)
    n_width = zq.size
    m = len(pts)
    P3 = np.repeat(pts, n_width, axis=0)
    Z = np.tile(zq * face_width, m)
    q = np.column_stack([P3, Z])
    P = point_load_matrix(basis, q, tolerance=tolerance)  # (3 m nq, N)
    coef = (np.repeat(dirs, n_width, axis=0) * np.tile(wq, m)[:, None]).ravel()
    rows = np.repeat(np.arange(m), 3 * n_width)
    W = sp.csr_matrix((coef, (rows, np.arange(3 * m * n_width))), shape=(m, 3 * m * n_width))
    return (W @ P).T.tocsc()


def chord_measure_matrix(basis, starts, ends, directions, face_width, tolerance,
                         half: bool = False):
    """Read-out vectors (N x m): the chord's straight-line fit evaluated at its start.

    For each chord from ``starts[i]`` (the contact point) to ``ends[i]`` (x, y in m), the
    displacement component along ``directions[i]`` is averaged with the least-squares
    intercept weights ``4 - 6 xi`` over the chord and uniformly over the face width.
    ``half``: as in :func:`line_load_matrix`.
    """
    from .loads import point_load_matrix

    a = np.asarray(starts, dtype=float)
    b = np.asarray(ends, dtype=float)
    dirs = np.asarray(directions, dtype=float)
    xi, wx = _gauss_segments(N_CHORD)
    zq, wz = _width_rule(half)
    n_width = zq.size
    m = len(a)
    # points: chord (xi) x width (z) for each read-out
    xy = a[:, None, :] + xi[None, :, None] * (b - a)[:, None, :]  # (m, nx, 2)
    pts = np.concatenate([
        np.repeat(xy[:, :, None, :], n_width, axis=2),
        np.broadcast_to((zq * face_width)[None, None, :, None], (m, N_CHORD, n_width, 1)),
    ], axis=-1).reshape(-1, 3)
    P = point_load_matrix(basis, pts, tolerance=tolerance)
    w = ((4.0 - 6.0 * xi) * wx)[:, None] * wz[None, :]  # (nx, nz), sums to 1
    coef = (w[None, :, :, None] * dirs[:, None, None, :]).reshape(-1)
    rows = np.repeat(np.arange(m), N_CHORD * n_width * 3)
    W = sp.csr_matrix((coef, (rows, np.arange(len(coef)))), shape=(m, len(coef)))
    return (W @ P).T.tocsc()


def _assemble_body(name, mesh, case, element, fixed_facets, springs, timings, plane_z):
    """Constrain, assemble and factor a body; on its symmetric half when the mesh and the
    supports are mirror-symmetric about ``plane_z`` (m), the loads' symmetry plane."""
    from skfem.io.meshio import from_meshio

    from .assembly import assemble_free_upper, assemble_half_upper
    from .boundary_conditions import fixed_dofs, free_dofs
    from .hex_basis import dof_basis
    from .mirror_symmetry import mirror_symmetry
    from .solvers import factorize
    from .surface_springs import surface_spring_matrix

    E, nu = case.material.youngs_modulus, case.material.poisson_ratio
    with timings.stage("assembly", name):
        skm = from_meshio(mesh, ignore_orientation=True)
        basis = dof_basis(skm, element)
        fixed = np.unique(np.concatenate(
            [fixed_dofs(basis, f, comps) for f, comps in fixed_facets]))
        free = free_dofs(basis, fixed)
        timings.dofs[name] = int(len(free))
        mirror = mirror_symmetry(basis) if USE_MIRROR_SYMMETRY else None
        if mirror is not None and abs(mirror.plane_z - plane_z) > 1e-9 * _bbox_diagonal(skm):
            mirror = None  # symmetric, but not about the plane of the loads
        if mirror is not None:
            free = mirror.half_free_dofs(free)
            # only the upper triangle of (T^T K T)[free][:, free]: what Cholesky reads
            Kf = assemble_half_upper(basis, E, nu, mirror, free)
        else:
            Kf = assemble_free_upper(basis, E, nu, free)
        for facets, stiffness in springs:
            S = surface_spring_matrix(basis, facets, stiffness)
            S = S if mirror is None else mirror.fold_matrix(S)
            Kf = Kf + sp.triu(S[free][:, free])
        Kf = Kf.tocsr()
    with timings.stage("factorisation", name):
        fac = factorize(Kf, upper=True, dof_groups=free // 3)  # ordered on the mesh nodes
    timings.solved_dofs[name] = int(len(free))
    return FeBody(name, basis, free, fac, basis.N, mirror), skm


def _bbox_diagonal(skm) -> float:
    """Bounding-box diagonal of a mesh, m."""
    return float(np.linalg.norm(skm.p.max(axis=1) - skm.p.min(axis=1)))


def _support_names(mesh) -> list[str]:
    """The support patches' boundary groups of a meshio mesh (sorted names; from its field
    data, without converting the mesh)."""
    return sorted(k for k, (_, dim) in mesh.field_data.items()
                  if dim == 2 and k.startswith("support_"))


def build_rack_body(case: Case, size: float, element: str, bay: int | None,
                    timings: FeTimings) -> tuple[FeBody, object]:
    """Mesh, assemble, constrain and factor the supported rack segment (for a ladder rack,
    Riggenbach, its rungs between the two cheeks: :mod:`rackdyn.meshes.ladder_mesh`)."""
    from rackdyn.meshes.rack_systems import is_ladder

    if is_ladder(case):
        from rackdyn.meshes.ladder_mesh import build_ladder_mesh as build_mesh
    else:
        from rackdyn.meshes.rack_mesh import build_rack_mesh as build_mesh

    with _MESHING, timings.stage("mesh", "rack"):
        mesh = build_mesh(case, size=size, refine_bay=bay)
    names = _support_names(mesh)
    sup = case.supports
    rigid_v, rigid_l = math.isinf(sup.vertical_stiffness), math.isinf(sup.longitudinal_stiffness)
    fixed, springs = [], []
    comps = "z" + ("y" if rigid_v else "") + ("x" if rigid_l else "")
    for n in names:
        fixed.append((n, comps))
        if not (rigid_v and rigid_l):
            springs.append((n, (0.0 if rigid_l else sup.longitudinal_stiffness,
                                0.0 if rigid_v else sup.vertical_stiffness, 0.0)))
    return _assemble_body("rack", mesh, case, element, fixed, springs, timings,
                          0.5 * pinion_rack_geometry(case).face_width)


#: Teeth between the outermost read-out tooth and a free sector cut. Measured (hex20, 15 mm,
#: 9-tooth sector): a loaded tooth with 1, 2, 3 teeth between it and the cut is 8-15 %,
#: 2-4.5 %, 0.5-0.9 % more compliant than the middle tooth; the effect falls about 4x per tooth,
#: so with 4 the read-out teeth are within about 0.2 % of a full ring.
SECTOR_MARGIN = 4


def pinion_sector_teeth(geo: PinionRackGeometry) -> int:
    """Teeth of the FE pinion sector, ``2 (max_pairs - 1 + SECTOR_MARGIN) + 1`` (11 for the
    default case): the loaded middle tooth, the ``max_pairs - 1`` read-out teeth on each side
    that can carry the other pairs in contact, and ``SECTOR_MARGIN`` teeth beyond them so
    that no free cut is near a tooth that is loaded or read."""
    return 2 * (geo.max_pairs - 1 + SECTOR_MARGIN) + 1


def build_pinion_body(case: Case, size: float, element: str,
                      timings: FeTimings, teeth: int | None = None) -> tuple[FeBody, object]:
    """Mesh, assemble, clamp (bore) and factor the pinion sector (``teeth`` teeth, default
    :func:`pinion_sector_teeth`)."""
    from rackdyn.meshes.pinion_mesh import build_pinion_mesh

    geo = pinion_rack_geometry(case)
    teeth = pinion_sector_teeth(geo) if teeth is None else teeth
    with _MESHING, timings.stage("mesh", "pinion"):
        mesh = build_pinion_mesh(case, size=size, teeth=teeth, refine=geo.max_pairs)
    return _assemble_body("pinion", mesh, case, element, [("bore", "xyz")], [], timings,
                          0.5 * geo.face_width)


# ----------------------------------------------------------------------------- rack


def rack_compliance(body: FeBody, geo: PinionRackGeometry, contact_x, contact_y, active,
                    timings: FeTimings, progress=None) -> np.ndarray:
    """Rack compliance matrices (n, k, k) in m/N between the loaded contacts of each position.

    Contacts beyond the segment are mapped onto it (the neighbouring segment is identical);
    contacts on different segments do not interact.
    """
    seg = np.floor(contact_x / geo.rack_length)
    local_x = contact_x - seg * geo.rack_length
    a = geo.pressure_angle
    n_dir = np.array([-math.cos(a), -math.sin(a), 0.0])  # force on the rack
    idx = np.argwhere(active)
    pts = np.column_stack([local_x[active], contact_y[active]])
    # chord across the rack tooth at the contact height: to the coast flank (-x side)
    half = geo.pitch / 4.0 + (geo.dedendum - (contact_y[active] - geo.rack_root_y)) * math.tan(a)
    ends = pts - np.column_stack([2.0 * half, np.zeros(len(pts))])
    dirs = np.broadcast_to(n_dir, (len(pts), 3))
    G = _readouts(body, geo, (pts, dirs), (pts, ends, dirs), timings, progress)
    n, k = active.shape
    slot = np.zeros((n, k), dtype=int)
    slot[idx[:, 0], idx[:, 1]] = np.arange(len(idx))
    C = G[slot[:, :, None], slot[:, None, :]]
    same = active[:, :, None] & active[:, None, :] & (seg[:, :, None] == seg[:, None, :])
    C = np.where(same, C, 0.0)
    return 0.5 * (C + C.transpose(0, 2, 1))


def _readouts(body, geo, loads, reads, timings, progress) -> np.ndarray:
    """Chord read-outs (n_read, n_load) in m/N under unit line loads.

    ``loads = (points, directions)``, ``reads = (points, chord ends, directions)``; entry
    (a, b) is the read-out a (chord from its point to its end) under the load b. Loads and
    read-outs within 5 % of a module of the meshed flank are snapped onto it.
    """
    tol = 0.05 * geo.module
    half = body.mirror is not None  # symmetric about b / 2: the points below it suffice
    with timings.stage("loads", body.name):
        F = line_load_matrix(body.basis, *loads, geo.face_width, tol, half=half)
        Mv = chord_measure_matrix(body.basis, *reads, geo.face_width, tol, half=half)
    with timings.stage("solves", body.name):
        G = body.readouts(Mv, F, progress)
    timings.n_rhs += F.shape[1]
    return G


# ----------------------------------------------------------------------------- pinion


def _pinion_flank(geo: PinionRackGeometry, radius, tooth: int):
    """Contact point, inward load direction and chord end on the drive flank of ``tooth``.

    Sector frame (rackdyn.meshes.pinion_mesh): the middle tooth along +y, tooth i at polar angle
    pi/2 + i 2 pi / z; the drive flank lies on the clockwise side, at polar angle
    phi_i - psi(rho).
    """
    from rackdyn.meshes.geometry import pinion_half_angle

    rho = np.asarray(radius, dtype=float)
    phi = math.pi / 2 + tooth * 2 * math.pi / geo.teeth
    psi = pinion_half_angle(geo, rho)
    ang = phi - psi
    pts = np.column_stack([rho * np.cos(ang), rho * np.sin(ang)])
    # involute normal: the line from the contact to its tangent point on the base circle;
    # the tangent point is at polar angle (phi - psi_b) + tan(alpha_rho) for this flank
    alpha = np.arccos(np.clip(geo.base_radius / rho, -1, 1))
    t_ang = phi - geo.base_half_angle + np.tan(alpha)
    tang = np.column_stack([geo.base_radius * np.cos(t_ang), geo.base_radius * np.sin(t_ang)])
    d = tang - pts
    norm = np.linalg.norm(d, axis=1)
    # at the base circle the normal is tangential; use the circle tangent there
    tangential = np.column_stack([np.sin(ang), -np.cos(ang)])  # clockwise unit vector
    d = np.where(norm[:, None] > 1e-9, d / np.maximum(norm, 1e-300)[:, None], -tangential)
    # the force on the pinion pushes into the tooth: from the flank toward the centreline
    into = np.column_stack([-np.sin(ang), np.cos(ang)])  # counter-clockwise = toward centre
    d = d * np.sign(np.sum(d * into, axis=1))[:, None]
    # chord: perpendicular to the tooth centreline, to the mirror point on the coast flank
    perp = np.array([math.sin(phi), -math.cos(phi)])  # toward the drive (clockwise) side
    off = pts @ perp
    ends = pts - 2.0 * off[:, None] * perp[None, :]
    dirs = np.column_stack([d, np.zeros(len(d))])
    return pts, dirs, ends


def pinion_radius_grid(geo: PinionRackGeometry, n_radii: int) -> np.ndarray:
    """Contact coordinates s (m) along the line of action covering the whole path of contact,
    from the pinion tip (s_end) to the form circle (s_start)."""
    return np.linspace(geo.s_end, geo.s_start, n_radii)


def pinion_compliance_grid(body: FeBody, geo: PinionRackGeometry, s_grid, timings: FeTimings,
                           progress=None, loaded: int = 0, reach: int | None = None
                           ) -> np.ndarray:
    """Pinion compliance grid G (2 reach + 1, n_s, n_s) in m/N.

    G[reach + d, i, j]: read-out on sector tooth ``loaded + d`` at s_grid[i] under a unit load
    on tooth ``loaded`` at s_grid[j] (default: the middle tooth; reach = max_pairs - 1). The
    contact radii are those of the line of action, sqrt(r_b^2 + (r sin a - s)^2), down to the
    form circle at s_start: the meshed involute starts there, so no radius is clamped.
    """
    reach = geo.max_pairs - 1 if reach is None else reach
    rho = pinion_contact_radius(geo, s_grid)
    load_pts, load_dirs, _ = _pinion_flank(geo, rho, loaded)
    reads = [_pinion_flank(geo, rho, loaded + d) for d in range(-reach, reach + 1)]
    read = tuple(np.vstack([r[i] for r in reads]) for i in (0, 2, 1))  # points, ends, dirs
    G = _readouts(body, geo, (load_pts, load_dirs), read, timings, progress)
    n = len(s_grid)
    return G.reshape(2 * reach + 1, n, n)


def _pair_grid(grid_C, d: int) -> np.ndarray:
    """Symmetrised compliance (n_s, n_s) between a read-out tooth p and a loaded tooth
    p - d: (G_d + G_{-d}^T) / 2 (the chord read-out is not the load's work-conjugate)."""
    reach = (grid_C.shape[0] - 1) // 2
    return 0.5 * (grid_C[reach + d] + grid_C[reach - d].T)


def _interp_weights(grid, s):
    """Linear interpolation indices and weights of s on a uniform grid."""
    u = (np.clip(s, grid[0], grid[-1]) - grid[0]) / (grid[1] - grid[0])
    i0 = np.clip(np.floor(u).astype(int), 0, len(grid) - 2)
    return i0, u - i0


def pinion_compliance_at(grid_C, s_grid, s, tooth):
    """Pinion compliance matrices (n, k, k) for contacts at ``s`` on sector teeth ``tooth``.

    ``tooth`` (n, k): tooth offsets of the pairs from the middle tooth, |offset| <= reach.
    The self-compliance of a pair (a = b) is a cubic spline through the diagonal G_0(i, i)
    (exact at the nodes; a bilinear patch would mix in the smaller (i, i+1) entries and
    under-read it between nodes); the coupling of pairs on different teeth is bilinear in
    (s_a, s_b). ``s`` must lie on the grid's span (the path of contact).
    """
    from scipy.interpolate import CubicSpline

    tol = 1e-9 * (s_grid[-1] - s_grid[0])
    if np.any((s < s_grid[0] - tol) | (s > s_grid[-1] + tol)):
        raise ValueError("pinion contact s outside the compliance grid (the path of contact)")
    reach = (grid_C.shape[0] - 1) // 2
    if np.any(np.abs(tooth) > reach) or np.any(np.ptp(tooth, axis=1) > reach):
        raise ValueError(f"pinion tooth offsets (or their differences) beyond the read-out "
                         f"reach {reach}")
    i0, w = _interp_weights(s_grid, s)
    n, k = s.shape
    C = np.zeros((n, k, k))
    diag = CubicSpline(s_grid, np.diagonal(_pair_grid(grid_C, 0)))
    for a in range(k):
        C[:, a, a] = diag(np.clip(s[:, a], s_grid[0], s_grid[-1]))
        for b in range(k):
            if a == b:
                continue
            acc = np.zeros(n)
            for d in np.unique(tooth[:, a] - tooth[:, b]):
                G = _pair_grid(grid_C, int(d))
                sel = (tooth[:, a] - tooth[:, b]) == d
                for da, wa in ((0, 1 - w[:, a]), (1, w[:, a])):
                    for db, wb in ((0, 1 - w[:, b]), (1, w[:, b])):
                        acc = acc + np.where(sel, wa * wb * G[i0[:, a] + da, i0[:, b] + db], 0.0)
            C[:, a, b] = acc
    return C


def _sector_teeth(s, active, reach: int = 1):
    """Tooth offset of each pair from the pair nearest the pitch point (pinion tooth i meshes
    rack tooth k + i when the reference tooth meshes k; columns ordered by rack tooth).

    Only differences of offsets matter (rotational symmetry); inactive columns are clipped to
    the read-out reach and masked by the caller.
    """
    n, k = s.shape
    dist = np.where(active, np.abs(s), np.inf)
    mid = np.argmin(dist, axis=1)
    tooth = np.arange(k)[None, :] - mid[:, None]
    return np.clip(tooth, -reach, reach)


# ----------------------------------------------------------------------------- curve


def fe_compliances(case: Case, positions, size: float, element: str, bay, n_radii: int = 25,
                   progress: bool = True):
    """Rack and pinion compliance matrices at every position (cached)."""
    geo = pinion_rack_geometry(case)
    if geo.s_start > geo.s_base_tangent + 1e-12:
        raise CaseError(
            f"[gear] contact_path = {case.gear.contact_path!r}: the path of contact starts at "
            f"s = {geo.s_start * 1e3:.2f} mm, past the pinion's base-tangent point "
            f"({geo.s_base_tangent * 1e3:.2f} mm) where the pinion has no involute; the FE "
            f"pinion is loaded on its involute only (use 'form_circle', or a profile shift "
            f"x >= {geo.min_shift_no_undercut:.3f} with 'full_addendum')"
        )
    cs = contact_states(geo, positions)
    key = fe_cache.cache_key(case, positions=positions, size=size, element=element, bay=bay,
                             n_radii=n_radii, model=FE_MODEL)
    hit = fe_cache.load(key)
    if hit is not None:
        return cs, hit, True
    timings = FeTimings()
    bar = _progress_bar(progress, int(cs.active.sum()) + n_radii)
    try:
        C_rack, (s_grid, grid) = _both_bodies(
            lambda t: _rack_part(case, size, element, bay, geo, cs, t, bar),
            lambda t: _pinion_part(case, size, element, geo, n_radii, t, bar), timings)
    finally:
        if bar is not None:
            bar.close()
    result = {"C_rack": C_rack, "pinion_grid": grid, "s_grid": s_grid,
              "timings_json": np.array(json.dumps(timings.as_dict()))}
    fe_cache.store(key, result)
    result["timings_obj"] = timings
    return cs, result, False


def _rack_part(case, size, element, bay, geo, cs, timings, bar) -> np.ndarray:
    """The rack compliance matrices of every position (its factor freed after)."""
    rack, _ = build_rack_body(case, size, element, bay, timings)
    try:
        return rack_compliance(rack, geo, cs.contact_x, cs.contact_y, cs.active, timings, bar)
    finally:
        rack.factor.release()


def _pinion_part(case, size, element, geo, n_radii, timings, bar):
    """The pinion's contact coordinates and compliance grid (its factor freed after)."""
    pinion, _ = build_pinion_body(case, size, element, timings)
    try:
        s_grid = pinion_radius_grid(geo, n_radii)
        return s_grid, pinion_compliance_grid(pinion, geo, s_grid, timings, bar)
    finally:
        pinion.factor.release()


def _both_bodies(rack_part, pinion_part, timings: FeTimings):
    """``(rack_part(timings), pinion_part(timings))``: with :data:`OVERLAP_BODIES` the pinion
    in a second thread (its PARDISO calls on one thread), timed apart and merged."""
    if not OVERLAP_BODIES:
        return rack_part(timings), pinion_part(timings)
    from .solvers import pardiso_threads

    pinion_timings = FeTimings()

    def beside():
        with pardiso_threads(1):
            return pinion_part(pinion_timings)

    with ThreadPoolExecutor(max_workers=1) as pool:  # the exit waits for the pinion
        pending = pool.submit(beside)
        rack = rack_part(timings)
        pinion = pending.result()
    timings.merge(pinion_timings)
    return rack, pinion


def _progress_bar(enabled: bool, total: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="FE solves", unit="rhs", leave=False)


def fe_curve(case: Case, span: str = "bay", n_positions: int | None = None,
             size: float | None = None, element: str | None = None, bay: int | None = None,
             progress: bool = True, positions=None) -> StiffnessCurve:
    """Mesh stiffness k_m(x) by the 3D FE method (see the module docstring).

    Parameters
    ----------
    case : the case (material, geometry, supports; FE size/element from [stiffness])
    span : "bay" (default; the rack mesh is refined in that bay) or "segment"
    n_positions : positions over the span (default: fe_positions_per_pitch per pitch)
    size : m -- element size at the loaded flanks (default case.stiffness.fe_mesh_size)
    element : "hex8", "hex20" (default) or "hex27"
    bay : support bay index for span="bay"
    """
    geo = pinion_rack_geometry(case)
    st = case.stiffness
    size = st.fe_mesh_size if size is None else float(size)
    element = st.fe_element if element is None else element
    if positions is None:
        if span == "bay":
            bay = default_bay(geo) if bay is None else bay
        X = curve_positions(geo, span, st.fe_positions_per_pitch, bay, n_positions)
    else:
        X = np.asarray(positions, dtype=float)
    refine = bay if span == "bay" else None
    cs, res, cached = fe_compliances(case, X, size, element, refine, progress=progress)
    reach = (res["pinion_grid"].shape[0] - 1) // 2
    tooth = _sector_teeth(cs.s, cs.active, reach)
    s_on_path = np.where(cs.active, cs.s, res["s_grid"][0])
    C_p = pinion_compliance_at(res["pinion_grid"], res["s_grid"], s_on_path, tooth)
    hz = hertz_compliance(case.material.youngs_modulus, case.material.poisson_ratio,
                          geo.face_width)
    both = cs.active[:, :, None] & cs.active[:, None, :]
    C = np.where(both, res["C_rack"] + C_p, 0.0)
    C = C + np.einsum("ni,ij->nij", np.where(cs.active, hz, 0.0), np.eye(C.shape[1]))
    k_mesh, share = mesh_stiffness_from_compliance(C, cs.active)
    diag = np.diagonal(C, axis1=1, axis2=2)
    pair_k = np.where(cs.active, 1.0 / np.where(cs.active, diag, 1.0), 0.0)
    meta = {"method": "3D FE (scikit-fem)", "case": case.source, "mesh_size_m": size,
            "element": element, "span": span, "bay": bay, "cached": cached,
            "supports": "rigid" if math.isinf(case.supports.vertical_stiffness) else "elastic"}
    if "timings_obj" in res:
        meta["timings"] = res["timings_obj"].as_dict()
    return StiffnessCurve("fe", X, k_mesh, pair_k, share, cs.pairs_in_contact, geo.pitch,
                          case.supports.spacing, meta)
