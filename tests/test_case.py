"""Tests of rackdyn.meshes.case: loading, SI conversion, validation messages, round trip."""

import math
import subprocess
import sys

import pytest
from rackdyn.meshes.case import CaseError, default_case, load_case, parse_case, write_case

from rackdyn.app.cli import main


def test_default_case_is_the_study_case_in_si():
    c = default_case()
    assert c.gear.module == pytest.approx(31.831e-3)
    assert math.pi * c.gear.module == pytest.approx(0.1, rel=1.8e-6)  # 100.00004 mm: 3.6e-7
    assert c.gear.pressure_angle == pytest.approx(math.radians(14.0))
    assert c.gear.face_width == pytest.approx(0.06)
    assert c.gear.pinion_teeth == 22 and c.rack.teeth == 24
    assert c.supports.spacing == pytest.approx(0.6)
    assert c.material.youngs_modulus == pytest.approx(210e9)
    assert c.vehicle.car_body_pitch_inertia == pytest.approx(622.42e3)
    assert c.vehicle.primary_vertical_stiffness == pytest.approx(1.188e6)
    assert c.vehicle.secondary_vertical_damping == pytest.approx(20.0e3)
    assert c.operation.speed == pytest.approx(30 / 3.6)
    assert c.operation.grade == pytest.approx(0.1)
    total = c.vehicle.car_body_mass + 2 * c.vehicle.bogie_mass + 4 * c.vehicle.wheelset_mass
    assert total == pytest.approx(28973.0)
    assert math.isinf(c.supports.vertical_stiffness)


def test_model_parameters_the_study_does_not_give_are_case_keys():
    """Typical values, in SI (formerly module constants of rom.*)."""
    c = default_case()
    assert c.vehicle.secondary_suspension_height == 0.85
    assert c.vehicle.traction_rod_height == 0.85
    assert c.vehicle.floor_height == 1.10
    assert c.vehicle.traction_controller_bandwidth == 0.5  # Hz
    assert c.vehicle.traction_controller_damping_ratio == 1.0
    assert c.track.creep_relaxation_length == 5.0e-3  # 5 mm in the file
    assert c.operation.output_interval == 2.0e-4
    back = parse_case({"track": {"creep_relaxation_length_mm": 8.0},
                       "vehicle": {"floor_height_m": 1.3}})
    assert back.track.creep_relaxation_length == pytest.approx(8e-3)
    assert back.vehicle.floor_height == 1.3


def test_case_is_frozen():
    c = default_case()
    with pytest.raises(AttributeError):
        c.gear.module = 1.0  # type: ignore[misc]


def test_round_trip_through_toml(tmp_path):
    c = default_case().replace("gear", profile_shift_coefficient=0.3)
    path = tmp_path / "c.toml"
    write_case(c, path)
    back = load_case(path)
    assert back.gear == c.gear and back.vehicle == c.vehicle and back.operation == c.operation


