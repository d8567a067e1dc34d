"""Design studies and the sensitivity screening in the comparison report.

:func:`add_study_sections` appends two sections to the report page of
:mod:`rackdyn.app.report`:

9. **Design studies**: support spacing, profile shift and rack bar section, each a figure, a
   table (CSV) and a sentence computed from its numbers; the support spacing also on the
   flexible track (``support_spacing_flexible.toml``): the rack fastener forces. The
   stiffness-only studies (``rackdyn/app/studies/<name>.toml``) always run (analytical
   method, a few seconds); their dynamics versions (``<name>_dynamics.toml``,
   ``support_spacing_flexible.toml``; 10 s runs at the case's operating point) run with
   ``rackdyn report --dynamics-studies``, or are shown when their results are already in
   ``<report>/studies/`` for this case (``rackdyn study FILE --out <report>/studies/<name>``).
10. **Sensitivity of the disagreements with the study**: the Morris screening of
   ``rackdyn/app/studies/screening.toml`` (inputs the study does not give, ranges with sources),
   its ranking
   (mu*) and the range each output takes over the screening runs, with the study's value
   marked; on the flexible track (its fastener, ballast and rail fastening inputs act only
   there); run with the dynamics studies.

The study's reported values come from :mod:`rackdyn.validation.reference` (the one reading
of ``validation/study_values.toml`` and its interpolation in grade).
"""

from __future__ import annotations

import html

import numpy as np
import pandas as pd

from .reference import study_reference

__all__ = ["add_study_sections", "STIFFNESS_STUDIES", "DYNAMICS_STUDIES"]

STIFFNESS_STUDIES = ("support_spacing", "profile_shift", "rack_section")
DYNAMICS_STUDIES = ("support_spacing_dynamics", "support_spacing_flexible",
                    "profile_shift_dynamics", "rack_section_dynamics", "screening")

#: Columns shown in the report: output -> (label, unit shown, scale from SI).
_SHOWN = {
    "mesh_stiffness_mean": ("mean mesh stiffness", "N/um", 1e-6),
    "mesh_stiffness_min": ("min mesh stiffness", "N/um", 1e-6),
    "mesh_stiffness_max": ("max mesh stiffness", "N/um", 1e-6),
    "mesh_stiffness_amplitude_1_per_L": ("k_m line at 1/L", "N/um", 1e-6),
    "mesh_stiffness_amplitude_1_per_p": ("k_m line at 1/p", "N/um", 1e-6),
    "contact_ratio": ("contact ratio", "-", 1.0),
    "undercut": ("undercut (1 = yes)", "-", 1.0),
    "interference": ("interference (1 = yes)", "-", 1.0),
    "mesh_force_mean": ("mesh force, mean", "kN", 1e-3),
    "mesh_force_rms": ("mesh force, RMS", "kN", 1e-3),
    "pinion_angular_acceleration_rms": ("pinion angular acceleration, RMS", "rad/s^2", 1.0),
    "axle_load_transfer_bogie_1_percent": ("axle load transfer, front bogie", "% of P0", 1.0),
    **{f"rack_fastener_{d}_force_{s}": (f"rack fastener force, {d}, {w}", "kN", 1e-3)
       for d in ("longitudinal", "vertical")
       for s, w in (("max", "largest |F|"), ("mean", "mean"), ("rms", "RMS"))},
}


def _unit_suffix(unit: str) -> str:
    return {"N/um": "N_per_um", "kN": "kN", "rad/s^2": "rad_per_s2", "% of P0": "percent",
            "-": ""}.get(unit, unit.replace("/", "_per_"))


def _colname(quantity: str, unit: str | None = None) -> str:
    """Column name of an output in the report's tables: the quantity and its shown unit."""
    unit = _SHOWN[quantity][1] if quantity in _SHOWN else unit or ""
    suffix = _unit_suffix(unit)
    return f"{quantity}_{suffix}" if suffix and not quantity.endswith(suffix) else quantity


def _wide(table: pd.DataFrame, key: str) -> pd.DataFrame:
    """One row per value of ``key``, one column per output in its shown unit."""
    wide = table.pivot_table(index=key, columns="quantity", values="value", sort=False)
    out = pd.DataFrame(index=wide.index)
    for q in wide.columns:
        scale = _SHOWN[q][2] if q in _SHOWN else 1.0
        out[_colname(q, table[table.quantity == q].unit.iloc[0])] = wide[q] * scale
    out.index.name = key
    return out


