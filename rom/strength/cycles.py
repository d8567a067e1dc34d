"""Rainflow cycle counting by ASTM E1049-85 (2017), clause 5.4.4, through the ``rainflow``
package (Janiszewski; the three-point rule with half cycles for the residue, as the standard
writes it).

The counting itself is the library's. Ours is only the reduction of a sampled history to its
turning points first (:func:`turning_points`: plateaus merged, every point where the slope
changes sign kept, and both ends), which is ASTM's own first step (5.4.4.1, "reduce the history
to a sequence of peaks and valleys") done with NumPy so that the library's Python loop walks
only the reversals; the cycles are the same (tests/test_cycles.py). The indices of the
cycles point into the original samples, so a cycle can be given to the part (tooth, fastener)
whose load started it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import rainflow

__all__ = ["Cycles", "turning_points", "nested_cycles", "rainflow_cycles"]


def turning_points(values) -> tuple[np.ndarray, np.ndarray]:
    """Indices and values of the peaks and valleys of a history (both ends kept).

    Consecutive equal values count once (the first of them); a point is kept where the sign
    of the slope changes. ``values`` 1-D, any unit; returns ``(index, value)``.
    """
    y = np.asarray(values, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"values must be one-dimensional, got shape {y.shape}")
    if y.size == 0:
        return np.zeros(0, dtype=np.int64), y
    if not np.all(np.isfinite(y)):
        raise ValueError("values must be finite numbers")
    idx = np.concatenate(([0], np.nonzero(np.diff(y) != 0.0)[0] + 1))
    z = y[idx]
    if z.size < 3:
        return idx, z
    slope = np.sign(np.diff(z))
    turn = np.nonzero(slope[1:] != slope[:-1])[0] + 1
    keep = np.concatenate(([0], turn, [z.size - 1]))
    return idx[keep], z[keep]


@dataclass(frozen=True)
class Cycles:
    """Rainflow cycles of a history (arrays of equal length, one entry per counted cycle).

    Attributes
    ----------
    range : unit of the history -- peak-to-valley range of the cycle
    mean : unit of the history -- mean of its two extremes
    count : - -- 1.0 (full cycle) or 0.5 (half cycle)
    start : int -- index into the original samples where the cycle's first reversal lies
    """

    range: np.ndarray
    mean: np.ndarray
    count: np.ndarray
    start: np.ndarray

    @property
    def total(self) -> float:
        """Number of cycles (half cycles count 0.5)."""
        return float(self.count.sum())

    def table(self, unit: str = "") -> dict[tuple[float, float], float]:
        """{(range, mean): count} summed over equal cycles (for comparison with a table)."""
        out: dict[tuple[float, float], float] = {}
        for r, m, c in zip(self.range, self.mean, self.count, strict=True):
            key = (float(r), float(m))
            out[key] = out.get(key, 0.0) + float(c)
        return out


#: Passes of :func:`nested_cycles` stop when one finds fewer than this share of the remaining
#: reversals (the rest is left to the library's loop).
NESTED_STOP_SHARE = 0.02


def nested_cycles(z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed cycles of an alternating sequence of reversals that lie nested between
    their neighbours, found with NumPy; returns ``(kept, first, second)``: the positions of
    the reversals left, and of the two reversals of each cycle found.

    Four consecutive reversals a, b, c, d with |b - c| < |a - b| and |b - c| <= |c - d|: the
    three-point rule of ASTM E1049-85 5.4.4 (as the ``rainflow`` package runs it) counts b-c as
    one full cycle when it reads d, and then goes on exactly as on the sequence without b and
    c (the equivalence of the four-point and the three-point rule, McInnes and Meehan 2008,
    Int. J. Fatigue 30, 547-559; with the strict first inequality a tie goes the way the
    three-point rule takes it, and b is never the starting point, so no half cycle is
    concerned). Two such pairs are never adjacent; all found in a pass are removed together
    and the pass repeats on what is left until it finds few (:data:`NESTED_STOP_SHARE`). The
    library then counts the rest: together the same cycles as the library on the whole
    sequence (tests/test_cycles.py checks it to the last bit on random histories).
    """
    v = np.asarray(z, dtype=float)
    pos = np.arange(v.size)
    first, second = [], []
    while pos.size >= 4:
        r = np.abs(np.diff(v[pos]))
        k = np.nonzero((r[1:-1] < r[:-2]) & (r[1:-1] <= r[2:]))[0] + 1
        if k.size == 0:
            break
        first.append(pos[k])
        second.append(pos[k + 1])
        keep = np.ones(pos.size, dtype=bool)
        keep[k] = False
        keep[k + 1] = False
        done = k.size < NESTED_STOP_SHARE * pos.size
        pos = pos[keep]
        if done:
            break
    empty = np.zeros(0, dtype=np.int64)
    return (pos, np.concatenate(first) if first else empty,
            np.concatenate(second) if second else empty)


def rainflow_cycles(values) -> Cycles:
    """Rainflow cycles of ``values`` (1-D history, any unit) by ASTM E1049-85, 5.4.4.

    The history's reversals (:func:`turning_points`); the nested closed cycles among them in
    NumPy (:func:`nested_cycles`, exactly the cycles the three-point rule finds there); the
    rest counted by the ``rainflow`` package. The nested cycles come first, then the
    library's in its order.
    """
    idx, z = turning_points(values)
    if z.size < 2:
        empty = np.zeros(0)
        return Cycles(empty, empty, empty, np.zeros(0, dtype=np.int64))
    kept, b, c = nested_cycles(z)
    flat = itertools.chain.from_iterable(cy[:4] for cy in rainflow.extract_cycles(z[kept]))
    out = np.fromiter(flat, dtype=float).reshape(-1, 4)
    x1, x2 = z[b], z[c]  # as the library forms them: abs(x1 - x2), 0.5 * (x1 + x2)
    rng = np.concatenate((np.abs(x1 - x2), out[:, 0]))
    mean = np.concatenate((0.5 * (x1 + x2), out[:, 1]))
    count = np.concatenate((np.ones(b.size), out[:, 2]))
    first = np.concatenate((b, kept[out[:, 3].astype(np.int64)]))
    return Cycles(rng, mean, count, idx[first])
