"""Tests of rackdyn.rom.analysis (statistics, spectra, ride comfort, running safety) against
hand calculations on synthetic signals."""

import numpy as np
import pytest
from rackdyn.rom.analysis import ride_comfort, running_safety, spectra, statistics

DT = 1.0e-3  # s
DURATION = 20.0  # s -> line spacing 0.05 Hz; every test frequency below falls on a line
T = np.arange(int(round(DURATION / DT))) * DT


def hand_correction_factor(f, direction):
    """Sperling's F(f), written out band by band from docs/theory/indices.md."""
    if direction == "vertical":
        if 0.5 <= f < 5.9:
            return 0.325 * f**2
        if 5.9 <= f < 20.0:
            return 400.0 / f**2
        return 1.0
    if 0.5 <= f < 5.4:
        return 0.8 * f**2
    if 5.4 <= f < 26.0:
        return 650.0 / f**2
    return 1.0


def hand_filter_gain(f, direction):
    """|B(j f)| from the rational form 0.588 (0.25 p² + sqrt(1.911) p) / (0.0368 p³ + ...)."""
    p = 1j * f
    h = (
        0.588
        * (0.25 * p**2 + np.sqrt(1.911) * p)
        / (0.0368 * p**3 + 0.277 * p**2 + 1.563 * p + 1.0)
    )
    return abs(h) * (1.25 if direction == "lateral" else 1.0)


# ------------------------------------------------------------------------------------------
# RMS and spectra
# ------------------------------------------------------------------------------------------
def test_rms_about_mean_of_sine_plus_offset():
    a, offset = 3.0, 7.0
    x = np.stack(
        [offset + a * np.sin(2 * np.pi * 2.0 * T), -offset + 2 * a * np.cos(2 * np.pi * T)]
    )
    rms = statistics.rms_about_mean(x)
    assert rms.shape == (2,)
    np.testing.assert_allclose(rms, [a / np.sqrt(2), 2 * a / np.sqrt(2)], rtol=1e-12)



def test_mean_and_rms_about_mean_of_sine_plus_offset():
    """Whole periods: the mean is the offset and the RMS a / sqrt(2), along either axis."""
    a, offset = 3.0, 7.0
    x = np.stack([offset + a * np.sin(2 * np.pi * 2.0 * T),
                  -offset + 2 * a * np.cos(2 * np.pi * T)])
    mean, rms = statistics.mean_and_rms_about_mean(x)
    np.testing.assert_allclose(mean, [offset, -offset], rtol=1e-12)
    np.testing.assert_allclose(rms, [a / np.sqrt(2), 2 * a / np.sqrt(2)], rtol=1e-12)
    mean_t, rms_t = statistics.mean_and_rms_about_mean(x.T, axis=0)
    np.testing.assert_allclose(mean_t, mean, rtol=1e-12)
    np.testing.assert_allclose(rms_t, rms, rtol=1e-12)
    m1, r1 = statistics.mean_and_rms_about_mean(x[0])
    assert np.ndim(m1) == 0 and np.ndim(r1) == 0
    assert m1 == pytest.approx(offset, rel=1e-12) and r1 == pytest.approx(a / np.sqrt(2), rel=1e-12)
    with pytest.raises(ValueError, match="x"):
        statistics.mean_and_rms_about_mean([1.0, np.nan])

def test_combined_mean_and_rms_of_two_constant_parts():
    """Two constant parts, n_a samples of A and n_b of B: mean (n_a A + n_b B) / n and RMS
    about it |A - B| sqrt(n_a n_b) / n (closed form)."""
    n, mean, rms = statistics.combine_mean_and_rms(3, 2.0, 0.0, 5, -6.0, 0.0)
    assert n == 8
    assert mean == pytest.approx((3 * 2.0 + 5 * -6.0) / 8, rel=1e-15)
    assert rms == pytest.approx(8.0 * np.sqrt(15.0) / 8, rel=1e-15)
    # one empty part leaves the other's values
    assert statistics.combine_mean_and_rms(0, 0.0, 0.0, 4, 1.5, 0.25)[1:] == (1.5, 0.25)
    with pytest.raises(ValueError, match="count"):
        statistics.combine_mean_and_rms(0, 0.0, 0.0, 0, 1.0, 0.0)


