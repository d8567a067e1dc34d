"""Convergence of the flexible default (``[track] model = "flexible"`` at its step 6e-5 s): the
time step alone halved, and the window alone lengthened.

Runs: the default case, the support-modulated mesh stiffness of the dynamics benchmark
(k0 = 8e8 N/m, 15 % at 1/p, 5 % at 1/L), FRA class 5 rough track, records in double
precision at the same times (every 2.4e-4 s) so that only the named input changes.
"""

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.stiffness.fourier import fit_fourier

CASE = default_case().replace("operation", output_precision="double")
#: (variable, selection) of the channels compared
COLUMNS = [("mesh_force", {"pinion": 1}), ("mesh_force", {"pinion": 2}),
           ("pinion_angular_acceleration", {"pinion": 1}),
           ("wheel_vertical_force", {"wheelset": 1, "side": "left"}),
           ("wheel_lateral_force", {"wheelset": 1, "side": "left"}),
           ("car_body_acceleration", {"direction": "vertical", "position": "centre"}),
           ("rail_deflection", {"wheelset": 1, "side": "left"}),
           ("rack_longitudinal_displacement", {"pinion": 1}),
           ("rack_fastener_longitudinal_force", {"pinion": 1})]


def _channel(h, column) -> np.ndarray:
    var, sel = column
    return np.asarray(h[var].sel(sel).values)


def _rms(h) -> np.ndarray:
    return np.array([_channel(h, c).std() for c in COLUMNS])


def _series():
    x = np.arange(0.0, 0.6, 0.6 / 1200)
    k = 8e8 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
    return fit_fourier(x, k, 0.1, 0.6)


def _histories(case, dt, duration=2.0, speed=None):
    every = int(round(2.4e-4 / dt))
    r = simulate(case, _series(), speed=speed, duration=duration, settling_time=0.24,
                 time_step=dt, output_every=every, progress=False)
    return r.histories


@pytest.mark.slow
def test_halving_the_time_step_converges_at_second_order():
    """The default step 6e-5 s against 3e-5 and 1.5e-5 s, nothing else changed (2 s at
    30 km/h, 100 permille). Zhai's scheme is second order (Zhai 1996): each halving divides
    the change of the histories by about 4 (measured 4.9 for the mesh force and the pinion's
    angular acceleration); the RMS values move by 1.9e-5 at most from 6e-5 to 3e-5 s, the
    lateral wheel force's (first order) by 1.3e-4."""
    assert CASE.track.model == "flexible" and CASE.operation.time_step == 6e-5
    h = {dt: _histories(CASE, dt) for dt in (6e-5, 3e-5, 1.5e-5)}
    assert all(x.sizes["time"] == h[6e-5].sizes["time"] for x in h.values())
    rms = {dt: _rms(x) for dt, x in h.items()}
    change = np.abs(rms[6e-5] / rms[3e-5] - 1.0)
    lateral = COLUMNS.index(("wheel_lateral_force", {"wheelset": 1, "side": "left"}))
    others = np.delete(change, lateral)
    assert others.max() < 9.5e-5, dict(zip(map(str, COLUMNS), change, strict=True))  # 1.9e-5
    # the lateral wheel force converges at first order: the rail's share of the lateral creep
    # force takes the saturation tangent and the load at the step's start
    # (rackdyn.rom.dynamics.compiled_flexible.rail_creep_share); measured 1.28e-4, then
    # 6.4e-5 from 3e-5 to 1.5e-5 s (a ratio of 2.0)
    assert change[lateral] < 6.4e-4
    finer = abs(rms[3e-5][lateral] / rms[1.5e-5][lateral] - 1.0)
    assert 1.5 < change[lateral] / finer < 3.0
    for col, own in ((COLUMNS[0], 0.0084), (COLUMNS[2], 0.013)):  # mesh force 1, pinion 1
        x = {dt: _channel(h[dt], col) for dt in h}
        d1 = np.abs(x[6e-5] - x[3e-5]).max()
        d2 = np.abs(x[3e-5] - x[1.5e-5]).max()
        assert 3.0 < d1 / d2 < 6.5, (col, d1 / d2)  # measured 4.9 (second order: 4)
        # the default step's own error, as the difference to the halved step: measured 0.84 %
        # (mesh force) and 1.3 % (pinion) of the channel's range
        span = x[1.5e-5].max() - x[1.5e-5].min()
        assert d1 / span < 5 * own, (col, d1 / span)


@pytest.mark.slow
def test_doubling_the_window_changes_the_rms_values_little():
    """The track kept beyond the contacts, the default 40 m against 80 m, nothing else changed
    (3 s at the default step): the RMS values move by at most 0.15 % at 10 km/h (the slowest
    sweep speed converges slowest: the mesh frequency, 28 Hz, sits near the sleepers'
    longitudinal resonance on the ballast) and 0.07 % at 30 km/h (measured)."""
    assert CASE.track.track_window_margin == 40.0
    long = CASE.replace("track", track_window_margin=80.0)
    for speed, measured in ((10 / 3.6, 1.5e-3), (30 / 3.6, 7.2e-4)):
        a = _rms(_histories(CASE, 6e-5, 3.0, speed))
        b = _rms(_histories(long, 6e-5, 3.0, speed))
        change = np.abs(a / b - 1.0)
        assert change.max() < 5 * measured, dict(zip(map(str, COLUMNS), change, strict=True))
