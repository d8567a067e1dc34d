"""End-to-end tests of rom.dynamics.simulate: rest, static balance, spectra, convergence, checks,
files."""

import json
import math
import warnings

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from rackdyn.meshes.case import default_case, parse_case
from rackdyn.rom.analysis import ride_comfort, running_safety, spectra, statistics
from rackdyn.rom.dynamics.simulate import (
    SimulationResult,
    simulate,
    simulate_batch,
    summarise,
    write_simulation,
)
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

# The lumped track's checks, at its step of 1e-4 s. Most tests here are about the simulation's
# plumbing (records, summaries, files, batches, refusals), where the track model does not
# enter and the lumped track is five times cheaper; the physics checks the default (flexible)
# track must also pass run on both (FLEXIBLE), and the flexible track's own convergence is in
# test_flexible_convergence.py.
CASE = default_case().replace("track", model="lumped").replace("operation", time_step=1e-4)
FLEXIBLE = default_case()
G = 9.81
MASS = 28973.0
V30 = 30 / 3.6
ALPHA = math.radians(14.0)


def modulated_series(k0=1e9, a_mesh=0.15, a_support=0.05, pitch=0.1, spacing=0.6):
    """k0 (1 + a_m cos 2 pi x/p)(1 + a_s cos 2 pi x/L): terms at 1/p, 1/L and 1/p +- 1/L."""
    x = np.arange(0.0, spacing, spacing / 1200)
    k = k0 * (1 + a_mesh * np.cos(2 * np.pi * x / pitch))
    k *= 1 + a_support * np.cos(2 * np.pi * x / spacing)
    return fit_fourier(x, k, pitch, spacing)


def grade_plus_resistance(grade):
    theta = math.atan(grade)
    return MASS * G * (math.sin(theta) + 2e-3 * math.cos(theta))


def test_constant_stiffness_smooth_track_stays_at_rest():
    """The lumped track is uniform along the track (a column moving with each wheel): with a
    constant mesh stiffness on a smooth track nothing moves (measured 8e-13 m/s^2) and the
    pinions carry m g s + W (float32 record: measured 2.4e-7). The flexible track is not
    uniform (the wheels roll over sleepers, the pinions over rack supports): its mean
    balances the same (measured 6.4e-4 over 0.5 s, the vehicle still settling)."""
    res = simulate(CASE, 1e9, duration=0.5, irregularity=False, progress=False)
    h = res.histories
    acc = [c for c in h.columns if "acceleration" in c]
    assert np.abs(h[acc].to_numpy()).max() < 5e-12
    fm = h[["mesh_force_1_N", "mesh_force_2_N"]].to_numpy()
    assert np.ptp(fm, axis=0).max() < 1e-12 * fm.mean()  # measured 0
    tangential = h[["mesh_tangential_force_1_N", "mesh_tangential_force_2_N"]].sum(axis=1)
    assert tangential.mean() == pytest.approx(grade_plus_resistance(0.1), rel=1.2e-6)
    flex = simulate(FLEXIBLE, 1e9, duration=0.5, irregularity=False, progress=False).histories
    tangential = flex[["mesh_tangential_force_1_N", "mesh_tangential_force_2_N"]].sum(axis=1)
    assert tangential.mean() == pytest.approx(grade_plus_resistance(0.1), rel=3.2e-3)


@pytest.mark.parametrize("case", [CASE, FLEXIBLE], ids=["lumped", "flexible"])
def test_mean_pinion_force_balances_the_grade_on_rough_track(case):
    """Over 4 s the mean also holds the change of the vehicle's momentum (speed drift of a
    few mm/s): measured 0.26 % of m g s + W at 50 permille, 0.054 % at 250 permille, on
    either track; the wheels and the mesh's separating force carry m g c (measured
    2.9e-4)."""
    results = simulate_batch(case, modulated_series(), [0.05, 0.25], V30, duration=4.0,
                             progress=False)
    for res, grade in zip(results, (0.05, 0.25), strict=True):
        s = res.summary["mean"]
        tangential = s["mesh_tangential_force_1_N"] + s["mesh_tangential_force_2_N"]
        theta = math.atan(grade)
        assert tangential == pytest.approx(grade_plus_resistance(grade), rel=0.013)
        wheels = sum(s[c] for c in s.index if c.startswith("wheel_vertical_force_"))
        lift = (s["mesh_force_1_N"] + s["mesh_force_2_N"]) * math.sin(ALPHA)
        assert wheels + lift == pytest.approx(MASS * G * math.cos(theta), rel=1.4e-3)


