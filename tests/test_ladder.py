"""The Riggenbach ladder rack: its preset and keys, the analytical rung and cheeks, the FE rung
against its closed form, the ladder mesh, and the three stiffness methods on it."""

import math

import numpy as np
import pytest
from rackdyn.fem.analytical import analytical_curve, pair_compliance, rack_rung
from rackdyn.fem.iso6336 import iso_curve
from rackdyn.fem.ladder import (
    clamped_mean_bending,
    clamped_mean_shear,
    ladder_body_beam,
    rung_compliance,
    rung_section,
    saint_venant_torsion_constant,
    section_forces,
)
from rackdyn.fem.methods import stiffness_curve
from rackdyn.fem.rack_beam import BeamSection, build_section_beam
from rackdyn.meshes.case import CaseError, default_case, parse_case
from rackdyn.meshes.geometry import contact_states, pinion_rack_geometry
from rackdyn.meshes.rack_systems import ladder_geometry

pytestmark = pytest.mark.filterwarnings("ignore:Sainsot fillet")

RIG = {"rack": {"system": "riggenbach"}}
E, NU = 210e9, 0.3
G = E / (2 * (1 + NU))


@pytest.fixture(scope="module")
def rig():
    case = parse_case(RIG)
    geo = pinion_rack_geometry(case)
    return case, geo, ladder_geometry(case, geo), rung_section(geo, ladder_geometry(case, geo))


# ----------------------------------------------------------------------------- the preset


def test_riggenbach_preset_shares_the_strub_pitch_and_has_its_ladder(rig):
    case, geo, lad, _ = rig
    strub = default_case()
    assert case.gear.pitch == pytest.approx(0.100, rel=1e-15)
    assert case.gear.pressure_angle == strub.gear.pressure_angle
    # the rung's section is the tooth: root and tip lines as the Strub rack's
    s = pinion_rack_geometry(strub)
    assert (lad.rung_root_y, lad.rung_tip_y) == pytest.approx((s.rack_root_y, s.rack_tip_y))
    # UPN 140 cheeks, 100 mm between the webs, the rungs centred on the 60 mm face
    assert (lad.cheek_height, lad.flange_width, lad.web_thickness, lad.flange_thickness) == \
        pytest.approx((0.140, 0.060, 0.007, 0.010))
    assert lad.rung_z0 == pytest.approx(-0.020) and lad.rung_span == pytest.approx(0.100)
    # idealised channel by hand: A = 140 x 7 + 2 x 53 x 10 = 2040 mm^2 (table 20.4 cm^2),
    # I = 7 x 140^3 / 12 + 2 (53 x 10^3 / 12 + 530 x 65^2) = 6.0880e6 mm^4 (table 605 cm^4),
    # A_v = 2040 - 2 x 60 x 10 + 7 x 10 = 910 mm^2
    assert lad.cheek_area == pytest.approx(2040e-6, rel=1e-12)
    assert lad.cheek_inertia / 6.088e-6 == pytest.approx(1.0, rel=1e-12)
    assert lad.cheek_shear_area == pytest.approx(910e-6, rel=1e-12)
    # the rung tips under the top flange, the cheek 140 mm down from there
    assert lad.cheek_top_y == pytest.approx(lad.rung_tip_y + 0.010)
    assert lad.cheek_bottom_y == pytest.approx(lad.rung_tip_y + 0.010 - 0.140)
    # the channel is symmetric about its mid-height: the cheeks' axis 70 mm below their top
    assert lad.cheek_axis_y == pytest.approx(lad.rung_tip_y + 0.010 - 0.070, abs=1e-15)


@pytest.mark.parametrize("rack, needle", [
    ({"rung_span_mm": 60.0}, "rung_span_mm = 60 must exceed [gear] face_width_mm = 60"),
    ({"cheek_height_mm": 80.0}, "cheek_height_mm = 80 is too low to hold the rungs: "
                                "allowed: >= 82.58"),
    ({"cheek_flange_width_mm": 7.0}, "cheek_flange_width_mm = 7 must exceed"),
])
def test_a_ladder_that_does_not_fit_is_refused_naming_the_key(rack, needle):
    with pytest.raises(CaseError) as err:
        parse_case({"rack": {"system": "riggenbach", **rack}})
    assert needle in str(err.value)
    # the ladder keys are not checked for the other systems (they do not use them)
    parse_case({"rack": rack})


