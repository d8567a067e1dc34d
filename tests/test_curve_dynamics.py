"""A constant-radius curve with cant in the dynamics (rackdyn.rom.dynamics.curve).

References outside this repository:

* the free body of the whole vehicle: the rails supply M (v^2 kappa - g phi), so the wheels'
  lateral forces on the rails sum to M (g phi - v^2 kappa) (0 at the equilibrium cant);
* a wheelset free to steer (soft primary yaw) rolls radially at the pure-rolling offset
  y0 = r0 b / (lambda R) outwards (Wickens, *Fundamentals of Rail Vehicle Dynamics*, 2003,
  ch. 6);
* a rigid two-axle bogie in linear creep (Boocock 1969, "Steady-state motion of railway
  vehicles on curved track", J. Mech. Eng. Sci. 11; Wickens 2003 ch. 6): both wheelsets at
  y = -(r0 / (lambda R)) (b + (f22 / f11) a^2 / b) with the angles of attack -+a / R;
* Heumann's friction-centre method for a rigid bogie with saturated creep (the quasi-static
  figures of rackdyn.rom.route.curving, written from Heumann's method, not from the model);
* the car body on its bogies: its centre off its track by the versine l_c^2 / (2 R) of the
  bogie centres.

Everything runs on the lumped track, whose statics are the vehicle's (the flexible track's
couple the same constant forces and offsets, rackdyn.rom.dynamics.flexible_coupling).
"""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.curve import TrackCurve
from rackdyn.rom.dynamics.equilibrium import static_equilibrium
from rackdyn.rom.dynamics.integrator import integrate
from rackdyn.rom.dynamics.kernel import BatchKernel
from rackdyn.rom.dynamics.layout import WHEEL_SIDE
from rackdyn.rom.dynamics.simulate import prepare, simulate_batch
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.route.curving import rigid_bogie_curving
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)
K_FAST = tabulate_stiffness(StiffnessTable.constant(1e9))
SPEED = 5.0  # m/s


def scaled(case=CASE, primary=1.0, secondary_longitudinal=1.0, conicity=None, flange=1.0):
    """The case with the primary springs (longitudinal and lateral: the primary yaw and the
    wheelset's lateral guidance), the secondary longitudinal springs (the bogie's yaw to the
    car body), the conicity and the flange stiffness changed."""
    v, t = case.vehicle, case.track
    case = case.replace(
        "vehicle", primary_longitudinal_stiffness=v.primary_longitudinal_stiffness * primary,
        primary_lateral_stiffness=v.primary_lateral_stiffness * primary,
        secondary_longitudinal_stiffness=v.secondary_longitudinal_stiffness
        * secondary_longitudinal)
    return case.replace("track", tread_conicity=t.tread_conicity if conicity is None
                        else conicity, flange_stiffness=t.flange_stiffness * flange)


def steady(case, curve, speed=SPEED):
    """System, static (steady-curving) equilibrium and its outputs by flat name."""
    sys = build_system(case, 0.0, speed, 1e9, curve=curve)
    eq = static_equilibrium(sys, K_FAST, sys.smooth_offset())
    out = dict(zip(sys.output_names, sys.output_matrix.T @ eq.state + sys.output_offset,
                   strict=True))
    return sys, eq, out


def balanced(radius, speed=SPEED):
    """Left curve of radius R at its equilibrium cant for the speed (g phi = v^2 / R)."""
    return TrackCurve(1.0 / radius, speed**2 / (radius * GRAVITY))


def wheels(out, variable):
    return np.array([[out[f"{variable}_{j}_{s}_N"] for s in ("left", "right")]
                     for j in range(1, 5)])


def rail_lateral_forces(sys, out):
    """The lateral forces of the wheels on the rails [N] (4, 2): the output
    wheel_lateral_force, which is the force the model applies (flange contact included)."""
    return wheels(out, "wheel_lateral_force")


def sys_out(sys, state):
    """The output channels of a state row."""
    return sys.output_matrix.T @ state + sys.output_offset


