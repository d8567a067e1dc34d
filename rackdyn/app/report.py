"""The comparison report's orchestration: ``rackdyn report [--case FILE] --out DIR``.

:func:`build_report` computes what the report shows and hands it to the section builders of
:mod:`rackdyn.validation` in order: the stiffness curves of the methods and their Fourier
series, the grade and speed sweeps of every method (with the histories of the case's
operating point), the same sweeps of one method on the lumped and on the flexible track, the
drive configurations, descent and braking (rackdyn.validation.descent_report) and the design
studies, run or collected through the resumable runners
(:mod:`rackdyn.app.sweep`, :mod:`rackdyn.app.study`), and the strength and life of every
sweep point, evaluated inside the sweep (rackdyn.validation.strength_report). The sections
are listed in
:mod:`rackdyn.validation.sections`.

The page is a self-contained HTML file (``index.html``: the template ``report.html`` with the
style sheet ``report.css`` inlined, both package data beside this module) with PNG figures
(``figures/``) and CSV tables (``tables/``). Every file is written through a temporary file
and a rename. The template and the style sheet are not part of any result key: editing them
leaves the sweep and study parts reusable (rackdyn.meshes.provenance.code_version).
"""

from __future__ import annotations

import html
import io
import os
import pickle
import string
import time
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import pandas as pd

from rackdyn.fem.methods import METHODS
from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write_bytes, atomic_write_text, deferred_writes
from rackdyn.validation.reference import STUDY
from rackdyn.validation.track_comparison import TRACK_MODELS, track_case

__all__ = ["FIGURE_VARIABLES", "ROM_ERROR_DURATION_S", "build_report", "reference_histories",
           "run_track_sweeps"]

#: The variables of the kept histories the report's figures read (the front pinion's mesh
#: force spectra, rackdyn.validation.sections and rackdyn.validation.track_comparison; the
#: stress histories of rackdyn.validation.strength_report need the pinion's position): what
#: the report keeps of its reference points unless ``full_histories`` (all channels, about
#: 40 MB per point of 20 s; the summary tables are complete either way).
FIGURE_VARIABLES = ("mesh_force", "pinion_rack_position")

#: Simulated time of each ROM error run [s] (rackdyn.validation.rom_error): 9 flexible-track
#: runs (3 methods x series, finer series, table) of 5 s cost about 40 s of CPU (the compiled
#: flexible loop: 15.5 s per 20 s simulated at load 7 on 2 cores), 20 s runs would cost
#: 150 s; over 5 s at 30 km/h the pinion crosses 70 support bays, and series and table see
#: the same irregularity sample.
ROM_ERROR_DURATION_S = 5.0


def _package_text(name: str) -> str:
    """A text file shipped beside this module (the page template or its style sheet)."""
    return resources.files("rackdyn.app").joinpath(name).read_text(encoding="utf-8")


