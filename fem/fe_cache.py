"""Cache of FE results, keyed by everything they depend on.

The key is the SHA-256 of the case sections that change the FE result (gear, rack, supports,
material), the mesh size, element, positions and options, and :data:`CACHE_VERSION` (bumped
whenever the FE code changes its numbers). Entries are ``.npz`` files in the cache directory:
``$RACKDYN_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rackdyn`` or ``~/.cache/rackdyn``.
A write goes to a temporary file in the same directory and is renamed into place, so an
interrupted run never leaves a half-written entry; an unreadable entry is ignored and
recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
from rackdyn.meshes.files import atomic_write

__all__ = ["CACHE_VERSION", "cache_dir", "cache_key", "load", "store"]

#: Bump when the FE method changes its results.
CACHE_VERSION = "fe-1"

_SECTIONS = ("gear", "rack", "supports", "material")


def cache_dir() -> Path:
    """The cache directory (created on demand)."""
    env = os.environ.get("RACKDYN_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rackdyn"


def cache_key(case, positions, **options) -> str:
    """Hex digest identifying an FE result."""
    data = case.to_toml_dict()
    record = {
        "version": CACHE_VERSION,
        "case": {s: data[s] for s in _SECTIONS},
        "positions": hashlib.sha256(np.ascontiguousarray(positions, dtype=float).tobytes())
        .hexdigest(),
        "options": options,
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()


def _path(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


def load(key: str) -> dict | None:
    """The cached arrays of ``key``, or None (missing or unreadable)."""
    path = _path(key)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, pickle.UnpicklingError):
        return None


def store(key: str, arrays: dict) -> Path:
    """Write arrays under ``key`` atomically; returns the path."""
    path = _path(key)

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(path, write)
    return path
