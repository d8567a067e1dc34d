"""Tests of rackdyn.rom.track.irregularity: FRA spectra, sampled profiles and their statistics.

PSD convention under test: the FRA spectra are one-sided in Omega [rad/m]; Welch's one-sided
estimate with fs = 1/dx is per cycle/m, S_f = 2 pi S_Omega at Omega = 2 pi f.
"""

import numpy as np
import pytest
from rackdyn.rom.track.irregularity import (
    CHIRP_PHASE_LIMIT,
    FRA_CLASSES,
    KINDS,
    MIN_CHIRP_BLOCK,
    TrackIrregularity,
    band_rms,
    chirp_block,
    fra_psd,
    fra_psd_si,
    omega_band,
    psd_omega_to_cycles,
    sample_irregularity,
)
from scipy import integrate, signal

DX = 0.25  # sample spacing [m]
LENGTH = 20_000.0  # track length per seed [m]
SEEDS = (11, 12, 13, 14)


@pytest.fixture(scope="module")
def long_x():
    return np.arange(0.0, LENGTH, DX)


def _third_octave_errors(kind, x, lam_lo=2.0, lam_hi=200.0):
    """Relative error of the seed-averaged Welch PSD per third-octave wavelength band."""
    psd = []
    for seed in SEEDS:
        z = sample_irregularity(kind, x, track_class=5, seed=seed, method="fft")
        f, p_f = signal.welch(z, fs=1.0 / DX, nperseg=8192)  # one-sided, m^2/(cycle/m)
        psd.append(p_f)
    omega = 2.0 * np.pi * f[1:]
    s_omega = np.mean(psd, axis=0)[1:] / (2.0 * np.pi)  # S_Omega = S_f / (2 pi)
    n_bands = int(np.floor(3 * np.log2(lam_hi / lam_lo)))
    edges = lam_hi / 2.0 ** (np.arange(n_bands + 1) / 3.0)  # wavelengths [m]
    errors = []
    for lam_a, lam_b in zip(edges[:-1], edges[1:], strict=True):
        inside = (omega >= 2.0 * np.pi / lam_a) & (omega < 2.0 * np.pi / lam_b)
        assert inside.sum() >= 1
        model = fra_psd_si(kind, omega[inside], 5).mean()
        errors.append(s_omega[inside].mean() / model - 1.0)
    return np.array(errors)


# ----------------------------------------------------------------------------- spectra


# The FRA class table as published (A_v, A_a [cm^2 rad/m], Omega_s [rad/m]): classes 4-6 as
# the study's brief gives them, classes 1-3 as Zhai (2020, section 3.3) reprints the table.
TABLE = {1: (1.2107, 3.3634, 0.6046), 2: (1.0181, 1.2107, 0.9308), 3: (0.6816, 0.4128, 0.8520),
         4: (0.5376, 0.3027, 1.1312), 5: (0.2095, 0.0762, 0.8209), 6: (0.0339, 0.0339, 0.4380)}
FRA_K, OMEGA_C = 0.25, 0.8245  # k [-] and Omega_c [rad/m] of all classes


def test_class_table_contains_the_published_values():
    assert sorted(FRA_CLASSES) == [1, 2, 3, 4, 5, 6]
    for c, (a_v, a_a, w_s) in TABLE.items():
        par = FRA_CLASSES[c]
        assert (par.a_v, par.a_a, par.omega_s, par.omega_c) == (a_v, a_a, w_s, OMEGA_C)


def band_variance_by_partial_fractions(kind, track_class, omega_lo, omega_hi):
    """Variance [cm^2] of an FRA spectrum between two spatial frequencies [rad/m], from the
    antiderivatives of its partial fractions (an independent route to the spectra):

    * vertical, alignment: k A Wc^2 / (W^2 (W^2 + Wc^2)) = k A (1/W^2 - 1/(W^2 + Wc^2)),
      antiderivative k A (-1/W - atan(W/Wc)/Wc);
    * cross level, gauge: 4 k A_v Wc^2 / ((W^2 + Wc^2)(W^2 + Ws^2))
      = 4 k A_v Wc^2 / (Ws^2 - Wc^2) (1/(W^2 + Wc^2) - 1/(W^2 + Ws^2)),
      antiderivative 4 k A_v Wc^2 / (Ws^2 - Wc^2) (atan(W/Wc)/Wc - atan(W/Ws)/Ws).
    """
    a_v, a_a, w_s = TABLE[track_class]
    if kind in ("vertical", "alignment"):
        a = a_v if kind == "vertical" else a_a

        def anti(w):
            return FRA_K * a * (-1.0 / w - np.arctan(w / OMEGA_C) / OMEGA_C)
    else:
        def anti(w):
            return (4 * FRA_K * a_v * OMEGA_C**2 / (w_s**2 - OMEGA_C**2)
                    * (np.arctan(w / OMEGA_C) / OMEGA_C - np.arctan(w / w_s) / w_s))
    return anti(omega_hi) - anti(omega_lo)


