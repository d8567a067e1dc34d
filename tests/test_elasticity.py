"""Tests of rackdyn.fem.elasticity: locking study on a cantilever and each function's contract."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from rackdyn.fem import elasticity as el
from skfem import MeshHex, MeshHex2, asm
from skfem.models.elasticity import linear_elasticity


def _block(nx=2, ny=2, nz=2, size=(1.0, 1.0, 1.0)):
    return MeshHex.init_tensor(
        *(np.linspace(0.0, s, n + 1) for s, n in zip(size, (nx, ny, nz), strict=True))
    )


def _distorted(seed=0):
    mesh = _block(2, 1, 2, (2.0, 1.0, 1.0))
    p = mesh.p + 0.08 * np.random.default_rng(seed).standard_normal(mesh.p.shape)
    return MeshHex(p, mesh.t)


def _curved():
    mesh = MeshHex2.from_mesh(_block(2, 1, 1, (2.0, 1.0, 1.0)))
    x = mesh.doflocs.copy()
    x[2] += 0.1 * np.sin(x[0]) * x[2]  # curved top face
    return MeshHex2(x, mesh.t)


def _solve(K, f, free):
    u = np.zeros(K.shape[0])
    u[free] = sla.spsolve(K[free][:, free].tocsc(), f[free])
    return u


# ------------------------------------------------------------------------------ locking


def _cantilever_error(element, length, n_length, n_depth, nu):
    """Relative error of the tip deflection against Timoshenko beam theory.

    Square section 1 x 1, fully clamped root face (all components), tip shear load as a
    uniform traction on the end face (resultant F), deflection measured work-conjugately
    (f^T u / F = average u_z over the end face).  Timoshenko: F L^3/(3EI) + F L/(κ G A) with
    Cowper's κ = 10(1+ν)/(12+11ν) for a rectangle (the 3D-elasticity shear coefficient
    for a rectangle; 5/6 for ν = 0).
    """
    E, F, h = 1000.0, 1.0, 1.0
    mesh = _block(n_length, n_depth, n_depth, (length, h, h))
    K, basis = el.assemble_stiffness(mesh, E, nu, element)
    free = el.clamp(basis, lambda x: np.isclose(x[0], 0.0))
    f = el.surface_load_vector(basis, lambda x: np.isclose(x[0], length), [0.0, 0.0, F])
    deflection = f @ _solve(K, f, free) / F
    G, inertia, area = E / (2 * (1 + nu)), h**4 / 12, h**2
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    exact = F * length**3 / (3 * E * inertia) + F * length / (kappa * G * area)
    return deflection / exact - 1.0


@pytest.mark.parametrize(
    ("length", "n_length", "nu"),
    [
        # ν = 0: no Poisson restraint at the clamp, beam theory is the 3D answer to ~0.01 %
        (10.0, 10, 0.0),
        # ν = 0.3: the clamped root face stops the lateral contraction there, which makes
        # the 3D beam stiffer by a relative amount ~ h/L (converged hex20: -0.71 % at
        # L/h = 10, -0.36 % at L/h = 20), so L/h = 20 keeps that effect small
        (20.0, 20, 0.3),
    ],
)
def test_cantilever_quadratic_elements_do_not_lock_hex8_does(length, n_length, nu):
    # 2 elements through depth and width, elements 1 x 0.5 x 0.5 (aspect ratio 2).
    # Measured: hex20 -0.03 % / -0.75 %, hex27 -0.03 % / -0.64 %, hex8 -33 % / -30 %.
    errors = {name: _cantilever_error(name, length, n_length, 2, nu) for name in el.ELEMENTS}
    assert abs(errors["hex20"]) < 0.01, errors
    assert abs(errors["hex27"]) < 0.01, errors
    # trilinear hexes lock: far too stiff.  Bound: 20 %, a third below the measured 30-33 %
    # so mesh-ordering details cannot flip it, and 20 times the quadratic elements' error.
    assert errors["hex8"] < -0.20, errors


def test_default_element_is_non_locking():
    assert el.DEFAULT_ELEMENT == "hex20"
    assert isinstance(el.element_for(), type(el.element_for("hex20")))


# ------------------------------------------------------------------------------ material


def test_lame_parameters_steel():
    lam, mu = el.lame_parameters(210e9, 0.3)
    assert mu == pytest.approx(210e9 / 2.6)
    assert lam == pytest.approx(210e9 * 0.3 / (1.3 * 0.4))


@pytest.mark.parametrize(
    ("E", "nu", "name"),
    [
        (-1.0, 0.3, "youngs_modulus"),
        (np.nan, 0.3, "youngs_modulus"),
        (1.0, 0.5, "poisson_ratio"),
        (1.0, -1.0, "poisson_ratio"),
    ],
)
def test_lame_parameters_rejects_bad_input(E, nu, name):
    with pytest.raises(ValueError, match=name):
        el.lame_parameters(E, nu)


def test_element_for_names_and_bad_name():
    assert el.element_for("hex8").doflocs.shape[0] == 8
    assert el.element_for("hex20").doflocs.shape[0] == 20
    assert el.element_for("hex27").doflocs.shape[0] == 27
    with pytest.raises(ValueError, match="element must be one of"):
        el.element_for("hex10")


# ------------------------------------------------------------------------------ assembly


@pytest.mark.parametrize(("mesh_factory", "element"), [(_distorted, "hex8"), (_curved, "hex20")])
def test_assembly_equals_scikit_fem(mesh_factory, element):
    mesh = mesh_factory()
    K, basis = el.assemble_stiffness(mesh, 2.0, 0.3, element)
    lam, mu = el.lame_parameters(2.0, 0.3)
    reference = asm(linear_elasticity(lam, mu), el.vector_basis(mesh, element)).tocsr()
    assert K.shape == (basis.N, basis.N)
    assert abs(K - reference).max() < 1e-12 * abs(reference).max()
    assert abs(K - K.T).max() == 0.0


@pytest.mark.parametrize(("mesh_factory", "element"), [(_distorted, "hex20"), (_curved, "hex27")])
def test_free_upper_assembly_equals_scikit_fem_restricted(mesh_factory, element):
    # reference: scikit-fem's own assembly, restricted to the free dofs, upper triangle
    mesh = mesh_factory()
    basis = el.dof_basis(mesh, element)
    free = el.clamp(basis, lambda x: np.isclose(x[0], x[0].min()))
    U = el.assemble_free_upper(basis, 2.0, 0.3, free)
    lam, mu = el.lame_parameters(2.0, 0.3)
    reference = asm(linear_elasticity(lam, mu), el.vector_basis(mesh, element)).tocsr()
    expected = sp.triu(reference[free][:, free], format="csr")
    assert U.shape == (free.size, free.size) and U.has_sorted_indices
    assert sp.tril(U, -1).nnz == 0
    assert abs(U - expected).max() < 1e-12 * abs(expected).max()
    # the same additions in the same order as the full matrix: bitwise equal
    K, _ = el.assemble_stiffness(mesh, 2.0, 0.3, element)
    assert (sp.triu(K[free][:, free], format="csr") != U).nnz == 0


def test_free_upper_assembly_rejects_unsorted_free():
    basis = el.dof_basis(_block(1, 1, 1))
    with pytest.raises(ValueError, match="free must be sorted unique dof indices"):
        el.assemble_free_upper(basis, 1.0, 0.3, np.array([3, 1, 2]))
    with pytest.raises(ValueError, match="free must be sorted unique dof indices"):
        el.assemble_free_upper(basis, 1.0, 0.3, np.array([0, basis.N]))


def test_assembly_rejects_a_folded_element():
    # pull one corner of the unit cube through the opposite face: the Jacobian determinant
    # changes sign inside the element
    mesh = _block(1, 1, 1)
    p = mesh.p.copy()
    corner = np.flatnonzero(np.all(np.isclose(p, 1.0), axis=0))[0]
    p[:, corner] = [-0.5, -0.5, -0.5]
    with pytest.raises(ValueError, match="vanishing or sign-changing Jacobian"):
        el.assemble_stiffness(MeshHex(p, mesh.t), 1.0, 0.3)


def test_assemble_rejects_bad_arguments():
    mesh = _block(1, 1, 1)
    with pytest.raises(ValueError, match="intorder"):
        el.assemble_stiffness(mesh, 1.0, 0.3, intorder=0)
    with pytest.raises(ValueError, match="element"):
        el.assemble_stiffness(mesh, 1.0, 0.3, element="tet4")
    with pytest.raises(ValueError, match="youngs_modulus"):
        el.assemble_stiffness(mesh, 0.0, 0.3)
    with pytest.raises(ValueError, match="mesh"):
        el.assemble_stiffness("not a mesh", 1.0, 0.3)


def test_rigid_body_motion_has_zero_strain_energy():
    K, basis = el.assemble_stiffness(_distorted(), 210e9, 0.3)
    modes = el.rigid_body_modes(basis)
    energy = el.strain_energy(K, modes)
    assert energy.shape == (6,)
    scale = el.strain_energy(K, np.random.default_rng(1).standard_normal(basis.N))
    assert np.all(np.abs(energy) < 1e-12 * scale)
    translation = np.zeros(basis.N)
    translation[el.dof_components(basis) == 1] = 1e-3
    assert abs(el.strain_energy(K, translation)) < 1e-12 * scale


def test_strain_energy_is_half_u_k_u():
    K, basis = el.assemble_stiffness(_block(1, 1, 1), 1.0, 0.25)
    u = np.random.default_rng(2).standard_normal((basis.N, 3))
    assert el.strain_energy(K, u[:, 0]) == pytest.approx(0.5 * u[:, 0] @ (K @ u[:, 0]))
    np.testing.assert_allclose(el.strain_energy(K, u), 0.5 * np.einsum("ij,ij->j", u, K @ u))
    with pytest.raises(ValueError, match="u must have shape"):
        el.strain_energy(K, np.ones(3))


# ------------------------------------------------------------------------------ points


def _linear_field(basis, A, c):
    x = basis.doflocs  # (3, N)
    comp = el.dof_components(basis)
    return np.einsum("ij,jn->in", A, x)[comp, np.arange(basis.N)] + c[comp]


def test_point_load_matrix_interpolates_linear_field_on_curved_mesh():
    mesh = _curved()
    basis = el.dof_basis(mesh, "hex27")
    rng = np.random.default_rng(3)
    A, c = rng.standard_normal((3, 3)), rng.standard_normal(3)
    u = _linear_field(basis, A, c)
    pts = np.column_stack([rng.uniform(0, 2, 50), rng.uniform(0, 1, 50), rng.uniform(0, 0.9, 50)])
    # plus points on every face of every element, the curved top surface included: mapped
    # from reference points with one coordinate 0 or 1 (the mesh surface is the quadratic
    # interpolant of the analytic one, so analytic surface points would lie off it)
    ref = np.tile(rng.uniform(0.0, 1.0, (3, 6)), (1, mesh.nelements))
    ref[np.tile(np.repeat(np.arange(3), 2), mesh.nelements), np.arange(ref.shape[1])] = np.tile(
        [0.0, 1.0], 3 * mesh.nelements
    )
    tind = np.repeat(np.arange(mesh.nelements), 6)
    on_faces = mesh._mapping().F(ref[:, :, None], tind=tind)[:, :, 0].T
    pts = np.vstack([pts, on_faces])
    P = el.point_load_matrix(basis, pts)
    assert P.shape == (3 * pts.shape[0], basis.N)
    np.testing.assert_allclose((P @ u).reshape(-1, 3), pts @ A.T + c, atol=1e-10)


def test_point_load_matrix_matches_scikit_fem_probes():
    # a graded box: scikit-fem's own finder (split into tetrahedra, clipped Newton) fails on
    # the distorted mesh with non-planar faces and on curved MeshHex2 elements
    mesh = MeshHex.init_tensor([0.0, 0.3, 2.0], [0.0, 0.8, 1.0], [0.0, 0.1, 0.5, 1.0])
    basis = el.dof_basis(mesh, "hex20")
    pts = np.array([[0.5, 0.5, 0.5], [1.5, 0.4, 0.3], [1.0, 0.6, 0.7]])
    u = np.random.default_rng(5).standard_normal(basis.N)
    ours = (el.point_load_matrix(basis, pts) @ u).reshape(-1, 3).T.ravel()  # component-major
    np.testing.assert_allclose(ours, basis.probes(pts.T) @ u, atol=1e-12)


def test_point_load_vector_sums_to_force():
    basis = el.dof_basis(_block(2, 2, 2), "hex20")
    f = el.point_load_vector(basis, [0.3, 0.7, 0.2], [1.0, -2.0, 3.0])
    comp = el.dof_components(basis)
    np.testing.assert_allclose([f[comp == c].sum() for c in range(3)], [1.0, -2.0, 3.0])


def test_locate_points_outside_and_tolerance():
    mesh = _block(2, 2, 2)
    with pytest.raises(ValueError, match="outside the mesh"):
        el.locate_points(mesh, [[0.5, 0.5, 1.2]])
    loc = el.locate_points(mesh, [[0.5, 0.5, 1.0 + 1e-4]], tolerance=1e-3)
    assert loc.distance[0] == pytest.approx(1e-4)
    ref = loc.reference[:, 0]
    assert np.all((ref >= 0) & (ref <= 1)) and np.any(np.isclose(ref, 0) | np.isclose(ref, 1))
    with pytest.raises(ValueError, match="points must have shape"):
        el.locate_points(mesh, np.ones((4, 2)))
    with pytest.raises(ValueError, match="tolerance"):
        el.locate_points(mesh, [0.5, 0.5, 0.5], tolerance=-1.0)


# ------------------------------------------------------------------------------ lines


def test_line_load_vector_sums_to_total_force():
    basis = el.dof_basis(_distorted(), "hex20")
    d = np.array([0.0, 3.0, 4.0])
    f = el.line_load_vector(basis, [0.4, 0.3, 0.5], [1.6, 0.7, 0.5], d, total_force=2.5)
    comp = el.dof_components(basis)
    np.testing.assert_allclose([f[comp == c].sum() for c in range(3)], 2.5 * d / 5.0, atol=1e-12)


def test_line_average_of_uniform_and_linear_fields():
    basis = el.dof_basis(_curved(), "hex20")
    u0 = np.array([1.0, -2.0, 0.5])
    uniform = u0[el.dof_components(basis)]
    start, end, d = [0.0, 0.2, 0.3], [2.0, 0.9, 0.6], np.array([1.0, 1.0, 0.0])
    avg = el.line_average_displacement(basis, uniform, start, end, d)
    assert avg == pytest.approx(u0 @ d / np.sqrt(2.0))
    # a linear field averages to its value at the midpoint; two fields at once
    A = np.random.default_rng(6).standard_normal((3, 3))
    lin = _linear_field(basis, A, np.zeros(3))
    both = el.line_average_displacement(basis, np.column_stack([uniform, lin]), start, end, d)
    mid = 0.5 * (np.array(start) + np.array(end))
    np.testing.assert_allclose(both, [u0 @ d, (A @ mid) @ d] / np.sqrt(2.0), atol=1e-10)


def test_line_quadrature_weights_and_bad_input():
    pts, w = el.line_quadrature([0, 0, 0], [2, 0, 0], 7)
    assert pts.shape == (9, 3) and w.sum() == pytest.approx(1.0)
    assert (w * pts[:, 0] ** 5).sum() == pytest.approx(2.0**5 / 6)  # exact to degree 5
    with pytest.raises(ValueError, match="n_samples"):
        el.line_quadrature([0, 0, 0], [1, 0, 0], 2)
    with pytest.raises(ValueError, match="start and end must differ"):
        el.line_quadrature([0, 0, 0], [0, 0, 0], 6)
    basis = el.dof_basis(_block(1, 1, 1), "hex8")
    with pytest.raises(ValueError, match="direction"):
        el.line_load_vector(basis, [0, 0, 0], [1, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="total_force"):
        el.line_load_vector(basis, [0, 0, 0], [1, 0, 0], [0, 0, 1], total_force=np.inf)


# ------------------------------------------------------------------------------ surfaces


def test_surface_load_vector_sums_to_force_and_facet_area():
    mesh = _curved()
    basis = el.dof_basis(mesh, "hex20")
    top = lambda x: x[2] > 0.99  # noqa: E731
    assert el.facet_area(mesh, top) == pytest.approx(
        np.trapezoid(
            np.sqrt(1 + (0.1 * np.cos(np.linspace(0, 2, 2001))) ** 2), np.linspace(0, 2, 2001)
        ),
        rel=1e-4,
    )
    f = el.surface_load_vector(basis, top, [0.0, 1.0, -3.0])
    comp = el.dof_components(basis)
    np.testing.assert_allclose([f[comp == c].sum() for c in range(3)], [0.0, 1.0, -3.0])
    with pytest.raises(ValueError, match="total_force"):
        el.surface_load_vector(basis, top, [1.0, 2.0])
    with pytest.raises(ValueError, match="selects no facet"):
        el.surface_load_vector(basis, lambda x: x[0] > 5.0, [0.0, 0.0, 1.0])


def test_block_on_springs_moves_force_over_stiffness():
    mesh = _block(2, 2, 1, (1.0, 1.0, 0.5))
    K, basis = el.assemble_stiffness(mesh, 210e9, 0.3)
    bottom = lambda x: np.isclose(x[2], 0.0)  # noqa: E731
    k = np.array([1e6, 2e6, 5e6])  # N/m
    F = np.array([10.0, -20.0, 30.0])  # N
    Ks = el.surface_spring_matrix(basis, bottom, k)
    f = el.surface_load_vector(basis, bottom, F)
    u = sla.spsolve((K + Ks).tocsc(), f)
    comp = el.dof_components(basis)
    for c in range(3):  # uniform traction on the spring face: exact rigid translation F/k
        np.testing.assert_allclose(u[comp == c], F[c] / k[c], rtol=1e-8)
    # load on the opposite face: the (stiff) block still moves F/k, plus a tiny elastic part
    f_top = el.surface_load_vector(basis, lambda x: np.isclose(x[2], 0.5), [0.0, 0.0, F[2]])
    u_top = sla.spsolve((K + Ks).tocsc(), f_top)
    assert f_top @ u_top / F[2] == pytest.approx(F[2] / k[2], rel=1e-3)


def test_surface_spring_matrix_bad_stiffness():
    basis = el.dof_basis(_block(1, 1, 1), "hex8")
    with pytest.raises(ValueError, match="stiffness"):
        el.surface_spring_matrix(basis, lambda x: x[2] < 1e-9, -1.0)
    zero = el.surface_spring_matrix(basis, lambda x: x[2] < 1e-9, [0.0, 0.0, 0.0])
    assert zero.nnz == 0


# ------------------------------------------------------------------------------ dof sets


def test_clamp_and_fixed_dofs():
    basis = el.dof_basis(_block(2, 1, 1), "hex20")
    left = lambda x: np.isclose(x[0], 0.0)  # noqa: E731
    all_fixed = el.fixed_dofs(basis, left)
    z_fixed = el.fixed_dofs(basis, left, components="z")
    assert all_fixed.size == 3 * 8  # 4 vertices + 4 edge mid-nodes on the face
    assert z_fixed.size == 8 and np.all(el.dof_components(basis)[z_fixed] == 2)
    np.testing.assert_array_equal(el.fixed_dofs(basis, left, components=[2]), z_fixed)
    free = el.clamp(basis, left)
    assert free.size == basis.N - all_fixed.size
    assert np.intersect1d(free, all_fixed).size == 0
    assert np.all(np.abs(basis.doflocs[0, all_fixed]) < 1e-12)
    mask = np.zeros(basis.mesh.facets.shape[1], dtype=bool)
    mask[basis.mesh.facets_satisfying(left)] = True
    np.testing.assert_array_equal(el.clamp(basis, mask), free)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"components": "xw"}, "components"),
        ({"components": [3]}, "components"),
        ({"facets": lambda x: x[0] > 9.0}, "selects no facet"),
        ({"facets": [10**6]}, "facets"),
        ({"facets": None}, "facets"),
    ],
)
def test_fixed_dofs_bad_input(kwargs, match):
    basis = el.dof_basis(_block(1, 1, 1), "hex8")
    args = {"facets": lambda x: x[0] < 1e-9, "components": "xyz"} | kwargs
    with pytest.raises(ValueError, match=match):
        el.fixed_dofs(basis, args["facets"], args["components"])


def test_rigid_body_modes_restricted_to_dofs():
    basis = el.dof_basis(_block(1, 1, 1), "hex8")
    free = np.arange(0, basis.N, 2)
    modes = el.rigid_body_modes(basis, free)
    assert modes.shape == (free.size, 6)
    assert np.linalg.matrix_rank(el.rigid_body_modes(basis)) == 6
