"""Input checks shared by the array kernels of :mod:`rackdyn.rom`.

One place for "a finite float array" so that every kernel refuses NaN, inf and non-numbers
with the same message: the argument's name, the value or its shape, and what is allowed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["finite_array"]


def finite_array(x, name: str, min_ndim: int = 0, min_size: int = 1) -> np.ndarray:
    """``x`` as a float array; ValueError unless it has at least ``min_ndim`` dimensions, at
    least ``min_size`` elements, and only finite values."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of real numbers, got {x!r}") from exc
    if arr.size < max(min_size, 1):
        raise ValueError(
            f"{name} has {arr.size} value(s) (shape {arr.shape}); allowed: at least "
            f"{max(min_size, 1)}"
        )
    if arr.ndim < min_ndim:
        raise ValueError(
            f"{name} must have at least {min_ndim} dimension(s), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} contains NaN or inf (first at index {tuple(int(i) for i in bad)}: "
            f"{arr[tuple(bad)]}); only finite values are allowed"
        )
    return arr