def png_bytes(fig) -> bytes:
    """The report's PNG of a figure (110 dpi, tight bounding box); ``fig``: a matplotlib
    figure or its pickle (drawn on a worker process: rackdyn.rom.parallel.shared_submit)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if isinstance(fig, bytes):
        fig = pickle.loads(fig)  # noqa: S301 - this process's own figure
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


class _Page:
    """Collects HTML sections, figures and tables in the output directory.

    Every heading gets an id (:func:`rackdyn.validation.sections.heading_id`: "6. Comparison
    with the study" is ``#s6``) and an entry in the contents list; :meth:`top` adds HTML above
    the contents (the case line and the summary, written last but shown first).
    """

    def __init__(self, out: Path):
        self.out = out  # figures/ and tables/ are made by the first file written in each
        self.parts: list[str] = []
        self.tops: list[str] = []
        self.headings: list[tuple[int, str, str]] = []  # (level, id, text)
        self.files: list[Path] = []
        self.pending: list[tuple[Path, object]] = []  # figures rendering on a worker

    def h(self, text: str, level: int = 2) -> None:
        from rackdyn.validation.sections import heading_id

        ident = heading_id(text)
        if any(ident == i for _, i, _ in self.headings):
            ident = f"{ident}-{len(self.headings)}"
        self.headings.append((level, ident, text))
        self.parts.append(f"<h{level} id='{ident}'>{html.escape(text)}</h{level}>")

    def p(self, text: str) -> None:
        self.parts.append(f"<p>{text}</p>")

    def top(self, markup: str) -> None:
        """HTML shown above the contents list, in the order given."""
        self.tops.append(markup)

    def pre(self, text: str) -> None:
        self.parts.append(f"<pre>{html.escape(text)}</pre>")

    def figure(self, fig, name: str, caption: str) -> None:
        import matplotlib.pyplot as plt

        if not any(ax.has_data() for ax in fig.axes):
            raise RuntimeError(f"figure {name} has no data")
        path = self.out / "figures" / f"{name}.png"
        from rackdyn.rom.parallel import shared_submit

        # inside the report's shared pool a worker draws it while this process goes on
        # (the 48 figures took 84 of 1049 s of a loaded report here); else drawn now
        future = shared_submit(png_bytes, pickle.dumps(fig))
        if future is None:
            atomic_write_bytes(path, png_bytes(fig))
        else:
            self.pending.append((path, future))
        plt.close(fig)
        self.files.append(path)
        self.parts.append(f'<figure><img src="figures/{name}.png" alt="{html.escape(caption)}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def table(self, df: pd.DataFrame, name: str, caption: str, float_format="%.4g") -> None:
        path = self.out / "tables" / f"{name}.csv"
        buf = io.StringIO()
        df.to_csv(buf, index=True, float_format=float_format)
        atomic_write_text(path, buf.getvalue())
        self.files.append(path)
        body = df.to_html(float_format=lambda v: float_format % v, border=0)
        self.parts.append(f"<div class='table'><p class='caption'>{html.escape(caption)} "
                          f"(<a href='tables/{name}.csv'>CSV</a>)</p>{body}</div>")

    def contents(self) -> str:
        """The contents list: a link to every heading, subsections nested under theirs."""
        def items(heads) -> str:
            out, i = [], 0
            while i < len(heads):
                level, ident, text = heads[i]
                j = i + 1
                while j < len(heads) and heads[j][0] > level:
                    j += 1
                sub = items(heads[i + 1:j])
                out.append(f"<li><a href='#{ident}'>{html.escape(text)}</a>"
                           f"{f'<ul>{sub}</ul>' if sub else ''}</li>")
                i = j
            return "".join(out)

        return f"<ul>{items(self.headings)}</ul>"

    def write(self, title: str) -> Path:
        from rackdyn.rom.parallel import result_of

        for path, future in self.pending:  # the figures drawn on workers
            atomic_write_bytes(path, result_of(future))
        self.pending.clear()
        page = string.Template(_package_text("report.html")).substitute(
            title=html.escape(title), style=_package_text("report.css").strip(),
            top="\n".join(self.tops), contents=self.contents(), body="\n".join(self.parts))
        path = self.out / "index.html"
        atomic_write_text(path, page)
        return path


def _stage(msg: str, t0: float) -> None:
    print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", flush=True)


def build_report(case: Case, out_dir: str | os.PathLike,
                 methods: Sequence[str] = METHODS, *,
                 grades: Sequence[float] | None = None, speeds: Sequence[float] | None = None,
                 duration: float | None = None, workers: int | None = None,
                 progress: bool = True, fresh: bool = False,
                 dynamics_studies: bool = False, comparison_method: str | None = None,
                 comparison_duration: float | None = None,
                 rom_error_track: str = "flexible",
                 rom_error_duration: float | None = None,
                 rom_error_targets_percent: Sequence[float] = (1.0,),
                 max_memory: float | None = None,
                 full_histories: bool = False, rack_systems: bool | None = None) -> Path:
    """Build the whole comparison report; returns the path of ``index.html``.

    The sweep's parts go to ``out_dir/sweep`` and are resumed or refused as in
    :func:`rackdyn.app.sweep.run_sweep` (``fresh`` discards results of other inputs).

    Parameters
    ----------
    case : the case (SI)
    out_dir : output folder (``index.html``, ``figures/*.png``, ``tables/*.csv``, ``sweep/``)
    methods : stiffness methods, a subset of :data:`rackdyn.fem.methods.METHODS`
    grades : grade sweep values, tan(theta) [-] (default: the case's ``grade_sweep_permille``)
    speeds : speed sweep values [m/s] (default: the case's ``speed_sweep_kmh``)
    duration : simulated time per run [s] (default: the case's)
    workers : processes for the sweep (default: all cores)
    progress : print the stages and show progress bars
    fresh : discard sweep results of other inputs in ``out_dir/sweep`` instead of refusing
    dynamics_studies : also run the dynamics design studies and the sensitivity screening
        (:mod:`rackdyn.validation.study_report`; about 10 minutes on 2 cores)
    comparison_method : stiffness method of the lumped-against-flexible sweeps, the flexible
        spectrum and the flexible comparison with the study (default: the first of
        ``methods``)
    comparison_duration : simulated time per run of those sweeps [s] (default: ``duration``,
        else the case's)
    rom_error_track : track model of the ROM error runs, "lumped" or "flexible" (named
        explicitly, never the case's default)
    rom_error_duration : simulated time per ROM error run [s] (default
        :data:`ROM_ERROR_DURATION_S`; series and table run the same irregularity sample, so
        their difference needs no 20 s average)
    rom_error_targets_percent : further Fourier RMS residual targets [% of k0] whose series
        the ROM error study also runs (beside the case's target and the full table)
    max_memory : memory limit [bytes] (default: this machine's memory)

    Raises
    ------
    rackdyn.meshes.resources.MemoryLimitError, rackdyn.meshes.resources.DiskSpaceError
        (ValueErrors) before any work: the report's estimate
        (:func:`rackdyn.app.limits.report_estimate`) needs more memory than ``max_memory``
        or more disk than is free where ``out_dir`` is; while writing: the disk filled up.
        The page (``index.html``, ``figures/``, ``tables/``) is written as one group
        (:func:`rackdyn.meshes.files.deferred_writes`): after a failure it is as it was
        before the run, and the sweep and study parts that were done are kept, so a rerun
        resumes from them.
    full_histories : keep every channel of the reference points' histories (CLI
        ``--full-histories``); default: only the :data:`FIGURE_VARIABLES` the figures read
        (the folder stays under 30 MB)
    rack_systems : add the section "Rack systems" (rackdyn.validation.rack_systems_report:
        Strub, Riggenbach, Abt-2, Abt-3 under the case's vehicle and grade, and the case's
        rack with typical geometric errors; about 30 s); None (default): when the case's rack
        is not Strub (CLI ``--rack-systems``)
    """
    import matplotlib

    matplotlib.use("Agg")
    from .sweep import check_sweep_dir, sweep_inputs

    comparison_method = methods[0] if comparison_method is None else comparison_method
    if comparison_method not in methods:
        raise ValueError(f"comparison_method={comparison_method!r} is not allowed; allowed: "
                         f"one of the report's methods {tuple(methods)}")
    if rom_error_track not in TRACK_MODELS:
        raise ValueError(f"rom_error_track={rom_error_track!r} is not allowed; allowed: "
                         "'lumped' or 'flexible'")
    if case.vehicle.traction_mode == "adhesion":
        raise ValueError(
            "case.vehicle.traction_mode='adhesion' is not allowed for the report (it compares "
            "mesh forces, and adhesion-only traction engages no pinion); allowed: 'rack' or "
            "'mixed' (the report's section 8 shows the adhesion-only drive)"
        )
    from .limits import API, check_report_request

    check_report_request(case, methods, grades, speeds, duration, workers, max_memory,
                         out=out_dir, comparison_duration=comparison_duration, words=API,
                         history_variables=None if full_histories else FIGURE_VARIABLES)
    t0 = time.perf_counter()
    out = Path(out_dir)
    if not fresh:  # a sweep of other inputs is refused before any stiffness is computed
        check_sweep_dir(out / "sweep", sweep_inputs(case, duration))
    from rackdyn.rom.parallel import shared_pools

    # one pool of workers for every section's runs: each new worker imports the library and
    # loads the kernels (1.5-2 s of CPU) before its first task
    with deferred_writes(out / "index.html", out / "figures", out / "tables"), shared_pools():
        index = _build(case, out, methods=methods, grades=grades, speeds=speeds,
                       duration=duration, workers=workers, progress=progress, fresh=fresh,
                       dynamics_studies=dynamics_studies, comparison_method=comparison_method,
                       comparison_duration=comparison_duration,
                       rom_error_track=rom_error_track, rom_error_duration=rom_error_duration,
                       rom_error_targets_percent=rom_error_targets_percent,
                       max_memory=max_memory, full_histories=full_histories,
                       rack_systems=(case.rack.system != "strub" if rack_systems is None
                                     else bool(rack_systems)), t0=t0)
    _stage(f"report written: {index}", t0)
    return index


def _build(case, out, *, methods, grades, speeds, duration, workers, progress, fresh,
           dynamics_studies, comparison_method, comparison_duration, rom_error_track,
           rom_error_duration, rom_error_targets_percent, max_memory, full_histories,
           rack_systems=False, t0) -> Path:
    """The report's work (arguments of :func:`build_report`); returns index.html's path."""
    from rackdyn.fem.curve import curve_positions
    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.meshes.geometry import pinion_rack_geometry
    from rackdyn.rom.analysis.operating_points import OperatingPoint
    from rackdyn.rom.dynamics.simulate import read_histories
    from rackdyn.rom.stiffness.model import fit_curve
    from rackdyn.validation import sections
    from rackdyn.validation.descent_report import add_descent_section
    from rackdyn.validation.drive_report import add_drive_section, case_rows
    from rackdyn.validation.strength_report import (
        add_strength_refusal,
        add_strength_section,
        strength_refusal,
    )
    from rackdyn.validation.study_report import add_study_sections
    from rackdyn.validation.track_comparison import add_track_sections

    from .sweep import collect_life, histories_path, run_sweep, sweep_points

    page = _Page(out)
    geo = pinion_rack_geometry(case)
    op = case.operation
    page.top(f"<p>Case: <code>{html.escape(case.source)}</code>. Operating point of the spectra: "
           f"{op.grade * 1e3:g} permille at {op.speed * 3.6:g} km/h; FRA class "
           f"{op.track_class}, seed {op.seed}, {duration or op.duration:g} s per run.</p>")

    _stage("geometry", t0)
    sections.geometry_section(page, geo)

    curves, series = {}, {}
    for m in methods:
        _stage(f"stiffness: {m}", t0)
        n = None
        if m != "fe":
            n = len(curve_positions(geo, "bay", case.stiffness.positions_per_pitch))
        curves[m] = stiffness_curve(case, m, "bay", n, progress=progress,
                                    max_memory=max_memory)
        series[m] = fit_curve(curves[m], case)
    sections.stiffness_section(page, case, geo, curves)
    sections.fourier_section(page, case, curves, series)
    _stage(f"ROM error: series against table ({rom_error_track} track)", t0)
    sections.rom_error_section(page, track_case(case, rom_error_track), curves, series,
                               rom_error_track, rom_error_duration or ROM_ERROR_DURATION_S,
                               rom_error_targets_percent, workers or os.cpu_count() or 1)

    _stage("sweeps (grade and speed, every method)", t0)
    ref = [OperatingPoint(m, op.grade, op.speed) for m in methods]
    kept = None if full_histories else FIGURE_VARIABLES
    refusal = strength_refusal(case)  # e.g. Abt lamellae: the sweeps run without strength
    table = run_sweep(case, out / "sweep", methods, grades, speeds, duration=duration,
                      workers=workers, progress=progress, stiffness=series, keep_histories=ref,
                      history_variables=kept, fresh=fresh, max_memory=max_memory,
                      life=refusal is None)
    page.files.append(out / "sweep" / "sweep.csv")
    _stage("mesh force spectra", t0)
    sections.mesh_spectra_section(page, case, geo, {
        pt.method: read_histories(histories_path(out / "sweep", pt)) for pt in ref})
    sections.sweep_section(page, table)

    _stage("comparison with the study", t0)
    sections.study_comparison_section(page, case, table, curves)
    sections.summary_section(page, case, table)

    _stage("flexible track receptance", t0)
    rec = sections.receptance_section(page, case)
    _stage("lumped against flexible track", t0)
    dur = comparison_duration or duration
    reuse = (case, out / "sweep", duration, table)  # the report's sweep, if the same
    method = comparison_method
    track_table = run_track_sweeps(case, out, method, series[method], grades=grades,
                                   speeds=speeds, duration=dur, workers=workers,
                                   progress=progress, fresh=fresh, reuse=reuse,
                                   max_memory=max_memory, history_variables=kept)
    add_track_sections(page, case, method, series[method], rec, track_table,
                       {model: reference_histories(case, out, method, model, reuse, dur)
                        for model in TRACK_MODELS}, dur)

    _stage("drive configurations", t0)
    # the frame-mounted pinion of the mounting sweep is the case itself: its rows are the
    # sweep's at the case's grade (the same runs), so only the axle-mounted runs are made
    drive_speeds = [float(v) for v in (op.speed_sweep if speeds is None else speeds)]
    add_drive_section(page, case, series[methods[0]], STUDY["mesh_force_mean"],
                      duration=duration, speeds=drive_speeds,
                      workers=workers or os.cpu_count() or 1,
                      known=case_rows(table, methods[0], op.grade, drive_speeds))

    _stage("descent and braking", t0)
    add_descent_section(page, case, series[methods[0]], workers=workers or os.cpu_count() or 1)

    _stage("design studies and sensitivity", t0)
    add_study_sections(page, case, report_studies(case, out, dynamics=dynamics_studies,
                                                  workers=workers, progress=progress))

    _stage("strength and life", t0)
    if refusal is None:
        from .life import REPORT_DESCENT_DURATION_S, run_direction

        _, membership = sweep_points(case, methods, grades, speeds)
        descents = []
        down_s = min(REPORT_DESCENT_DURATION_S, duration or op.duration)
        if case.traffic.climbing_share < 1.0:  # the traffic's braked descents: short runs
            descents = run_direction(case, out / "sweep_descent", methods[0], "descent",
                                     stiffness=series[methods[0]], duration=down_s,
                                     workers=workers, fresh=fresh, progress=progress,
                                     max_memory=max_memory)
        add_strength_section(page, case, collect_life(out / "sweep", membership),
                             read_histories(histories_path(out / "sweep", ref[0])),
                             descents=descents, descent_duration=down_s)
    else:
        add_strength_refusal(page, refusal)
    if rack_systems:  # only when asked, or for a case whose rack is not Strub
        from rackdyn.validation.rack_systems_report import add_rack_systems_section

        _stage("rack systems", t0)
        add_rack_systems_section(page, case, speeds=speeds)
    return page.write("rackdyn comparison report")


# --------------------------------------------------------------------------- the runs


def run_track_sweeps(case: Case, out_dir, method: str, series, *, grades=None, speeds=None,
                     duration=None, workers=None, progress=False, fresh=False,
                     reuse: tuple | None = None, max_memory: float | None = None,
                     history_variables=None) -> pd.DataFrame:
    """Both sweeps of one stiffness method on both track models
    (rackdyn.validation.track_comparison.track_case).

    Each model's sweep goes to ``out_dir/track_<model>`` (resumed or refused as in
    :func:`rackdyn.app.sweep.run_sweep`) and keeps the histories of the case's operating point
    (for the spectrum, :func:`reference_histories`). ``reuse = (case, dir, duration, table)``
    names a sweep already run over the same grades and speeds (the report's, with its tidy
    table and the reference histories of ``method``): a track model whose case and duration
    are those takes its rows from that table, nothing reruns. ``history_variables``: the
    variables of the kept histories (None: all channels).

    Returns the tidy sweep table (rackdyn.app.sweep.collect) of both models with a first
    column ``track_model``.
    """
    from .sweep import run_sweep

    frames = []
    for model in TRACK_MODELS:
        c = track_case(case, model)
        if _reused(reuse, c, duration):
            table = reuse[3][reuse[3].method == method].reset_index(drop=True)
        else:
            table = run_sweep(c, Path(out_dir) / f"track_{model}", [method], grades, speeds,
                              duration=duration, workers=workers, progress=progress,
                              stiffness={method: series},
                              keep_histories=[_reference(c, method)],
                              history_variables=history_variables, fresh=fresh,
                              max_memory=max_memory)
        table.insert(0, "track_model", model)
        frames.append(table)
    return pd.concat(frames, ignore_index=True)


def _reused(reuse, case: Case, duration) -> bool:
    return reuse is not None and reuse[0] == case and reuse[2] == duration


def _reference(case: Case, method: str):
    from rackdyn.rom.analysis.operating_points import OperatingPoint

    return OperatingPoint(method, case.operation.grade, case.operation.speed)


def reference_histories(case: Case, out_dir, method: str, model: str,
                        reuse: tuple | None = None, duration=None):
    """Labelled histories (xarray.Dataset) of the case's operating point on ``model``
    written by :func:`run_track_sweeps` (same arguments)."""
    from rackdyn.rom.dynamics.simulate import read_histories

    from .sweep import histories_path

    c = track_case(case, model)
    folder = Path(reuse[1]) if _reused(reuse, c, duration) else Path(out_dir) / f"track_{model}"
    return read_histories(histories_path(folder, _reference(c, method)))


def study_result(name: str, case: Case, out: Path, run: bool, workers=None,
                 progress: bool = True):
    """(study, result) of a packaged study in ``out/studies/<name>``: run (``run``), or
    collected if every run of it is already there for this case (else the result is None)."""
    from .study import build_cases, collect, input_hash, load_study, run_study, study_file

    study = load_study(study_file(name))
    where = Path(out) / "studies" / name
    if run:
        return study, run_study(study, case, where, workers=workers, progress=progress)
    points, cases, X = build_cases(study, case)
    digests = [input_hash(c, study.stiffness, study.outputs) for c in cases]
    if all((where / "parts" / f"{d}.csv").exists() for d in digests):
        return study, collect(study, points, digests, X, where)
    return study, None


def report_studies(case: Case, out, *, dynamics: bool = False, workers=None,
                   progress: bool = True) -> dict:
    """{name: (study, result or None)} of the report's design studies: the stiffness studies
    always run (a few seconds); the dynamics studies and the screening run with ``dynamics``,
    else they are collected where their results are already in ``out/studies/``."""
    from rackdyn.validation.study_report import DYNAMICS_STUDIES, STIFFNESS_STUDIES

    return {name: study_result(name, case, Path(out), name in STIFFNESS_STUDIES or dynamics,
                               workers, progress)
            for name in STIFFNESS_STUDIES + DYNAMICS_STUDIES}
