"""Tests of rackdyn.meshes.files: atomic writes (temporary file beside the target, rename)."""

import os
import stat

import pytest
from rackdyn.meshes.files import atomic_write, atomic_write_bytes, atomic_write_text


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
