"""The study's values file, the packaged study files and the report's study sections."""

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.validation.reference import STUDY, reference_table, study_reference
from rackdyn.validation.study_report import (
    DYNAMICS_STUDIES,
    STIFFNESS_STUDIES,
    add_study_sections,
)

from rackdyn.app.report import _Page, report_studies, study_result
from rackdyn.app.study import load_study, parse_study, study_file


def test_the_values_file_holds_the_studys_reported_values():
    """docs/theory/indices.md: mesh force about 6 / 27 kN, RMS 1.02 / 4.40 kN at 50 / 250 permille
    and
    30 km/h; Sperling below 2.5, Q/P below 0.8."""
    ref = reference_table()
    assert ref["mesh_force_mean"] == {50.0: 6.0e3, 250.0: 27.0e3}
    assert ref["mesh_force_rms"] == {50.0: 1.02e3, 250.0: 4.40e3}
    assert ref["sperling_max"] == 2.5 and ref["derailment_coefficient_max"] == 0.8
    assert STUDY == ref  # the report reads the same file


def test_study_reference_is_linear_in_grade_between_reported_grades():
    assert study_reference("mesh_force_mean", 150.0, 30.0) == pytest.approx(16.5e3)
    assert study_reference("mesh_force_rms", 100.0, 30.0) == pytest.approx(
        1.02e3 + (4.40e3 - 1.02e3) / 4)
    assert study_reference("mesh_force_rms", 300.0, 30.0) is None  # not reported
    assert study_reference("mesh_force_rms", 100.0, 20.0) is None  # another speed
    assert study_reference("sperling_max", 100.0, 30.0) is None


def test_study_comparison_has_no_reference_outside_the_reported_grades():
    """The study reports 50 and 250 permille at 30 km/h: 150 permille reads the midpoint
    (6 + 27) / 2 = 16.5 kN, 300 permille and any grade at 20 km/h read nothing (NaN), never an
    extrapolation."""
    from rackdyn.validation.sections import study_comparison

    rows = [{"method": "iso", "sweep": "grade", "grade_permille": g, "speed_kmh": v,
             "quantity": q, "value": 1e4, "unit": "N"}
            for g in (50.0, 150.0, 300.0) for v in (30.0,)
            for q in ("mesh_force_mean", "mesh_force_rms")]
    cmp = study_comparison(pd.DataFrame(rows))
    mean = cmp.xs("mesh_force_mean", level="quantity").xs("iso", level="method")
    assert mean.study_kN.loc[50.0] == pytest.approx(6.0)
    assert mean.study_kN.loc[150.0] == pytest.approx(16.5)
    assert mean.ratio_model_to_study.loc[150.0] == pytest.approx(10.0 / 16.5)
    assert pd.isna(mean.study_kN.loc[300.0]) and pd.isna(mean.ratio_model_to_study.loc[300.0])
    slower = study_comparison(pd.DataFrame([{**r, "speed_kmh": 20.0} for r in rows]))
    assert slower.study_kN.isna().all()


@pytest.mark.parametrize("name", STIFFNESS_STUDIES + DYNAMICS_STUDIES)
def test_packaged_study_files_are_valid(name):
    study = load_study(study_file(name))
    assert study.name == name and study.inputs
    if name != "screening":
        assert (study.design == "grid" and "dynamics" not in study.needs
                or name.endswith(("_dynamics", "_flexible")))


def test_screening_ranges_have_sources_and_it_runs_on_the_flexible_track():
    """Issue 13: at 100 permille and 30 km/h, the flexible track named by the study file
    (its fastener, ballast and rail fastening keys act only there), every range sourced."""
    study = load_study(study_file("screening"))
    assert study.design == "morris" and study.trajectories == 10
    assert study.fixed["operation.grade_permille"] == 100.0
    assert study.fixed["operation.speed_kmh"] == 30.0
    assert study.track_model == "flexible"
    assert all(i.source and i.label and i.lo < i.hi for i in study.inputs)
    keys = {i.key for i in study.inputs}
    assert {"track.rack_fastener_vertical_stiffness_MN_per_m",
            "track.rack_fastener_longitudinal_stiffness_MN_per_m",
            "track.sleeper_longitudinal_resistance_MN_per_m",
            "track.seat_fastening_longitudinal_stiffness_MN_per_m"} <= keys
    assert len(keys) >= 8 and not study.planned
    # no elastic supports in k_m on the flexible track: the fastener is the track's spring
    assert not any(k.startswith("supports.") for k in keys)


def test_support_spacing_on_the_flexible_track_asks_for_the_fastener_forces():
    study = load_study(study_file("support_spacing_flexible"))
    assert study.track_model == "flexible"
    assert {"rack_fastener_longitudinal_force_max", "rack_fastener_vertical_force_max"} <= set(
        study.outputs)
    assert study.inputs[0].values == (400.0, 500.0, 600.0, 700.0, 800.0, 900.0, 1000.0)


