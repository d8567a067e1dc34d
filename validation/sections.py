"""The comparison report's own sections: figures, tables and text built from computed results.

The report (``rackdyn report``, orchestrated by :func:`rackdyn.app.report.build_report`)
computes the stiffness curves, their series and the sweeps, then hands them to the section
builders here, in order:

1. the geometry summary (:func:`geometry_section`);
2. the mesh stiffness curves of the methods over a support bay, their spectra and the bay
   summary (:func:`stiffness_section`);
3. the Fourier fit of each curve and its residual (:func:`fourier_section`), and the reduced-
   order model's own error: mesh force and pinion acceleration RMS with the series against
   the full stiffness table per method, on a named track model (:func:`rom_error_section`,
   rackdyn.validation.rom_error);
4. the mesh force spectra at the case's operating point with f_m and the sidebands
   f_m +- k f_r marked, and the located peaks (:func:`mesh_spectra_section`);
5. the grade and speed sweeps, each quantity of :data:`QUANTITIES` as a figure and a table
   (:func:`sweep_section`);
6. the comparison with the values the study reports side by side with the ratio, the static
   balance check and the ride and safety indices against the study's statements
   (:func:`study_comparison_section`);
7. the flexible track: its point receptance (:func:`receptance_section`,
   rackdyn.validation.flexible_track) and the lumped against the flexible track
   (rackdyn.validation.track_comparison.add_track_sections);
8. the drive configurations (rackdyn.validation.drive_report), followed by descent and
   braking: a descent sweep and emergency stops (rackdyn.validation.descent_report, a heading
   without a number);
9.-10. the design studies and the sensitivity screening (rackdyn.validation.study_report);
11. strength and life: stresses, K_v,sim against ISO's K_v, damage per year of pinion, rack
    tooth and fastener over the sweeps (rackdyn.validation.strength_report).

Above the contents list, :func:`summary_section` puts the figures an engineer would quote
(mesh force at the case's operating point, peak wheel forces, Sperling and Q/P against their
limits, the ratios to the study), each linked to its section (:func:`heading_id`). Log-scale
spectra stop at a floor chosen from the signal (:func:`log_floor`), said in their captions.

A section writes through the page it is given: ``page.h``, ``page.p``, ``page.pre``,
``page.figure(fig, name, caption)``, ``page.table(df, name, caption)`` and ``page.top(html)``
(above the contents list) (the page of
:mod:`rackdyn.app.report`, which writes every file atomically), and ``page.out`` / ``page.files``
for the raw CSV files it adds.
"""

from __future__ import annotations

import html
import io
import re

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write_text
from rackdyn.rom.analysis.statics import static_mesh_force

from .reference import STUDY, study_reference

__all__ = [
    "FORCE_SPECTRUM_FLOOR",
    "QUANTITIES",
    "STIFFNESS_SPECTRUM_FLOOR",
    "heading_id",
    "log_floor",
    "summary_section",
    "summary_table",
    "fourier_section",
    "geometry_section",
    "mesh_peaks",
    "mesh_spectra_section",
    "pivot",
    "receptance_section",
    "rom_error_section",
    "stiffness_section",
    "study_comparison",
    "study_comparison_section",
    "sweep_section",
]

#: Sweep quantities shown in the report: (quantity, label, unit, scale).
QUANTITIES = [
    ("mesh_force_mean", "mesh force, mean", "kN", 1e-3),
    ("mesh_force_rms", "mesh force, RMS about the mean", "kN", 1e-3),
    ("pinion_angular_acceleration_rms", "pinion angular acceleration, RMS", "rad/s^2", 1.0),
    ("wheel_vertical_force_max", "largest wheel vertical force", "kN", 1e-3),
    ("wheel_lateral_force_max", "largest wheel lateral force", "kN", 1e-3),
    ("car_body_acceleration_vertical_centre_rms", "car body vertical acceleration (centre), RMS",
     "m/s^2", 1.0),
    ("car_body_acceleration_lateral_centre_rms", "car body lateral acceleration (centre), RMS",
     "m/s^2", 1.0),
    ("sperling_vertical_max", "Sperling index, vertical (largest floor point)", "-", 1.0),
    ("sperling_lateral_max", "Sperling index, lateral (largest floor point)", "-", 1.0),
    ("derailment_coefficient_max", "derailment coefficient Q/P, largest", "-", 1.0),
    ("derailment_coefficient_leading_max", "Q/P, leading wheelsets, largest", "-", 1.0),
    ("derailment_coefficient_trailing_max", "Q/P, trailing wheelsets, largest", "-", 1.0),
    ("wheel_load_reduction_rate_max", "wheel load reduction rate dP/P_mean, largest", "-", 1.0),
    ("wheelset_lateral_force_trailing_rms", "wheelset lateral force, trailing, RMS", "kN",
     1e-3),
    ("flange_contact_share_max", "share of time in flange contact (worst wheelset)", "-", 1.0),
    ("axle_load_transfer_bogie_1_percent", "axle load transfer, front bogie", "% of P0", 1.0),
]


