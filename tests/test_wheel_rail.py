"""Tests of rackdyn.rom.contact.wheel_rail: Hertz, Kalker creep with saturation, flange contact.

The laws are the compiled scalar functions the time loop calls (rackdyn.rom.dynamics.compiled).
"""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact import kalker
from rackdyn.rom.contact import wheel_rail as wr


def test_hertz_constant_is_near_the_elliptic_hertz_approach():
    """Zhai's G = 4.57e-8 R^-0.149 is a fit to Hertz's theory of a conical tread on a rail
    head: against the approach of the full Hertz ellipse (Johnson 1985, eq. (4.41), elliptic
    integrals; rackdyn.rom.contact.kalker), steel E = 210 GPa, nu = 0.3, rail crown 300 mm,
    35 kN, the fit's G lies 5.1-7.1 % above Hertz's for R = 0.3-0.6 m (measured; 6.0 % at
    0.43 m) and falls with R as Hertz's does (Hertz's own exponent here: -0.176)."""
    for radius in (0.3, 0.43, 0.6):
        ell = kalker.hertz_ellipse(35e3, radius, math.inf, 0.3, 210e9, 0.3)
        hertz = ell.approach / 35e3 ** (2 / 3)  # delta = G N^(2/3) [m/N^(2/3)]
        assert wr.hertz_constant(radius) == pytest.approx(hertz, rel=0.08)  # measured <= 7.1 %
    assert wr.hertz_constant(0.3) > wr.hertz_constant(0.43) > wr.hertz_constant(0.6)


def test_hertz_force_inverts_the_approach():
    g = wr.hertz_constant(0.43)
    load = 35e3
    delta = g * load ** (2 / 3)  # delta = G P^(2/3)
    assert wr.hertz_force(delta, g) == pytest.approx(load, rel=1e-12)
    assert wr.hertz_force(-1e-5, g) == 0.0  # no tension
    assert wr.hertz_force(0.0, g) == 0.0


def test_hertz_cube_root_is_the_load_to_the_one_third():
    """The loop's (N, N^(1/3)) from the one Hertz law: N by Zhai's delta = G P^(2/3), the root
    against P^(1/3); no contact gives (0, 0)."""
    g = wr.hertz_constant(0.43)
    for load in (1e3, 35e3, 80e3):
        normal, root = wr.hertz_force_and_cube_root(g * load ** (2 / 3), g)
        assert normal == pytest.approx(load, rel=1e-12)
        assert root == pytest.approx(load ** (1 / 3), rel=1e-12)
    assert wr.hertz_force_and_cube_root(-1e-6, g) == (0.0, 0.0)


def test_hertz_stiffness_is_the_derivative():
    g = wr.hertz_constant(0.43)
    d = g * 35e3 ** (2 / 3)
    h = 1e-10
    fd = (wr.hertz_force(d + h, g) - wr.hertz_force(d - h, g)) / (2 * h)
    assert wr.hertz_stiffness(35e3, g) == pytest.approx(fd, rel=1.7e-10)  # 3.5e-11


def test_bad_radius_is_refused():
    with pytest.raises(ValueError, match="radius"):
        wr.hertz_constant(-0.4)


def test_saturation_factor_shen_hedrick_elkins():
    mu_n = 1e4
    beta = np.array([1e-6, 0.5, 1.0, 2.0, 3.0, 4.0, 10.0])
    eps = np.array([wr.saturation_factor(b * mu_n, mu_n) for b in beta])
    expected = np.where(beta <= 3, 1 - beta / 3 + beta**2 / 27, 1 / beta)
    np.testing.assert_allclose(eps, expected, rtol=5e-10)  # measured 1e-10
    sat = eps * beta * mu_n
    assert np.all(sat <= mu_n * (1 + 1e-9))
    assert sat[4] == pytest.approx(mu_n, rel=5e-10)  # reaches mu N at beta = 3 (1e-10)
    assert np.all(np.diff(sat) >= -1e-9)  # monotone


