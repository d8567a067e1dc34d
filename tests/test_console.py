"""A quiet console: the warnings of a command (its workers' included) printed once each, in
words, when it ends."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest

from rackdyn.app.console import WarningLog, merge_messages


def test_messages_that_differ_only_in_numbers_merge_into_ranges():
    msgs = ["theta_f = 0.08208, outside [0.0201, 0.0811]: extrapolates",
            "theta_f = 0.086, outside [0.0201, 0.0811]: extrapolates",
            "theta_f = 0.08367, outside [0.0201, 0.0811]: extrapolates"]
    assert merge_messages(msgs) == ("theta_f = 0.08208 to 0.086, outside [0.0201, 0.0811]: "
                                    "extrapolates")
    assert merge_messages(msgs[:1]) == msgs[0]
    log = WarningLog()
    for m in msgs:
        log.record(UserWarning(m), UserWarning, "f.py", 1)
    log.record(RuntimeWarning("another kind, 3 steps"), RuntimeWarning, "g.py", 2)
    assert log.lines() == [merge_messages(msgs) + " (issued 3 times)", "another kind, 3 steps"]


def _warning_task(value: float) -> float:
    warnings.warn(f"value = {value:g} is outside the fitted range", UserWarning, stacklevel=1)
    warnings.warn("the same words from every task", UserWarning, stacklevel=1)
    return value


def test_worker_warnings_reach_the_parent_once_per_distinct_message():
    from rackdyn.rom.parallel import map_tasks

    got = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        map_tasks(_warning_task, [(1.0,), (2.0,), (1.0,), (3.0,)], got.append, workers=2)
    assert sorted(got) == [1.0, 1.0, 2.0, 3.0]
    texts = sorted(str(w.message) for w in caught)
    assert texts == ["the same words from every task",
                     "value = 1 is outside the fitted range",
                     "value = 2 is outside the fitted range",
                     "value = 3 is outside the fitted range"]


@pytest.mark.slow
def test_a_command_prints_each_warning_once_in_words(tmp_path):
    """A study of three pinions whose analytical stiffness extrapolates Sainsot's table, in two
    worker processes: one line, the range of theta_f, what it means for the result."""
    study = tmp_path / "shift.toml"
    study.write_text('[study]\ndesign = "grid"\nstiffness = "analytical"\n'
                     'outputs = ["mesh_stiffness_mean"]\n'
                     '[inputs."gear.profile_shift_coefficient"]\n'
                     'values = [0.0, 0.1, 0.2]\n', encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "study", str(study),
                           "--workers", "2", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if "warning" in line.lower()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("rackdyn study: warning: Sainsot fillet coefficients evaluated "
                               "at theta_f = 0.08")
    assert " to 0.08" in lines[0] and "For the result: the analytical method" in lines[0]
    assert "SainsotRangeWarning" not in proc.stderr and "UserWarning" not in proc.stderr
