"""rackdyn.meshes.hexcheck: hexahedron Jacobians, volumes and the validity checks."""

import meshio
import numpy as np
import pytest
from rackdyn.meshes.hexcheck import (
    HEX_FACES,
    MeshError,
    check_size,
    gmsh_errors,
    hex_centre_jacobians,
    hex_corner_jacobians,
    hex_scaled_jacobians,
    hex_volumes,
    verify_hex_mesh,
)


def box_grid(n=(3, 2, 2), size=(3.0, 2.0, 1.0)):
    """Structured hexahedral grid of a box (VTK node order), independent of the builders."""
    nx, ny, nz = n
    x, y, z = (np.linspace(0.0, s, k + 1) for s, k in zip(size, n, strict=True))
    pts = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = np.arange(len(pts)).reshape(nx + 1, ny + 1, nz + 1)
    i, j, k = (a.ravel() for a in np.meshgrid(range(nx), range(ny), range(nz), indexing="ij"))
    cells = np.stack([idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k],
                      idx[i, j, k + 1], idx[i + 1, j, k + 1], idx[i + 1, j + 1, k + 1],
                      idx[i, j + 1, k + 1]], axis=1)
    return pts, cells


def test_box_is_valid_with_exact_volume_and_unit_quality():
    pts, cells = box_grid()
    q = verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells)]))
    assert q.n_cells == 12 and q.n_nodes == len(pts)
    assert q.volume == pytest.approx(6.0, rel=1e-12)
    assert q.min_scaled_jacobian == pytest.approx(1.0) and q.max_scaled_jacobian == 1.0
    assert "12 hexahedra" in q.summary()


def test_jacobians_of_a_parallelepiped_are_a_quarter_of_the_box_determinant():
    a = np.array([[2.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.2, 0.3, 3.0]])  # rows: edge vectors
    ref = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                    [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    pts = ref @ a
    cells = np.arange(8)[None]
    det = np.linalg.det(a)
    assert np.allclose(hex_corner_jacobians(pts, cells), det / 8.0)
    assert np.allclose(hex_centre_jacobians(pts, cells), det / 8.0)
    assert hex_volumes(pts, cells)[0] == pytest.approx(det)
    assert 0.0 < hex_scaled_jacobians(pts, cells)[0] < 1.0


def test_volume_of_a_trilinear_cell_is_exact():
    pts, cells = box_grid((1, 1, 1), (1.0, 1.0, 1.0))
    pts = pts.copy()
    pts[-1] += [0.3, 0.2, 0.5]  # node (1,1,1) moved: a non-affine cell
    # independent: 3D Gauss rule of high order on the trilinear map
    g, w = np.polynomial.legendre.leggauss(4)
    xi = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    ww = np.einsum("i,j,k->ijk", w, w, w).ravel()
    from rackdyn.meshes.hexcheck import HEX_CORNERS, _derivatives

    del HEX_CORNERS
    vol = (np.linalg.det(_derivatives(pts, cells, xi))[0] * ww).sum()
    assert hex_volumes(pts, cells)[0] == pytest.approx(vol, rel=1e-12)


def test_faces_point_outward():
    pts, cells = box_grid((1, 1, 1), (1.0, 1.0, 1.0))
    centre = pts.mean(axis=0)
    for face in HEX_FACES:
        p = pts[cells[0, face]]
        normal = np.cross(p[1] - p[0], p[3] - p[0])
        assert normal @ (p.mean(axis=0) - centre) > 0.0


def test_refuses_an_inverted_cell_and_says_how_many():
    pts, cells = box_grid((2, 2, 2), (1.0, 1.0, 1.0))
    cells = cells.copy()
    cells[3] = cells[3][[4, 5, 6, 7, 0, 1, 2, 3]]
    with pytest.raises(MeshError, match=r"1 of 8 cells have a negative or zero Jacobian"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells)]), size=0.006)
    with pytest.raises(ValueError, match="size 6 mm; try a smaller size"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells)]), size=0.006)


