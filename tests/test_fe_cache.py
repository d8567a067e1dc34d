"""FE cache: keys with the code version, checksummed entries, kills and concurrent writers."""

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from rackdyn.fem import fe_cache
from rackdyn.meshes import provenance
from rackdyn.meshes.case import default_case


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    return tmp_path


def _entries(path):
    """Complete entries (``<key>.npz``); not the hidden temporary files of a write."""
    return sorted(p.name for p in path.glob("*.npz") if not p.name.startswith("."))


def test_key_changes_with_the_code_version(monkeypatch):
    case, x = default_case(), np.linspace(0.6, 1.2, 10)
    before = fe_cache.cache_key(case, x, size=0.006)
    # an edit of any fem module changes its source hash, hence the key
    monkeypatch.setattr(provenance, "source_hash", lambda sub: "edited" if sub == "fem" else
                        provenance.SUBPACKAGES.index(sub))
    assert fe_cache.cache_key(case, x, size=0.006) != before


def test_code_version_hashes_the_source_files():
    import hashlib
    from importlib import resources

    root = resources.files("rackdyn.fem")
    h = hashlib.sha256()
    for item in sorted((p for p in root.iterdir() if p.name.endswith(".py")),
                       key=lambda p: p.name):
        data = item.read_bytes()
        h.update(f"{item.name}\0{len(data)}\0".encode())
        h.update(data)
    assert provenance.source_hash("fem") == h.hexdigest()  # fem has no subfolders
    assert provenance.code_version("fem").startswith(provenance.package_version() + "+")


def test_entry_carries_key_and_checksum_and_a_corrupt_one_is_reported(cache):
    key = "a" * 64
    arrays = {"C_rack": np.arange(12.0).reshape(3, 4), "s_grid": np.linspace(0, 1, 5)}
    path = fe_cache.store(key, arrays)
    back = fe_cache.load(key)
    assert set(back) == set(arrays) and np.array_equal(back["C_rack"], arrays["C_rack"])
    # flip one byte of an array's data inside the (uncompressed) npz: still a valid zip
    # member layout for numpy, but the checksum no longer matches
    raw = bytearray(path.read_bytes())
    at = raw.find(np.float64(7.0).tobytes())
    assert at > 0
    raw[at + 7] ^= 0x01
    path.write_bytes(bytes(raw))
    with pytest.warns(fe_cache.CacheWarning, match="corrupt|unreadable"):
        assert fe_cache.load(key) is None
    assert not path.exists()  # removed, so the next run recomputes and stores again


def test_an_entry_under_another_name_is_not_served(cache):
    fe_cache.store("b" * 64, {"a": np.ones(3)})
    os.replace(cache / f"{'b' * 64}.npz", cache / f"{'c' * 64}.npz")
    with pytest.warns(fe_cache.CacheWarning, match="another key"):
        assert fe_cache.load("c" * 64) is None


def test_truncated_entry_is_detected(cache):
    path = fe_cache.store("d" * 64, {"a": np.arange(1000.0)})
    path.write_bytes(path.read_bytes()[:500])
    with pytest.warns(fe_cache.CacheWarning):
        assert fe_cache.load("d" * 64) is None


KILLED_WHILE_WRITING = textwrap.dedent("""
    import os, signal, numpy as np
    from rackdyn.fem import fe_cache

    real = np.savez
    def savez_then_die(fh, **arrays):
        real(fh, **arrays)              # the whole entry goes into the temporary file ...
        fh.flush()
        fh.truncate(fh.tell() // 2)     # ... half of it reaches the disk ...
        os.kill(os.getpid(), signal.SIGKILL)  # ... and the process is killed
    np.savez = savez_then_die
    fe_cache.store("e" * 64, {"C_rack": np.arange(4096.0)})
""")


def test_killed_while_writing_leaves_no_entry(cache):
    proc = subprocess.run([sys.executable, "-c", KILLED_WHILE_WRITING], capture_output=True,
                          env={**os.environ, "RACKDYN_CACHE_DIR": str(cache)}, check=False)
    assert proc.returncode == -signal.SIGKILL
    assert _entries(cache) == []
    assert list(cache.glob(".*.tmp.npz"))  # the half-written temporary file, never read
    assert fe_cache.load("e" * 64) is None


FE_RUN = textwrap.dedent("""
    import sys
    from rackdyn.meshes.case import default_case
    from rackdyn.fem.fe_stiffness import fe_curve
    c = fe_curve(default_case(), size=0.015, n_positions=4, progress=False)
    print(repr(float(c.mean)), c.metadata["cached"])
""")


def _fe_process(cache, extra=""):
    return subprocess.Popen([sys.executable, "-c", extra + FE_RUN], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "RACKDYN_CACHE_DIR": str(cache),
                                 "OMP_NUM_THREADS": "1"})


@pytest.mark.slow
def test_fe_killed_while_storing_then_rerun_and_two_writers_at_once(cache):
    """A coarse FE curve (15 mm, 4 positions): killed while writing its entry, the next run
    finds none and recomputes; two processes computing the same entry both succeed and
    leave one valid entry; a third run reads it."""
    kill = ("import numpy as np, os, signal\n"
            "_real = np.savez\n"
            "def _die(fh, **a):\n"
            "    _real(fh, **a); fh.flush(); fh.truncate(fh.tell() // 3)\n"
            "    os.kill(os.getpid(), signal.SIGKILL)\n"
            "np.savez = _die\n")
    p = _fe_process(cache, kill)
    p.communicate(timeout=600)
    assert p.returncode == -signal.SIGKILL
    assert _entries(cache) == []
    a, b = _fe_process(cache), _fe_process(cache)
    out_a, err_a = a.communicate(timeout=600)
    out_b, err_b = b.communicate(timeout=600)
    assert a.returncode == 0, err_a
    assert b.returncode == 0, err_b
    assert len(_entries(cache)) == 1
    assert out_a.split()[0] == out_b.split()[0]
    c = _fe_process(cache)
    out_c, err_c = c.communicate(timeout=600)
    assert c.returncode == 0 and "CacheWarning" not in err_c
    assert out_c.split() == [out_a.split()[0], "True"]
    # a corrupt entry: reported, recomputed (not served), the same curve again
    entry = cache / _entries(cache)[0]
    raw = bytearray(entry.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    entry.write_bytes(bytes(raw))
    d = _fe_process(cache)
    out_d, err_d = d.communicate(timeout=600)
    assert d.returncode == 0, err_d
    assert "CacheWarning" in err_d and "recomputed" in err_d
    assert out_d.split() == [out_a.split()[0], "False"]
    assert len(_entries(cache)) == 1


def test_old_temporaries_are_removed_young_ones_kept(cache):
    old, young = cache / ".x.npz.1.tmp.npz", cache / ".y.npz.2.tmp.npz"
    for p in (old, young):
        p.write_bytes(b"partial")
    stale = fe_cache.STALE_TEMPORARY_S + 60
    os.utime(old, (old.stat().st_atime - stale, old.stat().st_mtime - stale))
    fe_cache.store("f" * 64, {"a": np.zeros(2)})
    assert not old.exists() and young.exists()
