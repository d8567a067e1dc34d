"""Tests of rackdyn.fem.surface_springs: a block on springs."""

import numpy as np
import pytest
import scipy.sparse.linalg as sla
from hex_meshes import block
from rackdyn.fem.assembly import assemble_stiffness
from rackdyn.fem.hex_basis import dof_basis, dof_components
from rackdyn.fem.loads import surface_load_vector
from rackdyn.fem.surface_springs import surface_spring_matrix


def test_block_on_springs_moves_force_over_stiffness():
    mesh = block(2, 2, 1, (1.0, 1.0, 0.5))
    K, basis = assemble_stiffness(mesh, 210e9, 0.3)
    bottom = lambda x: np.isclose(x[2], 0.0)  # noqa: E731
    k = np.array([1e6, 2e6, 5e6])  # N/m
    F = np.array([10.0, -20.0, 30.0])  # N
    Ks = surface_spring_matrix(basis, bottom, k)
    f = surface_load_vector(basis, bottom, F)
    u = sla.spsolve((K + Ks).tocsc(), f)
    comp = dof_components(basis)
    for c in range(3):  # uniform traction on the spring face: exact rigid translation F/k
        np.testing.assert_allclose(u[comp == c], F[c] / k[c], rtol=6e-10)  # 1.2e-10
    # load on the opposite face: the (stiff) block still moves F/k, plus a tiny elastic part
    f_top = surface_load_vector(basis, lambda x: np.isclose(x[2], 0.5), [0.0, 0.0, F[2]])
    u_top = sla.spsolve((K + Ks).tocsc(), f_top)
    assert f_top @ u_top / F[2] == pytest.approx(F[2] / k[2], rel=6e-5)  # 1.2e-5


def test_surface_spring_matrix_bad_stiffness():
    basis = dof_basis(block(1, 1, 1), "hex8")
    with pytest.raises(ValueError, match="stiffness"):
        surface_spring_matrix(basis, lambda x: x[2] < 1e-9, -1.0)
    zero = surface_spring_matrix(basis, lambda x: x[2] < 1e-9, [0.0, 0.0, 0.0])
    assert zero.nnz == 0
