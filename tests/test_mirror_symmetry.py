"""Tests of rackdyn.fem.mirror_symmetry and the half assembly: the symmetric half of a
mirror-symmetric body gives the whole body's displacements, compliances and FE curve.

The reference is always the whole body solved directly (no symmetry used), so a wrong sign,
weight, node map or dropped dof shows as a difference far above rounding.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from hex_meshes import block, distorted
from rackdyn.fem.assembly import assemble_half_upper, assemble_stiffness
from rackdyn.fem.boundary_conditions import clamp, fixed_dofs, free_dofs
from rackdyn.fem.hex_basis import dof_basis, dof_components
from rackdyn.fem.loads import point_load_matrix
from rackdyn.fem.mirror_symmetry import mirror_symmetry
from rackdyn.fem.surface_springs import surface_spring_matrix
from skfem import MeshHex

E, NU = 210e9, 0.3


def _bar(nz, z=None):
    """A bar 0.2 x 0.05 x 0.06 m, graded in x and y, ``nz`` layers across z (or the given
    z coordinates), clamped at x = 0 ("root")."""
    z = np.linspace(0.0, 0.06, nz + 1) if z is None else np.asarray(z)
    m = MeshHex.init_tensor(np.array([0.0, 0.03, 0.08, 0.14, 0.2]),
                            np.array([0.0, 0.02, 0.05]), z)
    return m.with_boundaries({"root": lambda x: np.isclose(x[0], 0.0),
                              "bottom": lambda x: np.isclose(x[1], 0.0)})


def _symmetric_loads(basis, plane):
    """Point forces at mirrored points with in-plane directions, summed pairwise (N x 3)."""
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(0.02, 0.2, 3), rng.uniform(0.0, 0.05, 3),
                           rng.uniform(0.0, 0.06, 3)])
    mirrored = pts.copy()
    mirrored[:, 2] = 2 * plane - mirrored[:, 2]
    forces = np.column_stack([rng.standard_normal((3, 2)), np.zeros(3)])
    P = point_load_matrix(basis, np.vstack([pts, mirrored]))  # (6 * 3, N)
    f = np.zeros((3 * 6, 3))
    for i in range(3):
        f[3 * i:3 * i + 3, i] = forces[i]
        f[3 * (i + 3):3 * (i + 3) + 3, i] = forces[i]
    return (P.T @ f)


@pytest.mark.parametrize(("element", "nz"), [("hex20", 3), ("hex20", 2), ("hex27", 2),
                                               ("hex8", 3)])
def test_half_solve_equals_the_whole_body(element, nz):
    """Odd layer counts put mid-edge nodes on the plane, even ones a node layer; hex27 adds
    face and interior nodes there. Displacements equal the whole body's to rounding."""
    mesh = _bar(nz)
    K, basis = assemble_stiffness(mesh, E, NU, element)
    free = clamp(basis, "root")
    F = _symmetric_loads(basis, 0.03)
    u = np.zeros((basis.N, F.shape[1]))
    u[free] = sla.spsolve(K[free][:, free].tocsc(), F[free])

    mirror = mirror_symmetry(basis)
    assert mirror is not None and mirror.plane_z == pytest.approx(0.03)
    half_free = mirror.half_free_dofs(free)
    assert half_free.size < 0.75 * free.size
    U = assemble_half_upper(basis, E, NU, mirror, half_free)
    assert sp.tril(U, -1).nnz == 0 and U.has_sorted_indices
    Kh = (U + U.T - sp.diags(U.diagonal())).tocsc()
    v = np.zeros((mirror.n_half_dofs, F.shape[1]))
    v[half_free] = sla.spsolve(Kh, mirror.fold(F)[half_free])
    err = np.abs(mirror.expand(v) - u).max() / np.abs(u).max()
    assert err < 4e-12, err  # measured 0.9e-13 to 7.2e-13
    # a symmetric field: u_z antisymmetric, zero on the plane
    comp = dof_components(basis)
    on_plane = np.repeat(mirror.on_plane, 3) & (comp == 2)
    assert on_plane.any() == (element != "hex8" or nz % 2 == 0)
    assert np.all(np.abs(u[on_plane]) < 1e-10 * np.abs(u).max())