def test_a_planned_input_joins_once_its_key_exists_and_it_has_a_range():
    head = {"design": "morris", "outputs": ["contact_ratio"]}
    base = {"study": head, "inputs": {"rack.base_height_mm": {"range": [60.0, 100.0]}}}
    s = parse_study({**base, "planned": {"track.not_yet_a_key_m": {"label": "x"}}})
    assert [i.key for i in s.inputs] == ["rack.base_height_mm"]
    assert s.planned[0][0] == "track.not_yet_a_key_m"
    s = parse_study({**base, "planned": {"vehicle.mesh_damping_ratio": {"label": "d"}}})
    assert "give its range" in s.planned[0][2]
    s = parse_study({**base, "planned": {"vehicle.mesh_damping_ratio": {
        "range": [0.03, 0.17], "source": "s"}}})
    assert [i.key for i in s.inputs] == ["rack.base_height_mm", "vehicle.mesh_damping_ratio"]
    assert not s.planned


def test_report_sections_of_the_stiffness_studies(tmp_path):
    page = _Page(tmp_path)
    add_study_sections(page, default_case(),
                       report_studies(default_case(), tmp_path, dynamics=False, progress=False))
    text = "\n".join(page.parts)
    assert "9.1 Rack support spacing" in text and "10. Sensitivity" in text
    assert "--dynamics-studies" in text  # the dynamics runs are only offered
    for name in STIFFNESS_STUDIES:
        assert (tmp_path / "figures" / f"study_{name}.png").exists()
        df = pd.read_csv(tmp_path / "tables" / f"study_{name}.csv", index_col=0)
        assert len(df) >= 5
    spacing = pd.read_csv(tmp_path / "tables" / "study_support_spacing.csv", index_col=0)
    # shorter spans: a stiffer rack on average (README: without the rack body 1748 N/um)
    k = spacing["mesh_stiffness_mean_N_per_um"]
    assert k.is_monotonic_decreasing and k.max() < 1748.0
    inputs = pd.read_csv(tmp_path / "tables" / "screening_inputs.csv", index_col=0)
    assert "vehicle.mesh_damping_ratio" in inputs.index


def test_report_command_offers_the_dynamics_studies():
    from rackdyn.app.cli import build_parser

    args = build_parser().parse_args(["report", "--out", "r", "--dynamics-studies"])
    assert args.dynamics_studies is True
    assert build_parser().parse_args(["report", "--out", "r"]).dynamics_studies is False


@pytest.mark.slow
def test_report_sections_with_the_flexible_track_studies(tmp_path, monkeypatch):
    """The packaged flexible-track studies, shortened (0.2 s runs, 2 trajectories), through
    the report: the fastener table in kN with its sentence, and the screening's ranking with
    the flexible-track inputs in it."""
    from rackdyn.app import study as study_module

    short = tmp_path / "studies"
    short.mkdir()
    for name in ("support_spacing_flexible", "screening"):
        text = study_file(name).read_text()
        for old, new in (('"operation.duration_s" = 10.0', '"operation.duration_s" = 0.2\n'
                          '"operation.settling_time_s" = 0.05'),
                         ("trajectories = 10", "trajectories = 2"), ("steps = 7", "steps = 2")):
            text = text.replace(old, new)
        (short / f"{name}.toml").write_text(text)
    real = study_module.study_file
    monkeypatch.setattr(study_module, "study_file", lambda n: short / f"{n}.toml"
                        if (short / f"{n}.toml").exists() else real(n))
    page = _Page(tmp_path)
    out = tmp_path / "report"
    for name in ("support_spacing_flexible", "screening"):
        study_result(name, default_case(), out, True, 2, False)
    add_study_sections(page, default_case(),
                       report_studies(default_case(), out, dynamics=False, progress=False))
    text = "\n".join(page.parts)
    fasteners = pd.read_csv(tmp_path / "tables" / "study_support_spacing_flexible.csv",
                            index_col=0)
    assert list(fasteners.index) == [400.0, 1000.0]
    assert (fasteners["rack_fastener_vertical_force_max_kN"] > 0).all()
    assert (fasteners["rack_fastener_vertical_force_mean_kN"] < 0).all()  # pushed down
    assert "largest vertical fastener force" in text and "times the mean force" in text
    ranking = pd.read_csv(tmp_path / "tables" / "screening_ranking.csv", index_col=0)
    assert "track.sleeper_longitudinal_resistance_MN_per_m" in ranking.index
    assert "rack_fastener_vertical_force_max_rank" in ranking.columns
    ranges = pd.read_csv(tmp_path / "tables" / "screening_ranges.csv", index_col=0)
    assert ranges.loc["mesh_force_rms", "study"] == pytest.approx(1.02 + (4.40 - 1.02) / 4)


@pytest.mark.parametrize("name", DYNAMICS_STUDIES)
def test_every_dynamics_study_names_its_track_and_a_stable_step(name):
    """The report's dynamics studies name the track model and the time step instead of taking
    the case's defaults: the default changed once (lumped -> flexible at 6e-5 s) and the
    spacing study's 0.4 m bays then failed the stability check at the default step."""
    study = load_study(study_file(name))
    assert study.track_model in ("lumped", "flexible")
    assert "operation.time_step_s" in study.fixed