def chord_vector(veh, kappa):
    """q^c (n_dof,): the chord coordinates on every body's y and yaw, by hand: a body centred
    at x on the car body's chord sits -kappa x^2 / 2 off its own track, yawed -kappa x."""
    q_c = np.zeros(veh.n_dof)
    x = np.asarray(veh.body_x, float)
    y, yaw = -kappa * x * x / 2.0, -kappa * x
    for i in range(len(veh.body_mass)):
        q_c[veh.dof(i, "y")], q_c[veh.dof(i, "yaw")] = y[i], yaw[i]
    return q_c


# ----------------------------------------------------------------------------- straight


def test_straight_curve_is_bit_for_bit_the_straight_system_and_run():
    """TrackCurve(0, 0) builds the very system of no curve (every array equal bit for bit)
    and runs the same histories bit for bit (0.2 s on rough track)."""
    a = build_system(CASE, 0.1, 8.0, 1e9)
    b = build_system(CASE, 0.1, 8.0, 1e9, curve=TrackCurve(0.0, 0.0))
    for name in ("constant_force", "constant_offset", "kinematics", "force_matrix",
                 "excitation_matrix", "output_matrix"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    runs = [simulate_batch(CASE, 1e9, 0.1, 8.0, duration=0.2, settling_time=0.05,
                           progress=False, curve=c)[0] for c in (None, TrackCurve(0.0, 0.0))]
    assert np.array_equal(runs[0].histories.to_array().values,
                          runs[1].histories.to_array().values)


# ----------------------------------------------------------------------------- kernel


def test_compiled_kernel_takes_the_curve_terms_through_its_structures():
    """The compiled kernel (BatchKernel.evaluate: rackdyn.rom.dynamics.compiled) on one state
    with and without the curve: the creepage channels differ by the plain formulas
    xi_x: -d s b kappa, xi_y: 0, xi_sp: d kappa, and the accelerations of the car body, which
    sits at the chord's centre (no suspension deflection from the curve at x = 0 apart from
    its springs to the bogies), by the unbalanced acceleration g phi - v^2 kappa plus the
    secondary springs' K_s q^c / m (q^c of the bogies: -kappa l_c^2 / 2, -+kappa l_c)."""
    curve = TrackCurve(1.0 / 120.0, 0.04)
    speed = 8.0
    a = build_system(CASE, 0.1, speed, 1e9)
    b = build_system(CASE, 0.1, speed, 1e9, curve=curve)
    rows = []
    for sys in (a, b):
        state = np.zeros((1, sys.layout.size))
        state[0, sys.layout.X.start + sys.dof("wheelset_1.y")] = 2e-3
        kern = BatchKernel([sys], K_FAST)
        kern.evaluate(state, sys.smooth_offset()[None, :])
        rows.append(state[0])
    lay = a.layout
    qc = lay.QC.start + lay.CR.start
    diff = rows[1][qc: qc + 3 * 8] - rows[0][qc: qc + 3 * 8]
    kappa, bb = curve.curvature, a.contact.half_contact_distance
    expect = np.column_stack([-WHEEL_SIDE * bb * kappa, np.zeros(8), np.full(8, kappa)])
    assert np.allclose(diff.reshape(8, 3), expect, rtol=0, atol=1e-15)
    veh = a.vehicle
    q_c = chord_vector(veh, kappa)
    y_car = veh.dof(0, "y")
    acc = rows[1][lay.A.start + y_car] - rows[0][lay.A.start + y_car]
    a_u = GRAVITY * curve.cant - speed**2 * kappa
    plain = a_u + (veh.stiffness[y_car] @ q_c) / veh.mass[y_car]
    assert acc == pytest.approx(plain, rel=1e-12, abs=1e-12)
    # the car body's own term alone: its 4 secondary lateral springs see the bogie centres'
    # versine kappa l_c^2 / 2: the bogies on their own track pull the car body at its track
    # centre towards the curve's inside (+y for a left curve)
    k2 = CASE.vehicle.secondary_lateral_stiffness
    lc = veh.bogie_centre_half_distance
    assert plain - a_u == pytest.approx(4 * k2 * kappa * lc**2 / 2 / veh.mass[y_car],
                                        rel=1e-9)


def test_chord_coordinates_give_the_primary_deflections_of_a_curve():
    """D q^c over the vehicle's primary connections: the yaw deflection of a wheelset at +-a
    from its bogie is -+kappa a ... D(q - q^c) at q = 0 is -D q^c: the wheelset on its own
    tangent yawed by +-kappa a to the frame (Wickens' psi -+ a/R), and laterally off the frame's
    chord by the versine kappa a^2 / 2 (the primary lateral rows)."""
    kappa = 1.0 / 100.0
    veh = build_system(CASE, 0.0, 5.0, 1e9).vehicle
    q_c = chord_vector(veh, kappa)
    a = CASE.vehicle.bogie_wheelbase / 2.0
    lateral = []
    for con in veh.connections:
        if not con.name.startswith("primary_"):
            continue
        for r in range(con.jacobian.shape[0]):
            jac = con.jacobian[r]
            ws = 6 * (2 + int(con.name.split("_")[1]))  # wheelsets are bodies 3..6
            if abs(jac[ws + 1]) == 1.0:  # the lateral row, + on the wheelset
                lateral.append(jac[ws + 1] * (jac @ q_c))
    assert len(lateral) == 8
    assert np.allclose(lateral, -kappa * a * a / 2.0, rtol=1e-12)


# ----------------------------------------------------------------------------- balances


@pytest.mark.parametrize("radius, cant", [(150.0, 0.02), (300.0, 0.0), (120.0, 0.08)])
def test_free_body_sum_of_lateral_wheel_forces(radius, cant):
    """Steady curving under cant deficiency (and one cant excess): the wheels' lateral forces
    on the rails sum over all 8 wheels to M (g phi - v^2 kappa), M the vehicle's mass."""
    speed = 30 / 3.6
    curve = TrackCurve(1.0 / radius, cant)
    sys, eq, out = steady(CASE, curve, speed)
    total = rail_lateral_forces(sys, out).sum()
    expect = sys.vehicle.total_mass * (GRAVITY * cant - speed**2 / radius)
    assert abs(expect) > 1e3
    assert total == pytest.approx(expect, rel=5e-7)  # measured 1.05e-7 (300 m), 1.3e-13


def test_at_the_equilibrium_cant_the_lateral_wheel_forces_cancel():
    """At g phi = v^2 / R the unbalanced force is zero: the lateral forces of the 8 wheels
    cancel; what remains per wheelset are the creep steering forces, which its primary
    suspension balances (each wheelset's free body)."""
    sys, eq, out = steady(CASE, balanced(200.0, 30 / 3.6), 30 / 3.6)
    y = rail_lateral_forces(sys, out)
    per_wheelset = y.sum(axis=1)
    assert np.max(np.abs(per_wheelset)) > 1e3  # the steering forces are there
    assert abs(y.sum()) < 5e-8  # measured 9.4e-9 N beside 2.7-6.8 kN per wheelset
    # each wheelset's free body (no unbalanced force at the equilibrium cant): its sum Y on
    # the rails is what its primary suspension pushes it with, -K_s (q - q^c) on its y
    veh = sys.vehicle
    q = eq.state[sys.layout.X][: veh.n_dof]
    spring = -veh.stiffness @ (q - chord_vector(veh, 1.0 / 200.0))
    for j in range(4):
        assert per_wheelset[j] == pytest.approx(spring[sys.dof(f"wheelset_{j + 1}.y")],
                                                rel=6e-12)  # measured 1.2e-12


def test_car_body_sits_off_its_track_by_the_versine_of_the_bogie_centres():
    """At the equilibrium cant the car body's centre lies kappa l_c^2 / 2 (156 mm at 80 m) to
    the curve's inside of the track centre line relative to its bogies' centres."""
    radius = 80.0
    sys, eq, out = steady(CASE, balanced(radius))
    x = eq.state[sys.layout.X]
    y_car = x[sys.dof("car_body.y")]
    y_bogies = 0.5 * (x[sys.dof("bogie_1.y")] + x[sys.dof("bogie_2.y")])
    lc = sys.vehicle.bogie_centre_half_distance
    assert y_car - y_bogies == pytest.approx(lc**2 / (2 * radius), rel=1.5e-3)  # measured 3.1e-4


# ----------------------------------------------------------------------------- curving


def test_a_wheelset_free_to_steer_curves_radially_at_the_pure_rolling_offset():
    """Soft primary yaw (springs x 1e-4; secondary yaw x 1e-3) on R = 5000 m at the
    equilibrium cant: every wheelset runs radially (yaw to its tangent 0 against the rigid
    bogie's a/R = 0.22 mrad) at the pure-rolling offset y0 = r0 b / (lambda R) outwards
    (Wickens 2003 ch. 6)."""
    radius = 5000.0
    sys, eq, out = steady(scaled(primary=1e-4, secondary_longitudinal=1e-3), balanced(radius))
    con = sys.contact
    y0 = con.radius * con.half_contact_distance / (con.conicity * radius)
    y = np.array([out[f"wheelset_lateral_displacement_{j}_m"] for j in range(1, 5)])
    assert np.allclose(y, -y0, rtol=3e-3)  # measured 7.6e-4
    yaw = np.array([out[f"wheelset_yaw_{j}_rad"] for j in range(1, 5)])
    a = CASE.vehicle.bogie_wheelbase / 2
    assert np.max(np.abs(yaw)) < 0.008 * a / radius  # measured 1.77e-3 of a/R


def test_a_rigid_bogie_in_linear_creep_against_the_closed_form():
    """Stiff primary (x 100), soft secondary yaw (x 1e-3), R = 20 km at the equilibrium cant
    (creep linear): the angles of attack -+a / R and the offset
    y = -(r0 / (lambda R)) (b + (f22 / f11) a^2 / b) of both wheelsets (Boocock 1969;
    Wickens 2003 ch. 6)."""
    radius = 20000.0
    sys, eq, out = steady(scaled(primary=100.0, secondary_longitudinal=1e-3), balanced(radius))
    con, cr = sys.contact, sys.contact.creep
    a = CASE.vehicle.bogie_wheelbase / 2
    b = con.half_contact_distance
    y_form = -(con.radius / (con.conicity * radius)) * (b + cr.f22 / cr.f11 * a * a / b)
    y = np.array([out[f"wheelset_lateral_displacement_{j}_m"] for j in range(1, 5)])
    assert np.allclose(y, y_form, rtol=0.08)  # measured 4.2e-2 (trailing), 0.8e-2 (leading)
    yaw = np.array([out[f"wheelset_yaw_{j}_rad"] for j in range(1, 5)])
    assert np.allclose(yaw, np.array([-1, 1, -1, 1]) * a / radius, rtol=3e-3)  # measured 1.36e-3


@pytest.mark.parametrize("radius", [80.0, 150.0])
def test_rigid_bogie_in_a_tight_curve_against_heumann(radius):
    """Stiff primary (x 100), soft secondary yaw (x 1e-3), cylindrical treads (lambda = 0),
    stiff flanges (x 10), equilibrium cant (H = 0): the dynamic model's steady curving against
    Heumann's friction-centre solution (rackdyn.rom.route.curving, the mean wheel load): the
    leading wheelset's angle of attack and the leading outer flange force.

    Measured: angle of attack +2.7 % (80 m), +3.1 % (150 m); flange force -10.3 % (80 m),
    -11.3 % (150 m). Why the force is lower: Shen-Hedrick-Elkins saturate the resultant of
    Kalker's *linear* forces (f11 xi_x, f22 xi_y), whose direction leans towards the
    longitudinal by f22 / f11 = 0.89, where Heumann's Coulomb force opposes the sliding
    velocity itself; the wheel loads differ by the flange's vertical component and the load
    transfer of the creep forces (Heumann: equal loads)."""
    case = scaled(primary=100.0, secondary_longitudinal=1e-3, conicity=0.0, flange=10.0)
    sys, eq, out = steady(case, balanced(radius))
    q = wheels(out, "wheel_vertical_force")[:2].mean()
    con = sys.contact
    h = rigid_bogie_curving(radius, CASE.vehicle.bogie_wheelbase, con.half_contact_distance, q,
                            con.friction, con.flange_clearance)
    assert h.position == "chord position"
    aoa = -out["wheelset_yaw_1_rad"]  # the leading wheelset's front points outwards (right)
    assert aoa == pytest.approx(h.leading_angle_of_attack, rel=0.06)  # measured 3.1 %
    y1 = -out["flange_force_1_right_N"]  # the outer rail pushes the flange inwards (+y)
    assert y1 == pytest.approx(h.leading_flange_force, rel=0.2)  # measured 11.3 %
    assert y1 < h.leading_flange_force  # the direction of the saturated force (docstring)


def test_a_long_run_settles_at_the_steady_curving_equilibrium():
    """The time loop started from the straight-track equilibrium on a 150 m curve with cant
    deficiency (smooth track) settles, after 8 s (lightly damped lateral modes: at 3 s the
    wheelsets are still 20 um off), at the steady-curving equilibrium that the statics solve:
    the wheelsets' lateral offsets and yaws and the leading outer flange force."""
    speed = 30 / 3.6
    curve = TrackCurve(1.0 / 150.0, 0.03)
    prep = prepare(CASE, 1e9, [0.1], [speed], duration=8.0, settling_time=0.0,
                   irregularity=False, curve=curve)
    straight = prepare(CASE, 1e9, [0.1], [speed], duration=0.01, settling_time=0.0,
                       irregularity=False)
    state = np.stack([eq.state for eq in straight.equilibria])
    start_out = sys_out(prep.systems[0], state[0])
    _, rec = integrate(prep.kernel, state.copy(), prep.time_step, prep.n_steps, prep.offsets,
                       prep.record_start, prep.record_every)
    names = list(prep.systems[0].output_names)
    sys = prep.systems[0]
    target = sys.output_matrix.T @ prep.equilibria[0].state + sys.output_offset
    for j in range(1, 5):
        # measured at 8 s: 2.4e-6 m, 5.6e-8 rad at most
        for name, tol in ((f"wheelset_lateral_displacement_{j}_m", 1.2e-5),
                          (f"wheelset_yaw_{j}_rad", 1e-5)):
            k = names.index(name)
            start = start_out[k]
            assert abs(start - target[k]) > 5 * tol  # the run had to get there
            assert abs(rec[0, -1, k] - target[k]) < tol, name
    k = names.index("flange_force_1_right_N")
    assert rec[0, -1, k] == pytest.approx(target[k], rel=2.7e-3)  # measured 5.5e-4


def test_frame_pinion_off_its_bogie_centre_sits_off_the_rack_by_the_versine():
    """A frame pinion d = 0.5 m ahead of its bogie centre with the rack's lateral channel on:
    with every body on its own track (q = 0) the compiled kernel's rack offset channel is the
    versine kappa d^2 / 2 (the rack follows the curve, the frame its tangent; the route's
    quasi-static chord offset of rackdyn.rom.route.alignment at the bogie centre's tangent)."""
    case = CASE.replace("rack", lateral_tolerance=0.004).replace("vehicle", pinion_offset=0.5)
    kappa = 1.0 / 80.0
    rows = []
    for curve in (None, TrackCurve(kappa, 0.0)):
        sys = build_system(case, 0.1, 5.0, 1e9, curve=curve)
        state = np.zeros((1, sys.layout.size))
        BatchKernel([sys], K_FAST).evaluate(state, sys.smooth_offset()[None, :])
        lay = sys.layout
        rows.append(state[0, lay.QC.start + lay.KW.start: lay.QC.start + lay.KW.stop])
    assert rows[0].size == 2
    assert np.allclose(rows[1] - rows[0], kappa * 0.5**2 / 2, rtol=1e-12)


def test_flexible_track_runs_the_curve_from_its_steady_curving():
    """The flexible track (the route's default) couples the same constant terms: a 0.5 s run
    on a 100 m curve with cant starts in the steady curving of the vehicle on the lumped
    track's statics (the rails' flexibility shifts it a little) and stays about it over the
    irregular track: the leading wheelset's mean yaw and outer flange force."""
    curve = TrackCurve(0.01, 0.06 / 1.06)
    run = simulate_batch(default_case(), 1e9, 0.1, SPEED, duration=0.5, settling_time=0.1,
                         progress=False, curve=curve)[0]
    assert run.metadata["curvature_1_per_m"] == 0.01
    h = run.histories
    sys = build_system(CASE, 0.1, SPEED, 1e9, curve=curve)
    eq = static_equilibrium(sys, K_FAST, sys.smooth_offset())
    out = sys_out(sys, eq.state)
    names = list(sys.output_names)
    yaw = float(h["wheelset_yaw"].sel(wheelset=1).mean())
    flange = float(h["flange_force"].sel(wheelset=1, side="right").mean())
    # measured -0.8 % and -1.6 %
    assert yaw == pytest.approx(out[names.index("wheelset_yaw_1_rad")], rel=0.04)
    assert flange == pytest.approx(out[names.index("flange_force_1_right_N")], rel=0.06)


def test_divergence_check_leaves_the_wheelsets_spin_angles_alone():
    """A wheelset's spin angle is cyclic: at a steady creep in a curve it drifts (0.06 rad/s
    on the demonstration line's 200 m adhesion curve, past 1 rad in 15 s) while nothing
    diverges. The integrator's bound on the displacements skips exactly the four spin angles;
    a lateral displacement of 2 m is still divergence."""
    from rackdyn.rom.dynamics.integrator import _check_chunk

    sys = build_system(CASE, 0.1, 5.0, 1e9)
    lay = sys.layout
    state = np.zeros((1, lay.size))
    for j in range(1, 5):
        state[0, lay.X.start + sys.dof(f"wheelset_{j}.pitch")] = 5.0
    _check_chunk(state, lay, 10, 1e-4)
    state[0, lay.X.start + sys.dof("bogie_1.y")] = 2.0
    with pytest.raises(RuntimeError, match="diverged"):
        _check_chunk(state, lay, 10, 1e-4)


@pytest.mark.parametrize("kwargs, needle", [
    ({"curvature": 0.2}, "curvature=0.2 1/m is not allowed"),
    ({"curvature": math.nan}, "curvature=nan"),
    ({"cant": 0.5}, "cant=0.5 rad is not allowed"),
])
def test_bad_curves_are_refused_naming_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        TrackCurve(**kwargs)


def test_curve_from_radius_and_cant_height():
    """R = 80 m to the right with 30 mm over the 1.06 m contact distance: kappa = -1/80,
    phi = 0.03 / 1.06 (small angle; signed by the caller); R = inf is straight; R = 0 is
    refused."""
    c = TrackCurve.from_radius(-80.0, -0.03, 1.06)
    assert (c.curvature, c.cant) == (-1 / 80, pytest.approx(-0.03 / 1.06, rel=1e-15))
    assert TrackCurve.from_radius(math.inf).straight
    with pytest.raises(ValueError, match="radius=0.0 m is not allowed"):
        TrackCurve.from_radius(0.0)


def test_descending_the_same_curve_the_free_wheelset_still_shifts_outwards():
    """Running downhill (d = -1) the geometric creepages change sign with the rolling
    direction (xi_x: -d s (lambda y / r0 + b kappa)); the pure-rolling offset y0 = r0 b /
    (lambda R) lies outwards whatever the direction (Wickens 2003 ch. 6): the wheelsets free
    to steer sit at -y0 on a left curve descending too."""
    radius = 5000.0
    case = scaled(primary=1e-4, secondary_longitudinal=1e-3).replace("braking",
                                                                     mode="descent")
    sys, eq, out = steady(case, balanced(radius))
    assert sys.direction == -1
    con = sys.contact
    y0 = con.radius * con.half_contact_distance / (con.conicity * radius)
    y = np.array([out[f"wheelset_lateral_displacement_{j}_m"] for j in range(1, 5)])
    assert np.allclose(y, -y0, rtol=3e-3)  # measured 7.6e-4 (the climb's, mirrored)