def _plot(page, df: pd.DataFrame, panels, name: str, caption: str, marks=None) -> None:
    """Panels of outputs against the study's key; ``marks``: {output: (value, label)}."""
    import matplotlib.pyplot as plt

    panels = [[q for q in group if _col(df, q)] for group in panels]
    panels = [g for g in panels if g]
    fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels), 3.4), squeeze=False)
    for ax, group in zip(axes[0], panels, strict=True):
        for q in group:
            label, unit, _ = _SHOWN[q]
            ax.plot(df.index, df[_col(df, q)], "o-", label=f"{label} [{unit}]")
            if marks and q in marks:
                value, lab = marks[q]
                ax.axhline(value, color="k", ls="--", lw=0.9, label=lab)
        ax.set(xlabel=df.index.name)
        ax.legend(fontsize=7)
    fig.tight_layout()
    page.figure(fig, name, caption)


def _col(df: pd.DataFrame, quantity: str) -> str | None:
    name = _colname(quantity)
    return name if name in df.columns else None


def _change(df, q, a, b) -> str:
    c = _col(df, q)
    return f"{df.loc[a, c]:.4g} to {df.loc[b, c]:.4g}"


# --------------------------------------------------------------------------- sections


def add_study_sections(page, case, results: dict) -> None:
    """Append the design studies (9) and the sensitivity screening (10) to the report page.

    ``results``: {study name: (study, result or None)} for every study of
    :data:`STIFFNESS_STUDIES` and :data:`DYNAMICS_STUDIES` (the study as parsed from its
    packaged file, its result as the study runner returns it, None where it was not run for
    this case); the report's orchestration (rackdyn.app.report) runs or collects them.
    """
    op = case.operation
    g, v = op.grade * 1e3, op.speed * 3.6
    ref_rms = study_reference("mesh_force_rms", g, v)
    ref_mean = study_reference("mesh_force_mean", g, v)
    marks = {}
    if ref_rms is not None:
        marks["mesh_force_rms"] = (ref_rms * 1e-3, f"study at {g:g} permille (interpolated)")
    if ref_mean is not None:
        marks["mesh_force_mean"] = (ref_mean * 1e-3, f"study at {g:g} permille (interpolated)")
    page.h("9. Design studies")
    page.p("Each study changes one design key of the case (study files in "
           "<code>rackdyn/app/studies/</code>; run any of them alone with <code>rackdyn study "
           "FILE --out DIR</code>). Stiffness: analytical method over one support bay. The "
           "dynamics columns (10 s at the case's operating point, "
           f"{g:g} permille and {v:g} km/h) come from the <code>*_dynamics</code> studies, "
           "which run with <code>rackdyn report --dynamics-studies</code>.")
    for name, title, key in (
            ("support_spacing", "9.1 Rack support spacing", "supports.spacing_mm"),
            ("profile_shift", "9.2 Pinion profile shift", "gear.profile_shift_coefficient"),
            ("rack_section", "9.3 Rack bar section", "rack.base_height_mm")):
        page.h(title, 3)
        res = results[name][1]
        df = _wide(res.table, key)
        dyn = results[f"{name}_dynamics"][1]
        if dyn is not None:
            extra = _wide(dyn.table, key)
            df = df.join(extra[[c for c in extra.columns if c not in df.columns]], how="left")
        _design_study(page, name, df, marks, dyn is not None, case)
        if name == "support_spacing":
            _fastener_study(page, results["support_spacing_flexible"][1], key, g, v)
    _screening(page, *results["screening"], marks)


