"""Tests of rackdyn.rom.contact.wheel_rail: Hertz, Kalker creep with saturation, flange contact."""

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact import wheel_rail as wr


def test_hertz_constant_and_force_follow_zhai():
    g = wr.hertz_constant(0.43)
    assert g == pytest.approx(4.57e-8 * 0.43**-0.149)
    load = 35e3
    delta = g * load ** (2 / 3)  # delta = G P^(2/3)
    assert wr.hertz_force(delta, g) == pytest.approx(load)
    np.testing.assert_array_equal(wr.hertz_force([-1e-5, 0.0], g), [0.0, 0.0])  # no tension


def test_hertz_stiffness_is_the_derivative():
    g = wr.hertz_constant(0.43)
    d = g * 35e3 ** (2 / 3)
    h = 1e-10
    fd = (wr.hertz_force(d + h, g) - wr.hertz_force(d - h, g)) / (2 * h)
    assert wr.hertz_stiffness(35e3, g) == pytest.approx(fd, rel=1e-6)


def test_bad_radius_is_refused():
    with pytest.raises(ValueError, match="radius"):
        wr.hertz_constant(-0.4)


def test_saturation_factor_shen_hedrick_elkins():
    mu_n = 1e4
    beta = np.array([1e-6, 0.5, 1.0, 2.0, 3.0, 4.0, 10.0])
    eps = wr.saturation_factor(beta * mu_n, mu_n)
    expected = np.where(beta <= 3, 1 - beta / 3 + beta**2 / 27, 1 / beta)
    np.testing.assert_allclose(eps, expected, rtol=1e-9)
    sat = eps * beta * mu_n
    assert np.all(sat <= mu_n * (1 + 1e-9))
    assert sat[4] == pytest.approx(mu_n)  # reaches mu N at beta = 3
    assert np.all(np.diff(sat) >= -1e-9)  # monotone


def test_creep_forces_linear_for_small_creepage_and_bounded():
    k = wr.kalker_matrix(10e6, 8.5e6, 1e3, 100.0)
    xi = np.array([[1e-6, -2e-6, 0.0]])
    f = wr.creep_forces(xi, np.array([1.0]), k, np.array([1e4]))
    np.testing.assert_allclose(f[0, :2], [-10.0, 17.0], rtol=1e-3)
    big = wr.creep_forces(np.array([[0.1, 0.1, 0.0]]), np.array([1.0]), k, np.array([1e4]))
    assert np.hypot(big[0, 0], big[0, 1]) == pytest.approx(1e4, rel=1e-9)


def test_flange_force_is_one_sided_per_wheel():
    c, k = 8e-3, 14.6e6
    y = np.array([10e-3, -10e-3, 10e-3, -10e-3, 5e-3])
    side = np.array([1.0, 1.0, -1.0, -1.0, 1.0])
    f = wr.flange_force(y, side, c, k)
    # left wheel touches the left rail when moving left; right wheel when moving right
    np.testing.assert_allclose(f, [k * 2e-3, 0.0, 0.0, -k * 2e-3, 0.0])


def test_parameters_of_the_default_case():
    p = wr.wheel_rail_parameters(default_case(), 28973.0)
    assert p.half_contact_distance == pytest.approx(0.53)
    assert p.reference_load == pytest.approx(28973.0 * 9.81 / 8)
    assert p.reference_compression == pytest.approx(p.hertz_g * p.reference_load ** (2 / 3))
    assert p.relaxation_length == default_case().track.creep_relaxation_length == 5.0e-3


def test_relaxation_length_follows_the_case():
    case = default_case().replace("track", creep_relaxation_length=8e-3)
    assert wr.wheel_rail_parameters(case, 28973.0).relaxation_length == 8e-3
