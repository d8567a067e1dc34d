"""Tests of rackdyn.rom.dynamics.compiled_flexible's rail share of the lateral creep force
(:func:`rail_creep_share`): the compiled law against the formula it implements, and what it is
for, a flexible-track run at low speed that grows no wheel-load oscillation (with the share
left out, the lateral creep force is a circulatory pair that feeds the wheel-rail contact
resonance near 640 Hz: docs/theory/flexible_track.md)."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.compiled_flexible import rail_creep_share
from rackdyn.rom.dynamics.simulate import simulate
from scipy import signal

from rackdyn import fit_series, stiffness_curve


def test_rail_creep_share_is_the_contact_spring_times_the_rails_lateral_step():
    k, n0, mu = 1.25e9, 35_000.0, 0.3  # N/m, N, -
    # (N / N_0)^(2/3): 1 at N_0, 4 at 8 N_0 (exact), 0 for a lifted wheel; no creep force:
    # the saturation's tangent is 1
    assert rail_creep_share(k, n0, n0, mu, 0.0, 3e-7, 1e-7) == pytest.approx(k * 2e-7,
                                                                            rel=1e-15)
    assert rail_creep_share(k, 8 * n0, n0, mu, 0.0, 3e-7, 1e-7) == pytest.approx(
        4 * k * 2e-7, rel=1e-14)
    assert rail_creep_share(k, -5.0, n0, mu, 0.0, 3e-7, 1e-7) == 0.0
    # a creep force of 7/8 mu N: the tangent (1 - 7/8)^(2/3) = 1/4 (exact)
    assert rail_creep_share(k, n0, n0, mu, 0.875 * mu * n0, 3e-7, 1e-7) == pytest.approx(
        k * 2e-7 / 4, rel=1e-9)
    # no previous step (the run's first): no share
    assert rail_creep_share(k, n0, n0, mu, 0.0, 3e-7, math.nan) == 0.0


def _band_rms(result, band, variable, seconds=1.0):
    """The largest RMS over the channels of ``variable`` in the band [Hz], per window of
    ``seconds`` [s]."""
    h = result.histories
    t = h["time"].values
    dt = float(t[1] - t[0])
    x = h[variable].values.reshape(t.size, -1)
    sos = signal.butter(4, band, "bandpass", fs=1.0 / dt, output="sos")
    y = signal.sosfiltfilt(sos, x, axis=0)
    win = int(round(seconds / dt))
    n = t.size // win
    return np.sqrt((y[: n * win].reshape(n, win, -1) ** 2).mean(axis=1)).max(axis=1)


@pytest.fixture(scope="module")
def slow_runs():
    """10 s climbs of 250 permille on the flexible track, creep relaxation length 3 mm (the
    circulatory pair grew 1.1 1/s there: 1.4 N at the start, 862 N after 8 s)."""
    case = default_case().replace("track", model="flexible", creep_relaxation_length=0.003)
    series = fit_series(stiffness_curve(case, "analytical", progress=False), case)
    return {kmh: simulate(case, series, grade=0.25, speed=kmh / 3.6, duration=10.0,
                          progress=False) for kmh in (6.0, 12.0)}


def test_no_wheel_load_oscillation_grows_at_low_speed(slow_runs):
    rms = _band_rms(slow_runs[12.0], (500.0, 800.0), "wheel_vertical_force")
    # measured: 1.32-1.42 N in every second (the last / the first 0.985); with the rail's
    # share left out the band grew to 862 N within 8 s
    assert rms[-1] < 1.25 * rms[0]


def test_the_rail_share_is_stable_on_the_light_contact_point(slow_runs):
    # with the rail's velocity in the creepage through the velocity formula the 1-2.4 kHz
    # band of the lateral wheel forces sat at 30-150 N at 4-8 km/h (a bounded numerical limit
    # cycle); as a displacement increment it stays at most 0.18 N (measured)
    rms = _band_rms(slow_runs[6.0], (1000.0, 2400.0), "wheel_lateral_force")
    assert rms.max() < 0.9