#: Floor of the log-scale stiffness spectra, as a fraction of the largest line: the analytical
#: curve's smallest line over a bay is 4.6e-4 of its largest (default case), while the ISO
#: curve, which has no support term, has only numerical noise (1e-15 and below) between its
#: engagement lines.
STIFFNESS_SPECTRUM_FLOOR = 1e-4
#: Floor of the log-scale mesh force spectra, as a fraction of the largest line: the broadband
#: response to the track irregularity lies at 2.5e-5 (1st percentile) to 5.6e-4 (median) of
#: the mesh line (default case, 20 s, Hann window); below 1e-5 are the window's leakage nulls.
FORCE_SPECTRUM_FLOOR = 1e-5


def log_floor(ax, largest: float, fraction: float) -> float:
    """Set the lower limit of a log-scale axis to ``fraction`` of the ``largest`` line (same
    unit as the plot); returns the floor. A spectrum's numerical noise (1e-15 of the lines)
    would otherwise set the scale and squeeze the lines into the top of the plot."""
    floor = float(largest) * fraction
    if floor > 0.0 and np.isfinite(floor):
        ax.set_ylim(bottom=floor)
    return floor


def heading_id(text: str) -> str:
    """The id of a report heading: its number ("6. Comparison with the study" -> ``s6``,
    "7.3 ..." -> ``s7-3``, "6" -> ``s6``), or a slug of its words without one."""
    m = re.match(r"\s*(\d+(?:\.\d+)*)\.?(?:\s|$)", text)
    if m:
        return "s" + m.group(1).replace(".", "-")
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def study_comparison(table: pd.DataFrame) -> pd.DataFrame:
    """The grade sweep's mesh force mean and RMS against the study, with the ratios.

    ``table``: a tidy sweep table (rackdyn.app.sweep.collect). Index (quantity,
    grade_permille, method); columns ``model_kN``, ``study_kN``
    (:func:`rackdyn.validation.reference.study_reference` at the sweep's grade and speed) and
    ``ratio_model_to_study``; NaN where the study reports nothing (outside its grades, or at
    another speed).
    """
    grade_rows = table[table.sweep == "grade"]
    speed_kmh = float(grade_rows.speed_kmh.iloc[0]) if len(grade_rows) else float("nan")
    rows = []
    for quantity in ("mesh_force_mean", "mesh_force_rms"):
        df = pivot(table, "grade", quantity)
        for g in df.index:
            ref_v = study_reference(quantity, g, speed_kmh)
            ref_v = float("nan") if ref_v is None else ref_v
            for m in df.columns:
                rows.append({"quantity": quantity, "grade_permille": g, "method": m,
                             "model_kN": df.loc[g, m] / 1e3, "study_kN": ref_v / 1e3,
                             "ratio_model_to_study": df.loc[g, m] / ref_v})
    return pd.DataFrame(rows).set_index(["quantity", "grade_permille", "method"])


def pivot(table: pd.DataFrame, sweep: str, quantity: str) -> pd.DataFrame:
    """Values of one quantity along one sweep of a tidy sweep table (rackdyn.app.sweep.collect):
    index = grade [permille] or speed [km/h], columns = methods."""
    axis = "grade_permille" if sweep == "grade" else "speed_kmh"
    sel = table[(table.sweep == sweep) & (table.quantity == quantity)]
    return sel.pivot_table(index=axis, columns="method", values="value").sort_index()


