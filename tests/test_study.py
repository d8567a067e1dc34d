"""Design studies: the SALib wrappers against known indices, study files, runs, resume, CLI."""

import math
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case

from rackdyn.app.study import (
    StudyError,
    analyse_design,
    design_points,
    input_hash,
    parse_study,
    run_study,
    sample_design,
)

# --------------------------------------------------------------------------- samplers


def ishigami(X, a=7.0, b=0.1):
    x1, x2, x3 = X.T
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


def test_sobol_indices_of_the_ishigami_function():
    """Known indices for a = 7, b = 0.1 (Ishigami & Homma 1990; Saltelli et al., Global
    Sensitivity Analysis: The Primer, 2008, section 4.5)."""
    bounds = {f"x{i}": (-math.pi, math.pi) for i in (1, 2, 3)}
    X = sample_design("sobol", bounds, 2**13, seed=3)
    assert X.shape == (2**13 * 5, 3)
    idx = analyse_design("sobol", bounds, X, ishigami(X), seed=3)
    assert idx["S1"].to_numpy() == pytest.approx([0.3139, 0.4424, 0.0], abs=3.8e-3)  # 7.6e-4
    assert idx["ST"].to_numpy() == pytest.approx([0.5576, 0.4424, 0.2437], abs=3.8e-3)
    assert list(idx.index) == ["x1", "x2", "x3"]


def test_morris_elementary_effects_of_a_linear_function_are_exact():
    """f = 10 a + 5 b + c + 0 d: every elementary effect of an input is its coefficient times
    its range, so mu* = |coefficient| x range, sigma = 0, and the ranking is a, b, c, d."""
    bounds = {"a": (0.0, 1.0), "b": (2.0, 4.0), "c": (-1.0, 1.0), "d": (0.0, 5.0)}
    X = sample_design("morris", bounds, 12, seed=5)
    assert X.shape == (12 * 5, 4)
    y = 10 * X[:, 0] - 5 * X[:, 1] / 2 + X[:, 2] / 2 + 0 * X[:, 3]
    idx = analyse_design("morris", bounds, X, y, seed=5)
    assert idx["mu_star"].to_numpy() == pytest.approx([10.0, 5.0, 1.0, 0.0], abs=1e-9)
    assert idx["mu"].to_numpy() == pytest.approx([10.0, -5.0, 1.0, 0.0], abs=1e-9)
    assert idx["sigma"].to_numpy() == pytest.approx([0, 0, 0, 0], abs=1e-9)
    assert list(idx["mu_star"].sort_values(ascending=False).index) == ["a", "b", "c", "d"]


def test_morris_sigma_flags_an_interaction():
    """f = a b + c on [0, 1]^3: the effects of a and b depend on the other (sigma > 0)."""
    bounds = {"a": (0.0, 1.0), "b": (0.0, 1.0), "c": (0.0, 1.0)}
    X = sample_design("morris", bounds, 20, seed=2)
    idx = analyse_design("morris", bounds, X, X[:, 0] * X[:, 1] + X[:, 2], seed=2)
    assert idx.loc["a", "sigma"] > 0.1 and idx.loc["b", "sigma"] > 0.1
    assert idx.loc["c", "sigma"] == pytest.approx(0.0, abs=1e-12)
    assert idx.loc["c", "mu_star"] == pytest.approx(1.0)


# --------------------------------------------------------------------------- study files


def grid(**inputs):
    return {"study": {"design": "grid", "outputs": ["contact_ratio"]}, "inputs": inputs}


