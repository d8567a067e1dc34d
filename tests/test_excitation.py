"""Tests of rom.track.excitation: rail profiles per wheel, time lag, ramp, reproducibility."""

import numpy as np
import pytest
from rackdyn.rom.track.excitation import build_excitation, ramp
from rackdyn.rom.track.irregularity import TrackIrregularity

BAND = (1.5, 300.0)


def test_ramp_fades_in_smoothly():
    t = np.array([-1.0, 0.0, 0.25, 0.5, 0.75, 1.0])
    f, rate = ramp(t, 0.0, 0.5)
    np.testing.assert_allclose(f, [0.0, 0.0, 0.5, 1.0, 1.0, 1.0], atol=1e-15)
    assert rate[2] == pytest.approx(np.pi)  # 0.5 pi / T
    np.testing.assert_array_equal(ramp(t, 0.0, 0.0)[0], np.ones(6))


def test_wheel_profiles_are_the_rails_of_the_fra_sample():
    exc = build_excitation(0.0, 100.0, 5, 3, BAND, 0.0, 0.0)
    x = np.linspace(10.0, 90.0, 2001)
    ref = TrackIrregularity.sample(x, 5, 3, BAND)
    z_l, z_r = ref.rail_vertical()
    y_l, y_r = ref.rail_lateral()
    z, y = exc.wheel_profiles(np.repeat(x[:, None], 8, axis=1))
    scale = z_l.std()
    # the spline through the sample, against the sample: measured 8.5e-7 of the std
    np.testing.assert_allclose(z[:, 0], z_l, rtol=0, atol=4.5e-6 * scale)
    np.testing.assert_allclose(z[:, 7], z_r, rtol=0, atol=4.5e-6 * scale)
    np.testing.assert_allclose(y[:, 2], y_l, rtol=0, atol=4.5e-6 * y_l.std())
    np.testing.assert_allclose(y[:, 5], y_r, rtol=0, atol=4.5e-6 * y_l.std())
    zv, slope = exc.rack_profile(x)
    np.testing.assert_allclose(zv, ref.vertical, rtol=0, atol=4.5e-6 * scale)
    np.testing.assert_allclose(slope[1:-1], np.gradient(ref.vertical, x)[1:-1],
                               atol=2e-3 * np.abs(slope).max())


def test_time_lag_between_wheelsets():
    exc = build_excitation(-20.0, 120.0, 5, 1, BAND, 0.0, 0.0)
    v, a = 6.1, np.array([6.1, 6.1, 3.9, 3.9, -3.9, -3.9, -6.1, -6.1])  # lag 2 s
    t = np.arange(0.0, 10.0, 0.01)
    z, _ = exc.wheel_profiles(v * t[:, None] + a)
    lag = (a[0] - a[6]) / v  # trailing wheelset sees the leading one's profile later
    i = int(round(lag / 0.01))
    np.testing.assert_allclose(z[i:, 6], z[:-i, 0], atol=1e-12)


def test_same_seed_same_track_whatever_the_range():
    a = build_excitation(0.0, 50.0, 5, 7, BAND, 0.0, 0.0)
    b = build_excitation(-30.0, 200.0, 5, 7, BAND, 0.0, 0.0)
    x = np.linspace(5.0, 45.0, 101)
    # measured 1.6e-13
    np.testing.assert_allclose(a.rack_profile(x)[0], b.rack_profile(x)[0], rtol=8e-13, atol=1e-15)


def test_smooth_track_and_range_check():
    exc = build_excitation(0.0, 10.0, 5, 1, BAND, 0.0, 0.0, enabled=False)
    z, y = exc.wheel_profiles(np.ones((3, 8)))
    assert not z.any() and not y.any()
    rough = build_excitation(0.0, 10.0, 5, 1, BAND, 0.0, 0.0)
    with pytest.raises(ValueError, match="outside"):
        rough.rack_profile([100.0])


def test_solve_tridiagonal_is_lapacks_banded_solve():
    """The spline's tridiagonal solve (no scipy.linalg import) against LAPACK's banded LU
    (scipy.linalg.solve_banded, the independent reference) on the not-a-knot matrix of the
    spline and on a random diagonally dominant one; and the residual of the system."""
    from rackdyn.rom.track.excitation import solve_tridiagonal
    from scipy.linalg import solve_banded

    rng = np.random.default_rng(7)
    for n in (4, 7, 5000):
        spline = (np.r_[np.ones(n - 2), 2.0], np.r_[1.0, np.full(n - 2, 4.0), 1.0],
                  np.r_[2.0, np.ones(n - 2)])
        rand = (rng.uniform(-1, 1, n - 1), rng.uniform(2.5, 4.0, n), rng.uniform(-1, 1, n - 1))
        for sub, diag, sup in (spline, rand):
            rhs = rng.normal(size=n)
            ab = np.zeros((3, n))
            ab[0, 1:], ab[1], ab[2, :-1] = sup, diag, sub
            ours, ref = solve_tridiagonal(sub, diag, sup, rhs), solve_banded((1, 1), ab, rhs)
            # measured 0 (the same elimination, no row swaps: the same bits here, with this
            # LAPACK); asked 1e-14 of the largest unknown, the rounding of another order
            assert np.max(np.abs(ours - ref)) < 1e-14 * np.abs(ref).max()
            resid = diag * ours
            resid[1:] += sub * ours[:-1]
            resid[:-1] += sup * ours[1:]
            assert np.max(np.abs(resid - rhs)) < 1e-13 * np.abs(rhs).max()


def test_uniform_cubic_spline_is_scipys_not_a_knot_spline():
    """The excitation's own spline (no scipy.interpolate import) against
    scipy.interpolate.CubicSpline (not-a-knot, the independent reference) on random data:
    values and slopes inside and beyond the grid, and the coefficient table."""
    from rackdyn.rom.track.excitation import UniformCubicSpline
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(4)
    for n in (4, 5, 9, 400):
        x = -3.0 + 0.075 * np.arange(n)
        y = rng.normal(size=n) * 1e-3
        ours, ref = UniformCubicSpline(x, y), CubicSpline(x, y)
        xs = np.linspace(x[0] - 0.05, x[-1] + 0.05, 1001)
        scale = np.abs(y).max()
        # measured up to 1.0e-13 (values) and 1.9e-13 (slopes x h) of the data's largest
        # value, rounding of two different solves; asked 5e-13 and 1e-12
        assert np.max(np.abs(ours(xs) - ref(xs))) < 5e-13 * scale
        assert np.max(np.abs(ours(xs, 1) - ref(xs, 1))) < 1e-12 * scale / 0.075
        assert np.allclose(ours.c, ref.c, rtol=0.0, atol=1e-11 * scale / 0.075**3)
    with pytest.raises(ValueError, match="at least 4 points"):
        UniformCubicSpline(x[:3], y[:3])
    with pytest.raises(ValueError, match="uniform grid"):
        UniformCubicSpline(np.array([0.0, 1.0, 3.0, 4.0]), np.zeros(4))
