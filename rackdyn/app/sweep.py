"""Grade and speed sweeps of the coupled dynamics, for each stiffness method.

Two sweeps (docs/theory/system.md): grade at the case speed (default 50-250 permille at 30 km/h) and
speed at the case grade (default 10-35 km/h at 100 permille), each for the stiffness methods
asked for (:data:`rackdyn.fem.methods.METHODS`). The mesh stiffness of each method is
computed once, fitted to its Fourier series (:func:`rackdyn.rom.stiffness.model.fit_curve`),
and the operating points are simulated and summarised by the library's one run function
(:func:`rackdyn.rom.analysis.operating_points.run_points`: simulate_batch and
:func:`rackdyn.rom.analysis.indices.simulation_indices`).

Output: one tidy table, one row per (method, sweep, operating point, quantity) with its value
and unit (``sweep.csv``). Each operating point is written to ``parts/`` as soon as it is done
(atomically), and a rerun with the same output directory skips the points that are there: an
interrupted sweep resumes where it stopped. A point shared by both sweeps (100 permille at
30 km/h by default) is simulated once.

Resume is keyed: ``sweep_inputs.json`` in the output directory records everything the parts
were made from: the case (without its operating point and sweep lists, which each part
carries itself), the duration and seed actually used, the fingerprint of each method's
stiffness model and the code version (:func:`rackdyn.meshes.provenance.code_version` of
meshes, fem and rom: the library code that computes a part; not this runner, the command
line, the report or the benchmarks, whose edits leave the parts reusable). Each part is
reused only if its key (a hash of those inputs and its exact grade, speed and method) is the
one recorded. A directory holding results of other inputs is refused with
:class:`SweepInputsError` naming what differs, unless ``fresh=True`` (CLI ``--fresh``),
which discards those results first. Extending a sweep with more grades, speeds or methods of
the same inputs reuses what is there.

Parallelism (:func:`rackdyn.rom.parallel.map_tasks`): a process pool with ``workers``
processes (default: both cores), each process single-threaded; or, given
``scheduler="tcp://HOST:PORT"``, the same tasks on a Dask cluster (optional extra
``rackdyn[dask]``).
"""

from __future__ import annotations

import io
import json
import os
import shutil
from pathlib import Path

import pandas as pd

from rackdyn.fem.methods import METHODS
from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write_text
from rackdyn.meshes.provenance import code_version, stable_hash
from rackdyn.rom.analysis.operating_points import OperatingPoint, run_points, sweep_points
from rackdyn.rom.parallel import map_tasks
from rackdyn.rom.stiffness.model import method_series

__all__ = ["balanced_batches", "batches", "sweep_points", "run_sweep", "SweepInputsError",
           "sweep_inputs", "check_sweep_dir", "MANIFEST", "sweep_dataset", "collect_life",
           "life_path"]

#: The record of the inputs of a sweep directory's parts.
MANIFEST = "sweep_inputs.json"

#: [operation] keys each part carries itself (its grade and speed), left out of the run key.
_POINT_KEYS = ("grade_permille", "speed_kmh", "grade_sweep_permille", "speed_sweep_kmh")


class SweepInputsError(ValueError):
    """An output directory holds sweep results of other inputs."""


def _task(case, stiffness, points, duration, seed, history_paths, history_variables=None,
          strength=None):
    """One batch of points of one method; writes the kept histories (the channels of
    ``history_variables``, None: all); returns ``(point, rows, life summary JSON or None)``.

    ``strength``: the case's :func:`rackdyn.rom.strength.life.strength_curves` (computed once
    by the caller): each point's result is evaluated (evaluate_point, summarize) here, in the
    worker, while its histories are in memory; None: no life evaluation.
    """
    from rackdyn.rom.dynamics.simulate import write_histories

    keep = tuple(p for p in points if history_paths.get(p))
    if strength is None:
        done = [(df, res, None) for df, res in run_points(case, stiffness, points, duration,
                                                            seed, keep)]
    else:
        from rackdyn.rom.strength.life import HISTORY_VARIABLES, evaluate_point
        from rackdyn.rom.strength.summary import summarize

        def evaluate(point, result):
            return summarize(evaluate_point(case, result, curves=strength)).to_json()

        done = run_points(case, stiffness, points, duration, seed, keep, evaluate=evaluate,
                          extra_channels=HISTORY_VARIABLES)
    for p, (_, res, _) in zip(points, done, strict=True):
        if res is not None:  # as rackdyn simulate writes them (the case's output_precision)
            write_histories(history_paths[p], res, variables=history_variables)
    return [(p, df, life) for p, (df, _, life) in zip(points, done, strict=True)]


