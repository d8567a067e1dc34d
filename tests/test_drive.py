"""Tests of rackdyn.rom.vehicle.drive: drive configurations, their hand statics against the
simulated statics (static equilibrium of the full nonlinear model and a smooth-track run, to
0.5 %), adhesion demand and limits, and the refusal of bad drive keys."""

import math
import subprocess
import sys

import numpy as np
import pytest
from rackdyn.meshes.case import CaseError, default_case, parse_case
from rackdyn.rom.analysis.statics import static_channels
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.vehicle.drive import (
    TRANSFER_PARTS,
    adhesion_limit_grade,
    check_adhesion,
    drive_statics,
    wheel_drive_torques,
)
from rackdyn.validation.drive_report import configuration_table

# The lumped track at its step of 1e-4 s: the statics of the vehicle do not depend on the
# track model (the flexible track carries the same loads, only deflected), and the lumped
# track's equilibrium is three times cheaper; the default (flexible) track is checked on two
# configurations below (test_hand_statics_hold_on_the_flexible_default).
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)
SPEED = 30 / 3.6
K_MESH = 8e8  # constant mesh stiffness [N/m]: the statics do not depend on k_m

CONFIGS = {
    "frame, 1 pinion": {},
    "frame, 2 pinions": {"pinions_per_bogie": 2},
    "frame, offset 0.4 m": {"pinion_offset": 0.4},
    "frame, traction rod 0.55 m": {"traction_rod_height": 0.55},
    "axle, leading": {"pinion_mounting": "axle"},
    "axle, trailing": {"pinion_mounting": "axle", "pinion_axle": "trailing"},
    "axle, 2 pinions": {"pinion_mounting": "axle", "pinions_per_bogie": 2},
    "mixed 30 %, frame": {"traction_mode": "mixed", "adhesion_share": 0.3},
    "mixed 40 %, axle, leading driven": {
        "traction_mode": "mixed", "adhesion_share": 0.4, "pinion_mounting": "axle",
        "driven_wheelsets_per_bogie": 1},
    "adhesion, 4 driven": {"traction_mode": "adhesion"},
    "adhesion, 2 leading driven": {"traction_mode": "adhesion",
                                   "driven_wheelsets_per_bogie": 1},
}


def _case(name):
    changes = CONFIGS[name]
    return CASE.replace("vehicle", **changes) if changes else CASE


def _mean_channels(values):
    """Mean mesh force per pinion, wheelset loads and longitudinal forces (front to rear) of
    a labelled state without time (static_channels, or a run's time mean)."""
    mesh = float(values["mesh_force"].mean()) if "mesh_force" in values \
        else 0.0  # adhesion only: no pinion
    loads = values["wheel_vertical_force"].sum("side").values
    longitudinal = values["wheel_longitudinal_force"].sum("side").values
    return mesh, loads, longitudinal


def _simulated_statics(case, grade):
    """Static equilibrium of the full nonlinear model (Newton on the time-loop kernel)."""
    return _mean_channels(static_channels(case, K_MESH, grade, SPEED))


def _assert_statics(case, grade, mesh, loads, longitudinal):
    hand = drive_statics(case, grade)
    assert mesh == pytest.approx(hand.mesh_force, rel=5e-3)
    np.testing.assert_allclose(loads, hand.wheelset_loads, rtol=5e-3)
    transfer = [loads[0] - loads[1], loads[2] - loads[3]]
    np.testing.assert_allclose(transfer, hand.transfer, rtol=5e-3)
    np.testing.assert_allclose(longitudinal, hand.wheelset_longitudinal_force, rtol=5e-3,
                               atol=1e-4 * hand.tractive_force)


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("grade", [pytest.param(0.05, marks=pytest.mark.slow), 0.25])
def test_hand_statics_match_the_simulated_statics(name, grade):
    """Mean mesh force, wheelset loads, axle load transfer and wheel longitudinal forces of
    every configuration: free-body statics against the model's static equilibrium, 0.5 %
    (adhesion-only drives at 95 % of their grade limit when it is lower)."""
    case = _case(name)
    grade = min(grade, 0.95 * adhesion_limit_grade(case))
    _assert_statics(case, grade, *_simulated_statics(case, grade))