def _write_csv(page, name: str, df: pd.DataFrame) -> None:
    """A raw table next to the page's own (``tables/<name>.csv``), written atomically."""
    path = page.out / "tables" / f"{name}.csv"
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.9g")
    atomic_write_text(path, buf.getvalue())
    page.files.append(path)


def mesh_peaks(freq, amp, speed: float, pitch: float, support_spacing: float) -> pd.DataFrame:
    """The mesh line f_m = v / p, its sidebands f_m +- k v / L (k = 1, 2) and the support lines
    k v / L (k = 1, 2) located in a mesh force spectrum [N] (speed [m/s], pitch and support
    spacing [m]; rackdyn.rom.analysis.spectra.find_mesh_peaks)."""
    from rackdyn.rom.analysis.spectra import find_mesh_peaks

    return find_mesh_peaks(freq, amp, speed / pitch, speed / support_spacing, n_sidebands=2,
                           n_support_harmonics=2, units="N")


def geometry_section(page, geo) -> None:
    """Section 1: the geometry summary (rackdyn.meshes.geometry.geometry_summary)."""
    from rackdyn.meshes.geometry import geometry_summary

    page.h("1. Geometry")
    page.pre(geometry_summary(geo))


def stiffness_section(page, case: Case, geo, curves: dict) -> None:
    """Section 2: the curves k_m(x) [N/m] of ``curves`` ({method: StiffnessCurve over a bay},
    the first the reference of the ratios), their spatial spectra and the bay summary
    (rackdyn.rom.analysis.bay_curve), and each curve as CSV."""
    import matplotlib.pyplot as plt
    from rackdyn.rom.analysis.bay_curve import bay_summary, curve_spectrum

    p, L = geo.pitch, case.supports.spacing
    first = next(iter(curves.values()))
    page.h("2. Mesh stiffness over a support bay")
    fig, ax = plt.subplots(figsize=(9, 4))
    for m, c in curves.items():
        ax.plot(c.position, c.mesh_stiffness / 1e6, label=m)
    for s in geo.support_positions:
        ax.axvline(s, color="0.6", lw=0.8, ls=":")
    ax.set(xlabel="pinion position along the rack x [m]", ylabel="mesh stiffness k_m [N/um]",
           xlim=(first.position[0], first.position[0] + L))
    ax.legend()
    page.figure(fig, "stiffness_curves", "Mesh stiffness k_m(x) of the three methods over one "
                "support bay (dotted: supports).")
    fig, ax = plt.subplots(figsize=(9, 4))
    largest = 0.0
    for m, c in curves.items():
        f, a = curve_spectrum(c)
        ax.semilogy(f[1:], a[1:] / 1e6, ".-", label=m)
        largest = max(largest, float(np.max(a[1:])) / 1e6)
    log_floor(ax, largest, STIFFNESS_SPECTRUM_FLOOR)
    for k, lab in ((1 / L, "1/L"), (1 / p, "1/p"), (2 / p, "2/p")):
        ax.axvline(k, color="0.5", ls="--", lw=0.8)
        ax.text(k, ax.get_ylim()[1], lab, ha="center", va="bottom", fontsize=8)
    ax.set(xlabel="spatial frequency [1/m]", ylabel="amplitude [N/um]", xlim=(0, 35))
    ax.legend()
    page.figure(fig, "stiffness_spectra", "Amplitude spectrum of k_m(x) over the bay: tooth "
                "engagement at 1/p and its harmonics, rack support at 1/L. Log scale down to "
                f"{STIFFNESS_SPECTRUM_FLOOR:g} of the largest line: below it lies only the "
                "numerical noise of the sampled curves (the ISO curve, without a support term, "
                "has nothing else between its engagement lines).")
    rows = []
    for m, c in curves.items():
        summary = bay_summary(c, L)
        rows.append({"method": m, "mean_N_per_um": summary.mean / 1e6,
                     "min_N_per_um": summary.min / 1e6, "max_N_per_um": summary.max / 1e6,
                     "amplitude_1_per_L_N_per_um": summary.amplitude_1_per_L / 1e6,
                     "amplitude_1_per_p_N_per_um": summary.amplitude_1_per_p / 1e6,
                     "mean_ratio_to_analytical": summary.mean / first.mean})
    page.table(pd.DataFrame(rows).set_index("method"), "stiffness_summary",
               "Mesh stiffness summary over one support bay")
    for m, c in curves.items():
        _write_csv(page, f"stiffness_curve_{m}", c.to_dataframe())


