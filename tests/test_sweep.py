"""Sweeps: points, resume, the tidy table, process pool and Dask on loopback."""

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.operating_points import OperatingPoint
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.validation.sections import pivot

from rackdyn.app.sweep import balanced_batches, batches, run_sweep, sweep_points


@pytest.fixture(scope="module")
def series():
    x = np.arange(600) * 1e-3
    k = 8e8 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
    return fit_fourier(x, k, 0.1, 0.6)


def test_points_share_the_common_operating_point():
    case = default_case()
    points, membership = sweep_points(case, ["analytical", "iso"])
    # 5 grades + 6 speeds, (100 permille, 30 km/h) in both: 10 unique per method
    assert len(points) == 20 and len(membership) == 22
    with pytest.raises(ValueError, match="method"):
        sweep_points(case, ["bogus"])


def test_batches_keep_one_method_each():
    pts = [OperatingPoint(m, g, 8.0) for m in ("a", "b") for g in (0.05, 0.1, 0.15)]
    out = batches(pts, 2)
    assert [len(b) for b in out] == [2, 1, 2, 1]
    assert all(len({p.method for p in b}) == 1 for b in out)


def test_sweep_table_and_resume(tmp_path, series):
    case = default_case()
    kw = dict(methods=["analytical"], grades=[0.05, 0.25], speeds=[30 / 3.6], duration=0.2,
              workers=1, progress=False, stiffness={"analytical": series})
    table = run_sweep(case, tmp_path, **kw)
    assert set(table.columns) == {"method", "sweep", "grade_permille", "speed_kmh", "quantity",
                                  "value", "unit"}
    assert (tmp_path / "sweep.csv").exists()
    mean = pivot(table, "grade", "mesh_force_mean")
    assert mean.loc[250.0, "analytical"] > 4 * mean.loc[50.0, "analytical"]
    # resume: a missing part is recomputed, the others are read back untouched
    parts = sorted((tmp_path / "parts").glob("*.csv"))
    stamp = parts[0].stat().st_mtime_ns
    parts[-1].unlink()
    again = run_sweep(case, tmp_path, **kw)
    assert parts[0].stat().st_mtime_ns == stamp
    assert parts[-1].exists()
    pd.testing.assert_frame_equal(again, table)


@pytest.mark.slow
def test_sweep_on_a_local_dask_cluster(tmp_path, series):
    distributed = pytest.importorskip("distributed")
    case = default_case()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        table = run_sweep(case, tmp_path, ["analytical"], [0.1], [30 / 3.6], duration=0.2,
                          scheduler=cluster.scheduler_address, progress=False,
                          stiffness={"analytical": series})
    local = run_sweep(case, tmp_path / "local", ["analytical"], [0.1], [30 / 3.6],
                      duration=0.2, workers=1, progress=False, stiffness={"analytical": series})
    pd.testing.assert_frame_equal(table, local)
    assert (tmp_path / "sweep.csv").read_bytes() == (tmp_path / "local" / "sweep.csv").read_bytes()


