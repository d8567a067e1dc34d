"""benchmarks/bench_route.py: the names of its figures (the timings are the benchmark's)."""

from bench_route import DEFAULT_WORKERS, figure_suffix


def test_figures_of_the_default_worker_count_have_no_suffix_whatever_the_order():
    """The command's default process count names the plain figures, every other count its
    own suffix, so that a run of ``--workers 1 2`` and one of ``--workers 2 1`` (or the
    default run) record each count under the same names."""
    assert figure_suffix(DEFAULT_WORKERS) == ""
    assert {figure_suffix(w) for w in (1, 2, 4)} == {"_workers1", "", "_workers4"}


def test_the_default_is_the_route_commands():
    from rackdyn.app.cli import build_parser

    args = build_parser().parse_args(["route", "line.toml", "--out", "x"])
    assert args.workers == DEFAULT_WORKERS