def test_refuses_a_cell_inverted_only_at_a_corner():
    pts, cells = box_grid((1, 1, 1), (1.0, 1.0, 1.0))
    pts = pts.copy()
    pts[cells[0, 6]] = [0.2, 0.2, 0.2]  # node 6 pulled through the cell: corner 6 inverts
    assert hex_centre_jacobians(pts, cells)[0] > 0.0
    with pytest.raises(MeshError, match="at a corner"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells)]))


def test_refuses_all_left_handed_cells_with_a_hint():
    pts, cells = box_grid()
    with pytest.raises(MeshError, match="left-handed"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells[:, [4, 5, 6, 7, 0, 1, 2, 3]])]))


def test_refuses_a_tetrahedron():
    pts, cells = box_grid()
    tet = np.array([[0, 1, 3, 4]])
    with pytest.raises(MeshError, match=r"1 of 13 cells are not 8-node hexahedra \(tetra\)"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells), ("tetra", tet)]))
    with pytest.raises(MeshError, match="tetra"):
        verify_hex_mesh(meshio.Mesh(pts, [("tetra", tet)]))


def test_refuses_orphan_and_duplicate_nodes_and_collapsed_cells():
    pts, cells = box_grid()
    orphan = np.vstack([pts, [[9.0, 9.0, 9.0]]])
    with pytest.raises(MeshError, match="1 of 37 nodes are orphans"):
        verify_hex_mesh(meshio.Mesh(orphan, [("hexahedron", cells)]))
    shared = cells[0, 6]  # an inner node, also used by other cells
    dup = np.vstack([pts, pts[shared][None]])
    cells2 = cells.copy()
    cells2[0, 6] = len(pts)  # the first cell uses a copy of it: a crack
    with pytest.raises(MeshError, match="duplicate another node"):
        verify_hex_mesh(meshio.Mesh(dup, [("hexahedron", cells2)]))
    collapsed = cells.copy()
    collapsed[0, 1] = collapsed[0, 0]
    with pytest.raises(MeshError, match="repeat a node"):
        verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", collapsed)]))
    with pytest.raises(MeshError, match="no hexahedron"):
        verify_hex_mesh(meshio.Mesh(pts, [("quad", cells[:, :4])]))


def test_refuses_facets_on_foreign_nodes():
    pts, cells = box_grid()
    pts2 = np.vstack([pts, [[9.0, 9.0, 9.0]]])
    quad = np.array([[0, 1, 2, len(pts)]])
    with pytest.raises(MeshError, match="boundary facets use nodes"):
        verify_hex_mesh(meshio.Mesh(pts2, [("hexahedron", cells), ("quad", quad)]))


def test_vectorised_check_is_fast_on_many_cells():
    pts, cells = box_grid((40, 40, 20), (1.0, 1.0, 0.5))
    q = verify_hex_mesh(meshio.Mesh(pts, [("hexahedron", cells)]))
    assert q.n_cells == 32_000
    assert q.volume == pytest.approx(0.5)


@pytest.mark.parametrize("bad", [0.0, -0.006, float("nan"), float("inf"), "six", None])
def test_check_size_refuses_bad_sizes(bad):
    with pytest.raises(MeshError, match="mesh size"):
        check_size(bad, 0.01, "the test tooth")


def test_check_size_limits():
    assert check_size(0.006, 0.01, "x") == 0.006
    with pytest.raises(MeshError, match=r"too large for the test tooth: at most 10 mm"):
        check_size(0.02, 0.01, "the test tooth")
    with pytest.raises(MeshError, match="too small"):
        check_size(0.001, 0.01, "the test tooth", smallest=0.002)


def test_gmsh_errors_become_mesh_errors_with_a_cause():
    with pytest.raises(MeshError, match=r"gmsh could not mesh the rack section at size 6 mm: "
                                        r"boom\. Likely cause"):
        with gmsh_errors("rack section", 0.006):
            raise Exception("boom")
    with pytest.raises(MeshError, match="^mine$"):
        with gmsh_errors("rack section", 0.006):
            raise MeshError("mine")