def fourier_section(page, case: Case, curves: dict, series: dict) -> None:
    """Section 3: each curve with its Fourier series ({method: FourierSeries}) and the fit
    residuals; the coefficients as ``tables/fourier_<method>.csv``."""
    import matplotlib.pyplot as plt

    L = case.supports.spacing
    page.h("3. Fourier series (reduced-order model)")
    fig, axes = plt.subplots(len(curves), 1, figsize=(9, 2.6 * len(curves)), sharex=True,
                             squeeze=False)
    fit_rows = []
    for ax, m in zip(axes[:, 0], curves, strict=True):
        c, s = curves[m], series[m]
        ax.plot(c.position, c.mesh_stiffness / 1e6, color="0.6", lw=2, label=f"{m} curve")
        xs = np.linspace(c.position[0], c.position[0] + L, 2000)
        ax.plot(xs, s.evaluate_space(xs) / 1e6, lw=1, label=f"series, {len(s.frequencies)} "
                f"terms, RMS residual {s.rms_residual_percent:.2f} %")
        ax.set(ylabel="k_m [N/um]")
        ax.legend(fontsize=8, loc="lower right")
        fit_rows.append({"method": m, "terms": len(s.frequencies), "k0_N_per_um": s.k0 / 1e6,
                         "rms_residual_percent_of_k0": s.rms_residual_percent,
                         "max_residual_percent_of_k0": s.max_residual_percent})
        df = s.to_dataframe()
        df.attrs = {}
        _write_csv(page, f"fourier_{m}", df)
    axes[-1, 0].set(xlabel="pinion position x [m]")
    page.figure(fig, "fourier_fit", "Each curve and its Fourier series (harmonics n/p + m/L, "
                "fewest terms reaching the case's RMS target).")
    page.table(pd.DataFrame(fit_rows).set_index("method"), "fourier_fit",
               "Fourier fit residuals (coefficients: tables/fourier_<method>.csv)")


def rom_error_section(page, case: Case, curves: dict, series: dict, track: str,
                      duration: float, targets, workers: int) -> None:
    """Section 3.1: the ROM error table (rackdyn.validation.rom_error); ``case`` already on
    the named ``track`` model (rackdyn.validation.track_comparison.track_case), ``duration``
    [s] per run, ``targets`` further RMS targets [% of k0]."""
    from .rom_error import rom_error_table, rom_error_text

    page.h("3.1 The reduced-order model's own error: series against the full table", 3)
    err = rom_error_table(case, curves, series, duration=duration,
                          targets_percent=targets, workers=workers)
    page.table(err, "rom_error", f"Mesh force RMS and pinion angular acceleration RMS with "
               f"the fitted Fourier series against the full stiffness table, each method, "
               f"{case.operation.grade * 1e3:g} permille at {case.operation.speed * 3.6:g} km/h,"
               f" {track} track, {duration:g} s per run; error = 100 (series / table - 1) [%]; "
               f"terms: series terms or table samples")
    page.p(html.escape(rom_error_text(err, track)))


