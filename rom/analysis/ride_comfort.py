"""Ride comfort: Sperling's ride index Wz (spectral and filter methods) of a car-body
acceleration record (docs/theory/indices.md).

Pure, vectorised functions on plain NumPy arrays in SI units: accelerations in m/s², the
time step ``dt`` in s, frequencies in Hz. Time is always the *last* axis; any leading axes
are treated as a batch (e.g. several wheels, runs or channels) and are kept in the result.
Bad input raises ``ValueError`` naming the argument, the value and what is allowed."""

from __future__ import annotations

import numpy as np
from rackdyn.rom.analysis.spectra import amplitude_spectrum
from rackdyn.rom.arrays import choice, finite_array, positive_scalar, time_series
from rackdyn.rom.constants import M_TO_CM

__all__ = [
    "SPERLING_BAND_HZ",
    "sperling_correction_factor",
    "sperling_index",
    "sperling_weighted_acceleration",
    "sperling_weighting_filter",
]


#: Default evaluation band of Sperling's index, Hz (lower and upper limit, both inclusive).
SPERLING_BAND_HZ: tuple[float, float] = (0.5, 30.0)


_DIRECTIONS = ("vertical", "lateral")


_METHODS = ("spectral", "filter")


def _band(band, name: str = "band") -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in band)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (f_low, f_high) in Hz, got {band!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"{name} must satisfy 0 <= f_low < f_high (finite), got {band!r}")
    return lo, hi


def sperling_correction_factor(freq, direction: str = "vertical") -> np.ndarray:
    """Sperling's frequency correction factor F(f) of the spectral method (docs/theory/indices.md).

    Vertical: ``F = 0.325 f²`` (0.5 <= f < 5.9 Hz), ``400 / f²`` (5.9 <= f < 20 Hz),
    ``1`` (f >= 20 Hz). Lateral: ``F = 0.8 f²`` (0.5 <= f < 5.4 Hz), ``650 / f²``
    (5.4 <= f < 26 Hz), ``1`` (f >= 26 Hz). The breakpoints are where the branches (nearly)
    meet, so the half-open choice at a breakpoint changes F by < 5 %. Sperling's correction is
    not defined below 0.5 Hz; there F = 0 is returned, so those lines (including drift and
    the constant gravity component) do not contribute. The upper end of the evaluation band
    is set in :func:`sperling_index`, not here.

    Parameters
    ----------
    freq : array_like
        Frequency, Hz (>= 0).
    direction : {"vertical", "lateral"}

    Returns
    -------
    numpy.ndarray
        F(f), dimensionless, same shape as ``freq``.
    """
    f = finite_array(freq, "freq")
    if np.any(f < 0):
        raise ValueError(f"freq must be >= 0 Hz, got minimum {f.min()}")
    choice(direction, "direction", _DIRECTIONS)
    c_low, f1, c_mid, f2 = (
        (0.325, 5.9, 400.0, 20.0) if direction == "vertical" else (0.8, 5.4, 650.0, 26.0)
    )
    mid = c_mid / np.where(f > 0, f, 1.0) ** 2
    return np.select([f < 0.5, f < f1, f < f2], [0.0, c_low * f * f, mid], default=1.0)


