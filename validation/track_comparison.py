"""Lumped against flexible track: the sweeps side by side and the mesh force spectrum.

The report's sweeps run on the case's track model; the report also runs the same grade and
speed sweeps (rackdyn.app.report, summarised by
:func:`rackdyn.rom.analysis.indices.simulation_indices`) for one stiffness method on **both**
track models, each named explicitly (:func:`track_case`), never the case's default:

* ``"lumped"``: one rail-sleeper-ballast column under each wheel, the rack rigid apart from
  its vertical irregularity (rackdyn.rom.track.lumped);
* ``"flexible"``: Zhai's ballasted track with the rack bolted to the sleepers
  (rackdyn.rom.track.flexible, rackdyn.rom.dynamics.flexible_coupling).

:func:`side_by_side` puts both models' values of each quantity in one wide table per sweep
(units in the column names, and the flexible-to-lumped ratio); :func:`comparison_text` says
from those numbers what the track's flexibility changes and why, with the rack's static
point stiffness along the track (the 0 Hz point receptance of
:func:`rackdyn.validation.flexible_track.receptance_table`) in series with the mesh spring.
:func:`add_track_sections` writes the report's sections 7.2-7.4 from those sweeps, with the
mesh force spectrum of both tracks (:func:`rackdyn.rom.analysis.spectra.channel_spectrum`,
Hann window) and f_m = v / p and the sidebands f_m +- k v / L marked on it.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case

__all__ = [
    "COMPARISON_QUANTITIES",
    "FLEXIBLE_TIME_STEP_S",
    "TRACK_MODELS",
    "add_track_sections",
    "comparison_figure",
    "comparison_text",
    "series_stiffness",
    "side_by_side",
    "track_case",
]

#: The two track models, in the order the tables show them.
TRACK_MODELS = ("lumped", "flexible")

#: Time step of the flexible track's runs when the case's is larger [s]: the default case's
#: (meshes/default_case.toml). The mesh damper (sized for the pinion) also acts on the rack's
#: light contact point, whose stability limit is 7.3e-5 s with the ISO stiffness (8.0e-5 FE,
#: 8.5e-5 analytical; measured by the run's check, rom.dynamics.flexible_coupling); 6e-5 s is
#: below 90 % of all three. simulate refuses a larger step, naming the limit.
FLEXIBLE_TIME_STEP_S = 6.0e-5

#: Quantities compared (sweep table names, rackdyn.rom.analysis.indices): (quantity, label).
COMPARISON_QUANTITIES = (
    ("mesh_force_mean", "mesh force, mean"),
    ("mesh_force_rms", "mesh force, RMS about the mean"),
    ("pinion_angular_acceleration_rms", "pinion angular acceleration, RMS"),
    ("wheel_vertical_force_max", "largest wheel vertical force"),
    ("wheel_lateral_force_max", "largest wheel lateral force"),
    ("car_body_acceleration_vertical_centre_rms", "car body vertical acceleration, RMS"),
    ("car_body_acceleration_lateral_centre_rms", "car body lateral acceleration, RMS"),
)

_AXIS = {"grade": "grade_permille", "speed": "speed_kmh"}


def track_case(case: Case, model: str, flexible_time_step: float = FLEXIBLE_TIME_STEP_S) -> Case:
    """The case on the named track model (``"lumped"`` or ``"flexible"``).

    The flexible track runs at ``min(case time step, flexible_time_step)`` [s] (see
    :data:`FLEXIBLE_TIME_STEP_S`); the lumped track at the case's lumped step (``[operation]
    lumped_time_step_s``). Nothing else changes.
    """
    if model not in TRACK_MODELS:
        raise ValueError(f"track model {model!r} is not allowed; allowed: "
                         f"{', '.join(TRACK_MODELS)}")
    if not (math.isfinite(flexible_time_step) and flexible_time_step > 0.0):
        raise ValueError(f"flexible_time_step={flexible_time_step!r} is not allowed; allowed: "
                         "a time step > 0 s")
    out = case.replace("track", model=model) if case.track.model != model else case
    if model == "flexible" and out.operation.time_step > flexible_time_step:
        out = out.replace("operation", time_step=flexible_time_step)
    return out


def side_by_side(table: pd.DataFrame, sweep: str,
                 quantities=tuple(q for q, _ in COMPARISON_QUANTITIES)) -> pd.DataFrame:
    """One sweep's quantities on both track models, one row per operating point.

    ``table``: the tidy sweep table of both track models (one method, a first column
    ``track_model``; rackdyn.app.report). Columns
    ``<quantity>_<model>_<unit>`` for each quantity and model, then
    ``<quantity>_flexible_to_lumped`` (-); index ``grade_permille`` or ``speed_kmh``.
    A point missing on either model is an error (the comparison would be one-sided).
    """
    if sweep not in _AXIS:
        raise ValueError(f"sweep={sweep!r} is not allowed; allowed: grade, speed")
    axis = _AXIS[sweep]
    if table["method"].nunique() != 1:
        raise ValueError(f"the table holds methods {sorted(table.method.unique())}; allowed: "
                         "one method (the comparison is per method)")
    sel = table[(table.sweep == sweep) & table.quantity.isin(quantities)]
    cols = {}
    for q in quantities:
        rows = sel[sel.quantity == q]
        if rows.empty:
            continue
        unit = _unit_name(rows.unit.iloc[0])
        wide = rows.pivot_table(index=axis, columns="track_model", values="value")
        missing = [m for m in TRACK_MODELS if m not in wide.columns]
        if missing or wide.isna().any().any():
            raise ValueError(f"{q} along the {sweep} sweep lacks points on track model(s) "
                             f"{missing or [m for m in TRACK_MODELS if wide[m].isna().any()]}")
        for m in TRACK_MODELS:
            cols[f"{q}_{m}_{unit}"] = wide[m]
        cols[f"{q}_flexible_to_lumped"] = wide["flexible"] / wide["lumped"]
    out = pd.DataFrame(cols).sort_index()
    out.index.name = axis
    return out


def _unit_name(unit: str) -> str:
    """A unit as a column-name suffix: rad/s^2 -> rad_per_s2, m/s^2 -> m_per_s2, - -> 1."""
    return {"-": "1", "": "1"}.get(unit, unit.replace("/", "_per_").replace("^", ""))


def _column(wide: pd.DataFrame, quantity: str, model: str) -> pd.Series:
    (name,) = [c for c in wide.columns
               if c.startswith(f"{quantity}_{model}_") and not c.endswith("_to_lumped")]
    return wide[name]


def comparison_figure(wide: pd.DataFrame, axis_label: str):
    """Figure of :func:`side_by_side`: one panel per quantity, lumped and flexible."""
    import matplotlib.pyplot as plt

    quantities = [(q, lab) for q, lab in COMPARISON_QUANTITIES
                  if any(c.startswith(f"{q}_lumped_") for c in wide.columns)]
    ncol = 2
    nrow = -(-len(quantities) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(10, 2.6 * nrow), sharex=True, squeeze=False)
    for ax, (q, label) in zip(axes.flat, quantities, strict=False):
        for m, style in zip(TRACK_MODELS, ("o-", "s--"), strict=True):
            col = _column(wide, q, m)
            unit = col.name.split(f"{q}_{m}_", 1)[1]
            scale, shown = (1e-3, "kN") if unit == "N" else (1.0, unit)
            ax.plot(wide.index, col * scale, style, label=f"{m} track")
        ax.set(ylabel=f"[{shown}]", title=label)
        ax.title.set_fontsize(9)
        ax.legend(fontsize=7)
    for ax in axes.flat[len(quantities):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set(xlabel=axis_label)
    fig.tight_layout()
    return fig


def series_stiffness(k_mesh: float, k_track: float) -> float:
    """Two springs in series, k_m k_t / (k_m + k_t) [N/m]."""
    return k_mesh * k_track / (k_mesh + k_track)


def _jump(values: pd.Series) -> float:
    """Largest change between neighbouring points, relative to the smaller one."""
    v = values.to_numpy(float)
    if v.size < 2:
        return math.nan
    return float(np.max(np.abs(np.diff(v)) / np.minimum(v[1:], v[:-1])))


def comparison_text(grade: pd.DataFrame, speed: pd.DataFrame, method: str, k_mesh: float,
                    rack_compliance: float) -> str:
    """What the track's flexibility changes and why, from the numbers of this run (HTML).

    ``grade``, ``speed``: :func:`side_by_side` tables; ``k_mesh``: the mean mesh stiffness
    k_0 [N/m]; ``rack_compliance``: the rack's static point compliance along the track under
    the pinion [m/N] (0 Hz receptance). The pinion-bogie mesh mode is a mass on the mesh
    spring; in series with the rack's support the spring is :func:`series_stiffness`, so for
    a mode dominated by that spring the frequency scales by sqrt(k_series / k_m) (an
    estimate: the rack's own mass and damping move it further).
    """
    both = pd.concat([grade, speed])

    def rng(q):
        r = both[f"{q}_flexible_to_lumped"]
        return f"{r.min():.2f}-{r.max():.2f}"

    k_rack = 1.0 / rack_compliance
    k_s = series_stiffness(k_mesh, k_rack)
    shift = math.sqrt(k_s / k_mesh)
    rms = both["mesh_force_rms_flexible_to_lumped"]
    verb = "falls" if rms.max() < 1.0 else ("rises" if rms.min() > 1.0 else "changes")
    parts = [
        f"<b>What the flexible track changes</b> ({method} stiffness, flexible / lumped over "
        f"both sweeps). The mean mesh force stays what statics asks (ratio "
        f"{rng('mesh_force_mean')}); the mesh force RMS {verb} (ratio {rng('mesh_force_rms')}),"
        f" and with it the pinion angular acceleration RMS (ratio "
        f"{rng('pinion_angular_acceleration_rms')}). The largest wheel vertical force changes "
        f"by a ratio {rng('wheel_vertical_force_max')}, the car body's vertical acceleration RMS "
        f"by {rng('car_body_acceleration_vertical_centre_rms')}, its lateral by "
        f"{rng('car_body_acceleration_lateral_centre_rms')}.",
        f"<b>Why.</b> On the lumped track the rack is rigid: the pinion-bogie mesh mode sits "
        f"on the mesh spring alone (k_0 = {k_mesh / 1e6:.0f} N/um). On the flexible track the "
        f"rack, bolted to sleepers on ballast, gives way along the track with a static point "
        f"stiffness of {k_rack / 1e6:.0f} N/um under the pinion, in series with the mesh: "
        f"{k_s / 1e6:.0f} N/um together ({k_s / k_mesh:.0%} of k_0), which moves a mode on that "
        f"spring down to about {shift:.2f} of its frequency, and the track's fasteners and "
        f"ballast add damping to it.",
    ]
    if len(speed) >= 3:
        lj = _jump(_column(speed, "mesh_force_rms", "lumped"))
        fj = _jump(_column(speed, "mesh_force_rms", "flexible"))
        smoother = "smoother" if fj < lj else "not smoother"
        parts.append(
            f"<b>Speed sweep.</b> The mesh force RMS changes by up to {lj:.0%} between "
            f"neighbouring speeds on the lumped track (peaks where 2 f_m crosses the mesh "
            f"mode), by up to {fj:.0%} on the flexible track: its rise with speed is {smoother}.")
    return "</p><p>".join(parts)


def add_track_sections(page, case: Case, method: str, series, rec: pd.DataFrame,
                       table: pd.DataFrame, histories: dict, duration) -> None:
    """Sections 7.2-7.4: lumped against flexible, the flexible spectrum, flexible vs study.

    ``table``: both track models' tidy sweep table of ``method`` (``track_model`` first);
    ``series``: that method's stiffness series (its mean k_0); ``rec``: the receptance table
    (rackdyn.validation.flexible_track.receptance_table); ``histories``: {track model: the
    histories of the case's operating point}; ``duration`` [s] per run (None: the case's).
    """
    import matplotlib.pyplot as plt
    from rackdyn.meshes.geometry import pinion_rack_geometry
    from rackdyn.rom.analysis.spectra import channel_spectrum
    from rackdyn.rom.contact.mesh_force import mean_stiffness

    from .sections import FORCE_SPECTRUM_FLOOR, log_floor, mesh_peaks, study_comparison

    op = case.operation
    page.h("7.2 Lumped against flexible track: the sweeps side by side", 3)
    page.p(f"The {method} stiffness series on both track models (each named explicitly; "
           f"the flexible track at dt = {track_case(case, 'flexible').time_step:g}"
           f" s, the lumped at {track_case(case, 'lumped').time_step:g} s), "
           f"{duration or op.duration:g} s per run, same irregularity sample.")
    wide = {}
    for sweep, label in (("grade", f"grade [permille] at {op.speed * 3.6:g} km/h"),
                         ("speed", f"speed [km/h] at {op.grade * 1e3:g} permille")):
        wide[sweep] = side_by_side(table, sweep)
        page.figure(comparison_figure(wide[sweep], label), f"track_comparison_{sweep}",
                    f"{sweep.capitalize()} sweep on the lumped and the flexible track "
                    f"({method} stiffness)")
        page.table(wide[sweep], f"track_comparison_{sweep}", f"{sweep.capitalize()} sweep, "
                   f"lumped and flexible track side by side ({method}; units in the column "
                   f"names; ratio flexible / lumped)")
    rack_compliance = float(rec.loc[0.0, "rack_longitudinal_mid_bay_m_per_N"])  # static
    page.p(comparison_text(wide["grade"], wide["speed"], method, mean_stiffness(series),
                           rack_compliance))

    page.h("7.3 Mesh force spectrum on the flexible track", 3)
    geo = pinion_rack_geometry(case)
    v, p, L = op.speed, geo.pitch, case.supports.spacing
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True)
    peaks = []
    for ax, model in zip(axes, ("flexible", "lumped"), strict=True):
        freq, amp = channel_spectrum(histories[model], "mesh_force", pinion=1)
        ax.semilogy(freq, amp / 1e3, lw=0.8, label=f"{model} track")
        shown = (freq > 0) & (freq <= 2.5 * v / p)
        log_floor(ax, float(np.max(amp[shown], initial=0.0)) / 1e3, FORCE_SPECTRUM_FLOOR)
        for k in range(-2, 3):
            ax.axvline(v / p + k * v / L, color="r" if k == 0 else "orange", lw=0.7, ls="--")
        ax.set(ylabel="amplitude [kN]", xlim=(0, 2.5 * v / p))
        ax.legend(loc="upper right")
        pk = mesh_peaks(freq, amp, v, p, L)
        pk.insert(0, "track_model", model)
        peaks.append(pk)
    axes[-1].set(xlabel="frequency [Hz]")
    page.figure(fig, "mesh_force_spectrum_flexible", f"Front pinion mesh force spectrum "
                f"({method}, {op.grade * 1e3:g} permille, {v * 3.6:g} km/h, Hann window) on "
                f"the flexible track (top) and the lumped track (bottom); red: f_m = v/p = "
                f"{v / p:.2f} Hz, orange: f_m +- f_r, f_m +- 2 f_r (f_r = v/L = {v / L:.2f} Hz)"
                f"; log scale down to {FORCE_SPECTRUM_FLOOR:g} of the largest line in view")
    cols = ["track_model", "label", "nominal_frequency_Hz", "found", "found_frequency_Hz",
            "amplitude", "peak_to_background"]
    page.table(pd.concat(peaks, ignore_index=True)[cols].set_index(["track_model", "label"]),
               "mesh_force_peaks_flexible", "Located mesh force peaks on both tracks "
               "(amplitude in N)")

    page.h("7.4 The flexible track's grade sweep against the study", 3)
    cmp = pd.concat({m: study_comparison(table[table.track_model == m])
                     for m in ("flexible", "lumped")}, names=["track_model"])
    page.table(cmp, "study_comparison_flexible", f"Grade sweep at {v * 3.6:g} km/h, mesh force "
               f"mean and RMS against the study ({method}; nothing tuned), flexible track "
               f"first, the lumped beside it")
    r = cmp.loc["flexible"]["ratio_model_to_study"]
    rl = cmp.loc["lumped"]["ratio_model_to_study"]
    page.p(f"On the flexible track the mean mesh force is "
           f"{r.loc['mesh_force_mean'].min():.2f}-{r.loc['mesh_force_mean'].max():.2f} times "
           f"the study's (statics, as on the lumped track: "
           f"{rl.loc['mesh_force_mean'].min():.2f}-{rl.loc['mesh_force_mean'].max():.2f}), "
           f"the RMS {r.loc['mesh_force_rms'].min():.2f}-{r.loc['mesh_force_rms'].max():.2f} "
           f"times (lumped: {rl.loc['mesh_force_rms'].min():.2f}-"
           f"{rl.loc['mesh_force_rms'].max():.2f}).")
