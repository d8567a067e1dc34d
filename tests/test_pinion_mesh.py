"""rackdyn.meshes.pinion_mesh on coarse pinion-sector meshes."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import generated_tooth_profile, pinion_half_angle, pinion_rack_geometry
from rackdyn.meshes.hexcheck import MeshError, hex_volumes, verify_hex_mesh
from rackdyn.meshes.mesh_io import group_facets, group_names
from rackdyn.meshes.pinion_mesh import (
    build_pinion_mesh,
    fillet_curve,
    fillet_roll_range,
    tooth_indices,
    tooth_profile,
)
from rackdyn.meshes.rack_mesh import z_layers

COARSE = 0.008  # m


@pytest.fixture(scope="module")
def case():
    return default_case()


@pytest.fixture(scope="module")
def geo(case):
    return pinion_rack_geometry(case)


@pytest.fixture(scope="module")
def pinion(case):
    return build_pinion_mesh(case, COARSE)


def in_tooth_frame(points, i, z_teeth):
    """Radius and polar half-angle from tooth i's centreline (positive towards its drive side,
    i.e. clockwise, which is +x for the middle tooth)."""
    theta = np.arctan2(points[:, 1], points[:, 0]) - (math.pi / 2 + i * 2 * math.pi / z_teeth)
    return np.hypot(points[:, 0], points[:, 1]), -theta


def sector_area(geo, teeth):
    """Polar integration of the generated tooth (geometry.generated_tooth_profile)."""
    r, psi = generated_tooth_profile(geo)
    tooth = np.trapezoid(2.0 * psi * r, r)
    half = teeth * math.pi / geo.teeth
    return half * (geo.root_radius**2 - geo.bore_radius**2) + teeth * tooth


def volume_tolerance(geo, size):
    """Chords of the curved boundaries (largest near the bore, size ~ 4 h) plus the radial
    binning of generated_tooth_profile (~1e-4): shrinks like size^2."""
    return 3e-4 + 2.5 * (size / geo.bore_radius) ** 2


def test_all_cells_are_valid_hexahedra(pinion):
    q = verify_hex_mesh(pinion, COARSE)
    assert {b.type for b in pinion.cells} == {"hexahedron", "quad"}
    assert q.min_scaled_jacobian > 0.1


def test_groups_present_and_non_empty(pinion):
    names = set(group_names(pinion))
    want = {"volume", "bore", "sides"} | {f"{s}_flank_{i}" for s in ("drive", "coast")
                                           for i in (-1, 0, 1)}
    assert want <= names
    for name in want - {"volume"}:
        assert len(group_facets(pinion, name)) > 0, name


@pytest.mark.parametrize("size", [0.012, COARSE, 0.004])
def test_volume_equals_polar_integral_of_the_tooth(case, geo, size, pinion):
    mesh = pinion if size == COARSE else build_pinion_mesh(case, size)
    vol = hex_volumes(mesh.points, mesh.cells_dict["hexahedron"]).sum()
    exact = sector_area(geo, 3) * geo.face_width
    assert abs(vol - exact) / exact < volume_tolerance(geo, size)


def test_frame_extent_bore_and_sides(pinion, geo):
    p = pinion.points
    assert p[:, 2].min() == pytest.approx(0.0) and p[:, 2].max() == pytest.approx(0.06)
    assert np.hypot(p[:, 0], p[:, 1]).max() == pytest.approx(geo.tip_radius, rel=1e-9)
    bore = pinion.points[np.unique(group_facets(pinion, "bore"))]
    assert np.allclose(np.hypot(bore[:, 0], bore[:, 1]), geo.bore_radius)
    sides = pinion.points[np.unique(group_facets(pinion, "sides"))]
    ang = np.abs(np.arctan2(sides[:, 0], sides[:, 1]))  # from +y
    assert np.allclose(ang, 3 * math.pi / geo.teeth)
    # middle tooth along +y: the sector is symmetric about x = 0
    assert p[:, 0].min() == pytest.approx(-p[:, 0].max(), rel=1e-9)


def test_flank_nodes_on_the_involute_with_drive_clockwise(pinion, geo):
    prof = tooth_profile(geo)
    for i in (-1, 0, 1):
        for side, sign in (("drive", 1.0), ("coast", -1.0)):
            pts = pinion.points[np.unique(group_facets(pinion, f"{side}_flank_{i}"))]
            rad, psi = in_tooth_frame(pts, i, geo.teeth)
            assert np.abs(sign * psi - pinion_half_angle(geo, rad)).max() * geo.tip_radius \
                < 1e-6
            assert rad.min() == pytest.approx(prof.form_radius, rel=1e-9)
            assert rad.max() == pytest.approx(geo.tip_radius, rel=1e-9)
    mid = pinion.points[np.unique(group_facets(pinion, "drive_flank_0"))]
    assert (mid[:, 0] > 0).all()  # the middle tooth's drive flank is on its +x side


def test_drive_flank_normals_point_out_of_the_tooth(pinion, geo):
    f = group_facets(pinion, "drive_flank_0")
    p = pinion.points[f]
    n = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])[:, :2]
    n /= np.linalg.norm(n, axis=1)[:, None]
    centre = p.mean(axis=1)[:, :2]
    assert (n[:, 0] > 0).all()  # +x side of the middle tooth
    # the involute's normal is tangent to the base circle: its line passes at r_b from O
    lever = np.abs(centre[:, 0] * n[:, 1] - centre[:, 1] * n[:, 0])
    assert np.allclose(lever, geo.base_radius, rtol=2e-3)


def test_undercut_profile_matches_the_generated_tooth(geo):
    prof = tooth_profile(geo)
    assert geo.undercut and prof.undercut
    assert geo.base_radius < prof.form_radius < geo.base_radius + 1e-3
    fr = np.hypot(prof.fillet[:, 0], prof.fillet[:, 1])
    assert np.all(np.diff(fr) > 0) and fr[0] == pytest.approx(geo.root_radius)
    assert prof.root_half_angle < math.pi / geo.teeth
    # the exact fillet against generated_tooth_profile, within its radial binning
    rad, psi = fillet_curve(geo, np.linspace(*fillet_roll_range(geo), 20001))
    keep = rad < prof.form_radius
    r, gen = generated_tooth_profile(geo)
    sel = (r > geo.root_radius + 0.5e-3) & (r < prof.form_radius)
    mine = np.interp(r[sel], rad[keep], psi[keep])
    bin_error = np.abs(np.gradient(gen, r))[sel] * (r[1] - r[0])
    assert (np.abs(mine - gen[sel]) <= bin_error + 2e-6 / geo.root_radius).all()
    # the meshed spline points lie on the exact curve
    on = np.interp(fr, rad[keep], psi[keep])
    assert np.abs(on - np.arctan2(prof.fillet[:, 0], prof.fillet[:, 1])).max() < 1e-6


def test_no_undercut_with_profile_shift(case):
    shifted = case.replace("gear", profile_shift_coefficient=0.3)
    geo = pinion_rack_geometry(shifted)
    prof = tooth_profile(geo)
    assert not geo.undercut and not prof.undercut
    assert prof.form_radius >= geo.base_radius
    q = verify_hex_mesh(build_pinion_mesh(shifted, COARSE))
    assert q.volume == pytest.approx(sector_area(geo, 3) * geo.face_width,
                                     rel=volume_tolerance(geo, COARSE))


def test_five_teeth_and_bad_tooth_counts(case, geo):
    mesh = build_pinion_mesh(case, 0.012, teeth=5)
    verify_hex_mesh(mesh)
    assert {f"drive_flank_{i}" for i in (-2, 2)} <= set(group_names(mesh))
    assert list(tooth_indices(5)) == [-2, -1, 0, 1, 2]
    for bad in (1, 2, 4, 0):
        with pytest.raises(MeshError, match="odd number of teeth"):
            build_pinion_mesh(case, 0.012, teeth=bad)


def test_halving_the_size_multiplies_the_cells_by_about_eight(case):
    coarse = build_pinion_mesh(case, 0.006)
    fine = build_pinion_mesh(case, 0.003)
    assert z_layers(0.06, 0.003) == 2 * z_layers(0.06, 0.006)
    ratio = len(fine.cells_dict["hexahedron"]) / len(coarse.cells_dict["hexahedron"])
    assert 5.0 < ratio < 10.0


@pytest.mark.parametrize("size", [0.0, -0.006, 0.016, float("inf"), 1e-5])
def test_bad_sizes_are_refused_clearly(case, size):
    with pytest.raises(MeshError, match="mesh size"):
        build_pinion_mesh(case, size)


def test_default_size_comes_from_the_case(case):
    mesh = build_pinion_mesh(case)
    assert z_layers(0.06, case.stiffness.fe_mesh_size) == 5
    assert np.ptp(mesh.points[:, 2]) == pytest.approx(0.06)
    assert len(np.unique(np.round(mesh.points[:, 2], 9))) == 6


def test_skfem_conversion_gives_a_valid_hex_mesh(pinion):
    from skfem.io.meshio import from_meshio
    from skfem.mesh import MeshHex

    m = from_meshio(pinion, ignore_orientation=True)
    assert isinstance(m, MeshHex)
    ref = np.array([[0, 1, 1, 0, 0, 1, 1, 0, 0.5],
                    [0, 0, 1, 1, 0, 0, 1, 1, 0.5],
                    [0, 0, 0, 0, 1, 1, 1, 1, 0.5]], float)
    # scikit-fem's own unit cube MeshHex() has detDF = -1 (its reference is left-handed);
    # a valid mesh has that sign in every cell, and scikit-fem integrates |detDF|
    sign = np.sign(MeshHex().mapping().detDF(ref))
    assert (m.mapping().detDF(ref) * sign > 0.0).all()
    assert len(m.boundaries["drive_flank_0"]) == len(group_facets(pinion, "drive_flank_0"))
    assert len(m.boundaries["bore"]) == len(group_facets(pinion, "bore"))
