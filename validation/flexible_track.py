"""The flexible track's discretisation, measured: ``python -m rackdyn.validation.flexible_track``.

Prints, for the default case (rackdyn.rom.track.flexible), and with ``--out DIR`` writes as
``DIR/<table>.csv`` (:mod:`rackdyn.validation.run_tables`):

1. ``discretisation``: rail elements per bay 1, 2, 4: DOFs of the window, the highest natural
   frequency and the time step it allows in Zhai's explicit scheme (2 / omega_max), the
   pinned-pinned frequency against Euler's formula, and the largest change of the point
   receptance (0-200 and 0-300 Hz) against 4 elements, per channel;
2. ``window``: window margin 10-80 m: the largest receptance change against twice the margin;
3. ``closed_forms``: the point receptance (rail over a sleeper and between two, rack along the
   track) against the closed forms of rackdyn.rom.track.receptance (ballast shear off for the
   rail).

The validation page docs/validation/flexible_track.md is built from these tables.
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
#: The channels of :func:`rackdyn.rom.track.receptance.standard_channels`, in its order.
CHANNELS = ("rail_vertical_over_sleeper", "rail_vertical_mid_bay", "rail_lateral_over_sleeper",
            "rail_lateral_mid_bay", "rack_longitudinal", "rack_vertical")


def discretisation_table(p) -> pd.DataFrame:
    """Rail elements per bay 1, 2, 4: DOFs of the window, omega_max and 2 / omega_max, the
    pinned-pinned frequency against Euler's, and per channel the largest change of the point
    receptance magnitude against 4 elements over 0-200 Hz and 0-300 Hz (16-segment window)."""
    ref = standard_channels(build_flexible_track(replace(p, rail_elements=4), 16), 8 * 2.4, FREQ)
    f_euler = pinned_pinned_frequency(p.rail_E * p.rail_Iy, p.rail_mass, p.bay)
    rows = []
    for ne in (1, 2, 4):
        q = replace(p, rail_elements=ne)
        big = build_flexible_track(q, window_blocks(q, 12.2))
        om = big.highest_frequency()
        fpp = held_rail_frequency(q)
        h = standard_channels(build_flexible_track(q, 16), 8 * 2.4, FREQ)
        ch = np.abs(np.abs(h) / np.abs(ref) - 1)
        row = {"rail_elements_per_bay": ne, "window_dofs": big.n_dof,
               "omega_max_rad_per_s": om, "time_step_limit_s": 2 / om,
               "pinned_pinned_Hz": fpp, "pinned_pinned_euler_Hz": f_euler,
               "pinned_pinned_vs_euler_percent": 100 * (fpp / f_euler - 1)}
        for i, c in enumerate(CHANNELS):
            row[f"{c}_change_0_200Hz_percent"] = 100 * ch[FREQ <= 200, i].max()
            row[f"{c}_change_0_300Hz_percent"] = 100 * ch[:, i].max()
        rows.append(row)
    return pd.DataFrame(rows)


def window_table(p) -> pd.DataFrame:
    """Window margin 10-80 m (track kept behind the last and ahead of the first contact): per
    channel the largest change of the point receptance magnitude, 0-300 Hz, against twice
    the margin."""
    out = {}
    for margin in (10.0, 20.0, 40.0, 80.0, 160.0):
        q = replace(p, window_margin=margin)
        trk = build_flexible_track(q, window_blocks(q, 0.0))
        out[margin] = standard_channels(trk, math.ceil(margin / 2.4) * 2.4 + 0.6, FREQ)
    rows = []
    for margin in (10.0, 20.0, 40.0, 80.0):
        ch = np.abs(np.abs(out[margin]) / np.abs(out[2 * margin]) - 1).max(axis=0)
        rows.append({"window_margin_m": margin, "reference_margin_m": 2 * margin,
                     **{f"{c}_change_percent": 100 * v
                        for c, v in zip(CHANNELS, ch, strict=True)}})
    return pd.DataFrame(rows)


def closed_form_table(p) -> pd.DataFrame:
    """Point receptance magnitudes [m/N] against the closed forms of
    rackdyn.rom.track.receptance: the rail (ballast shear off) over a sleeper and mid-bay
    against the infinite beam on the smeared seat columns; a 100-bay rack bar on its
    fasteners (no rails, no joints) against the long bar on its foundation; and the rack along
    the default track (2.4 m segments and the rails' fastening) at a mid-bay contact."""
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
    df = pd.DataFrame({
        "frequency_Hz": f,
        "rail_over_sleeper_m_per_N": np.abs(h[:, 0]),
        "rail_mid_bay_m_per_N": np.abs(h[:, 1]),
        "beam_on_foundation_m_per_N": np.abs(hc),
        "long_rack_bar_m_per_N": np.abs(hr),
        "bar_on_foundation_m_per_N": np.abs(hrc),
        "rack_longitudinal_on_track_m_per_N": np.abs(hx),
    })
    beam = df.beam_on_foundation_m_per_N
    df["rail_over_sleeper_vs_beam_percent"] = 100 * (df.rail_over_sleeper_m_per_N / beam - 1)
    df["rail_mid_bay_vs_beam_percent"] = 100 * (df.rail_mid_bay_m_per_N / beam - 1)
    df["long_rack_bar_vs_closed_form_percent"] = 100 * (
        df.long_rack_bar_m_per_N / df.bar_on_foundation_m_per_N - 1)
    return df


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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", metavar="DIR", help="also write the three tables as CSV into DIR")
    args = ap.parse_args(argv)
    p = flexible_parameters(default_case())
    t0 = time.perf_counter()
    tables = {"discretisation": discretisation_table(p), "window": window_table(p),
              "closed_forms": closed_form_table(p)}
    for name, df in tables.items():
        print(f"{name}:")
        print(df.T.to_string(header=False, float_format=lambda x: f"{x:.4g}"))
    if args.out:
        from rackdyn.validation.run_tables import write_tables

        for path in write_tables(args.out, tables):
            print(f"wrote {path}")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