def test_partial_file_takes_defaults(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[operation]\ngrade_permille = 250\n")
    c = load_case(path)
    assert c.operation.grade == pytest.approx(0.25)
    assert c.gear == default_case().gear


BAD_CASES = [
    ("[gear]\nmodule_mm = -3\n", "module_mm"),
    ("[gear]\npressure_angle_deg = 60\n", "pressure_angle_deg"),
    ("[gear]\npinion_teeth = 3\n", "pinion_teeth"),
    ("[gear]\npinion_teeth = 22.5\n", "pinion_teeth"),
    ('[gear]\nmodule_mm = "thirty"\n', "module_mm"),
    ("[gear]\nmodul_mm = 30\n", "modul_mm"),
    ("[gears]\nmodule_mm = 30\n", "gears"),
    ("[material]\npoisson_ratio = 0.5\n", "poisson_ratio"),
    ("[material]\nyoungs_modulus_GPa = nan\n", "youngs_modulus_GPa"),
    ("[supports]\nspacing_mm = 700\n", "supports"),
    ("[supports]\nvertical_stiffness_MN_per_m = -5\n", "vertical_stiffness_MN_per_m"),
    ("[operation]\nspeed_kmh = 0\n", "speed_kmh"),
    ("[operation]\ntrack_class = 7\n", "track_class"),
    ('[gear]\ncontact_path = "sometimes"\n', "contact_path"),
    ("[gear]\naddendum_coefficient = 0.4\n", "contact ratio"),
    ("[gear]\npinion_teeth = 8\nprofile_shift_coefficient = 1.0\n", "pointed"),
    ("[gear]\npinion_bore_radius_mm = 330\n", "pinion_bore_radius_mm"),
    ("[operation]\ngrade_sweep_permille = []\n", "grade_sweep_permille"),
    ("[operation]\nirregularity_min_wavelength_m = 500\n", "irregularity_min_wavelength_m"),
    ("this is not toml = = =\n", "not valid TOML"),
    ("[vehicle]\nwheel_radius_m = true\n", "wheel_radius_m"),
    ("[vehicle]\nfloor_height_m = 0\n", "floor_height_m"),
    ("[vehicle]\ntraction_controller_bandwidth_Hz = -0.5\n", "traction_controller_bandwidth_Hz"),
    ("[vehicle]\ntraction_controller_damping_ratio = 0\n", "traction_controller_damping_ratio"),
    ("[vehicle]\nsecondary_suspension_height_m = 7\n", "secondary_suspension_height_m"),
    ("[vehicle]\ntraction_rod_height_m = -1\n", "traction_rod_height_m"),
    ("[track]\ncreep_relaxation_length_mm = 0\n", "creep_relaxation_length_mm"),
    ("[operation]\noutput_interval_s = 0.02\n", "output_interval_s"),
    ("[operation]\noutput_interval_s = 0\n", "output_interval_s"),
]


@pytest.mark.parametrize(("text", "needle"), BAD_CASES)
def test_bad_case_is_refused_with_a_clear_message(tmp_path, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CaseError) as err:
        load_case(path)
    assert needle in str(err.value)


@pytest.mark.parametrize(("text", "needle"), BAD_CASES[:12])
def test_bad_case_exits_2_without_traceback(tmp_path, capsys, text, needle):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["geometry", "--case", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_message_names_value_and_allowed_range(tmp_path):
    with pytest.raises(CaseError, match=r"module_mm = -3.*>= 0.5 and <= 200 mm"):
        parse_case({"gear": {"module_mm": -3}})


def test_unknown_key_suggests_the_nearest(tmp_path):
    with pytest.raises(CaseError, match="did you mean 'module_mm'"):
        parse_case({"gear": {"modul_mm": 30}})


def test_missing_file_is_a_clear_error():
    with pytest.raises(CaseError, match="does not exist"):
        load_case("/nonexistent/case.toml")


def test_console_command_exit_status_is_2():
    proc = subprocess.run(
        [sys.executable, "-m", "rackdyn.app.cli", "geometry", "--case", "/nonexistent.toml"],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 2
    assert "does not exist" in proc.stderr and "Traceback" not in proc.stderr


def test_write_default_case(tmp_path, capsys):
    out = tmp_path / "my.toml"
    assert main(["case", "--write", str(out)]) == 0
    assert load_case(out).gear == default_case().gear
    assert "[gear]" in out.read_text()


def test_removed_creep_coefficient_keys_name_their_replacement():
    with pytest.raises(CaseError, match="rail_profile_radius_m"):
        parse_case({"track": {"creep_lateral_MN": 8.5}})


def test_contact_radii_and_flange_angle_of_the_default_case():
    t = default_case().track
    assert math.isinf(t.wheel_profile_radius) and t.rail_profile_radius == 0.3
    assert t.flange_angle == pytest.approx(math.radians(70.0))
    with pytest.raises(ValueError, match="flange_angle_deg"):
        parse_case({"track": {"flange_angle_deg": 95.0}})


def test_overrides_give_a_new_validated_case():
    from rackdyn.meshes.case import schema_key, with_overrides

    base = default_case()
    c = with_overrides(base, {"supports.spacing_mm": 800.0, "rack.teeth": 32,
                              "vehicle.mesh_damping_ratio": 0.1})
    assert c.supports.spacing == pytest.approx(0.8) and c.rack.teeth == 32
    assert c.vehicle.mesh_damping_ratio == 0.1
    assert base.supports.spacing == pytest.approx(0.6)  # the base is untouched
    assert schema_key("supports.spacing_mm").scale == 1e-3
    with pytest.raises(CaseError, match=r"'supports.spacingmm' \(did you mean 'spacing_mm'"):
        with_overrides(base, {"supports.spacingmm": 800.0})
    with pytest.raises(CaseError, match="unknown key 'support.spacing_mm'"):
        with_overrides(base, {"support.spacing_mm": 800.0})
    with pytest.raises(CaseError, match=r"\[supports\] count = 5 .* beyond the rack segment"):
        with_overrides(base, {"supports.spacing_mm": 800.0})  # rack too short for 5 supports
    with pytest.raises(CaseError, match=r"\[vehicle\] mesh_damping_ratio = 2.0"):
        with_overrides(base, {"vehicle.mesh_damping_ratio": 2.0})
