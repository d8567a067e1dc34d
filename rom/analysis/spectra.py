"""Spectra of a record: the one-sided amplitude spectrum and the search for the mesh line, its
sidebands and harmonics in it.

Pure, vectorised functions on plain NumPy arrays in SI units: the time step ``dt`` in s,
frequencies in Hz (a spatial record: the sample spacing in m, frequencies in 1/m). Time is
always the *last* axis; any leading axes are treated as a batch (e.g. several wheels, runs
or channels) and are kept in the result. Bad input raises ``ValueError`` naming the
argument, the value and what is allowed."""

from __future__ import annotations

import numpy as np
import pandas as pd
from rackdyn.rom.arrays import choice, finite_array, positive_scalar, same_shape, time_series

__all__ = [
    "amplitude_spectrum",
    "channel_spectrum",
    "find_mesh_peaks",
]


def amplitude_spectrum(
    x, dt: float, window: str = "boxcar", detrend: str = "constant"
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided *amplitude* spectrum of a uniformly sampled signal (FFT of the whole record).

    ``A_k = 2 |sum_n w_n x_n exp(-2 pi i k n / N)| / sum_n w_n`` for ``0 < k < N/2`` and half
    of that at ``k = 0`` and (even ``N``) at the Nyquist line, so that a sinusoid
    ``a cos(2 pi f t)`` whose frequency falls on a line gives ``A = a`` (peak amplitude) at that
    line, whatever the window. This is the amplitude-correct normalisation (coherent gain
    ``sum w``); it is *not* a density and does not conserve energy when a window spreads a line
    over its neighbours.

    Effect of the window: with ``"boxcar"`` (rectangular) a line-centred sinusoid occupies one
    line exactly, while an off-line frequency leaks into all lines (scalloping loss up to 36 %
    of the peak amplitude). With ``"hann"`` the scalloping loss is at most 15 %, but even a
    line-centred sinusoid occupies three lines with amplitudes ``a, a/2, a/2``; any index that
    sums powers of line amplitudes (Sperling's ``sum A_i**3``) then reads high (for Sperling:
    ``(1 + 2 (1/2)**3)**0.1 = 1.023``, +2.3 %).

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal (time along the last axis), any unit.
    dt : float
        Time step, s (> 0).
    window : str, default "boxcar"
        Any window name accepted by :func:`scipy.signal.get_window`.
    detrend : {"constant", "linear", "none"}, default "constant"
        Removed before the FFT: the mean, a least-squares line, or nothing.

    Returns
    -------
    freq : numpy.ndarray, shape (n // 2 + 1,)
        Frequencies, Hz (resolution ``1 / (n dt)``).
    amplitude : numpy.ndarray, shape (..., n // 2 + 1)
        Peak amplitude per line, in the unit of ``x``.
    """
    arr = time_series(x, "x")
    dt = positive_scalar(dt, "dt")
    choice(detrend, "detrend", ("constant", "linear", "none"))
    n = arr.shape[-1]
    # imported here: scipy.signal costs 0.7 s of import, a quarter of `rackdyn simulate`'s
    # fixed cost, and the simulation never calls it
    from scipy import signal

    try:
        w = signal.get_window(window, n, fftbins=True)
    except (ValueError, TypeError) as exc:
        raise ValueError(
            f"window must be a window name known to scipy.signal.get_window, got {window!r}"
        ) from exc
    if detrend != "none":
        arr = signal.detrend(arr, axis=-1, type=detrend)
    spec = np.abs(np.fft.rfft(arr * w, axis=-1)) / np.sum(w)
    spec[..., 1:] *= 2.0
    if n % 2 == 0:
        spec[..., -1] *= 0.5
    return np.fft.rfftfreq(n, d=dt), spec


def _peak_rows(
    f_mesh: float, f_support: float, n_sidebands: int, n_harmonics: int, n_support: int
) -> list[tuple[str, str, int, int, float]]:
    """(label, kind, harmonic, sideband order, nominal frequency) of every line to look for."""
    rows = []
    for k in range(1, n_support + 1):
        rows.append((f"{k}f_r" if k > 1 else "f_r", "support", 0, k, k * f_support))
    for h in range(1, n_harmonics + 1):
        carrier = "f_m" if h == 1 else f"{h}f_m"
        rows.append((carrier, "mesh" if h == 1 else "harmonic", h, 0, h * f_mesh))
        for k in range(1, n_sidebands + 1):
            mod = "f_r" if k == 1 else f"{k}f_r"
            for sign, sym in ((-1, "-"), (1, "+")):
                rows.append(
                    (
                        f"{carrier}{sym}{mod}",
                        "sideband",
                        h,
                        sign * k,
                        h * f_mesh + sign * k * f_support,
                    )
                )
    return rows


def find_mesh_peaks(
    freq,
    spectrum,
    f_mesh: float,
    f_support: float,
    n_sidebands: int = 2,
    n_harmonics: int = 1,
    n_support_harmonics: int = 0,
    tolerance_hz: float | None = None,
    background_halfwidth_hz: float | None = None,
    min_ratio: float = 4.0,
    units: str = "",
) -> pd.DataFrame:
    """Locate the mesh line f_m, its sidebands f_m ± k f_r and harmonics h f_m in a spectrum.

    docs/theory/system.md: tooth engagement puts lines at h f_m (f_m = v / p); the support spacing
    modulates the mesh stiffness at f_r = v / L and puts sidebands at h f_m ± k f_r.

    Detection criterion, for each nominal frequency ``f0``:

    1. the *search window* is ``|f - f0| <= tolerance_hz``; the candidate is the largest value
       in it;
    2. the candidate must be a local maximum of the whole spectrum (not smaller than its two
       neighbouring lines), i.e. not the edge of a slope running out of the window;
    3. it must stand above the local background: ``peak / background >= min_ratio``, where the
       background is the *median* of the spectrum over
       ``tolerance_hz < |f - f0| <= background_halfwidth_hz`` (robust against the neighbouring
       lines). For an amplitude spectrum of Gaussian noise (Rayleigh distributed lines) a
       ratio of 4 is exceeded by a noise line with probability about 1.5e-5. ``min_ratio``
       applies to the values passed in: for a PSD (power) use the square (e.g. 16).

    Parameters
    ----------
    freq : array_like, shape (m,)
        Frequencies of the spectrum, Hz, strictly increasing.
    spectrum : array_like, shape (m,)
        Amplitude spectrum (:func:`amplitude_spectrum`, unit of the signal) or a PSD
        (unit²/Hz); non-negative.
    f_mesh : float
        Mesh frequency f_m = v / p, Hz (> 0).
    f_support : float
        Rack support frequency f_r = v / L, Hz (> 0).
    n_sidebands : int, default 2
        Sideband orders k = 1..n_sidebands on each side of each mesh harmonic.
    n_harmonics : int, default 1
        Mesh harmonics h = 1..n_harmonics (2 adds 2 f_m and its sidebands).
    n_support_harmonics : int, default 0
        Also look for the low-frequency support lines k f_r, k = 1..n_support_harmonics.
    tolerance_hz : float, optional
        Half width of the search window, Hz. Default ``1.5 df`` (df the line spacing): the
        nearest line and one on each side, enough when f_m and f_r are known from the speed.
    background_halfwidth_hz : float, optional
        Half width of the background neighbourhood, Hz. Default
        ``max(f_support / 2, tolerance_hz + 5 df)`` so that it stops half-way to the next
        sideband.
    min_ratio : float, default 4.0
        Required ratio of the peak to the background median (> 1).
    units : str, default ""
        Unit of ``spectrum`` (e.g. "N" or "N^2/Hz"), copied to the ``amplitude_units`` column.

    Returns
    -------
    pandas.DataFrame
        One row per line, columns: ``label`` (e.g. "f_m", "f_m-f_r", "2f_m+2f_r", "f_r"),
        ``kind`` ("mesh", "sideband", "harmonic", "support"), ``harmonic`` h, ``order`` k
        (signed for sidebands), ``nominal_frequency_Hz``, ``found_frequency_Hz`` (NaN when not
        found), ``amplitude`` (largest value in the search window, ``units``),
        ``amplitude_units``, ``background`` (median, ``units``), ``peak_to_background`` and
        ``found`` (bool). Lines outside the frequency range are reported as not found.
    """
    f = finite_array(freq, "freq", min_ndim=1)
    s = finite_array(spectrum, "spectrum", min_ndim=1)
    if f.ndim != 1 or s.ndim != 1:
        raise ValueError(
            f"freq and spectrum must be one-dimensional, got shapes {f.shape} and {s.shape}"
        )
    same_shape(f, s, "freq", "spectrum")
    if f.size < 3 or np.any(np.diff(f) <= 0):
        raise ValueError("freq must hold at least 3 strictly increasing frequencies (Hz)")
    if np.any(s < 0):
        raise ValueError(f"spectrum must be non-negative, got minimum {s.min()}")
    f_mesh = positive_scalar(f_mesh, "f_mesh")
    f_support = positive_scalar(f_support, "f_support")
    for name, val, lo in (
        ("n_sidebands", n_sidebands, 0),
        ("n_harmonics", n_harmonics, 1),
        ("n_support_harmonics", n_support_harmonics, 0),
    ):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")
    min_ratio = positive_scalar(min_ratio, "min_ratio")
    if min_ratio <= 1.0:
        raise ValueError(f"min_ratio must be > 1, got {min_ratio!r}")
    df = float(np.median(np.diff(f)))
    tol = 1.5 * df if tolerance_hz is None else positive_scalar(tolerance_hz, "tolerance_hz")
    if background_halfwidth_hz is None:
        bg_half = max(0.5 * f_support, tol + 5.0 * df)
    else:
        bg_half = positive_scalar(background_halfwidth_hz, "background_halfwidth_hz")
        if bg_half <= tol:
            raise ValueError(
                f"background_halfwidth_hz must exceed tolerance_hz ({tol}), got {bg_half}"
            )

    records = []
    for label, kind, h, k, f0 in _peak_rows(
        f_mesh, f_support, n_sidebands, n_harmonics, n_support_harmonics
    ):
        dist = np.abs(f - f0)
        in_win = np.flatnonzero(dist <= tol)
        bg = s[(dist > tol) & (dist <= bg_half)]
        amp = background = ratio = found_f = np.nan
        found = False
        if in_win.size:
            i = int(in_win[np.argmax(s[in_win])])
            amp = float(s[i])
            background = float(np.median(bg)) if bg.size else np.nan
            is_local_max = (i == 0 or s[i] >= s[i - 1]) and (i == s.size - 1 or s[i] >= s[i + 1])
            if bg.size and background > 0:
                ratio = amp / background
            elif bg.size and amp > 0:
                ratio = np.inf
            found = bool(is_local_max and np.isfinite(background) and ratio >= min_ratio)
            found_f = float(f[i]) if found else np.nan
        records.append(
            {
                "label": label,
                "kind": kind,
                "harmonic": h,
                "order": k,
                "nominal_frequency_Hz": f0,
                "found_frequency_Hz": found_f,
                "amplitude": amp,
                "amplitude_units": units,
                "background": background,
                "peak_to_background": ratio,
                "found": found,
            }
        )
    return pd.DataFrame.from_records(records)


def channel_spectrum(histories, variable: str = "mesh_force", window: str = "hann",
                     **coords) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of one channel of a simulation's labelled histories.

    ``histories``: the :class:`xarray.Dataset` of a run
    (:attr:`rackdyn.rom.dynamics.simulate.SimulationResult.histories`, or
    :func:`rackdyn.rom.dynamics.simulate.read_histories` of a file); ``variable`` one of its
    variables and ``coords`` one coordinate for each of its other dimensions
    (``channel_spectrum(h, "mesh_force", pinion=1)``; a dimension of length one may be left
    out). The step is the median step of ``time`` [s]. Returns (frequencies [Hz],
    amplitudes [the variable's unit]) of :func:`amplitude_spectrum` with ``window``
    (default Hann: at most 15 % scalloping loss for lines between the FFT lines, which the
    mesh lines of a run usually are).
    """
    if not hasattr(histories, "data_vars"):
        raise ValueError(f"histories={type(histories).__name__} is not allowed; allowed: the "
                         "labelled histories of a run (an xarray.Dataset: "
                         "SimulationResult.histories or read_histories(path))")
    if variable not in histories.data_vars:
        raise ValueError(f"variable={variable!r} is not in the histories; allowed: one of "
                         f"{list(histories.data_vars)[:8]} ...")
    da = histories[variable]
    others = [d for d in da.dims if d != "time"]
    unknown = [d for d in coords if d not in others]
    if unknown:
        raise ValueError(f"{unknown[0]}={coords[unknown[0]]!r} is not allowed: {variable!r} "
                         f"has the dimensions {tuple(others)} besides time")
    for d in others:
        if d not in coords and da.sizes[d] != 1:
            raise ValueError(f"{variable!r} has {da.sizes[d]} values along {d!r} "
                             f"({list(da[d].values)}); allowed: name one, e.g. "
                             f"{d}={da[d].values[0]!r}")
    try:
        da = da.sel(coords)
    except KeyError:
        raise ValueError(f"{coords!r} is not allowed for {variable!r}; allowed: "
                         + ", ".join(f"{d} in {list(da[d].values)}" for d in others)) from None
    x = np.asarray(da.squeeze([d for d in others if d not in coords]).values, dtype=float)
    dt = float(np.median(np.diff(np.asarray(histories["time"].values, dtype=float))))
    return amplitude_spectrum(x, dt, window=window)
