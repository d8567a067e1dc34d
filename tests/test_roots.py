"""The package's one scalar root find (rackdyn.meshes.roots.bisect) against known roots."""

import math

import pytest
from rackdyn.meshes.roots import bisect


def test_bisection_finds_known_roots_either_way_round():
    assert bisect(math.cos, 1.0, 2.0) == pytest.approx(math.pi / 2, abs=2e-15)
    assert bisect(lambda x: -math.cos(x), 1.0, 2.0) == pytest.approx(math.pi / 2, abs=2e-15)
    # x^3 = 2: the cube root of two, with a looser tolerance honoured
    root = bisect(lambda x: x**3 - 2.0, 0.0, 2.0, xtol=1e-9, rtol=0.0)
    assert abs(root - 2.0 ** (1 / 3)) <= 1e-9
    assert bisect(lambda x: x - 1.0, 1.0, 3.0) == 1.0  # a root at an end


def test_no_sign_change_is_refused_by_name():
    with pytest.raises(ValueError, match="no root of the gap in .* the same sign"):
        bisect(lambda x: x * x + 1.0, -1.0, 1.0, what="the gap")
