"""benchmarks/bench_command.py: the paired slopes of a run's repeats (the timings themselves
are the benchmark's, not the tests')."""

import pytest
from bench_command import DURATIONS, paired_slopes


def test_paired_slopes_take_each_repeat_of_its_own_runs_in_either_order():
    """Two repeats on a machine whose speed halves between them: each repeat's slope is its
    own (t_40 - t_5) / 35 s, whichever duration ran first; the least times of the two repeats
    would give (2.0 - 1.5) / 35 instead of 1/35 or 2/35."""
    lo, hi = DURATIONS
    runs = [(lo, 1.0, 1.5), (hi, 2.0, 2.5),      # fast machine: slope 1 s / 35 s
            (hi, 4.0, 5.0), (lo, 2.0, 3.0)]      # half as fast, longest first: 2 s / 35 s
    got = paired_slopes(runs)
    assert got == [pytest.approx((1.0 / (hi - lo), 1.0 / (hi - lo)), rel=1e-15),
                   pytest.approx((2.0 / (hi - lo), 2.0 / (hi - lo)), rel=1e-15)]


@pytest.mark.parametrize("runs", [[(DURATIONS[0], 1.0, 1.0)],
                                  [(DURATIONS[0], 1.0, 1.0), (DURATIONS[0], 2.0, 2.0)]])
def test_paired_slopes_refuse_runs_that_are_not_whole_repeats(runs):
    with pytest.raises(ValueError, match="allowed"):
        paired_slopes(runs)
