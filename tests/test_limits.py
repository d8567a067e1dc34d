"""Refuse before allocating: estimates against measured peaks and a real mesh, output path
checks, and the issue's blow-ups re-run through the command line."""

import os
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest
from rackdyn.meshes.case import default_case

from rackdyn.app import limits
from rackdyn.app.cli import main

CASE = default_case()


def _peak(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("method", [pytest.param("analytical", marks=pytest.mark.slow), "iso"])
def test_curve_estimate_is_not_below_the_measured_peak(method, tmp_path):
    from rackdyn.fem.methods import stiffness_curve

    def run(n):
        stiffness_curve(CASE, method, "segment", n, progress=False).write_csv(tmp_path / "k.csv")

    run(100)  # warm-up: first-call allocations of NumPy/pandas are not per position
    n = 20_000
    peak = _peak(lambda: run(n))
    est = limits.stiffness_estimate(method, n)
    assert peak <= est.bytes <= 20 * peak


@pytest.mark.slow
def test_simulation_estimate_is_not_below_the_measured_peak(tmp_path):
    from rackdyn.rom.dynamics.simulate import simulate, write_simulation

    channels = limits.output_channels(CASE)
    simulate(CASE, 8e8, duration=0.05, progress=False)  # warm-up (compilation, caches)
    peak = _peak(lambda: write_simulation(simulate(CASE, 8e8, duration=1.0, progress=False),
                                          tmp_path))
    est = limits.simulation_estimate(CASE, 1.0, CASE.operation.speed, channels)
    assert peak <= est.bytes <= 20 * peak
    # the recorded part grows with the duration as rows x (channels x 4 bytes in single
    # precision, the default, + 8 bytes of time_s) x copies; twice that per channel in double
    assert CASE.operation.output_precision == "single"
    longer = limits.simulation_estimate(CASE, 101.0, CASE.operation.speed, channels)
    rows = 100.0 / CASE.operation.output_interval
    assert longer.bytes - est.bytes >= rows * (channels * 4 + 8) * limits.HISTORY_COPIES
    double = CASE.replace("operation", output_precision="double")
    grow = (limits.simulation_estimate(double, 101.0, CASE.operation.speed, channels).bytes
            - limits.simulation_estimate(double, 1.0, CASE.operation.speed, channels).bytes)
    assert grow >= rows * (channels + 1) * 8 * limits.HISTORY_COPIES


@pytest.mark.slow
def test_a_streamed_simulation_estimate_is_not_below_its_peak_nor_grows_with_the_record(
        tmp_path):
    """A run writing its histories as it goes (``rackdyn simulate``): the estimate covers the
    measured peak, and 100 s more add less than one copy of the record they would hold
    (the track's samples only, the histories' memory being a row group)."""
    from rackdyn.rom.dynamics.simulate import simulate

    channels = limits.output_channels(CASE)
    path = tmp_path / "h.parquet"
    simulate(CASE, 8e8, duration=0.05, progress=False, histories_to=path)  # warm-up
    peak = _peak(lambda: simulate(CASE, 8e8, duration=1.0, progress=False,
                                  histories_to=path))
    est = limits.simulation_estimate(CASE, 1.0, CASE.operation.speed, channels,
                                     streamed=True)
    assert peak <= est.bytes
    longer = limits.simulation_estimate(CASE, 101.0, CASE.operation.speed, channels,
                                        streamed=True)
    rows = 100.0 / CASE.operation.output_interval
    assert 0 < longer.bytes - est.bytes < rows * (channels * 4 + 8)
    # the command's check: an hour streamed fits 1 GiB, held it does not
    limits.check_simulation_request(CASE, "analytical", 3600.0, None, 2.0 ** 30,
                                    streamed=True)
    with pytest.raises(ValueError, match="more than 1.0 GiB"):
        limits.check_simulation_request(CASE, "analytical", 3600.0, None, 2.0 ** 30)


def test_a_streamed_estimate_counts_the_writers_row_group_buffers_per_channel(tmp_path):
    """The streamed estimate's memory per recorded channel against the memory a histories
    writer holds per channel while it streams (tracemalloc: its two row-group buffers; 2.5
    row groups of float32 channels, 96 against 16 channels, after a warm-up): measured
    0.17 % above the estimate's two row groups."""
    from rackdyn.rom.dynamics.histories_file import ROW_GROUP_RECORDS, HistoriesWriter

    def writer_peak(channels: int) -> int:
        time, values = np.arange(2000.0), np.ones((channels, 2000))
        tracemalloc.start()
        try:
            with HistoriesWriter(tmp_path / f"h{channels}.parquet",
                                 [f"c{i}_N" for i in range(channels)], np.float32,
                                 {}) as writer:
                for _ in range(5 * ROW_GROUP_RECORDS // 2 // 2000):
                    writer.append(time, values)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    writer_peak(16)  # warm-up: the first writer's one-off allocations
    measured = writer_peak(96) - writer_peak(16)
    speed = CASE.operation.speed
    estimated = (limits.simulation_estimate(CASE, 20.0, speed, 96, streamed=True).bytes
                 - limits.simulation_estimate(CASE, 20.0, speed, 16, streamed=True).bytes)
    assert CASE.operation.output_precision == "single"
    assert abs(measured / estimated - 1.0) <= 0.0085


@pytest.mark.slow
def test_fe_dof_estimate_against_a_real_mesh():
    """The power law (README convergence table) against the dofs of a mesh built here."""
    from rackdyn.fem.curve import default_bay
    from rackdyn.meshes.geometry import pinion_rack_geometry
    from rackdyn.meshes.rack_mesh import build_rack_mesh
    from skfem import Basis, ElementHexS2, ElementVector
    from skfem.io.meshio import from_meshio

    mesh = build_rack_mesh(CASE, size=0.012, refine_bay=default_bay(pinion_rack_geometry(CASE)))
    skm = from_meshio(mesh, ignore_orientation=True)
    dofs = Basis(skm, ElementVector(ElementHexS2())).N
    assert limits.fe_dofs(0.012) == pytest.approx(dofs, rel=0.3)


def test_memory_limit_message_is_in_gib_and_names_the_option():
    est = limits.Estimate(3 * limits.GIB, 4000.0, "1,000 things")
    with pytest.raises(limits.ResourceError, match=r"3\.0 GiB.*67 min.*1,000 things.*"
                                                   r"2\.0 GiB \(--max-memory\)"):
        limits.check_memory(est, 2 * limits.GIB, "use fewer things")
    assert limits.check_memory(est, 4 * limits.GIB) is est
    assert limits.machine_memory() > 0.5 * limits.GIB


def test_output_checks(tmp_path):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    with pytest.raises(limits.OutputPathError, match="is a file, not a directory"):
        limits.check_output(a_file / "x" / "y.csv")
    with pytest.raises(limits.OutputPathError, match="is a directory"):
        limits.check_output(tmp_path)
    with pytest.raises(limits.OutputPathError, match="existing file, not a directory"):
        limits.check_output(a_file, kind="dir")
    with pytest.raises(limits.OutputPathError, match="cannot write in"):
        limits.check_output("/proc/rackdyn-test/x.csv")
    deep = tmp_path / "a" / "b" / "c.csv"
    assert limits.check_output(deep) == deep
    assert not (tmp_path / "a").exists()  # nothing created
    assert [p.name for p in tmp_path.iterdir()] == ["f"]  # the probe file is gone


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rackdyn.app.cli", *args], cwd=cwd,
                          capture_output=True, text=True, check=False,
                          env={**os.environ, "RACKDYN_CACHE_DIR": str(cwd or ".")})


@pytest.mark.parametrize("args, needle", [
    # killed by the kernel for memory (exit 137) before
    (["stiffness", "--method", "analytical", "--positions", "1000000000", "--out", "k.csv"],
     r"needs about \d+\.\d TiB of memory .* \(1,000,000,000 positions\)"),
    # _ArrayMemoryError traceback before; now the case file's range of duration_s
    (["simulate", "--duration", "1e9", "--out", "d"],
     "1e9 s is not allowed; must be a number > 0 and <= 3600 s"),
    # within the range but beyond a small memory limit: refused by the estimate (its
    # histories written as it goes, the run needs about 0.22 GiB whatever its duration)
    (["simulate", "--duration", "600", "--max-memory", "0.2", "--out", "d"],
     r"recorded rows x \d+ channels\), more than 204\.8 MiB \(--max-memory\)"),
    # NotADirectoryError traceback before
    (["report", "--out", "/etc/passwd/x"], "'/etc/passwd' is a file, not a directory"),
    # printed an FE progress bar before refusing
    (["stiffness", "--method", "fe", "--size", "0.2", "--out", "k.csv"],
     "0.2 mm is not allowed; must be a number >= 0.5 and <= 100 mm"),
    # 'grade=np.float64(2.0) is not allowed; allowed: tan(theta) from 0 to 0.5' before
    (["simulate", "--grade", "2000", "--out", "d"],
     "2000 permille is not allowed; must be a number >= 0 and <= 500 permille"),
])
def test_the_issues_blow_ups_are_refused_up_front(tmp_path, args, needle):
    import re

    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert re.search(needle, proc.stderr), proc.stderr
    assert "Traceback" not in proc.stderr and "np.float64" not in proc.stderr
    assert "FE solves" not in proc.stderr  # no progress bar was started
    assert sorted(os.listdir(tmp_path)) == []  # no output, no cache entry


def test_fe_at_the_smallest_allowed_size_is_refused_by_its_estimate(tmp_path, capsys):
    assert main(["stiffness", "--method", "fe", "--size", "0.5", "--out",
                 str(tmp_path / "k.csv")]) == 2
    err = capsys.readouterr().err
    assert "TiB of memory" in err and "dofs at 0.5 mm" in err and "--max-memory" in err
    assert list(tmp_path.iterdir()) == []


def test_max_memory_can_be_raised(tmp_path):
    """The same request passes with a higher --max-memory (the limit is the option)."""
    args = ["stiffness", "--method", "iso", "--positions", "200000", "--out",
            str(tmp_path / "k.csv")]
    assert main([*args, "--max-memory", "0.1"]) == 2
    assert main([*args, "--max-memory", "2"]) == 0
    assert np.isfinite(np.loadtxt(tmp_path / "k.csv", delimiter=",", skiprows=1)).all()


# --- the API refuses what the command line refuses (each estimate exists once) -------------


def test_each_estimate_exists_once():
    """The command line's limits call the library's estimates, not copies of them."""
    from rackdyn.fem import resources as fem_res
    from rackdyn.meshes import resources as mesh_res
    from rackdyn.rom.dynamics import resources as sim_res

    assert limits.simulation_estimate is sim_res.simulation_estimate
    assert limits.stiffness_estimate is fem_res.stiffness_estimate
    assert limits.fe_estimate is fem_res.fe_estimate
    assert limits.mesh_estimate is mesh_res.mesh_estimate
    assert limits.output_channels is sim_res.output_channels
    assert issubclass(limits.MemoryLimitError, limits.ResourceError)
    assert issubclass(limits.ResourceError, ValueError)


def _quick(fn):
    """Run ``fn`` (expected to refuse) and return (its error, peak traced bytes)."""
    tracemalloc.start()
    try:
        with pytest.raises(limits.ResourceError) as info:
            fn()
        return info.value, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_simulate_through_the_api_refuses_a_million_seconds():
    """It allocated until the machine ran out of memory before."""
    import rackdyn

    def refused():
        return rackdyn.simulate(CASE, 8e8, duration=1e6, progress=False)

    _quick(refused)  # the modules a run imports, loaded (in a new worker process, ~150 MB)
    err, peak = _quick(refused)
    assert isinstance(err, limits.MemoryLimitError)
    assert err.needed > err.available == limits.machine_memory()
    assert "refused before starting" in str(err) and "recorded rows x 115 channels" in str(err)
    assert "shorten duration" in err.change and "or raise max_memory [bytes]" in str(err)
    assert peak < 64e6  # nothing large was allocated
    # the figure needed is the estimate's (the same function the command line calls)
    est = limits.simulation_estimate(CASE, 1e6, CASE.operation.speed, 115)
    assert err.needed == pytest.approx(est.bytes, rel=1e-12)


def test_the_api_limit_is_an_argument():
    import rackdyn

    err, _ = _quick(lambda: rackdyn.simulate(CASE, 8e8, duration=1.0, progress=False,
                                             max_memory=100e6))
    assert err.available == 100e6 and "(max_memory)" in str(err)
    err, _ = _quick(lambda: rackdyn.stiffness_curve(CASE, "analytical", n_positions=10**9))
    assert "1,000,000,000 positions" in str(err) and "use fewer n_positions" in str(err)
    err, _ = _quick(lambda: rackdyn.stiffness_curve(CASE, "fe", size=0.0005))
    assert "dofs at 0.5 mm" in str(err) and "or a larger size [m]" in str(err)


def test_sweep_and_report_through_the_api_refuse_before_writing(tmp_path):
    import rackdyn

    err, _ = _quick(lambda: rackdyn.sweep(CASE, tmp_path / "s", ["iso"], duration=1e6,
                                          progress=False))
    assert "operating points x 1e+06 s" in str(err) and "fewer workers" in str(err)
    err, _ = _quick(lambda: rackdyn.build_report(CASE, tmp_path / "r", ["iso"],
                                                 duration=1e6, progress=False))
    assert "the report's page" in str(err)
    assert list(tmp_path.iterdir()) == []


def test_simulation_files_estimate_is_not_below_what_is_written(tmp_path):
    """The output estimate against the bytes write_simulation writes (default case, flexible
    track, 115 channels in float32)."""
    from rackdyn.rom.dynamics.simulate import simulate, write_simulation

    channels = limits.output_channels(CASE)
    for duration in (0.1, 1.0):
        paths = write_simulation(simulate(CASE, 8e8, duration=duration, progress=False),
                                 tmp_path / f"{duration}")
        written = sum(p.stat().st_size for p in paths.values())
        est = limits.simulation_estimate(CASE, duration, CASE.operation.speed, channels)
        # measured: 292 kB written against 412 kB estimated at 0.1 s (1.41), 2.27 against
        # 2.41 MB at 1 s (1.06): the fixed margin dominates short runs
        assert written <= est.output_bytes <= 1.6 * written


def test_curve_and_mesh_file_estimates_are_not_below_what_is_written(tmp_path):
    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.meshes.mesh_io import write_mesh
    from rackdyn.meshes.rack_mesh import build_rack_mesh

    n = 500
    stiffness_curve(CASE, "iso", "segment", n, progress=False).write_csv(tmp_path / "k.csv")
    written = (tmp_path / "k.csv").stat().st_size
    est = limits.stiffness_estimate("iso", n)
    assert written <= est.output_bytes <= 5 * written  # measured ratio 4.04
    mesh = build_rack_mesh(CASE, size=0.012)
    sizes = [write_mesh(mesh, tmp_path / f"rack{s}").stat().st_size for s in (".msh", ".vtu")]
    est = limits.mesh_estimate(0.012, files=1)
    assert max(sizes) <= est.output_bytes <= 2 * max(sizes)  # measured: .msh 593 kB, 824 kB