@pytest.mark.parametrize("data, needle", [
    (grid(**{"gear.profile_shift": {"values": [0.1]}}), "gear.profile_shift"),
    (grid(**{"gearbox.module_mm": {"values": [30.0]}}), "gearbox.module_mm"),
    (grid(**{"supports.spacing_mm": {"range": [600.0, 600.0], "steps": 3}}), "is empty"),
    (grid(**{"supports.spacing_mm": {"range": [800.0, 400.0], "steps": 3}}), "is reversed"),
    (grid(**{"supports.spacing_mm": {"values": []}}), "non-empty"),
    (grid(**{"supports.spacing_mm": {"range": [400.0, 800.0]}}), "steps"),
    (grid(**{"gear.contact_path": {"range": [0, 1], "steps": 2}}), "gear.contact_path"),
    (grid(**{"supports.spacing_mm": {"values": [400.0], "step": 2}}), "step"),
    ({"study": {"design": "grid", "outputs": ["mesh_force_rsm"]},
      "inputs": {"rack.base_height_mm": {"values": [60.0]}}}, "mesh_force_rsm"),
    ({"study": {"design": "lhs", "outputs": ["contact_ratio"]},
      "inputs": {"rack.base_height_mm": {"values": [60.0]}}}, "design"),
    ({"study": {"design": "morris", "outputs": ["contact_ratio"]},
      "inputs": {"rack.base_height_mm": {"values": [60.0, 80.0]}}}, "range"),
    ({"study": {"design": "sobol", "outputs": ["contact_ratio"], "samples": 100},
      "inputs": {"rack.base_height_mm": {"range": [60.0, 80.0]}}}, "samples = 100"),
    ({"study": {"design": "morris", "outputs": ["contact_ratio"], "levels": 3},
      "inputs": {"rack.base_height_mm": {"range": [60.0, 80.0]}}}, "levels = 3"),
    ({"study": {"design": "grid", "outputs": ["contact_ratio"]}, "inputs": {
        "supports.spacing_mm": {"values": [400.0, 800.0]},
        "rack.teeth": {"values": [16, 24, 32], "with": "supports.spacing_mm"}}}, "same count"),
    ({"study": {"design": "grid", "outputs": ["contact_ratio"]},
      "fixed": {"operation.speed": 10.0},
      "inputs": {"rack.base_height_mm": {"values": [60.0]}}}, "operation.speed"),
])
def test_bad_study_files_are_refused_naming_the_key(data, needle):
    with pytest.raises(StudyError, match=needle.replace(".", r"\.")):
        parse_study(data)


def dyn(outputs, fixed=None, **inputs):
    return {"study": {"design": "grid", "outputs": outputs}, "fixed": fixed or {},
            "inputs": inputs or {"rack.base_height_mm": {"values": [60.0]}}}


@pytest.mark.parametrize("data, needle", [
    (dyn(["rack_fastener_vertical_force_max"]),
     "'rack_fastener_vertical_force_max' exists on the flexible track only (track.model is "
     "not set); set \"track.model\" = \"flexible\""),
    (dyn(["mesh_force_rms", "rack_fastener_longitudinal_force_rms"], {"track.model": "lumped"}),
     "'rack_fastener_longitudinal_force_rms' exists on the flexible track only (track.model = "
     "'lumped')"),
    (dyn(["rack_fastener_vertical_force_mean"],
         **{"track.model": {"values": ["lumped", "flexible"]}}), "(track.model varies)"),
    (dyn(["mesh_force_rms"], **{"track.sleeper_longitudinal_resistance_MN_per_m": {
        "values": [6.0, 18.0]}}),
     "[inputs.\"track.sleeper_longitudinal_resistance_MN_per_m\"] acts on the flexible track "
     "only"),
    (dyn(["mesh_force_rms"], {"track.model": "lumped"},
         **{"track.rack_fastener_vertical_stiffness_MN_per_m": {"values": [100.0]}}),
     "track.rack_fastener_vertical_stiffness_MN_per_m"),
    (dyn(["mesh_force_rms"], {"track.model": "flexible"},
         **{"supports.vertical_stiffness_MN_per_m": {"values": [100.0, 500.0]}}),
     "supports.vertical_stiffness_MN_per_m: elastic rack supports"),
    (dyn(["mesh_force_rms"], {"track.model": "flexible",
                              "supports.longitudinal_stiffness_MN_per_m": 300.0}),
     "supports.longitudinal_stiffness_MN_per_m: elastic"),
])
def test_flexible_track_outputs_and_inputs_need_the_model_named(data, needle):
    """Fastener forces exist only on the flexible track, and its keys act only there: a study
    names track.model = "flexible" itself (the case's default may change)."""
    with pytest.raises(StudyError, match=re.escape(needle)):
        parse_study(data)


def test_flexible_track_studies_are_accepted():
    s = parse_study(dyn(["rack_fastener_vertical_force_max", "mesh_force_rms"],
                        {"track.model": "flexible"},
                        **{"track.sleeper_longitudinal_resistance_MN_per_m": {
                            "values": [6.0, 18.0]}}))
    assert s.track_model == "flexible" and s.needs == {"dynamics"}
    # a stiffness-only study may vary a flexible key: nothing runs on any track
    s = parse_study({"study": {"design": "grid", "outputs": ["mesh_stiffness_mean"]}, "inputs": {
        "track.rack_fastener_vertical_stiffness_MN_per_m": {"values": [100.0]}}})
    assert s.track_model is None
    # supports kept rigid (inf) on the flexible track are fine
    assert parse_study(dyn(["mesh_force_rms"], {"track.model": "flexible",
                                                "supports.vertical_stiffness_MN_per_m": math.inf}))


