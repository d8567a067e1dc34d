"""Descent, stops and coasting in the time loop (rackdyn.rom.dynamics with the modes of
rackdyn.rom.vehicle.motion and actuators), against references outside the loop:

* the hand statics of rackdyn.rom.vehicle.drive (free bodies, d'Alembert's forces) for the
  steady descent and the quasi-static stop;
* the energy theorem for a stop: kinetic plus potential energy lost = brake work plus the
  running resistance's work (the rest is dissipation in dampers and contacts);
* the closed forms of a stop with a linear build-up (rackdyn.rom.vehicle.braking:
  v0^2 / 2a + v0 t_b / 2 - a t_b^2 / 24), above all for a stop set by its brake force, where
  the deceleration is the vehicle's own response (open loop);
* the loaded flank: a climb and a braked descent load the same flank, the one on which the
  rack pushes the pinion uphill (the downhill-facing rack flank); braking a climb harder than
  gravity moves the load to the other flank through the backlash;
* the two-inertia drive train's torsional mode in the full linearised model;
* the explicit step at standstill (the regularised creep, rackdyn.rom.vehicle.motion).
All runs on the lumped track and smooth track unless said otherwise; short.
"""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.flank_contact import flank_contacts
from rackdyn.rom.analysis.stops import simulated_stop
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.equilibrium import linearise, reference_system, static_equilibrium
from rackdyn.rom.dynamics.integrator import stability_limit
from rackdyn.rom.dynamics.modal import modal_analysis
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.vehicle import braking
from rackdyn.rom.vehicle.drive import drive_statics
from rackdyn.rom.vehicle.motion import REGULARISING_SPEED

G = 9.81
M = 28973.0  # the default vehicle's mass [kg]
K_MESH = 5e8  # constant mesh stiffness [N/m]
DT = 1e-4
BASE = (default_case().replace("track", model="lumped")
        .replace("operation", output_precision="double"))
ALPHA = math.radians(14.0)


def run(case, grade, speed, **kw):
    kw.setdefault("irregularity", False)
    return simulate(case, K_MESH, grade, speed, progress=False, time_step=DT, **kw)


def stop_case(set_by="deceleration", mode="descent", **braking_keys):
    return BASE.replace("braking", mode=mode, event="emergency_stop", stop_set_by=set_by,
                        hold_time=1.0, **braking_keys)


@pytest.fixture(scope="module")
def descent_stop():
    """Emergency stop at 1.5 m/s^2 (0.5 s build-up) from 35 km/h on 250 permille."""
    case = stop_case()
    return case, run(case, 0.25, 35 / 3.6, output_every=1)


@pytest.fixture(scope="module")
def brake_force_stop():
    """The same stop set by its brake force (120 kN), open loop."""
    case = stop_case("brake_force")
    return case, run(case, 0.25, 35 / 3.6, output_every=1)


@pytest.mark.parametrize("drive", [
    {},  # rigid drive, electric brake
    {"shaft_torsional_stiffness": 8.7e6, "coupling_torsional_stiffness": 5e6},
])
@pytest.mark.parametrize("brake", ["electric", "pinion_shaft"])
def test_steady_descent_holds_the_hand_statics(drive, brake):
    """Braking force per pinion (m g sin(theta) - W) / n_p and the axle load transfer of both
    bogies (rackdyn.rom.vehicle.drive.drive_statics, direction -1) from the run's means;
    measured 1e-9 (the pinions' mean; each pinion 1.3e-3) and 2e-3 (the flexible drive
    too)."""
    case = BASE.replace("braking", mode="descent", brake=brake)
    if drive:
        case = case.replace("drive_train", **drive)
    h = run(case, 0.25, 25 / 3.6, duration=0.3).to_dataframe()
    hand = drive_statics(case, 0.25, direction=-1)
    th = math.atan(0.25)
    w = 2e-3 * M * G * math.cos(th)
    assert hand.pinion_tangential_force == pytest.approx((M * G * math.sin(th) - w) / 2,
                                                         rel=1e-12)
    mean = np.mean([h[f"mesh_tangential_force_{j}_N"].mean() for j in (1, 2)])
    assert mean == pytest.approx(hand.pinion_tangential_force, rel=1e-6)
    for j in (1, 2):  # the two pinions share it as their carriers' compliances say: +-0.13 %
        assert h[f"mesh_tangential_force_{j}_N"].mean() == pytest.approx(
            hand.pinion_tangential_force, rel=5e-3)
        assert h[f"reverse_flank_force_{j}_N"].max() == 0.0
    loads = [h[f"wheel_vertical_force_{j}_left_N"].mean()
             + h[f"wheel_vertical_force_{j}_right_N"].mean() for j in range(1, 5)]
    transfer = [loads[0] - loads[1], loads[2] - loads[3]]
    np.testing.assert_allclose(transfer, hand.transfer, rtol=5e-3)


