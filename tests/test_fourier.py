"""Tests of rom.stiffness.fourier: least-squares Fourier series of a mesh stiffness curve."""

import numpy as np
import pytest
from rackdyn.rom.stiffness.fourier import (
    FourierSeries,
    common_period,
    fit_fourier,
    harmonic_candidates,
)

P_PITCH = 0.1  # rack pitch p [m]
L_SUPPORT = 0.6  # support spacing L [m]
K0 = 1.2e9  # mean mesh stiffness [N/m]


def _grid(period, n, periods=1):
    """x_i = i dx over a whole number of periods, end point excluded [m]."""
    return np.arange(n * periods) * (period / n)


def _synthetic(x, terms):
    """K0 + sum A cos(2 pi nu x + phi) for terms {(n, m): (A, phi)}."""
    k = np.full_like(x, K0)
    for (n, m), (amp, phase) in terms.items():
        k += amp * np.cos(2 * np.pi * (n / P_PITCH + m / L_SUPPORT) * x + phase)
    return k


TERMS = {
    (1, 0): (1.5e8, 0.3),  # 1/p
    (2, 0): (4.0e7, -1.2),  # 2/p
    (0, 1): (6.0e7, 2.0),  # 1/L
    (0, 2): (1.0e7, -2.5),  # 2/L
    (1, 1): (2.0e7, 0.7),  # 1/p+1/L
    (1, -1): (1.8e7, -0.4),  # 1/p-1/L
}


def _by_label(series: FourierSeries):
    return dict(zip(series.labels, zip(series.amplitudes, series.phases, strict=True),
                    strict=True))


def test_common_period_commensurate_and_general():
    assert common_period(0.1, 0.6) == pytest.approx((0.6, 6, 1))
    period, a, b = common_period(0.1, 0.65)  # L/p = 13/2
    assert (a, b) == (13, 2) and period == pytest.approx(1.3)
    assert common_period(0.1) == (0.1, 1, 0)
    with pytest.raises(ValueError, match="support_spacing/pitch"):
        common_period(0.1, 0.1 * np.pi)


def test_candidates_cover_all_harmonics_of_1_over_L():
    cand = harmonic_candidates(P_PITCH, L_SUPPORT, max_pitch_order=5, max_support_order=3)
    assert cand["harmonic_h"].tolist() == list(range(1, 34))
    labels = dict(zip(cand["harmonic_h"], cand["label"], strict=True))
    assert labels[1] == "1/L" and labels[6] == "1/p" and labels[12] == "2/p"
    assert labels[7] == "1/p+1/L" and labels[5] == "1/p-1/L" and labels[3] == "3/L"
    np.testing.assert_allclose(
        cand["frequency_1_per_m"],
        cand["pitch_order_n"] / P_PITCH + cand["support_order_m"] / L_SUPPORT,
        rtol=1e-12,
    )


def test_synthetic_curve_recovered_exactly():
    x = _grid(L_SUPPORT, 600)
    series = fit_fourier(x, _synthetic(x, TERMS), P_PITCH, L_SUPPORT)
    found = _by_label(series)
    assert series.k0 == pytest.approx(K0, rel=1e-12)
    for (n, m), (amp, phase) in TERMS.items():
        label = {(1, 0): "1/p", (2, 0): "2/p", (0, 1): "1/L", (0, 2): "2/L",
                 (1, 1): "1/p+1/L", (1, -1): "1/p-1/L"}[(n, m)]
        a_fit, p_fit = found[label]
        assert a_fit == pytest.approx(amp, rel=1e-9)
        assert p_fit == pytest.approx(phase, abs=1e-9)
    others = [a for lab, (a, _) in found.items() if lab not in {
        "1/p", "2/p", "1/L", "2/L", "1/p+1/L", "1/p-1/L"}]
    assert max(others) < 1.4e-15 * K0  # measured 2.7e-16
    assert series.rms_residual_percent < 2.3e-13  # measured 4.7e-14
    # Keeping the six largest terms gives exactly the six true ones.
    six = fit_fourier(x, _synthetic(x, TERMS), P_PITCH, L_SUPPORT, n_terms=6)
    assert set(six.labels) == {"1/p", "2/p", "1/L", "2/L", "1/p+1/L", "1/p-1/L"}
    assert np.all(np.diff(six.frequencies) > 0)


def test_general_case_incommensurate_support_spacing():
    p, span = 0.1, 0.65  # L/p = 6.5: common period P = 13 p = 2 L = 1.3 m
    x = _grid(1.3, 1300)
    nu = np.array([1 / p, 1 / span, 1 / p - 1 / span, 2 / p + 1 / span])
    amp = np.array([1e8, 5e7, 2e7, 1e7])
    phase = np.array([0.1, -0.2, 1.3, -3.0])
    k = K0 + np.cos(2 * np.pi * np.outer(x, nu) + phase) @ amp
    series = fit_fourier(x, k, p, span, n_terms=4)
    assert set(series.labels) == {"1/p", "1/L", "1/p-1/L", "2/p+1/L"}
    order = np.argsort(nu)
    np.testing.assert_allclose(series.frequencies, nu[order], rtol=1e-12)
    np.testing.assert_allclose(series.amplitudes, amp[order], rtol=1e-9)
    np.testing.assert_allclose(series.phases, phase[order], atol=1e-9)


