"""Sweeps: points, resume, the tidy table, process pool and Dask on loopback."""

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.validation.sweep import OperatingPoint, batches, pivot, run_sweep, sweep_points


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


def test_unreachable_scheduler_is_a_clear_error(tmp_path, series, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("rackdyn.validation.sweep.DASK_CONNECT_TIMEOUT_S", 1)
    with pytest.raises(ValueError, match="cannot connect"):
        run_sweep(default_case(), tmp_path, ["analytical"], [0.1], [30 / 3.6], duration=0.1,
                  scheduler="tcp://127.0.0.1:1", progress=False,
                  stiffness={"analytical": series})
