"""Random track irregularity after the American (FRA) six-class spectra.

Spectra
-------
One-sided power spectral densities of the spatial angular frequency Omega [rad/m], in the
units of the published table, cm^2/(rad/m) (docs/theory/dynamics.md; Zhai, *Vehicle-Track Coupled
Dynamics: Theory and Applications*, Springer 2020, section 3.3 "American track spectrum";
the spectra go back to Hamid, Rasmussen, Baluja & Yang, *Analytical descriptions of track
geometry variations*, DOT/FRA/ORD-83/03.1, 1983)::

    vertical profile   S_v = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))
    alignment          S_a = k A_a Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))
    cross level        S_c = 4 k A_v Omega_c^2 / ((Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))
    gauge              S_g = 4 k A_v Omega_c^2 / ((Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))

with k = 0.25, Omega_c = 0.8245 rad/m and A_v, A_a [cm^2 rad/m], Omega_s [rad/m] from the class
table ``FRA_CLASSES``. Classes 4, 5 and 6 are the study's values (docs/theory/dynamics.md);
classes 1, 2 and 3 are those
of the same table as reprinted by Zhai (2020) and the many papers that use it. The gauge
spectrum is the cross-level form with the vertical roughness A_v, as Zhai reprints the table
and open implementations use it (docs/theory/dynamics.md, corrected). With A_a instead,
class 6 came out rougher in gauge than class 5 (band RMS 2.75 against 2.66 mm); with A_v
all four kinds fall monotonically from class 1 to class 6.
The cross-level and gauge spectra describe the *difference* between the two rails [cm], not
an angle.

Variance convention (one-sided): sigma^2 = integral of S(Omega) dOmega over Omega > 0. The
same variance in cycles per metre (f = Omega / (2 pi)) needs S_f(f) = 2 pi S_Omega(2 pi f)
[m^2/(cycle/m)], which is what ``scipy.signal.welch(..., fs=1/dx)`` estimates.

Left and right rails
--------------------
The four kinds are the mean and the difference of the two rails (Zhai 2020, section 3.1;
EN 13848-1 defines cross level as the height difference of the two rails)::

    z_v = (z_left + z_right) / 2        c = z_left - z_right
    y_a = (y_left + y_right) / 2        g = y_left - y_right

so z_left = z_v + c/2, z_right = z_v - c/2, y_left = y_a + g/2, y_right = y_a - g/2, with z
positive upwards and y positive towards the left rail (so g > 0 widens the gauge). Zhai's
vertical axis points downwards; for a zero-mean stationary Gaussian profile the sign flip
changes nothing statistically, but an integrator that uses z downwards should negate z_v and
c consistently. The equivalent roll angle of the track is c / b_c, b_c being the lateral
distance between the two wheel-rail contact points [m] (small-angle approximation).

Sampling
--------
A stationary Gaussian profile as a trigonometric series with random phases (Shinozuka &
Jan 1972; Zhai 2020, section 3.4)::

    z(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k),  phi_k ~ U[0, 2 pi)

over the wavelength band (default 1.5-300 m). ``method="series"`` uses n_components
equally spaced mid-band frequencies (evaluable at any positions; the profile repeats every
2 pi / dOmega metres), ``method="fft"`` uses the frequency grid of an inverse FFT on a
uniform grid (fast for long tracks; frequencies k 2 pi / (M dx)). All lengths are metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rackdyn.rom.constants import CM2_TO_M2

__all__ = [
    "FRA_K",
    "FRA_OMEGA_C",
    "FRA_CLASSES",
    "KINDS",
    "FRAClassParameters",
    "TrackIrregularity",
    "band_rms",
    "fra_class_parameters",
    "fra_psd",
    "fra_psd_si",
    "omega_band",
    "psd_cm2_to_m2",
    "psd_omega_to_cycles",
    "sample_irregularity",
]

FRA_K = 0.25
"""Dimensionless safety factor k of the FRA spectra (docs/theory/dynamics.md)."""

FRA_OMEGA_C = 0.8245
"""Cut-off spatial frequency Omega_c [rad/m] of the FRA spectra (docs/theory/dynamics.md)."""

KINDS = ("vertical", "alignment", "cross_level", "gauge")
"""Irregularity kinds; their index fixes the random stream of each kind."""

METHODS = ("series", "fft")

DEFAULT_BAND = (1.5, 300.0)
"""Default wavelength band [m] (docs/theory/dynamics.md: wavelengths about 1.5-300 m)."""


@dataclass(frozen=True)
class FRAClassParameters:
    """Roughness parameters of one FRA track class.

    Attributes
    ----------
    track_class : int
        FRA class, 1 (worst) to 6 (best).
    a_v : float
        Vertical roughness coefficient A_v [cm^2 rad/m].
    a_a : float
        Alignment roughness coefficient A_a [cm^2 rad/m].
    omega_s : float
        Cross-level / gauge break frequency Omega_s [rad/m].
    omega_c : float
        Cut-off frequency Omega_c [rad/m].
    """

    track_class: int
    a_v: float
    a_a: float
    omega_s: float
    omega_c: float = FRA_OMEGA_C


FRA_CLASSES: dict[int, FRAClassParameters] = {
    # Classes 1-3: Zhai (2020) table of the American spectrum; classes 4-6: docs/theory/dynamics.md.
    1: FRAClassParameters(1, a_v=1.2107, a_a=3.3634, omega_s=0.6046),
    2: FRAClassParameters(2, a_v=1.0181, a_a=1.2107, omega_s=0.9308),
    3: FRAClassParameters(3, a_v=0.6816, a_a=0.4128, omega_s=0.8520),
    4: FRAClassParameters(4, a_v=0.5376, a_a=0.3027, omega_s=1.1312),
    5: FRAClassParameters(5, a_v=0.2095, a_a=0.0762, omega_s=0.8209),
    6: FRAClassParameters(6, a_v=0.0339, a_a=0.0339, omega_s=0.4380),
}
"""FRA class table: A_v, A_a [cm^2 rad/m], Omega_s [rad/m]; Omega_c = 0.8245 rad/m."""


# ----------------------------------------------------------------------------- validation


def _check_kind(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"kind={kind!r} is not allowed; allowed: {', '.join(KINDS)}")
    return kind


def fra_class_parameters(track_class: int) -> FRAClassParameters:
    """Return the FRA table entry of a track class.

    Parameters
    ----------
    track_class : int
        FRA class 1 to 6 (6 is the smoothest track).

    Returns
    -------
    FRAClassParameters
        A_v, A_a [cm^2 rad/m], Omega_s, Omega_c [rad/m].
    """
    if isinstance(track_class, bool) or not isinstance(track_class, (int, np.integer)):
        raise ValueError(
            f"track_class={track_class!r} is not allowed; allowed: integers 1 to 6"
        )
    if int(track_class) not in FRA_CLASSES:
        raise ValueError(f"track_class={track_class!r} is not allowed; allowed: 1 to 6")
    return FRA_CLASSES[int(track_class)]


def _check_omega(omega) -> np.ndarray:
    arr = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        bad = arr[~(np.isfinite(arr) & (arr > 0.0))].ravel()[:3]
        raise ValueError(
            f"omega contains {bad.tolist()}; allowed: finite spatial frequencies > 0 rad/m"
        )
    return arr


def omega_band(wavelength_band=DEFAULT_BAND) -> tuple[float, float]:
    """Convert a wavelength band to a spatial angular frequency band.

    Parameters
    ----------
    wavelength_band : (float, float)
        Shortest and longest wavelength (lambda_min, lambda_max) [m], 0 < lambda_min <
        lambda_max.

    Returns
    -------
    (float, float)
        (Omega_min, Omega_max) = (2 pi / lambda_max, 2 pi / lambda_min) [rad/m].
    """
    try:
        lam_min, lam_max = (float(v) for v in wavelength_band)
    except (TypeError, ValueError):
        raise ValueError(
            f"wavelength_band={wavelength_band!r} is not allowed; allowed: two finite "
            "wavelengths (lambda_min, lambda_max) in m with 0 < lambda_min < lambda_max"
        ) from None
    if not (np.isfinite(lam_min) and np.isfinite(lam_max) and 0.0 < lam_min < lam_max):
        raise ValueError(
            f"wavelength_band={wavelength_band!r} is not allowed; allowed: finite "
            "wavelengths (lambda_min, lambda_max) in m with 0 < lambda_min < lambda_max"
        )
    return 2.0 * np.pi / lam_max, 2.0 * np.pi / lam_min


# ----------------------------------------------------------------------------- spectra


def fra_psd(kind: str, omega, track_class: int = 5) -> np.ndarray:
    """FRA one-sided PSD in the table's units, cm^2/(rad/m).

    Parameters
    ----------
    kind : {"vertical", "alignment", "cross_level", "gauge"}
        Irregularity kind (see the module docstring for the four formulas).
    omega : float or array_like
        Spatial angular frequency Omega [rad/m], > 0.
    track_class : int, default 5
        FRA class 1 to 6.

    Returns
    -------
    numpy.ndarray
        S(Omega) [cm^2/(rad/m)], same shape as ``omega``.

    Notes
    -----
    docs/theory/dynamics.md; Zhai (2020), section 3.3. Gauge uses the cross-level form with A_v.
    """
    _check_kind(kind)
    par = fra_class_parameters(track_class)
    w2 = _check_omega(omega) ** 2
    wc2 = par.omega_c**2
    if kind == "vertical":
        return FRA_K * par.a_v * wc2 / (w2 * (w2 + wc2))
    if kind == "alignment":
        return FRA_K * par.a_a * wc2 / (w2 * (w2 + wc2))
    # cross level and gauge: the same form with A_v (module docstring)
    return 4.0 * FRA_K * par.a_v * wc2 / ((w2 + wc2) * (w2 + par.omega_s**2))


def psd_cm2_to_m2(psd_cm2) -> np.ndarray:
    """Convert a PSD from cm^2/(rad/m) to m^2/(rad/m) (factor 1e-4)."""
    return np.asarray(psd_cm2, dtype=float) * CM2_TO_M2


def fra_psd_si(kind: str, omega, track_class: int = 5) -> np.ndarray:
    """FRA one-sided PSD in SI units, m^2/(rad/m).

    Parameters
    ----------
    kind : {"vertical", "alignment", "cross_level", "gauge"}
        Irregularity kind.
    omega : float or array_like
        Spatial angular frequency Omega [rad/m], > 0.
    track_class : int, default 5
        FRA class 1 to 6.

    Returns
    -------
    numpy.ndarray
        S(Omega) [m^2/(rad/m)] = 1e-4 * ``fra_psd`` (docs/theory/dynamics.md).
    """
    return psd_cm2_to_m2(fra_psd(kind, omega, track_class))


def psd_omega_to_cycles(psd_omega) -> np.ndarray:
    """Convert a one-sided PSD per rad/m to per cycle/m: S_f = 2 pi S_Omega.

    Parameters
    ----------
    psd_omega : float or array_like
        S_Omega(Omega) [X^2/(rad/m)].

    Returns
    -------
    numpy.ndarray
        S_f(f) at f = Omega / (2 pi) [X^2/(cycle/m)], so that both integrate to the same
        variance.
    """
    return 2.0 * np.pi * np.asarray(psd_omega, dtype=float)


def band_rms(kind: str, track_class: int = 5, wavelength_band=DEFAULT_BAND) -> float:
    """RMS [m] of the FRA irregularity over a wavelength band.

    Parameters
    ----------
    kind : {"vertical", "alignment", "cross_level", "gauge"}
        Irregularity kind.
    track_class : int, default 5
        FRA class 1 to 6.
    wavelength_band : (float, float), default (1.5, 300.0)
        (lambda_min, lambda_max) [m].

    Returns
    -------
    float
        sqrt(integral of S_SI(Omega) dOmega over the band) [m] (one-sided convention).
    """
    w_lo, w_hi = omega_band(wavelength_band)
    _check_kind(kind)
    fra_class_parameters(track_class)
    from scipy import integrate  # imports scipy.optimize (0.2-0.6 s): only when asked for

    # Integrate over log(Omega): the integrand Omega S(Omega) is smooth over the decades.
    var, _ = integrate.quad(
        lambda u: np.exp(u) * float(fra_psd_si(kind, np.exp(u), track_class)),
        np.log(w_lo),
        np.log(w_hi),
        epsabs=0.0,
        epsrel=1e-10,
        limit=200,
    )
    return float(np.sqrt(var))


# ----------------------------------------------------------------------------- sampling


def _rng(seed: int, kind: str) -> np.random.Generator:
    """Independent, reproducible stream per (seed, kind)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed; allowed: integers >= 0")
    return np.random.default_rng(np.random.SeedSequence([int(seed), KINDS.index(kind)]))