def mesh_spectra_section(page, case: Case, geo, histories: dict) -> None:
    """Section 4: the front pinion's mesh force spectrum at the case's operating point for
    each method (``histories``: {method: labelled histories, xarray.Dataset}), f_m and its
    sidebands marked,
    and the located peaks (:func:`mesh_peaks`)."""
    import matplotlib.pyplot as plt
    from rackdyn.rom.analysis.spectra import channel_spectrum

    p, L = geo.pitch, case.supports.spacing
    v = case.operation.speed
    f_m, f_r = v / p, v / L
    page.h("4. Mesh force spectra")
    page.p(f"At {v * 3.6:g} km/h: mesh frequency f_m = v/p = {f_m:.2f} Hz, support frequency "
           f"f_r = v/L = {f_r:.2f} Hz.")
    fig, axes = plt.subplots(len(histories), 1, figsize=(9, 2.6 * len(histories)), sharex=True,
                             squeeze=False)
    peak_tables = []
    for ax, (method, hist) in zip(axes[:, 0], histories.items(), strict=True):
        freq, amp = channel_spectrum(hist, "mesh_force", pinion=1)
        ax.semilogy(freq, amp / 1e3, lw=0.8, label=method)
        shown = (freq > 0) & (freq <= 2.5 * f_m)
        log_floor(ax, float(np.max(amp[shown], initial=0.0)) / 1e3, FORCE_SPECTRUM_FLOOR)
        for k in range(-2, 3):
            ax.axvline(f_m + k * f_r, color="r" if k == 0 else "orange", lw=0.7, ls="--")
        ax.set(ylabel="amplitude [kN]", xlim=(0, 2.5 * f_m))
        ax.legend(loc="upper right")
        pk = mesh_peaks(freq, amp, v, p, L)
        pk.insert(0, "method", method)
        peak_tables.append(pk)
    axes[-1, 0].set(xlabel="frequency [Hz]")
    page.figure(fig, "mesh_force_spectra", "Amplitude spectrum of the front pinion's mesh "
                "force (Hann window); red: f_m, orange: f_m +- f_r, f_m +- 2 f_r. Log scale "
                f"down to {FORCE_SPECTRUM_FLOOR:g} of the largest line in view (the track "
                "irregularity's broadband response lies above it; below it, the window's "
                "leakage nulls).")
    peaks = pd.concat(peak_tables, ignore_index=True)
    cols = ["method", "label", "nominal_frequency_Hz", "found", "found_frequency_Hz",
            "amplitude", "peak_to_background"]
    page.table(peaks[cols].set_index(["method", "label"]), "mesh_force_peaks",
               "Located mesh force peaks (amplitude in N; found: a local maximum at least 4x "
               "the neighbouring spectrum's median)")


def sweep_section(page, table: pd.DataFrame) -> None:
    """Section 5: each quantity of :data:`QUANTITIES` along the grade and the speed sweep of
    a tidy sweep table, as a figure (the study's values dashed where it gives them) and a
    table."""
    import matplotlib.pyplot as plt

    page.h("5. Grade and speed sweeps")
    for sweep, axis_label in (("grade", "grade [permille]"), ("speed", "speed [km/h]")):
        for quantity, label, unit, scale in QUANTITIES:
            df = pivot(table, sweep, quantity)
            if df.empty:
                continue
            fig, ax = plt.subplots(figsize=(6.5, 3.4))
            for m in df.columns:
                ax.plot(df.index, df[m] * scale, "o-", label=m)
            if sweep == "grade" and quantity in ("mesh_force_mean", "mesh_force_rms"):
                g = np.array(sorted(STUDY[quantity]))
                ax.plot(g, [STUDY[quantity][x] * scale for x in g], "k--", label="study")
            ax.set(xlabel=axis_label, ylabel=f"{label} [{unit}]")
            ax.legend(fontsize=8)
            page.figure(fig, f"{sweep}_{quantity}", f"{label} against {sweep}")
            page.table(df, f"{sweep}_{quantity}", f"{label} [{'N' if unit == 'kN' else unit}] "
                       f"against {axis_label}")


def study_comparison_section(page, case: Case, table: pd.DataFrame, curves: dict) -> None:
    """Section 6: the grade sweep against the study (:func:`study_comparison`), the static
    balance (rackdyn.rom.analysis.statics.static_mesh_force), the largest Sperling index and
    Q/P against the study's statements, and the discussion of the differences."""
    page.h("6. Comparison with the study")
    cmp_df = study_comparison(table)
    page.table(cmp_df, "study_comparison", "Grade sweep at the case speed against the study "
               "(study values between 50 and 250 permille interpolated linearly, as the study "
               "describes them; none outside, nor at another speed)")
    means = pivot(table, "grade", "mesh_force_mean")
    stat = []
    for g in means.index:
        need = static_mesh_force(case, g * 1e-3)
        for m in means.columns:
            got = means.loc[g, m]
            stat.append({"grade_permille": g, "method": m, "static_N": need, "model_N": got,
                         "ratio": got / need})
    page.table(pd.DataFrame(stat).set_index(["grade_permille", "method"]), "static_balance",
               "Static check: mean mesh force against (m g sin(theta) + running resistance) / "
               "(pinions x cos(alpha))")
    ride = table[table.quantity.isin(["sperling_vertical_max", "sperling_lateral_max",
                                      "derailment_coefficient_max"])]
    worst = ride.groupby(["quantity", "method"]).value.max().unstack()
    worst["study_limit"] = [STUDY["derailment_coefficient_max"] if q.startswith("derail")
                            else STUDY["sperling_max"] for q in worst.index]
    page.table(worst, "ride_safety_worst", "Largest Sperling index and Q/P over both sweeps "
               "against the study's statements (Sperling below 2.5, Q/P below 0.8)")
    page.p(_discussion(case, curves, cmp_df, worst))