def test_parts_joined_in_order_give_the_whole_records_mean_and_rms():
    """A record with a large mean, split into unequal parts joined one after the other (as a
    run's chunks): the two-pass values of the whole record to round-off of the signal's size
    (measured: the mean exact, the RMS 4.5e-18 of sqrt(mean^2 + RMS^2))."""
    rng = np.random.default_rng(7)
    x = 5e4 + 1e3 * np.sin(np.linspace(0.0, 60.0, 20001)) + rng.normal(0.0, 10.0, 20001)
    mean_ref, rms_ref = statistics.mean_and_rms_about_mean(x)
    cuts = np.r_[0, np.sort(rng.choice(np.arange(1, x.size), 9, replace=False)), x.size]
    n, mean, rms = 0, 0.0, 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        m_c, r_c = statistics.mean_and_rms_about_mean(x[a:b])
        n, mean, rms = statistics.combine_mean_and_rms(n, mean, rms, b - a, m_c, r_c)
    assert n == x.size
    scale = np.hypot(mean_ref, rms_ref)
    assert abs(mean - mean_ref) <= 2.5e-17 * scale
    assert abs(rms - rms_ref) <= 2.5e-17 * scale


def test_amplitude_spectrum_reads_line_amplitude_and_drops_mean():
    x = 5.0 + 0.7 * np.cos(2 * np.pi * 12.0 * T) + 0.2 * np.sin(2 * np.pi * 30.0 * T)
    freq, amp = spectra.amplitude_spectrum(x, DT)
    np.testing.assert_allclose(freq[1], 1.0 / DURATION)
    assert amp[np.argmin(abs(freq - 12.0))] == pytest.approx(0.7, rel=1e-9)
    assert amp[np.argmin(abs(freq - 30.0))] == pytest.approx(0.2, rel=1e-9)
    assert amp[0] == pytest.approx(0.0, abs=1e-9)


def test_amplitude_spectrum_hann_keeps_peak_amplitude():
    x = 0.7 * np.cos(2 * np.pi * 12.0 * T)
    freq, amp = spectra.amplitude_spectrum(x, DT, window="hann")
    i = np.argmin(abs(freq - 12.0))
    np.testing.assert_allclose(amp[i - 1 : i + 2], [0.35, 0.7, 0.35], rtol=1e-9)


# ------------------------------------------------------------------------------------------
# Sperling
# ------------------------------------------------------------------------------------------
BAND_CASES = [
    ("vertical", 2.0),  # 0.325 f² branch
    ("vertical", 10.0),  # 400 / f² branch
    ("vertical", 25.0),  # F = 1 branch
    ("lateral", 3.0),  # 0.8 f² branch
    ("lateral", 12.0),  # 650 / f² branch
    ("lateral", 28.0),  # F = 1 branch
]


@pytest.mark.parametrize(("direction", "f"), BAND_CASES)
def test_sperling_spectral_method_matches_hand_formula(direction, f):
    a = 0.25  # m/s²
    acc = 9.81 + a * np.cos(2 * np.pi * f * T)  # the constant (gravity) part must not count
    a_cm = 100.0 * a
    expected = 0.896 * (a_cm**3 * hand_correction_factor(f, direction) / f) ** 0.1
    got = ride_comfort.sperling_index(acc, DT, direction=direction, method="spectral")
    assert got == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(("direction", "f"), BAND_CASES)
def test_sperling_filter_method_matches_hand_formula(direction, f):
    a = 0.25  # m/s²
    acc = a * np.sin(2 * np.pi * f * T)
    gain = hand_filter_gain(f, direction)
    expected = (100.0 * a * gain) ** 0.3  # peak amplitude in cm/s² times B, to the 0.3
    got = ride_comfort.sperling_index(acc, DT, direction=direction, method="filter")
    assert got == pytest.approx(expected, rel=1e-9)
    # the same number written with the RMS of the weighted acceleration, a_w = a B / sqrt(2)
    assert got == pytest.approx(4.42 * (a * gain / np.sqrt(2)) ** 0.3, rel=1e-3)


