"""The histories file (``histories.parquet``) and its writer, by row groups.

The layout: column ``time_s`` (float64) and one column per channel by its flat name, in the
file's precision (float32 or float64), every column non-null, with the schema metadata
pandas' own conversion of the wide table gives (:func:`pandas_metadata`) beside rackdyn's
(the run metadata, the channel list; rackdyn.rom.dynamics.simulate.write_histories). No
dictionary encoding, no compression, statistics for ``time_s`` only (the reasons beside
:class:`HistoriesWriter`).

Row groups of :data:`ROW_GROUP_RECORDS` records. A run can then write its histories as it
goes (:meth:`HistoriesWriter.append`, each chunk's records as the loop hands them over:
``rackdyn simulate``) from two buffers of a row group, reused: the run holds no record of
its own; each full row group is written by a thread of its own while the run fills the other
buffer (Arrow writes without the GIL, so the write, with its page-cache copies, overlaps the
time loop on a second core). A record held in memory is written in the same row groups
(:meth:`HistoriesWriter.write_record`), so both give the same bytes (tests/
test_histories_file.py). Why: a run's memory no longer grows with its duration (the 40 s
lumped run's peak 182 against 258 MiB through the command, a row group of the default
case's 96 channels being 12.6 MB, touched once). The time it was meant to save, the first
touch of a record's new pages (about 2.6 ms of the lumped command's simulated second in an
earlier profile), measured within the noise when it was built (docs/performance.md).
"""

from __future__ import annotations

import json

import numpy as np

__all__ = ["ROW_GROUP_RECORDS", "HistoriesWriter", "arrow_column", "histories_schema",
           "pandas_metadata"]

#: Records per row group (2^15: 5.2 s of the lumped track's default records, 5.9 s of the
#: flexible track's).
ROW_GROUP_RECORDS = 32_768


def arrow_column(values: np.ndarray):
    """A 1-D float NumPy array as an Arrow array over its memory, without nulls (as
    ``pa.array`` gives it; pa.array also asks whether pandas is installed, importing it:
    0.3 s of a command's start)."""
    import pyarrow as pa

    values = np.ascontiguousarray(values)
    return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), values.size,
                                 [None, pa.py_buffer(values)])


def pandas_metadata(names, dtypes) -> dict[bytes, bytes]:
    """The schema metadata ``pa.Schema.from_pandas(frame, preserve_index=False)`` gives a
    frame of float columns ``names`` of the NumPy ``dtypes`` (pyarrow.pandas_compat.
    construct_metadata: no index, the column entries, the frame's empty ``attrs``, creator
    and pandas version), made without importing pandas (0.3 s of a command's start); the
    key order is pyarrow's. tests/test_simulate.py holds it to pyarrow's own conversion."""
    from importlib.metadata import version

    import pyarrow as pa

    columns = [{"name": n, "field_name": n, "pandas_type": t, "numpy_type": t,
                "metadata": None} for n, t in zip(names, dtypes, strict=True)]
    meta = {"index_columns": [], "column_indexes": [], "columns": columns, "attributes": {},
            "creator": {"library": "pyarrow", "version": pa.__version__},
            "pandas_version": version("pandas")}
    return {b"pandas": json.dumps(meta).encode("utf8")}


def histories_schema(names, dtype, metadata: dict[bytes, bytes]):
    """The Arrow schema of a histories file: ``time_s`` float64 and the channels ``names`` in
    ``dtype``, all non-null, with pandas' metadata and then ``metadata``.

    Every column is declared non-null (a history has no missing values; the loop stops on a
    non-finite state): the writer then encodes no definition levels, a pass of its own over
    every value (profiled with perf: 7 % of the write; the write of a 40 s record took 0.071
    instead of 0.085 s, min of 10). Readers see the same values."""
    import pyarrow as pa

    dtype = np.dtype(dtype)
    arrow_type = pa.from_numpy_dtype(dtype)
    fields = ([pa.field("time_s", pa.float64(), nullable=False)]
              + [pa.field(n, arrow_type, nullable=False) for n in names])
    meta = pandas_metadata(["time_s", *names], ["float64"] + [dtype.name] * len(names))
    return pa.schema(fields, metadata={**meta, **metadata})