#: Sections the summary links to (their numbers, :func:`heading_id`).
SWEEP_SECTION, STUDY_SECTION = "5", "6"


def _at_point(table: pd.DataFrame, quantity: str, grade_permille: float, speed_kmh: float
              ) -> pd.Series:
    """{method: value} of ``quantity`` at one operating point of a tidy sweep table."""
    sel = table[(table.quantity == quantity)
                & np.isclose(table.grade_permille, grade_permille, rtol=0, atol=1e-6)
                & np.isclose(table.speed_kmh, speed_kmh, rtol=0, atol=1e-6)]
    return sel.groupby("method", sort=False).value.first()


def _largest(table: pd.DataFrame, quantity: str) -> tuple[pd.Series, pd.Series]:
    """({method: largest value over both sweeps}, {method: "g permille, v km/h" where})."""
    sel = table[table.quantity == quantity]
    rows = sel.loc[sel.groupby("method", sort=False).value.idxmax()]
    where = {r.method: f"{r.grade_permille:g} permille, {r.speed_kmh:g} km/h"
             for r in rows.itertuples()}
    return rows.set_index("method").value, pd.Series(where)


def summary_table(case: Case, table: pd.DataFrame) -> pd.DataFrame:
    """The figures an engineer would quote from a report's sweeps, one row each.

    ``table``: the report's tidy sweep table (rackdyn.app.sweep.collect). Rows: the mean and
    the RMS mesh force per pinion at the case's operating point [N], the largest wheel
    vertical and lateral forces over both sweeps [N], the largest Sperling indices and Q/P
    over both sweeps [-], and the ratios of the mean and RMS mesh force to the study over
    the grade sweep (lowest and highest). Columns: one per method (the value, NaN where the
    sweeps lack it), ``unit``, ``reference`` (the limit, the statics or the study's value, in
    words), ``where`` (the operating point of the largest values) and ``section`` (the
    number of the report section that shows it, linked by :func:`heading_id`).
    """
    from rackdyn.rom.analysis.running_safety import nadal_limit

    op = case.operation
    g0, v0 = op.grade * 1e3, op.speed * 3.6
    methods = list(dict.fromkeys(table.method))
    point = f"{g0:g} permille, {v0:g} km/h"
    rows = []

    def row(figure, values, unit, reference, section, where=None, group=None):
        values = pd.Series(values, dtype=float).reindex(methods)
        if isinstance(where, pd.Series):  # said once if the same for every method
            where = (where.iloc[0] if where.nunique() == 1 and len(where) == len(methods)
                     else "; ".join(f"{m}: {w}" for m, w in where.items()))
        rows.append({"figure": figure, **values.to_dict(), "unit": unit,
                     "reference": reference, "where": where or "", "section": section,
                     "group": group or figure})

    study_mean = study_reference("mesh_force_mean", g0, v0)
    study_rms = study_reference("mesh_force_rms", g0, v0)
    statics = static_mesh_force(case, op.grade)
    row("mean mesh force per pinion", _at_point(table, "mesh_force_mean", g0, v0), "N",
        f"statics {statics / 1e3:.2f} kN"
        + (f"; study {study_mean / 1e3:.2f} kN" if study_mean is not None else ""),
        SWEEP_SECTION, point)
    row("RMS mesh force about the mean", _at_point(table, "mesh_force_rms", g0, v0), "N",
        f"study {study_rms / 1e3:.2f} kN" if study_rms is not None else "", SWEEP_SECTION,
        point)
    for quantity, label in (("wheel_vertical_force_max", "largest wheel vertical force"),
                            ("wheel_lateral_force_max", "largest wheel lateral force")):
        values, where = _largest(table, quantity)
        row(label, values, "N", "", SWEEP_SECTION, where)
    limit_s, limit_q = STUDY["sperling_max"], STUDY["derailment_coefficient_max"]
    nadal = nadal_limit(case.track.flange_angle, case.track.friction_coefficient)
    for quantity, label, reference in (
            ("sperling_vertical_max", "Sperling index, vertical, largest",
             f"below {limit_s:g} (the study)"),
            ("sperling_lateral_max", "Sperling index, lateral, largest",
             f"below {limit_s:g} (the study)"),
            ("derailment_coefficient_max", "derailment coefficient Q/P, largest",
             f"below {limit_q:g} (the study); Nadal's limit {nadal:.2f}")):
        values, where = _largest(table, quantity)
        row(label, values, "-", reference, STUDY_SECTION, where)
    cmp_df = study_comparison(table)
    for quantity, label in (("mesh_force_mean", "mean"), ("mesh_force_rms", "RMS")):
        ratio = cmp_df.xs(quantity, level="quantity")["ratio_model_to_study"].dropna()
        by = ratio.groupby(level="method")
        group = f"{label} mesh force / the study's, over the grade sweep"
        for fn, which in ((by.min, "lowest"), (by.max, "highest")):
            row(f"{label} mesh force / the study's, {which} over the grade sweep", fn(), "-",
                "1 = the study's value", STUDY_SECTION, group=group)
    return pd.DataFrame(rows).set_index("figure")