def _design_study(page, name, df, marks, with_dynamics, case) -> None:
    first, last = df.index[0], df.index[-1]
    stiffness_panels = [["mesh_stiffness_mean", "mesh_stiffness_min", "mesh_stiffness_max"],
                        ["mesh_stiffness_amplitude_1_per_L", "mesh_stiffness_amplitude_1_per_p"],
                        ["mesh_force_rms"]]
    def changes() -> str:
        return (f"the mean mesh stiffness goes from "
                f"{_change(df, 'mesh_stiffness_mean', first, last)} N/um and the support line "
                f"at 1/L from {_change(df, 'mesh_stiffness_amplitude_1_per_L', first, last)} "
                "N/um")

    if name == "support_spacing":
        panels = stiffness_panels
        text = (f"From L = {first:g} to {last:g} mm {changes()}: a longer span makes the rack "
                "both softer and less uniform. ")
        over = df.index[df[_col(df, "mesh_stiffness_amplitude_1_per_L")]
                        > df[_col(df, "mesh_stiffness_amplitude_1_per_p")]]
        if len(over):
            text += (f"From L = {over.min():g} mm on, the support line is larger than the "
                     "engagement line at 1/p. ")
        text += ("Closer supports are the lever on the support modulation, i.e. on the "
                 "sidebands f_m +- f_r of the mesh force.")
        text += (" The rack fastener forces need the rack on the sleepers: flexible track, "
                 "below.")
    elif name == "profile_shift":
        panels = [["contact_ratio", "undercut", "interference"],
                  ["mesh_stiffness_mean", "mesh_stiffness_amplitude_1_per_p"],
                  ["mesh_force_rms"]]
        cr = df[_col(df, "contact_ratio")]
        free = df.index[df[_col(df, "undercut")] == 0]
        text = (f"The contact ratio is largest ({cr.max():.3f}) at x = {cr.idxmax():g} and "
                f"{cr.iloc[0]:.3f} at x = {first:g}; the undercut disappears from x = "
                f"{free.min():g} on (of the values studied). " if len(free) else
                f"The contact ratio is largest ({cr.max():.3f}) at x = {cr.idxmax():g}. ")
        line = df[_col(df, "mesh_stiffness_amplitude_1_per_p")]
        text += (f"The engagement line at 1/p is smallest ({line.min():.4g} N/um against "
                 f"{line.iloc[0]:.4g} at x = {first:g}) at x = {line.idxmin():g}, the "
                 "contact ratio nearest 2. ")
        text += ("Below the undercut limit the path of contact is cut at the base tangent "
                 "point (case contact_path), so a shift lengthens it; above it the path is no "
                 "longer cut, and the rack tip's reach past the rolling line, (h_a* - x) m, "
                 "shrinks with x, so the ratio falls again: the shift that just removes the "
                 "undercut also gives about the longest contact. The analytical tooth does not "
                 "see the undercut thinning of the root (README), so it misses the part of the "
                 "stiffness gain that comes from removing it; the FE method "
                 "(stiffness = \"fe\" in the study file) has it.")
    else:
        panels = stiffness_panels
        text = (f"From a {first:g} to a {last:g} mm bar {changes()}: the rack section is the "
                "design key that flattens the support modulation without adding supports.")
    if with_dynamics:
        rms = df[_col(df, "mesh_force_rms")].dropna()
        text += (f" Mesh force RMS (10 s runs): {rms.iloc[0]:.3g} kN at {rms.index[0]:g}, "
                 f"{rms.iloc[-1]:.3g} kN at {rms.index[-1]:g}, smallest {rms.min():.3g} kN at "
                 f"{rms.idxmin():g}, largest {rms.max():.3g} kN at {rms.idxmax():g}")
        if "mesh_force_rms" in marks:
            text += f" (dashed: the study's {marks['mesh_force_rms'][0]:.3g} kN at this grade)"
        text += (". It does not simply follow the stiffness modulation; the likely cause is "
                 "the mesh spring's resonance with the pinion against the bogie (README), "
                 "which amplifies some mesh harmonics and support sidebands more than others."
                 if not (rms.is_monotonic_increasing or rms.is_monotonic_decreasing) else ".")
    else:
        text += (" (Mesh force RMS: not run; <code>rackdyn report --dynamics-studies</code>.)")
    _plot(page, df, panels, f"study_{name}", f"Design study {name}: outputs against "
          f"{df.index.name}.", marks)
    page.table(df, f"study_{name}", f"Design study {name} (one row per design; units in the "
               "column names)")
    page.p(text)