# ----------------------------------------------------------------------------- the rung


def test_rung_section_properties_against_the_trapezoid_formulas(rig):
    """Integrated from w(t) against the textbook trapezoid (bases a at the root, b at the
    tip, height H): A = H (a + b) / 2, centroid H (a + 2 b) / (3 (a + b)) above the root,
    I_xx = H^3 (a^2 + 4 a b + b^2) / (36 (a + b)), I_yy = H (a + b)(a^2 + b^2) / 48."""
    _, geo, _, r = rig
    a, b, H = r.root_width, r.tip_width, r.depth
    assert a == pytest.approx(geo.pitch / 2 + 2 * geo.dedendum * math.tan(geo.pressure_angle))
    assert r.area == pytest.approx(H * (a + b) / 2, rel=1e-12)
    assert r.centroid == pytest.approx(H * (a + 2 * b) / (3 * (a + b)), rel=1e-12)
    assert r.inertia_horizontal / (H**3 * (a * a + 4 * a * b + b * b) / (36 * (a + b))) == \
        pytest.approx(1.0, rel=1e-12)
    assert r.inertia_vertical / (H * (a + b) * (a * a + b * b) / 48) == pytest.approx(1.0,
                                                                                    rel=1e-12)


def test_clamped_beam_closed_forms_against_direct_integration():
    """Mean deflection of a clamped-clamped Euler-Bernoulli beam under a unit force spread
    over its middle b: the closed form against the deflection integrated twice from the
    moment (the end moment from zero end slope) and averaged; the two limits by hand."""
    span, EI = 0.1, 1.0
    for b in (0.02, 0.06, 0.1):
        a, c, q = span / 2, b / 2, 1 / b
        s = np.linspace(0.0, a, 200001)
        load = np.where(s <= c, q * s**2 / 2, q * c * (s - c / 2))
        m0 = np.trapezoid(load, s) / a
        slope = np.concatenate([[0.0], np.cumsum(0.5 * (load[1:] + load[:-1]) - m0)
                                * np.diff(s)])  # EI w' = int (load moment - M0)
        defl = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(s))])
        defl = defl - defl[-1]  # zero at the clamp s = a
        mean = np.trapezoid(defl[s <= c], s[s <= c]) / c
        assert clamped_mean_bending(span, b, EI) == pytest.approx(mean, rel=2e-10)  # 4.3e-11
    assert clamped_mean_bending(span, span, EI) == pytest.approx(span**3 / 720, rel=1e-12)
    assert clamped_mean_bending(span, 0.0, EI) == pytest.approx(span**3 / 192, rel=1e-12)
    assert clamped_mean_shear(span, span, 1.0) == pytest.approx(span / 12, rel=1e-12)
    assert clamped_mean_shear(span, 0.0, 1.0) == pytest.approx(span / 4, rel=1e-12)


def test_saint_venant_torsion_constant_of_an_ellipse_and_a_square():
    """Exact for the ellipse (J = pi a^3 b^3 / (a^2 + b^2)); for a square 0.1406 s^4 exactly
    (Timoshenko & Goodier), the approximation gives 0.1520 s^4 (+8 %)."""
    a, b = 0.03, 0.02
    area, ip = math.pi * a * b, math.pi * a * b * (a * a + b * b) / 4
    assert saint_venant_torsion_constant(area, ip) / (
        math.pi * a**3 * b**3 / (a * a + b * b)) == pytest.approx(1.0, rel=1e-12)
    s = 0.05
    assert saint_venant_torsion_constant(s * s, s**4 / 6) / s**4 == pytest.approx(0.1520,
                                                                                  abs=1e-4)


def test_rung_section_free_body_is_in_equilibrium(rig):
    """The section's internal forces vanish at its free root and tip for any contact height
    (the distributed reactions balance the load's forces and its moment)."""
    _, _, _, r = rig
    tc = np.linspace(0.05, 0.95, 7) * r.depth
    V, N, M = section_forces(r, tc, np.array([0.0, r.depth]))
    assert np.max(np.abs(V)) < 1e-12 and np.max(np.abs(N)) < 1e-12
    assert np.max(np.abs(M)) < 1e-15  # N m per N, against arms of 0.03 m


