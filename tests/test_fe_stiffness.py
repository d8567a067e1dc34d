"""3D FE stiffness: the chord read-out against beam theory, the coarse default-case curve,
the cache."""

import math

import numpy as np
import pytest
from rackdyn.fem import fe_cache
from rackdyn.fem.assembly import assemble_stiffness
from rackdyn.fem.boundary_conditions import clamp
from rackdyn.fem.fe_stiffness import (
    FeBody,
    FeTimings,
    build_pinion_body,
    chord_measure_matrix,
    fe_compliances,
    fe_curve,
    line_load_matrix,
    pinion_compliance_at,
    pinion_compliance_grid,
    pinion_radius_grid,
    pinion_sector_teeth,
)
from rackdyn.fem.solvers import factorize
from rackdyn.fem.tooth_compliance import cantilever_compliance
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import contact_states, pinion_rack_geometry
from skfem import MeshHex

E, NU = 210e9, 0.3


def block_cantilever(half, length, width, nx, ny, nz):
    """A rectangular 'tooth' x in [-h, h], y in [0, length] (clamped at y = 0), z in [0, b]."""
    m = MeshHex.init_tensor(np.linspace(-half, half, nx + 1), np.linspace(0, length, ny + 1),
                            np.linspace(0, width, nz + 1))
    m = m.with_boundaries({"root": lambda x: np.isclose(x[1], 0.0)})
    K, basis = assemble_stiffness(m, E, NU, "hex20")
    free = clamp(basis, "root")
    fac = factorize(K[free][:, free].tocsr())
    return FeBody("block", basis, free, fac, K.shape[0])


@pytest.mark.parametrize("beta_deg", [0.0, 20.0])
def test_chord_readout_is_the_beam_deflection_at_the_load(beta_deg):
    """Line load on the flank of a slender rectangular tooth: the chord read-out equals the
    Timoshenko cantilever compliance with the load offset term (the potential-energy
    formula), independently of the local indentation under the load."""
    half, length, width, d = 0.01, 0.16, 0.02, 0.12
    body = block_cantilever(half, length, width, 4, 32, 2)
    beta = math.radians(beta_deg)
    # force into the flank at x = +h, angle beta to the normal of the centreline, toward root
    direction = np.array([[-math.cos(beta), -math.sin(beta), 0.0]])
    pt = np.array([[half, d]])
    F = line_load_matrix(body.basis, pt, direction, width, 1e-9)
    M = chord_measure_matrix(body.basis, pt, np.array([[-half, d]]), direction, width, 1e-9)
    c_fe = float((M.T @ body.solve(F))[0, 0])
    t, w = np.polynomial.legendre.leggauss(24)
    y = 0.5 * d * (t + 1)
    cb, cs, ca = cantilever_compliance(y, np.full_like(y, half), 0.5 * d * w, d, half, beta,
                                       E, NU, width)
    # 3D clamping and the load's own indentation far field: a few percent
    assert c_fe == pytest.approx(cb + cs + ca, rel=0.02)  # measured: -1.3 %


def test_chord_readout_converges_where_the_load_point_does_not():
    half, length, width, d = 0.01, 0.08, 0.02, 0.05
    direction = np.array([[-1.0, 0.0, 0.0]])
    pt = np.array([[half, d]])
    chord, point = [], []
    for n in (2, 4):
        body = block_cantilever(half, length, width, 2 * n, 8 * n, n)
        F = line_load_matrix(body.basis, pt, direction, width, 1e-9)
        M = chord_measure_matrix(body.basis, pt, np.array([[-half, d]]), direction, width, 1e-9)
        u = body.solve(F)
        chord.append(float((M.T @ u)[0, 0]))
        point.append(float((F.T @ u)[0, 0]))
    assert abs(chord[1] / chord[0] - 1) < 0.01
    assert point[1] / point[0] - 1 > 2 * abs(chord[1] / chord[0] - 1)