class HistoriesWriter:
    """Write a histories file at ``path`` by row groups of :data:`ROW_GROUP_RECORDS`
    records: channels ``names`` in ``dtype`` (the file's precision), schema metadata
    ``metadata`` (bytes -> bytes; :func:`histories_schema`). A context manager: the file is
    complete when the block ends (the caller makes it atomic: rackdyn.meshes.files.
    atomic_file).

    Writer settings: no dictionary encoding (it never pays on float channels and cost 10x
    the write time); no compression (snappy made the file of 20 s 9 % smaller, 59 instead of
    65 MB, and cost 0.0016 s CPU per simulated second, 8 % of the command's 0.02 s budget;
    the data are the same, pass the file through a compressor if needed); column statistics
    (min/max per row group) for ``time_s`` only, the one column a reader filters rows by (for
    the 80 float channels they were a pass of their own over the record: 0.0006 s CPU per
    simulated second, profiled at 20 s simulated).
    """

    def __init__(self, path, names, dtype, metadata: dict[bytes, bytes]):
        import pyarrow.parquet as pq

        self.dtype = np.dtype(dtype)
        self.schema = histories_schema(names, self.dtype, metadata)
        self.n_channels = len(names)
        self.records = 0  # written or buffered
        # two buffers of a row group's values and times, made at the first append: one
        # filled by append while the other is written (:meth:`_flush`)
        self._buffers: list[tuple[np.ndarray, np.ndarray]] = []
        self._filled = 0
        self._groups = 0  # row groups written
        self._pending = None  # the row group being written in the background (a Future)
        self._thread = None  # its executor, made at the first background write
        self._writer = pq.ParquetWriter(path, self.schema, use_dictionary=False,
                                        compression="none", write_statistics=["time_s"])

    def __enter__(self) -> HistoriesWriter:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        try:
            self._wait(raise_error=kind is None)
            if kind is None:
                self._flush(background=False)
                if self._groups == 0:  # no records: one empty row group, as write_record
                    self._group(np.empty(0), (np.empty(0, self.dtype) for _ in
                                              range(self.n_channels)))
        finally:
            if self._thread is not None:
                self._thread.shutdown(wait=True)
            self._writer.close()

    def _group(self, time: np.ndarray, rows) -> None:
        import pyarrow as pa

        columns = [arrow_column(np.asarray(time, float))]
        columns += [arrow_column(r) for r in rows]
        self._writer.write_table(pa.Table.from_arrays(columns, schema=self.schema),
                                 row_group_size=ROW_GROUP_RECORDS)
        self._groups += 1

    def append(self, time: np.ndarray, values: np.ndarray) -> None:
        """Append records: ``time`` (k,) s and ``values`` (n_channels, k) (float64 outputs:
        each value rounded once to the file's precision, as a store into a float32 record
        rounds), through the reused buffers; a row group is written when it is full, in the
        background (:meth:`_flush`)."""
        if values.shape[0] != self.n_channels or time.shape[0] != values.shape[1]:
            raise ValueError(f"values of shape {values.shape} and time of shape "
                             f"{time.shape}; allowed: ({self.n_channels}, k) and (k,)")
        if not self._buffers:
            self._buffers = [(np.empty((self.n_channels, ROW_GROUP_RECORDS), self.dtype),
                              np.empty(ROW_GROUP_RECORDS)) for _ in range(2)]
        k, i = values.shape[1], 0
        while i < k:
            buffer, times = self._buffers[0]
            take = min(k - i, ROW_GROUP_RECORDS - self._filled)
            buffer[:, self._filled:self._filled + take] = values[:, i:i + take]
            times[self._filled:self._filled + take] = time[i:i + take]
            self._filled += take
            i += take
            if self._filled == ROW_GROUP_RECORDS:
                self._flush(background=True)
        self.records += k

    def _wait(self, raise_error: bool = True) -> None:
        """Wait for the row group being written in the background; its error, if any, is
        raised here (``raise_error`` False: dropped, the run's own error goes on)."""
        pending, self._pending = self._pending, None
        if pending is not None:
            error = pending.exception()
            if error is not None and raise_error:
                raise error

    def _flush(self, background: bool) -> None:
        """Write the filled part of the current buffer as a row group: ``background`` True
        in a thread of its own while :meth:`append` fills the other buffer (Arrow's
        ``write_table`` runs without the GIL, so the write overlaps the time loop on a second
        core; the row groups are written one at a time, in order: the same bytes), else
        here. Choice: one writer thread and two buffers; the run's memory estimate counts
        the two (rackdyn.rom.dynamics.resources)."""
        if not self._filled:
            return
        self._wait()
        n = self._filled
        buffer, times = self._buffers[0]
        rows = [row[:n] for row in buffer]
        if background:
            from concurrent.futures import ThreadPoolExecutor

            if self._thread is None:
                self._thread = ThreadPoolExecutor(1, thread_name_prefix="histories")
            self._pending = self._thread.submit(self._group, times[:n], rows)
            self._buffers.reverse()  # fill the other buffer meanwhile
        else:
            self._group(times[:n], rows)
        self._filled = 0

    def write_record(self, time: np.ndarray, record: np.ndarray) -> None:
        """Write a whole record held in memory: ``time`` (m,) s, ``record`` (n_channels, m),
        by row groups, each channel cast to the file's dtype on its own (a row of the record,
        contiguous in time: the row and its cast stay in the cache for the writer; no copy
        when it has the file's dtype). The same row groups as :meth:`append` of the same
        records."""
        if self._filled or self.records:
            raise ValueError("write_record after append; allowed: one or the other")
        m = record.shape[1]
        for start in range(0, max(m, 1), ROW_GROUP_RECORDS):
            stop = min(start + ROW_GROUP_RECORDS, m)
            self._group(time[start:stop],
                        (row[start:stop].astype(self.dtype, copy=False) for row in record))
        self.records = m
