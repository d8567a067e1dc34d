"""Tests of rackdyn.rom.vehicle.bodies: kinematics, masses, suspension assembly, gravity, layout
options."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.vehicle import bodies as vh

CASE = default_case()


def _rotation(angles):
    """Exact rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = angles
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def test_point_jacobian_is_the_small_rotation_limit():
    offset = np.array([1.3, -0.4, 0.7])
    q = np.array([1e-3, -2e-3, 3e-3, 2e-6, -3e-6, 1e-6])
    exact = q[:3] + _rotation(q[3:]) @ offset - offset
    # measured 2.7e-12
    np.testing.assert_allclose(vh.point_jacobian(offset) @ q, exact, rtol=0, atol=1.4e-11)


def test_sign_conventions_of_the_rotations():
    front_top_left = (1.0, 1.0, 1.0)
    t = vh.point_jacobian(front_top_left)
    assert t[2, 3] > 0  # roll lifts the left side
    assert t[2, 4] < 0  # pitch lowers the front (nose down)
    assert t[1, 5] > 0  # yaw turns the front to the left


@pytest.fixture(scope="module")
def veh():
    return vh.build_vehicle(CASE)


def test_masses_and_layout(veh):
    assert veh.total_mass == pytest.approx(28973.0)
    assert veh.n_dof == 42 + 2
    assert len(veh.dof_names) == veh.n_dof
    assert veh.dof_names[veh.dof(0, "pitch")] == "car_body.pitch"
    assert veh.mass[veh.dof(0, "pitch")] == pytest.approx(622420.0)
    assert veh.mass[veh.pinion_dof(1)] == pytest.approx(439.0)
    np.testing.assert_allclose(veh.wheelset_x, [6.1, 3.9, -3.9, -6.1])
    assert [c.name for c in veh.connections].count("traction_rod_1") == 1
    assert sum(c.name.startswith("primary") for c in veh.connections) == 8
    assert sum(c.name.startswith("secondary") for c in veh.connections) == 4


def test_suspension_stiffness_is_symmetric_with_only_the_expected_free_motions(veh):
    k = veh.stiffness
    np.testing.assert_allclose(k, k.T, atol=1e-6)
    eig = np.linalg.eigvalsh(k)
    assert eig.min() > -1e-12 * eig.max()
    # free motions: 6 of the whole vehicle, 4 wheelset spins (the axle boxes are on the
    # axle), 2 pinion rotations (the drive is added by rackdyn.rom.vehicle.traction), and per bogie
    # the
    # bogie with its wheelsets pitching about the line of its secondary springs (all its
    # car-body attachments lie on that line; the rails hold it in the coupled model)
    assert int(np.sum(eig < 1e-9 * eig.max())) == 6 + 4 + 2 + 2


def test_primary_vertical_springs_act_per_axle_box(veh):
    # lift wheelset 1 by 1 mm: force on it = 2 springs x k1z
    q = np.zeros(veh.n_dof)
    q[veh.dof(3, "z")] = 1e-3
    f = -veh.stiffness @ q
    assert f[veh.dof(3, "z")] == pytest.approx(-2 * 1.188e6 * 1e-3)
    assert f[veh.dof(1, "z")] == pytest.approx(2 * 1.188e6 * 1e-3)


def test_gravity_components_on_the_grade(veh):
    f = veh.gravity_force(0.25)
    theta = math.atan(0.25)
    assert f[0::6][:7].sum() == pytest.approx(-28973.0 * GRAVITY * math.sin(theta))
    assert f[2::6][:7].sum() == pytest.approx(-28973.0 * GRAVITY * math.cos(theta))


def test_pinion_options():
    bogie2 = vh.build_vehicle(CASE.replace("vehicle", pinions_per_bogie=2))
    np.testing.assert_allclose([p.x for p in bogie2.pinions], [5.55, 4.45, -4.45, -5.55])
    axle = vh.build_vehicle(CASE.replace("vehicle", pinion_mounting="axle"))
    assert [p.carrier for p in axle.pinions] == [3, 5]
    assert axle.pinions[0].centre_height == pytest.approx(CASE.vehicle.wheel_radius)


def _connection(model, name):
    return next(c for c in model.connections if c.name == name)


def test_secondary_and_traction_rod_heights_follow_the_case(veh):
    assert CASE.vehicle.secondary_suspension_height == 0.85  # the defaults (typical)
    assert CASE.vehicle.traction_rod_height == 0.85
    high = vh.build_vehicle(CASE.replace("vehicle", secondary_suspension_height=0.95,
                                         traction_rod_height=0.75))
    for name, dz in (("secondary_1_left", 0.10), ("traction_rod_1", -0.10)):
        # longitudinal row: u_x = x + pitch (h - z_cg) on each body, so the pitch columns
        # move by the height change
        old, new = _connection(veh, name).jacobian[0], _connection(high, name).jacobian[0]
        diff = new - old
        np.testing.assert_allclose(diff[veh.dof(0, "pitch")], dz, atol=1e-12)
        np.testing.assert_allclose(diff[veh.dof(1, "pitch")], -dz, atol=1e-12)
        diff[[veh.dof(0, "pitch"), veh.dof(1, "pitch")]] = 0.0
        np.testing.assert_allclose(diff, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "changes, word",
    [({"pinions_per_bogie": 0}, "pinions_per_bogie"),
     ({"pinion_mounting": "axle", "pinions_per_bogie": 3}, "pinion_mounting"),
     ({"bogie_centre_distance": 2.0}, "bogie_centre_distance")],
)
def test_bad_layouts_are_refused(changes, word):
    with pytest.raises(ValueError, match=word):
        vh.build_vehicle(CASE.replace("vehicle", **changes))


def test_roll_stiffness_and_damping_from_the_spring_positions(veh):
    """Rolling one body by phi about its centre of gravity (all others held) moves a spring
    point at lateral offset y and height z by (dy, dz) = (-(z - h) phi, y phi): the restoring
    moment is sum k_z y^2 + k_y (z - h)^2 over its springs. Bogie: four axle-box springs at
    +-1.6 m / 2, axle height 0.43 m, and two secondary springs at +-1.8 m / 2, 0.85 m, about
    its centre at 0.55 m; car body: four secondary springs about 1.83 m (the traction rods
    are longitudinal, at y = 0: no roll moment). The dampers sit at the same points."""
    v = CASE.vehicle
    h_b, h_c, r_w, h_s = 0.55, 1.83, 0.43, 0.85
    y_p, y_s = 1.6 / 2, 1.8 / 2
    for matrix, (pz, py, sz, sy) in (
            (veh.stiffness, (v.primary_vertical_stiffness, v.primary_lateral_stiffness,
                             v.secondary_vertical_stiffness, v.secondary_lateral_stiffness)),
            (veh.damping, (v.primary_vertical_damping, v.primary_lateral_damping,
                           v.secondary_vertical_damping, v.secondary_lateral_damping))):
        bogie = (4 * (pz * y_p**2 + py * (r_w - h_b) ** 2)
                 + 2 * (sz * y_s**2 + sy * (h_s - h_b) ** 2))
        car = 4 * (sz * y_s**2 + sy * (h_s - h_c) ** 2)
        for body, hand in ((1, bogie), (2, bogie), (0, car)):
            i = veh.dof(body, "roll")
            assert matrix[i, i] == pytest.approx(hand, rel=1e-13)