def test_chord_readout_on_a_simply_supported_beam():
    """A 0.6 m bar (60 x 60 mm) on end sections held vertically (free to rotate), a line load
    across the top at mid-span: the chord read-out equals the Timoshenko closed form
    L^3 / (48 E I) + L / (4 kappa G A) and the analytical rack-body beam of
    :mod:`rackdyn.fem.rack_beam` on two pins (Cowper's kappa)."""
    from rackdyn.fem.boundary_conditions import fixed_dofs, free_dofs
    from rackdyn.fem.rack_beam import build_rack_beam

    span, h, b = 0.6, 0.06, 0.06
    m = MeshHex.init_tensor(np.linspace(0, span, 41), np.linspace(0, h, 5), np.linspace(0, b, 3))
    m = m.with_boundaries({"ends": lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], span)})
    K, basis = assemble_stiffness(m, E, NU, "hex20")
    axis = np.isclose(m.p[1], h / 2)
    fixed = np.unique(np.concatenate([
        fixed_dofs(basis, "ends", "y"),
        basis.nodal_dofs[0, np.nonzero(axis & np.isclose(m.p[0], 0.0))[0]],  # no axial drift
        basis.nodal_dofs[2, np.nonzero(axis & np.isclose(m.p[2], 0.0)
                                       & (np.isclose(m.p[0], 0.0) | np.isclose(m.p[0], span)))[0]],
    ]))
    free = free_dofs(basis, fixed)
    body = FeBody("bar", basis, free, factorize(K[free][:, free].tocsr()), K.shape[0])
    down = np.array([[0.0, -1.0, 0.0]])
    top = np.array([[span / 2, h]])
    F = line_load_matrix(basis, top, down, b, 1e-9)
    M = chord_measure_matrix(basis, top, np.array([[span / 2, 0.0]]), down, b, 1e-9)
    c_fe = float((M.T @ body.solve(F))[0, 0])
    kappa = 10 * (1 + NU) / (12 + 11 * NU)
    hand = span**3 / (48 * E * b * h**3 / 12) + span / (4 * kappa * E / (2 * (1 + NU)) * b * h)
    beam = build_rack_beam(span, h, b, h / 2, [0.0, span], 0.0, E, NU, node_spacing=2e-3)
    c_beam = beam.compliance_matrix(np.array([[span / 2]]), np.array([[h]]), math.pi / 2)
    assert c_fe == pytest.approx(hand, rel=3.8e-3)  # measured: -0.076 %
    assert c_fe == pytest.approx(c_beam[0, 0, 0], rel=3.8e-3)  # measured: -0.075 %


def test_pinion_interpolation_exact_at_nodes_and_unbiased_between():
    """Self-compliance along the grid diagonal (a cubic through the nodes), coupling of pairs on
    different teeth bilinear: nodes reproduced exactly, the diagonal not pulled down by the
    smaller (i, i+1) entries (a bilinear patch would under-read it between nodes)."""
    s_grid = np.linspace(-0.08, 0.07, 11)
    f = 1e-9 * (1.0 + 5.0 * s_grid + 30.0 * s_grid**2)  # self-compliance, m/N
    G = np.zeros((3, 11, 11))
    G[1] = 0.5 * (f[:, None] + f[None, :]) * np.exp(-np.abs(s_grid[:, None] - s_grid[None, :])
                                                   / 0.01)
    G[2] = 1e-10 * (1 + 3 * s_grid[:, None] + 2 * s_grid[None, :] + s_grid[:, None] * s_grid)
    G[0] = G[2].T + 1e-11  # not symmetric on its own: the read-out is not work-conjugate
    tooth = np.array([[0, 1]])
    at_nodes = pinion_compliance_at(G, s_grid, np.array([[s_grid[3], s_grid[7]]]), tooth)
    assert at_nodes[0, 0, 0] == G[1, 3, 3]
    assert at_nodes[0, 0, 1] == pytest.approx(0.5 * (G[0, 3, 7] + G[2, 7, 3]), rel=1e-14, abs=0)
    mid = 0.5 * (s_grid[3] + s_grid[4])
    between = pinion_compliance_at(G, s_grid, np.array([[mid, s_grid[7]]]), tooth)
    assert between[0, 0, 0] == pytest.approx(1e-9 * (1 + 5 * mid + 30 * mid**2), rel=1e-14,
                                              abs=0)  # 1.2e-16
    assert between[0, 1, 1] == G[1, 7, 7]
    # the coupling is bilinear in (s_a, s_b): the symmetrised bilinear field is reproduced
    sym = 0.5 * (G[0] + G[2].T)
    assert between[0, 0, 1] == pytest.approx(0.5 * (sym[3, 7] + sym[4, 7]), rel=1e-14, abs=0)
    with pytest.raises(ValueError, match="outside"):
        pinion_compliance_at(G, s_grid, np.array([[0.2, 0.0]]), tooth)
    with pytest.raises(ValueError, match="reach 1"):
        pinion_compliance_at(G, s_grid, np.array([[0.0, 0.01]]), np.array([[-1, 1]]))