def test_energy_balance_of_a_stop(descent_stop, brake_force_stop):
    """From the brake application to the end of the hold: (1/2) m_eq v0^2 + m g sin(theta)
    (distance) = brake work -integral of sum T omega + W (distance), 1e-4 (asked: 0.5 %);
    measured 2.0e-5 (deceleration set) and 1.7e-5 (brake force set)."""
    for case, res in (descent_stop, brake_force_stop):
        h = res.to_dataframe()
        t = h.time_s.to_numpy()
        i0 = int(np.searchsorted(t, case.braking.event_time))
        v = (h.reference_speed_m_per_s + h.speed_deviation_m_per_s).to_numpy()
        s = (h.reference_position_m + h.position_deviation_m).to_numpy()
        th = math.atan(0.25)
        m_eq = braking.equivalent_mass(case)
        assert m_eq == pytest.approx(M + 2 * 439.0 / 0.350141**2 + 4 * 67.44 / 0.43**2,
                                     rel=1e-5)
        lost = 0.5 * m_eq * (v[i0] ** 2 - v[-1] ** 2) + M * G * math.sin(th) * (s[i0] - s[-1])
        power = sum(h[f"pinion_torque_{j}_N_m"] * h[f"pinion_rotation_rate_{j}_rad_per_s"]
                    for j in (1, 2)).to_numpy()
        brake_work = -np.trapezoid(power[i0:], t[i0:])
        resistance = 2e-3 * M * G * math.cos(th) * abs(s[-1] - s[i0])
        assert brake_work + resistance == pytest.approx(lost, rel=1e-4)  # the issue asks 0.5 %
        assert brake_work > 0.98 * lost


def test_stopping_distance_and_time_against_the_closed_form(descent_stop, brake_force_stop):
    """The vehicle's own motion (reference plus deviation) against v0^2 / 2a with the build-up
    time (rackdyn.rom.vehicle.braking), 1 %. Deceleration set: 33.92 m, 6.73 s by hand
    (measured 2.2e-4, 1.0e-4). Brake force set (open loop, a = (F_B - m g s + W) / m_eq =
    1.373 m/s^2 from the vehicle's response): 36.84 m, 7.33 s (measured 6.5e-5, 1.0e-4)."""
    for (case, res), a in ((descent_stop, 1.5), (brake_force_stop, None)):
        v0, t_b = 35 / 3.6, 0.5
        if a is None:
            th = math.atan(0.25)
            a = ((120e3 - M * G * math.sin(th) + 2e-3 * M * G * math.cos(th))
                 / braking.equivalent_mass(case))
        by_hand_s = v0 * v0 / (2 * a) + v0 * t_b / 2 - a * t_b * t_b / 24
        by_hand_t = v0 / a + t_b / 2
        stop = simulated_stop(res.histories, case.braking.event_time)
        assert stop.distance == pytest.approx(by_hand_s, rel=1e-3)
        assert stop.time == pytest.approx(by_hand_t, rel=5e-4)
        assert stop.hold_drift < 0.02  # the brake holds the vehicle (m)


