"""Static balance on the grade (docs/theory/indices.md) and the linearisation.

Hand statics, written independently of the model's matrices: the car body on two bogies with
its longitudinal force at the secondary/traction-rod height h_s; each bogie with the rack
force F_t (forward) and F_t tan(alpha) (up, the separating force) at the rack pitch line
h_r, gravity at its centre of gravity, the primary forces at the axle height R; each wheelset
carries its weight. Moments about the bogie centre at axle height give the load transfer
between its leading and trailing wheelset.
"""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.equilibrium import linearise, spin_dofs, static_equilibrium
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.vehicle.drive import drive_statics

CASE = default_case()
G = 9.81
K_FAST = tabulate_stiffness(StiffnessTable.constant(1e9))


def solve(grade, case=CASE, speed=30 / 3.6):
    sys = build_system(case, grade, speed, 1e9)
    e = np.zeros(sys.layout.ne)
    e[-len(sys.pinion_x):] = sys.pinion_x
    off = sys.constant_offset + e @ sys.excitation_matrix
    return sys, static_equilibrium(sys, K_FAST, off)


def hand_wheelset_loads(grade):
    """Wheelset loads (front to rear) of the hand statics (free bodies in the docstring of
    rackdyn.rom.vehicle.drive.drive_statics), pinion force, vehicle mass."""
    v = CASE.vehicle
    m = v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass
    th = math.atan(grade)
    ft = (m * G * math.sin(th) + 2e-3 * m * G * math.cos(th)) / 2
    return np.array(drive_statics(CASE, grade).wheelset_loads), ft, m


def test_traction_rod_and_secondary_springs_share_one_height():
    v = CASE.vehicle
    assert v.traction_rod_height == v.secondary_suspension_height  # assumed by the hand statics


@pytest.mark.parametrize("permille, grade_kn", [(50, 14.2), (250, 68.9)])
def test_pinions_carry_grade_force_plus_running_resistance(permille, grade_kn):
    sys, eq = solve(permille / 1000)
    lay = sys.layout
    tangential = eq.state[lay.FM].sum() * math.cos(math.radians(14.0))
    theta = math.atan(permille / 1000)
    resistance = 2e-3 * 28973 * G * math.cos(theta)
    assert tangential == pytest.approx(grade_kn * 1e3 + resistance, rel=0.01)
    assert tangential == pytest.approx(28973 * G * math.sin(theta) + resistance, rel=3e-12)


@pytest.mark.parametrize("grade", [0.05, 0.25])
def test_wheel_loads_and_mesh_separating_force_carry_the_normal_weight(grade):
    sys, eq = solve(grade)
    lay = sys.layout
    weight = 28973 * G * math.cos(math.atan(grade))
    lift = eq.state[lay.FM].sum() * math.sin(math.radians(14.0))
    assert eq.state[lay.NF].sum() + lift == pytest.approx(weight, rel=7e-8)  # 1.4e-8
    # the wheels alone carry less: the rack pushes the pinions up along the line of action
    assert eq.state[lay.NF].sum() == pytest.approx(weight - lift, rel=7e-8)  # 1.4e-8


@pytest.mark.parametrize("grade", [0.05, 0.25])
def test_leading_trailing_load_transfer_matches_hand_statics(grade):
    sys, eq = solve(grade)
    n = eq.state[sys.layout.NF]
    model = n[0::2] + n[1::2]
    hand, _, _ = hand_wheelset_loads(grade)
    np.testing.assert_allclose(model, hand, rtol=2.1e-3)  # measured 4.2e-4
    for d_model, d_hand in ((model[1] - model[0], hand[1] - hand[0]),
                            (model[3] - model[2], hand[3] - hand[2]),
                            (model[3] - model[0], hand[3] - hand[0])):
        assert d_model == pytest.approx(d_hand, rel=7.3e-3)  # measured 1.45e-3


def test_equilibrium_is_at_rest_and_symmetric():
    sys, eq = solve(0.1)
    lay = sys.layout
    assert eq.residual < 1e-12 * sys.contact.reference_load  # measured 1.9e-13
    v = eq.state[lay.V].copy()
    spins = spin_dofs(sys)
    assert np.abs(v[spins]).max() < 1.7e-4  # small steady spin perturbations (3.4e-5)
    v[spins] = 0.0
    assert not v.any()
    lateral = [sys.dof(f"{b}.y") for b in ("car_body", "bogie_1", "wheelset_1")]
    assert np.abs(eq.state[lay.X.start + np.array(lateral)]).max() < 1e-18  # 1.2e-19


def test_axle_mounted_pinions_also_balance():
    case = CASE.replace("vehicle", pinion_mounting="axle", pinions_per_bogie=2)
    sys, eq = solve(0.15, case)
    tangential = eq.state[sys.layout.FM].sum() * math.cos(math.radians(14.0))
    theta = math.atan(0.15)
    assert len(sys.vehicle.pinions) == 4
    assert tangential == pytest.approx(28973 * G * (math.sin(theta) + 2e-3 * math.cos(theta)),
                                       rel=1e-6)


def test_linearisation_reproduces_the_kernel():
    sys, eq = solve(0.1)
    mat = linearise(sys, K_FAST, eq)
    n = sys.n
    assert mat.shape == (2 * n + 16, 2 * n + 16)
    np.testing.assert_allclose(mat[:n, n : 2 * n], np.eye(n), atol=1e-6)  # q' = v
    # mass-weighted stiffness of a suspension DOF: car body bounce row
    i = sys.dof("car_body.z")
    assert -mat[n + i, i] * sys.mass[i] == pytest.approx(4 * 0.205e6, rel=1e-7)  # 1.9e-8
