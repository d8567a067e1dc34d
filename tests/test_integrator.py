"""Tests of rom.dynamics.integrator: Zhai's scheme, its stability bound, the time-step checks."""

import math
import warnings

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics import integrator as ig
from rackdyn.rom.dynamics.simulate import prepare
from rackdyn.rom.dynamics.system import Layout
from scipy.optimize import linear_sum_assignment

# The lumped track at its step of 1e-4 s: the integrator and its stability bound are checked
# on the system whose modes the hand bound is written for (the lumped track's stiffest mode);
# the flexible default's own bound and step: tests/test_flexible_coupling.py and
# tests/test_flexible_convergence.py.
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)


def amplification(omega_dt, zeta):
    """4x4 amplification matrix of Zhai's method (psi = phi = 1/2), state [X, V dt]_n,n-1."""
    w = omega_dt
    an = np.array([-w * w, -2 * zeta * w, 0.0, 0.0])
    am = np.array([0.0, 0.0, -w * w, -2 * zeta * w])
    m = np.zeros((4, 4))
    m[0] = np.array([1.0, 1.0, 0.0, 0.0]) + an - 0.5 * am
    m[1] = np.array([0.0, 1.0, 0.0, 0.0]) + 1.5 * an - 0.5 * am
    m[2, 0] = m[3, 1] = 1.0
    return m


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.5, 1.0, 3.0])
def test_critical_omega_is_the_spectral_radius_limit(zeta):
    wc = float(ig.zhai_critical_omega(zeta))
    below = np.abs(np.linalg.eigvals(amplification(0.999 * wc, zeta))).max()
    above = np.abs(np.linalg.eigvals(amplification(1.001 * wc, zeta))).max()
    assert below <= 1.0 + 1e-9 < above
    assert float(ig.zhai_critical_omega(0.0)) == pytest.approx(2.0)  # dt < 2 / omega


class Oscillator:
    """A one-DOF kernel x'' = -w^2 x - 2 zeta w x' in the layout of rackdyn.rom.dynamics.system."""

    def __init__(self, omega, zeta):
        self.layout = Layout.of(1, 0)
        self.omega, self.zeta = omega, zeta
        self.output_matrix = np.zeros((self.layout.size, 1))
        self.output_matrix[0, 0] = 1.0  # record x

    def evaluate(self, state, offset):
        lay = self.layout
        x, v = state[:, lay.X], state[:, lay.V]
        state[:, lay.A] = -self.omega**2 * x - 2 * self.zeta * self.omega * v
        state[:, lay.DFC] = 0.0

    def outputs(self, state, out):
        np.matmul(state, self.output_matrix, out=out)


def run_oscillator(omega, zeta, dt, t_end):
    k = Oscillator(omega, zeta)
    state = np.zeros((1, k.layout.size))
    state[0, 0] = 1.0
    n = int(round(t_end / dt))
    steps, out = ig.integrate(k, state, dt, n, lambda s: np.zeros((len(s), 1, 0)), 0, 1)
    return steps * dt, out[0, :, 0]


def test_integrate_is_second_order_accurate():
    omega, zeta = 2 * math.pi, 0.05
    wd = omega * math.sqrt(1 - zeta**2)
    errors = []
    for dt in (1e-2, 5e-3):
        t, x = run_oscillator(omega, zeta, dt, 2.0)
        exact = np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t))
        errors.append(np.abs(x - exact).max())
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.04)  # measured 7.7e-3


@pytest.mark.parametrize("zeta", [0.0, 0.2])
def test_integrate_is_stable_just_below_the_bound_and_not_above(zeta):
    omega = 1000.0
    dt_c = float(ig.zhai_critical_omega(zeta)) / omega
    _, x = run_oscillator(omega, zeta, 0.99 * dt_c, 3000 * dt_c)
    assert np.abs(x).max() <= 1.5
    with pytest.raises(RuntimeError, match="diverged"):
        run_oscillator(omega, zeta, 1.05 * dt_c, 1e5 * dt_c)