def histories_path(out_dir, point: OperatingPoint) -> Path:
    """Where the time histories of a kept operating point are written
    (read them with :func:`rackdyn.rom.dynamics.simulate.read_histories`)."""
    return Path(out_dir) / "parts" / f"{point.key}_histories.parquet"


def _has_histories(path: Path, variables) -> bool:
    """Whether ``path`` holds kept histories with every channel of ``variables`` (None: a
    file written with all the channels)."""
    import pyarrow.parquet as pq

    from rackdyn.rom.dynamics.channels import channels_from_json

    if not path.exists():
        return False
    try:
        meta = pq.read_schema(path).metadata or {}
        have = {c.variable for c in channels_from_json(meta[b"rackdyn_channels"].decode())}
        full = meta.get(b"rackdyn_all_channels") == b"1"
    except (OSError, KeyError, ValueError):
        return False
    return full if variables is None else set(variables) <= have or full


def batches(points, size: int):
    """Split points into batches of at most ``size`` points of one method each."""
    by_method: dict[str, list] = {}
    for p in points:
        by_method.setdefault(p.method, []).append(p)
    out = []
    for pts in by_method.values():
        out += [pts[i:i + size] for i in range(0, len(pts), size)]
    return out


def balanced_batches(points, size: int, workers: int):
    """:func:`batches` for ``workers`` processes that take the tasks in order: batches of at
    most ``size`` points of one method, and the last ``workers * size`` points one per task.

    The points of a sweep cost about the same (the same duration and step), so with plain
    batches the last batch can run alone while the other cores wait: 33 points in batches of
    4 on 2 workers end after 18 points' time on one of them, where 17 is the least
    (ceil(33 / 2)). After the batches the workers are at most ``size`` points apart; the
    single points at the end fill that gap, so the sweep ends within one point's time of
    every worker (tests/test_sweep.py, against ceil(N / workers)). A task of one point costs
    no more than its share of a batch: on the flexible track a batch of 4 points of 2 s took
    1.15-1.23 s of CPU against 1.22-1.26 s for the four points one by one, on the lumped
    track 0.99-1.45 against 0.85-1.05 s for 10 s runs (three alternations each). With one
    worker the order does not matter and the batches are :func:`batches`'."""
    if workers <= 1:
        return batches(points, size)
    points = list(points)
    split = max(0, len(points) - workers * size)  # the points before it go in batches
    return batches(points[:split], size) + [[p] for p in points[split:]]


def sweep_inputs(case: Case, duration=None, seed=None, stiffness: dict | None = None) -> dict:
    """The record every part of a sweep depends on besides its own operating point.

    ``duration`` and ``seed`` are resolved against the case (what the simulation will use);
    ``stiffness`` maps method -> model, recorded by its fingerprint (a hash of its data).
    """
    data = case.to_toml_dict()
    data["operation"] = {k: v for k, v in data["operation"].items() if k not in _POINT_KEYS}
    return {
        "code": code_version("meshes", "fem", "rom"),
        "duration_s": float(case.operation.duration if duration is None else duration),
        "seed": int(case.operation.seed if seed is None else seed),
        "case": data,
        "stiffness": {m: stable_hash(k) for m, k in sorted((stiffness or {}).items())},
    }


def part_key(inputs: dict, point: OperatingPoint) -> str:
    """Hash of one part's inputs: the run record, its method's stiffness and its exact point."""
    run = {k: v for k, v in inputs.items() if k != "stiffness"}
    return stable_hash({"run": run, "stiffness": inputs["stiffness"][point.method],
                        "point": [point.method, point.grade, point.speed]})


def _differences(old: dict, new: dict) -> list[str]:
    """Readable list of what differs between two input records."""
    out = []
    for name in ("code", "duration_s", "seed"):
        if old.get(name) != new.get(name):
            out.append(f"{name} {old.get(name)!r} -> {new.get(name)!r}")
    old_case, new_case = old.get("case", {}), new.get("case", {})
    for section, values in new_case.items():
        for key, value in values.items():
            was = old_case.get(section, {}).get(key)
            if was != value:
                out.append(f"[{section}] {key} {was!r} -> {value!r}")
    for m, h in new.get("stiffness", {}).items():
        if m in old.get("stiffness", {}) and old["stiffness"][m] != h:
            out.append(f"the stiffness model of {m!r}")
    return out


def _read_manifest(out: Path) -> dict | None:
    path = out / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return {}  # unreadable: treated as other inputs