def test_rectangular_section_under_a_horizontal_load_at_mid_height_by_hand():
    """A rectangle w x H loaded horizontally (a = 0) at mid-height: no torque, the reaction
    uniform, so V = -t / H and M = -t^2 / (2 H) below the load (mirror above). By hand:
    c_shear = 2 int_0^{H/2} 1.2 (t / H)^2 / (G w b) dt = H / (10 G w b),
    c_bending = 2 int_0^{H/2} (t^2 / 2H)^2 / (E w^3 b / 12) dt = 3 H^3 / (80 E w^3 b), no axial."""
    from rackdyn.fem.ladder import RungSection, section_compliance

    w, H, b = 0.05, 0.06, 0.06
    rect = RungSection(H, w, w, 0.1, b, 0.0, w * H, H / 2, w * H**3 / 12, H * w**3 / 12)
    cb, cs, ca = section_compliance(rect, np.array([H / 2]), E, NU)
    # ratios: pytest.approx adds an absolute 1e-12 to a relative tolerance (pm/N values)
    assert cs[0] / (H / (10 * G * w * b)) == pytest.approx(1.0, rel=1e-12)
    assert cb[0] / (3 * H**3 / (80 * E * w**3 * b)) == pytest.approx(1.0, rel=1e-12)
    assert ca[0] == 0.0
    # vertical (a = 90 deg) at mid-height: the vertical reaction is Jourawski's, per unit
    # height S / I_xx, so N = -[t < H/2] + 1 - 3 tau^2 + 2 tau^3 (tau = t / H) and
    # c_axial = 2 H / (E w b) int_0^{1/2} (3 tau^2 - 2 tau^3)^2 dtau = 33 H / (560 E w b)
    vert = RungSection(H, w, w, 0.1, b, math.pi / 2, w * H, H / 2, w * H**3 / 12,
                       H * w**3 / 12)
    _, _, ca = section_compliance(vert, np.array([H / 2]), E, NU)
    assert ca[0] / (33 * H / (560 * E * w * b)) == pytest.approx(1.0, rel=1e-12)


def _rung_block(r, span, nx=6, ny=10, nz=12, side=0.01):
    """Hex20 model of a rung: the trapezoid (a tensor mesh mapped onto it) over the span,
    both end faces clamped, z shifted so that the loaded width is 0 <= z <= b."""
    from rackdyn.fem.assembly import assemble_stiffness
    from rackdyn.fem.boundary_conditions import clamp
    from rackdyn.fem.fe_stiffness import FeBody
    from rackdyn.fem.solvers import factorize
    from skfem import MeshHex

    b = r.loaded_width
    n_side = max(2, int(round((span - b) / 2 / side)))
    zc = np.concatenate([np.linspace(0, (span - b) / 2, n_side + 1)[:-1],
                         np.linspace((span - b) / 2, (span + b) / 2, nz + 1)[:-1],
                         np.linspace((span + b) / 2, span, n_side + 1)])
    m = MeshHex.init_tensor(np.linspace(-1, 1, nx + 1), np.linspace(0, r.depth, ny + 1), zc)
    p = m.p.copy()
    p[0] *= 0.5 * r.width(p[1])
    p[2] -= (span - b) / 2
    m = MeshHex(p, m.t).with_boundaries(
        {"ends": lambda x: np.isclose(x[2], -(span - b) / 2) | np.isclose(x[2], (span + b) / 2)})
    K, basis = assemble_stiffness(m, E, NU, "hex20")
    free = clamp(basis, "ends")
    return FeBody("rung", basis, free, factorize(K[free][:, free].tocsr()), K.shape[0])


def _fe_rung(r, span, heights):
    from rackdyn.fem.fe_stiffness import chord_measure_matrix, line_load_matrix

    body = _rung_block(r, span)
    a = r.pressure_angle
    d = np.array([[-math.cos(a), -math.sin(a), 0.0]])
    out = []
    for t in heights:
        xc = 0.5 * r.width(t)
        F = line_load_matrix(body.basis, np.array([[xc, t]]), d, r.loaded_width, 1e-9)
        M = chord_measure_matrix(body.basis, np.array([[xc, t]]), np.array([[-xc, t]]), d,
                                 r.loaded_width, 1e-9)
        out.append(float((M.T @ body.solve(F))[0, 0]))
    return np.array(out)