@pytest.mark.parametrize("kind", KINDS)
def test_spectra_integrate_to_their_partial_fraction_variance(kind):
    """Band variances of every class over wide and narrow bands: the quadrature of the
    spectra (cm^2 and SI) against the antiderivatives above (measured 6.6e-11: the
    quadrature's own tolerance)."""
    for c in TABLE:
        for band in ((1.5, 300.0), (2.0, 50.0), (1.5, 1.6), (250.0, 300.0), (10.0, 1e4)):
            lo, hi = omega_band(band)
            want = band_variance_by_partial_fractions(kind, c, lo, hi)  # cm^2
            got, _ = integrate.quad(lambda w, c=c: fra_psd(kind, w, c), lo, hi, epsabs=0.0,
                                    epsrel=1e-12, limit=200)
            assert got == pytest.approx(want, rel=3e-10, abs=0)  # measured 6.6e-11
            assert band_rms(kind, c, band) ** 2 == pytest.approx(1e-4 * want, rel=3e-10,
                                                                 abs=0)  # measured 6.6e-11


def test_cross_level_variance_over_all_wavelengths_is_finite_and_closed_form():
    """Over 0 < Omega < inf the cross-level spectrum integrates to
    2 pi k A_v Wc / (Ws (Wc + Ws)) (the two arctangents reach pi/2): 0.2009 cm^2 for class 5
    (measured 2.2e-9: the quadrature's own limits)."""
    for c, (a_v, _, w_s) in TABLE.items():
        whole = 2 * np.pi * FRA_K * a_v * OMEGA_C / (w_s * (OMEGA_C + w_s))
        got = sum(integrate.quad(lambda w, c=c: fra_psd("cross_level", w, c), lo, hi,
                                 epsabs=0.0, epsrel=1e-13, limit=400)[0]
                  for lo, hi in ((1e-9, 1.0), (1.0, np.inf)))
        assert got == pytest.approx(whole, rel=9e-9, abs=0)  # measured 2.2e-9
        np.testing.assert_allclose(fra_psd_si("cross_level", [0.3, 3.0], c),
                                   1e-4 * fra_psd("cross_level", [0.3, 3.0], c), rtol=1e-15)


def test_wavelength_band_in_spatial_frequency_by_hand():
    """1.5-300 m: Omega = 2 pi / lambda, 0.0209440 to 4.18879 rad/m."""
    lo, hi = omega_band((1.5, 300.0))
    assert lo == pytest.approx(0.0209440, abs=5e-8)
    assert hi == pytest.approx(4.18879, abs=5e-6)


def test_rad_to_cycle_convention_preserves_variance():
    lo, hi = omega_band((1.5, 300.0))
    var_omega, _ = integrate.quad(lambda w: fra_psd_si("vertical", w), lo, hi, limit=200)
    var_f, _ = integrate.quad(
        lambda f: psd_omega_to_cycles(fra_psd_si("vertical", 2 * np.pi * f)),
        lo / (2 * np.pi),
        hi / (2 * np.pi),
        limit=200,
    )
    assert var_f == pytest.approx(var_omega, rel=1e-8)
    assert band_rms("vertical") == pytest.approx(np.sqrt(var_omega), rel=2e-11)  # 4e-12


# ----------------------------------------------------------------------------- samples


@pytest.mark.parametrize("kind", KINDS)
def test_welch_psd_matches_fra_in_third_octave_bands(kind, long_x):
    errors = _third_octave_errors(kind, long_x)
    # measured (4 seeds x 20 km, the 19 bands between 2 m and 200 m): largest |error| 3.0 %
    # (vertical), 4.7 % (alignment), 5.7 % (cross level), 4.8 % (gauge)
    assert np.max(np.abs(errors)) < 0.12, errors


@pytest.mark.parametrize(("kind", "measured"), [("vertical", 1.3e-3), ("alignment", 1.3e-3),
                                                ("cross_level", 4.2e-5), ("gauge", 4.2e-5)])
