"""rackdyn.rom.analysis.compiled_statistics: the chunks' mean and RMS about the mean, against
closed forms and against the plain formula (rackdyn.rom.analysis.statistics)."""

import numpy as np
import pytest
from rackdyn.rom.analysis.compiled_statistics import _rows_in_place, block_mean_and_rms
from rackdyn.rom.analysis.statistics import mean_and_rms_about_mean


def test_an_arithmetic_row_has_the_closed_form_mean_and_rms():
    """x_i = a + i h, i = 0..k-1: mean a + (k-1) h / 2, RMS about it h sqrt((k^2 - 1)/12)
    (the discrete uniform distribution's standard deviation). Measured exact on k = 2,001
    (a grid of quarters); the tolerance is one rounding error."""
    k, a, h = 2001, -3.5, 0.25
    block = (a + h * np.arange(k))[None, None, :] * np.ones((2, 3, 1))
    mean, rms = block_mean_and_rms(block)
    assert mean.shape == rms.shape == (2, 3)
    np.testing.assert_allclose(mean, a + (k - 1) * h / 2, rtol=1e-15)
    np.testing.assert_allclose(rms, h * np.sqrt((k * k - 1) / 12), rtol=1e-15)


def test_a_constant_row_has_no_fluctuation():
    mean, rms = block_mean_and_rms(np.full((1, 2, 7), 4.25))
    np.testing.assert_array_equal(mean, 4.25)
    np.testing.assert_array_equal(rms, 0.0)


def test_the_first_records_of_a_buffer_give_the_plain_formulas_values():
    """A chunk as the time loop hands it over (buf[:, :, :k] of a (batch, channels, k + 1)
    buffer), rows of offset 1 +- 3 noise: within a few rounding errors of
    mean_and_rms_about_mean (reassociated sums; measured 6.7e-16 absolute on the mean,
    2.2e-16 relative on the RMS)."""
    rng = np.random.default_rng(1)
    buf = rng.normal(size=(2, 96, 2001)) * 3.0 + 1.0
    block = buf[:, :, :2000]
    assert not block.flags.c_contiguous
    mean, rms = block_mean_and_rms(block)
    ref_mean, ref_rms = mean_and_rms_about_mean(block, axis=-1)
    assert np.max(np.abs(mean - ref_mean)) <= 3e-15
    assert np.max(np.abs(rms / ref_rms - 1.0)) <= 1.1e-15


def test_a_chunk_is_read_in_place_and_another_view_is_copied():
    """The first records of a C-contiguous buffer are read from the buffer (no copy: the
    kernel's loop vectorises on C-contiguous rows only); a view with strided channels is
    copied, and gives the values of its copy."""
    buf = np.arange(2 * 4 * 10, dtype=float).reshape(2, 4, 10)
    rows, count = _rows_in_place(buf[:, :, :6])
    assert rows.flags.c_contiguous and np.shares_memory(rows, buf) and count == 6
    np.testing.assert_array_equal(rows, buf)
    other = buf[:, ::2, 1:5]
    rows, count = _rows_in_place(other)
    assert not np.shares_memory(rows, buf) and rows.flags.c_contiguous and count == 4
    got = block_mean_and_rms(other)
    want = block_mean_and_rms(np.ascontiguousarray(other))
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_value_that_is_not_finite_is_named_by_its_row(bad):
    block = np.zeros((2, 3, 5))
    block[1, 2, 3] = bad
    with pytest.raises(ValueError, match=r"block\[1, 2\] has a value that is not finite"):
        block_mean_and_rms(block)


@pytest.mark.parametrize("block", [np.zeros((3, 4)), np.zeros((1, 2, 0)),
                                   np.zeros((1, 2, 3), np.float32)])
def test_a_block_that_is_not_records_is_refused(block):
    with pytest.raises(ValueError, match="allowed: \\(batch, channels, k\\) float64"):
        block_mean_and_rms(block)
