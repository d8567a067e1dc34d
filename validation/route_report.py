"""The route section of a report: the line's profile, the speed and the mesh force along
distance, and the safety indices per section.

:func:`route_figures` draws one figure (PNG) of three panels along the chainage from a route
run's outputs (``rackdyn.app.route.run_route``): the elevation (exact, from the alignment) with
the rack sections marked; the schedule's target speed per section and the reference speed of
the schedule (acceleration, braking and stops, :func:`rackdyn.rom.route.schedule.speed_profile`,
which the piecewise dynamics does not run); the mesh force's binned mean and extremes along
distance. :func:`safety_table` is the per-section table of the running-safety indices with
their limits. :func:`write_route_report` writes both as ``index.html``, ``route.png`` and
``route_safety.csv`` into a folder. Called by ``rackdyn route``; not part of the default
``rackdyn report`` (its time budget).
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd
from rackdyn.meshes.files import atomic_write, atomic_write_text
from rackdyn.rom.analysis.en14363 import DERAILMENT_RATIO_LIMIT
from rackdyn.rom.route.schedule import speed_profile

__all__ = ["SAFETY_COLUMNS", "route_figures", "safety_table", "write_route_report"]

#: Summary column -> (label, unit, limit column or value or None).
SAFETY_COLUMNS: dict[str, tuple[str, str, object]] = {
    "derailment_coefficient_max": ("max |Q|/P, instantaneous", "-", None),
    "en14363_derailment_ratio_2m_max": ("(Y/Q)_2m, EN 14363 estimated max", "-",
                                        DERAILMENT_RATIO_LIMIT),
    "en14363_track_shift_force_2m_max_N": ("(ΣY)_2m, EN 14363 estimated max", "N",
                                           "prudhomme_limit_N"),
    "wheel_load_reduction_rate_static_max": ("ΔP/P̄ to the static load (GB 5599), max", "-",
                                             None),
    "leading_outer_derailment_ratio_quasi_static": ("Y/Q leading outer wheel, quasi-static",
                                                    "-", DERAILMENT_RATIO_LIMIT),
    "leading_outer_derailment_ratio_dynamic": ("Y/Q leading outer wheel, dynamic (mean)", "-",
                                               DERAILMENT_RATIO_LIMIT),
    "leading_flange_force_N": ("leading outer flange force, quasi-static", "N", None),
    "leading_flange_force_dynamic_N": ("leading outer flange force, dynamic (mean)", "N",
                                       None),
    "mesh_force_rms_N": ("mesh force RMS about the mean", "N", None),
    "mesh_force_peak_N": ("mesh force peak", "N", None),
    "face_load_factor_KHbeta": ("K_Hβ from the pinion's yaw", "-", None),
}


def safety_table(summary: pd.DataFrame) -> pd.DataFrame:
    """The safety indices per section: one row per (section, index) with value, unit and
    limit (NaN: no limit, or not run)."""
    rows = []
    for _, r in summary.iterrows():
        for col, (label, unit, limit) in SAFETY_COLUMNS.items():
            if col not in summary.columns:
                continue
            lim = r[limit] if isinstance(limit, str) and limit in summary.columns else limit
            rows.append({"section": int(r["section"]), "name": r["name"],
                         "index": label, "value": float(r[col]), "unit": unit,
                         "limit": float("nan") if lim is None else float(lim)})
    return pd.DataFrame(rows)


def route_figures(result, route, path) -> Path:
    """The profile, speed and mesh force along distance as one PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    al = result.alignment
    s = np.linspace(route.start, route.end, 2001)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax = axes[0]
    ax.plot(s, al.elevation(s), color="k", lw=1)
    for sec in route.sections:
        if sec.traction == "rack":
            ax.axvspan(sec.start, sec.end, color="tab:orange", alpha=0.15, lw=0)
    ax.set_ylabel("elevation [m]")
    ax.set_title(f"{route.name}: profile (rack sections shaded)")
    ax = axes[1]
    for k, sec in enumerate(route.sections):
        ax.plot([sec.start, sec.end], [3.6 * sec.schedule.speed] * 2, color="tab:blue", lw=2,
                label="section target speed (run if uphill)" if k == 0 else None)
    prof = speed_profile(route)
    ax.plot(prof.chainage, 3.6 * prof.speed, color="tab:gray", lw=1, ls="--",
            label="schedule reference speed (not run)")
    ax.set_ylabel("speed [km/h]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    h = result.histories
    if "mesh_force_mean" in h:
        d = h["distance"].values
        for pin in h["pinion"].values:
            mean = h["mesh_force_mean"].sel(pinion=pin).values / 1e3
            lo = h["mesh_force_min"].sel(pinion=pin).values / 1e3
            hi = h["mesh_force_max"].sel(pinion=pin).values / 1e3
            ax.fill_between(d, lo, hi, alpha=0.3, lw=0)
            ax.plot(d, mean, lw=0.8, label=f"pinion {pin} (mean, min-max per "
                    f"{h.attrs.get('bin_m', 0.5):g} m)")
        ax.legend(fontsize=8, loc="best")
    ax.set_ylabel("mesh force [kN]")
    ax.set_xlabel("chainage [m]")
    fig.tight_layout()

    def write(tmp):
        fig.savefig(tmp, format="png", dpi=90)

    try:
        return atomic_write(path, write)
    finally:
        plt.close(fig)


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if np.isnan(v) else f"{v:.4g}"
    return html.escape(str(v))


def write_route_report(result, route, out_dir) -> Path:
    """``index.html``, ``route.png`` and ``route_safety.csv`` in ``out_dir``; the path of
    ``index.html``."""
    out = Path(out_dir)
    route_figures(result, route, out / "route.png")
    table = safety_table(result.summary)
    atomic_write(out / "route_safety.csv", lambda tmp: table.to_csv(tmp, index=False))
    wide = table.pivot_table(index=["section", "name"], columns="index", values="value",
                             sort=False)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in ["section", "name", *wide.columns])
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in [*idx, *row.values]) + "</tr>"
        for idx, row in wide.iterrows())
    extra = ""
    for title, frame, cols in (
            ("Stops", getattr(result, "stops", None),
             ["stop", "at_m", "grade_permille", "speed_kmh", "deceleration_m_per_s2",
              "stop_distance_m", "stop_distance_hand_m", "stop_time_s", "stop_time_hand_s",
              "mesh_force_peak_N", "climb_out_margin_ratio_min"]),
            ("Rack exits", getattr(result, "exits", None),
             ["name", "at_m", "exit_grade_permille", "pinion_mesh_force_before_N",
              "wheel_traction_after_N", "adhesion_required", "adhesion_available",
              "adhesion_holds"])):
        if frame is None or not len(frame):
            continue
        shown = [c for c in cols if c in frame.columns]
        extra += (f"<h2>{title}</h2>\n<table border=\"1\" cellspacing=\"0\" cellpadding=\"3\">"
                  "<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in shown) + "</tr>"
                  + "".join("<tr>" + "".join(f"<td>{_cell(r[c])}</td>" for c in shown)
                            + "</tr>" for _, r in frame.iterrows()) + "</table>\n")
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{html.escape(route.name)}: route</title></head>
<body>
<h1>{html.escape(route.name)}</h1>
<p>Section after section: each section one run at its grade and target speed (climbing
uphill, braked in the descent mode downhill), continuing from the previous section's final
state where the traction, the direction and the curve stay the same; a curve section runs on
its circular part's curvature and cant; grade and speed changes are steps at the boundaries;
transitions and vertical curves are evaluated quasi-statically; the stops are runs of their
own. Simulated {result.simulated_time:.1f} s in
{result.wall_time:.1f} s ({result.real_time_factor:.1f} times real time).</p>
<img src="route.png" alt="profile, speed and mesh force along distance">
<h2>Safety indices per section</h2>
<p>Limits: (Y/Q)<sub>2m</sub> 0.8; (ΣY)<sub>2m</sub> Prud'homme's limit (column
prudhomme_limit_N of route_summary.csv). Units: forces in N; ratios dimensionless.</p>
<table border="1" cellspacing="0" cellpadding="3"><tr>{head}</tr>{body}</table>
{extra}<p>Tables: route_summary.csv (every column with its unit in the name), route_safety.csv,
route_stops.csv, route_exits.csv.</p>
</body></html>
"""
    return atomic_write_text(out / "index.html", page)