def _fastener_study(page, res, key, grade, speed) -> None:
    """Support spacing on the flexible track: the rack fastener forces (table, figure and a
    sentence from the numbers), or the command that runs it."""
    page.p("<b>Rack fastener forces</b> (flexible track: the rack bolted to every sleeper, "
           "the sleeper spacing being the support spacing; <code>rackdyn/app/studies/"
           "support_spacing_flexible.toml</code>, 10 s at "
           f"{grade:g} permille and {speed:g} km/h): the force of the rack on the fastener of "
           "the support nearest to each pinion, forward / up positive, about the track's "
           "self-weight state.")
    if res is None:
        page.p("Not run in this report: <code>rackdyn report --dynamics-studies</code> runs "
               "it, or <code>rackdyn study rackdyn/app/studies/support_spacing_flexible.toml "
               "--out &lt;report&gt;/studies/support_spacing_flexible</code> beforehand.")
        return
    df = _wide(res.table, key)
    df = df.rename(columns={c: c.replace("mesh_force", "mesh_force_flexible")
                            for c in df.columns if c.startswith("mesh_force")})
    panels = [[f"rack_fastener_{d}_force_{s}" for s in ("max", "mean", "rms")]
              for d in ("longitudinal", "vertical")]
    _plot(page, df, panels, "study_support_spacing_flexible", "Rack fastener forces against "
          "the support (and sleeper) spacing, flexible track: largest |F|, mean and RMS.")
    page.table(df, "study_support_spacing_flexible", "Support spacing on the flexible track "
               "(one row per design; units in the column names)")
    page.p(_fastener_sentence(df))


def _fastener_sentence(df: pd.DataFrame) -> str:
    """What the fastener table says, from its numbers."""
    first, last = df.index[0], df.index[-1]
    parts, ratios = [], []
    for d in ("longitudinal", "vertical"):
        peak = df[_col(df, f"rack_fastener_{d}_force_max")]
        mean = df[_col(df, f"rack_fastener_{d}_force_mean")]
        trend = "rises" if peak.iloc[-1] > peak.iloc[0] else "falls"
        parts.append(f"the largest {d} fastener force {trend} from {peak.iloc[0]:.3g} kN at "
                     f"L = {first:g} mm to {peak.iloc[-1]:.3g} kN at {last:g} mm (largest "
                     f"{peak.max():.3g} kN at {peak.idxmax():g} mm; mean {mean.iloc[0]:.3g} "
                     f"to {mean.iloc[-1]:.3g} kN)")
        ratios.append((peak / mean.abs()).agg(["min", "max"]))
    text = "Over the spacings studied " + "; ".join(parts) + ". "
    lo = min(r["min"] for r in ratios)
    hi = max(r["max"] for r in ratios)
    text += (f"The peaks are {lo:.2g} to {hi:.2g} times the mean force: a fastener and its "
             "bolts are to be sized (and checked for fatigue) on the dynamic peaks, not on "
             "the static share of the tractive and separating force.")
    return text