def test_fe_slender_rung_against_the_clamped_beam_closed_form(rig):
    """A rung of the case's section, 0.6 m between clamped ends, the 60 mm line load on its
    flank at five heights: the FE chord read-out against the analytical rung (bending about
    both axes, shear, torsion and the section's own terms). Measured -1.2 % to +1.1 %: the
    closed form holds where the rung is a beam."""
    from dataclasses import replace

    _, _, _, r = rig
    slender = replace(r, span=0.6)
    t = np.array([0.15, 0.3, 0.5, 0.7, 0.9]) * r.depth
    fe = _fe_rung(slender, 0.6, t)
    rc = rung_compliance(slender, t, E, NU)
    ana = rc.beam_total + rc.section_bending + rc.section_shear + rc.section_axial
    assert np.all(np.abs(fe / ana - 1) < 0.03), fe / ana  # measured -1.2 .. +1.1 %


def test_fe_short_rung_is_softer_than_beam_theory(rig):
    """The case's rung, 100 mm between the webs and about 60 mm deep, is no slender beam:
    the FE rung (clamped ends) is 1.2-1.4 times the analytical rung's compliance (measured
    1.366, 1.343, 1.210 at 15, 50, 90 % of its depth). The analytical model leaves out the
    deep beam's 3D shear and the local deformation under the flank load that the FE model
    has (docs/theory/rack_systems.md)."""
    _, _, _, r = rig
    t = np.array([0.15, 0.5, 0.9]) * r.depth
    fe = _fe_rung(r, r.span, t)
    rc = rung_compliance(r, t, E, NU)
    ana = rc.beam_total + rc.section_bending + rc.section_shear + rc.section_axial
    ratio = fe / ana
    assert np.all((ratio > 1.1) & (ratio < 1.5)), ratio


# ----------------------------------------------------------------------------- the cheeks


def test_cheek_beam_on_two_pins_against_timoshenko():
    """build_section_beam with the two UPN 140 cheeks (2 A, 2 I, kappa = A_v / A) on two pins
    0.6 m apart, a vertical load at mid-span on the axis: L^3 / (48 E I) + L / (4 kappa G A)
    (measured -7.0e-6 relative)."""
    case = parse_case(RIG)
    lad = ladder_geometry(case)
    A, I, Av = 2 * lad.cheek_area, 2 * lad.cheek_inertia, 2 * lad.cheek_shear_area
    sec = BeamSection(A, I, Av / A, lad.cheek_height)
    beam = build_section_beam(0.6, sec, 0.0, [0.0, 0.6], 0.0, E, NU, node_spacing=2e-3)
    c = beam.compliance_matrix(np.array([[0.3]]), np.array([[0.0]]), math.pi / 2)[0, 0, 0]
    hand = 0.6**3 / (48 * E * I) + 0.6 / (4 * G * Av)
    assert c / hand == pytest.approx(1.0, rel=3e-5)  # measured -7.0e-6


def test_ladder_body_is_far_stiffer_than_the_strub_bar():
    """The cheeks' combined second moment (1218 cm^4) is 11x the 60 x 60 mm bar's (108 cm^4),
    and the contacts sit near the cheeks' axis: the body's compliance under a pair at
    mid-bay is a third of the bar's (measured 0.310 against 1.005 nm/N; what is left is
    mostly the axial stretch between the supports, L / (4 E A) = 0.175 nm/N for the two
    cheeks' 40.8 cm^2, and their shear)."""
    from rackdyn.fem.analytical import rack_body_beam

    lad_case, strub = parse_case(RIG), default_case()
    x, y = np.array([[0.9]]), np.array([[0.0]])
    a = pinion_rack_geometry(strub).pressure_angle
    c_lad = ladder_body_beam(lad_case).compliance_matrix(x, y, a)[0, 0, 0]
    c_bar = rack_body_beam(strub).compliance_matrix(x, y, a)[0, 0, 0]
    assert rack_body_beam(lad_case).compliance_matrix(x, y, a)[0, 0, 0] == c_lad
    assert 0.25 * c_bar < c_lad < 0.4 * c_bar


