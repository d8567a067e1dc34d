"""The histories file by row groups (rackdyn.rom.dynamics.histories_file) and a run that writes
it as it goes (simulate's ``histories_to``): the bytes of the file written from the record
held in memory (itself pandas' own conversion of the wide table, tests/test_simulate.py)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.files import deferred_writes
from rackdyn.rom.dynamics.histories_file import ROW_GROUP_RECORDS, HistoriesWriter
from rackdyn.rom.dynamics.simulate import read_histories, simulate, write_simulation

LUMPED = default_case().replace("track", model="lumped")


def _digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.mark.parametrize("n_records", [0, 5, ROW_GROUP_RECORDS, 2 * ROW_GROUP_RECORDS + 17])
def test_appended_chunks_make_the_file_of_the_whole_record(tmp_path, n_records):
    """Chunks of uneven sizes (across row-group ends) appended from float64 values give the
    bytes of the whole record written at once in the file's dtype, and read back as it."""
    rng = np.random.default_rng(n_records)
    names = ["a_N", "b_m", "c_m_per_s"]
    time = np.arange(n_records) * 1.6e-4
    values = rng.normal(size=(3, n_records)) * 1e4
    meta = {b"rackdyn": b"{}"}
    with HistoriesWriter(tmp_path / "whole.parquet", names, np.float32, meta) as writer:
        writer.write_record(time, values.astype(np.float32))
    with HistoriesWriter(tmp_path / "parts.parquet", names, np.float32, meta) as writer:
        start = 0
        for size in rng.integers(1, 3000, size=10 * (n_records // 1000 + 1)):
            stop = min(start + int(size), n_records)
            writer.append(time[start:stop], values[:, start:stop])
            start = stop
        writer.append(time[start:], values[:, start:])
        assert writer.records == n_records
    assert _digest(tmp_path / "whole.parquet") == _digest(tmp_path / "parts.parquet")
    meta_file = pq.ParquetFile(tmp_path / "parts.parquet").metadata
    assert meta_file.num_rows == n_records
    assert meta_file.num_row_groups == max(1, -(-n_records // ROW_GROUP_RECORDS))
    back = pq.read_table(tmp_path / "parts.parquet")
    np.testing.assert_array_equal(back.column("b_m").to_numpy(), values[1].astype(np.float32))
    np.testing.assert_array_equal(back.column("time_s").to_numpy(), time)


def test_the_writer_refuses_values_of_another_shape(tmp_path):
    with HistoriesWriter(tmp_path / "h.parquet", ["a_N"], np.float64, {}) as writer:
        with pytest.raises(ValueError, match=r"allowed: \(1, k\) and \(k,\)"):
            writer.append(np.zeros(3), np.zeros((2, 3)))


def test_full_row_groups_are_written_by_another_thread_in_order(tmp_path, monkeypatch):
    """Each full row group is written by the writer's thread while append fills the other
    buffer (the last, partial one at the end of the block, here); the groups in order, each
    the values appended (the bytes are held to write_record above)."""
    import threading

    calls = []
    original = HistoriesWriter._group

    def spy(self, time, rows):
        rows = list(rows)
        calls.append((threading.get_ident(), float(time[0]), float(rows[0][0])))
        original(self, time, rows)

    monkeypatch.setattr(HistoriesWriter, "_group", spy)
    n = 2 * ROW_GROUP_RECORDS + 5
    time = np.arange(n, dtype=float)
    with HistoriesWriter(tmp_path / "h.parquet", ["a_N"], np.float64, {}) as writer:
        for start in range(0, n, 1000):
            writer.append(time[start:start + 1000], time[None, start:start + 1000])
    main = threading.get_ident()
    assert [c[0] != main for c in calls] == [True, True, False]
    assert [c[1] for c in calls] == [c[2] for c in calls] == [0, ROW_GROUP_RECORDS,
                                                               2 * ROW_GROUP_RECORDS]
    back = pq.read_table(tmp_path / "h.parquet").column("a_N").to_numpy()
    np.testing.assert_array_equal(back, time)


def test_an_error_of_a_background_write_is_raised_by_the_writer(tmp_path, monkeypatch):
    """A row group whose write fails in the writer's thread raises its error in the caller
    (at the next full group or at the end of the block), not lost with the thread: here the
    first group's write fails and the block's end, whose own writes succeed, raises it."""
    calls = []
    original = HistoriesWriter._group

    def fail_first(self, time, rows):
        calls.append(len(time))
        if len(calls) == 1:
            raise OSError("disk full")
        original(self, time, rows)

    monkeypatch.setattr(HistoriesWriter, "_group", fail_first)
    with pytest.raises(OSError, match="disk full"):
        with HistoriesWriter(tmp_path / "h.parquet", ["a_N"], np.float64, {}) as writer:
            writer.append(np.zeros(ROW_GROUP_RECORDS + 3),
                          np.zeros((1, ROW_GROUP_RECORDS + 3)))
    assert calls[0] == ROW_GROUP_RECORDS


@pytest.mark.slow
def test_a_run_writing_as_it_goes_gives_the_file_of_its_record(tmp_path):
    """Over two row groups (6 s of the lumped track at 1.6e-4 s, 37,501 records): the same
    file bytes and summary as the run that holds its record in the file's precision, no
    record held, the file's values the record's."""
    held = simulate(LUMPED, 1.2e9, duration=6.0, progress=False, file_precision=True)
    ours = tmp_path / "streamed" / "histories.parquet"
    run = simulate(LUMPED, 1.2e9, duration=6.0, progress=False, histories_to=ours)
    assert run.record is None and run.histories_file == ours and ours.exists()
    assert pq.ParquetFile(ours).metadata.num_row_groups == 2
    paths = write_simulation(held, tmp_path / "held")
    assert _digest(ours) == _digest(paths["histories"])
    for a, b in zip(run.statistics, held.statistics, strict=True):
        np.testing.assert_array_equal(a, b)  # the same chunk statistics of float64 outputs
    np.testing.assert_array_equal(run.held_record(), held.record.astype(float))
    mine = write_simulation(run, tmp_path / "streamed")  # the summary; the file stays
    assert mine["histories"] == ours and _digest(ours) == _digest(paths["histories"])
    summary = [line for line in mine["summary"].read_text().splitlines()
               if not line.startswith("# ")]
    assert summary == [line for line in paths["summary"].read_text().splitlines()
                       if not line.startswith("# ")]
    assert read_histories(ours)["mesh_force"].shape == (37_501, 2)


def test_a_run_that_fails_leaves_no_file(tmp_path, monkeypatch):
    """The file is an atomic temporary until the run ends: a run that fails while writing
    (here the writer's second chunk) leaves neither the file nor its temporary, and inside
    deferred_writes the folder the group made is gone too."""
    calls = []
    append = HistoriesWriter.append

    def failing(self, time, values):
        calls.append(values.shape)
        if len(calls) == 2:
            raise RuntimeError("the second chunk")
        append(self, time, values)

    monkeypatch.setattr(HistoriesWriter, "append", failing)
    out = tmp_path / "run"
    with pytest.raises(RuntimeError, match="second chunk"), deferred_writes(out):
        simulate(LUMPED, 1.2e9, duration=0.5, progress=False,
                 histories_to=out / "histories.parquet")
    assert len(calls) == 2 and not out.exists() and list(tmp_path.iterdir()) == []


def test_histories_to_takes_one_path_per_point(tmp_path):
    from rackdyn.rom.dynamics.simulate import simulate_batch

    with pytest.raises(ValueError, match=r"histories_to has 1 path\(s\); allowed: one per "
                                         r"operating point \(2\)"):
        simulate_batch(LUMPED, 1.2e9, [0.05, 0.1], duration=0.01, progress=False,
                       histories_to=[tmp_path / "h.parquet"])


@pytest.mark.slow
def test_a_run_writing_as_it_goes_holds_no_record(tmp_path):
    """Python's traced allocations (NumPy's arrays) on the lumped track: the peak of a 24 s
    run less that of a 12 s run grows by the 12 s of float32 record (75,000 records of 96
    channels, 28.8 MB; measured 1.058 x) for the run that holds it, and by little for the one
    writing as it goes (measured 0.057 x: its buffer is a row group whatever the duration;
    the memory estimate counts two: rackdyn.rom.dynamics.resources.simulation_estimate)."""
    import tracemalloc

    def peak(duration, **kwargs) -> int:
        tracemalloc.start()
        try:
            simulate(LUMPED, 1.2e9, duration=duration, progress=False, **kwargs)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    record_bytes = 75_000 * 96 * 4
    growth = {}
    for name, kwargs in (("held", {"file_precision": True}),
                         ("streamed", {"histories_to": tmp_path / "h.parquet"})):
        peak(0.1, **kwargs)  # what a first run of each kind sets up
        growth[name] = (peak(24.0, **kwargs) - peak(12.0, **kwargs)) / record_bytes
    assert growth["held"] >= 1.0
    assert growth["streamed"] < 0.3