def test_climb_and_braked_descent_load_the_same_flank():
    """In both the rack pushes the pinion uphill (+x): the working flank, which bears on the
    downhill-facing rack flank; the reverse flank stays free (2 mm backlash)."""
    for mode in ("climb", "descent"):
        h = run(BASE.replace("braking", mode=mode), 0.15, 25 / 3.6, duration=0.2).to_dataframe()
        for j in (1, 2):
            assert h[f"mesh_tangential_force_{j}_N"].min() > 0.0
            assert h[f"mesh_force_{j}_N"].min() > 0.0
            assert h[f"reverse_flank_force_{j}_N"].max() == 0.0


def test_braking_a_climb_harder_than_gravity_loads_the_reverse_flank():
    """A climbing emergency stop at 1.5 m/s^2 on 50 permille (gravity alone decelerates by
    0.49 m/s^2): the working flank separates, the pinion crosses the backlash and strikes the
    reverse flank, which then carries the hand statics' |F_t| at full deceleration
    (drive_statics, a_x = -1.5: F_t = -15.4 kN per pinion); measured 0.2 % in the middle of
    the stop."""
    case = stop_case(mode="climb")
    h = run(case, 0.05, 25 / 3.6, output_every=1).to_dataframe()
    hand = drive_statics(case, 0.05, direction=1, acceleration=-1.5)
    assert hand.pinion_tangential_force == pytest.approx(-15.4e3, rel=5e-3)
    t = h.time_s.to_numpy()
    full = (t > case.braking.event_time + 2.0) & (t < case.braking.event_time + 3.0)
    for j in (1, 2):
        fc = flank_contacts(h[f"mesh_force_{j}_N"].to_numpy(),
                            h[f"reverse_flank_force_{j}_N"].to_numpy())
        assert fc.separations >= 1 and fc.reverse_strikes >= 1
        assert h[f"mesh_force_{j}_N"][full].max() == 0.0
        assert -h[f"mesh_tangential_force_{j}_N"][full].mean() == pytest.approx(
            -hand.pinion_tangential_force, rel=1e-2)


def test_a_fluctuation_larger_than_the_mean_strikes_the_reverse_flank():
    """Level track (mean tangential force W / 2 = 0.28 kN per pinion) on the FRA class 5
    irregularity: the fluctuation (RMS 1.3-2.1 kN) separates the flanks and strikes the
    reverse one; at 100 permille (mean 14.7 kN) the working flank still separates at times,
    but the reverse flank is never reached."""
    counts = {}
    for grade in (0.0, 0.1):
        h = run(BASE, grade, 30 / 3.6, duration=2.0, irregularity=True,
                output_every=1).to_dataframe()
        counts[grade] = [flank_contacts(h[f"mesh_force_{j}_N"].to_numpy(),
                                        h[f"reverse_flank_force_{j}_N"].to_numpy())
                         for j in (1, 2)]
    assert sum(fc.reverse_strikes for fc in counts[0.0]) >= 1
    assert all(fc.impacts >= 1 for fc in counts[0.0])
    assert sum(fc.reverse_strikes for fc in counts[0.1]) == 0


