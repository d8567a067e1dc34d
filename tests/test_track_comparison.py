"""Lumped against flexible track (rackdyn.validation.track_comparison).

Independent references: statics (the mean mesh force is the grade force whatever the track),
f_m = v / p for the mesh line of the spectrum, the series spring 1 / (1/k_m + 1/k_t) by hand.
"""

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.spectra import channel_spectrum
from rackdyn.validation import track_comparison as tc
from rackdyn.validation.sections import mesh_peaks

from rackdyn.app.report import reference_histories, run_track_sweeps


def test_track_case_names_the_model_and_keeps_the_flexible_step_stable():
    case = default_case()
    lumped = tc.track_case(case, "lumped")
    flexible = tc.track_case(case, "flexible")
    assert lumped.track.model == "lumped" and flexible.track.model == "flexible"
    assert flexible.operation.time_step <= 9.0e-5  # the flexible track's stability limit
    assert lumped.time_step == case.operation.lumped_time_step  # the lumped track's own step
    small = case.replace("operation", time_step=2e-5)
    assert tc.track_case(small, "flexible").operation.time_step == 2e-5
    with pytest.raises(ValueError, match="track model 'rigid'.*allowed: lumped, flexible"):
        tc.track_case(case, "rigid")


def test_series_stiffness_by_hand():
    # 8e8 and 2e8 N/m in series: 1 / (1.25e-9 + 5e-9) = 1.6e8 N/m
    assert tc.series_stiffness(8e8, 2e8) == pytest.approx(1.6e8)


def _tidy(points, models=tc.TRACK_MODELS):
    rows = []
    for model, factor in zip(models, (1.0, 0.5), strict=False):
        for sweep, g, v in points:
            for q, unit, val in (("mesh_force_rms", "N", 4000.0 + g),
                                 ("pinion_angular_acceleration_rms", "rad/s^2", 2.0),
                                 ("mesh_force_mean", "N", 20e3)):
                scale = factor if q != "mesh_force_mean" else 1.0
                rows.append({"track_model": model, "method": "analytical", "sweep": sweep,
                             "grade_permille": g, "speed_kmh": v, "quantity": q,
                             "value": val * scale, "unit": unit})
    return pd.DataFrame(rows)


def test_side_by_side_has_both_models_at_every_point_with_units_and_ratios():
    pts = [("grade", 50.0, 30.0), ("grade", 250.0, 30.0), ("speed", 100.0, 20.0)]
    wide = tc.side_by_side(_tidy(pts), "grade")
    assert list(wide.index) == [50.0, 250.0] and wide.index.name == "grade_permille"
    assert {"mesh_force_rms_lumped_N", "mesh_force_rms_flexible_N",
            "pinion_angular_acceleration_rms_lumped_rad_per_s2",
            "mesh_force_rms_flexible_to_lumped"} <= set(wide.columns)
    assert np.allclose(wide["mesh_force_rms_flexible_to_lumped"], 0.5)
    assert np.allclose(wide["mesh_force_mean_flexible_to_lumped"], 1.0)
    assert not wide.isna().any().any()
    speed = tc.side_by_side(_tidy(pts), "speed")
    assert list(speed.index) == [20.0]
    with pytest.raises(ValueError, match="lacks points on track model"):
        tc.side_by_side(_tidy(pts, models=("lumped",)), "grade")
    one_sided = _tidy(pts)
    one_sided = one_sided[~((one_sided.track_model == "flexible")
                            & (one_sided.grade_permille == 250.0))]
    with pytest.raises(ValueError, match="lacks points"):
        tc.side_by_side(one_sided, "grade")


def test_comparison_text_follows_the_numbers():
    pts = [("grade", 50.0, 30.0), ("grade", 250.0, 30.0)] + [
        ("speed", 100.0, v) for v in (10.0, 20.0, 30.0)]
    t = _tidy(pts)
    t["quantity"] = t["quantity"]
    extra = []
    for q in ("wheel_vertical_force_max", "car_body_acceleration_vertical_centre_rms",
              "car_body_acceleration_lateral_centre_rms"):
        e = t[t.quantity == "mesh_force_mean"].copy()
        e["quantity"] = q
        extra.append(e)
    t = pd.concat([t, *extra])
    g, s = tc.side_by_side(t, "grade"), tc.side_by_side(t, "speed")
    text = tc.comparison_text(g, s, "analytical", 8e8, 1 / 2e8)
    assert "mesh force RMS falls (ratio 0.50-0.50)" in text
    assert "160 N/um together (20% of k_0)" in text  # 8e8 with 2e8 in series
    assert f"about {np.sqrt(0.2):.2f} of its frequency" in text


@pytest.fixture(scope="module")
def short_sweeps(tmp_path_factory):
    """One operating point (100 permille, 30 km/h) on both tracks, 0.6 s, analytical."""
    from rackdyn.rom.stiffness.model import method_series

    case = default_case().replace("operation", settling_time=0.2)
    series = method_series(case, "analytical", progress=False)
    out = tmp_path_factory.mktemp("tracks")
    table = run_track_sweeps(case, out, "analytical", series, grades=[0.1],
                             speeds=[30 / 3.6], duration=0.6, workers=1)
    return case, out, table


@pytest.mark.slow
def test_both_tracks_hold_the_static_mean_force(short_sweeps):
    from rackdyn.rom.analysis.statics import static_mesh_force

    case, _, table = short_sweeps
    assert set(table.track_model) == set(tc.TRACK_MODELS)
    wide = tc.side_by_side(table, "grade")
    static = static_mesh_force(case, 0.1)
    for m in tc.TRACK_MODELS:
        assert wide.loc[100.0, f"mesh_force_mean_{m}_N"] == pytest.approx(static, rel=0.02)


@pytest.mark.slow
def test_flexible_spectrum_peaks_at_f_m(short_sweeps):
    from rackdyn.meshes.geometry import pinion_rack_geometry

    case, out, _ = short_sweeps
    hist = reference_histories(case, out, "analytical", "flexible", duration=0.6)
    freq, amp = channel_spectrum(hist, "mesh_force", pinion=1)
    v = 30 / 3.6
    p = pinion_rack_geometry(case).pitch
    f_m = v / p  # 83.3 Hz
    peaks = mesh_peaks(freq, amp, v, p, case.supports.spacing).set_index("label")
    df = freq[1] - freq[0]
    assert peaks.loc["f_m", "found"]
    assert abs(peaks.loc["f_m", "found_frequency_Hz"] - f_m) <= 1.01 * df
    band = (freq > 0.5 * f_m) & (freq < 1.5 * f_m)
    assert abs(freq[band][np.argmax(amp[band])] - f_m) <= 1.01 * df
    with pytest.raises(ValueError, match="variable='nope'"):
        channel_spectrum(hist, "nope")
    with pytest.raises(ValueError, match="pinion"):
        channel_spectrum(hist, "mesh_force")  # two pinions: name one