def test_rms_equals_band_integral_fft(kind, measured, long_x):
    """The inverse FFT's record is one whole period of its frequency grid, so its variance is
    the sum of its lines whatever the phases: the RMS differs from the band integral only by
    the grid's quadrature (measured, the same for every seed)."""
    target = band_rms(kind, 5, (1.5, 300.0))
    for seed in SEEDS[:2]:
        z = sample_irregularity(kind, long_x, 5, seed=seed, method="fft")
        rms = np.sqrt(np.mean((z - z.mean()) ** 2))
        assert rms == pytest.approx(target, rel=5 * measured)


@pytest.mark.parametrize("kind", KINDS)
def test_rms_equals_band_integral_series(kind):
    x = np.arange(0.0, 3000.0, 0.5)
    z = sample_irregularity(kind, x, 5, seed=5, method="series")
    rms = np.sqrt(np.mean((z - z.mean()) ** 2))
    # 3 km is not a whole period of the series: seed 5 measured 1.0 % (vertical), 0.40 %
    # (alignment), 0.03 % (cross level), 0.35 % (gauge)
    assert rms == pytest.approx(band_rms(kind), rel=0.05)


def test_series_is_pointwise_consistent():
    x = np.linspace(0.0, 500.0, 2001)
    z = sample_irregularity("vertical", x, seed=3, n_components=512)
    z_sub = sample_irregularity("vertical", x[::7], seed=3, n_components=512)
    z_chunked = sample_irregularity("vertical", x, seed=3, n_components=512, chunk_elements=999)
    np.testing.assert_allclose(z_sub, z[::7], rtol=0, atol=1e-15)
    np.testing.assert_allclose(z_chunked, z, rtol=0, atol=1e-15)


@pytest.mark.parametrize("method", ["series", "fft"])
def test_reproducible_and_seed_dependent(method):
    x = np.arange(0.0, 1000.0, 0.5)
    a = sample_irregularity("alignment", x, seed=7, method=method, n_components=256)
    b = sample_irregularity("alignment", x, seed=7, method=method, n_components=256)
    c = sample_irregularity("alignment", x, seed=8, method=method, n_components=256)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_kinds_are_independent(long_x):
    z = np.array([sample_irregularity(k, long_x, seed=2, method="fft") for k in KINDS])
    corr = np.corrcoef(z)
    off_diag = corr[~np.eye(len(KINDS), dtype=bool)]
    assert np.max(np.abs(off_diag)) < 0.1  # measured 0.061 (20 km: sampling correlation)


def test_class_6_smoother_than_class_5():
    x = np.arange(0.0, 5000.0, 0.25)
    for kind in ("vertical", "alignment", "cross_level", "gauge"):
        z5 = sample_irregularity(kind, x, 5, seed=1, method="fft")
        z6 = sample_irregularity(kind, x, 6, seed=1, method="fft")
        assert np.std(z6) < np.std(z5)
        assert band_rms(kind, 6) < band_rms(kind, 5)


@pytest.mark.parametrize("kind", ["vertical", "alignment", "cross_level", "gauge"])
def test_band_rms_falls_monotonically_from_class_1_to_6(kind):
    """With A_v in the gauge spectrum every kind gets smoother with the class."""
    rms = [band_rms(kind, c) for c in range(1, 7)]
    assert np.all(np.diff(rms) < 0)


def test_track_irregularity_left_right_convention():
    x = np.arange(0.0, 400.0, 0.25)
    track = TrackIrregularity.sample(x, track_class=5, seed=4, n_components=256)
    z_l, z_r = track.rail_vertical()
    y_l, y_r = track.rail_lateral()
    # the rails from the kinds and back: rounding only (measured 6.9e-18 m)
    np.testing.assert_allclose(z_l - z_r, track.cross_level, rtol=0, atol=3.5e-17)
    np.testing.assert_allclose(0.5 * (z_l + z_r), track.vertical, rtol=0, atol=3.5e-17)
    np.testing.assert_allclose(y_l - y_r, track.gauge, rtol=0, atol=3.5e-17)
    np.testing.assert_allclose(0.5 * (y_l + y_r), track.alignment, rtol=0, atol=3.5e-17)
    np.testing.assert_allclose(track.cross_level_angle(1.06), track.cross_level / 1.06)
    expect = sample_irregularity("gauge", x, 5, seed=4, n_components=256)
    np.testing.assert_array_equal(track.gauge, expect)
    assert set(track.rms()) == set(KINDS)
    with pytest.raises(ValueError):
        track.vertical[0] = 1.0


