"""Hand statics of descent and braking (rackdyn.rom.vehicle.drive.drive_statics with direction
and acceleration) against the model's static equilibrium under the same loads.

The model's side: the coupled system of the climb (rackdyn.rom.dynamics.system) with its
constant forces changed to those of the mode -- the running resistance against the motion,
d'Alembert's -m a_x on every body, -J a_x / r on every pinion, -J_w a_x / R on every wheelset
spin, the mixed drive's wheel torques scaled to the new tractive force -- solved by Newton on
the full nonlinear kernel (Hertz contact, Kalker creep, the mesh). Independent of the free
bodies of the hand statics. Within 0.5 % as the climbing statics (tests/test_drive.py)."""

import dataclasses
import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.channels import static_dataset
from rackdyn.rom.dynamics.equilibrium import static_equilibrium
from rackdyn.rom.dynamics.system import BatchKernel, build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.vehicle import bodies as vh
from rackdyn.rom.vehicle.drive import drive_statics, wheel_drive_torques
from rackdyn.rom.vehicle.traction import running_resistance

# The lumped track: the vehicle's statics do not depend on the track model (the flexible
# default carries the same loads, tests/test_drive.py checks it), and this equilibrium
# solves the lumped system directly.
CASE = default_case().replace("track", model="lumped").replace("operation", time_step=1e-4)
K_MESH = 8e8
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
}
# (travel direction, along-track acceleration a_x [m/s^2]): a steady descent, a descent
# stop at 1.5 m/s^2, a climbing stop at 0.4 m/s^2 (still on the working flank)
MODES = {"descent": (-1, 0.0), "descent stop": (-1, 1.5), "climb stop": (1, -0.4)}


def _case(name):
    return CASE.replace("vehicle", **CONFIGS[name]) if CONFIGS[name] else CASE


def model_statics(case, grade, direction, a_x):
    """Output channels of the model's static equilibrium under the mode's loads."""
    sys_ = build_system(case, grade, 30 / 3.6, K_MESH)
    veh, f0 = sys_.vehicle, sys_.constant_force.copy()
    w = running_resistance(case, veh.total_mass, grade)
    for ws in vh.WHEELSETS:  # the system applies -W/4 (uphill travel); the mode -d W/4
        f0[veh.dof(ws, "x")] += (1 - direction) * w / 4
        f0[veh.dof(ws, "pitch")] -= case.vehicle.wheelset_pitch_inertia * a_x / veh.wheel_radius
    for b in range(len(vh.BODY_NAMES)):
        f0[veh.dof(b, "x")] -= veh.body_mass[b] * a_x
    for j, pin in enumerate(veh.pinions):
        f0[veh.pinion_dof(j)] -= pin.inertia * a_x / pin.pitch_radius
    scale = (drive_statics(case, grade, direction=direction, acceleration=a_x).tractive_force
             / drive_statics(case, grade).tractive_force)
    for ws, bogie, torque in wheel_drive_torques(case, veh, grade):
        f0[veh.dof(ws, "pitch")] += torque * (scale - 1.0)
        f0[veh.dof(bogie, "pitch")] -= torque * (scale - 1.0)
    system = dataclasses.replace(sys_, constant_force=f0)
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    eq = static_equilibrium(system, k, system.constant_offset)
    out = np.empty((1, len(system.output_channels)))
    BatchKernel([system], k).outputs(eq.state[None].copy(), out)
    return static_dataset(out[0], system.output_channels)


def _sums(values, quantity):
    """Per wheelset (front to rear), both sides added [N]."""
    return values[quantity].sum("side").values


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("grade", [pytest.param(0.05, marks=pytest.mark.slow), 0.25])
def test_braking_statics_match_the_models_equilibrium(name, mode, grade):
    """Mean mesh force, wheelset loads, axle load transfer and creep forces (measured: 1e-12,
    1.5e-3, 2.5e-3 and 1e-17 of the tractive force; 1.5 N on the smallest transfers)."""
    case = _case(name)
    direction, a_x = MODES[mode]
    hand = drive_statics(case, grade, direction=direction, acceleration=a_x)
    if hand.adhesion_utilisation > 0.95:  # the wheels would slide: no equilibrium exists
        assert (name, mode, grade) == ("mixed 40 %, axle, leading driven", "descent stop", 0.25)
        return
    values = model_statics(case, grade, direction, a_x)
    mesh = float(values["mesh_force"].mean())
    loads = _sums(values, "wheel_vertical_force")
    assert mesh == pytest.approx(hand.mesh_force, rel=2e-11)  # measured 3.9e-12
    np.testing.assert_allclose(loads, hand.wheelset_loads, rtol=5e-3)
    transfer = [loads[0] - loads[1], loads[2] - loads[3]]
    np.testing.assert_allclose(transfer, hand.transfer, rtol=5e-3, atol=5.0)
    np.testing.assert_allclose(_sums(values, "wheel_longitudinal_force"),
                               hand.wheelset_longitudinal_force, rtol=1e-9,
                               atol=1e-9 * hand.tractive_force)


@pytest.mark.parametrize("mode", list(MODES))
def test_whole_vehicle_balances_of_the_braking_statics(mode):
    """All wheel loads plus the pinions' separating forces carry m g cos(theta); pinion and
    wheel forces carry m (g sin(theta) + a_x) + d W."""
    direction, a_x = MODES[mode]
    for name in CONFIGS:
        case = _case(name)
        st = drive_statics(case, 0.2, direction=direction, acceleration=a_x)
        n_p = 2 * case.vehicle.pinions_per_bogie
        lift = n_p * abs(st.pinion_tangential_force) * math.tan(math.radians(14.0))
        th = math.atan(0.2)
        assert sum(st.wheelset_loads) + lift == pytest.approx(
            28973.0 * 9.81 * math.cos(th), rel=1e-12)
        pull = n_p * st.pinion_tangential_force + sum(st.wheelset_longitudinal_force)
        w = 2e-3 * 28973.0 * 9.81 * math.cos(th)
        assert pull == pytest.approx(28973.0 * (9.81 * math.sin(th) + a_x) + direction * w,
                                     rel=1e-12)


def test_a_reverse_flank_stop_lifts_the_pinion_too():
    """Braking a climb harder than gravity: F_t < 0, and the separating force |F_t| tan(alpha)
    still lifts (both lines of action point up)."""
    st = drive_statics(CASE, 0.05, direction=1, acceleration=-1.5)
    assert st.pinion_tangential_force < 0.0
    level = drive_statics(CASE, 0.05, direction=0)
    lift = 2 * abs(st.pinion_tangential_force) * math.tan(math.radians(14.0))
    assert sum(level.wheelset_loads) - sum(st.wheelset_loads) == pytest.approx(
        lift - 2 * level.pinion_tangential_force * math.tan(math.radians(14.0)), rel=1e-9)


def test_bad_direction_is_refused():
    with pytest.raises(ValueError, match="direction=2"):
        drive_statics(CASE, 0.1, direction=2)
