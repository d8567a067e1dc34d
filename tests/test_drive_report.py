"""The frame/axle mounting sweep of rackdyn.validation.drive_report and the rows it takes from a
sweep of the case itself (the report's: rackdyn.app.report), so that the frame-mounted runs,
which are the case's own, are not made twice. (The configuration table: tests/test_drive.py.)"""

import numpy as np
import pytest
from rackdyn.fem.methods import stiffness_curve
from rackdyn.meshes.case import default_case
from rackdyn.rom.stiffness.model import fit_curve
from rackdyn.validation.drive_report import COLUMN_INDICES, case_rows, mounting_speed_sweep

from rackdyn.app.sweep import run_sweep

CASE = default_case().replace("track", model="lumped")
SPEEDS = [20 / 3.6, 30 / 3.6]  # m/s
DURATION = 0.3  # s


@pytest.fixture(scope="module")
def series():
    return fit_curve(stiffness_curve(CASE, "analytical", "bay", None), CASE)


@pytest.mark.slow
def test_the_frame_mounted_rows_of_a_sweep_of_the_case_are_its_own_runs(series, tmp_path):
    """The case's frame-mounted pinion is the case: the sweep's indices at its grade give the
    mounting sweep's frame rows (the same reductions of the same runs; recording other
    channels, the runs' chunks differ, and with them a few roundings of the excitation); the
    axle-mounted rows are run either way and are the same."""
    grade = CASE.operation.grade
    table = run_sweep(CASE, tmp_path / "sweep", ["analytical"], grades=[grade], speeds=SPEEDS,
                      duration=DURATION, workers=1, progress=False,
                      stiffness={"analytical": series})
    known = case_rows(table, "analytical", grade, SPEEDS)
    assert set(known) == set(SPEEDS) and all(set(r) == set(COLUMN_INDICES)
                                             for r in known.values())
    own = mounting_speed_sweep(CASE, series, SPEEDS, duration=DURATION)
    reused = mounting_speed_sweep(CASE, series, SPEEDS, duration=DURATION, known=known)
    assert list(reused.index) == list(own.index)
    frame, axle = "bogie frame", "leading axle"
    error = np.max(np.abs(reused.loc[frame].to_numpy() / own.loc[frame].to_numpy() - 1))
    assert error < 5e-13  # measured 1.0e-13
    assert reused.loc[axle].equals(own.loc[axle])


def test_rows_are_taken_only_for_the_mounting_that_is_the_case(series):
    """Rows given for a case whose frame-mounted variant differs from it (a pinion off the
    bogie centre) are not used; for the case itself they are, and only at their speeds."""
    speed = SPEEDS[:1]
    marker = {speed[0]: {col: -1.0 for col in COLUMN_INDICES}}
    taken = mounting_speed_sweep(CASE, series, speed, duration=0.1, known=marker)
    assert (taken.loc["bogie frame"].to_numpy() == -1.0).all()
    assert (taken.loc["leading axle"].to_numpy() > 0.0).all()
    offset = CASE.replace("vehicle", pinion_offset=0.3)
    run = mounting_speed_sweep(offset, series, speed, duration=0.1, known=marker)
    assert (run.to_numpy() > 0.0).all()