def test_half_assembly_is_t_transpose_k_t():
    """The half's matrix from elements below the plane (x2) and across it (x1) equals the
    fold T^T K T of the whole matrix (every element once), to rounding."""
    mesh = _bar(3)
    K, basis = assemble_stiffness(mesh, E, NU, "hex20")
    mirror = mirror_symmetry(basis)
    half_free = mirror.half_free_dofs(free_dofs(basis, np.array([], dtype=int)))
    T = mirror.transform()
    want = sp.triu((T.T @ K @ T).tocsr()[half_free][:, half_free], format="csr")
    got = assemble_half_upper(basis, E, NU, mirror, half_free)
    assert abs(got - want).max() < 1.5e-15 * abs(want).max()  # measured 2.8e-16
    # K is mirror-symmetric (M K M = K, its x-z and y-z blocks change sign): it folds
    folded = sp.triu(mirror.fold_matrix(K)[half_free][:, half_free], format="csr")
    assert abs(folded - want).max() == 0.0
    # the elements counted: 2 below, 1 across (3 layers: one of each kind and one above)
    np.testing.assert_array_equal(np.unique(mirror.element_weight), [0.0, 1.0, 2.0])
    assert (mirror.element_weight == 2).sum() == (mirror.element_weight == 0).sum()


def test_springs_fold_and_asymmetric_ones_are_refused():
    mesh = _bar(3)
    K, basis = assemble_stiffness(mesh, E, NU, "hex20")
    mirror = mirror_symmetry(basis)
    S = surface_spring_matrix(basis, "bottom", [1e8, 2e8, 0.0])
    free = clamp(basis, "root")
    F = _symmetric_loads(basis, 0.03)
    u = np.zeros((basis.N, 3))
    u[free] = sla.spsolve((K + S)[free][:, free].tocsc(), F[free])
    hf = mirror.half_free_dofs(free)
    Kh = assemble_half_upper(basis, E, NU, mirror, hf)
    Kh = Kh + sp.triu(mirror.fold_matrix(S)[hf][:, hf])
    Kh = (Kh + Kh.T - sp.diags(Kh.diagonal())).tocsc()
    v = np.zeros((mirror.n_half_dofs, 3))
    v[hf] = sla.spsolve(Kh, mirror.fold(F)[hf])
    assert np.abs(mirror.expand(v) - u).max() < 1e-12 * np.abs(u).max()  # measured 2.0e-13
    one_side = surface_spring_matrix(basis, lambda x: np.isclose(x[1], 0) & (x[2] < 0.02), 1e8)
    with pytest.raises(ValueError, match="not mirror-symmetric"):
        mirror.fold_matrix(one_side)


def test_asymmetric_supports_are_refused():
    mesh = _bar(3)
    basis = dof_basis(mesh, "hex20")
    mirror = mirror_symmetry(basis)
    fixed = fixed_dofs(basis, lambda x: np.isclose(x[0], 0.0) & (x[2] < 0.025))
    with pytest.raises(ValueError, match="supports are not mirror-symmetric"):
        mirror.half_free_dofs(free_dofs(basis, fixed))


def test_geometry_and_elements_must_mirror_too():
    """Symmetric displacement nodes are not enough: a curved edge bulging on one side only
    (hex8 on quadratic geometry), or elements that are not each other's images (the same
    nodes, an upper layer of one long element and one short), make the mesh asymmetric."""
    from skfem import MeshHex2

    quad = MeshHex2.from_mesh(_bar(2))
    x = quad.doflocs.copy()
    top_edge = np.flatnonzero(np.isclose(x[2], 0.06) & np.isclose(x[1], 0.05)
                              & (x[0] > 0.0) & (x[0] < 0.03))
    x[1, top_edge] += 1e-3  # an edge midpoint of the top face only
    assert mirror_symmetry(dof_basis(MeshHex2(x, quad.t), "hex8")) is None
    box = MeshHex.init_tensor(np.arange(4.0), np.arange(2.0), np.arange(3.0))
    p = box.p
    node_at = {tuple(np.round(p[:, n], 9)): n for n in range(p.shape[1])}

    def cell(x0, x1, z0, z1):  # a hexahedron [x0, x1] x [0, 1] x [z0, z1] of the box's nodes
        return [node_at[(x, y, z)] for z in (z0, z1) for y in (0.0, 1.0) for x in (x0, x1)]

    # every node used and mirrored (plane z = 1), but the upper layer is two long, overlapping
    # elements, none of them the image of a lower one
    cells = [cell(0.0, 1.0, 0.0, 1.0), cell(1.0, 2.0, 0.0, 1.0), cell(2.0, 3.0, 0.0, 1.0),
             cell(0.0, 2.0, 1.0, 2.0), cell(1.0, 3.0, 1.0, 2.0)]
    order = [0, 2, 1, 4, 3, 6, 5, 7]  # scikit-fem's corner order
    odd = MeshHex(p, np.array(cells)[:, order].T)
    assert mirror_symmetry(dof_basis(odd, "hex8")) is None
    assert mirror_symmetry(dof_basis(box, "hex8")) is not None


