"""Tests of rackdyn.validation.lateral (kinematic wavelengths, excitation bands, the
lateral-behaviour table) and of rackdyn.rom.analysis.critical_speed."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.critical_speed import critical_speed
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.track.irregularity import band_rms
from rackdyn.validation import lateral

CASE = default_case()


def test_klingel_wavelengths_by_hand():
    """2 pi sqrt(R b / lambda) = 2 pi sqrt(0.43 0.53 / 0.05) = 13.41 m; rigid bogie
    x sqrt(1 + (1.1 / 0.53)^2) = 30.90 m."""
    lw, lb = lateral.kinematic_wavelengths(CASE)
    assert lw == pytest.approx(2 * math.pi * math.sqrt(0.43 * 0.53 / 0.05))
    assert lw == pytest.approx(13.41, abs=0.01)
    assert lb == pytest.approx(lw * math.sqrt(1 + (1.1 / 0.53) ** 2))


def test_band_rms_adds_up_to_the_whole_band():
    parts = [lateral.band_rms_m("alignment", 5, lo, hi)
             for lo, hi in ((1.5, 5.0), (5.0, 15.0), (15.0, 50.0), (50.0, 300.0))]
    whole = lateral.band_rms_m("alignment", 5, 1.5, 300.0)
    assert math.sqrt(sum(p * p for p in parts)) == pytest.approx(whole, rel=4.3e-5)  # 8.6e-6
    assert whole == pytest.approx(band_rms("alignment", 5), rel=4.3e-5)  # 8.6e-6


@pytest.mark.slow
def test_critical_speed_is_the_bogie_kinematic_mode():
    """The lateral mode that goes unstable first moves at about the rigid bogie's kinematic
    wavelength (Wickens 2003): v_c / f within 10 % of lambda_b."""
    v_c, f_c = critical_speed(CASE, 0.1, 8.3e8)
    _, lb = lateral.kinematic_wavelengths(CASE)
    assert math.isfinite(v_c)
    assert v_c / f_c == pytest.approx(lb, rel=0.1)


def test_lateral_table_columns_and_consistency():
    table = lateral.lateral_table(CASE, StiffnessTable.constant(8.3e8), 0.1, (20.0, 30.0),
                                  duration=2.0)
    np.testing.assert_allclose(table.speed_kmh, [20.0, 30.0])
    for col in ("relative_lateral_displacement_rms_mm", "flange_contact_share_percent",
                "q_over_p_leading_max", "dominant_wavelength_m"):
        assert col in table
    clear = table.flange_clearance_mm
    touch = table.flange_contact_share_percent > 0
    # flange contact exactly when some wheel went beyond the clearance
    np.testing.assert_array_equal(touch, table.relative_lateral_displacement_max_mm > clear)
    assert np.all(table.relative_lateral_displacement_rms_mm
                  <= table.relative_lateral_displacement_max_mm)
