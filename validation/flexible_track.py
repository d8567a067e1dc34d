"""The flexible track's discretisation, measured: ``python -m rackdyn.validation.flexible_track``.

Prints, for the default case (rackdyn.rom.track.flexible):

1. rail elements per bay 1, 2, 4: DOFs of the window, the highest natural frequency and the
   time step it allows in Zhai's explicit scheme (2 / omega_max), the pinned-pinned frequency
   against Euler's formula, and the largest change of the point receptance (0-200 and
   0-300 Hz) against 4 elements, per channel;
2. window margin 10-80 m: the largest receptance change against twice the margin;
3. the point receptance (rail over a sleeper and between two, rack along the track) against
   the closed forms of rackdyn.rom.track.receptance (ballast shear off for the rail).

The figures in the README's "Flexible track" section come from this script.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace

import numpy as np
import pandas as pd
from rackdyn.meshes.case import default_case
from rackdyn.rom.track.flexible import build_flexible_track, flexible_parameters, window_blocks
from rackdyn.rom.track.receptance import (
    bar_on_foundation_receptance,
    beam_on_foundation_receptance,
    held_rail_frequency,
    pinned_pinned_frequency,
    point_receptance,
    rack_foundation_stiffness,
    seat_dynamic_stiffness,
    standard_channels,
)

FREQ = np.arange(0.0, 301.0, 10.0)
CHANNELS = ("rail z sleeper", "rail z mid-bay", "rail y sleeper", "rail y mid-bay", "rack x",
            "rack z")


def discretisation(p) -> None:
    print("1. rail elements per bay (window of 16 segments for the receptance)")
    ref = standard_channels(build_flexible_track(replace(p, rail_elements=4), 16), 8 * 2.4, FREQ)
    f_euler = pinned_pinned_frequency(p.rail_E * p.rail_Iy, p.rail_mass, p.bay)
    print(f"   pinned-pinned, Euler: {f_euler:.1f} Hz")
    head = " | ".join(f"{c:>14s}" for c in CHANNELS)
    print(f"   {'ne':>2s} {'dofs/40 seg':>11s} {'w_max rad/s':>11s} {'dt_max s':>9s} "
          f"{'f_pp Hz':>8s} {'f_pp err':>8s} | max |H| change vs ne=4, 0-200 Hz (0-300 Hz)")
    print(f"   {'':38s}{'':18s}| {head}")
    for ne in (1, 2, 4):
        q = replace(p, rail_elements=ne)
        big = build_flexible_track(q, window_blocks(q, 12.2))
        om = big.highest_frequency()
        fpp = held_rail_frequency(q)
        h = standard_channels(build_flexible_track(q, 16), 8 * 2.4, FREQ)
        ch = np.abs(np.abs(h) / np.abs(ref) - 1)
        cells = " | ".join(f"{ch[FREQ <= 200, i].max():6.2%} ({ch[:, i].max():5.1%})"
                           for i in range(len(CHANNELS)))
        print(f"   {ne:2d} {big.n_dof:11d} {om:11.0f} {2 / om:9.2e} {fpp:8.1f} "
              f"{fpp / f_euler - 1:+8.1%} | {cells}")


def window(p) -> None:
    print("2. window margin (track kept behind the last / ahead of the first contact)")
    out = {}
    for margin in (10.0, 20.0, 40.0, 80.0, 160.0):
        q = replace(p, window_margin=margin)
        trk = build_flexible_track(q, window_blocks(q, 0.0))
        out[margin] = standard_channels(trk, math.ceil(margin / 2.4) * 2.4 + 0.6, FREQ)
    print("   margin m | max |H| change vs twice the margin, 0-300 Hz, per channel")
    for margin in (10.0, 20.0, 40.0, 80.0):
        ch = np.abs(np.abs(out[margin]) / np.abs(out[2 * margin]) - 1).max(axis=0)
        print(f"   {margin:8.0f} | " + " | ".join(
            f"{c}: {v:.2%}" for c, v in zip(CHANNELS, ch, strict=True)))


def closed_forms(p) -> None:
    print("3. point receptance |H| (m/N) against the closed forms")
    f = np.array([0.0, 20.0, 40.0, 83.3, 120.0, 167.0, 200.0, 300.0])
    q = replace(p, shear_k=0.0, shear_c=0.0)
    trk = build_flexible_track(q, 16)
    x = 8 * trk.block_length
    h = point_receptance(trk, trk.rail_weights(x + np.array([0.0, 0.3]), np.array([0, 0])), f)
    hc = beam_on_foundation_receptance(q.rail_E * q.rail_Iy, q.rail_mass,
                                       seat_dynamic_stiffness(q, f) / q.bay, f)
    b = replace(p, segment_bays=100, fast_kx=1e-6, fast_cx=0.0, rack_contact_height=0.0,
                rack_fastener_offset=0.0)
    bar = build_flexible_track(b, 2)
    hr = point_receptance(bar, bar.rack_weights(np.array([30.0]), True), f)[:, 0]
    hrc = bar_on_foundation_receptance(b.rack_E * b.rack_area, b.rack_mass,
                                       rack_foundation_stiffness(b, f), f)
    full = build_flexible_track(p, 16)
    hx = point_receptance(full, full.rack_weights(np.array([x + 0.3]), True), f)[:, 0]
    print(f"   {'f Hz':>6s} {'rail sleeper':>13s} {'rail mid':>10s} {'beam (BOEF)':>11s} "
          f"{'long bar':>10s} {'bar closed':>10s} {'rack x, track':>13s}")
    for i, fi in enumerate(f):
        print(f"   {fi:6.1f} {abs(h[i, 0]):13.3e} {abs(h[i, 1]):10.3e} {abs(hc[i]):11.3e} "
              f"{abs(hr[i]):10.3e} {abs(hrc[i]):10.3e} {abs(hx[i]):13.3e}")
    print("   (rack x, track: the default track with 2.4 m segments and the rails' fastening,"
          " at a mid-bay contact)")


def receptance_table(case, frequency=None) -> pd.DataFrame:
    """Point receptance magnitudes (m/N) of the case's flexible track and the closed forms.

    Columns: the model's rail vertical receptance over a sleeper and mid-bay, rack
    longitudinal and vertical (mid-bay) on a 16-segment window; the infinite beam on the
    smeared seat columns (Hetenyi's beam with the dynamic seat stiffness; no ballast shear) and
    the infinite rack bar on the smeared fastener-sleeper-ballast foundation (no rails, no
    joints). Index: frequency_Hz.
    """
    p = flexible_parameters(case)
    f = np.linspace(0.0, 300.0, 61) if frequency is None else np.asarray(frequency, float)
    trk = build_flexible_track(p, 16)
    h = standard_channels(trk, 8 * trk.block_length, f)
    beam = beam_on_foundation_receptance(p.rail_E * p.rail_Iy, p.rail_mass,
                                         seat_dynamic_stiffness(p, f) / p.bay, f)
    bar = bar_on_foundation_receptance(p.rack_E * p.rack_area, p.rack_mass,
                                       rack_foundation_stiffness(p, f), f)
    return pd.DataFrame({
        "rail_vertical_over_sleeper_m_per_N": np.abs(h[:, 0]),
        "rail_vertical_mid_bay_m_per_N": np.abs(h[:, 1]),
        "rack_longitudinal_mid_bay_m_per_N": np.abs(h[:, 4]),
        "rack_vertical_mid_bay_m_per_N": np.abs(h[:, 5]),
        "closed_form_beam_on_foundation_m_per_N": np.abs(beam),
        "closed_form_bar_on_foundation_m_per_N": np.abs(bar),
    }, index=pd.Index(f, name="frequency_Hz"))


def receptance_figure(df: pd.DataFrame):
    """Figure of :func:`receptance_table`: rail (left) and rack (right), model and closed form."""
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    f = df.index.to_numpy()
    a1.semilogy(f, df["rail_vertical_over_sleeper_m_per_N"], label="model, over a sleeper")
    a1.semilogy(f, df["rail_vertical_mid_bay_m_per_N"], label="model, mid-bay")
    a1.semilogy(f, df["closed_form_beam_on_foundation_m_per_N"], "k--",
                label="beam on smeared seats (no ballast shear)")
    a1.set(xlabel="frequency [Hz]", ylabel="|receptance| [m/N]", title="rail, vertical")
    a2.semilogy(f, df["rack_longitudinal_mid_bay_m_per_N"], label="model, along the rack")
    a2.semilogy(f, df["rack_vertical_mid_bay_m_per_N"], label="model, vertical")
    a2.semilogy(f, df["closed_form_bar_on_foundation_m_per_N"], "k--",
                label="long bar on smeared sleepers (no rails, no joints)")
    a2.set(xlabel="frequency [Hz]", title="rack under the pinion (support motion only)")
    for ax in (a1, a2):
        ax.legend(fontsize=7)
    return fig


def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    p = flexible_parameters(default_case())
    t0 = time.perf_counter()
    discretisation(p)
    window(p)
    closed_forms(p)
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
