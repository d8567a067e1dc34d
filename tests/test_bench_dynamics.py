"""Tests of benchmarks/bench_dynamics.py: the documented form of its per-stage figures."""

import pytest
from bench_dynamics import pinned_case, stage_costs, synthetic_series


def test_stage_costs_times_every_stage_and_its_slope():
    """Every stage is timed at both durations and the slope is their difference over the
    difference of the simulated times (on a 0.02 and a 0.06 s run)."""
    case = pinned_case()
    assert case.track.model == "lumped" and case.time_step == 1e-4
    costs = stage_costs(case, synthetic_series(), durations=(0.02, 0.06), repeats=1)
    assert list(costs) == ["set-up (prepare)", "  of which in the loop: excitation offsets",
                           "time loop (offsets included)", "summary (mean, RMS)",
                           "histories.parquet + summary.csv"]
    for t_lo, t_hi, slope in costs.values():
        assert t_lo >= 0.0 and t_hi >= 0.0
        assert slope == pytest.approx((t_hi - t_lo) / 0.04)


def test_least_time_fit_takes_the_least_run_of_each_duration():
    """Runs of a cost 1 + 0.02 d with noise that only adds: the least per duration gives the
    line back; the plain fit over all runs does not."""
    from bench_dynamics import fit_cost, least_time_fit

    runs = [(d, 1 + 0.02 * d + extra, 1 + 0.02 * d + 2 * extra)
            for d in (5.0, 20.0, 40.0) for extra in (0.0, 0.3 if d == 40.0 else 0.1)]
    for column in (1, 2):
        fixed, slope = least_time_fit(runs, column)
        assert fixed == pytest.approx(1.0) and slope == pytest.approx(0.02)
    assert fit_cost([r[0] for r in runs], [r[1] for r in runs])[1] > 0.021


def test_user_environment_undoes_the_benchmarks_own_thread_pinning(monkeypatch):
    """The commands it times run as a user's would: a thread variable the user had keeps its
    value, one the user had not set is removed (a script run pins them all to 1 first)."""
    import os

    import bench_dynamics as bench
    from results import THREAD_VARS

    for var in THREAD_VARS:  # as a script run leaves them (results.pin_threads)
        monkeypatch.setenv(var, "1")
    monkeypatch.setattr(bench, "_USER_THREADS", {"OMP_NUM_THREADS": None,
                                                 "MKL_NUM_THREADS": "4"})
    env = bench.user_environment()
    assert "OMP_NUM_THREADS" not in env and env["MKL_NUM_THREADS"] == "4"
    assert env["PATH"] == os.environ["PATH"]


def test_importing_the_benchmarks_leaves_the_environment_alone():
    """Only a script run pins threads; importing a benchmark module changes nothing."""
    import importlib
    import os
    import sys

    before = dict(os.environ)
    for name in ("bench_dynamics", "bench_flexible_step", "bench_fe", "bench_solvers",
                 "bench_study", "bench_analytical", "results"):
        sys.modules.pop(name, None)
        importlib.import_module(name)
    assert dict(os.environ) == before
