"""The lumped track's own time step (``[operation] lumped_time_step_s``) against its
stability limit and against the reference loop (docs/theory/dynamics.md, "A time step per
track model"; docs/performance.md).

The lumped track's explicit step is bounded by the vehicle on its Hertz springs and the
creep-force states (rackdyn.rom.dynamics.integrator.stability_limit): 1.86e-4 s at the
steepest, slowest point of the default sweeps (250 permille, 10 km/h) and 2.11e-4 s at
50 permille, 15 km/h; 1.36e-4 s when the speed varies (a coast or a stop: the creep states at
standstill). The default lumped step, 1.6e-4 s (86 % of the smallest constant-speed limit, no
warning), costs 0.0071 instead of 0.0101 s of time loop per simulated second at 1e-4 s (in
process, 20 s simulated, load 4.5 on the shared 2-core machine), and 2.7 times fewer steps than
the flexible track's 6e-5 s the lumped track took before it had its own step.

Reference: today's loop at dt = 1e-4 s, recording every 2e-4 s. The default output interval
(2e-4 s, rounded to whole steps) records every step of 1.6e-4 s (6.25 kHz): decimating its
output to 3.2e-4 s instead aliases the content above 1.56 kHz into the 250-1000 Hz bands
(measured +4 to +11 % there). Checked: the RMS about the mean of every channel within 0.5 %,
and the amplitude of each octave band from 2 Hz to 1 kHz (Parseval sums of the one-sided
spectrum) of the mesh force, a wheel's vertical and lateral forces and the transmission error.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.stiffness.fourier import fit_fourier

#: The reference loop: the lumped track at 1e-4 s.
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)
#: The default case on the lumped track: its own step and output interval.
DEFAULT = default_case().replace("track", model="lumped")

#: Octave band edges [Hz], 2 Hz to 1 kHz.
EDGES = np.array([2.0, 4.0, 8.0, 16.0, 31.5, 63.0, 125.0, 250.0, 500.0, 1000.0])

CHANNELS = ("mesh_force_1_N", "wheel_vertical_force_1_left_N",
            "wheel_lateral_force_1_left_N", "transmission_error_1_m")


def _series():
    """Support-modulated stiffness k0 (1 + 0.15 cos 2 pi x/p)(1 + 0.05 cos 2 pi x/L) [N/m]
    (the dynamics benchmark's synthetic series)."""
    x = np.arange(0.0, 0.6, 0.6 / 1200)
    k = 1.0e9 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
    return fit_fourier(x, k, 0.1, 0.6)


def band_amplitudes(time: np.ndarray, values: np.ndarray, edges=EDGES) -> np.ndarray:
    """RMS amplitude [unit of values] of each band [edges[i], edges[i+1]) Hz of the signal
    about its mean: the square root of the band's sum of the one-sided power spectrum
    (Parseval: the sum over all bands is the variance)."""
    x = np.asarray(values, float) - np.mean(values)
    f = np.fft.rfftfreq(x.size, time[1] - time[0])
    power = 2.0 * np.abs(np.fft.rfft(x)) ** 2 / x.size**2
    return np.sqrt([power[(f >= lo) & (f < hi)].sum() for lo, hi in zip(edges[:-1], edges[1:],
                                                                          strict=True)])


def test_band_amplitudes_of_two_sines():
    """The band measure against a closed form: sines of amplitudes 3 and 4 at 10 and 300 Hz
    have band RMS 3/sqrt(2) and 4/sqrt(2) in their bands and nothing elsewhere."""
    t = np.arange(0.0, 2.0, 1.0 / 5000.0)
    x = 7.0 + 3.0 * np.sin(2 * np.pi * 10.0 * t) + 4.0 * np.cos(2 * np.pi * 300.0 * t)
    got = band_amplitudes(t, x)
    want = np.zeros(EDGES.size - 1)
    want[2], want[7] = 3.0 / np.sqrt(2.0), 4.0 / np.sqrt(2.0)
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_each_track_model_takes_its_own_step_and_a_refusal_names_its_key():
    """The lumped track runs at ``lumped_time_step_s``, the flexible at ``time_step_s``; the
    default lumped step is below 90 % of the limit at the default sweeps' stiffest corner
    (250 permille, 10 km/h: no warning). A stop (its limit standing still is lower: 1.36e-4
    s measured) takes ``lumped_variable_speed_time_step_s`` and runs at the defaults without
    a warning; set above that limit it is refused with its key, and a constant-speed step
    below it is kept (the smaller of the two)."""
    from rackdyn.rom.dynamics.simulate import prepare

    flexible = default_case()
    assert flexible.time_step == flexible.operation.time_step
    assert DEFAULT.time_step == DEFAULT.operation.lumped_time_step
    assert DEFAULT.time_step > 2.0 * flexible.time_step  # the point of a step of its own
    op = DEFAULT.operation
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prep = prepare(DEFAULT, 1e9, [max(op.grade_sweep)], [min(op.speed_sweep)],
                       duration=0.01)
    assert prep.time_step == DEFAULT.time_step
    assert prep.time_step < 0.9 * prep.limits[0].time_step  # measured 1.86e-4 s
    assert prep.record_every == 1  # 2e-4 s rounded to whole steps of 1.6e-4 s: every step
    stop = DEFAULT.replace("braking", event="emergency_stop")
    assert stop.time_step == op.lumped_variable_speed_time_step < op.lumped_time_step
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 1.2e-4 s is below 90 % of the standstill limit
        run = prepare(stop, 1e9, [0.1], [30 / 3.6], duration=0.01)
    assert run.time_step == op.lumped_variable_speed_time_step
    assert run.limits[0].time_step < op.lumped_time_step  # 1.6e-4 s would be refused
    assert "standing still" in run.limits[0].describe()
    with pytest.raises(ValueError, match=r"\[operation\] lumped_variable_speed_time_step_s="
                       r"0.00015 s is not allowed.*allowed: \[operation\] "
                       r"lumped_variable_speed_time_step_s <= 0.0001"):
        prepare(stop.replace("operation", lumped_variable_speed_time_step=1.5e-4), 1e9, [0.1],
                [30 / 3.6], duration=0.01)
    fine = stop.replace("operation", lumped_time_step=1e-4)  # the smaller of the two
    assert prepare(fine, 1e9, [0.1], [30 / 3.6], duration=0.01).time_step == 1e-4
    assert fine.time_step_key == "[operation] lumped_time_step_s"
    assert default_case().replace("braking", event="emergency_stop").time_step == (
        flexible.operation.time_step)  # the flexible track's step holds standing still


@pytest.mark.slow
@pytest.mark.parametrize("grade, speed_kmh, rms_tol, band_tol", [
    (0.10, 30.0, 1.2e-3, 0.05),   # measured 2.3e-4 (transmission error), bands 2.6e-2
    (0.25, 10.0, 6.0e-4, 0.05),   # measured 1.2e-4, bands 1.2e-2
])
def test_the_default_lumped_step_keeps_the_rms_and_the_spectra(grade, speed_kmh, rms_tol,
                                                                band_tol):
    series, speed = _series(), speed_kmh / 3.6
    ref = simulate(CASE, series, grade, speed, duration=20.0, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 1.6e-4 s is below 90 % of the limit: no warning
        big = simulate(DEFAULT, series, grade, speed, duration=20.0, progress=False)
    assert big.metadata["time_step_s"] == DEFAULT.operation.lumped_time_step
    assert big.metadata["output_interval_s"] == big.metadata["time_step_s"]  # every step
    assert big.metadata["stability_limit_s"] > big.metadata["time_step_s"] / 0.9
    assert big.names == ref.names
    rms_ref, rms = ref.statistics[1], big.statistics[1]
    # channels that move: a constant channel (the reference speed of a steady run) has an
    # RMS of round-off only (8.9e-16 m/s at 2.8 m/s), not a signal to compare
    moving = rms_ref > 1e-12 * np.abs(ref.statistics[0])
    rel = np.abs(rms[moving] / rms_ref[moving] - 1.0)
    assert rel.max() < rms_tol  # and below the 0.5 % a remedy may change the RMS by
    for name in CHANNELS:
        i = ref.names.index(name)
        a_ref = band_amplitudes(ref.time, ref.record[i])
        a = band_amplitudes(big.time, big.record[i])
        live = a_ref > 1e-6 * a_ref.max()
        assert np.max(np.abs(a[live] / a_ref[live] - 1.0)) < band_tol, name
