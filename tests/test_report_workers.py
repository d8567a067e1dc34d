"""The report's sections on the workers: the emergency stops (rackdyn.validation.descent_report.
stop_table) and the drive configurations' statics (drive_report.configuration_table); the speeds'
batches on two worker processes give the table of one process, and the default case on the
lumped track runs its stops at a step stable standing still."""

from __future__ import annotations

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.validation.descent_report import _parts, descent_table, stop_table


@pytest.mark.slow
def test_stops_on_two_workers_are_the_stops_of_one_process():
    case = default_case().replace("track", model="lumped")  # its default step, 1.6e-4 s
    op = case.operation  # a stop takes the variable-speed step, stable standing still
    assert op.lumped_variable_speed_time_step < op.lumped_time_step
    kw = dict(grades=[0.1], speeds_kmh=(10.0, 15.0), limiting_grade=None)
    one = stop_table(case, 1.2e9, workers=1, **kw)
    two = stop_table(case, 1.2e9, workers=2, **kw)
    pd.testing.assert_frame_equal(one, two, check_exact=False, rtol=1e-9)
    assert list(one.index.get_level_values("speed_kmh")) == [10.0, 10.0, 15.0, 15.0]
    # against the closed form v^2 / 2a with the build-up (rackdyn.rom.vehicle.braking)
    error = (one.stopping_distance_m / one.closed_form_distance_m - 1.0).abs()
    assert error.max() < 7e-3, error  # measured 1.5e-3


@pytest.mark.slow
def test_descent_on_two_workers_is_the_descent_of_one_process():
    case = default_case().replace("track", model="lumped")
    kw = dict(grades=[0.1, 0.15, 0.25], speed=20 / 3.6)
    one = descent_table(case, 1.2e9, workers=1, **kw)
    two = descent_table(case, 1.2e9, workers=2, **kw)  # batches [0.1, 0.15] and [0.25]
    pd.testing.assert_frame_equal(one, two, check_exact=False, rtol=1e-9)
    assert list(one.index) == [100.0, 150.0, 250.0]
    # the braking force per pinion against the hand statics (m g sin(theta) - W) / n_p
    error = (one.braking_force_per_pinion_kN / one.hand_statics_kN - 1.0).abs()
    assert error.max() < 0.015, error  # measured 3.9e-3 (over 1 s, the dynamics about it)


def test_parts_are_contiguous_and_even():
    assert _parts([1, 2, 3, 4, 5], 2) == [[1, 2, 3], [4, 5]]
    assert _parts([1, 2], 4) == [[1], [2]]
    assert _parts([1, 2, 3], 1) == [[1, 2, 3]]


@pytest.mark.slow
def test_drive_configurations_on_two_workers_are_those_of_one_process():
    from rackdyn.validation.drive_report import configuration_table

    case = default_case().replace("track", model="lumped")
    one = configuration_table(case, 1.2e9, {50.0: 6e3, 250.0: 27e3}, workers=1)
    two = configuration_table(case, 1.2e9, {50.0: 6e3, 250.0: 27e3}, workers=2)
    pd.testing.assert_frame_equal(one, two, check_exact=False, rtol=1e-9)
    # the model's statics where the drive holds (refused above the adhesion limit: NaN)
    assert one.refused.any() and one.adhesion_use_model_X_over_mu_N[one.refused].isna().all()
    assert one.adhesion_use_model_X_over_mu_N[~one.refused].notna().all()