def sperling_weighting_filter(freq, direction: str = "vertical") -> np.ndarray:
    """Gain |B(f)| of Sperling's frequency-weighting filter (filter method of Wz).

    Vertical (the "DB" form)::

        B_v(f) = 0.588 * sqrt((1.911 f² + (0.25 f²)²)
                              / ((1 - 0.277 f²)² + (1.563 f - 0.0368 f³)²)),

    lateral ``B_h = 1.25 B_v``, f in Hz. It is the modulus of the rational transfer function
    ``H(p) = 0.588 (0.25 p² + 1.3824 p) / (0.0368 p³ + 0.277 p² + 1.563 p + 1)`` at
    ``p = j f`` (1.3824 = sqrt(1.911)).

    Source: constants as implemented in the open-source ``comfpy`` package
    (tobias-bettinger/comfpy, ``comfpy/filters.py``: ``Bz`` labelled "DB", ``By = 1.25 Bz``),
    which implements the Wz method of German railway practice; the primary DB/UIC document
    was not available to check. The normalisation was checked here against the spectral
    formula of docs/theory/indices.md: for a sinusoid ``(A B(f))**0.3`` (A in cm/s²) equals
    ``0.896 (A³ F(f) / f)**0.1`` to within 1 % over 1-5 Hz and 5.5 % over 0.5-20 Hz
    (vertical), 3.5 % over 1-20 Hz and 6 % at 0.5 Hz (lateral: the fixed factor 1.25 cannot
    follow both lateral branches of F). Above 20 Hz B falls as about 4/f while
    the spectral method keeps F = 1, so the two methods part there (-14 % at 30 Hz).

    Parameters
    ----------
    freq : array_like
        Frequency, Hz (>= 0).
    direction : {"vertical", "lateral"}

    Returns
    -------
    numpy.ndarray
        |B(f)|, dimensionless (applied to the acceleration in cm/s², see
        :func:`sperling_index`), same shape as ``freq``.
    """
    f = finite_array(freq, "freq")
    if np.any(f < 0):
        raise ValueError(f"freq must be >= 0 Hz, got minimum {f.min()}")
    choice(direction, "direction", _DIRECTIONS)
    f2 = f * f
    num = 1.911 * f2 + (0.25 * f2) ** 2
    den = (1.0 - 0.277 * f2) ** 2 + (1.563 * f - 0.0368 * f2 * f) ** 2
    gain = 0.588 * np.sqrt(num / den)
    return gain if direction == "vertical" else 1.25 * gain


def sperling_weighted_acceleration(
    acc, dt: float, direction: str = "vertical", band: tuple[float, float] = SPERLING_BAND_HZ
) -> np.ndarray:
    """Acceleration weighted by Sperling's filter B(f), in the frequency domain.

    ``a_w = IFFT(B(f) 1_band(f) FFT(a - mean(a)))``: the zero-phase, exact-gain equivalent of
    running ``a`` through the filter of :func:`sperling_weighting_filter` (no start-up
    transient, no bilinear-transform warping), band-limited to ``band``. The record is treated
    as periodic (as any FFT method); for a finite random record the leakage is small when the
    record is long against 1 / band[0].

    Parameters
    ----------
    acc : array_like, shape (..., n)
        Acceleration, m/s²; time along the last axis.
    dt : float
        Time step, s (> 0).
    direction : {"vertical", "lateral"}
    band : (float, float), default (0.5, 30.0)
        Frequencies outside [f_low, f_high] Hz are removed.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        Weighted acceleration, m/s² (times the dimensionless B).
    """
    a = time_series(acc, "acc")
    dt = positive_scalar(dt, "dt")
    choice(direction, "direction", _DIRECTIONS)
    lo, hi = _band(band)
    n = a.shape[-1]
    freq = np.fft.rfftfreq(n, d=dt)
    gain = sperling_weighting_filter(freq, direction) * ((freq >= lo) & (freq <= hi))
    spec = np.fft.rfft(a - a.mean(axis=-1, keepdims=True), axis=-1)
    return np.fft.irfft(spec * gain, n=n, axis=-1)


def _sperling_spectral(acc, dt, direction, band, window):
    lo, hi = band
    freq, amp = amplitude_spectrum(acc, dt, window=window, detrend="constant")
    amp_cm = M_TO_CM * amp
    in_band = (freq >= max(lo, 0.5)) & (freq <= hi)
    f = freq[in_band]
    if not np.any(in_band):
        raise ValueError(
            f"acc has no spectral line in the band {band} Hz (line spacing "
            f"{freq[1]:.3g} Hz, Nyquist {freq[-1]:.3g} Hz); use a longer or finer record"
        )
    terms = amp_cm[..., in_band] ** 3 * sperling_correction_factor(f, direction) / f
    # W = (sum W_i^10)^(1/10) with W_i = 0.896 (A_i^3 F_i / f_i)^(1/10)
    return 0.896 * np.sum(terms, axis=-1) ** 0.1


