"""Tests of rackdyn.meshes.files: atomic writes (temporary file beside the target, rename),
groups of files written all or nothing, and a full disk as one typed error."""

import errno
import os
import stat

import pytest
from rackdyn.meshes.files import (
    atomic_write,
    atomic_write_bytes,
    atomic_write_text,
    deferred_writes,
    is_disk_full,
)
from rackdyn.meshes.resources import DiskSpaceError


def test_atomic_write_gives_the_mode_of_a_file_written_in_place(tmp_path):
    """Not mkstemp's private 0600: what open() would have made, 0666 less the umask."""
    (tmp_path / "plain.txt").write_text("x")
    made = atomic_write_text(tmp_path / "atomic.txt", "x")
    mode = stat.S_IMODE(os.stat(made).st_mode)
    assert mode == stat.S_IMODE(os.stat(tmp_path / "plain.txt").st_mode)


def test_atomic_write_leaves_the_target_unchanged_on_error(tmp_path):
    target = atomic_write_bytes(tmp_path / "out.bin", b"old")

    def fail(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise RuntimeError("writer failed")

    with pytest.raises(RuntimeError, match="writer failed"):
        atomic_write(target, fail)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]  # no temporary left


# --- a full disk (ENOSPC injected at the writer; tests/test_disk_full.py mounts a real one)


def _enospc(tmp):
    with open(tmp, "wb") as fh:
        fh.write(b"x" * 1000)
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_is_one_typed_error_naming_the_file(tmp_path):
    import shutil

    target = atomic_write_bytes(tmp_path / "out.bin", b"old")
    with pytest.raises(DiskSpaceError) as info:
        atomic_write(target, _enospc, size_hint=5e6)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.path == str(target) and err.needed == 5e6
    # the space free when the error is raised (the temporary removed), as the message says
    assert err.available == pytest.approx(shutil.disk_usage(tmp_path).free, rel=1e-3)
    assert f"writing '{target}' needs about 4.8 MiB" in str(err)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]
    # without a size hint: at least what was written before the disk filled
    with pytest.raises(DiskSpaceError, match="needs at least 1,000 B"):
        atomic_write(tmp_path / "new.bin", _enospc)
    assert not (tmp_path / "new.bin").exists()


def test_arrow_style_and_quota_errors_count_as_a_full_disk():
    assert is_disk_full(OSError("[Errno 28] Error writing bytes to file. Detail: [errno 28] "
                                "No space left on device"))
    assert is_disk_full(OSError(errno.EDQUOT, os.strerror(errno.EDQUOT)))
    assert not is_disk_full(OSError(errno.EACCES, os.strerror(errno.EACCES)))
    assert not is_disk_full(ValueError("No space left on device"))


def test_no_temporary_file_can_be_made(tmp_path, monkeypatch):
    import tempfile

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(tempfile, "mkstemp", full)
    with pytest.raises(DiskSpaceError, match="needs about 3 B"):
        atomic_write_text(tmp_path / "a.txt", "abc")


def test_the_refusal_survives_a_worker_process():
    """A worker's refusal reaches the parent with its attributes (pickled)."""
    import pickle

    err = DiskSpaceError("full", needed=10.0, available=2.0, change="free space", path="/x/y")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is DiskSpaceError and str(back) == "full"
    assert (back.needed, back.available, back.change, back.path) == (10.0, 2.0, "free space",
                                                                     "/x/y")


def test_deferred_writes_are_all_or_nothing(tmp_path):
    a = atomic_write_text(tmp_path / "a.txt", "old a")
    sub = tmp_path / "new" / "deeper"
    outside = tmp_path / "outside.txt"
    with pytest.raises(DiskSpaceError), deferred_writes(a, tmp_path / "new"):
        atomic_write_text(a, "new a")
        atomic_write_text(sub / "b.txt", "new b")
        atomic_write_text(outside, "at once")  # not under a root: written at once
        assert a.read_text() == "old a" and not (sub / "b.txt").exists()
        assert outside.read_text() == "at once"
        atomic_write(sub / "c.bin", _enospc)
    assert a.read_text() == "old a"
    assert not (tmp_path / "new").exists()  # the folders the group made are gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "outside.txt"]
    with deferred_writes(tmp_path):
        atomic_write_text(a, "first")
        atomic_write_text(a, "second")  # the last write of a file counts
        atomic_write_text(sub / "b.txt", "b")
    assert a.read_text() == "second" and (sub / "b.txt").read_text() == "b"
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]