def _screening(page, study, res, marks) -> None:
    page.h("10. Sensitivity of the disagreements with the study")
    rows = [{"input": i.key, "what": i.label, "low": i.lo, "high": i.hi, "source": i.source}
            for i in study.inputs]
    rows += [{"input": key, "what": label, "low": np.nan, "high": np.nan,
              "source": f"not screened yet: {src}"} for key, label, src in study.planned]
    page.table(pd.DataFrame(rows).set_index("input"), "screening_inputs",
               "Screened inputs (the study gives none of them) and their plausible ranges, "
               "in the units of the case keys")
    fixed = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                      for k, v in study.fixed.items())
    if res is None:
        page.p(f"Morris screening ({study.trajectories} trajectories, "
               f"{study.trajectories * (len(study.inputs) + 1)} dynamics runs at {fixed}): not "
               "run in this report; <code>rackdyn report --dynamics-studies</code> runs it, "
               "or <code>rackdyn study "
               "rackdyn/app/studies/screening.toml --out &lt;report&gt;/studies/screening</code> "
               "beforehand.")
        return
    sens, table = res.sensitivity, res.table
    mu = sens[sens["index"] == "mu_star"].pivot_table(index="input", columns="output",
                                                      values="value")
    ranks = sens[sens["index"] == "mu_star"].pivot_table(index="input", columns="output",
                                                         values="rank")
    import matplotlib.pyplot as plt

    outputs = [o for o in study.outputs if o in mu.columns]
    fig, axes = plt.subplots(1, len(outputs), figsize=(3.6 * len(outputs), 3.8), squeeze=False,
                             sharey=True)
    order = mu.rank(ascending=False).mean(axis=1).sort_values().index
    for ax, o in zip(axes[0], outputs, strict=True):
        label, unit, scale = _SHOWN.get(o, (o, "", 1.0))
        vals = mu.loc[order, o] * scale
        ax.barh(range(len(order)), vals[::-1])
        ax.set_yticks(range(len(order)))
        ax.set_yticklabels([k.split(".", 1)[1] for k in order[::-1]], fontsize=7)
        ax.set(xlabel=f"mu* [{unit}]", title=label)
        ax.title.set_fontsize(8)
    fig.tight_layout()
    page.figure(fig, "screening_mu_star", "Morris mu* (mean absolute elementary effect over the "
                "whole plausible range of each input) per output: how far each input moves it.")
    shown = pd.DataFrame({f"{o}_rank": ranks[o].astype(int) for o in outputs})
    for o in outputs:
        label, unit, scale = _SHOWN.get(o, (o, "", 1.0))
        shown[f"{o}_mu_star_{_unit_suffix(unit)}".rstrip("_")] = mu[o] * scale
    page.table(shown.loc[order], "screening_ranking", "Ranking by mu* (1 = moves the output "
               "most); mu* in the output's unit per input range; full indices in "
               "studies/screening/sensitivity.csv")
    spread = []
    for o in outputs:
        label, unit, scale = _SHOWN.get(o, (o, "", 1.0))
        y = table[table.quantity == o].value * scale
        ref = {"mesh_force_rms": marks.get("mesh_force_rms"),
               "mesh_force_mean": marks.get("mesh_force_mean")}.get(o)
        spread.append({"output": o, "unit": unit, "min": y.min(), "max": y.max(),
                       "study": ref[0] if ref else np.nan,
                       "study_inside_range": bool(ref and y.min() <= ref[0] <= y.max())
                       if ref else None})
    sp = pd.DataFrame(spread).set_index("output")
    fig, ax = plt.subplots(figsize=(7, 0.6 + 0.6 * len(sp)))
    for i, (_, r) in enumerate(sp.iterrows()):
        lo, hi = r["min"], r["max"]
        span = max(abs(hi), abs(lo), 1e-12)
        ax.plot([lo / span, hi / span], [i, i], lw=6, color="tab:blue", solid_capstyle="butt")
        if np.isfinite(r["study"]):
            ax.plot(r["study"] / span, i, "kD", label="study" if i == 0 else None)
        ax.text(1.05, i, f"{lo:.3g} .. {hi:.3g} {r['unit']}", va="center", fontsize=8)
    ax.set_yticks(range(len(sp)))
    ax.set_yticklabels(list(sp.index), fontsize=8)
    ax.set(xlabel="value / largest |value| over the screening", xlim=(-1.1, 1.9))
    if np.isfinite(sp["study"]).any():
        ax.legend(fontsize=8, loc="lower right")
    page.figure(fig, "screening_ranges", "Range of each output over the screening runs (bar) and "
                "the study's value (diamond) where the study gives one.")
    page.table(sp, "screening_ranges", f"Range of each output over the {len(set(table.run))} "
               f"screening runs ({fixed}) against the study")
    lines = []
    for o in outputs:
        label, unit, scale = _SHOWN.get(o, (o, "", 1.0))
        first = mu[o].sort_values(ascending=False)
        y = table[table.quantity == o].value
        lines.append(f"{label}: {first.index[0]} (mu* {first.iloc[0] * scale:.3g} {unit}; the "
                     f"output spans {(y.max() - y.min()) / max(abs(y.mean()), 1e-30):.1%} of "
                     "its mean over the runs)")
    msg = "Input that moves each output most: " + "; ".join(lines) + ". "
    for o in ("mesh_force_rms", "mesh_force_mean"):
        if o in sp.index and np.isfinite(sp.loc[o, "study"]):
            inside = sp.loc[o, "study_inside_range"]
            msg += (f"The study's {_SHOWN[o][0]} ({sp.loc[o, 'study']:.3g} kN) is "
                    f"{'inside' if inside else 'outside'} the range these inputs span "
                    f"({sp.loc[o, 'min']:.3g} to {sp.loc[o, 'max']:.3g} kN)"
                    + ("." if inside else ": the inputs screened here do not explain the "
                       "disagreement on their own.") + " ")
    page.p(html.escape(msg).replace("&lt;code&gt;", "<code>"))