def check_sweep_dir(out: Path, inputs: dict) -> dict | None:
    """Refuse (:class:`SweepInputsError`) a directory holding results of other inputs.

    Compares the run record (code, duration, seed, case) and the stiffness fingerprints that
    ``inputs`` has (none yet, when called before the stiffness is computed). Returns the
    recorded inputs, or None for a directory without results.
    """
    old = _read_manifest(out)
    has_parts = any((out / "parts").glob("*.csv")) if (out / "parts").is_dir() else False
    if old is None and has_parts:
        raise SweepInputsError(
            f"--out {str(out)!r} holds sweep parts without a record of their inputs "
            f"({MANIFEST}; written before results were keyed); choose another --out, or "
            "--fresh to discard them")
    if old is not None:
        same_run = all(old.get(k) == inputs[k] for k in ("code", "duration_s", "seed", "case"))
        same_k = all(old.get("stiffness", {}).get(m, h) == h
                     for m, h in inputs["stiffness"].items())
        if not (same_run and same_k):
            diff = _differences(old, inputs) or ["an unreadable record"]
            shown = "; ".join(diff[:4]) + (f"; and {len(diff) - 4} more" if len(diff) > 4 else "")
            raise SweepInputsError(
                f"--out {str(out)!r} holds a sweep of other inputs ({shown}); choose another "
                "--out, or --fresh to discard those results")
    return old


def _prepare_dir(out: Path, inputs: dict, points, fresh: bool) -> dict:
    """Check (or discard) what ``out`` holds; return {part name: key} of reusable parts."""
    old = None if fresh else check_sweep_dir(out, inputs)
    if fresh:
        shutil.rmtree(out / "parts", ignore_errors=True)
        for name in (MANIFEST, "sweep.csv"):
            (out / name).unlink(missing_ok=True)
        old = None
    parts = dict((old or {}).get("parts", {}))
    stiff = {**(old or {}).get("stiffness", {}), **inputs["stiffness"]}
    record = {**inputs, "stiffness": stiff,
              "parts": {**parts, **{p.key: part_key(inputs, p) for p in points}}}
    (out / "parts").mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / MANIFEST, json.dumps(record, indent=1, sort_keys=True) + "\n")
    return parts


def _part_path(out: Path, point: OperatingPoint) -> Path:
    return out / "parts" / f"{point.key}.csv"


def _write_part(out: Path, point: OperatingPoint, df: pd.DataFrame) -> None:
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    atomic_write_text(_part_path(out, point), buf.getvalue())


def run_sweep(case: Case, out_dir, methods=METHODS, grades=None, speeds=None, *,
              duration=None, seed=None, workers: int | None = None,
              scheduler: str | None = None, progress: bool = True,
              stiffness: dict | None = None, keep_histories=(), history_variables=None,
              batch_size: int = 4, fresh: bool = False,
              max_memory: float | None = None, life: bool = False) -> pd.DataFrame:
    """Run (or resume) both sweeps; returns and writes the tidy table ``sweep.csv``.

    Parameters
    ----------
    case : the case (sweep values from [operation] unless ``grades``/``speeds`` are given,
        tan(theta) and m/s)
    out_dir : output directory (``parts/`` and ``sweep.csv``)
    methods : stiffness methods
    duration, seed : per simulation (default: the case's)
    workers : processes (default: the machine's cores, at most the number of points)
    scheduler : Dask scheduler address; the tasks go to that cluster instead
    stiffness : precomputed {method: series}; the others are computed here
    keep_histories : operating points whose time histories are also written (Parquet, see
        :func:`histories_path`), or ``"all"``: every point's
    history_variables : the variables of the kept histories
        (rackdyn.rom.dynamics.channels.VARIABLES names; default None: every channel)
    batch_size : operating points of one method simulated together as one array batch (one
        task); the last ``workers * batch_size`` points are one task each, so that the
        workers end together (:func:`balanced_batches`); a part file is written per point
        when its batch is done
    fresh : discard results of other inputs in ``out_dir`` instead of refusing them
        (:class:`SweepInputsError`); see the module docstring
    max_memory : memory limit [bytes] (default: this machine's memory)
    life : also evaluate strength and life at every point (in the worker, while the histories
        are in memory: rackdyn.rom.strength.life.evaluate_point, reduced by
        rackdyn.rom.strength.summary.summarize) and keep its summary beside the part
        (``parts/<point>_life.json``, read with :func:`collect_life`); the points simulated
        climb (the time loop runs the steady climb)

    Raises
    ------
    rackdyn.meshes.resources.MemoryLimitError, rackdyn.meshes.resources.DiskSpaceError
        (ValueErrors) before any work: the sweep's estimate
        (:func:`rackdyn.app.limits.check_sweep_request`) needs more memory than
        ``max_memory`` or more disk than is free where ``out_dir`` is (what it holds counted
        as reused); while writing: the disk filled up (the parts done are kept, a rerun
        resumes from them).
    """
    from .limits import API, check_sweep_request

    out = Path(out_dir)
    points, membership = sweep_points(case, methods, grades, speeds)
    keep = set(points) if isinstance(keep_histories, str) and keep_histories == "all" \
        else set(keep_histories)
    check_sweep_request(case, methods, grades, speeds, duration, workers, max_memory,
                        batch_size, out=out, kept=len(keep), words=API, life=life)
    if not fresh:  # refuse other inputs before computing any stiffness (no work wasted)
        check_sweep_dir(out, sweep_inputs(case, duration, seed))
    stiffness = dict(stiffness or {})
    for m in dict.fromkeys(p.method for p in points):
        if m not in stiffness:
            stiffness[m] = method_series(case, m, progress)
    inputs = sweep_inputs(case, duration, seed,
                          {m: stiffness[m] for m in dict.fromkeys(p.method for p in points)})
    reusable = _prepare_dir(out, inputs, points, fresh)
    todo = [p for p in points if reusable.get(p.key) != part_key(inputs, p)
            or not _part_path(out, p).exists()
            or (p in keep and not _has_histories(histories_path(out, p), history_variables))
            or (life and not life_path(out, p).exists())]
    hpath = {p: str(histories_path(out, p)) for p in todo if p in keep}
    n = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    tasks = balanced_batches(todo, max(1, batch_size), n)
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(points), initial=len(points) - len(todo), desc="sweep",
                   unit="run")

    strength = None
    if life and todo:
        from rackdyn.rom.strength.life import strength_curves

        strength = strength_curves(case)  # factors, S-N curves, load shares: once

    def done(results):
        for point, df, summary in results:
            if summary is not None:  # before the part: a part without its summary reruns
                atomic_write_text(life_path(out, point), summary + "\n")
            _write_part(out, point, df)
            if bar is not None:
                bar.update()

    try:
        map_tasks(_task, [(case, stiffness[pts[0].method], pts, duration, seed, hpath,
                           history_variables, strength) for pts in tasks], done, workers=n,
                  scheduler=scheduler)
    finally:
        if bar is not None:
            bar.close()
    return collect(out, membership)