def test_stability_limit_of_a_two_mode_system():
    # oscillator w = 3000 rad/s, zeta = 0.1, plus a first-order state decaying at 8000 1/s
    w, z, lam = 3000.0, 0.1, 8000.0
    mat = np.zeros((3, 3))
    mat[0, 1] = 1.0
    mat[1, 0], mat[1, 1] = -w * w, -2 * z * w
    mat[2, 2] = -lam
    lim = ig.stability_limit(mat, np.array([1.0]), ["x"], rel_tol=1e-6)
    expected = min(float(ig.zhai_critical_omega(z)) / w, 1.0 / lam)  # decoupled: exact
    assert lim.modal_estimate == pytest.approx(expected, rel=1e-9)
    assert lim.time_step == pytest.approx(expected, rel=1e-5)
    assert lim.undamped_bound == pytest.approx(2.0 / w)
    assert lim.mode_dof == "creep_state"
    assert lim.critical_state.startswith("creep_force")


def test_amplification_matrix_of_a_single_oscillator():
    w, z, dt = 3000.0, 0.1, 2e-4
    mat = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    amp = ig.zhai_amplification(mat, 1, dt)
    ref = amplification(w * dt, z)  # in [X, V dt] instead of [X, V]
    scale = np.diag([1.0, dt, 1.0, dt])
    np.testing.assert_allclose(scale @ amp @ np.linalg.inv(scale), ref, atol=1e-12)


def limit():
    return ig.StabilityLimit(2.3e-4, 2.4e-4, 3.0e-4, 6600.0, 1038.0, 0.15, "rail_1_left.z",
                             "creep_force_y_1_left")


def test_too_large_step_is_refused_with_the_limit():
    with pytest.raises(ValueError, match=r"above the stability limit .* dt < 0.00023 s"):
        ig.check_time_step(5e-4, limit(), 83.3)


def test_marginal_step_and_poorly_resolved_mesh_warn():
    with pytest.warns(UserWarning, match="within 10 %"):
        ig.check_time_step(2.2e-4, limit(), 10.0)
    with pytest.warns(UserWarning, match="steps per period"):
        ig.check_time_step(1e-4, limit(), 600.0)  # 16.7 steps per mesh period
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ig.check_time_step(1e-4, limit(), 83.3)  # 120 steps: silent


@pytest.fixture(scope="module")
def smooth():
    return prepare(CASE, 1e9, [0.1], [30 / 3.6], duration=0.1, irregularity=False)


def test_default_case_limits(smooth):
    lim = smooth.limits[0]
    # stiffest mode: the rails on their Hertz contacts near 1 kHz
    assert lim.mode_dof.startswith("rail_") and lim.mode_dof.endswith(".z")
    assert 900.0 < lim.mode_frequency_hz < 1100.0
    assert lim.undamped_bound == pytest.approx(2.0 / lim.omega_max)
    # exact limit below the estimates (non-normal creep/rail coupling): 1.94e-4 s
    assert 1.8e-4 < lim.time_step < lim.modal_estimate < lim.undamped_bound
    assert lim.critical_state.startswith("creep_force")


@pytest.mark.parametrize("factor, grows", [(0.97, False), (1.05, True)])
def test_the_limit_separates_stable_from_unstable_runs(smooth, factor, grows):
    """Zhai's step on the full nonlinear model from a small perturbation of the statics."""
    lay, n = smooth.systems[0].layout, smooth.systems[0].n
    eq = smooth.equilibria[0].state
    rng = np.random.default_rng(0)
    state = eq[None, :].copy()
    state[0, : 2 * n] += 1e-9 * rng.standard_normal(2 * n)
    state[0, lay.FC] += 1e-3 * rng.standard_normal(16)
    dt = factor * smooth.limits[0].time_step
    try:
        ig.integrate(smooth.kernel, state, dt, 1500, smooth.offsets, 0, 100)
        growth = np.abs(state[0, lay.FC] - eq[lay.FC]).max() / 1e-3
    except RuntimeError:
        growth = np.inf
    assert (growth > 1e3) == grows