@pytest.mark.parametrize("direction", ["vertical", "lateral"])
@pytest.mark.parametrize("f", [1.0, 2.0, 4.0, 6.0, 8.0, 10.0])
def test_sperling_methods_agree_for_a_sinusoid_within_3_percent(direction, f):
    acc = 0.4 * np.cos(2 * np.pi * f * T)
    w_spec = ride_comfort.sperling_index(acc, DT, direction, "spectral")
    w_filt = ride_comfort.sperling_index(acc, DT, direction, "filter")
    assert w_filt == pytest.approx(w_spec, rel=0.03)


def test_sperling_hann_window_overestimates_by_the_sidelobe_cubes():
    acc = 0.3 * np.cos(2 * np.pi * 8.0 * T)
    w_box = ride_comfort.sperling_index(acc, DT, window="boxcar")
    w_hann = ride_comfort.sperling_index(acc, DT, window="hann")
    # lines a, a/2, a/2 with nearly equal F/f: sum of cubes grows by 1 + 2/8
    assert w_hann / w_box == pytest.approx(1.25**0.1, rel=2.4e-5)  # measured 4.7e-6


def test_sperling_ignores_lines_below_half_a_hertz_and_is_batched():
    slow = 0.5 * np.cos(2 * np.pi * 0.3 * T)
    fast = 0.2 * np.cos(2 * np.pi * 4.0 * T)
    acc = np.stack([slow, slow + fast])
    for method in ("spectral", "filter"):
        w = ride_comfort.sperling_index(acc, DT, method=method)
        assert w.shape == (2,)
        # round-off (~1e-16 m/s²) to the power 0.3 leaves ~1e-4: far below any real index
        assert w[0] == pytest.approx(0.0, abs=2.4e-4)  # measured 4.8e-5
        assert w[1] == pytest.approx(ride_comfort.sperling_index(fast, DT, method=method), rel=1e-9)


# ------------------------------------------------------------------------------------------
# mesh-peak table
# ------------------------------------------------------------------------------------------
F_MESH, F_SUPPORT = 83.3, 13.9  # Hz, 30 km/h with p = 0.1 m and L = 0.6 m


def mesh_force(modulation_depth, seed=1):
    t = np.arange(int(10.0 / DT)) * DT  # 10 s -> 0.1 Hz lines: 83.3, 69.4, 97.2 on lines
    rng = np.random.default_rng(seed)
    carrier = (1.0 + modulation_depth * np.cos(2 * np.pi * F_SUPPORT * t)) * np.cos(
        2 * np.pi * F_MESH * t
    )
    harmonic = 0.3 * np.cos(2 * np.pi * 2 * F_MESH * t)
    return 1.0e3 * (6.0 + carrier + harmonic + 0.5 * rng.standard_normal(t.size))  # N


def test_sidebands_found_on_amplitude_modulated_signal():
    freq, amp = spectra.amplitude_spectrum(mesh_force(0.4), DT)
    table = spectra.find_mesh_peaks(
        freq, amp, F_MESH, F_SUPPORT, n_sidebands=2, n_harmonics=2, units="N"
    ).set_index("label")
    found = table["found"]
    assert found["f_m"] and found["f_m-f_r"] and found["f_m+f_r"] and found["2f_m"]
    # a single-tone modulation has no second-order sidebands
    assert not found["f_m-2f_r"] and not found["f_m+2f_r"]
    np.testing.assert_allclose(table.loc["f_m", "amplitude"], 1.0e3, rtol=0.022)  # 4.4e-3
    np.testing.assert_allclose(table.loc[["f_m-f_r", "f_m+f_r"], "amplitude"], 200.0, rtol=0.1)
    np.testing.assert_allclose(table.loc["f_m+f_r", "found_frequency_Hz"], 97.2, atol=1e-9)
    np.testing.assert_allclose(table.loc["f_m-f_r", "nominal_frequency_Hz"], 69.4)
    assert (table["amplitude_units"] == "N").all()
    assert np.isnan(table.loc["f_m-2f_r", "found_frequency_Hz"])