@pytest.mark.parametrize("name", ["frame, 1 pinion", "mixed 30 %, frame"])
def test_hand_statics_hold_on_the_flexible_default(name):
    """The default track (flexible: rails, sleepers, ballast, the rack on its fasteners)
    carries the same statics: measured within 4e-4 (loads) and 1.4e-3 (transfer), as on
    the lumped track."""
    flexible = default_case()
    assert flexible.track.model == "flexible"
    changes = CONFIGS[name]
    case = flexible.replace("vehicle", **changes) if changes else flexible
    _assert_statics(case, 0.25, *_simulated_statics(case, 0.25))


@pytest.mark.slow
@pytest.mark.parametrize("name, grade", [("axle, leading", 0.25), ("mixed 30 %, frame", 0.25),
                                         ("adhesion, 4 driven", 0.2)])
def test_smooth_track_run_keeps_the_hand_statics(name, grade):
    """Means of a time-domain run on smooth track (after settling) against the hand statics."""
    case = _case(name)
    res = simulate(case, K_MESH, grade=grade, speed=SPEED, duration=0.4, settling_time=0.2,
                   irregularity=False, progress=False)
    _assert_statics(case, grade, *_mean_channels(res.histories.mean("time")))


def test_adhesion_only_drive_holds_the_speed_on_rough_track():
    """No pinion: the wheel drives' speed controller keeps the mean speed error near zero and
    the wheels carry the grade force (mean creep forces against the hand statics, 1 %)."""
    case = _case("adhesion, 4 driven")
    res = simulate(case, K_MESH, grade=0.1, speed=SPEED, duration=1.0, settling_time=0.2,
                   progress=False)
    assert "mesh_force" not in res.histories and "pinion" not in res.histories.dims
    speed_error = res.summary.loc["speed_deviation_m_per_s"]
    assert abs(speed_error["mean"]) < 2e-4 * SPEED  # measured 3.9e-5
    _, loads, longitudinal = _mean_channels(res.histories.mean("time"))
    hand = drive_statics(case, 0.1)
    assert sum(longitudinal) == pytest.approx(hand.tractive_force, rel=5.7e-3)  # 1.1e-3


def test_adhesion_only_speed_gains_give_the_closed_loop_target():
    """Adhesion only: the driven wheels hold the speed; the vehicle's rigid longitudinal mode
    (mass m + 4 J_w / R^2, n_d wheelsets in parallel) on k_w, c_w is the case's bandwidth
    and damping ratio (0.5 Hz, 1), as the pinion drives' loop (rackdyn.rom.vehicle.traction)."""
    from rackdyn.rom.vehicle.bodies import build_vehicle
    from rackdyn.rom.vehicle.drive import wheel_speed_gains

    for name, n_d in (("adhesion, 4 driven", 4), ("adhesion, 2 leading driven", 2)):
        case = _case(name)
        veh = build_vehicle(case)
        k_w, c_w = wheel_speed_gains(case, veh)
        v = case.vehicle
        m_eq = 28973.0 + 4 * v.wheelset_pitch_inertia / v.wheel_radius**2
        omega = math.sqrt(n_d * k_w / m_eq)
        assert omega / (2 * math.pi) == pytest.approx(0.5, rel=1e-14)
        assert n_d * c_w / (2 * m_eq * omega) == pytest.approx(1.0, rel=1e-14)
    assert wheel_speed_gains(CASE, build_vehicle(CASE)) == (0.0, 0.0)  # a pinion holds it