def test_saturation_tangent_is_the_slope_of_the_saturated_force():
    """The tangent against central differences of F_sat(F_lin) = eps(F_lin) F_lin."""
    mu_n = 1e4

    def sat(f_lin):
        return wr.saturation_factor(f_lin, mu_n) * f_lin

    for beta in (0.01, 0.5, 1.5, 2.5, 2.9):
        f = beta * mu_n
        h = 1e-4 * mu_n
        slope = (sat(f + h) - sat(f - h)) / (2 * h)
        # measured 3.7e-10 at every beta (the difference quotient's h^2 term)
        assert wr.saturation_tangent(sat(f), mu_n) == pytest.approx(slope, rel=0, abs=2e-9)
    assert wr.saturation_tangent(0.0, mu_n) == pytest.approx(1.0, rel=1e-12)
    assert wr.saturation_tangent(sat(3.0 * mu_n), mu_n) < 1e-4  # saturated: no stiffness
    assert wr.saturation_tangent(sat(5.0 * mu_n), mu_n) == 0.0
    assert wr.saturation_tangent(10.0, 0.0) == 0.0  # unloaded wheel


def test_saturation_rest_is_the_cube_of_one_less_a_third_of_beta():
    """1 - F_sat / (mu N) = (1 - beta/3)^3 of Shen, Hedrick & Elkins' cubic (beta = F_lin /
    (mu N) <= 3), 0 beyond saturation: the cube of the tangent's square root."""
    mu_n = 1e4
    for beta in (0.0, 0.01, 0.5, 1.5, 2.5, 2.9):
        f_sat = wr.saturation_factor(beta * mu_n, mu_n) * beta * mu_n
        rest = wr.saturation_rest(f_sat, mu_n)
        # measured at most 3.75e-11 (beta 1.5): the 1e-6 N guard on the limit shifts beta
        # by 1e-10 of itself
        assert rest == pytest.approx((1.0 - beta / 3.0) ** 3, rel=0, abs=1.9e-10)
        # measured at most 8.9e-16
        assert rest ** (2.0 / 3.0) == pytest.approx(wr.saturation_tangent(f_sat, mu_n),
                                                    rel=4.4e-15, abs=1e-15)
    assert wr.saturation_rest(2.0 * mu_n, mu_n) == 0.0  # beyond mu N: none
    assert wr.saturation_rest(10.0, 0.0) == 0.0  # unloaded wheel


def test_creep_forces_linear_for_small_creepage_and_bounded():
    f11, f22, f23, f33 = 7e6, 6.3e6, 12e3, 30.0
    fx, fy, mz = wr.creep_forces(1e-6, -2e-6, 0.0, 35e3, 35e3, f11, f22, f23, f33, 0.3)
    # Kalker linear: F_x = -f11 xi_x, F_y = -f22 xi_y, M_z = f23 xi_y (eps ~ 1 - beta/3)
    beta = math.hypot(7.0, 12.6) / (0.3 * 35e3)
    eps = 1 - beta / 3 + beta**2 / 27
    np.testing.assert_allclose([fx, fy, mz], [-7.0 * eps, 12.6 * eps, -0.024 * eps], rtol=1e-12)
    big = wr.creep_forces(0.1, 0.1, 0.0, 35e3, 35e3, f11, f22, f23, f33, 0.3)
    assert math.hypot(big[0], big[1]) == pytest.approx(0.3 * 35e3, rel=4.8e-10)  # 9.5e-11
    assert wr.creep_forces(0.1, 0.1, 0.1, 0.0, 35e3, f11, f22, f23, f33, 0.3) == (0.0, 0.0, 0.0)