def test_sidebands_not_found_without_modulation():
    freq, amp = spectra.amplitude_spectrum(mesh_force(0.0), DT)
    table = spectra.find_mesh_peaks(freq, amp, F_MESH, F_SUPPORT, n_support_harmonics=1)
    table = table.set_index("label")
    assert table.loc["f_m", "found"]
    sidebands = table[table["kind"] == "sideband"]
    assert len(sidebands) == 4 and not sidebands["found"].any()
    assert not table.loc["f_r", "found"]


# ------------------------------------------------------------------------------------------
# running safety
# ------------------------------------------------------------------------------------------
def test_derailment_coefficient_of_synthetic_forces():
    q = 10.0e3 + 5.0e3 * np.sin(2 * np.pi * 1.0 * T)  # N
    p = np.full_like(q, 50.0e3)  # N
    qp = running_safety.derailment_coefficient(q, p)
    np.testing.assert_allclose(qp, q / 50.0e3)
    assert running_safety.max_derailment_coefficient(q, p) == pytest.approx(0.3, rel=1e-6)
    # signed versus absolute
    assert running_safety.derailment_coefficient(-q, p, absolute=False)[0] == pytest.approx(-0.2)


def test_derailment_coefficient_unloaded_wheel_and_running_mean():
    q = np.array([[10.0, 20.0, 30.0, 40.0, 90.0, 10.0], [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]])
    p = np.array([[100.0, 100.0, 100.0, 100.0, 0.0, 100.0], [50.0] * 6])
    qp = running_safety.derailment_coefficient(q, p)
    assert np.isnan(qp[0, 4])  # P = 0: unloaded, no Q/P
    np.testing.assert_allclose(running_safety.max_derailment_coefficient(q, p), [0.4, 0.1])
    # 2-sample sliding mean of row 0: 0.15, 0.25, 0.35, NaN, NaN -> max 0.35
    np.testing.assert_allclose(running_safety.max_derailment_coefficient(q, p, n_window=2),
                               [0.35, 0.1])
    assert statistics.samples_for_distance(2.0, 30.0 / 3.6, 1.0e-4) == 2400


def test_wheel_load_reduction_rates():
    p_static = 35.0e3
    p = p_static * (1.0 - 0.4 * np.sin(2 * np.pi * 2.0 * T))
    rate = running_safety.wheel_load_reduction_rate(p, p_static)
    assert rate.max() == pytest.approx(0.4, rel=1e-6)
    assert rate.min() == pytest.approx(-0.4, rel=1e-6)
    # default: referenced to the wheel's own mean in the record (here 35 kN + 5 kN offset)
    rate = running_safety.wheel_load_reduction_rate(p + 5e3)
    assert rate.max() == pytest.approx(0.4 * 35 / 40, rel=1e-3)


def test_nadal_limit_of_a_70_degree_flange():
    """Hand values: (tan 70 deg - 0.3) / (1 + 0.3 tan 70 deg) = 1.3416; mu = 0 gives tan."""
    assert running_safety.nadal_limit(np.radians(70.0), 0.3) == pytest.approx(1.3416, abs=1e-4)
    t = np.tan(np.radians(60.0))
    assert running_safety.nadal_limit(np.radians(60.0), 0.3) == pytest.approx(
        (t - 0.3) / (1 + 0.3 * t))
    assert running_safety.nadal_limit(np.radians(60.0), 0.0) == pytest.approx(t)


def test_wheelset_lateral_force():
    q_left = 3.0e3 + 1.0e3 * np.cos(2 * np.pi * T)
    q_right = -1.0e3 + 1.0e3 * np.cos(2 * np.pi * T)
    np.testing.assert_allclose(
        running_safety.wheelset_lateral_force(q_left, q_right),
        2.0e3 + 2.0e3 * np.cos(2 * np.pi * T),
    )
    assert running_safety.max_wheelset_lateral_force(q_left, q_right) == pytest.approx(4.0e3)


def test_axle_load_transfer_of_constant_loads():
    lead = np.full(5, 90.0e3)
    trail = np.full(5, 110.0e3)
    result = running_safety.axle_load_transfer(lead, trail, 100.0e3)
    np.testing.assert_allclose(result.difference, -20.0e3)
    np.testing.assert_allclose(result.percent_of_static, -20.0)


