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
    read_histories,
    simulate,
    simulate_batch,
    summarise,
    write_histories,
    write_simulation,
)
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

# The lumped track's checks, at its step of 1e-4 s. Most tests here are about the simulation's
# plumbing (records, summaries, files, batches, refusals), where the track model does not
# enter and the lumped track is five times cheaper; the physics checks the default (flexible)
# track must also pass run on both (FLEXIBLE), and the flexible track's own convergence is in
# test_flexible_convergence.py.
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)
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
    acc = [v for v in h.data_vars if "acceleration" in v and not v.startswith("reference")]
    assert len(acc) == 4 and max(float(abs(h[v]).max()) for v in acc) < 5e-12
    fm = h["mesh_force"].values  # (time, pinion)
    assert np.ptp(fm, axis=0).max() < 1e-12 * fm.mean()  # measured 0
    tangential = h["mesh_tangential_force"].sum("pinion")
    assert float(tangential.mean()) == pytest.approx(grade_plus_resistance(0.1), rel=1.2e-6)
    flex = simulate(FLEXIBLE, 1e9, duration=0.5, irregularity=False, progress=False).histories
    tangential = flex["mesh_tangential_force"].sum("pinion")
    assert float(tangential.mean()) == pytest.approx(grade_plus_resistance(0.1), rel=3.2e-3)


@pytest.mark.parametrize("case", [CASE, FLEXIBLE], ids=["lumped", "flexible"])
def test_mean_pinion_force_balances_the_grade_on_rough_track(case):
    """Over 4 s the mean also holds the change of the vehicle's momentum (speed drift of a
    few mm/s): measured 0.26 % of m g s + W at 50 permille, 0.054 % at 250 permille, on
    either track; the wheels and the mesh's separating force carry m g c (measured
    2.9e-4)."""
    results = simulate_batch(case, modulated_series(), [0.05, 0.25], V30, duration=4.0,
                             progress=False)
    for res, grade in zip(results, (0.05, 0.25), strict=True):
        s = res.histories.mean("time")
        tangential = float(s["mesh_tangential_force"].sum())
        theta = math.atan(grade)
        assert tangential == pytest.approx(grade_plus_resistance(grade), rel=0.013)
        # wheels + the mesh's separating force carry the normal weight
        wheels = float(s["wheel_vertical_force"].sum())
        lift = float(s["mesh_force"].sum()) * math.sin(ALPHA)
        assert wheels + lift == pytest.approx(MASS * G * math.cos(theta), rel=1.4e-3)


def mesh_peaks(series):
    # 1.8 s = 150 mesh periods = 25 support periods at 30 km/h: lines fall on FFT bins
    res = simulate(CASE, series, duration=1.8, irregularity=False, progress=False)
    h = res.histories
    dt = float(h["time"][1])
    n = int(round(1.8 / dt))
    freq, amp = spectra.amplitude_spectrum(h["mesh_force"].sel(pinion=1).values[:n], dt)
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
    dt = float(h["time"][1])
    w = ride_comfort.sperling_index(
        h["car_body_acceleration"].sel(direction="vertical", position="centre").values, dt,
        "vertical", method="filter")
    assert w < 2.5
    q = h["wheel_lateral_force"].values.reshape(h.sizes["time"], -1).T
    p = h["wheel_vertical_force"].values.reshape(h.sizes["time"], -1).T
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


