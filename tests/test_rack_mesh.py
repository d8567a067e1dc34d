"""rackdyn.meshes.rack_mesh (and the files and groups of meshes.mesh_io) on coarse rack meshes."""

import math

import meshio
import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.hexcheck import MeshError, hex_volumes, verify_hex_mesh
from rackdyn.meshes.mesh_io import (
    group_cells,
    group_facets,
    group_names,
    physical_group,
    read_mesh,
    write_mesh,
)
from rackdyn.meshes.rack_mesh import bay_teeth, build_rack_mesh, z_layers

COARSE = 0.012  # m


@pytest.fixture(scope="module")
def case():
    return default_case()


@pytest.fixture(scope="module")
def rack(case):
    return build_rack_mesh(case, COARSE)


def study_rack():
    """The default rack from the study's numbers (docs/theory/system.md) (independent of
    rackdyn.meshes.geometry)."""
    m = 31.831e-3
    p = math.pi * m
    a = math.radians(14.0)
    ha, hf = 0.9 * m, (0.9 + 0.166) * m
    return dict(p=p, a=a, ha=ha, hf=hf, teeth=24, base=0.060, b=0.060,
                supports=[0.0, 0.6, 1.2, 1.8, 2.4], patch=0.080)


def facet_normals(mesh, facets):
    p = mesh.points[facets]
    n = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    return n / np.linalg.norm(n, axis=1)[:, None]


def test_all_cells_are_valid_hexahedra(rack):
    q = verify_hex_mesh(rack, COARSE)
    assert [b.type for b in rack.cells][0] == "hexahedron"
    assert {b.type for b in rack.cells} == {"hexahedron", "quad"}
    assert q.min_scaled_jacobian > 0.1
    assert q.n_nodes == len(rack.points)


def test_physical_groups_present_and_non_empty(rack):
    names = set(group_names(rack))
    want = ({"volume", "bottom", "ends"} | {f"support_{j}" for j in range(5)}
            | {f"drive_flank_{k}" for k in range(24)} | {f"coast_flank_{k}" for k in range(24)})
    assert want <= names
    for name in want - {"volume"}:
        assert len(group_facets(rack, name)) > 0, name
    assert len(group_cells(rack)) == len(rack.cells_dict["hexahedron"])


def test_volume_equals_base_plus_trapezoidal_teeth(rack):
    r = study_rack()
    depth = r["ha"] + r["hf"]
    root_w = r["p"] / 2 + 2 * r["hf"] * math.tan(r["a"])
    tip_w = r["p"] / 2 - 2 * r["ha"] * math.tan(r["a"])
    area = r["teeth"] * r["p"] * r["base"] + r["teeth"] * 0.5 * (root_w + tip_w) * depth
    vol = hex_volumes(rack.points, rack.cells_dict["hexahedron"]).sum()
    # straight boundaries only: the mesh is exact up to round-off, whatever the size
    assert vol == pytest.approx(area * r["b"], rel=1e-9)


def test_extent_of_the_segment(rack):
    r = study_rack()
    lo, hi = rack.points.min(axis=0), rack.points.max(axis=0)
    assert lo == pytest.approx([0.0, -r["hf"] - r["base"], 0.0], abs=1e-12)
    assert hi == pytest.approx([r["teeth"] * r["p"], r["ha"], r["b"]], abs=1e-12)


def test_drive_flank_nodes_on_the_flank_line_and_facing_plus_x(rack):
    r = study_rack()
    for k in (0, 7, 23):
        f = group_facets(rack, f"drive_flank_{k}")
        x, y, _ = rack.points[np.unique(f)].T
        x_k = (k + 0.5) * r["p"] + r["p"] / 4  # crossing of y = 0 (no profile shift)
        assert np.abs(x - (x_k - y * math.tan(r["a"]))).max() < 1e-9
        assert y.min() == pytest.approx(-r["hf"]) and y.max() == pytest.approx(r["ha"])
        n = facet_normals(rack, f)
        assert np.allclose(n, [math.cos(r["a"]), math.sin(r["a"]), 0.0], atol=1e-9)
        c = group_facets(rack, f"coast_flank_{k}")
        xc, yc, _ = rack.points[np.unique(c)].T
        assert np.abs(xc - ((k + 0.5) * r["p"] - r["p"] / 4 + yc * math.tan(r["a"]))).max() \
            < 1e-9
        assert np.allclose(facet_normals(rack, c), [-math.cos(r["a"]), math.sin(r["a"]), 0])


def test_support_patches_at_the_supports_clipped_to_the_segment(rack):
    r = study_rack()
    length = r["teeth"] * r["p"]
    y_bottom = -r["hf"] - r["base"]
    for j, s in enumerate(r["supports"]):
        f = group_facets(rack, f"support_{j}")
        x, y, _ = rack.points[np.unique(f)].T
        assert np.allclose(y, y_bottom)
        assert x.min() == pytest.approx(max(s - r["patch"] / 2, 0.0), abs=1e-12)
        assert x.max() == pytest.approx(min(s + r["patch"] / 2, length), abs=1e-12)
        assert np.allclose(facet_normals(rack, f), [0.0, -1.0, 0.0])
    # bottom + patches tile the whole bottom face, without overlap
    names = ["bottom"] + [f"support_{j}" for j in range(5)]
    area = 0.0
    for name in names:
        p = rack.points[group_facets(rack, name)]
        area += 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1).sum()
    assert area == pytest.approx(length * r["b"], rel=1e-12)


