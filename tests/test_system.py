"""Tests of rackdyn.rom.dynamics.system: layout, virtual-work consistency of the assembly, the batch
kernel."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.system import N_WHEELS, BatchKernel, Layout, build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

CASE = default_case()
SYS = build_system(CASE, 0.1, 30 / 3.6, 1e9)
K_CONST = tabulate_stiffness(StiffnessTable.constant(1e9))


def test_layout_keeps_the_integrated_blocks_adjacent():
    lay = Layout.of(76, 2)
    assert lay.V.stop == lay.FC.start  # Y = [q', F_c]
    assert lay.A.stop == lay.DFC.start  # [q'', F_c']
    assert lay.size == lay.QC.stop
    # wheels: compression, lateral, 3 creepages; pinions: DTE, rate, position, lift, its
    # rate; actuators: PI, feed-forward; 9 motion signals (a run of constant speed)
    assert lay.nq == 5 * N_WHEELS + 5 * 2 + 2 * 2 + 9
    # a run whose speed varies adds the creepages' slip and geometric parts
    assert Layout.of(76, 2, variable_speed=True).nq == lay.nq + 6 * N_WHEELS


def test_generalised_forces_are_the_transposed_kinematics():
    """Hertz and mesh forces do virtual work on their own compressions."""
    lay, n = SYS.layout, SYS.n
    z = SYS.force_matrix
    disp = SYS.kinematics[:n].T  # channel rows on q
    for w in range(N_WHEELS):
        np.testing.assert_allclose(z[lay.NF.start + w], -disp[lay.HZ.start + w])
    sa = math.sin(math.radians(14.0))
    for j in range(2):
        np.testing.assert_allclose(z[lay.FM.start + j], -disp[lay.MD.start + j])
        # the reverse flank: delta_r = -delta - 2 sin(alpha) dz - b_n (both flanks push up)
        np.testing.assert_allclose(z[lay.FR.start + j],
                                   disp[lay.MD.start + j] + 2 * sa * disp[lay.LZ.start + j])


def test_flange_force_acts_at_the_flange_angle_on_its_contact_point():
    """A unit flange force on wheel w (F_fl = s: the wheel's own flange, against its rail) is
    the normal force at the flange angle delta_f = 70 deg (the default) at the contact point
    (0, s b, -R) from the wheelset centre: on the wheelset -s laterally, +cot(delta_f)
    upwards, about x the moment r x F = (s b) F_z - (-R) F_y; on the rail the opposite
    (Newton's third law). Geometry by hand, not the model's kinematic rows: the conical
    tread's coupling of the Hertz row adds nothing sideways."""
    veh, lay = SYS.vehicle, SYS.layout
    z = SYS.force_matrix
    con = SYS.contact
    cot = 1.0 / math.tan(math.radians(70.0))
    from rackdyn.rom.dynamics.system import WHEELSETS
    from rackdyn.rom.track.lumped import TrackModel
    for w in range(N_WHEELS):
        s = 1.0 if w % 2 == 0 else -1.0
        ws = WHEELSETS[w // 2]
        col = s * z[lay.FL.start + w]  # F_fl = s: pushing the rail outwards (+s y)
        f_y, f_z = -s, cot  # on the wheel
        m_x = (s * con.half_contact_distance) * f_z - (-con.radius) * f_y
        assert col[veh.dof(ws, "y")] == pytest.approx(f_y, abs=1e-15)
        assert col[veh.dof(ws, "z")] == pytest.approx(f_z, abs=1e-15)
        assert col[veh.dof(ws, "roll")] == pytest.approx(m_x, abs=1e-15)
        rail_y = veh.n_dof + TrackModel.local(w, "rail.y")
        rail_z = veh.n_dof + TrackModel.local(w, "rail.z")
        assert col[rail_y] == pytest.approx(-f_y, abs=1e-15)
        assert col[rail_z] == pytest.approx(-f_z, abs=1e-15)
        others = np.delete(col, [veh.dof(ws, "y"), veh.dof(ws, "z"), veh.dof(ws, "roll"),
                                 rail_y, rail_z])
        assert np.all(others == 0.0)


def test_creep_columns_are_the_contact_point_velocity():
    lay, n = SYS.layout, SYS.n
    vel = SYS.kinematics[n:].T * SYS.speed
    z = SYS.force_matrix
    for w in range(N_WHEELS):
        cx = lay.CR.start + 3 * w
        np.testing.assert_allclose(z[lay.FC.start + 2 * w], vel[cx])
        # lateral: wheel gets F_y (with the roll arm R), the rail the reaction
        col = z[lay.FC.start + 2 * w + 1]
        assert col[SYS.dof(f"wheelset_{w // 2 + 1}.y")] == 1.0
        assert col[SYS.dof(f"wheelset_{w // 2 + 1}.roll")] == pytest.approx(0.43)
        side = ("left", "right")[w % 2]
        assert col[SYS.dof(f"rail_{w // 2 + 1}_{side}.y")] == -1.0


def test_mesh_kinematics_line_of_action():
    """A forward pinion-centre motion opens the mesh; pinion rotation closes it."""
    lay, n = SYS.layout, SYS.n
    row = SYS.kinematics[:n, lay.MD.start]
    a = math.radians(14.0)
    r = SYS.vehicle.pinions[0].pitch_radius
    assert row[SYS.dof("pinion_1.rotation")] == pytest.approx(r * math.cos(a))
    assert row[SYS.dof("bogie_1.x")] == pytest.approx(-math.cos(a))
    assert row[SYS.dof("bogie_1.z")] == pytest.approx(-math.sin(a))
    # pinion centre 0.15 m below the bogie centre of gravity: pitch moves it backwards
    assert row[SYS.dof("bogie_1.pitch")] == pytest.approx(-math.cos(a) * (0.05 + r - 0.55))


def test_batch_rows_are_independent_and_identical():
    lay = SYS.layout
    rng = np.random.default_rng(1)
    row = np.zeros(lay.size)
    row[: 2 * SYS.n] = 1e-5 * rng.standard_normal(2 * SYS.n)
    row[lay.X.start + SYS.dof("rail_1_left.z")] = 5e-5
    off = SYS.smooth_offset()[None, :]
    single = BatchKernel([SYS], K_CONST)
    one = row[None, :].copy()
    single.evaluate(one, off)
    other = build_system(CASE, 0.2, 20 / 3.6, 1e9)
    pair = BatchKernel([SYS, other], K_CONST)
    two = np.vstack([row, row])
    pair.evaluate(two, np.vstack([off, other.smooth_offset()[None, :]]))
    np.testing.assert_allclose(two[0], one[0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(two[1, lay.A], one[0, lay.A])


def test_copies_of_a_kernel_are_the_stacked_kernel_row_for_row():
    """``BatchKernel.copies`` (the statics' Jacobian rows) against the kernel of the same
    system stacked ``count`` times, which it replaces: the same forces, outputs and offsets
    bit for bit on rows of different states."""
    lay = SYS.layout
    rng = np.random.default_rng(7)
    block = np.zeros((5, lay.size))
    block[:, : 2 * SYS.n] = 1e-5 * rng.standard_normal((5, 2 * SYS.n))
    block[:, lay.X.start + SYS.dof("rail_1_left.z")] = 5e-5
    off = np.broadcast_to(SYS.smooth_offset(), (5, lay.nq))
    stacked = BatchKernel([SYS] * 5, K_CONST)
    copies = BatchKernel([SYS], K_CONST).copies(5)
    assert copies.batch == 5 and len(copies.systems) == 5
    a, b = block.copy(), block.copy()
    stacked.evaluate(a, off)
    copies.evaluate(b, off)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[0, lay.A], a[1, lay.A])  # the rows differ
    n_out = stacked.output_matrix.shape[-1]
    out_a, out_b = np.empty((5, n_out)), np.empty((5, n_out))
    stacked.outputs(a, out_a)
    copies.outputs(b, out_b)
    assert np.array_equal(out_a, out_b)
    e = rng.standard_normal((5, stacked.excitation_matrix.shape[1]))
    assert np.array_equal(stacked.offsets(e), copies.offsets(e))
    with pytest.raises(ValueError, match="one row"):
        stacked.copies(2)
    with pytest.raises(ValueError, match="count"):
        BatchKernel([SYS], K_CONST).copies(0)


def test_kernel_rejects_a_wrong_state_shape():
    k = BatchKernel([SYS], K_CONST)
    with pytest.raises(ValueError, match="state has shape"):
        k.evaluate(np.zeros((2, SYS.layout.size)), np.zeros((2, SYS.layout.nq)))


def test_bad_operating_point_is_refused():
    with pytest.raises(ValueError, match="grade"):
        build_system(CASE, 100.0, 8.0, 1e9)
    with pytest.raises(ValueError, match="speed"):
        build_system(CASE, 0.1, -1.0, 1e9)


def test_car_body_accelerations_are_taken_at_the_floor_height():
    assert CASE.vehicle.floor_height == 1.10  # the default (typical)
    high = build_system(CASE.replace("vehicle", floor_height=1.60), 0.1, 30 / 3.6, 1e9)
    pitch = SYS.layout.A.start + SYS.vehicle.dof(0, "pitch")
    name = "car_body_acceleration_longitudinal_front_m_per_s2"
    for sys, h in ((SYS, 1.10), (high, 1.60)):
        row = sys.output_matrix[:, sys.output_names.index(name)]
        # u_x = x + pitch (h - z_cg) at the floor point
        assert row[pitch] == pytest.approx(h - CASE.vehicle.car_body_cg_height)
    vertical = "car_body_acceleration_vertical_front_m_per_s2"
    np.testing.assert_array_equal(high.output_matrix[:, high.output_names.index(vertical)],
                                  SYS.output_matrix[:, SYS.output_names.index(vertical)])


def test_output_channels_have_dims_and_units():
    """Every output is a channel of a variable of channels.VARIABLES, its coordinates one per
    dimension; the flat name (the files' column) is the variable, coordinates and unit."""
    from rackdyn.rom.dynamics.channels import VARIABLES, histories_dataset

    chans = SYS.output_channels
    assert all(len(c.coords) == len(VARIABLES[c.variable].dims) for c in chans)
    by = {(c.variable, c.coords): c.name for c in chans}
    assert by[("wheel_vertical_force", (4, "right"))] == "wheel_vertical_force_4_right_N"
    assert by[("car_body_acceleration", ("lateral", "centre"))] == \
        "car_body_acceleration_lateral_centre_m_per_s2"
    assert by[("pinion_torque", (1,))] == "pinion_torque_1_N_m"
    assert by[("mesh_stiffness", (2,))] == "mesh_stiffness_2_N_per_m"
    assert by[("pinion_angular_acceleration", (1,))] == \
        "pinion_angular_acceleration_1_rad_per_s2"
    assert by[("speed_deviation", ())] == "speed_deviation_m_per_s"
    # the channels fill their variables' grids: 2 pinions x 10, 8 wheels x 6, 4 wheelsets x 2
    # (lateral displacement and yaw), 9, 2 x 2, 2 primary suspensions, 5 scalars
    # (speed and position deviation, the reference's three)
    ds = histories_dataset(np.zeros(3), np.zeros((len(chans), 3)), chans)
    assert dict(ds.sizes) == {"time": 3, "pinion": 2, "wheelset": 4, "side": 2,
                              "direction": 3, "position": 3, "bogie": 2}
    assert len(chans) == 2 * 10 + 8 * 6 + 4 * 2 + 9 + 2 * 2 + 2 + 5
    names = SYS.output_names
    for name in ("mesh_force_1_N", "pinion_angular_acceleration_2_rad_per_s2",
                 "wheel_vertical_force_4_right_N", "wheel_lateral_force_1_left_N",
                 "car_body_acceleration_vertical_front_m_per_s2",
                 "car_body_acceleration_lateral_centre_m_per_s2",
                 "car_body_acceleration_longitudinal_rear_m_per_s2"):
        assert name in names
    assert len(set(names)) == len(names)
