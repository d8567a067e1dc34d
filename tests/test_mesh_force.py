"""Tests of rom.contact.mesh_force (fast tabulation, mesh damping and force) and of the
periodic lookup table rom.stiffness.lookup_table.StiffnessTable."""

import math

import numpy as np
import pytest
from rackdyn.rom.contact import mesh_force as mf
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

P, L = 0.1, 0.6


def series():
    x = np.arange(0.0, L, L / 600)
    k = 1e9 * (1 + 0.15 * np.cos(2 * np.pi * x / P)) * (1 + 0.05 * np.cos(2 * np.pi * x / L))
    return fit_fourier(x, k, P, L)


def test_table_interpolates_linearly_and_wraps():
    t = StiffnessTable([0.0, 0.25, 0.5], [1.0, 3.0, 2.0], period=1.0)
    np.testing.assert_allclose(t.evaluate_space([0.125, 0.75, 1.125, -0.25]),
                               [2.0, 1.5, 2.0, 1.5])
    assert t.k0 == pytest.approx((0.25 * 2 + 0.25 * 2.5 + 0.5 * 1.5) / 1.0)
    assert StiffnessTable.constant(7.0).evaluate_space(np.ones((2, 3))).shape == (2, 3)


@pytest.mark.parametrize(
    "args, word",
    [(([0.0, 0.5], [1.0, 2.0], 0.4), "period"),
     (([0.0, 0.5], [1.0, -2.0], 1.0), "k has minimum"),
     (([0.5, 0.0], [1.0, 2.0], 1.0), "increasing"),
     (([0.0, 0.5], [1.0], 1.0), "shape")],
)
def test_bad_tables_are_refused(args, word):
    with pytest.raises(ValueError, match=word):
        StiffnessTable(*args)


def test_tabulated_series_matches_evaluate_space():
    s = series()
    fast = mf.tabulate_stiffness(s)
    x = np.random.default_rng(0).uniform(-5.0, 30.0, (3, 7))
    np.testing.assert_allclose(fast(x), s.evaluate_space(x), rtol=3.4e-8)  # 6.9e-9
    assert fast.max_error < 3.3e-8 * s.k0  # measured 6.6e-9


def test_object_without_period_is_called_directly():
    class Custom:
        def evaluate_space(self, x):
            return np.full(np.shape(x), 5e8)

    obj = Custom()
    assert mf.tabulate_stiffness(obj) == obj.evaluate_space
    assert mf.mean_stiffness(obj) == pytest.approx(5e8)
    with pytest.raises(ValueError, match="evaluate_space"):
        mf.tabulate_stiffness(object())


def test_stiffness_range_of_the_series():
    lo, hi = mf.stiffness_range(series())
    x = np.linspace(0.0, L, 600001)
    k = 1e9 * (1 + 0.15 * np.cos(2 * np.pi * x / P)) * (1 + 0.05 * np.cos(2 * np.pi * x / L))
    assert lo == pytest.approx(k.min(), rel=1.7e-7)  # measured 3.4e-8
    assert hi == pytest.approx(k.max(), rel=1e-6)


def test_mesh_damping_formula():
    c = mf.mesh_damping(0.05, 1e9, 439.0, 0.35 * math.cos(math.radians(14)), 2543.0)
    m_red = 1 / ((0.35 * math.cos(math.radians(14))) ** 2 / 439.0 + 1 / 2543.0)
    assert c == pytest.approx(2 * 0.05 * math.sqrt(1e9 * m_red))


def test_mesh_force_loses_contact_and_never_pulls():
    """Kelvin-Voigt in contact, F = k delta + c delta' (k = 1e9 N/m, c = 1e4 N s/m), by hand:
    20 um at rest 20 kN; 10 um closing at 10 mm/s 10 kN + 100 N; out of contact (delta < 0,
    even 0.5 um while closing fast) 0; never a pull (a fast opening at 1 um)."""
    delta = [2e-5, 1e-5, -1e-6, -5e-7, 1e-6, 1e-6]
    rate = [0.0, 1e-2, 0.1, 1.0, -1.0, 0.0]
    f = [mf.mesh_force(d, r, 1e9, 1e4) for d, r in zip(delta, rate, strict=True)]
    np.testing.assert_allclose(f, [2e4, 1.01e4, 0.0, 0.0, 0.0, 1e3], rtol=1e-12)
