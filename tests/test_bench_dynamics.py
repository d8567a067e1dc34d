"""Tests of rackdyn.validation.bench_dynamics: the documented form of its per-stage figures."""

import pytest
from rackdyn.validation.bench_dynamics import pinned_case, stage_costs, synthetic_series


def test_stage_costs_times_every_stage_and_its_slope():
    """Every stage is timed at both durations and the slope is their difference over the
    difference of the simulated times (on a 0.02 and a 0.06 s run)."""
    case = pinned_case()
    assert case.track.model == "lumped" and case.operation.time_step == 1e-4
    costs = stage_costs(case, synthetic_series(), durations=(0.02, 0.06), repeats=1)
    assert list(costs) == ["set-up (prepare)", "  of which in the loop: excitation offsets",
                           "time loop (offsets included)", "summary (mean, RMS)",
                           "histories.parquet + summary.csv"]
    for t_lo, t_hi, slope in costs.values():
        assert t_lo >= 0.0 and t_hi >= 0.0
        assert slope == pytest.approx((t_hi - t_lo) / 0.04)