def test_default_case_is_rack_only_with_one_pinion_on_the_bogie_frame():
    v = CASE.vehicle
    assert (v.traction_mode, v.pinion_mounting, v.pinions_per_bogie) == ("rack", "bogie", 1)
    assert v.adhesion_share == 0.0
    sys_ = build_system(CASE, 0.1, SPEED, K_MESH)
    assert sys_.controller.tangential_force == pytest.approx(
        drive_statics(CASE, 0.1).tractive_force / 2)
    assert wheel_drive_torques(CASE, sys_.vehicle, 0.1) == []


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("grade, acceleration", [(0.05, 0.0), (0.25, 0.0), (0.15, -0.4)])
def test_the_split_of_the_transfer_adds_up_for_every_drive(name, grade, acceleration):
    """The parts of the axle load transfer are computed apart from the wheelset loads (which
    the model's statics check above): in every configuration, at constant speed and braking,
    they add up to the transfer of each bogie, and a cause the drive does not have
    contributes nothing."""
    case = _case(name)
    hand = drive_statics(case, grade, acceleration=acceleration)
    assert set(hand.transfer_parts) == set(TRANSFER_PARTS)
    for bogie in (0, 1):
        total = sum(v[bogie] for v in hand.transfer_parts.values())
        assert total == pytest.approx(hand.transfer[bogie], rel=1e-12, abs=1e-9)
    v = case.vehicle
    frame = v.pinion_mounting == "bogie" and v.traction_mode != "adhesion"
    axle = v.pinion_mounting == "axle" and v.traction_mode != "adhesion"
    zero = {"rack_tangential": not frame, "axle_pinion_drive": not axle,
            "axle_pinion_load": not axle or v.pinions_per_bogie == 2,
            "separating_offset": not frame or v.pinion_offset == 0.0,
            "wheel_drive": v.traction_mode == "rack",
            "pinion_inertia": acceleration == 0.0 or v.traction_mode == "adhesion"}
    for part, is_zero in zero.items():
        assert (hand.transfer_parts[part][0] == 0.0) == is_zero, part


def test_whole_vehicle_balances_of_the_hand_statics():
    """Independent balances: all wheelset loads plus the pinions' separating forces carry
    m g cos(theta); pinion and wheel forces together carry m g sin(theta) + W."""
    for name in CONFIGS:
        case = _case(name)
        st = drive_statics(case, 0.2)
        n_p = 2 * case.vehicle.pinions_per_bogie
        lift = n_p * st.pinion_tangential_force * math.tan(math.radians(14.0))
        weight = 28973.0 * GRAVITY * math.cos(math.atan(0.2))
        assert sum(st.wheelset_loads) + lift == pytest.approx(weight, rel=1e-12)
        pull = n_p * st.pinion_tangential_force + sum(st.wheelset_longitudinal_force)
        assert pull == pytest.approx(st.tractive_force, rel=1e-12)


def test_axle_mounted_pinion_is_unsprung_and_its_mesh_follows_the_wheelset():
    frame = build_system(CASE, 0.1, SPEED, K_MESH)
    axle = build_system(CASE.replace("vehicle", pinion_mounting="axle"), 0.1, SPEED, K_MESH)
    m_p = CASE.vehicle.pinion_mass
    assert axle.vehicle.body_mass[3] == pytest.approx(896.0 + m_p)  # leading wheelset
    assert axle.vehicle.body_mass[1] == pytest.approx(2543.0 - m_p)
    assert axle.vehicle.total_mass == pytest.approx(frame.vehicle.total_mass)
    for sys_, carrier, other in ((frame, 1, 3), (axle, 3, 1)):
        md = sys_.kinematics[: sys_.n, sys_.layout.MD.start]  # transmission error row
        sa = math.sin(sys_.vehicle.pinions[0].pressure_angle)
        assert md[sys_.vehicle.dof(carrier, "z")] == pytest.approx(-sa)
        assert md[sys_.vehicle.dof(other, "z")] == 0.0