def mesh_peaks(series):
    # 1.8 s = 150 mesh periods = 25 support periods at 30 km/h: lines fall on FFT bins
    res = simulate(CASE, series, duration=1.8, irregularity=False, progress=False)
    h = res.histories
    dt = h["time_s"].iloc[1]
    n = int(round(1.8 / dt))
    freq, amp = spectra.amplitude_spectrum(h["mesh_force_1_N"].to_numpy()[:n], dt)
    f_m, f_r = V30 / 0.1, V30 / 0.6
    peaks = spectra.find_mesh_peaks(freq, amp, f_m, f_r, n_sidebands=1, units="N")
    return peaks.set_index("label"), freq[1]


def test_mesh_force_spectrum_has_the_mesh_line_and_support_sidebands():
    peaks, df = mesh_peaks(modulated_series())
    assert peaks.loc[["f_m", "f_m-f_r", "f_m+f_r"], "found"].all()
    assert peaks.loc["f_m", "found_frequency_Hz"] == pytest.approx(V30 / 0.1, abs=df)
    # engagement only: the mesh line stays, the support sidebands go
    plain, _ = mesh_peaks(modulated_series(a_support=0.0))
    assert plain.loc["f_m", "found"]
    assert not plain.loc[["f_m-f_r", "f_m+f_r"], "found"].any()


@pytest.mark.slow
def test_halving_the_time_step_changes_the_rms_values_little():
    series = modulated_series()
    rms = {}
    for dt in (1e-4, 5e-5):
        res = simulate(CASE, series, duration=3.0, time_step=dt, progress=False)
        rms[dt] = res.summary["rms_about_mean"]
        if dt == 1e-4:
            h = res.histories
    cols = ["mesh_force_1_N", "mesh_force_2_N",
            "car_body_acceleration_vertical_centre_m_per_s2",
            "car_body_acceleration_lateral_front_m_per_s2",
            "wheel_vertical_force_1_left_N", "wheel_lateral_force_1_left_N",
            "pinion_angular_acceleration_1_rad_per_s2"]
    change = (rms[1e-4][cols] - rms[5e-5][cols]).abs() / rms[5e-5][cols]
    # measured 1.1e-4 (pinion), 7.1e-5 (mesh force), below 6e-7 for the other channels
    assert change.max() < 5.5e-4, change.to_dict()
    assert change.drop(["mesh_force_1_N", "mesh_force_2_N",
                        "pinion_angular_acceleration_1_rad_per_s2"]).max() < 3e-6
    # and the ride and safety indices land where the study reports them (measured W = 1.61,
    # Q/P = 0.40)
    dt = h["time_s"].iloc[1]
    w = ride_comfort.sperling_index(h["car_body_acceleration_vertical_centre_m_per_s2"], dt,
                               "vertical", method="filter")
    assert w < 2.5
    q = h[[c for c in h.columns if c.startswith("wheel_lateral_force_")]].to_numpy().T
    p = h[[c for c in h.columns if c.startswith("wheel_vertical_force_")]].to_numpy().T
    assert np.nanmax(running_safety.derailment_coefficient(q, p, min_vertical_force=1.0)) < 0.8


def test_too_large_a_time_step_is_refused_with_the_limit():
    with pytest.raises(ValueError, match=r"above the stability limit .*allowed: time_step <="):
        simulate(CASE, 1e9, duration=0.1, time_step=5e-4, irregularity=False, progress=False)


