"""CSV files of the validation runs (``python -m rackdyn.validation.<run> --out DIR``).

Each run that prints a table also writes it, with ``--out DIR``, as ``DIR/<name>.csv``: a
header row of column names that carry their units, one row per line of the printed table,
numbers to 6 significant digits, written atomically (:func:`rackdyn.meshes.files.
atomic_write_text`). The documentation's validation pages are built from these files
(``docs/publish.py`` copies them into ``docs/validation/data/``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from rackdyn.meshes.files import atomic_write_text

__all__ = ["write_tables"]


def write_tables(out_dir: str | os.PathLike, tables: Mapping[str, pd.DataFrame]) -> list[Path]:
    """Write each ``{name: table}`` as ``out_dir/<name>.csv`` (the index is written only if
    it is named); returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, df in tables.items():
        named = any(n is not None for n in df.index.names)
        path = out / f"{name}.csv"
        atomic_write_text(path, df.to_csv(index=named, float_format="%.6g"))
        paths.append(path)
    return paths
