"""What benchmarks/bench_report.py computes (not how fast): the stage times from the lines the
report prints."""

from bench_report import _record_pairs, stage_cpu, stage_times


def test_stage_times_are_the_gaps_between_the_printed_stages():
    out = ("[    0.0 s] geometry\n[    1.5 s] stiffness: analytical\nsome progress text\n"
           "[   12.0 s] stiffness: fe\n[   20.0 s] ROM error: series against table (flexible "
           "track)\n[   50.5 s] report written: /tmp/report/index.html\n")
    assert stage_times(out) == {"geometry": 1.5, "stiffness_analytical": 10.5,
                                "stiffness_fe": 8.0,
                                "rom_error_series_against_table_flexible_track": 30.5}


def test_stage_cpu_is_the_tree_cpu_between_the_stage_lines():
    # the tree at 1.5 cores for 10 s, then at 0.5 core: a stage from 4 to 12 s used
    # 1.5 * 6 + 0.5 * 2 = 10 s of CPU; the sampled times need not fall on the lines
    samples = [(0.0, 0.0), (3.3, 4.95), (10.0, 15.0), (20.0, 20.0)]
    lines = [(1.0, "[    0.0 s] geometry\n"), (4.0, "[    3.0 s] stiffness: fe\n"),
             (7.0, "FE solves: 50%\n"), (12.0, "[   11.0 s] report written: /tmp/r/index.html\n")]
    got = stage_cpu(lines, samples)
    assert set(got) == {"geometry", "stiffness_fe"}
    assert abs(got["geometry"] - 4.5) < 1e-12
    assert abs(got["stiffness_fe"] - 10.0) < 1e-12


def test_record_pairs_keeps_the_least_times_and_the_median_ratio():
    class Rec:
        def __init__(self):
            self.got = {}

        def add(self, name, value, unit):
            self.got[name] = value

    runs = {"this": [{"wall": 9.0, "cpu": 16.0}, {"wall": 8.0, "cpu": 18.0},
                     {"wall": 10.0, "cpu": 15.0}],
            "before": [{"wall": 10.0, "cpu": 20.0}, {"wall": 11.0, "cpu": 18.0},
                       {"wall": 12.0, "cpu": 30.0}]}
    rec = Rec()
    assert _record_pairs(rec, runs, "_report", "ratio") == 0.8  # of 0.8, 1.0 and 0.5
    assert rec.got == {"alternate_this_report_wall_s": 8.0, "alternate_this_report_cpu_s": 15.0,
                       "alternate_before_report_wall_s": 10.0,
                       "alternate_before_report_cpu_s": 18.0, "ratio": 0.8}