def test_a_flexible_output_of_a_lumped_case_is_refused_by_the_run():
    """The API path (a case built elsewhere): the run refuses before simulating anything."""
    from rackdyn.app.study import run_one

    with pytest.raises(StudyError, match="track.model = 'lumped'.*flexible"):
        run_one(default_case().replace("track", model="lumped"), "analytical",
                ["rack_fastener_vertical_force_max"])


def test_grid_points_combine_groups_and_zip_followers():
    study = parse_study({"study": {"design": "grid", "outputs": ["contact_ratio"]}, "inputs": {
        "supports.spacing_mm": {"range": [400.0, 800.0], "steps": 3},
        "rack.teeth": {"range": [16, 32], "steps": 3, "with": "supports.spacing_mm"},
        "gear.profile_shift_coefficient": {"values": [0.0, 0.3]}}})
    points, X = design_points(study)
    assert X is None and len(points) == 6
    assert points[0] == {"supports.spacing_mm": 400.0, "rack.teeth": 16,
                         "gear.profile_shift_coefficient": 0.0}
    assert {(p["supports.spacing_mm"], p["rack.teeth"]) for p in points} == {
        (400.0, 16), (600.0, 24), (800.0, 32)}
    assert isinstance(points[0]["rack.teeth"], int)


def test_an_invalid_run_is_refused_before_anything_runs(tmp_path):
    study = parse_study(grid(**{"supports.spacing_mm": {"values": [600.0, 800.0]}}))
    with pytest.raises(StudyError, match=r"run 1 \(supports.spacing_mm = 800\).*beyond"):
        run_study(study, default_case(), tmp_path, progress=False)
    assert not (tmp_path / "parts").exists() or not any((tmp_path / "parts").iterdir())


# --------------------------------------------------------------------------- outputs


def test_profile_shift_grid_against_the_undercut_limit(tmp_path):
    """No undercut from x >= h_a* - z sin^2(a) / 2 (generating rack without tip round;
    the classical limit, e.g. Niemann & Winter, Maschinenelemente II): 0.9 - 11 sin^2(14 deg)
    = 0.2562."""
    study = parse_study({
        "study": {"design": "grid", "outputs": ["undercut", "min_shift_no_undercut",
                                                "contact_ratio", "mesh_stiffness_mean"]},
        "inputs": {"gear.profile_shift_coefficient": {"values": [0.0, 0.2, 0.3]}}})
    res = run_study(study, default_case(), tmp_path, progress=False)
    t = res.table.pivot_table(index="gear.profile_shift_coefficient", columns="quantity",
                              values="value")
    assert list(t["undercut"]) == [1.0, 1.0, 0.0]
    limit = 0.9 - 22 * math.sin(math.radians(14.0)) ** 2 / 2
    assert t["min_shift_no_undercut"].to_numpy() == pytest.approx(limit, abs=2e-3)
    # docs/theory/system.md: the path starts at the form circle r_F = 340.02 mm: contact ratio
    # ~1.585
    assert t.loc[0.0, "contact_ratio"] == pytest.approx(1.585, abs=9e-5)  # 1.8e-5
    assert set(res.table.columns) == {"run", "gear.profile_shift_coefficient", "quantity",
                                      "value", "unit", "input_hash"}
    assert res.table.set_index("quantity").loc["mesh_stiffness_mean", "unit"].iloc[0] == "N/m"


def test_study_dataset_has_si_coordinates(tmp_path):
    """StudyResult.dataset: one value per run and output, the varied keys as coordinates in
    SI (rack base height 60 and 100 mm -> 0.06 and 0.1 m), units on every output."""
    study = parse_study({
        "study": {"design": "grid", "outputs": ["contact_ratio", "mesh_stiffness_mean"]},
        "inputs": {"rack.base_height_mm": {"values": [60.0, 100.0]}}})
    res = run_study(study, default_case(), tmp_path, progress=False)
    ds = res.dataset()
    np.testing.assert_allclose(ds["rack.base_height"].values, [0.06, 0.1], rtol=1e-12)
    assert ds["rack.base_height"].attrs["file_key"] == "rack.base_height_mm"
    assert ds["mesh_stiffness_mean"].attrs["units"] == "N/m"
    assert ds["contact_ratio"].attrs["units"] == "1"
    t = res.table[res.table.quantity == "contact_ratio"].sort_values("run")
    np.testing.assert_array_equal(ds["contact_ratio"].values, t.value.to_numpy())


