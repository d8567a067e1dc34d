"""What benchmarks/bench_report.py computes (not how fast): the stage times from the lines the
report prints."""

from bench_report import stage_times


def test_stage_times_are_the_gaps_between_the_printed_stages():
    out = ("[    0.0 s] geometry\n[    1.5 s] stiffness: analytical\nsome progress text\n"
           "[   12.0 s] stiffness: fe\n[   20.0 s] ROM error: series against table (flexible "
           "track)\n[   50.5 s] report written: /tmp/report/index.html\n")
    assert stage_times(out) == {"geometry": 1.5, "stiffness_analytical": 10.5,
                                "stiffness_fe": 8.0,
                                "rom_error_series_against_table_flexible_track": 30.5}
