"""Tests of rackdyn.rom.contact.kalker: Kalker's table and the Hertz ellipse."""

import math

import numpy as np
import pytest
from rackdyn.rom.contact import kalker


def test_table_reproduces_published_values():
    """Kalker (1967/1990), as reprinted by Garg & Dukkipati (1984, table 5.1) and Iwnicki
    (2006, table 7.1): circular contact a/b = 1 at nu = 0.25: C11 4.12, C22 3.67, C23 1.47,
    C33 1.19; a/b = 0.5 at nu = 0.5: C11 4.83, C22 3.14, C23 1.07, C33 2.22; b/a = 0.5 at
    nu = 0: 4.37, 4.37, 2.35, 0.958."""
    assert kalker.kalker_table_coefficients(1.0, 0.25) == pytest.approx((4.12, 3.67, 1.47, 1.19))
    assert kalker.kalker_table_coefficients(0.5, 0.5) == pytest.approx((4.83, 3.14, 1.07, 2.22))
    assert kalker.kalker_table_coefficients(2.0, 0.0) == pytest.approx((4.37, 4.37, 2.35, 0.958))


def test_longitudinal_and_lateral_coincide_at_nu_zero():
    """At nu = 0 longitudinal and lateral creep are the same elastic problem, so Kalker's
    C11 = C22 for every a/b (a property of the theory the interpolation must keep)."""
    for g in (0.1, 0.35, 1.0, 1.7, 6.0):
        c11, c22, _, _ = kalker.kalker_table_coefficients(g, 0.0)
        assert c11 == pytest.approx(c22)


def test_interpolation_in_nu_is_linear_between_columns():
    lo = kalker.kalker_table_coefficients(1.0, 0.25)
    hi = kalker.kalker_table_coefficients(1.0, 0.5)
    mid = kalker.kalker_table_coefficients(1.0, 0.3)
    for a, b, m in zip(lo, hi, mid, strict=True):
        assert m == pytest.approx(a + 0.2 * (b - a))


def test_hertz_ellipse_circular_limit_is_the_hertz_sphere():
    """A = B (wheel radius = rail crown radius, straight tread): a^3 = 3 N R / (4 E*),
    delta = a^2 / R (Johnson 1985, eq. (4.22))."""
    e, nu, n, r = 210e9, 0.3, 40e3, 0.4
    ell = kalker.hertz_ellipse(n, r, math.inf, r, e, nu)
    e_star = e / (2 * (1 - nu * nu))
    a = (3 * n * r / (4 * e_star)) ** (1 / 3)
    assert ell.a == pytest.approx(a, rel=1e-9)
    assert ell.b == pytest.approx(a, rel=1e-9)
    assert ell.approach == pytest.approx(a * a / r, rel=1e-9)
    near = kalker.hertz_ellipse(n, r, math.inf, r * (1 + 1e-6), e, nu)
    assert near.a == pytest.approx(a, rel=8.5e-7) and near.approach == pytest.approx(a * a / r,
                                                                                   rel=1e-5)


def test_hertz_ellipse_shape_against_a_tabulated_eccentricity():
    """Johnson (1985, sec. 4.2): b/a ~ (A/B)^(2/3) for moderate eccentricity (to 5 % for
    B/A = 1.4 .. 4.3 here), and exactly ab ~ N^(2/3) with the shape independent of N."""
    e, nu = 210e9, 0.3
    for rr in (0.1, 0.2, 0.3):
        ell = kalker.hertz_ellipse(35e3, 0.43, math.inf, rr, e, nu)
        ratio = (0.5 / rr) / (0.5 / 0.43)  # B/A
        assert ell.b / ell.a == pytest.approx(ratio ** (-2 / 3), rel=0.044)  # 8.9e-3
        big = kalker.hertz_ellipse(8 * 35e3, 0.43, math.inf, rr, e, nu)
        assert big.a * big.b / (ell.a * ell.b) == pytest.approx(4.0, rel=1e-9)
        assert big.a / big.b == pytest.approx(ell.a / ell.b, rel=1e-9)


def test_coefficients_of_the_spec_default():
    """docs/theory/dynamics.md: 35.5 kN, R 0.43 m, nu 0.3: f11 ~ 7 MN, f22 ~ 6.3 MN,
    f23 ~ 12 kN m, f33 20-40 N m^2 (rail crown 300 mm, conical tread)."""
    c = kalker.creep_coefficients(35.5e3, 0.43, math.inf, 0.3, 210e9, 0.3)
    assert 1.2 < c.ellipse.a_over_b < 1.35
    assert c.f11 == pytest.approx(7.0e6, rel=0.022)  # measured 4.3e-3
    assert c.f22 == pytest.approx(6.3e6, rel=0.021)  # measured 4.2e-3
    assert c.f23 == pytest.approx(12e3, rel=0.037)  # measured 7.4e-3
    assert 20.0 < c.f33 < 40.0
    g = 210e9 / (2 * 1.3)
    ab = c.ellipse.a * c.ellipse.b
    assert c.f23 == pytest.approx(g * ab**1.5 * c.table[2])


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="a_over_b"):
        kalker.kalker_table_coefficients(20.0, 0.3)
    with pytest.raises(ValueError, match="nu"):
        kalker.kalker_table_coefficients(1.0, 0.7)
    with pytest.raises(ValueError, match="rail_profile_radius"):
        kalker.hertz_ellipse(1e4, 0.43, math.inf, -0.3, 210e9, 0.3)
    with pytest.raises(ValueError, match="load"):
        kalker.hertz_ellipse(0.0, 0.43, math.inf, 0.3, 210e9, 0.3)