def test_static_lift_of_a_run_against_the_primary_springs():
    """The pinion's rise relative to the rack (engagement loss) in a run's static state: the
    bogie frame rises on its primary springs by the change of their load from the reference
    (level track, mesh open: (m_c / 2 + m_b) g) to the run's, the sum of its wheelset loads
    less 2 m_w g cos(theta) (drive_statics: the grade's cos(theta), the braking load transfer
    between the bogies, the mesh's lift F_t tan(alpha)), over 4 k_1, plus its wheelsets' own
    rise on the track and the Hertz contacts (from the model's wheelset DOFs; 0.15 mm of
    3.8 mm). Measured 1.4e-3 (the hand statics' wheelset loads are within 1.5e-3 of the
    model's, tests/test_descent_statics.py)."""
    v = BASE.vehicle
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    for mode, grade in (("climb", 0.25), ("descent", 0.25), ("descent", 0.05)):
        case = BASE.replace("braking", mode=mode)
        system = build_system(case, grade, 25 / 3.6, K_MESH)
        ref_sys, (keep, add) = reference_system(system)
        ref = static_equilibrium(ref_sys, k, system.smooth_offset() * keep + add,
                                 start_open=True).state
        run_ = static_equilibrium(system, k, system.smooth_offset()).state
        lay = system.layout
        d = 1 if mode == "climb" else -1
        st = drive_statics(case, grade, direction=d)
        c = math.cos(math.atan(grade))
        for j in (1, 2):
            loads = st.wheelset_loads[2 * j - 2: 2 * j]
            primary = sum(loads) - 2 * v.wheelset_mass * G * c  # incl. the mesh's lift
            spring = ((v.car_body_mass / 2 + v.bogie_mass) * G - primary) / (
                4 * v.primary_vertical_stiffness)
            wheelsets = np.mean([run_[system.dof(f"wheelset_{i}.z")]
                                 - ref[system.dof(f"wheelset_{i}.z")]
                                 for i in (2 * j - 1, 2 * j)])
            lift = run_[lay.QC.start + lay.LZ.start + j - 1]
            assert lift == pytest.approx(spring + wheelsets, rel=5e-3)
            assert abs(wheelsets) < 0.05 * abs(spring)


def test_torsional_mode_in_the_full_model():
    """The flexible drive train in the whole linearised vehicle (mesh nearly free: k_m = 1
    N/m) rings at the two-inertia closed form sqrt(k_t (1/J_p + 1/J_m)) (Den Hartog 1956),
    0.5 %; on the rack (k_m = 5e8 N/m) the pinion is held and the motor swings on the
    shaft against it, sqrt(k_t / J_m) to the clamped chain's few per cent. Measured 2e-4."""
    k_s, k_c = 8.7e6, 5e6
    case = BASE.replace("drive_train", shaft_torsional_stiffness=k_s,
                        coupling_torsional_stiffness=k_c)
    k_t = 1 / (1 / k_s + 1 / k_c)
    j_p, j_m = 16.0, 423.0
    free = math.sqrt(k_t * (1 / j_p + 1 / j_m)) / (2 * math.pi)
    assert free == pytest.approx(72.2, abs=0.1)
    system = build_system(case, 0.1, 25 / 3.6, 1.0)
    k = tabulate_stiffness(StiffnessTable.constant(1.0))
    off = system.smooth_offset()
    # the vehicle held up by the drive's PI and running resistance only: statics at rest in
    # the moving frame need the mesh; take the equilibrium with the real mesh, linearise with
    # the soft one
    stiff = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    eq = static_equilibrium(system, stiff, off)
    modes = modal_analysis(linearise(system, k, eq), system.mass, system.dof_names)
    motor = system.dof("pinion_1.motor_rotation")
    share = modes.shares[:, motor]
    i = int(np.argmax(share * (modes.natural_frequency_hz > 10.0)))
    assert modes.natural_frequency_hz[i] == pytest.approx(free, rel=1e-3)  # measured 2e-4


def test_the_explicit_step_is_stable_at_standstill():
    """At rest the creepages are slip / v_eps and the creep lag's rate v_eps / l
    (rackdyn.rom.vehicle.motion): the contact becomes a tangential spring. The linearised
    system of a stop standing still keeps the run's step below its stability limit."""
    case = stop_case()
    system = build_system(case, 0.25, 35 / 3.6, K_MESH)
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    at_rest = system.smooth_offset(speed=0.0)
    eq = static_equilibrium(system, k, at_rest)
    lim = stability_limit(linearise(system, k, eq), system.mass, system.dof_names)
    moving = static_equilibrium(system, k, system.smooth_offset())
    lim_moving = stability_limit(linearise(system, k, moving), system.mass, system.dof_names)
    assert lim.time_step > DT  # measured 1.36e-4 s (2.09e-4 s moving)
    assert lim_moving.time_step > lim.time_step
    assert REGULARISING_SPEED == 1.0