def test_a_perturbation_decays_to_rest():
    prep = prepare(CASE, 1e9, [0.1], [30 / 3.6], duration=4.0, irregularity=False,
                   settling_time=0.0)
    sys = prep.systems[0]
    state = prep.equilibria[0].state[None, :].copy()
    lay = sys.layout
    state[0, lay.V.start + sys.dof("car_body.z")] += 0.05  # m/s kick
    state[0, lay.V.start + sys.dof("pinion_1.rotation")] += 0.05  # rad/s kick
    _, out = ig.integrate(prep.kernel, state, prep.time_step, prep.n_steps, prep.offsets, 0, 10)
    names = list(sys.output_names)
    acc = out[0][:, [i for i, n in enumerate(names) if "acceleration" in n]]
    first, last = np.abs(acc[:200]).max(), np.abs(acc[-200:]).max()
    assert last < 1.6e-4 * first  # measured 3.3e-5
    fm = out[0][:, names.index("mesh_force_1_N")]
    static = prep.equilibria[0].state[lay.FM.start]
    assert fm[-1] == pytest.approx(static, rel=2.2e-5)  # measured 4.3e-6


def test_zhai_update_is_exact_for_constant_acceleration():
    """Constant A: x = x0 + v0 t + A t^2 / 2 and v = v0 + A t exactly (psi = phi = 1/2 and the
    first step psi = phi = 0 both reproduce uniform acceleration)."""
    dt, n, a = 1e-3, 50, np.array([2.0, -3.0])
    x, v = np.array([1.0, 0.0]), np.array([0.5, 4.0])
    x0, v0 = x.copy(), v.copy()
    prev = None
    for _ in range(n):
        acc = a.copy()
        ig.zhai_update(x, v, acc, prev, dt)
        prev = acc
    t = n * dt
    np.testing.assert_allclose(x, x0 + v0 * t + 0.5 * a * t**2, rtol=1e-12)
    np.testing.assert_allclose(v, v0 + a * t, rtol=1e-12)


def test_stability_limit_is_kept_in_the_result_cache(tmp_path, monkeypatch):
    """The limit of a linearised system computed once is stored ($RACKDYN_CACHE_DIR) and a
    later process (here: the memory cache emptied) loads the same figures without solving an
    eigenproblem; another matrix is another entry."""
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(ig, "_LIMIT_CACHE", {})
    w, z, lam = 2500.0, 0.05, 9000.0
    mat = np.zeros((3, 3))
    mat[0, 1] = 1.0
    mat[1, 0], mat[1, 1] = -w * w, -2 * z * w
    mat[2, 2] = -lam
    first = ig.stability_limit(mat, np.array([1.0]), ["x"])
    assert len(list(tmp_path.glob("*.npz"))) == 1
    monkeypatch.setattr(ig, "_LIMIT_CACHE", {})

    def no_solve(*args, **kwargs):
        raise AssertionError("the cached limit was computed again")

    monkeypatch.setattr(ig, "_stability_limit", no_solve)
    assert ig.stability_limit(mat, np.array([1.0]), ["x"]) == first  # every field, exactly
    monkeypatch.undo()
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(ig, "_LIMIT_CACHE", {})
    mat[1, 0] *= 4.0  # twice the frequency: a new entry and half the undamped bound 2/w
    second = ig.stability_limit(mat, np.array([1.0]), ["x"])
    assert len(list(tmp_path.glob("*.npz"))) == 2
    assert second.undamped_bound == pytest.approx(0.5 * first.undamped_bound, rel=1e-12)


def _oscillator_pair(eigenvalues, dt):
    """(omega_h [rad/s], zeta_h) of the oscillating pair among one step's eigenvalues."""
    lam = eigenvalues[np.argmax(np.abs(np.imag(eigenvalues)))]
    s = np.log(lam) / dt  # = -zeta_h omega_h + i omega_h sqrt(1 - zeta_h^2)
    return abs(s), -s.real / abs(s)


