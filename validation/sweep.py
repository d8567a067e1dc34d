"""Grade and speed sweeps of the coupled dynamics, for each stiffness method.

Two sweeps (SPEC section 2): grade at the case speed (default 50-250 permille at 30 km/h) and
speed at the case grade (default 10-35 km/h at 100 permille), each for the stiffness methods
asked for (analytical, fe, iso). The mesh stiffness of each method is computed once, fitted
to its Fourier series (:func:`rackdyn.rom.stiffness.model.fit_curve`), and every operating point is
one :func:`rackdyn.rom.dynamics.simulate.simulate` run, summarised by
:func:`rackdyn.validation.indices
.simulation_indices`.

Output: one tidy table, one row per (method, sweep, operating point, quantity) with its value
and unit (``sweep.csv``). Each operating point is written to ``parts/`` as soon as it is done
(atomically), and a rerun with the same output directory skips the points that are there: an
interrupted sweep resumes where it stopped. A point shared by both sweeps (100 permille at
30 km/h by default) is simulated once.

Parallelism: a process pool with ``workers`` processes (default: both cores), each process
single-threaded; or, given ``scheduler="tcp://HOST:PORT"``, the same tasks on a Dask
cluster (optional extra ``rackdyn[dask]``).
"""

from __future__ import annotations

import io
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from rackdyn.meshes.case import Case
from rackdyn.meshes.files import atomic_write, atomic_write_text

__all__ = ["OperatingPoint", "sweep_points", "run_point", "run_sweep", "method_stiffness",
           "map_tasks"]

METHODS = ("analytical", "fe", "iso")

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT_S = 15


@dataclass(frozen=True)
class OperatingPoint:
    """One simulation of a sweep (SI: grade tan(theta), speed m/s)."""

    method: str
    grade: float
    speed: float

    @property
    def key(self) -> str:
        return f"{self.method}_g{self.grade * 1e3:07.2f}_v{self.speed * 3.6:06.2f}"


def sweep_points(case: Case, methods, grades=None, speeds=None):
    """Operating points of both sweeps and the sweep(s) each belongs to.

    Returns (points, membership) with membership a list of (sweep name, point) pairs: the
    grade sweep at the case speed and the speed sweep at the case grade.
    """
    op = case.operation
    grades = op.grade_sweep if grades is None else tuple(grades)
    speeds = op.speed_sweep if speeds is None else tuple(speeds)
    membership = []
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"method {m!r}: must be one of {', '.join(METHODS)}")
        membership += [("grade", OperatingPoint(m, g, op.speed)) for g in grades]
        membership += [("speed", OperatingPoint(m, op.grade, v)) for v in speeds]
    points = list(dict.fromkeys(p for _, p in membership))
    return points, membership


def method_stiffness(case: Case, method: str, progress: bool = True):
    """The fitted Fourier series of ``method``'s stiffness curve over a support bay."""
    from rackdyn.rom.stiffness.model import fit_curve

    from .cli import stiffness_curve

    curve = stiffness_curve(case, method, "bay", None, None, progress)
    return fit_curve(curve, case)


def run_points(case: Case, stiffness, points, duration=None, seed=None,
               keep_histories=()) -> list[tuple[pd.DataFrame, pd.DataFrame | None]]:
    """Simulate operating points of one method as one batch
    (rackdyn.rom.dynamics.simulate.simulate_batch).

    Returns, per point, its tidy rows and (for points in ``keep_histories``) its histories.
    """
    from rackdyn.rom.dynamics.simulate import simulate_batch

    from .indices import simulation_indices

    results = simulate_batch(case, stiffness, [p.grade for p in points],
                             [p.speed for p in points], duration=duration, seed=seed,
                             progress=False)
    out = []
    for point, res in zip(points, results, strict=True):
        rows = simulation_indices(res.histories, case, point.grade, point.speed)
        df = pd.DataFrame(rows, columns=["quantity", "value", "unit"])
        df.insert(0, "speed_kmh", point.speed * 3.6)
        df.insert(0, "grade_permille", point.grade * 1e3)
        df.insert(0, "method", point.method)
        out.append((df, res.histories if point in keep_histories else None))
    return out


def run_point(case: Case, stiffness, point: OperatingPoint, duration=None, seed=None,
              keep_histories: bool = False):
    """Simulate one operating point; returns (tidy rows DataFrame, histories or None)."""
    keep = (point,) if keep_histories else ()
    return run_points(case, stiffness, [point], duration, seed, keep)[0]


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _task(case, stiffness, points, duration, seed, history_paths):
    """One batch of points of one method; writes the kept histories; returns the rows."""
    keep = tuple(p for p in points if history_paths.get(p))
    done = run_points(case, stiffness, points, duration, seed, keep)
    for p, (_, hist) in zip(points, done, strict=True):
        if hist is not None:
            atomic_write(history_paths[p], lambda tmp, h=hist: h.to_parquet(tmp, index=False))
    return [(p, df) for p, (df, _) in zip(points, done, strict=True)]