def test_a_step_that_barely_resolves_the_mesh_frequency_warns():
    data = CASE.to_toml_dict()
    data["gear"].update(module_mm=20.0, pinion_teeth=35)  # p = 62.8 mm, r = 350 mm
    data["rack"]["teeth"] = 36
    data["supports"]["spacing_mm"] = 6 * 20.0 * math.pi
    fine = parse_case(data)
    with pytest.warns(UserWarning, match="steps per period"):
        # f_m = 20 / 0.0628 = 318 Hz: 17.5 steps per period, inside the stability limit
        simulate(fine, 1e9, speed=20.0, duration=0.05, time_step=1.8e-4, irregularity=False,
                 progress=False)


def test_default_step_runs_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(CASE, 1e9, duration=0.05, irregularity=False, progress=False)


def test_histories_and_summary_layout():
    res = simulate(CASE, StiffnessTable.constant(1e9), duration=0.2, progress=False)
    h = res.histories
    assert h.columns[0] == "time_s"
    assert h["time_s"].iloc[0] == 0.0
    assert h["time_s"].iloc[1] == pytest.approx(2e-4)
    assert h["time_s"].iloc[-1] == pytest.approx(0.2)
    for name in ("mesh_force_1_N", "pinion_angular_acceleration_1_rad_per_s2",
                 "wheel_vertical_force_3_left_N", "wheel_lateral_force_2_right_N",
                 "car_body_acceleration_vertical_front_m_per_s2",
                 "car_body_acceleration_longitudinal_rear_m_per_s2"):
        assert name in h.columns
    assert list(res.summary.index) == list(h.columns[1:])
    np.testing.assert_allclose(res.summary["rms_about_mean"],
                               statistics.rms_about_mean(h.to_numpy()[:, 1:].T))
    assert res.metadata["grade_permille"] == pytest.approx(100.0)
    assert res.metadata["stability_limit_s"] > res.metadata["time_step_s"]



def test_summary_is_the_mean_and_population_std_of_each_channel():
    """summary: the mean and RMS about the mean of every channel to 1e-12 relative (the
    population standard deviation, numpy.std with ddof = 0, as the independent reference),
    for a simulation's own (Fortran-ordered) record and for a time-major frame from
    elsewhere."""
    res = simulate(CASE, StiffnessTable.constant(1e9), duration=0.2, progress=False)
    values = res.histories.to_numpy()[:, 1:]
    for frame in (res.histories, pd.DataFrame(np.ascontiguousarray(res.histories.to_numpy()),
                                              columns=res.histories.columns)):
        s = summarise(frame)
        assert list(s.index) == list(res.histories.columns[1:])
        np.testing.assert_allclose(s["mean"], values.mean(axis=0), rtol=1e-12, atol=0)
        std = values.std(axis=0)
        assert np.all(np.isclose(s["rms_about_mean"], std, rtol=1e-12,
                                 atol=1e-12 * np.abs(values).max(axis=0)))
        np.testing.assert_allclose(s["rms_about_mean"], statistics.rms_about_mean(values, axis=0),
                                   rtol=1e-12, atol=0)
    assert (res.summary["rms_about_mean"] > 0).sum() > 10  # fluctuating channels are checked
    pd.testing.assert_frame_equal(res.summary, summarise(res.histories))
    rng = np.random.default_rng(3)
    other = pd.DataFrame(5.0 + rng.standard_normal((1000, 3)), columns=["a_m", "b_N", "c_N"])
    s = summarise(other)
    np.testing.assert_allclose(s["rms_about_mean"], other.std(ddof=0), rtol=1e-12)

def test_output_interval_comes_from_the_case():
    assert CASE.operation.output_interval == 2e-4  # the default (typical)
    case = CASE.replace("operation", output_interval=5e-4)
    res = simulate(case, 1e9, duration=0.01, irregularity=False, progress=False)
    assert res.metadata["output_interval_s"] == pytest.approx(5e-4)
    np.testing.assert_allclose(np.diff(res.histories["time_s"]), 5e-4, rtol=1e-9)
    # rounded to a whole number of steps (here 3 x 1e-4), and at least one step
    odd = simulate(CASE.replace("operation", output_interval=2.6e-4), 1e9, duration=0.01,
                   irregularity=False, progress=False)
    assert odd.metadata["output_interval_s"] == pytest.approx(3e-4)
    fine = simulate(CASE.replace("operation", output_interval=1e-5), 1e9, duration=0.01,
                    irregularity=False, progress=False)
    assert fine.metadata["output_interval_s"] == pytest.approx(1e-4)