def test_mixed_drive_puts_its_share_on_the_wheel_torques():
    case = _case("mixed 30 %, frame")
    sys_ = build_system(case, 0.15, SPEED, K_MESH)
    st = drive_statics(case, 0.15)
    torques = wheel_drive_torques(case, sys_.vehicle, 0.15)
    assert [ws for ws, _, _ in torques] == [3, 4, 5, 6]
    r_w = case.vehicle.wheel_radius
    assert sum(t for _, _, t in torques) / r_w == pytest.approx(0.3 * st.tractive_force)
    assert 2 * sys_.controller.tangential_force == pytest.approx(0.7 * st.tractive_force)


def test_adhesion_demand_averages_to_tan_theta_plus_w_and_bounds_the_limit():
    """Adhesion only: sum X / sum N = (m g sin + w m g cos) / (m g cos) = tan(theta) + w, so
    the least-loaded wheelset reaches mu first: the limit lies below tan(theta) = mu - w, and
    at the limit its demand equals mu."""
    case = CASE.replace("vehicle", traction_mode="adhesion")
    mu, w = case.track.friction_coefficient, case.vehicle.running_resistance * 1e-3
    st = drive_statics(case, 0.1)
    assert sum(st.wheelset_longitudinal_force) / sum(st.wheelset_loads) == pytest.approx(
        0.1 + w, rel=1e-12)
    limit = adhesion_limit_grade(case)
    assert 0.8 * (mu - w) < limit < mu - w
    assert drive_statics(case, limit).adhesion_utilisation == pytest.approx(1.0, abs=1e-9)
    check_adhesion(case, 0.99 * limit)
    with pytest.raises(ValueError, match=r"traction_mode='adhesion'.*mu = 0.3.*up to "
                                         rf"{1e3 * limit:.1f} permille"):
        check_adhesion(case, 1.01 * limit)


def test_creep_forces_carry_the_wheel_torque_close_to_the_adhesion_limit():
    """At 97 % of the grade limit the saturated creep forces still deliver the demanded
    traction: the model's statics equal the hand statics; the model's wheels use 0.9-1 mu."""
    case = CASE.replace("vehicle", traction_mode="mixed", adhesion_share=0.5,
                        driven_wheelsets_per_bogie=1, pinion_mounting="axle")
    grade = 0.97 * adhesion_limit_grade(case)
    hand = drive_statics(case, grade)
    assert 0.9 < hand.adhesion_utilisation < 1.0
    _assert_statics(case, grade, *_simulated_statics(case, grade))


@pytest.mark.slow
def test_configuration_table_puts_the_study_beside_each_configuration():
    table = configuration_table(CASE, K_MESH, {50.0: 6e3, 250.0: 27e3},
                                grades_permille=(50.0,))
    row = table.loc[("rack, 1 pinion/bogie, frame", 50.0)]
    assert row.mesh_force_mean_model_kN == pytest.approx(row.mesh_force_mean_hand_kN, rel=5e-3)
    assert row.ratio_to_study == pytest.approx(row.mesh_force_mean_hand_kN / 6.0)
    mixed = table.loc[("mixed 25 % adhesion, 1 pinion/bogie, frame", 50.0)]
    assert mixed.mesh_force_mean_hand_kN == pytest.approx(0.75 * row.mesh_force_mean_hand_kN)
    assert mixed.adhesion_use_model_X_over_mu_N == pytest.approx(
        mixed.adhesion_use_X_over_mu_N, rel=3.3e-4)  # measured 6.5e-5
    adhesion = table.loc[("adhesion only (4 driven wheelsets)", 50.0)]
    assert math.isnan(adhesion.mesh_force_mean_model_kN) and not adhesion.refused
    assert adhesion.axle_load_transfer_front_bogie_model_kN == pytest.approx(
        adhesion.axle_load_transfer_front_bogie_hand_kN, rel=5e-3)