# ------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------
def test_nan_in_acceleration_is_rejected():
    acc = np.cos(2 * np.pi * 4.0 * T)
    acc[10] = np.nan
    with pytest.raises(ValueError, match="acc"):
        ride_comfort.sperling_index(acc, DT)


def test_mismatched_shapes_are_rejected():
    with pytest.raises(ValueError, match="lateral_force"):
        running_safety.derailment_coefficient(np.ones(5), np.ones(4))
    with pytest.raises(ValueError, match="leading_loads"):
        running_safety.axle_load_transfer(np.ones(5), np.ones(4), 1.0)
    with pytest.raises(ValueError, match="freq"):
        spectra.find_mesh_peaks(np.arange(10.0), np.ones(9), F_MESH, F_SUPPORT)


@pytest.mark.parametrize("dt", [-1.0e-3, 0.0, np.nan])
def test_non_positive_dt_is_rejected(dt):
    with pytest.raises(ValueError, match="dt"):
        ride_comfort.sperling_index(np.cos(T), dt)
    with pytest.raises(ValueError, match="dt"):
        spectra.amplitude_spectrum(np.cos(T), dt)


def test_unknown_direction_method_and_window_are_rejected():
    acc = np.cos(2 * np.pi * 4.0 * T)
    with pytest.raises(ValueError, match="direction.*'longitudinal'"):
        ride_comfort.sperling_index(acc, DT, direction="longitudinal")
    with pytest.raises(ValueError, match="method.*'iso'"):
        ride_comfort.sperling_index(acc, DT, method="iso")
    with pytest.raises(ValueError, match="window"):
        ride_comfort.sperling_index(acc, DT, window="no-such-window")


def test_non_positive_static_loads_are_rejected():
    with pytest.raises(ValueError, match="mean_load"):
        running_safety.wheel_load_reduction_rate(np.ones(3), 0.0)
    with pytest.raises(ValueError, match="mean_load"):
        running_safety.wheel_load_reduction_rate(-np.ones(3))
    with pytest.raises(ValueError, match="static_wheelset_load"):
        running_safety.axle_load_transfer(np.ones(3), np.ones(3), -1.0)


def test_sperling_correction_factor_either_side_of_its_breaks():
    """Sperling's F(f) (the study's brief, section 5) by hand just either side of each break:
    vertical 0.325 f^2 to 5.9 Hz, 400 / f^2 to 20 Hz, then 1; lateral 0.8 f^2 to 5.4 Hz,
    650 / f^2 to 26 Hz, then 1."""
    f = np.array([5.6, 6.2, 19.0, 21.0])
    np.testing.assert_allclose(ride_comfort.sperling_correction_factor(f, "vertical"),
                               [0.325 * 5.6**2, 400 / 6.2**2, 400 / 19.0**2, 1.0], rtol=1e-15)
    f = np.array([5.2, 5.7, 25.0, 27.0])
    np.testing.assert_allclose(ride_comfort.sperling_correction_factor(f, "lateral"),
                               [0.8 * 5.2**2, 650 / 5.7**2, 650 / 25.0**2, 1.0], rtol=1e-15)


def test_sperling_band_is_half_a_hertz_to_thirty():
    """A single line just inside each edge of the 0.5-30 Hz band counts by hand,
    W = 0.896 (A^3 F / f)^(1/10) with A in cm/s^2; just outside it does not."""
    t = np.arange(int(20.0 / DT)) * DT  # 20 s: 0.05 Hz lines, 0.55 and 29.5 Hz on them
    for f, factor in ((0.55, 0.325 * 0.55**2), (29.5, 1.0)):
        w = ride_comfort.sperling_index(0.3 * np.cos(2 * np.pi * f * t), DT)
        assert w == pytest.approx(0.896 * (30.0**3 * factor / f) ** 0.1, rel=1e-13)  # exact
    # outside: round-off to the power 0.3 only (measured 1.9e-4 at 30.5 Hz, 4.1e-5 at 0.45)
    assert ride_comfort.sperling_index(0.3 * np.cos(2 * np.pi * 30.5 * t), DT) < 9.5e-4
    assert ride_comfort.sperling_index(0.3 * np.cos(2 * np.pi * 0.45 * t), DT) < 2e-4