def test_groups_do_not_overlap(rack):
    keys = [np.sort(group_facets(rack, n), axis=1) for n in group_names(rack) if n != "volume"]
    allk = np.concatenate(keys)
    assert len(np.unique(allk, axis=0)) == len(allk)


def test_refine_bay_refines_only_that_bay(case, rack):
    bay = build_rack_mesh(case, COARSE, refine_bay=2)
    verify_hex_mesh(bay)
    from rackdyn.meshes.geometry import pinion_rack_geometry

    teeth = bay_teeth(pinion_rack_geometry(case), 2)
    assert list(teeth) == list(range(11, 19))  # teeth 12..17 centred in 1.2..1.8 m, +1 each side

    def n_facets(mesh, k):
        return len(group_facets(mesh, f"drive_flank_{k}"))

    assert n_facets(bay, 14) == n_facets(rack, 14)
    assert n_facets(bay, 3) < n_facets(bay, 14)
    assert len(bay.cells_dict["hexahedron"]) < len(rack.cells_dict["hexahedron"])
    with pytest.raises(MeshError, match="refine_bay = 4: must be a support bay index 0 .. 3"):
        build_rack_mesh(case, COARSE, refine_bay=4)


def test_halving_the_size_multiplies_the_cells_by_about_eight(case):
    coarse = build_rack_mesh(case, 0.006, refine_bay=1)
    fine = build_rack_mesh(case, 0.003, refine_bay=1)
    assert z_layers(0.06, 0.003) == 2 * z_layers(0.06, 0.006)
    ratio = len(fine.cells_dict["hexahedron"]) / len(coarse.cells_dict["hexahedron"])
    assert 5.0 < ratio < 10.0


@pytest.mark.parametrize("size", [0.0, -0.004, 0.030, float("nan")])
def test_bad_sizes_are_refused_clearly(case, size):
    with pytest.raises(MeshError, match="mesh size"):
        build_rack_mesh(case, size)


def test_skfem_conversion_gives_a_valid_hex_mesh(rack):
    from skfem import Basis, ElementHex1, Functional, asm
    from skfem.io.meshio import from_meshio
    from skfem.mesh import MeshHex

    m = from_meshio(rack, ignore_orientation=True)
    assert isinstance(m, MeshHex)
    corners = np.array([[0, 1, 1, 0, 0, 1, 1, 0, 0.5],
                        [0, 0, 1, 1, 0, 0, 1, 1, 0.5],
                        [0, 0, 0, 0, 1, 1, 1, 1, 0.5]], float)
    # scikit-fem's own unit cube MeshHex() has detDF = -1 (its reference is left-handed);
    # a valid mesh has that sign in every cell, and scikit-fem integrates |detDF|
    sign = np.sign(MeshHex().mapping().detDF(corners))
    assert (m.mapping().detDF(corners) * sign > 0.0).all()
    vol = asm(Functional(lambda w: 1.0 + 0.0 * w.x[0]), Basis(m, ElementHex1()))
    assert vol == pytest.approx(hex_volumes(rack.points, rack.cells_dict["hexahedron"]).sum())
    for name in ("support_0", "drive_flank_5", "bottom"):
        assert len(m.boundaries[name]) == len(group_facets(rack, name))
    assert len(m.subdomains["volume"]) == m.nelements


@pytest.mark.parametrize("suffix", [".msh", ".vtu"])
def test_write_and_read_back_keeps_the_groups(rack, tmp_path, suffix):
    path = write_mesh(rack, tmp_path / f"sub/rack{suffix}")
    assert path.exists() and not list(path.parent.glob(".*"))  # no temporary file left
    back = read_mesh(path)
    assert np.allclose(back.points, rack.points)
    for name in ("volume", "support_2", "drive_flank_3", "ends"):
        a = physical_group(rack, name).nodes
        b = physical_group(back, name).nodes
        assert np.array_equal(np.sort(a, axis=None), np.sort(b, axis=None)), name
    if suffix == ".msh":
        from skfem.io.meshio import from_meshio

        m = from_meshio(back, ignore_orientation=True)
        assert len(m.boundaries["support_2"]) == len(group_facets(rack, "support_2"))


def test_write_is_atomic_on_failure(rack, tmp_path, monkeypatch):
    path = tmp_path / "rack.msh"
    path.write_text("old")

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(meshio, "write", broken)
    with pytest.raises(RuntimeError):
        write_mesh(rack, path)
    assert path.read_text() == "old" and len(list(tmp_path.iterdir())) == 1
    with pytest.raises(ValueError, match="suffix must be .msh or .vtu"):
        write_mesh(rack, tmp_path / "rack.stl")


def test_physical_group_gives_owner_cells_and_clear_errors(rack):
    g = physical_group(rack, "drive_flank_0")
    hexes = rack.cells_dict["hexahedron"]
    assert g.dim == 2 and g.nodes.shape[1] == 4
    assert all(set(f) <= set(hexes[h]) for f, h in zip(g.nodes, g.hexahedra, strict=True))
    v = physical_group(rack, "volume")
    assert v.dim == 3 and len(v.hexahedra) == len(hexes)
    with pytest.raises(KeyError, match="no physical group 'drive_flank_99'"):
        physical_group(rack, "drive_flank_99")
    with pytest.raises(ValueError, match="volume group"):
        group_facets(rack, "volume")