# ----------------------------------------------------------------------------- the methods


def test_single_ladder_pair_is_the_series_of_its_terms(rig):
    case, geo, _, r = rig
    curve = analytical_curve(case, include_rack_body=False, n_positions=300)
    cs = contact_states(geo, curve.position)
    i = np.nonzero(cs.pairs_in_contact == 1)[0][0]
    j = np.nonzero(cs.active[i])[0][0]
    pc = pair_compliance(geo, E, NU, cs.pinion_radius[i, j], cs.rack_height[i, j],
                         rack_rung(case, geo))
    rc = rung_compliance(r, cs.rack_height[i, j], E, NU)
    total = (pc.pinion_bending + pc.pinion_shear + pc.pinion_axial + pc.pinion_fillet
             + rc.section_bending + rc.section_shear + rc.section_axial + rc.beam
             + rc.torsion + pc.hertz)
    assert curve.mesh_stiffness[i] == pytest.approx(1 / total, rel=1e-12)


def test_iso_baseline_of_the_ladder_is_the_strub_curve():
    """ISO 6336-1 knows the tooth engagement only: with the shared pitch and flank the ladder's
    curve is the Strub rack's (of the same 100.0 mm pitch), bit for bit."""
    lad, strub = iso_curve(parse_case(RIG)), iso_curve(parse_case({"gear": {"pitch_mm": 100.0}}))
    assert np.array_equal(lad.mesh_stiffness, strub.mesh_stiffness)


def test_all_methods_run_on_the_ladder_and_the_analytical_is_stiffer_than_the_bar():
    lad = stiffness_curve(parse_case(RIG), "analytical")
    bar = stiffness_curve(default_case(), "analytical")
    assert lad.metadata["rack"].startswith("ladder")
    # measured: 1204 against 789 N/um (the bar's bending dominates the Strub rack)
    assert 1.3 * bar.mean < lad.mean < 1.7 * bar.mean
    assert np.all(stiffness_curve(parse_case(RIG), "iso").mesh_stiffness > 0)


# ----------------------------------------------------------------------------- the FE mesh


@pytest.fixture(scope="module")
def ladder_mesh():
    from rackdyn.meshes.ladder_mesh import build_ladder_mesh

    return build_ladder_mesh(parse_case(RIG), size=0.015, refine_bay=1)


def _quad_area(points, quads):
    p = points[quads]
    return 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1).sum()


def test_ladder_mesh_is_valid_and_has_the_ladders_volume(rig, ladder_mesh):
    """All hexahedra with positive Jacobians; the volume by hand: 24 rungs of the trapezoid
    (A = 3211.4 mm^2) over the 100 mm span, two webs 2400 x 140 x 7 mm, four flanges
    2400 x 10 x 53 mm."""
    from rackdyn.meshes.hexcheck import verify_hex_mesh

    _, geo, lad, r = rig
    q = verify_hex_mesh(ladder_mesh, 0.015)
    hand = (geo.rack_teeth * r.area * lad.rung_span
            + 2 * geo.rack_length * lad.cheek_height * lad.web_thickness
            + 4 * geo.rack_length * lad.flange_thickness * (lad.flange_width - lad.web_thickness))
    assert q.volume == pytest.approx(hand, rel=1e-9)
    lo, hi = ladder_mesh.points.min(axis=0), ladder_mesh.points.max(axis=0)
    assert lo[2] == pytest.approx(lad.rung_z0 - lad.flange_width)
    assert hi[2] == pytest.approx(lad.rung_z0 + lad.rung_span + lad.flange_width)
    assert (lo[1], hi[1]) == pytest.approx((lad.cheek_bottom_y, lad.cheek_top_y))


def test_ladder_mesh_groups_cover_the_supports_and_the_flanks(rig, ladder_mesh):
    """Support j: its 80 mm patch (40 mm at the segment ends) under both cheeks' 60 mm wide
    bottom flanges; a drive flank: its 64.50 mm slant height (depth / cos a) over the span."""
    from rackdyn.meshes.mesh_io import group_facets

    _, geo, lad, _ = rig
    pts = ladder_mesh.points
    for j, length in ((0, 0.04), (1, 0.08), (4, 0.04)):
        area = _quad_area(pts, group_facets(ladder_mesh, f"support_{j}"))
        assert area == pytest.approx(length * 2 * lad.flange_width, rel=1e-9)
        assert np.allclose(pts[group_facets(ladder_mesh, f"support_{j}")][..., 1],
                           lad.cheek_bottom_y)
    flank = _quad_area(pts, group_facets(ladder_mesh, "drive_flank_9"))
    assert flank == pytest.approx(lad.rung_depth / math.cos(geo.pressure_angle)
                                  * lad.rung_span, rel=1e-9)