def test_table_is_monotone_as_kalkers_theory_is():
    """Every entry of the table against its neighbours (a mistyped or scaled entry breaks the
    order): along a/b, C22 and C23 grow and C33 falls at every nu, C11 grows at nu = 0 and
    0.25 and, at nu = 0.5, from a/b = 0.3 on (Kalker's C11 at nu = 0.5 dips from 4.85 to 4.80
    between a/b = 0.1 and 0.3); along nu, C11, C22 and C23 grow at every a/b."""
    t = kalker.KALKER_TABLE
    c11, c22, c23, c33 = (t[:, 1 + 3 * c: 4 + 3 * c] for c in range(4))
    assert np.all(np.diff(c22, axis=0) > 0) and np.all(np.diff(c23, axis=0) > 0)
    assert np.all(np.diff(c33, axis=0) < 0)
    assert np.all(np.diff(c11[:, :2], axis=0) > 0) and np.all(np.diff(c11[2:, 2], axis=0) > 0)
    for c in (c11, c22, c23):
        assert np.all(np.diff(c, axis=1) > 0)
    assert np.all(np.diff(t[:, 0]) > 0)  # the abscissa a/b itself


def test_narrowest_row_approaches_kalkers_asymptotes():
    """Kalker (1967) for a/b = g -> 0: C11 = pi^2 / (4 (1 - nu)), C22 = pi^2 / 4,
    C33 = pi^2 / (16 (1 - nu) g). The table's row g = 0.1 lies within 6 % of them (measured
    1.7 %, 2.5 % and 5.2 % at most; the row is not yet at the limit)."""
    nu = kalker.KALKER_NU
    row = kalker.KALKER_TABLE[0]
    assert row[0] == pytest.approx(0.1)
    np.testing.assert_allclose(row[1:4], np.pi**2 / (4 * (1 - nu)), rtol=0.03)  # 1.7 %
    np.testing.assert_allclose(row[4:7], np.full(3, np.pi**2 / 4), rtol=0.04)  # 2.5 %
    np.testing.assert_allclose(row[10:13], np.pi**2 / (16 * (1 - nu) * 0.1), rtol=0.06)  # 5.2 %


def test_load_exponents_follow_from_the_hertz_ellipse():
    """f11, f22 ~ ab, f23 ~ (ab)^(3/2), f33 ~ (ab)^2 and Hertz's ab ~ N^(2/3): the exponents
    of N read off the coefficients at 35 and 280 kN (ln ratio / ln 8) are the module's."""
    lo = kalker.creep_coefficients(35e3, 0.43, math.inf, 0.3, 210e9, 0.3)
    hi = kalker.creep_coefficients(8 * 35e3, 0.43, math.inf, 0.3, 210e9, 0.3)
    read = [math.log(getattr(hi, f) / getattr(lo, f)) / math.log(8.0)
            for f in ("f11", "f22", "f23", "f33")]
    assert kalker.load_exponents() == pytest.approx(read, rel=1e-12)
    assert read == pytest.approx([2 / 3, 2 / 3, 1.0, 4 / 3], rel=1e-12)


def test_a_crowned_wheel_on_a_flat_rail_is_the_same_sphere():
    """The wheel's transverse radius enters like the rail's: a wheel crowned to its rolling
    radius on a flat-headed rail is the Hertz sphere of test above (Johnson 1985, eq. 4.22)."""
    e, nu, n, r = 210e9, 0.3, 40e3, 0.4
    a = (3 * n * r / (4 * e / (2 * (1 - nu * nu)))) ** (1 / 3)
    ell = kalker.hertz_ellipse(n, r, r, math.inf, e, nu)
    assert ell.a == pytest.approx(a, rel=1e-12) and ell.b == pytest.approx(a, rel=1e-12)


def test_narrowest_spin_coefficient_approaches_kalkers_asymptote():
    """Kalker (1967), g = a/b -> 0 at nu = 0: C23 = pi sqrt(g) / 3; the row g = 0.1 lies
    within 0.9 % of it (measured)."""
    assert kalker.KALKER_TABLE[0, 7] == pytest.approx(math.pi * math.sqrt(0.1) / 3, rel=0.045)


def test_complete_elliptic_integrals_by_the_arithmetic_geometric_mean():
    """K(m), E(m) against closed forms (m = 0: pi/2; m = 1/2: K = Gamma(1/4)^2 / (4 sqrt(pi)),
    Legendre's relation gives E) and against scipy.special (an independent implementation,
    Cephes) from m = 0 to 1 - 1e-14."""
    import math

    from rackdyn.rom.contact.kalker import complete_elliptic
    from scipy.special import ellipe, ellipk

    assert complete_elliptic(0.0) == (math.pi / 2, math.pi / 2)
    k_half = math.gamma(0.25) ** 2 / (4 * math.sqrt(math.pi))
    # Legendre's relation at m = 1/2: 2 E K - K^2 = pi / 2
    e_half = (math.pi / 2 + k_half**2) / (2 * k_half)
    k, e = complete_elliptic(0.5)
    assert k == pytest.approx(k_half, rel=1e-15) and e == pytest.approx(e_half, rel=1e-15)
    worst = 0.0
    for m in np.concatenate([np.linspace(0.0, 0.999, 400), 1 - np.logspace(-3, -14, 60)]):
        k, e = complete_elliptic(m)
        worst = max(worst, abs(k / ellipk(m) - 1), abs(e / ellipe(m) - 1))
    assert worst < 2.5e-14  # measured 5.3e-15 (E at m = 1 - 1.1e-14)
    with pytest.raises(ValueError, match="0 <= m < 1"):
        complete_elliptic(1.0)