def _sperling_filter(acc, dt, direction, band):
    a_w = sperling_weighted_acceleration(acc, dt, direction, band)
    a_w_rms = np.sqrt(np.mean(a_w * a_w, axis=-1))
    # Wz = (2 (100 a_w,rms)^2)^0.15 = (100 sqrt(2))^0.3 a_w,rms^0.3 = 4.417 a_w,rms^0.3
    return (np.sqrt(2.0) * M_TO_CM * a_w_rms) ** 0.3


def sperling_index(
    acc,
    dt: float,
    direction: str = "vertical",
    method: str = "spectral",
    band: tuple[float, float] = SPERLING_BAND_HZ,
    window: str = "boxcar",
) -> np.ndarray:
    """Sperling's ride index Wz of a car-body acceleration record.

    ``method="spectral"`` (docs/theory/indices.md; after Sperling & Betzhold, Glasers Annalen 80,
    1956,
    as usually cited, e.g. Garg & Dukkipati, *Dynamics of Railway Vehicle Systems*, 1984): the
    mean-removed record is Fourier transformed (:func:`amplitude_spectrum`, one-sided peak
    amplitudes, window ``window``); for every line f_i in ``band``, with A_i its amplitude in cm/s²,
    ``W_i = 0.896 (A_i³ F(f_i) / f_i)**(1/10)`` and ``W = (sum_i W_i**10)**(1/10)``, F from
    :func:`sperling_correction_factor`. Exact for line spectra whose frequencies fall on FFT
    lines. For broadband (random) signals the sum of cubed line amplitudes depends on the
    frequency resolution (``A_i ~ sqrt(2 G df)`` over ``~1/df`` lines, so W falls as
    ``T**-0.05`` with the record length T); prefer the filter method there.

    ``method="filter"`` (Wz filter method): the acceleration is weighted with B(f)
    (:func:`sperling_weighted_acceleration`) and ``Wz = (2 * (100 a_w,rms)**2)**0.15
    = 4.42 a_w,rms**0.3`` with a_w,rms the RMS of the weighted acceleration in m/s². For a
    sinusoid of amplitude A (m/s²) this is ``(100 A B(f))**0.3``, which matches the spectral
    formula (see :func:`sperling_weighting_filter`). Form and constant as in the ``comfpy``
    package (``calculate_Wz``: ``(2 * integral(B² G_cm df))**0.15`` with G the one-sided PSD),
    the 2 turning the RMS into the peak amplitude Sperling's formula was made for.

    Evaluation band: 0.5-30 Hz by default (the range usually quoted for Sperling's index;
    GB 5599 is quoted with 0.5-40 Hz: pass ``band=(0.5, 40.0)``). Lines below 0.5 Hz never
    count (F undefined there).

    Parameters
    ----------
    acc : array_like, shape (..., n)
        Acceleration, m/s² (any constant part, e.g. gravity on a grade, is removed).
    dt : float
        Time step, s (> 0).
    direction : {"vertical", "lateral"}
    method : {"spectral", "filter"}
    band : (float, float), default (0.5, 30.0)
        Evaluation band, Hz.
    window : str, default "boxcar"
        FFT window of the spectral method (ignored by the filter method); see
        :func:`rackdyn.rom.analysis.spectra.amplitude_spectrum` for its effect on the line
        amplitudes.

    Returns
    -------
    numpy.ndarray or float
        Wz, dimensionless, shape ``acc.shape[:-1]``.
    """
    choice(direction, "direction", _DIRECTIONS)
    choice(method, "method", _METHODS)
    a = time_series(acc, "acc")
    dt = positive_scalar(dt, "dt")
    lo_hi = _band(band)
    if method == "spectral":
        return _sperling_spectral(a, dt, direction, lo_hi, window)
    return _sperling_filter(a, dt, direction, lo_hi)