def test_histories_are_labelled_with_dims_and_units():
    """The histories are an xarray Dataset: time [s], the dimensions of each variable with
    their coordinates, a units attribute on every variable, float64 in memory, views of the
    record; the summary is indexed by the flat names in the record's order."""
    res = simulate(CASE, StiffnessTable.constant(1e9), duration=0.2, progress=False)
    h = res.histories
    assert h["time"].attrs["units"] == "s"
    assert float(h["time"][0]) == 0.0
    assert float(h["time"][1]) == pytest.approx(2e-4)
    assert float(h["time"][-1]) == pytest.approx(0.2)
    assert h["mesh_force"].dims == ("time", "pinion")
    assert list(h["pinion"].values) == [1, 2]
    assert h["wheel_vertical_force"].dims == ("time", "wheelset", "side")
    assert list(h["wheelset"].values) == [1, 2, 3, 4]
    assert list(h["side"].values) == ["left", "right"]
    assert h["car_body_acceleration"].dims == ("time", "direction", "position")
    assert h["speed_deviation"].dims == ("time",)
    units = {v: h[v].attrs["units"] for v in h.data_vars}
    assert units["mesh_force"] == "N" and units["mesh_stiffness"] == "N/m"
    assert units["pinion_angular_acceleration"] == "rad/s^2"
    assert units["car_body_acceleration"] == "m/s^2" and units["pinion_torque"] == "N m"
    assert all(h[v].dtype == np.float64 for v in h.data_vars)
    assert all(np.shares_memory(h[v].values, res.record) for v in h.data_vars)
    # every channel once: the variables hold all the record's rows
    assert sum(h[v].size // h.sizes["time"] for v in h.data_vars) == len(res.channels)
    # the labelled values are the record's rows, by the channel's own coordinates
    for row, ch in zip(res.record, res.channels, strict=True):
        np.testing.assert_array_equal(h[ch.variable].sel(ch.selection()).values, row)
    assert list(res.summary.index) == [c.name for c in res.channels]
    for name in ("mesh_force_1_N", "pinion_angular_acceleration_1_rad_per_s2",
                 "wheel_vertical_force_3_left_N", "wheel_lateral_force_2_right_N",
                 "car_body_acceleration_vertical_front_m_per_s2",
                 "car_body_acceleration_longitudinal_rear_m_per_s2",
                 "bogie_acceleration_lateral_2_m_per_s2", "speed_deviation_m_per_s"):
        assert name in res.summary.index
    np.testing.assert_allclose(res.summary["rms_about_mean"],
                               res.record.std(axis=1), rtol=1e-12, atol=1e-12)
    assert res.metadata["grade_permille"] == pytest.approx(100.0)
    assert res.metadata["stability_limit_s"] > res.metadata["time_step_s"]
    assert h.attrs["grade_permille"] == pytest.approx(100.0)


def test_wide_frame_has_the_flat_columns_of_the_files():
    """to_dataframe: time_s then one column per channel by its flat name (as
    histories.parquet holds them), each the channel's labelled history."""
    res = simulate(CASE, StiffnessTable.constant(1e9), duration=0.05, progress=False)
    wide = res.to_dataframe()
    assert list(wide.columns) == ["time_s", *res.names]
    np.testing.assert_array_equal(wide["time_s"], res.histories["time"].values)
    h = res.histories
    np.testing.assert_array_equal(wide["wheel_vertical_force_3_left_N"],
                                  h["wheel_vertical_force"].sel(wheelset=3, side="left"))
    np.testing.assert_array_equal(
        wide["car_body_acceleration_lateral_rear_m_per_s2"],
        h["car_body_acceleration"].sel(direction="lateral", position="rear"))


def test_summary_is_the_mean_and_population_std_of_each_channel():
    """summary: the mean and RMS about the mean of every channel to 1e-12 relative (the
    population standard deviation, numpy.std with ddof = 0, as the independent reference),
    for a simulation's own (channel-major) record and for a time-major one from elsewhere."""
    res = simulate(CASE, StiffnessTable.constant(1e9), duration=0.2, progress=False)
    values = res.record.T  # (time, channel)
    for record in (res.record, np.asfortranarray(res.record)):
        s = summarise(record, res.channels)
        assert list(s.index) == res.names
        np.testing.assert_allclose(s["mean"], values.mean(axis=0), rtol=1e-12, atol=0)
        std = values.std(axis=0)
        assert np.all(np.isclose(s["rms_about_mean"], std, rtol=1e-12,
                                 atol=1e-12 * np.abs(values).max(axis=0)))
        np.testing.assert_allclose(s["rms_about_mean"], statistics.rms_about_mean(values, axis=0),
                                   rtol=1e-12, atol=0)
    assert (res.summary["rms_about_mean"] > 0).sum() > 10  # fluctuating channels are checked
    pd.testing.assert_frame_equal(res.summary, summarise(res.record, res.channels))


def test_output_interval_comes_from_the_case():
    assert CASE.operation.output_interval == 2e-4  # the default (typical)
    case = CASE.replace("operation", output_interval=5e-4)
    res = simulate(case, 1e9, duration=0.01, irregularity=False, progress=False)
    assert res.metadata["output_interval_s"] == pytest.approx(5e-4)
    np.testing.assert_allclose(np.diff(res.histories["time"]), 5e-4, rtol=1e-9)
    # rounded to a whole number of steps (here 3 x 1e-4), and at least one step
    odd = simulate(CASE.replace("operation", output_interval=2.6e-4), 1e9, duration=0.01,
                   irregularity=False, progress=False)
    assert odd.metadata["output_interval_s"] == pytest.approx(3e-4)
    fine = simulate(CASE.replace("operation", output_interval=1e-5), 1e9, duration=0.01,
                    irregularity=False, progress=False)
    assert fine.metadata["output_interval_s"] == pytest.approx(1e-4)


def test_batch_equals_single_runs():
    """The same point alone and in a batch: the same float64 record to 1e-9."""
    series = modulated_series()
    pair = simulate_batch(CASE, series, [0.05, 0.1], [V30, 20 / 3.6], duration=0.3,
                          progress=False)
    one = simulate(CASE, series, grade=0.1, speed=20 / 3.6, duration=0.3, progress=False)
    np.testing.assert_allclose(pair[1].record, one.record, rtol=1e-9, atol=1e-9)


def test_a_channel_subset_records_the_same_values_in_its_order():
    """channels= records only the chosen variables' channels; each equals the full run's
    exactly (every output is its own sparse row)."""
    series = modulated_series()
    full = simulate_batch(CASE, series, [0.05, 0.2], V30, duration=0.2, progress=False)
    chosen = ["wheel_vertical_force", "mesh_force"]
    part = simulate_batch(CASE, series, [0.05, 0.2], V30, duration=0.2, progress=False,
                          channels=chosen)
    for f, p in zip(full, part, strict=True):
        assert sorted(p.histories.data_vars) == sorted(chosen)
        assert len(p.channels) == 2 + 8
        for var in chosen:
            np.testing.assert_array_equal(p.histories[var].values, f.histories[var].values)
        assert list(p.summary.index) == p.names
        pd.testing.assert_frame_equal(p.summary, f.summary.loc[p.names])
    for bad in (["mesh_force_1_N"], [], ["mesh_force", "mesh_force"]):
        with pytest.raises(ValueError, match="channels"):
            simulate_batch(CASE, series, 0.1, V30, duration=0.05, progress=False,
                           channels=bad)


def test_write_simulation_writes_both_files_atomically(tmp_path):
    """histories.parquet: the wide table of flat columns (float32 by default), read back as
    the same labelled Dataset (read_histories) to float32 rounding; summary.csv."""
    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    paths = write_simulation(res, tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["histories.parquet",
                                                                  "summary.csv"]
    back = pd.read_parquet(paths["histories"])
    wide = res.to_dataframe()
    assert list(back.columns) == list(wide.columns)
    np.testing.assert_array_equal(back.iloc[:, 1:].to_numpy(),
                                  wide.iloc[:, 1:].to_numpy().astype(np.float32))
    np.testing.assert_array_equal(back["time_s"], wide["time_s"])
    meta = json.loads(pq.read_schema(paths["histories"]).metadata[b"rackdyn"])
    assert meta["time_step_s"] == pytest.approx(1e-4)
    ds = read_histories(paths["histories"])
    assert ds["wheel_vertical_force"].dims == ("time", "wheelset", "side")
    assert ds["mesh_force"].attrs["units"] == "N" and ds["mesh_force"].dtype == np.float64
    np.testing.assert_array_equal(ds["mesh_force"].values,
                                  res.histories["mesh_force"].values.astype(np.float32))
    assert ds.attrs["time_step_s"] == pytest.approx(1e-4)
    summary = pd.read_csv(paths["summary"], comment="#", index_col=0)
    np.testing.assert_allclose(summary["mean"], res.summary["mean"], rtol=1e-12)
    with pytest.raises(ValueError, match="result"):
        write_simulation("not a result", tmp_path)
    assert isinstance(res, SimulationResult)


def test_summary_metadata_stays_on_comment_lines(tmp_path):
    """A metadata value with line breaks (a Fourier series' repr) stays on its '# key:'
    line, so that pandas' comment='#' reads the table."""
    res = simulate(CASE, 1e9, duration=0.02, progress=False)
    res.metadata["note"] = "first line\nsecond line"
    path = write_simulation(res, tmp_path / "run")["summary"]
    lines = path.read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    assert "# note: first line second line" in lines[:header]
    summary = pd.read_csv(path, comment="#", index_col=0)
    assert len(summary) == len(res.summary)


def test_summary_csv_is_the_file_pandas_writes(tmp_path):
    """summary.csv is written without pandas (write_summary_csv): its bytes are those of
    DataFrame.to_csv of the summary table (pandas, the reference), also for values in
    exponent notation, 0, infinities and NaN (an empty field)."""
    import io

    from rackdyn.rom.dynamics.simulate import write_summary_csv

    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    for mean, rms in (res.statistics,
                      (np.r_[1e16, 1e-5, 1e-4, -0.0, np.inf, np.nan, 5e-324,
                             np.full(len(res.channels) - 7, 123456789012345678.0)],
                       np.r_[np.nan, -np.inf, np.geomspace(1e-20, 1e20,
                                                           len(res.channels) - 2)])):
        other = SimulationResult(res.time, res.record, res.channels, (mean, rms))
        ours, ref = io.StringIO(), io.StringIO()
        write_summary_csv(ours, other)
        other.summary.to_csv(ref)
        assert ours.getvalue() == ref.getvalue()
    text = (write_simulation(res, tmp_path)["summary"]).read_text()
    assert "quantity,mean,rms_about_mean\n" in text


def test_histories_parquet_is_the_file_pandas_conversion_writes(tmp_path):
    """write_histories builds the Arrow table over the NumPy columns: the file holds the
    table pyarrow's own pandas conversion makes of the wide table in the file's precision
    (data, pandas metadata), plus the run metadata and the channel list."""
    import pyarrow as pa

    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    path = write_histories(tmp_path / "h.parquet", res, precision="double")
    back = pq.read_table(path)
    ref = pa.Table.from_pandas(res.to_dataframe(), preserve_index=False)
    assert back.equals(ref.cast(pa.schema([f.with_nullable(False) for f in ref.schema],
                                          metadata=ref.schema.metadata)))
    assert not any(f.nullable for f in back.schema)  # no definition levels to write
    pd.testing.assert_frame_equal(pq.read_table(path).to_pandas(), res.to_dataframe())
    assert back.schema.metadata[b"pandas"] == ref.schema.metadata[b"pandas"]
    # single precision (the default files): pandas' conversion of the float32 table
    single = pq.read_table(write_histories(tmp_path / "f.parquet", res, precision="single"))
    wide32 = res.to_dataframe().astype({n: np.float32 for n in res.names})
    ref32 = pa.Table.from_pandas(wide32, preserve_index=False)
    assert single.schema.metadata[b"pandas"] == ref32.schema.metadata[b"pandas"]
    assert single.equals(ref32.cast(pa.schema([f.with_nullable(False) for f in ref32.schema],
                                              metadata=ref32.schema.metadata)))
    assert back.column_names[0] == "time_s"
    # a subset of variables, and the labelled form read back exactly in double precision
    sub = write_histories(tmp_path / "s.parquet", res, precision="double",
                          variables=["mesh_force"])
    part = pq.read_table(sub)
    assert part.column_names == ["time_s", "mesh_force_1_N", "mesh_force_2_N"]
    for j in (1, 2):
        np.testing.assert_array_equal(part.column(f"mesh_force_{j}_N").to_numpy(),
                                      res.histories["mesh_force"].sel(pinion=j).values)
    ds = read_histories(path)
    for var in res.histories.data_vars:
        np.testing.assert_array_equal(ds[var].values, res.histories[var].values)


@pytest.mark.parametrize("case", [CASE, FLEXIBLE], ids=["lumped", "flexible"])
def test_file_precision_records_the_files_values_and_the_float64_statistics(case):
    """file_precision=True (rackdyn simulate) in single precision: a float32 record equal to
    the float64 record rounded once (what the files hold), and the statistics of the float64
    outputs joined chunk by chunk, within round-off of each channel's size of the float64
    record's (measured 3.6e-16 lumped, 2.5e-16 flexible, of sqrt(mean^2 + RMS^2)); the run
    spans several chunks, the first ones in the settling time recording nothing."""
    series = modulated_series()
    ref = simulate(case, series, duration=0.4, progress=False)
    got = simulate(case, series, duration=0.4, progress=False, file_precision=True)
    assert ref.record.dtype == np.float64 and got.record.dtype == np.float32
    assert ref.metadata["simulated_time_s"] / ref.metadata["time_step_s"] > 3 * 2000
    np.testing.assert_array_equal(got.record, ref.record.astype(np.float32))
    scale = np.hypot(*ref.statistics)
    for r, g in zip(ref.statistics, got.statistics, strict=True):
        assert np.all(np.abs(g - r) <= 1.8e-15 * scale)
    double = case.replace("operation", output_precision="double")
    same = simulate(double, series, duration=0.4, progress=False, file_precision=True)
    assert same.record.dtype == np.float64  # double precision: the float64 path, its bits
    np.testing.assert_array_equal(same.record, ref.record)
    for r, g in zip(ref.statistics, same.statistics, strict=True):
        np.testing.assert_array_equal(g, r)


def test_netcdf_holds_the_labelled_histories(tmp_path):
    """to_netcdf: the Dataset in a netCDF file (scipy's classic-format writer) that xarray
    reads back with the same dims, coordinates, units and values (float32 storage: the
    float64 values rounded once)."""
    import xarray as xr

    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    for precision, dtype in (("double", np.float64), ("single", np.float32)):
        path = res.to_netcdf(tmp_path / f"{precision}.nc", precision=precision)
        with xr.open_dataset(path, engine="scipy") as back:
            assert back["wheel_lateral_force"].dims == ("time", "wheelset", "side")
            assert back["wheel_lateral_force"].attrs["units"] == "N"
            assert list(back["side"].values) == ["left", "right"]
            assert back.attrs["grade"] == pytest.approx(0.1)
            for var in res.histories.data_vars:
                assert back[var].dtype == dtype
                np.testing.assert_array_equal(
                    back[var].values, res.histories[var].values.astype(dtype))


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
    row groups) and not for the channels (a pass of its own over the record)."""
    res = simulate(CASE, 1e9, duration=0.05, progress=False)
    path = write_simulation(res, tmp_path / "run")["histories"]
    meta = pq.ParquetFile(path).metadata.row_group(0)
    names = [meta.column(i).path_in_schema for i in range(meta.num_columns)]
    time_stats = meta.column(names.index("time_s")).statistics
    assert time_stats.min == 0.0 and time_stats.max == pytest.approx(0.05)
    assert meta.column(names.index("mesh_force_1_N")).statistics is None
    late = pd.read_parquet(path, filters=[("time_s", ">=", 0.04)])
    t = res.histories["time"].values
    np.testing.assert_array_equal(late["time_s"], t[t >= 0.04])


def test_output_precision_is_the_precision_of_the_files_only():
    """output_precision = "single" (the default) rounds each float64 output to float32 in the
    files; in memory the record is float64 and the same as with "double"."""
    assert default_case().operation.output_precision == "single"
    series = modulated_series()
    single = simulate(CASE, series, duration=0.2, progress=False)
    double = simulate(CASE.replace("operation", output_precision="double"), series,
                      duration=0.2, progress=False)
    assert single.record.dtype == np.float64
    np.testing.assert_array_equal(single.record, double.record)
    pd.testing.assert_frame_equal(single.summary, double.summary)
    assert single.metadata["output_precision"] == "single"


def test_single_precision_histories_file_holds_float32(tmp_path):
    import pyarrow as pa

    res = simulate(CASE, 1e9, duration=0.02, progress=False)
    back = pq.read_table(write_simulation(res, tmp_path / "run")["histories"])
    assert back.schema.field("time_s").type == pa.float64()
    assert back.schema.field("mesh_force_1_N").type == pa.float32()
    wide = res.to_dataframe()
    np.testing.assert_array_equal(back.column("mesh_force_1_N").to_numpy(),
                                  wide["mesh_force_1_N"].to_numpy().astype(np.float32))
    double = pq.read_table(res.to_parquet(tmp_path / "d.parquet", precision="double"))
    assert double.schema.field("mesh_force_1_N").type == pa.float64()


def test_flexible_track_channels_are_labelled_and_rounded_once_in_the_file(tmp_path):
    """The default (flexible) track's compiled loop records the track's channels too
    (rackdyn.rom.dynamics.compiled_flexible): labelled by pinion and by wheel, and written
    to the file as the float64 values rounded once."""
    case = default_case()
    assert case.track.model == "flexible"
    res = simulate(case, 9e8, duration=0.02, settling_time=0.0, progress=False)
    h = res.histories
    assert h["rack_fastener_vertical_force"].dims == ("time", "pinion")
    assert h["rail_deflection"].dims == ("time", "wheelset", "side")
    assert h["rack_joint_min_opening"].attrs["units"] == "m"
    back = pd.read_parquet(write_simulation(res, tmp_path / "run")["histories"])
    wide = res.to_dataframe()
    cols = [c for c in wide.columns if c != "time_s"]
    assert any(c.startswith("rack_fastener") for c in cols)
    np.testing.assert_array_equal(back[cols].to_numpy(),
                                  wide[cols].to_numpy().astype(np.float32))