def test_the_scheme_over_damps_a_damped_mode_by_a_second_order_factor():
    """Zhai's scheme on x'' + 2 zeta w x' + w^2 x = 0: its frequency is nearly exact (+0.6 %
    at 1 kHz and 6e-5 s, w dt = 0.377) but its damping ratio is (1 + 0.47 (w dt)^2) times the
    true one (measured 1.0665 at zeta = 0.05, 1.152 at 9e-5 s): the explicit velocity of the
    damping force, not the period, is the loop's error at 600-1000 Hz
    (docs/theory/flexible_track.md). The decay of a free response run through zhai_update is
    the amplification matrix's pair (a fit of the run's three-term recurrence), and the
    factor grows as (w dt)^2: from 6e-5 to 9e-5 s it grows 2.25 times."""
    w, zeta = 2 * math.pi * 1000.0, 0.05
    got = {}
    for dt in (6e-5, 9e-5):
        mat = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
        w_h, z_h = _oscillator_pair(np.linalg.eigvals(ig.zhai_amplification(mat, 1, dt)), dt)
        x, v = np.array([1.0]), np.array([0.0])
        prev, hist = None, []
        for _ in range(400):  # about 24 and 36 periods
            acc = -w * w * x - 2 * zeta * w * v
            ig.zhai_update(x, v, acc, prev, dt)
            prev = acc
            hist.append(x[0])
        h = np.array(hist[50:])  # past the first step's own start
        rows = np.column_stack([h[2:-1], h[1:-2], h[:-3]])
        coef = np.linalg.lstsq(rows, h[3:], rcond=None)[0]  # x_n+1 = a x_n + b x_n-1 + c x_n-2
        w_run, z_run = _oscillator_pair(np.roots([1.0, *(-coef)]), dt)
        assert w_run == pytest.approx(w_h, rel=1e-9) and z_run == pytest.approx(z_h, rel=1e-8)
        got[dt] = (w_h / w, z_h / zeta)
    for dt, (w_ratio, z_ratio) in got.items():  # 6e-5 s: 1.0064 and 1.0665 measured
        assert abs(w_ratio - 1) < 0.02 and z_ratio - 1 > 8 * (w_ratio - 1), dt  # 10.4x, 9.8x
        assert (z_ratio - 1) / (w * dt) ** 2 == pytest.approx(0.47, abs=0.01)  # 0.468, 0.474
    growth = (got[9e-5][1] - 1) / (got[6e-5][1] - 1)
    assert growth == pytest.approx(2.25, rel=0.05)  # (9/6)^2; measured 2.28 (1.3 % off)


def test_the_rate_state_amplification_has_the_full_matrix_nonzero_eigenvalues():
    """The smaller state [z_n, Y'_{n-1}] (2m - n) of the stability limit's bisection: its
    eigenvalues are those of the full [z_n, z_{n-1}] matrix (2m) without the full matrix's
    n zeros, on a coupled, non-normal L (3 second-order DOFs and 2 first-order states, as the
    vehicle's creep forces). Measured: 1.4e-15 of the spectral radius; the full matrix's n
    zeros come out of LAPACK as |z| < 2e-15."""
    rng = np.random.default_rng(7)
    n, m = 3, 8
    mat = np.zeros((m, m))
    mat[:n, n:2 * n] = np.eye(n)
    mat[n:] = rng.normal(size=(m - n, m)) * np.array([4e6] * n + [2e3] * n + [3e3] * (m - 2 * n))
    for dt in (1e-4, 4e-4):
        full = np.linalg.eigvals(ig.zhai_amplification(mat, n, dt))
        small = np.linalg.eigvals(ig.zhai_rate_amplification(mat, n, dt))
        assert small.size == 2 * m - n
        zeros = np.abs(full) < 1e-9
        assert zeros.sum() == n
        radius = np.abs(full).max()
        dist = np.abs(full[~zeros][:, None] - small[None, :])
        rows, cols = linear_sum_assignment(dist)  # each eigenvalue to its own counterpart
        assert dist[rows, cols].max() <= 5e-15 * radius