def test_batch_equals_single_runs():
    """The same point alone and in a batch: the same float64 record to 1e-9 (in single
    precision a last-digit difference of the two computations may round either way)."""
    series = modulated_series()
    case = CASE.replace("operation", output_precision="double")
    pair = simulate_batch(case, series, [0.05, 0.1], [V30, 20 / 3.6], duration=0.3,
                          progress=False)
    one = simulate(case, series, grade=0.1, speed=20 / 3.6, duration=0.3, progress=False)
    np.testing.assert_allclose(pair[1].histories.to_numpy(), one.histories.to_numpy(),
                               rtol=1e-9, atol=1e-9)


def test_a_channel_subset_records_the_same_values_in_its_order():
    """channels= records only the chosen outputs; each equals the full run's column exactly
    (every output is its own sparse row), whether named or chosen by a callable."""
    series = modulated_series()
    full = simulate_batch(CASE, series, [0.05, 0.2], V30, duration=0.2, progress=False)
    names = ["wheel_vertical_force_2_right_N", "mesh_force_1_N"]
    for chosen in (names, lambda all_names: [n for n in all_names if n in names][::-1]):
        part = simulate_batch(CASE, series, [0.05, 0.2], V30, duration=0.2, progress=False,
                              channels=chosen)
        for f, p in zip(full, part, strict=True):
            assert list(p.histories.columns) == ["time_s", *names]
            pd.testing.assert_frame_equal(p.histories, f.histories[["time_s", *names]])
            assert list(p.summary.index) == names
    for bad in (["mesh_force_9_N"], [], ["mesh_force_1_N", "mesh_force_1_N"]):
        with pytest.raises(ValueError, match="channels"):
            simulate_batch(CASE, series, 0.1, V30, duration=0.05, progress=False,
                           channels=bad)