def test_the_backlash_seen_in_the_contact():
    """A climbing stop on 50 permille at full deceleration (quasi-static): the reverse flank
    carries F_r = k delta_r with delta_r = -delta - 2 sin(alpha) dz - b_n, so the histories of
    the transmission error delta, the lift dz and F_r give b_n back: the case's 2 mm at the
    pitch line times cos(alpha) (ISO/TR 10064-2), 1e-5 (measured 2e-6)."""
    case = stop_case(mode="climb")
    h = run(case, 0.05, 25 / 3.6, output_every=1).to_dataframe()
    t = h.time_s.to_numpy()
    full = (t > case.braking.event_time + 2.0) & (t < case.braking.event_time + 3.0)
    sa = math.sin(ALPHA)
    for j in (1, 2):
        delta = h[f"transmission_error_{j}_m"][full].to_numpy()
        dz = h[f"pinion_lift_{j}_m"][full].to_numpy()
        f_r = h[f"reverse_flank_force_{j}_N"][full].to_numpy()
        b_n = -delta - 2 * sa * dz - f_r / K_MESH
        assert np.median(b_n) == pytest.approx(2e-3 * math.cos(ALPHA), rel=1e-5)
        assert abs(np.median(2 * sa * dz)) > 1e-4  # the lift's share: 0.2 mm of 1.9 mm


def test_creep_at_standstill_is_the_contact_spring():
    """The kernel of a stop standing still (rackdyn.rom.vehicle.motion): a lateral offset of
    the wheelset makes no creep force (the geometric creepages of rolling vanish at rest),
    while moving it does; a slip velocity u' makes the creep force grow at -f11 u' / l, the
    tangential spring f11 / l of the contact (Kalker's relaxation length), whatever v_eps."""
    case = stop_case()
    system = build_system(case, 0.25, 35 / 3.6, K_MESH)
    from rackdyn.rom.dynamics.system import BatchKernel

    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    kernel = BatchKernel([system], k)
    lay = system.layout
    eq = static_equilibrium(system, k, system.smooth_offset())
    y = system.dof("wheelset_1.y")
    x = system.dof("wheelset_1.x")
    con = system.contact
    for speed, geometric in ((0.0, False), (None, True)):
        row = eq.state.copy()[None]
        row[0, lay.X.start + y] += 2e-3  # the wheelset 2 mm to the left
        row[0, lay.V] = 0.0  # no slip velocity (the statics' spin-rate perturbations)
        row[0, lay.FC] = 0.0
        kernel.evaluate(row, system.smooth_offset(speed=speed)[None])
        fx_rate = row[0, lay.DFC.start]  # wheel 1 left, longitudinal
        assert bool(abs(fx_rate) > 1e3) is geometric
    row = eq.state.copy()[None]
    row[0, lay.FC] = 0.0
    row[0, lay.V] = 0.0
    row[0, lay.V.start + x] = 1e-6  # a slip velocity of 1 um/s, in the linear range
    kernel.evaluate(row, system.smooth_offset(speed=0.0)[None])
    load = (row[0, lay.NF.start] / con.reference_load) ** (2.0 / 3.0)  # Kalker: f11 ~ ab
    expected = -con.creep.f11 * load * 1e-6 / con.relaxation_length
    assert row[0, lay.DFC.start] == pytest.approx(expected, rel=1e-3)


