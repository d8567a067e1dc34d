"""rom.arrays.finite_array: one message for every kernel's NaN, inf, shape and type errors."""

import numpy as np
import pytest
from rackdyn.rom.arrays import finite_array


def test_returns_a_float_array():
    out = finite_array([1, 2, 3], "x")
    assert out.dtype == float and out.tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("value, kwargs, needle", [
    ([1.0, np.nan], {}, r"x contains NaN or inf \(first at index \(1,\): nan\)"),
    ([np.inf], {}, "only finite values are allowed"),
    ([], {}, "x has 0 value"),
    ([1.0], dict(min_size=2), r"x has 1 value\(s\) \(shape \(1,\)\); allowed: at least 2"),
    (3.0, dict(min_ndim=1), "at least 1 dimension"),
    (["a"], {}, "x must be an array of real numbers"),
])
def test_bad_input_names_the_argument(value, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        finite_array(value, "x", **kwargs)
