"""Hand statics of descent and braking (rackdyn.rom.vehicle.drive.drive_statics with direction
and acceleration) against the time loop's static equilibrium of the same mode.

The model's side: the coupled system of the case's mode (rackdyn.rom.dynamics.system, built
for ``[braking] mode`` and event: the running resistance against the motion, d'Alembert's
forces of the reference's acceleration a_x on every body, pinion, motor and wheelset spin,
the drives' and driven wheels' feed-forward, rackdyn.rom.vehicle.actuators) at the quasi-static
acceleration a_x (CoupledSystem.smooth_offset), solved by Newton on the full nonlinear kernel
(Hertz contact, Kalker creep, both flanks of the mesh). Independent of the free bodies of the
hand statics. Within 0.5 % as the climbing statics (tests/test_drive.py)."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.channels import static_dataset
from rackdyn.rom.dynamics.equilibrium import static_equilibrium
from rackdyn.rom.dynamics.system import BatchKernel, build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.vehicle.drive import drive_statics

# The lumped track: the vehicle's statics do not depend on the track model (the flexible
# default carries the same loads, tests/test_drive.py checks it), and this equilibrium
# solves the lumped system directly.
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)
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
BRAKING = {"descent": {"mode": "descent"},
           "descent stop": {"mode": "descent", "event": "emergency_stop"},
           "climb stop": {"mode": "climb", "event": "service_stop"}}


def _case(name, mode="descent"):
    case = CASE.replace("vehicle", **CONFIGS[name]) if CONFIGS[name] else CASE
    return case.replace("braking", **BRAKING[mode])


def model_statics(case, grade, direction, a_x):
    """Output channels of the time loop's static equilibrium of the case's mode at the
    quasi-static acceleration a_x."""
    system = build_system(case, grade, 30 / 3.6, K_MESH)
    assert system.direction == direction
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    eq = static_equilibrium(system, k, system.smooth_offset(acceleration=a_x))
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
    case = _case(name, mode)
    direction, a_x = MODES[mode]
    hand = drive_statics(case, grade, direction=direction, acceleration=a_x)
    if hand.adhesion_utilisation > 0.95:  # the wheels would slide: no equilibrium exists
        assert (name, mode, grade) == ("mixed 40 %, axle, leading driven", "descent stop", 0.25)
        return
    values = model_statics(case, grade, direction, a_x)
    mesh = float(values["mesh_force"].mean())
    assert float(values["reverse_flank_force"].max()) == 0.0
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