# ----------------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    ("call", "word"),
    [
        (lambda: fra_psd("twist", 1.0), "kind"),
        (lambda: fra_psd("vertical", 1.0, track_class=7), "track_class"),
        (lambda: fra_psd("vertical", 1.0, track_class=5.0), "track_class"),
        (lambda: fra_psd("vertical", [1.0, 0.0]), "omega"),
        (lambda: fra_psd("vertical", np.nan), "omega"),
        (lambda: omega_band((-1.0, 300.0)), "wavelength_band"),
        (lambda: omega_band((300.0, 1.5)), "wavelength_band"),
        (lambda: omega_band((1.5, np.inf)), "wavelength_band"),
        (lambda: omega_band(1.5), "wavelength_band"),
        (lambda: sample_irregularity("vertical", [0.0, 1.0], seed=-1), "seed"),
        (lambda: sample_irregularity("vertical", [0.0, 1.0], n_components=0), "n_components"),
        (lambda: sample_irregularity("vertical", [0.0, 1.0], method="ifft"), "method"),
        (lambda: sample_irregularity("vertical", [0.0, np.nan]), "x"),
        (lambda: sample_irregularity("vertical", [0.0, 1.0, 3.0], method="fft"), "uniform"),
        (lambda: sample_irregularity("vertical", np.arange(0, 10.0), method="fft"), "dx"),
    ],
)
def test_bad_inputs_raise(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_uniform_grid_chirp_z_equals_the_cosine_series():
    """The chirp-z evaluation on a uniform grid (3,100 points, two blocks of 1,571) gives the
    cosine series (the non-uniform grid, one point moved, summed directly) to rounding."""
    x = 0.075 * np.arange(-100, 3000)
    assert chirp_block(2048, (omega_band()[1] - omega_band()[0]) / 2048, 0.075) < x.size
    z = sample_irregularity("alignment", x, 5, seed=3)
    moved = x.copy()
    moved[5] += 1e-6
    ref = sample_irregularity("alignment", moved, 5, seed=3)
    keep = np.arange(x.size) != 5
    assert np.max(np.abs(z - ref)[keep]) < 3.2e-13 * np.std(ref)  # measured 6.5e-14


@pytest.mark.parametrize(("n_components", "measured"), [(3, 0.0), (2047, 4.4e-14)])
def test_a_coarse_frequency_grid_is_summed_directly_and_a_fine_one_by_chirp_z(n_components,
                                                                              measured):
    """With 3 components the chirp's phase allows blocks of 135 points only (below
    MIN_CHIRP_BLOCK): the series is summed directly, the bits of the non-uniform grid's sum;
    with 2047 (an odd count) by the chirp-z transform, to rounding."""
    x = 0.075 * np.arange(-100, 1500)
    d_omega = (omega_band()[1] - omega_band()[0]) / n_components
    assert (chirp_block(n_components, d_omega, 0.075) < MIN_CHIRP_BLOCK) == (n_components == 3)
    z = sample_irregularity("vertical", x, 5, seed=4, n_components=n_components)
    moved = x.copy()
    moved[5] += 1e-6
    ref = sample_irregularity("vertical", moved, 5, seed=4, n_components=n_components)
    keep = np.arange(x.size) != 5
    assert np.std(ref) > 0.0
    assert np.max(np.abs(z - ref)[keep]) <= 5 * measured * np.std(ref)


@pytest.mark.parametrize(("n_components", "d_omega", "dx"), [(2048, 2.04e-3, 0.075),
                                                             (3, 1.40, 0.075), (2048, 1.0, 1.0)])
def test_the_chirp_block_keeps_the_largest_chirp_phase_within_its_limit(n_components, d_omega,
                                                                        dx):
    """dOmega dx (block + K)^2 / 2 <= CHIRP_PHASE_LIMIT < dOmega dx (block + 1 + K)^2 / 2,
    or no block at all when K's own chirp exceeds the limit."""
    block = chirp_block(n_components, d_omega, dx)
    phase = 0.5 * d_omega * dx
    if block > 0:
        assert phase * (block + n_components) ** 2 <= CHIRP_PHASE_LIMIT
    assert phase * (block + 1 + n_components) ** 2 > CHIRP_PHASE_LIMIT