def test_write_simulation_writes_both_files_atomically(tmp_path):
    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    paths = write_simulation(res, tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["histories.parquet",
                                                                  "summary.csv"]
    back = pd.read_parquet(paths["histories"])
    pd.testing.assert_frame_equal(back, res.histories)
    meta = json.loads(pq.read_schema(paths["histories"]).metadata[b"rackdyn"])
    assert meta["time_step_s"] == pytest.approx(1e-4)
    summary = pd.read_csv(paths["summary"], comment="#", index_col=0)
    np.testing.assert_allclose(summary["mean"], res.summary["mean"], rtol=1e-12)
    with pytest.raises(ValueError, match="result"):
        write_simulation("not a result", tmp_path)
    assert isinstance(res, SimulationResult)


def test_histories_parquet_is_the_file_pandas_conversion_writes(tmp_path):
    """write_simulation builds the Arrow table over the NumPy columns without a copy: the file
    holds the table pyarrow's own pandas conversion makes (data, pandas metadata), plus the
    run metadata, and reads back as the same frame with its time column first."""
    import pyarrow as pa

    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    path = write_simulation(res, tmp_path / "run")["histories"]
    back = pq.read_table(path)
    ref = pa.Table.from_pandas(res.histories, preserve_index=False)
    assert back.equals(ref.cast(pa.schema([f.with_nullable(False) for f in ref.schema],
                                          metadata=ref.schema.metadata)))
    assert not any(f.nullable for f in back.schema)  # no definition levels to write
    pd.testing.assert_frame_equal(pq.read_table(path).to_pandas(), res.histories)
    assert back.schema.metadata[b"pandas"] == ref.schema.metadata[b"pandas"]
    assert back.column_names[0] == "time_s"


@pytest.mark.parametrize(
    "kwargs, word",
    [({"grade": 100.0}, "grade"), ({"speed": 100.0}, "speed"), ({"seed": -1}, "seed"),
     ({"duration": 0.0}, "duration"), ({"time_step": -1e-4}, "time_step"),
     ({"output_every": 0}, "output_every"), ({"track_class": 7}, "track_class")],
)
def test_bad_arguments_name_themselves(kwargs, word):
    with pytest.raises(ValueError, match=word):
        simulate(CASE, 1e9, **{"duration": 0.05, "progress": False, **kwargs})


def test_bad_stiffness_is_refused():
    with pytest.raises(ValueError, match="stiffness"):
        simulate(CASE, "analytical", duration=0.05, progress=False)
    with pytest.raises(ValueError, match="stiffness"):
        simulate(CASE, -1.0, duration=0.05, progress=False)


def test_histories_parquet_keeps_time_statistics_only(tmp_path):
    """Row-group statistics are written for time_s (a reader's filter on time still prunes
    row groups) and not for the channels (a pass of its own over the record, issue 10)."""
    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    path = write_simulation(res, tmp_path / "run")["histories"]
    meta = pq.ParquetFile(path).metadata.row_group(0)
    names = [meta.column(i).path_in_schema for i in range(meta.num_columns)]
    time_stats = meta.column(names.index("time_s")).statistics
    assert time_stats.min == 0.0 and time_stats.max == pytest.approx(0.05)
    assert meta.column(names.index("mesh_force_1_N")).statistics is None
    late = pd.read_parquet(path, filters=[("time_s", ">=", 0.04)])
    np.testing.assert_array_equal(late["time_s"], res.histories["time_s"][
        res.histories["time_s"] >= 0.04])


def test_single_precision_record_is_the_double_record_rounded_once():
    """output_precision = "single" (the default) stores each float64 output rounded to
    float32 (the integration stays float64); time_s stays float64; the summary of the single
    record agrees with the double one to float32 resolution; histories.parquet holds float32."""
    assert default_case().operation.output_precision == "single"
    series = modulated_series()
    single = simulate(CASE, series, duration=0.2, progress=False)
    double = simulate(CASE.replace("operation", output_precision="double"), series,
                      duration=0.2, progress=False)
    h1, h2 = single.histories, double.histories
    assert h1["time_s"].dtype == np.float64 and h2["time_s"].dtype == np.float64
    channels = [c for c in h1.columns if c != "time_s"]
    assert all(h1[c].dtype == np.float32 for c in channels)
    assert all(h2[c].dtype == np.float64 for c in channels)
    np.testing.assert_array_equal(h1[channels].to_numpy(),
                                  h2[channels].to_numpy().astype(np.float32))
    np.testing.assert_array_equal(h1["time_s"], h2["time_s"])
    scale = h2[channels].abs().max().to_numpy() + 1e-30
    for col in ("mean", "rms_about_mean"):
        diff = np.abs(single.summary[col].to_numpy() - double.summary[col].to_numpy())
        assert np.all(diff <= 2e-7 * scale), col
    assert single.metadata["output_precision"] == "single"


def test_single_precision_histories_file_holds_float32(tmp_path):
    import pyarrow as pa

    res = simulate(CASE, 1e9, duration=0.02, progress=False)
    back = pq.read_table(write_simulation(res, tmp_path / "run")["histories"])
    assert back.schema.field("time_s").type == pa.float64()
    assert back.schema.field("mesh_force_1_N").type == pa.float32()
    pd.testing.assert_frame_equal(back.to_pandas(), res.histories)


def test_single_precision_record_on_the_flexible_track_is_the_double_record_rounded():
    """The same on the default (flexible) track, whose compiled loop records the track's
    channels too (rackdyn.rom.dynamics.compiled_flexible)."""
    case = default_case()
    assert case.track.model == "flexible"
    single = simulate(case, 9e8, duration=0.02, settling_time=0.0, progress=False)
    double = simulate(case.replace("operation", output_precision="double"), 9e8, duration=0.02,
                      settling_time=0.0, progress=False)
    channels = [c for c in single.histories.columns if c != "time_s"]
    assert any(c.startswith("rack_fastener") for c in channels)
    assert all(single.histories[c].dtype == np.float32 for c in channels)
    np.testing.assert_array_equal(single.histories[channels].to_numpy(),
                                  double.histories[channels].to_numpy().astype(np.float32))
