"""Fourier series of a mesh stiffness curve k(x) (docs/theory/dynamics.md, reduced-order model).

Model
-----
::

    k(x) = k_0 + sum_j A_j cos(2 pi nu_j x + phi_j),   nu_j = n_j / p + m_j / L  [1/m]

x is the rack position of the pinion [m], k [N/m], p the rack pitch [m] and L the rack support
spacing [m] (docs/theory/system.md, stiffness.md and dynamics.md: tooth engagement has period p,
rack support period L; their
interaction puts energy at the combinations n/p +- m/L). In time, at constant speed v [m/s],
f_j = v nu_j [Hz], so n/p -> n f_m and m/L -> m f_r with f_m = v/p and f_r = v/L.

Common period
-------------
Write L / p = a / b in lowest terms (a, b small integers); then P = a p = b L is the common
period and every n/p + m/L equals h / P with the integer h = n a + m b. With L = 6 p (the
default case) P = L and every combination is a harmonic of 1/L (n/p + m/L = (6 n + m)/L). A
candidate set of (n, m) pairs is therefore reduced, exactly in integers, to distinct harmonics
h of 1/P; each keeps the label with the smallest |m| (then the smallest n). Without supports
(``support_spacing=None``) P = p and only n/p is used.

Fit
---
Ordinary least squares (``numpy.linalg.lstsq``) on the design matrix
[1, cos(2 pi nu_j x), sin(2 pi nu_j x)]; a cos + b sin = A cos(. + phi) with A = hypot(a, b),
phi = atan2(-b, a). The samples must be uniform and cover a whole number of periods P
(x_i = x_0 + i dx, N dx = q P, the end point excluded; a curve that includes the end point
x_0 + q P has it dropped) and every fitted frequency must be below the Nyquist limit 1/(2 dx).
On such a grid the columns are discretely orthogonal, so the coefficients are the DFT
coefficients of the samples and do not change when terms are dropped.

Term selection: all candidates (``n_terms=None``, ``rms_target_percent=None``); the
``n_terms`` largest amplitudes; or the smallest largest-amplitude-first set whose actual RMS
residual sqrt(mean((k - series)^2)) is at most ``rms_target_percent`` of k_0.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas is imported where a table is made (0.3 s of a command's start)
    import pandas as pd

__all__ = ["FourierSeries", "common_period", "fit_fourier", "harmonic_candidates"]

_MAX_DENOMINATOR = 100
_REL_TOL = 1e-9


# ----------------------------------------------------------------------------- checks


def _positive_length(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}={value!r} is not allowed; allowed: a finite length > 0 m"
        ) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite length > 0 m")
    return v


def _non_negative_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: integers >= 0")
    return int(value)


def _check_curve(x, k) -> tuple[np.ndarray, np.ndarray, float]:
    xs = np.asarray(x, dtype=float)
    ks = np.asarray(k, dtype=float)
    if xs.ndim != 1 or ks.shape != xs.shape:
        raise ValueError(
            f"x has shape {xs.shape} and k has shape {ks.shape}; allowed: two 1-D arrays of "
            "equal length (x in m, k in N/m)"
        )
    if xs.size < 4:
        raise ValueError(f"x has {xs.size} samples; allowed: at least 4 uniform samples")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ks))):
        raise ValueError("x or k contains non-finite values (nan/inf); allowed: finite values")
    dx = (xs[-1] - xs[0]) / (xs.size - 1)
    steps = np.diff(xs)
    if dx <= 0.0 or np.max(np.abs(steps - dx)) > 1e-6 * dx:
        raise ValueError(
            f"x is not uniformly spaced (steps {steps.min():.6g} to {steps.max():.6g} m); "
            "allowed: equally spaced increasing positions"
        )
    return xs, ks, float(dx)


# ----------------------------------------------------------------------------- frequencies


def common_period(pitch: float, support_spacing: float | None = None) -> tuple[float, int, int]:
    """Common period of tooth engagement and rack support.

    Parameters
    ----------
    pitch : float
        Rack pitch p [m].
    support_spacing : float or None
        Rack support spacing L [m]; None for an engagement-only curve (period p).

    Returns
    -------
    (float, int, int)
        (P, a, b) with P = a p = b L [m], L / p = a / b in lowest terms (a = 1, b = 0 without
        supports).

    Raises
    ------
    ValueError
        If L / p is not a ratio of integers with a denominator <= 100 (no common period that
        a sampled curve could cover).
    """
    p = _positive_length("pitch", pitch)
    if support_spacing is None:
        return p, 1, 0
    span = _positive_length("support_spacing", support_spacing)
    ratio = Fraction(span / p).limit_denominator(_MAX_DENOMINATOR)
    a, b = ratio.numerator, ratio.denominator
    if a == 0 or abs(a * p - b * span) > 1e-9 * b * span:
        raise ValueError(
            f"support_spacing/pitch = {span / p!r} is not allowed; allowed: a ratio a/b of "
            f"integers with b <= {_MAX_DENOMINATOR}, so that a common period P = a p = b L exists"
        )
    return b * span, a, b


def _label(n: int, m: int) -> str:
    parts = []
    if n:
        parts.append(f"{n}/p")
    if m:
        sign = "-" if m < 0 else ("+" if parts else "")
        parts.append(f"{sign}{abs(m)}/L")
    return "".join(parts)


def harmonic_candidates(
    pitch: float,
    support_spacing: float | None = None,
    max_pitch_order: int = 5,
    max_support_order: int = 3,
) -> pd.DataFrame:
    """Distinct spatial frequencies n/p + m/L > 0 up to the given orders.

    Parameters
    ----------
    pitch : float
        Rack pitch p [m].
    support_spacing : float or None
        Rack support spacing L [m]; None: harmonics n/p only.
    max_pitch_order : int, default 5
        Largest n (0 <= n).
    max_support_order : int, default 3
        Largest |m| (ignored without supports). With L = 6 p, n <= 5 and |m| <= 3 give every
        harmonic h/L, h = 1..33.

    Returns
    -------
    pandas.DataFrame
        Columns "label", "pitch_order_n", "support_order_m", "harmonic_h" (of 1/P) and
        "frequency_1_per_m", sorted by frequency; attrs["period_m"] = P.
    """
    import pandas as pd

    cols, period = _candidates(pitch, support_spacing, max_pitch_order, max_support_order)
    table = pd.DataFrame(cols)
    table.attrs["period_m"] = period
    return table


def _candidates(pitch, support_spacing, max_pitch_order, max_support_order):
    """The columns of :func:`harmonic_candidates` as a dict of arrays (``label`` a list),
    and the common period P [m]; the fit takes these (no pandas)."""
    period, a, b = common_period(pitch, support_spacing)
    n_max = _non_negative_int("max_pitch_order", max_pitch_order)
    m_max = _non_negative_int("max_support_order", max_support_order) if b else 0
    n, m = np.meshgrid(np.arange(n_max + 1), np.arange(-m_max, m_max + 1), indexing="ij")
    n, m = n.ravel(), m.ravel()
    h = n * a + m * b
    keep = h > 0
    n, m, h = n[keep], m[keep], h[keep]
    # Deduplicate equal harmonics: smallest |m| first, then smallest n, then m > 0.
    order = np.lexsort((-m, n, np.abs(m), h))
    n, m, h = n[order], m[order], h[order]
    first = np.r_[True, h[1:] != h[:-1]]
    n, m, h = n[first], m[first], h[first]
    if h.size == 0:
        raise ValueError(
            f"max_pitch_order={max_pitch_order!r}, max_support_order={max_support_order!r} "
            "give no frequency > 0; allowed: at least one order >= 1"
        )
    cols = {
        "label": [_label(int(i), int(j)) for i, j in zip(n, m, strict=True)],
        "pitch_order_n": n.astype(int),
        "support_order_m": m.astype(int),
        "harmonic_h": h.astype(int),
        "frequency_1_per_m": h / period,
    }
    return cols, period


# ----------------------------------------------------------------------------- series


@dataclass(frozen=True, eq=False)
class FourierSeries:
    """k(x) = k_0 + sum_j A_j cos(2 pi nu_j x + phi_j) fitted to a stiffness curve.

    Attributes
    ----------
    k0 : float
        Mean stiffness k_0 [N/m].
    frequencies : numpy.ndarray
        Spatial frequencies nu_j [1/m], ascending.
    amplitudes : numpy.ndarray
        Amplitudes A_j >= 0 [N/m].
    phases : numpy.ndarray
        Phases phi_j [rad] in (-pi, pi].
    labels : tuple of str
        Term labels such as "1/p", "2/p", "1/L", "1/p+1/L", "1/p-2/L".
    pitch_orders, support_orders : numpy.ndarray
        Integers n_j, m_j with nu_j = n_j / p + m_j / L.
    rms_residual_percent : float
        sqrt(mean((k - series)^2)) / |k_0| * 100 over the fitted samples [%].
    max_residual_percent : float
        max |k - series| / |k_0| * 100 over the fitted samples [%].
    pitch : float
        p [m] used.
    support_spacing : float or None
        L [m] used (None: engagement only).
    period : float
        Common period P [m] the samples covered.
    n_samples : int
        Number of samples fitted.
    """

    k0: float
    frequencies: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    labels: tuple[str, ...]
    pitch_orders: np.ndarray
    support_orders: np.ndarray
    rms_residual_percent: float
    max_residual_percent: float
    pitch: float
    support_spacing: float | None
    period: float
    n_samples: int

    def evaluate_space(self, x) -> np.ndarray:
        """Stiffness k [N/m] at rack positions x [m] (any shape)."""
        xs = np.asarray(x, dtype=float)
        arg = 2.0 * np.pi * xs[..., None] * self.frequencies + self.phases
        return self.k0 + np.cos(arg) @ self.amplitudes

    def periodic_samples(self, n: int) -> np.ndarray:
        """Stiffness k [N/m] at x_i = i P / n, i = 0 .. n-1 (one common period P).

        The series' frequencies are harmonics h_j / P of the common period (integers h_j:
        :func:`harmonic_candidates`), so on this grid k_0 + sum_j A_j cos(2 pi h_j i / n +
        phi_j) is one inverse real FFT of the coefficients (n/2) A_j exp(i phi_j) at bins h_j:
        O(n log n) operations instead of the n x terms cosines of :meth:`evaluate_space`, the
        same values to round-off (the 2^17 points of the loop's table: 1 ms instead of
        0.07-0.13 s of a command's fixed cost, docs/performance.md). A series whose
        frequencies are not harmonics of ``period`` to 1e-9, or reach n/2, is summed by
        :meth:`evaluate_space`.
        """
        n = int(n)
        if n < 2:
            raise ValueError(f"n={n!r} is not allowed; allowed: at least 2 samples")
        h = np.asarray(self.frequencies, float) * self.period
        orders = np.rint(h).astype(np.int64)
        if (orders.size and (np.max(np.abs(h - orders)) > 1e-9 or orders.min() < 1
                             or orders.max() >= n // 2)):
            return self.evaluate_space(np.arange(n) * (self.period / n))
        spectrum = np.zeros(n // 2 + 1, complex)
        np.add.at(spectrum, orders, 0.5 * n * np.asarray(self.amplitudes, float)
                  * np.exp(1j * np.asarray(self.phases, float)))
        return self.k0 + np.fft.irfft(spectrum, n)

    def time_frequencies(self, speed: float) -> np.ndarray:
        """Temporal frequencies f_j = v nu_j [Hz] at speed v [m/s]."""
        return _finite("speed", speed) * self.frequencies

    def evaluate_time(self, t, speed: float, x0: float = 0.0) -> np.ndarray:
        """Stiffness k [N/m] at times t [s] for a pinion at x = x0 + v t.

        Parameters
        ----------
        t : array_like
            Time [s].
        speed : float
            Speed v along the rack [m/s].
        x0 : float, default 0.0
            Rack position at t = 0 [m].

        Returns
        -------
        numpy.ndarray
            k_0 + sum_j A_j cos(2 pi f_j t + 2 pi nu_j x0 + phi_j), f_j = v nu_j.
        """
        ts = np.asarray(t, dtype=float)
        f = self.time_frequencies(speed)
        arg = 2.0 * np.pi * (ts[..., None] * f + _finite("x0", x0) * self.frequencies)
        return self.k0 + np.cos(arg + self.phases) @ self.amplitudes

    def to_dataframe(self, include_mean: bool = True) -> pd.DataFrame:
        """Term table with units in the column names.

        Parameters
        ----------
        include_mean : bool, default True
            Put k_0 as a first row (label "k0", frequency 0, phase 0), so that
            k(x) = sum over rows of A cos(2 pi nu x + phi).

        Returns
        -------
        pandas.DataFrame
            Columns "label", "pitch_order_n", "support_order_m", "frequency_1_per_m",
            "amplitude_N_per_m", "phase_rad"; ``attrs`` carry k_0, the residuals, p, L, P and
            the number of samples (what the table was computed from).
        """
        import pandas as pd

        rows = {
            "label": list(self.labels),
            "pitch_order_n": self.pitch_orders.astype(int),
            "support_order_m": self.support_orders.astype(int),
            "frequency_1_per_m": self.frequencies,
            "amplitude_N_per_m": self.amplitudes,
            "phase_rad": self.phases,
        }
        table = pd.DataFrame(rows)
        if include_mean:
            mean = pd.DataFrame(
                {
                    "label": ["k0"],
                    "pitch_order_n": [0],
                    "support_order_m": [0],
                    "frequency_1_per_m": [0.0],
                    "amplitude_N_per_m": [self.k0],
                    "phase_rad": [0.0],
                }
            )
            table = pd.concat([mean, table], ignore_index=True)
        table.attrs.update(
            {
                "model": "k(x) = k0 + sum A cos(2 pi nu x + phi)",
                "k0_N_per_m": self.k0,
                "rms_residual_percent_of_k0": self.rms_residual_percent,
                "max_residual_percent_of_k0": self.max_residual_percent,
                "pitch_m": self.pitch,
                "support_spacing_m": self.support_spacing,
                "period_m": self.period,
                "n_samples": self.n_samples,
            }
        )
        return table


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number")
    return v


# ----------------------------------------------------------------------------- fitting


def _whole_periods(xs, ks, dx, period, allow_partial):
    """Trim to a whole number of periods; ValueError (or warning) otherwise."""
    for n_used in (xs.size, xs.size - 1):  # end point excluded, or included once
        q = n_used * dx / period
        if round(q) >= 1 and abs(q - round(q)) <= 1e-6 * max(q, 1.0):
            return xs[:n_used], ks[:n_used]
    message = (
        f"x covers {xs.size * dx:.9g} m ({xs.size} samples of dx = {dx:.6g} m), which is not a "
        f"whole number of the common period P = {period:.9g} m of the chosen frequencies; "
        "allowed: x_i = x_0 + i dx with N dx = q P (end point excluded) or N - 1 = q P / dx "
        "(end point included), q = 1, 2, ..."
    )
    if not allow_partial:
        raise ValueError(message)
    warnings.warn(message + " -- fitting anyway (terms are not orthogonal)", stacklevel=3)
    return xs, ks


def _design(x: np.ndarray, freq: np.ndarray) -> np.ndarray:
    arg = 2.0 * np.pi * np.outer(x, freq)
    return np.hstack([np.ones((x.size, 1)), np.cos(arg), np.sin(arg)])


def _lstsq(x, k, freq):
    """Return k_0, amplitudes, phases and the fitted values."""
    design = _design(x, freq)
    coef, *_ = np.linalg.lstsq(design, k, rcond=None)
    j = freq.size
    a, b = coef[1 : 1 + j], coef[1 + j :]
    return coef[0], np.hypot(a, b), np.arctan2(-b, a), design @ coef


def fit_fourier(
    x,
    k,
    pitch: float,
    support_spacing: float | None = None,
    *,
    max_pitch_order: int = 5,
    max_support_order: int = 3,
    n_terms: int | None = None,
    rms_target_percent: float | None = None,
    allow_partial_period: bool = False,
) -> FourierSeries:
    """Least-squares Fourier series of a stiffness curve k(x).

    Parameters
    ----------
    x : array_like
        Rack positions [m], uniform, covering a whole number of common periods P (see the
        module docstring).
    k : array_like
        Stiffness at x [N/m], finite.
    pitch : float
        Rack pitch p [m] (p = pi m_n; 0.1 m in the default case).
    support_spacing : float or None, default None
        Rack support spacing L [m] (0.6 m in the default case); None for an engagement-only
        curve (period p, frequencies n/p).
    max_pitch_order : int, default 5
        Candidate n <= max_pitch_order.
    max_support_order : int, default 3
        Candidate |m| <= max_support_order.
    n_terms : int or None
        Keep the n_terms largest-amplitude candidates (refitted). Exclusive with
        ``rms_target_percent``.
    rms_target_percent : float or None
        Keep the fewest largest-amplitude-first terms whose RMS residual is <= this value
        [% of k_0].
    allow_partial_period : bool, default False
        Warn instead of raising when x does not cover a whole number of periods.

    Returns
    -------
    FourierSeries
        Terms sorted by frequency, with the actual residual of the returned series.

    Raises
    ------
    ValueError
        Non-finite, non-uniform or too few samples; a candidate at or above the Nyquist limit
        1/(2 dx); samples not covering whole periods; bad n_terms / target; or a target the
        candidates cannot reach.
    """
    xs, ks, dx = _check_curve(x, k)
    cand, period = _candidates(pitch, support_spacing, max_pitch_order, max_support_order)
    xs, ks = _whole_periods(xs, ks, dx, period, allow_partial_period)
    freq_all = cand["frequency_1_per_m"]
    nyquist = 0.5 / dx
    if freq_all.max() >= nyquist * (1.0 - 1e-12):
        top = int(np.argmax(freq_all))
        raise ValueError(
            f"max_pitch_order={max_pitch_order}, max_support_order={max_support_order} ask "
            f"for {cand['label'][top]} = {freq_all[top]:.6g} 1/m, at or above the "
            f"Nyquist limit 1/(2 dx) = {nyquist:.6g} 1/m of dx = {dx:.6g} m; allowed: finer "
            "samples or lower orders"
        )
    if 1 + 2 * freq_all.size > xs.size:
        raise ValueError(
            f"{xs.size} samples cannot fit {freq_all.size} terms (needs >= {1 + 2 * freq_all.size})"
        )
    if n_terms is not None and rms_target_percent is not None:
        raise ValueError(
            f"n_terms={n_terms!r} and rms_target_percent={rms_target_percent!r} are both set; "
            "allowed: at most one of them"
        )

    k0, amp, _, fitted = _lstsq(xs, ks, freq_all)
    if k0 == 0.0:
        raise ValueError("k has mean 0 N/m; allowed: a curve with a non-zero mean stiffness")
    rank = np.argsort(-amp, kind="stable")

    if n_terms is not None:
        if isinstance(n_terms, bool) or not isinstance(n_terms, (int, np.integer)) or not (
            1 <= n_terms <= freq_all.size
        ):
            raise ValueError(
                f"n_terms={n_terms!r} is not allowed; allowed: integers 1 to {freq_all.size} "
                "(the number of candidate frequencies)"
            )
        chosen = rank[: int(n_terms)]
    elif rms_target_percent is not None:
        target = _finite("rms_target_percent", rms_target_percent)
        if target <= 0.0:
            raise ValueError(
                f"rms_target_percent={rms_target_percent!r} is not allowed; allowed: > 0 %"
            )
        chosen = None
        for count in range(0, freq_all.size + 1):
            sel = rank[:count]
            *_, fit_sel = _lstsq(xs, ks, freq_all[sel])
            if _rms_percent(ks - fit_sel, k0) <= target:
                chosen = sel
                break
        if chosen is None:
            best = _rms_percent(ks - fitted, k0)
            raise ValueError(
                f"rms_target_percent={target:g} is not reached: all {freq_all.size} candidates "
                f"leave {best:.4g} % of k_0; allowed: a target >= {best:.4g} % or higher orders"
            )
    else:
        chosen = rank
    chosen = np.sort(chosen)  # frequency order

    k0, amp, phase, fitted = _lstsq(xs, ks, freq_all[chosen])
    resid = ks - fitted
    return FourierSeries(
        k0=float(k0),
        frequencies=_frozen(freq_all[chosen]),
        amplitudes=_frozen(amp),
        phases=_frozen(_wrap(phase)),
        labels=tuple(cand["label"][i] for i in chosen),
        pitch_orders=_frozen(cand["pitch_order_n"][chosen]),
        support_orders=_frozen(cand["support_order_m"][chosen]),
        rms_residual_percent=_rms_percent(resid, k0),
        max_residual_percent=float(np.max(np.abs(resid)) / abs(k0) * 100.0),
        pitch=float(pitch),
        support_spacing=None if support_spacing is None else float(support_spacing),
        period=float(period),
        n_samples=int(xs.size),
    )


def _rms_percent(resid: np.ndarray, k0: float) -> float:
    return float(np.sqrt(np.mean(resid**2)) / abs(k0) * 100.0)


def _wrap(phase: np.ndarray) -> np.ndarray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - phase, 2.0 * np.pi)


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, copy=True)
    out.setflags(write=False)
    return out