def histories_path(out_dir, point: OperatingPoint) -> Path:
    """Where the time histories of a kept operating point are written."""
    return Path(out_dir) / "parts" / f"{point.key}_histories.parquet"


def batches(points, size: int):
    """Split points into batches of at most ``size`` points of one method each."""
    by_method: dict[str, list] = {}
    for p in points:
        by_method.setdefault(p.method, []).append(p)
    out = []
    for pts in by_method.values():
        out += [pts[i:i + size] for i in range(0, len(pts), size)]
    return out


def _part_path(out: Path, point: OperatingPoint) -> Path:
    return out / "parts" / f"{point.key}.csv"


def _write_part(out: Path, point: OperatingPoint, df: pd.DataFrame) -> None:
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    atomic_write_text(_part_path(out, point), buf.getvalue())


def run_sweep(case: Case, out_dir, methods=METHODS, grades=None, speeds=None, *,
              duration=None, seed=None, workers: int | None = None,
              scheduler: str | None = None, progress: bool = True,
              stiffness: dict | None = None, keep_histories=(),
              batch_size: int = 4) -> pd.DataFrame:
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
        :func:`histories_path`)
    batch_size : operating points of one method simulated together as one array batch
        (a batch of 6 costs 2.45 s per case against 8.3 s alone, rackdyn.validation.bench_dynamics);
        a part file is written per point when its batch is done
    """
    out = Path(out_dir)
    (out / "parts").mkdir(parents=True, exist_ok=True)
    points, membership = sweep_points(case, methods, grades, speeds)
    keep = set(keep_histories)
    todo = [p for p in points if not _part_path(out, p).exists()
            or (p in keep and not histories_path(out, p).exists())]
    hpath = {p: str(histories_path(out, p)) for p in todo if p in keep}
    stiffness = dict(stiffness or {})
    for m in dict.fromkeys(p.method for p in todo):
        if m not in stiffness:
            stiffness[m] = method_stiffness(case, m, progress)
    tasks = batches(todo, max(1, batch_size))
    n = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
    if tasks and len(tasks) < n * 2:  # smaller batches so both cores get work
        tasks = batches(todo, max(1, -(-len(todo) // (2 * n))))
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(points), initial=len(points) - len(todo), desc="sweep",
                   unit="run")

    def done(results):
        for point, df in results:
            _write_part(out, point, df)
            if bar is not None:
                bar.update()

    try:
        map_tasks(_task, [(case, stiffness[pts[0].method], pts, duration, seed, hpath)
                          for pts in tasks], done, workers=n, scheduler=scheduler)
    finally:
        if bar is not None:
            bar.close()
    return collect(out, membership)


def map_tasks(fn, arg_tuples, done, workers: int = 1, scheduler: str | None = None) -> None:
    """Run ``fn(*args)`` for every tuple of ``arg_tuples``; ``done(result)`` as each finishes.

    In this process (``workers == 1``), on a pool of ``workers`` spawned single-threaded
    processes, or, given ``scheduler="tcp://HOST:PORT"``, on that Dask cluster. ``fn`` must be
    a module-level function (it is pickled) and ``done`` runs in this process.
    """
    if not arg_tuples:
        return
    if scheduler:
        _map_dask(scheduler, fn, arg_tuples, done)
    elif workers <= 1:
        for args in arg_tuples:
            done(fn(*args))
    else:
        _map_pool(workers, fn, arg_tuples, done)


def _map_pool(n, fn, arg_tuples, done):
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    old = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the spawned workers
    try:
        with ProcessPoolExecutor(n, mp_context=ctx, initializer=_worker_init) as pool:
            futures = [pool.submit(fn, *args) for args in arg_tuples]
            for fut in as_completed(futures):
                done(fut.result())
    finally:
        if old is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = old


def _map_dask(address, fn, arg_tuples, done):
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask: install the optional extra with "
            "`pip install 'rackdyn[dask]'`"
        ) from None
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--scheduler {address!r}: cannot connect ({exc})") from None
    with client:
        futures = [client.submit(fn, *args, pure=False) for args in arg_tuples]
        for fut in dask_completed(futures):
            done(fut.result())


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


def pivot(table: pd.DataFrame, sweep: str, quantity: str) -> pd.DataFrame:
    """Values of one quantity along one sweep: index = grade or speed, columns = methods."""
    axis = "grade_permille" if sweep == "grade" else "speed_kmh"
    sel = table[(table.sweep == sweep) & (table.quantity == quantity)]
    return sel.pivot_table(index=axis, columns="method", values="value").sort_index()