def _format(value: float, unit: str) -> str:
    if not np.isfinite(value):
        return "&ndash;"
    return f"{value / 1e3:.2f} kN" if unit == "N" else f"{value:.2f}"


def summary_section(page, case: Case, table: pd.DataFrame) -> pd.DataFrame:
    """The summary above the contents list (:func:`summary_table`, each figure linked to its
    section) and ``tables/summary.csv``; returns the table."""
    df = summary_table(case, table)
    _write_csv(page, "summary", df.drop(columns="group").reset_index())
    methods = [c for c in df.columns
               if c not in ("unit", "reference", "where", "section", "group")]
    head = "".join(f"<th>{html.escape(m)}</th>" for m in methods)
    body = []
    for group, rows in df.groupby("group", sort=False):  # lowest and highest as one range
        r = rows.iloc[0]
        link = f"<a href='#{heading_id(r.section)}'>{html.escape(group)}</a>"
        cells = "".join(
            f"<td>{' to '.join(dict.fromkeys(_format(v, r.unit) for v in rows[m]))}</td>"
            for m in methods)
        body.append(f"<tr><th class='figure'>{link}</th>{cells}"
                    f"<td class='reference'>{html.escape(r.reference)}</td>"
                    f"<td class='where'>{html.escape(r['where'])}</td></tr>")
    op = case.operation
    page.top(
        "<section id='summary' aria-label='Summary'><h2>Summary</h2>"
        f"<p class='caption'>The figures to quote, each linked to the section that shows it: "
        f"mesh force at the case's operating point ({op.grade * 1e3:g} permille, "
        f"{op.speed * 3.6:g} km/h), the largest values over both sweeps and where they "
        f"occur, the ratios to the study (<a href='tables/summary.csv'>CSV</a>).</p>"
        f"<table class='summary'><tr><th>figure</th>{head}<th>limit or reference</th>"
        f"<th>where</th></tr>{''.join(body)}</table></section>")
    return df


def receptance_section(page, case: Case) -> pd.DataFrame:
    """Section 7 and 7.1: the flexible track's point receptance with the closed forms
    (rackdyn.validation.flexible_track); returns the receptance table [m/N]."""
    from .flexible_track import receptance_figure, receptance_table

    page.h("7. Flexible track")
    page.h("7.1 Point receptance", 3)
    rec = receptance_table(case)
    page.figure(receptance_figure(rec), "track_receptance", "Point receptance of the flexible "
                "track (rackdyn.rom.track.flexible) with the closed forms: the rail against the "
                "infinite beam on the smeared seat columns, the rack (its support motion; its "
                "bending between supports is in k_m) against the long bar on the smeared "
                "sleepers. The report's sweeps use the case's track model.")
    page.table(rec, "track_receptance", "Point receptance magnitudes [m/N]", "%.4e")
    return rec


