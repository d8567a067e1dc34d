"""3D FE stiffness: the chord read-out against beam theory, the coarse default-case curve,
the cache."""

import math

import numpy as np
import pytest
from rackdyn.fem import fe_cache
from rackdyn.fem.elasticity import assemble_stiffness, clamp
from rackdyn.fem.fe_stiffness import FeBody, chord_measure_matrix, fe_curve, line_load_matrix
from rackdyn.fem.solvers import factorize
from rackdyn.fem.tooth_compliance import cantilever_compliance
from rackdyn.meshes.case import default_case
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
    assert c_fe == pytest.approx(cb + cs + ca, rel=0.025)  # measured: -1.3 %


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
    from rackdyn.validation.compare_stiffness import spectral_line

    case, rigid = coarse
    soft_case = case.replace("supports", vertical_stiffness=1e9, longitudinal_stiffness=1e9)
    soft = fe_curve(soft_case, size=0.015, n_positions=24, progress=False)
    ana_rigid = analytical_curve(case, positions=rigid.position)
    ana_soft = analytical_curve(soft_case, positions=soft.position)
    assert soft.mean < 0.8 * rigid.mean
    assert soft.mean / rigid.mean == pytest.approx(ana_soft.mean / ana_rigid.mean, rel=0.15)
    fe_change = spectral_line(soft, 1 / 0.6)[0] / spectral_line(rigid, 1 / 0.6)[0]
    ana_change = spectral_line(ana_soft, 1 / 0.6)[0] / spectral_line(ana_rigid, 1 / 0.6)[0]
    assert fe_change == pytest.approx(ana_change, rel=0.2)


@pytest.mark.slow
def test_cli_fe_stiffness_csv(coarse, tmp_path):
    from rackdyn.validation.cli import main

    out = tmp_path / "fe.csv"
    assert main(["stiffness", "--method", "fe", "--size", "15", "--positions", "24", "--out",
                 str(out)]) == 0
    import pandas as pd

    df = pd.read_csv(out)
    assert np.allclose(df.mesh_stiffness_N_per_m, coarse[1].mesh_stiffness)  # from the cache