def test_mixed_drive_above_its_adhesion_limit_is_refused_by_the_system():
    case = CASE.replace("vehicle", traction_mode="mixed", adhesion_share=0.5,
                        driven_wheelsets_per_bogie=1, pinion_mounting="axle")
    with pytest.raises(ValueError, match="adhesion_share=0.5"):
        build_system(case, 0.25, SPEED, K_MESH)


def test_adhesion_mode_above_its_grade_limit_exits_2_from_the_cli(tmp_path):
    (tmp_path / "c.toml").write_text('[vehicle]\ntraction_mode = "adhesion"\n')
    proc = subprocess.run(
        [sys.executable, "-m", "rackdyn.app.cli", "simulate", "--case", "c.toml",
         "--grade", "300", "--stiffness", "iso", "--out", "d"],
        cwd=tmp_path, capture_output=True, text=True, check=False)
    assert proc.returncode == 2, proc.stderr
    assert "traction_mode='adhesion'" in proc.stderr and "permille" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("text, key", [
    ('traction_mode = "mixed"\nadhesion_share = 1.5', "adhesion_share"),
    ('traction_mode = "mixed"\nadhesion_share = 0.0', "adhesion_share"),
    ("adhesion_share = 0.2", "adhesion_share"),
    ("pinion_offset_m = 1.2", "pinion_offset_m"),
    ("pinions_per_bogie = 2\npinion_offset_m = 0.6", "pinion_offset_m"),
    ('pinion_mounting = "axle"\npinion_mass_kg = 3000', "pinion_mass_kg"),
    ('traction_mode = "cog"', "traction_mode"),
    ('pinion_axle = "middle"', "pinion_axle"),
    ("driven_wheelsets_per_bogie = 3", "driven_wheelsets_per_bogie"),
    ("traction_rod_height_m = -0.2", "traction_rod_height_m"),
])
def test_bad_drive_keys_are_refused_naming_the_key(text, key):
    import tomllib

    with pytest.raises(CaseError, match=key):
        parse_case(tomllib.loads("[vehicle]\n" + text))


def test_indices_of_an_axle_mounted_drive_use_its_hand_statics():
    from rackdyn.rom.analysis.indices import simulation_indices

    case = _case("axle, leading")
    res = simulate(case, K_MESH, grade=0.1, speed=SPEED, duration=0.2, settling_time=0.1,
                   irregularity=False, progress=False)
    rows = {q: v for q, v, _ in simulation_indices(res.histories, case, 0.1, SPEED)}
    hand = drive_statics(case, 0.1).transfer
    assert rows["axle_load_transfer_bogie_1_hand"] == pytest.approx(hand[0])
    assert rows["axle_load_transfer_bogie_1"] == pytest.approx(hand[0], rel=3.3e-4)  # 6.7e-5
    # its split by cause adds up to the hand transfer; the axle pinion's drive reaction and
    # its weight on the leading wheelset take the place of the frame pinion's moments
    split = {k: rows[f"axle_load_transfer_{k}"] for k in TRANSFER_PARTS}
    assert sum(split.values()) == pytest.approx(hand[0], rel=1e-12)
    assert split["rack_tangential"] == 0.0 and split["separating_offset"] == 0.0
    assert split["axle_pinion_drive"] < 0.0 and split["axle_pinion_load"] != 0.0


def test_static_channels_on_the_flexible_track_hold_the_hand_statics():
    # the flexible kernel appends its track channels to the vehicle's; the statics are the
    # same hand statics (the track carries the loads, it does not change them)
    case = default_case().replace("track", model="flexible").replace("operation",
                                                                     time_step=6e-5)
    values = static_channels(case, K_MESH, 0.25, SPEED)
    assert "rail_deflection" in values and "rack_fastener_vertical_force" in values
    assert values["mesh_force"].attrs["units"] == "N"
    _assert_statics(case, 0.25, *_mean_channels(values))