def _discussion(case, curves, cmp_df, worst) -> str:
    """Why the model and the study differ, with the figures of this run."""
    ana = curves.get("analytical")
    parts = []
    mean_ratio = cmp_df.xs("mesh_force_mean", level="quantity")["ratio_model_to_study"]
    rms_ratio = cmp_df.xs("mesh_force_rms", level="quantity")["ratio_model_to_study"]
    from rackdyn.rom.vehicle.bodies import build_vehicle

    vehicle = build_vehicle(case)
    mass, n_pinions = vehicle.total_mass, len(vehicle.pinions)
    lo, hi = static_mesh_force(case, 0.05), static_mesh_force(case, 0.25)
    parts.append(
        f"<b>Mesh force mean.</b> The model's mean mesh force is {mean_ratio.min():.2f} to "
        f"{mean_ratio.max():.2f} times the study's. The model's value is what statics "
        f"requires (table 'static balance'): the grade force of the {mass:,.0f} kg vehicle "
        "plus its running resistance, shared by the pinions and taken along the line of "
        "action. The study's 6 kN at 50 permille and 27 kN at 250 permille are below that "
        f"share for {n_pinions} pinions ({lo / 1e3:.1f} and {hi / 1e3:.1f} kN "
        "normal force); the likely cause is a different pinion count or force definition "
        "(e.g. the wheels carrying part of the grade by adhesion), which the study's summary "
        "does not give.")
    parts.append(
        f"<b>Mesh force RMS.</b> The ratio to the study is {rms_ratio.min():.2f} to "
        f"{rms_ratio.max():.2f}. The fluctuation about the mean follows the stiffness "
        f"fluctuation, because the large pinion inertia ({vehicle.pinions[0].inertia:.0f} "
        "kg m^2) keeps the transmission error almost constant within a mesh period. ")
    if ana is not None:
        rel = np.std(ana.mesh_stiffness) / ana.mean
        parts.append(
            f"Here the analytical k_m(x) fluctuates by {100 * rel:.0f} % RMS of its mean, "
            f"mostly from the rack bar ({case.gear.face_width * 1e3:g} x "
            f"{case.rack.base_height * 1e3:g} mm on {case.supports.spacing:g} m spans, "
            "bottom-fibre supports) whose "
            "bending and the moment of the longitudinal tooth force make the support "
            "modulation as large as the engagement modulation. A stiffer rack section or "
            "elastic fastening in the study would explain a smaller RMS.")
    ok_s = (worst.loc[[q for q in worst.index if q.startswith("sperling")]]
            .drop(columns="study_limit") < 2.5).all().all()
    ok_q = (worst.loc[[q for q in worst.index if q.startswith("derail")]]
            .drop(columns="study_limit") < 0.8).all().all()
    from rackdyn.rom.analysis.running_safety import nadal_limit

    nadal = nadal_limit(case.track.flange_angle, case.track.friction_coefficient)
    parts.append(
        f"<b>Ride and safety.</b> Sperling below 2.5 at every point: "
        f"{'yes' if ok_s else 'no'}; Q/P below 0.8: {'yes' if ok_q else 'no'} (study: both "
        "hold). Q/P is per wheel from its total contact forces (tread plus flange, the "
        "flange's vertical component at its angle in P), towards the wheel's own flange; "
        f"Nadal's limit for the {np.degrees(case.track.flange_angle):g} deg flange and "
        f"mu = {case.track.friction_coefficient:g} is {nadal:.2f}. The suspension geometry the "
        "study does not give (wheelbase, spring spacing, "
        "track parameters) are documented typical values, so these indices are not expected "
        "to match the study's numbers, only its statements.")
    parts.append(
        "<b>Stiffness methods.</b> The engagement-only ISO force element has no line at 1/L "
        "(no support term), so its mesh force spectrum has no f_m +- f_r sidebands; the "
        "analytical and FE curves carry the support modulation, as the study reports.")
    return "</p><p>".join(parts)