def _check_positions(x) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(
            f"x has shape {arr.shape}; allowed: a non-empty 1-D array of positions in m"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("x contains non-finite values; allowed: finite positions in m")
    return arr


def _uniform_spacing(x: np.ndarray) -> float:
    """Spacing dx [m] of a uniform, increasing grid; ValueError otherwise."""
    if x.size < 2:
        raise ValueError(f"x has {x.size} point(s); the fft method needs a uniform grid of >= 2")
    dx = np.diff(x)
    step = (x[-1] - x[0]) / (x.size - 1)
    if step <= 0.0 or np.max(np.abs(dx - step)) > 1e-9 * max(step, abs(x[-1]), abs(x[0])):
        raise ValueError(
            "x is not a uniform increasing grid; allowed for method='fft': equally spaced "
            "increasing positions (use method='series' for arbitrary positions)"
        )
    return float(step)


def _series_sample(x, kind, track_class, w_lo, w_hi, n_components, rng, chunk_elems):
    d_omega = (w_hi - w_lo) / n_components
    omega = w_lo + (np.arange(n_components) + 0.5) * d_omega
    amp = np.sqrt(2.0 * fra_psd_si(kind, omega, track_class) * d_omega)
    phase = rng.uniform(0.0, 2.0 * np.pi, n_components)
    if x.size > 1:
        dx = (x[-1] - x[0]) / (x.size - 1)
        uniform = dx > 0.0 and np.max(np.abs(np.diff(x) - dx)) <= 1e-12 * max(abs(x[0]),
                                                                               abs(x[-1]), dx)
        block = chirp_block(n_components, d_omega, dx) if uniform else 0
        if n_components >= 2 and block >= MIN_CHIRP_BLOCK:
            return _series_uniform(float(x[0]), float(dx), x.size, omega, phase, amp, block)
    z = np.zeros_like(x)
    step = max(1, int(chunk_elems // max(x.size, 1)))
    for j0 in range(0, n_components, step):  # chunks over components, vectorised over x
        sl = slice(j0, j0 + step)
        z += np.cos(np.outer(x, omega[sl]) + phase[sl]) @ amp[sl]
    return z


#: Largest chirp phase dOmega dx m^2 / 2 [rad] of the chirp-z evaluation
#: (:func:`_series_uniform`): its rounding, about 1.1e-16 of the phase, is the method's error
#: (1e3 rad: 1.1e-13 rad, the rounding of the cosine series' own phase Omega x + phi at
#: x = 250 m). It sets the points per block.
CHIRP_PHASE_LIMIT = 1e3
#: Fewest points per block for which the chirp-z evaluation is used; below (a coarse
#: frequency grid, or a long step dx), the cosine series is summed directly.
MIN_CHIRP_BLOCK = 256


def chirp_block(n_components: int, d_omega: float, dx: float) -> int:
    """Points per block of :func:`_series_uniform` for ``n_components`` frequencies dOmega
    [rad/m] apart on a grid of dx [m]: the most for which the largest chirp phase
    dOmega dx (block + n_components)^2 / 2 stays within :data:`CHIRP_PHASE_LIMIT`."""
    return max(0, int(np.sqrt(2.0 * CHIRP_PHASE_LIMIT / (d_omega * dx))) - n_components)


def _series_uniform(x0, dx, n, omega, phase, amp, block):
    """The trigonometric series z_i = sum_k a_k cos(Omega_k x_i + phi_k) on a uniform grid
    x_i = x0 + i dx (i < n), for equally spaced Omega_k = Omega_0 + k dOmega (k < K, K >= 2),
    by the chirp-z transform (Bluestein 1970, "A linear filtering approach to the
    computation of discrete Fourier transform", IEEE Trans. Audio Electroacoust. 18(4),
    451-455): with c_k = a_k exp(i (Omega_k X + phi_k)) at a block's first point X and
    W = exp(i dOmega dx), the block's sum is exp(i Omega_0 j dx) sum_k c_k W^(jk), and
    jk = (j^2 + k^2 - (j - k)^2) / 2 makes it a convolution, done by FFTs, ``block`` points
    at a time (:func:`chirp_block`).

    The error is the rounding of the chirps' phases: measured against the cosine series on
    4,542 points of 0.075 m with 2048 components, 3.2e-14 of the profile's standard
    deviation, as the phasor rotation it replaced (1.8e-14); tests/test_irregularity.py
    holds it to the cosine series. Choice: the set-up of a run samples its irregularity over
    the distance travelled, four kinds of 2048 components; the rotation (a few flops per
    component and point) cost 0.8 ms per simulated second of the lumped track's command,
    this about 0.1 ms (9.7 against 1.2 ms a kind for a 40 s run's 4,542 points, measured
    in one process)."""
    n_k = omega.size
    z = np.empty(n)
    half_alpha = 0.5 * (omega[1] - omega[0]) * dx
    block = min(block, n)
    size = 1 << int(np.ceil(np.log2(block + n_k - 1)))  # the convolution's FFT length
    m = np.arange(max(block, n_k), dtype=float)
    chirp = np.exp(1j * half_alpha * (m * m))  # W^(m^2 / 2)
    kernel = np.zeros(size, complex)  # W^(-(j - k)^2 / 2) for j - k = -(K - 1) .. block - 1
    kernel[:block] = np.conj(chirp[:block])
    kernel[size - n_k + 1:] = np.conj(chirp[1:n_k][::-1])
    kernel_f = np.fft.fft(kernel)
    base = chirp[:block] * np.exp(1j * omega[0] * dx * np.arange(block))
    coef = np.zeros(size, complex)
    for i0 in range(0, n, block):
        count = min(block, n - i0)
        coef[:n_k] = amp * np.exp(1j * (omega * (x0 + i0 * dx) + phase)) * chirp[:n_k]
        conv = np.fft.ifft(np.fft.fft(coef) * kernel_f)[:count]
        z[i0:i0 + count] = (base[:count] * conv).real
    return z


def _fft_sample(x, kind, track_class, w_lo, w_hi, lam_max, rng):
    # imported here: scipy.fft imports scipy.special (0.3 s), and the simulations sample by
    # the series method
    from scipy import fft as sp_fft

    dx = _uniform_spacing(x)
    if w_hi >= np.pi / dx:
        raise ValueError(
            f"wavelength_band minimum {2 * np.pi / w_hi:g} m is not allowed with spacing "
            f"dx={dx:g} m; allowed for method='fft': lambda_min > 2 dx (Nyquist)"
        )
    # Grid length M >= number of points and >= 8 lambda_max, so the band is well resolved.
    m = sp_fft.next_fast_len(max(x.size, int(np.ceil(8.0 * lam_max / dx))), real=True)
    d_omega = 2.0 * np.pi / (m * dx)
    k = np.arange(m // 2 + 1)
    omega = k * d_omega
    phase = rng.uniform(0.0, 2.0 * np.pi, k.size)
    inside = (omega >= w_lo) & (omega <= w_hi) & (k > 0) & (2 * k < m)
    coef = np.zeros(k.size, dtype=complex)
    amp = np.sqrt(2.0 * fra_psd_si(kind, omega[inside], track_class) * d_omega)
    coef[inside] = amp * np.exp(1j * (phase[inside] + omega[inside] * x[0]))
    # irfft: z_i = (1/M) [c_0 + 2 Re sum_k c_k exp(2 pi i k i / M)]; here c_0 = 0.
    return 0.5 * m * sp_fft.irfft(coef, n=m)[: x.size]


def sample_irregularity(
    kind: str,
    x,
    track_class: int = 5,
    seed: int = 0,
    wavelength_band=DEFAULT_BAND,
    n_components: int = 2048,
    method: str = "series",
    chunk_elements: int = 4_000_000,
) -> np.ndarray:
    """Sample a stationary Gaussian FRA irregularity profile [m] at positions x [m].

    Parameters
    ----------
    kind : {"vertical", "alignment", "cross_level", "gauge"}
        Irregularity kind. Each kind draws its phases from its own stream of ``seed``, so the
        four kinds are independent.
    x : array_like
        Positions along the track [m], 1-D. Any positions for ``method="series"``; a uniform
        increasing grid for ``method="fft"``.
    track_class : int, default 5
        FRA class 1 to 6.
    seed : int, default 0
        Non-negative seed; the same (seed, kind, method, band, n_components, grid) gives the
        same profile.
    wavelength_band : (float, float), default (1.5, 300.0)
        (lambda_min, lambda_max) [m] of the sampled components.
    n_components : int, default 2048
        Number of equally spaced frequencies (``method="series"`` only). The profile has
        period 2 pi / dOmega = n_components * 2 pi / (Omega_max - Omega_min) [m] (3.1 km for
        the defaults).
    method : {"series", "fft"}, default "series"
        ``"series"``: direct trigonometric series at the given x (chunked over components,
        memory ~ ``chunk_elements`` doubles); ``"fft"``: inverse real FFT on the uniform grid
        with frequencies k 2 pi / (M dx), M >= max(len(x), 8 lambda_max / dx) (no
        repetition within the grid).
    chunk_elements : int, default 4_000_000
        Largest len(x) * components block evaluated at once (series method).

    Returns
    -------
    numpy.ndarray
        Irregularity [m] at x: elevation (vertical), lateral offset (alignment), elevation
        difference z_left - z_right (cross level) or y_left - y_right (gauge).

    Notes
    -----
    z(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k) with the one-sided FRA PSD
    S [m^2/(rad/m)] (docs/theory/dynamics.md; Shinozuka & Jan 1972; Zhai 2020, section 3.4), whose
    variance is sum_k S(Omega_k) dOmega ~ integral of S over the band.
    """
    _check_kind(kind)
    if method not in METHODS:
        raise ValueError(f"method={method!r} is not allowed; allowed: {', '.join(METHODS)}")
    fra_class_parameters(track_class)
    w_lo, w_hi = omega_band(wavelength_band)
    xs = _check_positions(x)
    rng = _rng(seed, kind)
    if method == "fft":
        return _fft_sample(xs, kind, track_class, w_lo, w_hi, 2.0 * np.pi / w_lo, rng)
    if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)) or (
        n_components < 1
    ):
        raise ValueError(f"n_components={n_components!r} is not allowed; allowed: integers >= 1")
    if not isinstance(chunk_elements, (int, np.integer)) or chunk_elements < 1:
        raise ValueError(
            f"chunk_elements={chunk_elements!r} is not allowed; allowed: integers >= 1"
        )
    return _series_sample(xs, kind, track_class, w_lo, w_hi, int(n_components), rng,
                          int(chunk_elements))


# ----------------------------------------------------------------------------- four kinds


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TrackIrregularity:
    """The four FRA irregularities sampled at the same positions (all in metres).

    Attributes
    ----------
    x : numpy.ndarray
        Positions along the track [m].
    vertical : numpy.ndarray
        Vertical profile z_v = (z_left + z_right) / 2 [m], z upwards.
    alignment : numpy.ndarray
        Alignment y_a = (y_left + y_right) / 2 [m], y towards the left rail.
    cross_level : numpy.ndarray
        Cross level c = z_left - z_right [m].
    gauge : numpy.ndarray
        Gauge deviation g = y_left - y_right [m] (> 0: wider).
    track_class : int
        FRA class used.
    seed : int
        Seed used (each kind has its own stream).
    wavelength_band : tuple of float
        (lambda_min, lambda_max) [m].
    method : str
        Sampling method, "series" or "fft".

    Notes
    -----
    Convention of Zhai (2020), section 3.1 (mean and difference of the two rails): see the
    module docstring.
    """

    x: np.ndarray
    vertical: np.ndarray
    alignment: np.ndarray
    cross_level: np.ndarray
    gauge: np.ndarray
    track_class: int = 5
    seed: int = 0
    wavelength_band: tuple[float, float] = DEFAULT_BAND
    method: str = "series"
    meta: dict = field(default_factory=dict, repr=False)

    @classmethod
    def sample(
        cls,
        x,
        track_class: int = 5,
        seed: int = 0,
        wavelength_band=DEFAULT_BAND,
        n_components: int = 2048,
        method: str = "series",
    ) -> TrackIrregularity:
        """Sample all four kinds with ``sample_irregularity`` (same arguments, x in m)."""
        xs = _check_positions(x)
        profiles = {
            kind: sample_irregularity(kind, xs, track_class, seed, wavelength_band,
                                      n_components, method)
            for kind in KINDS
        }
        band = tuple(float(v) for v in wavelength_band)
        return cls(
            x=_readonly(xs),
            track_class=int(track_class),
            seed=int(seed),
            wavelength_band=band,
            method=method,
            meta={"n_components": int(n_components), "units": "m"},
            **{k: _readonly(v) for k, v in profiles.items()},
        )

    def rail_vertical(self) -> tuple[np.ndarray, np.ndarray]:
        """Left and right rail vertical irregularities [m]: z_v + c/2, z_v - c/2."""
        return self.vertical + 0.5 * self.cross_level, self.vertical - 0.5 * self.cross_level

    def rail_lateral(self) -> tuple[np.ndarray, np.ndarray]:
        """Left and right rail lateral irregularities [m]: y_a + g/2, y_a - g/2."""
        return self.alignment + 0.5 * self.gauge, self.alignment - 0.5 * self.gauge

    def cross_level_angle(self, contact_distance: float) -> np.ndarray:
        """Track roll angle c / b_c [rad] (small angles).

        Parameters
        ----------
        contact_distance : float
            Lateral distance b_c between the two wheel-rail contact points [m], > 0 (about
            1.5 m for standard gauge, about 1.06 m for metre gauge).
        """
        b = float(contact_distance)
        if not (np.isfinite(b) and b > 0.0):
            raise ValueError(
                f"contact_distance={contact_distance!r} is not allowed; allowed: finite > 0 m"
            )
        return self.cross_level / b

    def rms(self) -> dict[str, float]:
        """RMS about the mean, sqrt(mean((z - mean z)^2)) [m], of each kind
        (docs/theory/indices.md)."""
        return {k: float(np.std(getattr(self, k))) for k in KINDS}