@pytest.mark.parametrize("mesh", [
    _bar(3, z=[0.0, 0.01, 0.03, 0.06]),  # graded across z: no mirror image of the nodes
    distorted(),
    block(2, 2, 2),
], ids=["graded", "distorted", "box"])
def test_only_symmetric_meshes_are_found_symmetric(mesh):
    basis = dof_basis(mesh, "hex20")
    found = mirror_symmetry(basis)
    if mesh.nelements == 8:  # the regular box is symmetric about z = 0.5
        assert found is not None and found.plane_z == pytest.approx(0.5)
    else:
        assert found is None


def test_fe_curve_on_the_half_equals_the_whole_model(tmp_path, monkeypatch):
    """The default case's FE curve, rack on elastic supports: the half models (3 layers
    across the face width at 12 mm, mid-edge nodes on the plane) give the whole models' rack
    compliances, pinion grid and k_m to rounding (on the default 6 mm mesh, with rigid
    supports, k_m differed by 1.5e-13 relative)."""
    from rackdyn.fem import fe_stiffness
    from rackdyn.meshes.case import default_case
    from rackdyn.meshes.geometry import contact_states, pinion_rack_geometry

    case = default_case().replace("supports", vertical_stiffness=2e9)
    geo = pinion_rack_geometry(case)
    x = np.linspace(0.6, 0.6 + geo.pitch, 7)
    out = {}
    for use in (True, False):
        monkeypatch.setattr(fe_stiffness, "USE_MIRROR_SYMMETRY", use)
        monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path / str(use)))
        _, res, cached = fe_stiffness.fe_compliances(case, x, 0.012, "hex20", 1,
                                                     progress=False)
        assert not cached
        curve = fe_stiffness.fe_curve(case, positions=x, size=0.012, bay=1, progress=False)
        assert curve.metadata["cached"]  # the same entry
        out[use] = (res, res["timings_obj"].solved_dofs, curve)
    (half, half_dofs, half_curve), (whole, whole_dofs, whole_curve) = out[True], out[False]
    # the model's free dofs are the whole body's either way; the half solves fewer
    assert half["timings_obj"].dofs == whole["timings_obj"].dofs == whole_dofs
    assert half_dofs["rack"] < 0.7 * whole_dofs["rack"]
    assert half_dofs["pinion"] < 0.7 * whole_dofs["pinion"]
    active = contact_states(geo, x).active
    assert active.sum() >= 7
    for key, tol in (("C_rack", 1.5e-12), ("pinion_grid", 2.5e-13)):  # measured 2.9e-13, 4.8e-14
        a, b = half[key], whole[key]
        assert np.abs(a - b).max() < tol * np.abs(b).max(), key
    rel = np.abs(half_curve.mesh_stiffness / whole_curve.mesh_stiffness - 1).max()
    assert rel < 8e-13, rel  # measured 1.6e-13


def test_the_half_and_the_whole_assembly_share_one_compiled_kernel():
    """The element node indices reach the assembly kernel as int64 with or without the
    mirror (whose node map is int64), so the FE curve's half assembly runs the one
    specialisation rackdyn compile's small whole assembly compiles (and builds ahead of
    time: rackdyn.app.kernels)."""
    from rackdyn.fem.hex_assembly import scatter_elasticity

    mesh = _bar(3)
    _, basis = assemble_stiffness(mesh, E, NU, "hex8")
    mirror = mirror_symmetry(basis)
    assemble_half_upper(basis, E, NU, mirror, mirror.half_free_dofs(
        free_dofs(basis, np.array([], dtype=int))))
    element_types = {str(sig[1]) for sig in scatter_elasticity.signatures}
    assert len(element_types) == 1, element_types