def test_resume_skips_finished_runs_and_a_changed_case_does_not_reuse_them(tmp_path):
    data = grid(**{"rack.base_height_mm": {"range": [60.0, 100.0], "steps": 3}})
    data["study"]["outputs"] = ["mesh_stiffness_mean"]
    study = parse_study(data)
    first = run_study(study, default_case(), tmp_path, progress=False)
    parts = sorted((tmp_path / "parts").glob("*.csv"))
    assert len(parts) == 3
    stamp = parts[0].stat().st_mtime_ns
    parts[1].unlink()
    again = run_study(study, default_case(), tmp_path, progress=False)
    assert parts[0].stat().st_mtime_ns == stamp and parts[1].exists()
    pd.testing.assert_frame_equal(again.table, first.table)
    # a taller rack bar is stiffer in bending: the mean mesh stiffness rises with its height
    assert np.all(np.diff(first.table.value.to_numpy()) > 0)
    data["fixed"] = {"material.youngs_modulus_GPa": 200.0}
    other = run_study(parse_study(data), default_case(), tmp_path, progress=False)
    assert set(other.table.input_hash).isdisjoint(first.table.input_hash)
    assert len(list((tmp_path / "parts").glob("*.csv"))) == 6


def test_input_hash_depends_on_the_case_and_the_outputs():
    c = default_case()
    h = input_hash(c, "analytical", ["a", "b"])
    assert h == input_hash(c, "analytical", ["b", "a"]) and len(h) == 64
    assert h != input_hash(c, "fe", ["a", "b"])
    assert h != input_hash(c.replace("vehicle", mesh_damping_ratio=0.1), "analytical",
                           ["a", "b"])


def test_morris_study_ranks_an_input_without_effect_last(tmp_path):
    """Young's modulus does not change the geometry: its mu* on the contact ratio is zero,
    while the profile shift changes it (Morris screening end to end, sensitivity.csv)."""
    study = parse_study({
        "study": {"design": "morris", "outputs": ["contact_ratio"], "trajectories": 4,
                  "seed": 7},
        "inputs": {"material.youngs_modulus_GPa": {"range": [190.0, 220.0]},
                   "gear.profile_shift_coefficient": {"range": [0.0, 0.4]}}})
    res = run_study(study, default_case(), tmp_path, progress=False)
    assert res.table.run.nunique() == 4 * 3
    s = res.sensitivity.set_index(["input", "index"]).value
    assert s[("material.youngs_modulus_GPa", "mu_star")] == 0.0
    assert s[("gear.profile_shift_coefficient", "mu_star")] > 0.05
    rank = res.sensitivity.set_index("input")["rank"]
    assert rank["gear.profile_shift_coefficient"].iloc[0] == 1
    assert (tmp_path / "sensitivity.csv").exists()


def test_sobol_study_gives_all_variance_to_the_only_input_that_matters(tmp_path):
    """The contact ratio depends on the profile shift, not on the rack bar height: ST = 0
    for the bar exactly (its runs repeat the same value), S1 + ST of the shift near 1."""
    study = parse_study({
        "study": {"design": "sobol", "outputs": ["contact_ratio"], "samples": 64, "seed": 2},
        "inputs": {"rack.base_height_mm": {"range": [60.0, 100.0]},
                   "gear.profile_shift_coefficient": {"range": [0.0, 0.2]}}})
    res = run_study(study, default_case(), tmp_path, progress=False)
    assert res.table.run.nunique() == 64 * 4
    s = res.sensitivity.set_index(["input", "index"]).value
    assert s[("rack.base_height_mm", "ST")] == pytest.approx(0.0, abs=1e-12)
    assert s[("gear.profile_shift_coefficient", "ST")] == pytest.approx(1.0, abs=0.1)
    assert s[("gear.profile_shift_coefficient", "S1")] == pytest.approx(1.0, abs=0.1)


@pytest.mark.slow
def test_dynamics_outputs_chain_the_simulation(tmp_path):
    """Mean mesh force against statics: (m g sin(theta) + running resistance) / pinions /
    cos(alpha) (docs/theory/indices.md: 14.2 kN tangential at 50 permille, 68.9 kN at 250 for the
    whole vehicle), within 2 % on a 1 s run."""
    study = parse_study({
        "study": {"design": "grid", "outputs": ["mesh_force_mean", "mesh_force_rms"]},
        "fixed": {"operation.duration_s": 1.0, "operation.settling_time_s": 0.2},
        "inputs": {"operation.grade_permille": {"values": [50.0, 250.0]}}})
    res = run_study(study, default_case(), tmp_path, workers=1, progress=False)
    t = res.table.pivot_table(index="operation.grade_permille", columns="quantity",
                              values="value")
    mass, g, alpha = 28973.0, 9.81, math.radians(14.0)
    for grade in (50.0, 250.0):
        th = math.atan(grade / 1e3)
        need = (mass * g * math.sin(th) + 2e-3 * mass * g * math.cos(th)) / 2 / math.cos(alpha)
        assert t.loc[grade, "mesh_force_mean"] == pytest.approx(need, rel=0.02)
    assert (t["mesh_force_rms"] > 0).all()