def test_ladder_mesh_is_solved_on_its_half(ladder_mesh):
    """The stack is symmetric about the pinion face's mid-plane z = b / 2: the FE method finds
    the mirror symmetry and factors the half."""
    from rackdyn.fem.hex_basis import dof_basis
    from rackdyn.fem.mirror_symmetry import mirror_symmetry
    from skfem.io.meshio import from_meshio

    basis = dof_basis(from_meshio(ladder_mesh, ignore_orientation=True), "hex20")
    sym = mirror_symmetry(basis)
    assert sym is not None and sym.plane_z == pytest.approx(0.03, abs=1e-12)


def test_ladder_slabs_are_symmetric_and_refuse_a_bad_size(rig):
    from rackdyn.meshes.hexcheck import MeshError
    from rackdyn.meshes.ladder_mesh import build_ladder_mesh, ladder_slabs

    _, _, lad, _ = rig
    slabs = ladder_slabs(lad, 0.006)
    b = lad.face_width
    for (lo, hi, n, reg), (lo2, hi2, n2, reg2) in zip(slabs, reversed(slabs), strict=True):
        assert (lo, hi) == pytest.approx((b - hi2, b - lo2), abs=1e-15)
        assert (n, reg) == (n2, reg2)
    assert slabs[0][0] == pytest.approx(lad.rung_z0 - lad.flange_width)
    with pytest.raises(MeshError, match="too large for the rung"):
        build_ladder_mesh(parse_case(RIG), size=0.05)


@pytest.mark.slow
def test_fe_ladder_curve_is_within_the_bars_band_of_the_analytical_curve(tmp_path, monkeypatch):
    """The coarse FE curve (15 mm, hex20, 20 positions over a bay) of the ladder against the
    analytical curve, within the band measured between the methods for the Strub bar (FE
    mean +16.6 % of the analytical at 6 mm; pointwise 0.98-1.38, docs/theory/stiffness.md).
    Measured: mean -4.6 %, pointwise 0.887-1.030 (at 6 mm: -9.2 %, 0.840-0.981; the FE
    rack is the softer side, the FE pinion the stiffer). The FE confirms that the ladder is
    stiffer than the bar (1138 against 935 N/um at 15 mm)."""
    from rackdyn.fem.fe_stiffness import fe_curve

    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    case = parse_case(RIG)
    fe = fe_curve(case, size=0.015, n_positions=20, progress=False)
    ana = analytical_curve(case, positions=fe.position)
    ratio = fe.mesh_stiffness / ana.mesh_stiffness
    assert abs(ratio.mean() - 1.0) < 0.166
    assert np.all(np.abs(ratio - 1.0) < 0.38)
    assert fe.metadata["timings"]["solved_dofs_rack"] < 0.51 * fe.metadata["timings"][
        "dofs_rack"]  # solved on its half
    bar = fe_curve(default_case(), size=0.015, n_positions=20, progress=False)
    assert fe.mean > 1.1 * bar.mean


def test_cli_stiffness_runs_the_riggenbach_example(tmp_path):
    """``rackdyn stiffness --case examples/riggenbach.toml --method analytical|iso`` writes its
    CSV (the FE method: the slow test above runs the same path)."""
    from pathlib import Path

    from rackdyn.fem.curve import read_curve_csv

    from rackdyn.app.cli import main

    example = Path(__file__).resolve().parents[1] / "examples" / "riggenbach.toml"
    for method in ("analytical", "iso"):
        out = tmp_path / f"{method}.csv"
        assert main(["stiffness", "--case", str(example), "--method", method,
                     "--out", str(out)]) == 0
        curve = read_curve_csv(out)
        assert len(curve.position) > 100 and np.all(curve.mesh_stiffness > 0)
