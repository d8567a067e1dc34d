"""The mean and the RMS about the mean of each row of a block of records, compiled.

The formula is :func:`rackdyn.rom.analysis.statistics.mean_and_rms_about_mean`'s
(``mean = mean(x)``, ``RMS = sqrt(mean((x - mean)**2))``, docs/theory/indices.md); this is its
loop for the time loop's chunks (rackdyn.rom.dynamics.simulate.ChunkStatistics: float64
blocks (batch, channels, k), k about 2,000 records, each row contiguous in time), where
NumPy's form made five passes over a 1.5 MB block (the finite check, the mean, the
deviations, their squares, their mean) and cost 1.0 ms per simulated second of the lumped
track's command (6,250 records of 96 channels; 0.32 ms a block), against 0.033 ms for this
kernel (two passes over each 16 kB row while it is in the L1 cache; measured alternately in
one process, least of 200).

Choice an engineer would question: the sums may be reassociated (``fastmath`` with
``reassoc``), so that they run in four-wide vector registers with several partial sums. The
result is then not NumPy's to the bit (NumPy sums pairwise), but within a few rounding
errors of the exact sums, as NumPy's is (measured 8.9e-16 on the mean, 4.4e-16 relative on
the RMS of unit-variance rows; tests/test_compiled_statistics.py), and the chunks' values are
joined by the pairwise update anyway (rackdyn.rom.analysis.statistics.combine_mean_and_rms).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time

__all__ = ["block_mean_and_rms"]


@njit(cache=True, fastmath={"contract", "reassoc", "nsz", "arcp"})
def _rows_mean_and_rms(rows, count, mean, rms):
    """mean[b, c], rms[b, c] of the first ``count`` (>= 1) values of the rows rows[b, c, :]
    (a C-contiguous array): the mean, then the mean square of the deviations from it, in two
    passes over the row. A row with a value that is not finite gives a mean or RMS that is
    not finite (NaN or inf)."""
    nb, nc = rows.shape[0], rows.shape[1]
    for b in range(nb):
        for c in range(nc):
            row = rows[b, c]
            total = 0.0
            for i in range(count):
                total += row[i]
            m = total / count
            squares = 0.0
            for i in range(count):
                d = row[i] - m
                squares += d * d
            mean[b, c] = m
            rms[b, c] = np.sqrt(squares / count)


def _rows_in_place(block: np.ndarray) -> tuple[np.ndarray, int]:
    """(rows, count): ``block`` (batch, channels, k) as the first ``count`` values of each
    row of a C-contiguous array ``rows``: the block itself if it is C-contiguous; the
    buffer's rows if it is the first records of a C-contiguous buffer (buf[:, :, :k], as the
    time loop's chunks are: 'A' layout, on which the kernel's loop does not vectorise,
    13x slower), as a view of the memory the block's owner holds; else a contiguous copy."""
    if block.flags.c_contiguous:
        return block, block.shape[-1]
    nb, nc, k = block.shape
    size = block.itemsize
    row = block.strides[1] // size  # the buffer's records per row
    owner = block.base
    while isinstance(getattr(owner, "base", None), np.ndarray):
        owner = owner.base
    if (isinstance(owner, np.ndarray) and block.strides[2] == size
            and block.strides[1] == row * size and row >= k
            and block.strides[0] == nc * row * size):
        start, end = owner.ctypes.data, owner.ctypes.data + owner.nbytes
        first = block.ctypes.data
        if start <= first and first + nb * nc * row * size <= end:
            rows = np.lib.stride_tricks.as_strided(block, (nb, nc, row),
                                                    (nc * row * size, row * size, size),
                                                    writeable=False)
            return rows, k
    return np.ascontiguousarray(block), k


def block_mean_and_rms(block) -> tuple[np.ndarray, np.ndarray]:
    """Mean and RMS about the mean along the last axis of ``block`` (batch, channels, k),
    finite float64 values in any unit, k >= 1 (the time axis; a C-contiguous block, or the
    first k records of a C-contiguous buffer, is read in place, another is copied).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Mean and RMS about the mean, each (batch, channels), in the unit of ``block``.

    Raises
    ------
    ValueError
        A block that is not 3-D float64 or has no records, or a row with a value that is not
        finite (named by its batch and channel index).
    """
    values = np.asarray(block)
    if values.ndim != 3 or values.shape[-1] == 0 or values.dtype != np.float64:
        raise ValueError(f"block of shape {values.shape} and dtype {values.dtype}; allowed: "
                         "(batch, channels, k) float64 with k >= 1")
    rows, count = _rows_in_place(values)
    mean = np.empty(values.shape[:2])
    rms = np.empty(values.shape[:2])
    _rows_mean_and_rms(rows, count, mean, rms)
    bad = ~(np.isfinite(mean) & np.isfinite(rms))
    if bad.any():
        b, c = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"block[{b}, {c}] has a value that is not finite; allowed: finite "
                         "values")
    return mean, rms


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