def test_creep_coefficients_scale_with_the_published_load_exponents():
    """f11, f22 ~ N^(2/3), f23 ~ N, f33 ~ N^(4/3) (ab ~ N^(2/3)): tiny creepages, no saturation,
    one coefficient at a time."""
    n0, n1 = 30e3, 60e3
    ratio = n1 / n0

    def lin(xi, normal, coeff):
        c = [0.0, 0.0, 0.0, 0.0]
        c[coeff] = [7e6, 6.3e6, 12e3, 30.0][coeff]
        return np.array(wr.creep_forces(*xi, normal, n0, *c, 1e6))  # mu huge: linear

    for coeff, xi, comp, exponent in ((0, (1e-7, 0, 0), 0, 2 / 3), (1, (0, 1e-7, 0), 1, 2 / 3),
                                      (2, (0, 1e-7, 0), 2, 1.0), (3, (0, 0, 1e-7), 2, 4 / 3)):
        f0 = lin(xi, n0, coeff)[comp]
        f1 = lin(xi, n1, coeff)[comp]
        assert f1 / f0 == pytest.approx(ratio**exponent, rel=8e-12), coeff  # 1.6e-12


def test_creep_forces_at_a_given_load_root_scale_as_the_published_exponents():
    """creep_forces_at (the loop's form, given (N/N_0)^(1/3)) at N = 2 N_0 and a root of
    2^(1/3): f11 ~ N^(2/3), f23 ~ N, f33 ~ N^(4/3) against the forces at N_0 (root 1)."""
    n0 = 30e3
    f = (7e6, 6.3e6, 12e3, 30.0)
    xi = (1e-7, 2e-7, 1e-7)
    at0 = np.array(wr.creep_forces_at(*xi, n0, 1.0, *f, 1e6))  # mu huge: linear
    at2 = np.array(wr.creep_forces_at(*xi, 2 * n0, 2 ** (1 / 3), *f, 1e6))
    lin = lambda r: np.array([  # noqa: E731 -- Kalker's linear forces at scaling r = N/N_0
        -f[0] * r ** (2 / 3) * xi[0],
        -f[1] * r ** (2 / 3) * xi[1] - f[2] * r * xi[2],
        f[2] * r * xi[1] - f[3] * r ** (4 / 3) * xi[2]])
    eps = [wr.saturation_factor(math.hypot(*lin(r)[:2]), 1e6 * n) for r, n in ((1, n0),
                                                                                (2, 2 * n0))]
    np.testing.assert_allclose(at0, eps[0] * lin(1.0), rtol=1e-12)
    np.testing.assert_allclose(at2, eps[1] * lin(2.0), rtol=1e-12)
    assert wr.creep_forces_at(*xi, 0.0, 0.0, *f, 0.3) == (0.0, 0.0, 0.0)


def test_flange_force_is_one_sided_per_wheel():
    c, k = 8e-3, 14.6e6
    y = [10e-3, -10e-3, 10e-3, -10e-3, 5e-3]
    side = [1.0, 1.0, -1.0, -1.0, 1.0]
    f = [wr.flange_force(a, s, c, k) for a, s in zip(y, side, strict=True)]
    # left wheel touches the left rail when moving left; right wheel when moving right
    np.testing.assert_allclose(f, [k * 2e-3, 0.0, 0.0, -k * 2e-3, 0.0])


def test_parameters_of_the_default_case():
    p = wr.wheel_rail_parameters(default_case(), 28973.0)
    assert p.half_contact_distance == pytest.approx(0.53)
    assert p.reference_load == pytest.approx(28973.0 * 9.81 / 8)
    assert p.reference_compression == pytest.approx(p.hertz_g * p.reference_load ** (2 / 3))
    assert p.relaxation_length == default_case().track.creep_relaxation_length == 5.0e-3
    assert p.flange_angle == pytest.approx(math.radians(70.0))
    # docs/theory/dynamics.md orders of magnitude (35.5 kN, R 0.43 m, nu 0.3): at N_0 = 35.5 kN
    c = p.creep
    assert 6.5e6 < c.f11 < 7.7e6 and 6.0e6 < c.f22 < 6.6e6
    assert 11e3 < c.f23 < 13e3 and 20.0 < c.f33 < 41.0


def test_relaxation_length_follows_the_case():
    case = default_case().replace("track", creep_relaxation_length=8e-3)
    assert wr.wheel_rail_parameters(case, 28973.0).relaxation_length == 8e-3