def test_coasting_follows_gravity_and_the_running_resistance():
    """Drive and brake torques off: the vehicle's own motion (no controller holds it) keeps to
    the reference a_x = -(m g sin(theta) + d W) / m_eq of a climb (hand: 1.85 m/s^2 on 250
    permille): the speed deviation after 1 s of coasting is below 1 % of the speed lost."""
    case = BASE.replace("braking", event="coast")
    h = run(case, 0.25, 30 / 3.6, duration=1.5).to_dataframe()
    th = math.atan(0.25)
    a = (M * G * math.sin(th) + 2e-3 * M * G * math.cos(th)) / braking.equivalent_mass(case)
    assert a == pytest.approx(1.85, abs=0.01)
    t = h.time_s.to_numpy()
    i = int(np.searchsorted(t, case.braking.event_time + 1.0))
    lost = 30 / 3.6 - h.reference_speed_m_per_s.iloc[i]
    assert lost == pytest.approx(a * 1.0, rel=1e-9)
    assert abs(h.speed_deviation_m_per_s.iloc[i]) < 0.01 * lost
    for j in (1, 2):
        assert h[f"pinion_torque_{j}_N_m"].iloc[i] == 0.0


def test_the_reverse_flank_pushes_the_rack_uphill_on_the_flexible_track():
    """A climbing stop on 50 permille on the flexible track: on the reverse flank the rack is
    pushed uphill (+x) and down, on the working flank of a descent downhill and down
    (the mesh's reaction -(cos a (F_w - F_r), sin a (F_w + F_r)) on the rack); the backlash
    seen in the contact, with the lift dz measured from the displaced rack, is the case's."""
    flexible = default_case().replace("operation", output_precision="double")
    for mode, sign in (("climb", 1.0), ("descent", -1.0)):
        case = flexible.replace("braking", mode=mode, event="emergency_stop", hold_time=0.2)
        h = simulate(case, K_MESH, 0.05, 12 / 3.6, progress=False, irregularity=False,
                     settling_time=0.2).to_dataframe()
        t = h.time_s.to_numpy()
        full = (t > case.braking.event_time + 1.0) & (t < case.braking.event_time + 1.5)
        for j in (1, 2):
            flank = "reverse_flank_force" if mode == "climb" else "mesh_force"
            assert h[f"{flank}_{j}_N"][full].min() > 10e3
            assert np.sign(h[f"rack_longitudinal_displacement_{j}_m"][full]).min() == sign
            assert np.sign(h[f"rack_longitudinal_displacement_{j}_m"][full]).max() == sign
            assert h[f"rack_vertical_displacement_{j}_m"][full].max() < 0.0
            if mode == "climb":  # the backlash from the contact, dz relative to the rack
                delta = h[f"transmission_error_{j}_m"][full].to_numpy()
                dz = h[f"pinion_lift_{j}_m"][full].to_numpy()
                f_r = h[f"reverse_flank_force_{j}_N"][full].to_numpy()
                b_n = -delta - 2 * math.sin(ALPHA) * dz - f_r / K_MESH
                assert np.median(b_n) == pytest.approx(2e-3 * math.cos(ALPHA), rel=2e-3)


def test_a_descent_is_the_mirror_image_of_a_climb():
    """On level track the vehicle (symmetric front to back) running downhill is the mirror
    image x -> -x of it running uphill: the rack pushes it on the other flank, the wheels roll
    the other way. So the linearised descent has the climb's eigenvalues: the rolling
    direction's signs (the geometric creepages, Kalker's spin-lateral coupling f23, the reverse
    flank's line of action) all enter. Measured 3e-9 on the frequencies, 2e-7 on the damping
    ratios of the modes above 0.1 Hz."""
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    spectra = []
    for mode in ("climb", "descent"):
        system = build_system(BASE.replace("braking", mode=mode), 0.0, 25 / 3.6, K_MESH)
        eq = static_equilibrium(system, k, system.smooth_offset())
        modes = modal_analysis(linearise(system, k, eq), system.mass, system.dof_names)
        keep = modes.natural_frequency_hz > 0.1
        order = np.argsort(modes.natural_frequency_hz[keep])
        spectra.append((modes.natural_frequency_hz[keep][order],
                        modes.damping_ratio[keep][order]))
    (f_up, z_up), (f_down, z_down) = spectra
    assert f_up.size == f_down.size
    np.testing.assert_allclose(f_down, f_up, rtol=1e-6)
    np.testing.assert_allclose(z_down, z_up, rtol=1e-4, atol=1e-6)
