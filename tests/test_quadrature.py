"""fem.quadrature: the n-point Gauss-Legendre rule on [0, 1] is exact to degree 2n - 1."""

import numpy as np
import pytest
from rackdyn.fem.quadrature import gauss_unit


@pytest.mark.parametrize("n", [1, 3, 8, 24])
def test_exact_for_polynomials_up_to_degree_2n_minus_1(n):
    t, w = gauss_unit(n)
    assert np.all((t > 0) & (t < 1)) and w.sum() == pytest.approx(1.0, rel=1e-14)
    for k in range(2 * n):
        assert np.sum(w * t**k) == pytest.approx(1.0 / (k + 1), rel=1e-12)  # int_0^1 t^k dt
    if n <= 8:  # and no more (at n = 24 the degree-48 error is below 1e-12 already)
        assert np.sum(w * t ** (2 * n)) != pytest.approx(1.0 / (2 * n + 1), rel=1e-12)