def life_path(out_dir, point: OperatingPoint) -> Path:
    """Where the life summary of an operating point is kept (``run_sweep(..., life=True)``)."""
    return Path(out_dir) / "parts" / f"{point.key}_life.json"


def collect_life(out_dir, membership) -> list:
    """``(sweep, point, PointSummary)`` of every point of ``membership`` (as
    :func:`sweep_points` gives it) from the life summaries in ``out_dir/parts``."""
    from rackdyn.rom.strength.summary import PointSummary

    return [(sweep, point, PointSummary.from_json(
        life_path(out_dir, point).read_text(encoding="utf-8"))) for sweep, point in membership]


def collect(out_dir, membership) -> pd.DataFrame:
    """Assemble the tidy table from the parts; write ``sweep.csv``."""
    out = Path(out_dir)
    frames = []
    for sweep, point in membership:
        df = pd.read_csv(_part_path(out, point))
        df.insert(1, "sweep", sweep)
        frames.append(df)
    table = pd.concat(frames, ignore_index=True)
    buf = io.StringIO()
    table.to_csv(buf, index=False, float_format="%.8g")
    atomic_write_text(out / "sweep.csv", buf.getvalue())
    return table


def sweep_dataset(table: pd.DataFrame):
    """The tidy sweep table as an :class:`xarray.Dataset` with SI coordinates.

    Dimensions ``stiffness_method`` (the table's ``method``; not ``method``, which is a
    keyword of xarray's ``sel``), ``grade`` (tan(theta) [-]) and ``speed`` [m/s]; one variable per
    quantity (``mesh_force_mean``, ``sperling_vertical_max``, ...) with its ``units``
    attribute ("1" for the dimensionless ones). The two sweeps are a cross in the
    (grade, speed) plane: the cells no sweep ran are NaN, e.g.
    ``ds["mesh_force_rms"].sel(stiffness_method="iso").sel(speed=30 / 3.6, method="nearest")``
    is the grade sweep.
    """
    import xarray as xr

    rows = table.drop_duplicates(["method", "grade_permille", "speed_kmh", "quantity"])
    rows = rows.assign(grade=rows.grade_permille * 1e-3, speed=rows.speed_kmh / 3.6,
                       stiffness_method=rows.method)
    units = dict(zip(rows.quantity, rows.unit, strict=False))
    wide = rows.pivot_table(index=["stiffness_method", "grade", "speed"], columns="quantity",
                            values="value", sort=False)
    ds = xr.Dataset.from_dataframe(wide)
    for q in ds.data_vars:
        ds[q].attrs["units"] = "1" if units[q] == "-" else units[q]
    ds["grade"].attrs["units"] = "1"
    ds["speed"].attrs["units"] = "m/s"
    return ds.sortby(["grade", "speed"])