@pytest.mark.slow
def test_pinion_tooth_compliance_does_not_depend_on_the_sector_tooth():
    """The default sector: a load on the teeth next to the middle one (where the other pair
    sits) gives the middle tooth's self-compliance within 1 % (measured 0.2-0.35 % at 10 mm)
    and the same coupling to the teeth on either side (rotational symmetry of the ring)."""
    case = default_case()
    geo = pinion_rack_geometry(case)
    assert pinion_sector_teeth(geo) == 11
    t = FeTimings()
    body, _ = build_pinion_body(case, 0.010, "hex20", t)
    s = pinion_radius_grid(geo, 6)
    grids = {k: pinion_compliance_grid(body, geo, s, t, loaded=k, reach=1) for k in (-1, 0, 1)}
    mid = np.diagonal(grids[0][1])
    for k in (-1, 1):
        assert np.allclose(np.diagonal(grids[k][1]), mid, rtol=0.01)
    # coupling middle -> +1 equals -1 -> middle (same tooth pair, shifted by one tooth)
    assert np.allclose(grids[0][2], grids[-1][2], rtol=0.02)


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    """A coarse FE curve of the default case, cached in a private directory for the module."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RACKDYN_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        case = default_case()
        yield case, fe_curve(case, size=0.015, n_positions=24, progress=False)


@pytest.mark.slow
def test_coarse_fe_curve_is_near_the_analytical_curve(coarse):
    from rackdyn.fem.analytical import analytical_curve

    case, curve = coarse
    ana = analytical_curve(case, positions=curve.position)
    assert curve.mean == pytest.approx(ana.mean, rel=0.25)
    assert np.all(curve.mesh_stiffness > 0)
    # stiffest near the supports, softest in the bay: the modulation is there
    mid = np.argmin(np.abs(curve.position - 0.9))
    assert curve.mesh_stiffness[:3].mean() > curve.mesh_stiffness[mid - 1: mid + 2].mean()


@pytest.mark.slow
def test_fe_cache_reads_back_the_same_curve(coarse):
    case, curve = coarse
    again = fe_curve(case, size=0.015, n_positions=24, progress=False)
    assert again.metadata["cached"] is True
    assert np.array_equal(again.mesh_stiffness, curve.mesh_stiffness)


def test_cache_key_and_atomic_store(tmp_path, monkeypatch):
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    case = default_case()
    x = np.linspace(0.6, 1.2, 10)
    k1 = fe_cache.cache_key(case, x, size=0.006)
    assert k1 != fe_cache.cache_key(case, x, size=0.004)
    assert k1 != fe_cache.cache_key(case.replace("material", poisson_ratio=0.29), x, size=0.006)
    assert k1 == fe_cache.cache_key(case.replace("vehicle", wheel_radius=0.5), x, size=0.006)
    fe_cache.store(k1, {"a": np.arange(3)})
    assert np.array_equal(fe_cache.load(k1)["a"], np.arange(3))
    assert not list(tmp_path.glob("*.tmp"))
    (tmp_path / f"{k1}.npz").write_bytes(b"broken")
    assert fe_cache.load(k1) is None


@pytest.mark.slow
def test_elastic_supports_change_fe_and_analytical_alike(coarse):
    """Fastening stiffness: both methods soften by the same amount and agree on how the
    support modulation (the 1/L line) changes."""
    from rackdyn.fem.analytical import analytical_curve
    from rackdyn.rom.analysis.bay_curve import bay_summary

    case, rigid = coarse
    soft_case = case.replace("supports", vertical_stiffness=1e9, longitudinal_stiffness=1e9)
    soft = fe_curve(soft_case, size=0.015, n_positions=24, progress=False)
    ana_rigid = analytical_curve(case, positions=rigid.position)
    ana_soft = analytical_curve(soft_case, positions=soft.position)
    assert soft.mean < 0.8 * rigid.mean
    # measured 4.1e-3
    assert soft.mean / rigid.mean == pytest.approx(ana_soft.mean / ana_rigid.mean, rel=0.021)
    def line(curve):  # the support line at 1/L, L = 0.6 m
        return bay_summary(curve, 0.6).amplitude_1_per_L

    fe_change = line(soft) / line(rigid)
    ana_change = line(ana_soft) / line(ana_rigid)
    assert fe_change == pytest.approx(ana_change, rel=0.2)


@pytest.mark.slow
def test_cli_fe_stiffness_csv(coarse, tmp_path):
    from rackdyn.app.cli import main

    out = tmp_path / "fe.csv"
    assert main(["stiffness", "--method", "fe", "--size", "15", "--positions", "24", "--out",
                 str(out)]) == 0
    import pandas as pd

    df = pd.read_csv(out)
    assert np.allclose(df.mesh_stiffness_N_per_m, coarse[1].mesh_stiffness)  # from the cache


def _coarse_compliances(case, curve):
    from rackdyn.fem.curve import default_bay

    geo = pinion_rack_geometry(case)
    cs, res, cached = fe_compliances(case, curve.position, 0.015, "hex20", default_bay(geo),
                                     progress=False)
    assert cached
    return geo, cs, res


@pytest.mark.slow
def test_fe_hertz_term_is_added_once(coarse):
    """Single-pair positions: 1/k_pair minus the FE rack and pinion compliances is the Hertz
    term 4 (1 - nu^2) / (pi E L) = 9.19562e-11 m/N (hand value, fem/tooth_compliance.py),
    0.920 um under 10 kN; doubling or dropping the term fails."""
    from rackdyn.fem.fe_stiffness import _sector_teeth

    case, curve = coarse
    geo, cs, res = _coarse_compliances(case, curve)
    single = cs.pairs_in_contact == 1
    assert single.sum() >= 5
    reach = (res["pinion_grid"].shape[0] - 1) // 2
    s = np.where(cs.active, cs.s, res["s_grid"][0])
    C_p = pinion_compliance_at(res["pinion_grid"], res["s_grid"], s, _sector_teeth(s, cs.active,
                                                                                    reach))
    col = np.argmax(cs.active[single], axis=1)
    rows = np.nonzero(single)[0]
    structural = res["C_rack"][rows, col, col] + C_p[rows, col, col]
    contact = 1.0 / curve.pair_stiffness[rows, col] - structural
    assert np.allclose(contact, 9.19562e-11, rtol=1e-5)
    assert np.allclose(10e3 * contact, 0.920e-6, rtol=1e-3)
    assert np.allclose(curve.mesh_stiffness[rows], curve.pair_stiffness[rows, col], rtol=1e-12)


@pytest.mark.slow
def test_fe_and_analytical_switch_pairs_at_the_form_circle_limit(coarse):
    """Both curves count the pairs of the path from the pinion's form circle (r_F = 340.02
    mm, 13.7 mm before the base-tangent point) to its tip circle, and the FE pinion
    compliance varies over those last 13.7 mm (no clamped radius)."""
    from rackdyn.fem.analytical import analytical_curve

    case, curve = coarse
    geo, cs, res = _coarse_compliances(case, curve)
    ana = analytical_curve(case, positions=curve.position)
    a, m = math.radians(14.0), 31.831e-3
    r = 11 * m
    rb = r * math.cos(a)
    s_start = r * math.sin(a) - math.sqrt(0.34002**2 - rb**2)
    s_end = -(math.sqrt((r + 0.9 * m) ** 2 - rb**2) - rb * math.tan(a))
    k = np.arange(-5, 40)
    flank = (k + 0.5) * math.pi * m + math.pi * m / 4  # loaded rack flanks on y = 0
    s = (flank[None, :] - curve.position[:, None]) * math.cos(a)
    hand = ((s <= s_start) & (s >= s_end)).sum(axis=1)
    assert np.array_equal(curve.pairs_in_contact, hand)
    assert np.array_equal(ana.pairs_in_contact, hand)
    old = pinion_rack_geometry(case.replace("gear", contact_path="limit_at_base_tangent"))
    assert not np.array_equal(contact_states(old, curve.position).pairs_in_contact, hand)
    s_grid = res["s_grid"]
    assert s_grid[-1] == pytest.approx(geo.s_start, abs=1e-12)
    last = s_grid >= geo.s_start - 13.7e-3
    assert last.sum() >= 3
    reach = (res["pinion_grid"].shape[0] - 1) // 2
    diag = np.diagonal(res["pinion_grid"][reach])[last]
    # no frozen values: each grid step changes the compliance (a clamped radius repeated them)
    assert np.all(np.abs(np.diff(diag)) > 1e-3 * diag[:-1])


def test_fe_refuses_a_path_beyond_the_involute():
    case = default_case().replace("gear", contact_path="full_addendum")
    from rackdyn.meshes.case import CaseError

    with pytest.raises(CaseError, match="contact_path = 'full_addendum'.*base-tangent"):
        fe_curve(case, size=0.015, n_positions=4, progress=False)


def test_bodies_built_side_by_side_give_the_serial_numbers(tmp_path, monkeypatch):
    """The pinion built in a second thread (its PARDISO calls on one thread) while the rack is
    built: the rack's compliances are bit for bit those of the bodies built one after the
    other, the pinion's equal to rounding (one PARDISO thread against two; measured 1.8e-16),
    and the timings of both bodies are there."""
    from rackdyn.fem import fe_stiffness

    case = default_case()
    geo = pinion_rack_geometry(case)
    x = np.linspace(0.6, 0.6 + geo.pitch, 9)
    out = {}
    for overlap in (False, True):
        monkeypatch.setattr(fe_stiffness, "OVERLAP_BODIES", overlap)
        monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path / str(overlap)))
        _, out[overlap], cached = fe_stiffness.fe_compliances(case, x, 0.012, "hex20", 1,
                                                              progress=False)
        assert not cached
    serial, beside = out[False], out[True]
    assert np.array_equal(serial["C_rack"], beside["C_rack"])
    grid = serial["pinion_grid"]
    assert np.abs(beside["pinion_grid"] - grid).max() < 1e-15 * np.abs(grid).max()
    timings = beside["timings_obj"].as_dict()
    for body in ("rack", "pinion"):
        for stage in fe_stiffness.STAGES:
            assert timings[f"{body}_{stage}_s"] > 0.0
    assert timings["rhs"] == serial["timings_obj"].n_rhs