def test_unreachable_scheduler_is_a_clear_error(tmp_path, series, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("rackdyn.rom.parallel.DASK_CONNECT_TIMEOUT_S", 1)
    with pytest.raises(ValueError, match="cannot connect"):
        run_sweep(default_case(), tmp_path, ["analytical"], [0.1], [30 / 3.6], duration=0.1,
                  scheduler="tcp://127.0.0.1:1", progress=False,
                  stiffness={"analytical": series})


# ----------------------------------------------------------------- keyed resume

KW = dict(methods=["analytical"], grades=[0.05, 0.25], speeds=[30 / 3.6], workers=1,
          progress=False)


def test_stale_sweep_is_refused_not_returned(tmp_path, series):
    """The issue's case: the same directory with another seed and five times the duration
    returned the old table in 0.00 s. Now it is refused, naming what differs; --fresh
    recomputes, and the new table differs from the old one."""
    from rackdyn.app.sweep import SweepInputsError

    case, st = default_case(), {"analytical": series}
    old = run_sweep(case, tmp_path, duration=0.2, seed=1, stiffness=st, **KW)
    with pytest.raises(SweepInputsError, match=r"other inputs.*duration_s 0\.2 -> 1\.0.*seed"):
        run_sweep(case, tmp_path, duration=1.0, seed=2, stiffness=st, **KW)
    assert (tmp_path / "sweep.csv").read_text() == _csv(old)  # untouched
    new = run_sweep(case, tmp_path, duration=1.0, seed=2, stiffness=st, fresh=True, **KW)
    assert not new["value"].equals(old["value"])
    # a changed case key or another stiffness model is "other inputs" too
    with pytest.raises(SweepInputsError, match=r"\[vehicle\] wheel_radius_m"):
        run_sweep(case.replace("vehicle", wheel_radius=0.5), tmp_path, duration=1.0, seed=2,
                  stiffness=st, **KW)
    with pytest.raises(SweepInputsError, match="stiffness model of 'analytical'"):
        run_sweep(case, tmp_path, duration=1.0, seed=2, stiffness={"analytical": 7e8}, **KW)


def test_extending_a_sweep_reuses_its_parts(tmp_path, series):
    case, st = default_case(), {"analytical": series}
    run_sweep(case, tmp_path, duration=0.2, stiffness=st, **KW)
    part = next((tmp_path / "parts").glob("analytical_g0050.00*.csv"))
    stamp = part.stat().st_mtime_ns
    kw = {**KW, "grades": [0.05, 0.15, 0.25]}
    table = run_sweep(case, tmp_path, duration=0.2, stiffness=st, **kw)
    assert part.stat().st_mtime_ns == stamp
    assert sorted(table[table.sweep == "grade"].grade_permille.unique()) == [50.0, 150.0, 250.0]


def test_cli_refuses_a_directory_of_other_inputs(tmp_path, capsys):
    from rackdyn.app.cli import main

    args = ["sweep", "--methods", "iso", "--grades", "50", "--speeds", "30", "--workers", "1",
            "--out", str(tmp_path)]
    assert main([*args, "--duration", "0.1"]) == 0
    before = (tmp_path / "sweep.csv").read_bytes()
    assert main([*args, "--duration", "0.5", "--seed", "7"]) == 2
    err = capsys.readouterr().err
    assert "holds a sweep of other inputs" in err and "--fresh" in err
    assert (tmp_path / "sweep.csv").read_bytes() == before
    assert main([*args, "--duration", "0.5", "--seed", "7", "--fresh"]) == 0
    assert (tmp_path / "sweep.csv").read_bytes() != before


def _csv(table):
    import io

    buf = io.StringIO()
    table.to_csv(buf, index=False, float_format="%.8g")
    return buf.getvalue()


KILL_MID_WRITE = """
import os, signal, sys
import numpy as np
from rackdyn.meshes.case import default_case
from rackdyn.meshes.files import atomic_write
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.app import sweep

x = np.arange(600) * 1e-3
k = 8e8 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
series = fit_fourier(x, k, 0.1, 0.6)
real, calls = sweep.atomic_write_text, []

def write_then_die(path, text):
    calls.append(path)
    if len(calls) == 4:  # manifest, two parts, then killed half-way through the third part
        def half(tmp):
            with open(tmp, "w") as fh:
                fh.write(text[: len(text) // 2])
                fh.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        return atomic_write(path, half)
    return real(path, text)

sweep.atomic_write_text = write_then_die
sweep.run_sweep(default_case(), sys.argv[1], ["analytical"], [0.05, 0.15, 0.25], [30 / 3.6],
                duration=0.2, workers=1, batch_size=1, progress=False,
                stiffness={"analytical": series})
"""


@pytest.mark.slow
def test_sigkill_in_the_middle_of_writing_then_resume_is_byte_identical(tmp_path, series):
    import os
    import signal
    import subprocess
    import sys

    killed = tmp_path / "killed"
    proc = subprocess.run([sys.executable, "-c", KILL_MID_WRITE, str(killed)],
                          capture_output=True, text=True, check=False,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    parts = [p for p in (killed / "parts").glob("*.csv") if not p.name.startswith(".")]
    assert len(parts) == 2  # the third never landed
    assert list((killed / "parts").glob(".*.tmp.csv"))  # its half-written temporary file
    assert not (killed / "sweep.csv").exists()
    kw = dict(duration=0.2, workers=1, batch_size=1, progress=False,
              stiffness={"analytical": series})
    args = (default_case(), ["analytical"], [0.05, 0.15, 0.25], [30 / 3.6])
    run_sweep(args[0], killed, *args[1:], **kw)
    run_sweep(args[0], tmp_path / "clean", *args[1:], **kw)
    assert (killed / "sweep.csv").read_bytes() == (tmp_path / "clean" / "sweep.csv").read_bytes()


@pytest.mark.slow
def test_one_and_two_workers_give_the_same_table(tmp_path, series):
    kw = dict(methods=["analytical"], grades=[0.05, 0.15, 0.25], speeds=[20 / 3.6],
              duration=0.2, progress=False, stiffness={"analytical": series})
    run_sweep(default_case(), tmp_path / "one", workers=1, **kw)
    run_sweep(default_case(), tmp_path / "two", workers=2, **kw)
    assert ((tmp_path / "one" / "sweep.csv").read_bytes()
            == (tmp_path / "two" / "sweep.csv").read_bytes())


def test_report_refuses_a_sweep_of_other_inputs_before_computing(tmp_path, monkeypatch):
    """The check comes first: no stiffness curve is computed, nothing is written."""
    from rackdyn.app import report, sweep

    case = default_case()
    (tmp_path / "sweep" / "parts").mkdir(parents=True)
    other = sweep.sweep_inputs(case, duration=9.0)
    (tmp_path / "sweep" / sweep.MANIFEST).write_text(__import__("json").dumps(other))
    monkeypatch.setattr("rackdyn.fem.methods.stiffness_curve",
                        lambda *a, **k: pytest.fail("computed before refusing"))
    with pytest.raises(sweep.SweepInputsError, match="duration_s 9.0 -> 20.0"):
        report.build_report(case, tmp_path, ["iso"], progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep"]


def test_kept_histories_are_written_as_rackdyn_simulate_writes_them(tmp_path, series):
    """A kept point's histories: the one histories writer (simulate.write_histories), so the
    file reads back as the run's frame, columns non-null and uncompressed."""
    import pyarrow.parquet as pq
    from rackdyn.meshes.case import default_case

    from rackdyn.app.sweep import histories_path

    # the lumped track: a file-writing check, cheaper than the flexible default
    case = default_case().replace("track", model="lumped").replace(
        "operation", lumped_time_step=1e-4)
    point = OperatingPoint("analytical", 0.1, 30 / 3.6)
    run_sweep(case, tmp_path, ["analytical"], [0.1], [30 / 3.6], duration=0.05, workers=1,
              progress=False, stiffness={"analytical": series}, keep_histories=[point])
    path = histories_path(tmp_path, point)
    meta = pq.ParquetFile(path).metadata
    assert meta.row_group(0).column(1).compression == "UNCOMPRESSED"
    table = pq.read_table(path)
    assert not any(f.nullable for f in table.schema)
    assert "mesh_force_1_N" in table.column_names and table.num_rows == 251


def test_kept_histories_of_some_variables_or_all(tmp_path, series):
    """history_variables: only those variables' channels are kept (what the report's figures
    read); a later run asking for all of them rewrites the point with every channel (the
    part is reused, the histories are not enough); keep_histories="all" keeps every point."""
    import pyarrow.parquet as pq
    from rackdyn.rom.dynamics.simulate import read_histories

    from rackdyn.app.sweep import histories_path

    case = default_case().replace("track", model="lumped").replace(
        "operation", lumped_time_step=1e-4)
    point = OperatingPoint("analytical", 0.1, 30 / 3.6)
    kw = dict(duration=0.05, workers=1, progress=False, stiffness={"analytical": series})
    run_sweep(case, tmp_path, ["analytical"], [0.1], [30 / 3.6], keep_histories=[point],
              history_variables=["mesh_force"], **kw)
    path = histories_path(tmp_path, point)
    assert pq.read_table(path).column_names == ["time_s", "mesh_force_1_N", "mesh_force_2_N"]
    run_sweep(case, tmp_path, ["analytical"], [0.1], [30 / 3.6], keep_histories=[point], **kw)
    full = read_histories(path)
    assert {"mesh_force", "wheel_vertical_force", "car_body_acceleration"} <= set(
        full.data_vars)
    # time, 2 pinions x 10, 8 wheels x 6, 4 wheelsets, 9 floor points, 2 x 2 bogie, 2 primary
    # suspensions, 5 scalars (speed and position deviation, the reference motion's three)
    assert len(pq.read_table(path).column_names) == 1 + 2 * 10 + 8 * 6 + 4 * 2 + 9 + 2 * 2 + 2 + 5
    out = tmp_path / "all"
    run_sweep(case, out, ["analytical"], [0.05, 0.1], [30 / 3.6], keep_histories="all", **kw)
    kept = sorted(p.name for p in (out / "parts").glob("*_histories.parquet"))
    assert len(kept) == 2


def test_sweep_dataset_has_si_coordinates(tmp_path, series):
    """The tidy table as a Dataset over (stiffness_method, grade [-], speed [m/s]): each
    value where the table has it, units from the table, NaN off the sweeps' cross."""
    from rackdyn.app.sweep import sweep_dataset

    case = default_case().replace("track", model="lumped").replace(
        "operation", lumped_time_step=1e-4)
    table = run_sweep(case, tmp_path, ["analytical"], [0.05, 0.1], [20 / 3.6], duration=0.05,
                      workers=1, progress=False, stiffness={"analytical": series})
    ds = sweep_dataset(table)
    assert ds["grade"].attrs["units"] == "1" and ds["speed"].attrs["units"] == "m/s"
    np.testing.assert_allclose(ds["grade"], [0.05, 0.1])
    np.testing.assert_allclose(ds["speed"], [20 / 3.6, 30 / 3.6])
    assert ds["mesh_force_mean"].attrs["units"] == "N"
    assert ds["derailment_coefficient_max"].attrs["units"] == "1"
    row = table[(table.quantity == "mesh_force_rms") & (table.grade_permille == 50.0)]
    rms = ds["mesh_force_rms"].sel(stiffness_method="analytical")
    got = rms.sel(grade=0.05, speed=30 / 3.6, method="nearest", tolerance=1e-9)
    assert float(got) == row.value.iloc[0]
    # the case's grade sweep is at 30 km/h; 50 permille at 20 km/h ran in no sweep
    assert np.isnan(float(rms.sel(grade=0.05, speed=20 / 3.6, method="nearest",
                                  tolerance=1e-9)))


def _makespan(tasks, workers: int) -> int:
    """The points' time (one unit each) after which the last of ``workers`` processes
    taking ``tasks`` in order is done."""
    free = [0] * workers
    for t in tasks:
        w = free.index(min(free))
        free[w] += len(t)
    return max(free)


@pytest.mark.parametrize("workers", [2, 3, 4])
def test_balanced_batches_end_within_one_point_of_the_least_time(workers):
    """Points of equal cost on processes that take the tasks in order: the balanced tasks end
    at ceil(N / workers) points' time, the least possible, for every sweep size up to 60 and
    batch sizes 1-6, methods kept apart; plain batches of 4 end at 18 points' time for the
    report's 33 points (3 methods of 11) on 2 workers."""
    for size in range(1, 7):
        for per_method in range(1, 21):
            pts = [OperatingPoint(m, 0.01 * g, 8.0) for m in ("a", "b", "c")
                   for g in range(per_method)]
            tasks = balanced_batches(pts, size, workers)
            assert [p for t in tasks for p in t] == pts  # each point once, in order
            assert all(len(t) <= size and len({p.method for p in t}) == 1 for t in tasks)
            assert _makespan(tasks, workers) == -(-len(pts) // workers)
    pts = [OperatingPoint(m, 0.01 * g, 8.0) for m in ("a", "b", "c") for g in range(11)]
    assert _makespan(batches(pts, 4), 2) == 18
    assert _makespan(balanced_batches(pts, 4, 2), 2) == 17
    assert balanced_batches(pts, 4, 1) == batches(pts, 4)
