"""Statistics of a record: the mean and the RMS about the mean, the sliding mean, and the
number of samples the vehicle takes to run a distance.

Pure, vectorised functions on plain NumPy arrays in SI units: any unit for the signal, the
time step ``dt`` in s, distances in m and speeds in m/s. Time is always the *last* axis; any
leading axes are treated as a batch (e.g. several wheels, runs or channels) and are kept in
the result. Bad input raises ``ValueError`` naming the argument, the value and what is
allowed."""

from __future__ import annotations

import numpy as np
from rackdyn.rom.arrays import finite_array, positive_scalar, window_length

__all__ = [
    "combine_mean_and_rms",
    "mean_and_rms_about_mean",
    "rms_about_mean",
    "running_mean",
    "samples_for_distance",
]


def rms_about_mean(x, axis: int = -1) -> np.ndarray:
    """Root mean square of the fluctuation about the mean.

    ``RMS = sqrt(mean((x - mean(x))**2))`` along ``axis`` (docs/theory/indices.md: the study reports
    the RMS of the mesh force as its fluctuation about the mean). This equals the population
    standard deviation (``ddof = 0``).

    Parameters
    ----------
    x : array_like
        Signal, any unit; finite values.
    axis : int, default -1
        Axis along which the mean is taken (time).

    Returns
    -------
    numpy.ndarray or float
        RMS about the mean, in the unit of ``x``; ``axis`` removed.
    """
    return mean_and_rms_about_mean(x, axis)[1]


def mean_and_rms_about_mean(x, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Mean and RMS about the mean (:func:`rms_about_mean`) from one computation of the mean.

    ``mean = mean(x)``, ``RMS = sqrt(mean((x - mean)**2))`` along ``axis`` (docs/theory/indices.md).
    The one place of the formula: :func:`rms_about_mean` returns the second value, and the
    summary of a simulation (rackdyn.rom.dynamics.simulate.summarise) takes both from here
    without a second pass for the mean. Arguments as :func:`rms_about_mean`
    (x finite, any unit; ``axis`` the time axis).

    Returns
    -------
    (numpy.ndarray or float, numpy.ndarray or float)
        Mean and RMS about the mean, in the unit of ``x``; ``axis`` removed.
    """
    arr = finite_array(x, "x", min_ndim=1)
    mean = arr.mean(axis=axis, keepdims=True)
    dev = arr - mean
    dev *= dev  # in place: one temporary of the signal's size, not two (the same values)
    return np.squeeze(mean, axis=axis)[()], np.sqrt(np.mean(dev, axis=axis))


def combine_mean_and_rms(count_a, mean_a, rms_a, count_b, mean_b, rms_b):
    """Mean and RMS about the mean of two parts of a record joined, from each part's count,
    mean and RMS about the mean (:func:`mean_and_rms_about_mean`).

    With n = n_a + n_b and delta = mean_b - mean_a, the pairwise update of the sums of
    squares S = n RMS^2, S = S_a + S_b + delta^2 n_a n_b / n (Chan, Golub & LeVeque 1983,
    "Algorithms for computing the sample variance: analysis and recommendations", The
    American Statistician 37(3), 242-247), divided by n::

        mean = mean_a + delta n_b / n
        RMS^2 = (n_a RMS_a^2 + n_b RMS_b^2) / n + delta^2 (n_a / n) (n_b / n)

    Parts taken in time order give the whole record's values to a few rounding errors per
    part (no cancellation: every term is positive), without the record in one piece: a run
    recorded in single precision takes its statistics from the float64 outputs chunk by
    chunk (rackdyn.rom.dynamics.simulate). Arguments broadcast (e.g. one value per channel);
    counts >= 0 with n > 0, in samples; means and RMS in the signal's unit.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        n, mean and RMS about the mean of the joined record.
    """
    n_a, n_b = np.asarray(count_a, float), np.asarray(count_b, float)
    if np.any(n_a < 0) or np.any(n_b < 0) or np.any(n_a + n_b <= 0):
        raise ValueError(f"count_a={count_a!r}, count_b={count_b!r} are not allowed; "
                         "allowed: counts >= 0 with a positive sum")
    n = n_a + n_b
    fa, fb = n_a / n, n_b / n
    delta = np.asarray(mean_b, float) - np.asarray(mean_a, float)
    mean = mean_a + delta * fb
    var = fa * np.square(rms_a) + fb * np.square(rms_b) + delta * delta * fa * fb
    return n, mean, np.sqrt(var)


def running_mean(x, n_window: int, axis: int = -1) -> np.ndarray:
    """Sliding (boxcar) mean over ``n_window`` consecutive samples, "valid" part only.

    ``y_j = mean(x_j .. x_{j + n_window - 1})``; the output is ``n_window - 1`` samples
    shorter along ``axis``. NaN inside a window makes that window's mean NaN. Used for the
    2 m sliding means of EN 14363 (convert 2 m to samples with :func:`samples_for_distance`).

    Parameters
    ----------
    x : array_like
        Signal, any unit (NaN allowed, e.g. Q/P of unloaded wheels).
    n_window : int
        Window length, samples (1 <= n_window <= length of ``axis``).
    axis : int, default -1
        Time axis.

    Returns
    -------
    numpy.ndarray
        Running mean, unit of ``x``.
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.size == 0:
        raise ValueError(f"x must be a non-empty array with a time axis, got shape {arr.shape}")
    n = window_length(n_window)
    length = arr.shape[axis]
    if n > length:
        raise ValueError(f"n_window must be <= the signal length {length}, got {n}")
    arr = np.moveaxis(arr, axis, -1)
    pad = np.zeros(arr.shape[:-1] + (1,))
    nan = np.isnan(arr)
    csum = np.cumsum(np.concatenate([pad, np.where(nan, 0.0, arr)], axis=-1), axis=-1)
    nan_count = np.cumsum(np.concatenate([pad, nan], axis=-1), axis=-1)
    has_nan = (nan_count[..., n:] - nan_count[..., :-n]) > 0
    out = np.where(has_nan, np.nan, (csum[..., n:] - csum[..., :-n]) / n)
    return np.moveaxis(out, -1, axis)


def samples_for_distance(distance: float, speed: float, dt: float) -> int:
    """Number of samples the vehicle needs to run ``distance`` at ``speed``.

    ``n = max(1, round(distance / (speed * dt)))``: e.g. the 2 m window of EN 14363 at
    30 km/h and dt = 1e-4 s is 2400 samples.

    Parameters
    ----------
    distance : float
        Distance, m (> 0).
    speed : float
        Running speed, m/s (> 0).
    dt : float
        Time step, s (> 0).

    Returns
    -------
    int
        Window length, samples.
    """
    distance = positive_scalar(distance, "distance")
    speed = positive_scalar(speed, "speed")
    dt = positive_scalar(dt, "dt")
    return max(1, int(round(distance / (speed * dt))))