@pytest.mark.slow
def test_rack_fastener_forces_of_a_flexible_study_against_the_mesh_force(tmp_path):
    """Static balance of the rack segment under a pinion: its fasteners together carry the
    mesh force's longitudinal (F cos alpha, backward: the pinion climbs by pushing the rack
    downhill) and vertical (F sin alpha, down: the separating force) components, so the mean
    force on the fastener nearest the pinion points that way and is a share of them."""
    study = parse_study({
        "study": {"design": "grid", "outputs": [
            "mesh_force_mean", "rack_fastener_longitudinal_force_mean",
            "rack_fastener_vertical_force_mean", "rack_fastener_vertical_force_max"]},
        "fixed": {"track.model": "flexible", "operation.time_step_s": 5e-5,
                  "operation.duration_s": 0.5, "operation.settling_time_s": 0.2},
        "inputs": {"operation.grade_permille": {"values": [100.0]}}})
    res = run_study(study, default_case(), tmp_path, workers=1, progress=False)
    v = res.table.set_index("quantity").value
    alpha = math.radians(14.0)
    f = v["mesh_force_mean"]
    assert -f * math.cos(alpha) < v["rack_fastener_longitudinal_force_mean"] < 0.0
    assert -f * math.sin(alpha) < v["rack_fastener_vertical_force_mean"] < 0.0
    assert v["rack_fastener_vertical_force_max"] > -v["rack_fastener_vertical_force_mean"]
    assert set(res.table.unit[res.table.quantity.str.startswith("rack_fastener")]) == {"N"}


# --------------------------------------------------------------------------- command line


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "rackdyn.app.cli", *args],
                          capture_output=True, text=True, check=False)


@pytest.mark.parametrize("body, needle", [
    ('[inputs."supports.spacingmm"]\nvalues = [500.0]\n', "supports.spacingmm"),
    ('[inputs."supports.spacing_mm"]\nrange = [500.0, 500.0]\nsteps = 2\n', "empty"),
    ('[inputs."supports.spacing_mm"]\nrange = [900.0, 500.0]\nsteps = 2\n', "reversed"),
])
def test_cli_refuses_bad_study_files_with_status_2(tmp_path, body, needle):
    path = tmp_path / "s.toml"
    path.write_text('[study]\ndesign = "grid"\noutputs = ["contact_ratio"]\n' + body)
    proc = run_cli("study", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert needle in proc.stderr and "supports.spacing" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out" / "study.csv").exists()


def test_cli_refuses_a_flexible_output_on_the_lumped_track_with_status_2(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[study]\ndesign = "grid"\noutputs = ["rack_fastener_vertical_force_max"]\n'
                    '[fixed]\n"track.model" = "lumped"\n'
                    '[inputs."supports.spacing_mm"]\nvalues = [600.0]\n')
    proc = run_cli("study", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "rack_fastener_vertical_force_max" in proc.stderr and "track.model" in proc.stderr
    assert not (tmp_path / "out" / "study.csv").exists()


def test_cli_study_writes_the_table(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[study]\ndesign = "grid"\noutputs = ["contact_ratio", "undercut"]\n'
                    '[inputs."gear.profile_shift_coefficient"]\nvalues = [0.0, 0.3]\n')
    proc = run_cli("study", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "out" / "study.csv")
    assert len(table) == 4 and table.input_hash.str.len().eq(64).all()


@pytest.mark.slow
def test_study_on_a_process_pool_and_on_dask_gives_the_same_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = parse_study(grid(**{"rack.base_height_mm": {"values": [60.0, 80.0, 100.0]}}))
    alone = run_study(study, default_case(), tmp_path / "a", workers=1, progress=False)
    pool = run_study(study, default_case(), tmp_path / "b", workers=2, progress=False)
    pd.testing.assert_frame_equal(alone.table, pool.table)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        dask = run_study(study, default_case(), tmp_path / "c", progress=False,
                         scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(alone.table, dask.table)