def test_rectangular_pulse_train_coefficients():
    # Tooth-pair switching: k2 (two pairs) for a fraction D of each pitch, k1 otherwise,
    # centred on x = 0, sampled at N points per pitch (K = 2921 "on" samples, D = K/N).
    n_per, n_on = 4000, 2921
    duty = n_on / n_per
    k1, k2 = 0.9e9, 1.5e9
    j = np.arange(n_per)
    centred = np.minimum(j, n_per - j)  # periodic distance from x = 0 in samples
    k = np.where(centred <= (n_on - 1) // 2, k2, k1)
    x = j * (P_PITCH / n_per)
    series = fit_fourier(x, k, P_PITCH, None, max_pitch_order=10)
    n = np.arange(1, 11)
    continuous = 2 * (k2 - k1) * np.sin(np.pi * n * duty) / (np.pi * n)
    signed = series.amplitudes * np.cos(series.phases)  # phases are 0 or pi
    assert series.k0 == pytest.approx(k1 + (k2 - k1) * duty, rel=1e-12)
    np.testing.assert_allclose(signed, continuous, rtol=1e-4, atol=1e-6 * (k2 - k1))
    # Exact discrete (Dirichlet-kernel) coefficients of the sampled pulse.
    discrete = 2 * (k2 - k1) * np.sin(np.pi * n * duty) / (n_per * np.sin(np.pi * n / n_per))
    np.testing.assert_allclose(signed, discrete, rtol=1e-9, atol=1e-9 * (k2 - k1))
    assert np.all(np.abs(np.sin(series.phases)) < 1.1e-14)  # measured 2.2e-15


def test_residual_target_and_reported_residual():
    n_per, n_on = 1000, 731
    j = np.arange(n_per)
    k = np.where(np.minimum(j, n_per - j) <= n_on // 2, 1.5e9, 0.9e9)
    x = j * (P_PITCH / n_per)
    loose = fit_fourier(x, k, P_PITCH, max_pitch_order=60, rms_target_percent=8.0)
    tight = fit_fourier(x, k, P_PITCH, max_pitch_order=60, rms_target_percent=3.0)
    assert len(tight.labels) > len(loose.labels)
    for series, target in ((loose, 8.0), (tight, 3.0)):
        resid = k - series.evaluate_space(x)
        actual = np.sqrt(np.mean(resid**2)) / series.k0 * 100
        assert series.rms_residual_percent == pytest.approx(actual, rel=1e-9)
        assert series.max_residual_percent == pytest.approx(
            np.max(np.abs(resid)) / series.k0 * 100, rel=1e-9)
        assert actual <= target
    # One term fewer than chosen misses the target (smallest set).
    fewer = fit_fourier(x, k, P_PITCH, max_pitch_order=60, n_terms=len(tight.labels) - 1)
    assert fewer.rms_residual_percent > 3.0
    with pytest.raises(ValueError, match="rms_target_percent"):
        fit_fourier(x, k, P_PITCH, max_pitch_order=3, rms_target_percent=0.01)


def test_evaluate_time_matches_space():
    x = _grid(L_SUPPORT, 600)
    series = fit_fourier(x, _synthetic(x, TERMS), P_PITCH, L_SUPPORT)
    speed = 30 / 3.6
    t = np.linspace(0.0, 0.5, 777)
    np.testing.assert_allclose(series.evaluate_time(t, speed), series.evaluate_space(speed * t),
                               rtol=1e-12)
    np.testing.assert_allclose(series.evaluate_time(t, speed, x0=0.25),
                               series.evaluate_space(0.25 + speed * t), rtol=1e-12)
    f = series.time_frequencies(speed)
    i = series.labels.index("1/p")
    assert f[i] == pytest.approx(speed / P_PITCH)  # mesh frequency 83.3 Hz
    assert f[series.labels.index("1/L")] == pytest.approx(speed / L_SUPPORT)  # 13.9 Hz


def test_end_point_included_and_multiple_periods():
    x_end = np.linspace(0.0, L_SUPPORT, 601)  # includes x = L; the last sample is dropped
    s_end = fit_fourier(x_end, _synthetic(x_end, TERMS), P_PITCH, L_SUPPORT)
    assert s_end.n_samples == 600
    x_two = _grid(L_SUPPORT, 300, periods=2)
    s_two = fit_fourier(x_two, _synthetic(x_two, TERMS), P_PITCH, L_SUPPORT, n_terms=6)
    assert dict(zip(s_two.labels, s_two.amplitudes, strict=True))["1/p"] == pytest.approx(
        1.5e8, rel=1e-9)


def test_to_dataframe_units_and_sum():
    x = _grid(L_SUPPORT, 600)
    series = fit_fourier(x, _synthetic(x, TERMS), P_PITCH, L_SUPPORT, n_terms=6)
    df = series.to_dataframe()
    assert list(df.columns) == ["label", "pitch_order_n", "support_order_m",
                                "frequency_1_per_m", "amplitude_N_per_m", "phase_rad"]
    assert df.loc[0, "label"] == "k0" and df.loc[0, "amplitude_N_per_m"] == series.k0
    xq = np.array([0.0123, 0.3, 0.577])
    total = np.cos(2 * np.pi * np.outer(xq, df["frequency_1_per_m"]) + df["phase_rad"].to_numpy())
    np.testing.assert_allclose(total @ df["amplitude_N_per_m"].to_numpy(),
                               series.evaluate_space(xq), rtol=1e-12)
    assert df.attrs["pitch_m"] == P_PITCH and df.attrs["support_spacing_m"] == L_SUPPORT
    assert "rms_residual_percent_of_k0" in df.attrs
    assert len(series.to_dataframe(include_mean=False)) == 6


@pytest.mark.parametrize(
    ("make", "word"),
    [
        (lambda x, k: (x[:-50], k[:-50], {}), "whole number"),
        (lambda x, k: (np.r_[x[:10], x[10:] + 1e-4], k, {}), "uniform"),
        (lambda x, k: (x, np.where(x > 0.3, np.nan, k), {}), "non-finite"),
        (lambda x, k: (x[::40], k[::40], {}), "Nyquist"),
        (lambda x, k: (x[:3], k[:3], {}), "at least 4"),
        (lambda x, k: (x, k, {"n_terms": 0}), "n_terms"),
        (lambda x, k: (x, k, {"n_terms": 99}), "n_terms"),
        (lambda x, k: (x, k, {"n_terms": 3, "rms_target_percent": 1.0}), "at most one"),
        (lambda x, k: (x, k, {"rms_target_percent": -1.0}), "rms_target_percent"),
        (lambda x, k: (x, k, {"max_pitch_order": -1}), "max_pitch_order"),
        (lambda x, k: (x, k[:-1], {}), "shape"),
    ],
)
def test_bad_inputs_raise(make, word):
    x = _grid(L_SUPPORT, 600)
    xs, ks, kwargs = make(x, _synthetic(x, TERMS))
    with pytest.raises(ValueError, match=word):
        fit_fourier(xs, ks, P_PITCH, L_SUPPORT, **kwargs)


def test_bad_lengths_and_partial_period_warning():
    x = _grid(L_SUPPORT, 600)
    k = _synthetic(x, TERMS)
    with pytest.raises(ValueError, match="pitch"):
        fit_fourier(x, k, -0.1, L_SUPPORT)
    with pytest.raises(ValueError, match="support_spacing"):
        fit_fourier(x, k, P_PITCH, 0.0)
    with pytest.warns(UserWarning, match="whole number"):
        fit_fourier(x[:-50], k[:-50], P_PITCH, L_SUPPORT, allow_partial_period=True)
    series = fit_fourier(x, k, P_PITCH, L_SUPPORT)
    with pytest.raises(ValueError, match="speed"):
        series.evaluate_time([0.0], np.nan)



def test_periodic_samples_by_fft_equal_the_sum_of_cosines():
    """The grid samples by one inverse FFT against the plain sum of the synthetic terms
    (_synthetic: K0 + sum A cos(2 pi nu x + phi)) and against evaluate_space for the general
    spacing (P = 13 p = 2 L); a series off the harmonics of its period is summed directly; the
    loop's table and its interpolation error from them."""
    import dataclasses

    from rackdyn.rom.contact.mesh_force import tabulate_stiffness

    x = _grid(L_SUPPORT, 600)
    series = fit_fourier(x, _synthetic(x, TERMS), P_PITCH, L_SUPPORT)
    grid = _grid(series.period, 4096)
    err = np.max(np.abs(series.periodic_samples(4096) - _synthetic(grid, TERMS)))
    assert err < 1.2e-5  # N/m, measured 2.4e-6 (2e-15 of K0: round-off of the fit and the sums)
    p, span = 0.1, 0.65
    xg = _grid(1.3, 1300)
    nu = np.array([1 / p, 1 / span, 1 / p - 1 / span])
    k = K0 + np.cos(2 * np.pi * np.outer(xg, nu) + np.array([0.1, -0.2, 1.3])) @ [1e8, 5e7, 2e7]
    general = fit_fourier(xg, k, p, span, n_terms=3)
    np.testing.assert_allclose(general.periodic_samples(2600),
                               general.evaluate_space(_grid(1.3, 2600)), rtol=1e-14)
    off = dataclasses.replace(series, frequencies=series.frequencies * 1.01)
    np.testing.assert_array_equal(off.periodic_samples(512), off.evaluate_space(
        np.arange(512) * (off.period / 512)))
    n = 1024
    table = tabulate_stiffness(series, points=n)
    assert table.values.size == n + 2 and table.values[n] == table.values[0]
    np.testing.assert_allclose(table.values[:n], _synthetic(_grid(series.period, n), TERMS),
                               rtol=1e-14)
    fine = _synthetic(_grid(series.period, 2 * n), TERMS)
    chord = np.max(np.abs(0.5 * (fine[0::2] + np.roll(fine[0::2], -1)) - fine[1::2]))
    assert table.max_error == pytest.approx(chord, rel=1e-6)
