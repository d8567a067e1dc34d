"""Point receptance of the flexible track (rackdyn.rom.track.receptance) against the closed forms
of a continuously supported beam and bar, and convergence in element size and window length."""

import math
from dataclasses import replace

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.track.flexible import build_flexible_track, flexible_parameters, window_blocks
from rackdyn.rom.track.receptance import (
    bar_on_foundation_receptance,
    beam_on_foundation_receptance,
    pinned_pinned_frequency,
    point_receptance,
    rack_foundation_stiffness,
    seat_dynamic_stiffness,
    standard_channels,
)

P = flexible_parameters(default_case())
FREQ = np.array([0.0, 5.0, 14.0, 40.0, 83.0, 120.0, 167.0, 200.0, 300.0])


def test_closed_forms_reduce_to_their_static_limits():
    # hand numbers: EI = 3.74e6 N m^2, k = 4.69e7 N/m^2 -> beta = 1.059 1/m, w0 = beta / 2k
    ei, k = 2.059e11 * 1.816e-5, 4.69e7
    beta = (k / (4 * ei)) ** 0.25
    h = beam_on_foundation_receptance(ei, 49.39, k, 0.0)
    assert h.real == pytest.approx(beta / (2 * k), rel=1e-14, abs=0) and abs(h.imag) < 1e-20
    ea, kf = 7.56e8, 2.75e7
    assert bar_on_foundation_receptance(ea, 43.0, kf, 0.0).real == pytest.approx(
        1 / (2 * math.sqrt(ea * kf)), rel=1e-12)
    # the seat column statically: pad, ballast and subgrade in series
    k_seat = 1 / (1 / P.pad_k + 1 / P.ballast_k + 1 / P.subgrade_k)
    assert seat_dynamic_stiffness(P, 0.0).real == pytest.approx(k_seat, rel=1e-12)
    assert pinned_pinned_frequency(ei, 49.39, 0.6) == pytest.approx(1200.6, abs=0.1)


def test_beam_receptance_solves_the_beam_equation():
    """The closed form satisfies EI w'''' + s w = 0 off the load with the decaying roots and
    the jump conditions: check w(0) against a direct numerical solution of the boundary value
    problem on a long beam (a different route: finite differences, 4000 points)."""
    ei, m, k, f = 3.74e6, 49.39, 4.69e7 * (1 + 0.2j), 150.0
    s = k - m * (2 * math.pi * f) ** 2
    n, half = 4001, 40.0
    x = np.linspace(-half, half, n)
    dx = x[1] - x[0]
    a = np.zeros((n, n), dtype=complex)
    for i in range(2, n - 2):
        a[i, i - 2:i + 3] = ei * np.array([1, -4, 6, -4, 1]) / dx**4
        a[i, i] += s
    for i in (0, 1, n - 2, n - 1):
        a[i, i] = 1.0  # far ends held: the response there is ~e^-40 beta
    rhs = np.zeros(n, dtype=complex)
    rhs[n // 2] = 1.0 / dx
    w = np.linalg.solve(a, rhs)
    assert w[n // 2] == pytest.approx(beam_on_foundation_receptance(ei, m, k, f), rel=2e-3)


def test_rail_receptance_follows_the_continuous_beam_below_300_Hz():
    """The discretely supported rail (ballast shear off) against the infinite beam on the
    smeared seat columns: within 5 % over a sleeper and between two, 0-300 Hz (far below the
    pinned-pinned frequency, where the discrete supports matter; measured 4.1 %)."""
    p = replace(P, shear_k=0.0, shear_c=0.0)
    trk = build_flexible_track(p, 16)
    x = 8 * trk.block_length + np.array([0.0, 0.3])
    h = point_receptance(trk, trk.rail_weights(x, np.array([0, 0])), FREQ)
    closed = beam_on_foundation_receptance(p.rail_E * p.rail_Iy, p.rail_mass,
                                           seat_dynamic_stiffness(p, FREQ) / p.bay, FREQ)
    assert np.all(np.abs(np.abs(h) / np.abs(closed)[:, None] - 1) < 0.05)


def test_rack_receptance_follows_the_bar_on_a_foundation():
    """A long rack bar over sleepers (rails decoupled, force at the bar axis, over a sleeper)
    against the infinite bar on the smeared fastener-sleeper-ballast foundation, 0-200 Hz
    (measured 4.9 %)."""
    p = replace(P, segment_bays=100, fast_kx=1e-6, fast_cx=0.0, rack_contact_height=0.0,
                rack_fastener_offset=0.0)
    trk = build_flexible_track(p, 2)
    f = FREQ[FREQ <= 200]
    h = point_receptance(trk, trk.rack_weights(np.array([30.0]), True), f)[:, 0]
    closed = bar_on_foundation_receptance(p.rack_E * p.rack_area, p.rack_mass,
                                          rack_foundation_stiffness(p, f), f)
    assert np.all(np.abs(np.abs(h) / np.abs(closed) - 1) < 0.05)


@pytest.mark.slow
def test_convergence_in_element_size():
    """Halving the rail element (1 -> 2 per bay): the vertical rail and both rack receptances
    change by less than 2 % up to 200 Hz (measured 0.8 %, 0.2 %); the lateral rail between
    sleepers, 9.5 % at 200 Hz (its own pinned-pinned mode is at 503 Hz), is within 2 % up to
    100 Hz (measured figures at the asserts)."""
    x = 8 * 2.4
    h1 = standard_channels(build_flexible_track(P, 16), x, FREQ)
    h2 = standard_channels(build_flexible_track(replace(P, rail_elements=2), 16), x, FREQ)
    change = np.abs(np.abs(h1) / np.abs(h2) - 1)
    low = FREQ <= 200
    # measured 0.67 %, 1.08 % (vertical rail), 0.11 %, 0.074 % (rack); lateral rail to 100 Hz
    # 0.56 %, 1.34 %
    assert np.all(change[low][:, [0, 1, 4, 5]] < [0.02, 0.02, 5e-3, 3.5e-3]), change
    assert np.all(change[FREQ <= 100][:, [2, 3]] < 0.02), change


@pytest.mark.slow
def test_convergence_in_window_length():
    """Doubling the margin of track kept beyond the contacts (40 -> 80 m): every channel's
    receptance changes by less than 2 % (the rack's longitudinal one is the slowest: near the
    sleepers' longitudinal resonance on the ballast, ~40 Hz, the rails carry the wave far)."""
    out = []
    for margin in (P.window_margin, 2 * P.window_margin):
        p = replace(P, window_margin=margin)
        trk = build_flexible_track(p, window_blocks(p, 0.0))
        out.append(standard_channels(trk, math.ceil(margin / 2.4) * 2.4 + 0.6, FREQ))
    change = np.abs(np.abs(out[0]) / np.abs(out[1]) - 1)
    # measured: the rack's longitudinal channel 1.2 %, every other channel below 1.7e-9
    assert np.all(change[:, 4] < 0.02), change
    assert np.all(np.delete(change, 4, axis=1) < 8e-9), change


def test_receptance_table_for_the_report():
    from rackdyn.validation.flexible_track import receptance_table

    df = receptance_table(default_case(), [0.0, 100.0])
    assert df.index.name == "frequency_Hz" and all(c.endswith("_m_per_N") for c in df.columns)
    # statically the rail with ballast shear is a little stiffer than the shear-free beam
    ratio = df["rail_vertical_over_sleeper_m_per_N"] / df["closed_form_beam_on_foundation_m_per_N"]
    assert 0.85 < ratio.loc[0.0] < 1.0  # measured 0.931
