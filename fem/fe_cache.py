"""Cache of FE results, keyed by everything they depend on.

The key is the SHA-256 (:func:`rackdyn.meshes.provenance.stable_hash`) of the case sections that
change the FE result (gear, rack, supports, material), the positions, the mesh size, element
and options, and the code version of the modules that compute it
(:func:`rackdyn.meshes.provenance.code_version` of ``meshes`` and ``fem``: the package version
plus a hash of their source), so an edit of the FE code never serves an old curve. Entries are
``<key>.npz`` files in the cache directory: ``$RACKDYN_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/rackdyn`` or ``~/.cache/rackdyn``.

Integrity:

* a write goes to a temporary file in the same directory and is renamed into place
  (:func:`rackdyn.meshes.files.atomic_write`), so a run killed while writing leaves no entry
  (at most a hidden ``.<key>.npz.*.tmp.npz`` file that is never read, removed by a later
  store once it is a day old) or a complete one;
* every entry carries its own key and a SHA-256 checksum of its arrays (names, dtypes, shapes,
  bytes). An entry that cannot be read, whose key differs or whose checksum does not match is
  reported (:class:`CacheWarning`), removed and recomputed;
* two processes computing the same entry at once both succeed: each writes its own temporary
  file and the renames replace one complete entry by another complete, identical one.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pickle
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
from rackdyn.meshes.files import atomic_write
from rackdyn.meshes.provenance import code_version, stable_hash

__all__ = ["CacheWarning", "cache_dir", "cache_key", "checksum", "load", "store"]

_SECTIONS = ("gear", "rack", "supports", "material")

#: Reserved array names of an entry: its key and its checksum.
_KEY, _SUM = "__key__", "__sha256__"


class CacheWarning(UserWarning):
    """A cache entry was found corrupt or mismatched and will be recomputed."""


def cache_dir() -> Path:
    """The cache directory (created on demand)."""
    env = os.environ.get("RACKDYN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rackdyn"


def cache_key(case, positions, **options) -> str:
    """Hex digest identifying an FE result: case sections, positions, options, code version."""
    data = case.to_toml_dict()
    record = {
        "code": code_version("meshes", "fem"),
        "case": {s: data[s] for s in _SECTIONS},
        "positions": np.ascontiguousarray(positions, dtype=float),
        "options": {k: (str(v) if not isinstance(v, (int, float, str, type(None))) else v)
                    for k, v in options.items()},
    }
    return stable_hash(record)


def checksum(arrays: dict) -> str:
    """SHA-256 over the arrays of an entry (sorted names, dtype, shape, bytes)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _path(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


def _discard(path: Path, why: str) -> None:
    warnings.warn(f"FE cache entry {path} is {why}; it is removed and recomputed",
                  CacheWarning, stacklevel=3)
    path.unlink(missing_ok=True)


def load(key: str) -> dict | None:
    """The cached arrays of ``key``, or None (missing, unreadable, mismatched or corrupt)."""
    path = _path(key)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, pickle.UnpicklingError) as exc:
        _discard(path, f"unreadable ({type(exc).__name__})")
        return None
    stored_key, stored_sum = arrays.pop(_KEY, None), arrays.pop(_SUM, None)
    if stored_key is None or stored_sum is None:
        _discard(path, "without key or checksum (an older format)")
        return None
    if str(stored_key) != key:
        _discard(path, "filed under another key")
        return None
    if str(stored_sum) != checksum(arrays):
        _discard(path, "corrupt (checksum mismatch)")
        return None
    return arrays


def store(key: str, arrays: dict) -> Path:
    """Write arrays under ``key`` atomically, with the key and a checksum; returns the path."""
    if _KEY in arrays or _SUM in arrays:
        raise ValueError(f"array names {_KEY!r} and {_SUM!r} are reserved")
    path = _path(key)
    entry = {**arrays, _KEY: np.array(key), _SUM: np.array(checksum(arrays))}

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **entry)
            fh.flush()
            os.fsync(fh.fileno())

    atomic_write(path, write)
    _remove_stale_temporaries(path.parent)
    return path


#: Age (s) after which a temporary file in the cache is a leftover of a killed run.
STALE_TEMPORARY_S = 24 * 3600.0


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove temporary files of writes killed long ago (a running writer's file is young)."""
    now = time.time()
    for tmp in folder.glob(".*.tmp.npz"):
        with contextlib.suppress(OSError):
            if now - tmp.stat().st_mtime > STALE_TEMPORARY_S:
                tmp.unlink()
