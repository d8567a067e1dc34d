"""Rainflow counting (ASTM E1049-85 through the rainflow package) against the standard's
example: the history -2, 1, -3, 5, -1, 3, -4, 4, -2 (ASTM E1049-85 (2017), Fig. 6 and the
cycle table with it: range 3: 0.5, range 4: 1.5, range 6: 0.5, range 8: 1.0, range 9: 0.5)."""

import numpy as np
import pytest
from rackdyn.rom.strength.cycles import rainflow_cycles, turning_points

ASTM = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]
ASTM_TABLE = {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def _by_range(cycles):
    out = {}
    for r, c in zip(cycles.range, cycles.count, strict=True):
        out[float(r)] = out.get(float(r), 0.0) + float(c)
    return out


def test_astm_e1049_example_gives_the_published_table_exactly():
    c = rainflow_cycles(ASTM)
    assert _by_range(c) == ASTM_TABLE
    # the one full cycle is E-F (-1 to 3), mean 1, starting at E (index 4)
    full = c.count == 1.0
    assert list(c.range[full]) == [4.0] and list(c.mean[full]) == [1.0]
    assert list(c.start[full]) == [4]
    assert c.total == 4.0


def test_sampled_history_counts_like_its_reversals():
    """The example sampled finely (linear between the reversals, plateaus at two of them):
    the same cycle table, and cycle starts pointing at the reversal samples."""
    pts = np.array(ASTM)
    t = np.linspace(0, len(pts) - 1, 801)
    y = np.interp(t, np.arange(len(pts)), pts)
    y = np.insert(y, [300, 300, 500], [y[300], y[300], y[500]])  # repeated samples
    c = rainflow_cycles(y)
    assert _by_range(c) == pytest.approx(ASTM_TABLE)
    assert set(y[c.start]) <= set(ASTM)


def test_turning_points():
    idx, v = turning_points([0.0, 1.0, 1.0, 2.0, 1.0, 1.0, 0.0, 3.0])
    assert list(v) == [0.0, 2.0, 0.0, 3.0] and list(idx) == [0, 3, 6, 7]
    assert rainflow_cycles([1.0]).total == 0.0
    with pytest.raises(ValueError, match="finite"):
        turning_points([0.0, np.nan])


def _library_cycles(y):
    """The rainflow package alone on the reversals (no NumPy extraction of nested cycles)."""
    import rainflow

    idx, z = turning_points(y)
    out = np.array([c[:4] for c in rainflow.extract_cycles(z)], dtype=float).reshape(-1, 4)
    return sorted(zip(out[:, 0], out[:, 1], out[:, 2], idx[out[:, 3].astype(int)],
                      strict=True))


@pytest.mark.parametrize("kind", ["noise", "walk", "integers", "sine"])
def test_nested_cycles_leave_the_librarys_count_unchanged_to_the_last_bit(kind):
    """The four-point extraction in NumPy and the library on the rest against the library
    on the whole history: the same multiset of (range, mean, count, start), exactly, on
    random histories; the integer history has many ties (equal ranges)."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(5, 4000))
        if kind == "noise":
            y = rng.normal(size=n)
        elif kind == "walk":
            y = np.cumsum(rng.normal(size=n))
        elif kind == "integers":
            y = rng.integers(-4, 5, size=n).astype(float)
        else:
            y = 10 * np.sin(0.3 * np.arange(n)) + rng.integers(-2, 3, size=n)
        c = rainflow_cycles(y)
        assert sorted(zip(c.range, c.mean, c.count, c.start, strict=True)) == \
            _library_cycles(y)


def test_nested_cycles_by_hand():
    """-2, 1, -3, 5, -1, 3, -4, 4, -2 (ASTM's example): only E-F (-1, 3) lies between larger
    neighbours (4 < |5 - -1| = 6 and 4 <= |3 - -4| = 7); the rest goes to the library."""
    from rackdyn.rom.strength.cycles import nested_cycles

    kept, first, second = nested_cycles(ASTM)
    assert list(first) == [4] and list(second) == [5]
    assert list(kept) == [0, 1, 2, 3, 6, 7, 8]
