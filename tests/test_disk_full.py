"""A filesystem too small for the output: refused before starting, or, where the disk fills up
while writing, one message naming the file, the space needed and the space free, exit 2, and
no partial result (a sweep resumes from the parts it finished).

The filesystem is a real one: a 3 MiB tmpfs mounted for the test (root with CAP_SYS_ADMIN,
as in CI). Where mounting is not possible the tests skip, naming the reason; the full-disk
path is also tested without a mount, by injecting ENOSPC at the writer
(tests/test_files.py, and :func:`test_enospc_injected_at_the_parquet_writer` here).
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pytest
from rackdyn.meshes import resources
from rackdyn.meshes.case import default_case

from rackdyn.app.cli import main

MIB = 1024**2


def _mount(where: Path, size_mib: int) -> None:
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mib}m", "tmpfs", str(where)],
                   check=True, capture_output=True, text=True)


@pytest.fixture
def small_fs(tmp_path):
    """A 3 MiB tmpfs (the issue's filesystem) at a fresh folder; unmounted afterwards."""
    where = tmp_path / f"fs-{uuid.uuid4().hex[:8]}"
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a 3 MiB tmpfs needs root and mount(8); the full-disk path is "
                    "still tested by injecting ENOSPC (tests/test_files.py)")
    try:
        _mount(where, 3)
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"cannot mount a tmpfs here ({exc.stderr.strip() or exc}); the full-disk "
                    "path is still tested by injecting ENOSPC (tests/test_files.py)")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False, capture_output=True)


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _no_check_before(monkeypatch):
    """Let the request pass the free-space check, as if another program filled the disk
    after it: the writer meets the full disk."""
    monkeypatch.setattr(resources, "check_disk", lambda estimate, *a, **k: estimate)


def test_simulate_and_report_are_refused_before_starting(small_fs, capsys):
    free = shutil.disk_usage(small_fs).free
    assert 2 * MIB < free <= 3 * MIB
    assert main(["simulate", "--duration", "5", "--out", str(small_fs / "sim")]) == 2
    err = capsys.readouterr().err
    # 5 s at 5.6 kHz x 115 channels in float32: about 12.7 MiB of histories
    assert "refused before starting: the output needs about 12." in err, err
    assert "MiB on disk" in err and f"{free / MIB:.1f} MiB free at" in err
    assert "shorten --duration" in err and "choose another --out" in err
    assert main(["report", "--out", str(small_fs / "report")]) == 2
    err = capsys.readouterr().err
    assert "refused before starting: the output needs about" in err and "free at" in err
    assert "Traceback" not in err
    assert list(small_fs.iterdir()) == []  # nothing written, not even the folder


def test_a_disk_filling_up_keeps_the_previous_result(small_fs, capsys, monkeypatch):
    out = small_fs / "sim"
    assert main(["simulate", "--duration", "0.1", "--out", str(out)]) == 0
    before = _files(out)
    assert set(before) == {"histories.parquet", "summary.csv"}
    capsys.readouterr()
    _no_check_before(monkeypatch)
    assert main(["simulate", "--duration", "5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if ": error: " in line]
    assert len(lines) == 1, err  # one message
    assert f"the disk is full: writing '{out / 'histories.parquet'}' needs about 12." in err
    free = shutil.disk_usage(small_fs).free
    assert f"{free / MIB:.1f} MiB is free" in err and "Traceback" not in err
    assert _files(out) == before  # the old result, whole; no temporary left


def test_a_sweep_on_a_full_disk_keeps_its_parts_and_resumes(small_fs, monkeypatch):
    """Kept histories of 0.3 s (about 0.6 MiB each) fill the 3 MiB disk after a few points;
    after the disk is enlarged the rerun reuses every part already written."""
    from rackdyn.meshes.resources import DiskSpaceError
    from rackdyn.rom.analysis.operating_points import OperatingPoint

    from rackdyn.app.sweep import run_sweep

    case = default_case()
    out = small_fs / "sweep"
    grades = [0.05, 0.1, 0.15, 0.2, 0.25]
    keep = [OperatingPoint("iso", g, case.operation.speed) for g in grades]
    _no_check_before(monkeypatch)
    with pytest.raises(DiskSpaceError, match=r"the disk is full: writing .*histories\.parquet"
                                             r"' needs about .* is free") as info:
        run_sweep(case, out, ["iso"], grades, [case.operation.speed], duration=0.3,
                  workers=1, progress=False, keep_histories=keep, batch_size=1)
    assert info.value.needed > info.value.available
    parts = sorted((out / "parts").glob("*.csv"))
    assert 1 <= len(parts) < len(grades)
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]  # no temporary left
    assert not (out / "sweep.csv").exists()
    stamps = {p.name: p.stat().st_mtime_ns for p in parts}
    subprocess.run(["mount", "-o", "remount,size=64m", str(small_fs)], check=True)
    table = run_sweep(case, out, ["iso"], grades, [case.operation.speed], duration=0.3,
                      workers=1, progress=False, keep_histories=keep, batch_size=1)
    assert set(table.grade_permille) == {g * 1e3 for g in grades}
    assert {p.name: p.stat().st_mtime_ns for p in parts} == stamps  # reused, not redone


def test_enospc_injected_at_the_parquet_writer(tmp_path, capsys, monkeypatch):
    """Without a mount: Arrow's writer fails as on a full disk (an OSError whose message holds
    errno 28); the command gives one message and leaves nothing."""
    import pyarrow.parquet as pq

    def full(self, table, row_group_size=None):  # a row group's write fails
        raise OSError(f"[Errno {errno.ENOSPC}] Error writing bytes to file. Detail: "
                      f"[errno {errno.ENOSPC}] No space left on device")

    monkeypatch.setattr(pq.ParquetWriter, "write_table", full)
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "0.05", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"the disk is full: writing '{out / 'histories.parquet'}' needs about" in err
    assert "is free on its filesystem" in err and "Traceback" not in err
    assert not out.exists()  # the folder the command made is gone too
