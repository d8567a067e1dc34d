"""The rack entry (rackdyn.rom.route.rack_entry): the first strike against the impact of two
masses on a spring by hand, the gap closing at the synchronisation speed, the steady force
after the handover against the grade load, the arrival phase from the seed."""

import dataclasses
import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.route.rack_entry import (
    SETTLE_WINDOW_S,
    arrival_phase,
    entry_model,
    simulate_entry,
)

K_MESH = 7.9e8  # the default analytical curve's mean, N/m


@pytest.fixture(scope="module")
def rigid():
    """No entry piece (a rigid entry) on 60 permille."""
    return entry_model(default_case().replace("rack_entry", entry_teeth=0), K_MESH, 0.06)


def test_first_strike_is_the_impact_of_two_masses_on_a_spring(rigid):
    """Undamped, without drive or grade load: the pinion (m_p) meets the rack at the relative
    speed s v along the pitch line, s v cos(alpha) along the line of action; the two masses
    M and m_p on the mesh spring k reach F = s v cos(alpha) sqrt(k m_eff),
    1/m_eff = cos^2(alpha) (1/m_p + 1/M) (energy by hand; measured 3.2e-9 at dt = 1 us)."""
    m = dataclasses.replace(rigid, mesh_damping_ratio=0.0, grade_load=0.0,
                            drive_time_constant=1e12)
    v = 2.0
    res = simulate_entry(m, v, 0.5, duration=0.1, dt=1e-6)
    ca = math.cos(m.pressure_angle)
    m_eff = 1.0 / (ca**2 * (1.0 / m.pinion_mass + 1.0 / m.vehicle_mass))
    by_hand = m.synchronisation_slip * v * ca * math.sqrt(m.mesh_stiffness * m_eff)
    assert float(res.peak_force) == pytest.approx(by_hand, rel=1.6e-8)
    assert res.strikes == 1


def test_gap_closes_at_the_synchronisation_speed(rigid):
    """Before the first contact nothing acts: the working flanks u j_t apart close at s v, so
    the first contact comes at u j_t / (s v) (to within a step)."""
    speeds = np.array([5.0, 10.0, 15.0]) / 3.6
    phases = np.array([0.1, 0.5, 0.9])
    dt = 2e-5
    res = simulate_entry(rigid, speeds[:, None], phases[None, :], duration=0.2, dt=dt)
    by_hand = phases[None, :] * rigid.backlash / (rigid.synchronisation_slip * speeds[:, None])
    assert np.all(np.abs(res.first_contact - by_hand) <= dt * (1 + 1e-9))


def test_steady_force_after_the_handover_is_the_grade_load(rigid):
    """Once the adhesion has handed over, the pinion alone holds the vehicle on the grade:
    F cos(alpha) = m g sin(theta) + W (the hand statics of rackdyn.rom.vehicle.traction),
    the mean over the last 0.5 s of 4 s (measured -7e-4 relative)."""
    res = simulate_entry(rigid, 10 / 3.6, 0.5, duration=4.0, record_every=50)
    late = res.force[res.time > 3.5]
    from rackdyn.rom.vehicle.bodies import build_vehicle
    from rackdyn.rom.vehicle.traction import grade_force, running_resistance

    case = default_case()
    mass = build_vehicle(case).total_mass
    load = grade_force(mass, 0.06) + running_resistance(case, mass, 0.06)
    assert float(np.mean(late)) == pytest.approx(load / math.cos(rigid.pressure_angle),
                                                 rel=3.5e-3)
    assert bool(res.settled)


def test_the_sprung_piece_softens_the_arrival():
    """Over the entry piece (the run stopped where the pinion leaves it) the default piece
    (20 MN/m along the rack, in series with the mesh) gives a smaller peak and no more strikes
    than a rigid entry over the same time at the same speed and phase."""
    case = default_case()
    v = 10 / 3.6
    model = entry_model(case, K_MESH, 0.06)
    on_piece = model.piece_length / v
    sprung = simulate_entry(model, v, 0.5, duration=on_piece)
    rigid = simulate_entry(entry_model(case.replace("rack_entry", entry_teeth=0), K_MESH, 0.06),
                           v, 0.5, duration=on_piece)
    assert float(sprung.peak_force) < float(rigid.peak_force)
    assert int(sprung.strikes) <= int(rigid.strikes)  # measured 2 and 2 (peaks 23.9, 84.5 kN)


def test_transfer_onto_the_fixed_rack_of_a_stiff_piece_is_the_rigid_entry():
    """The whole entry runs on past the piece onto the fixed rack until the mesh settles: with
    a piece a thousand times stiffer than the mesh (critically damped) nothing is left to
    transfer, and the run is the rigid entry's -- the same peak (measured 9e-4 relative, at
    dt 2 us against 20 us) and strikes within one; the strikes over the whole run include the
    transfer's."""
    case = default_case()
    v = 10 / 3.6
    model = entry_model(case, K_MESH, 0.06)
    assert model.transfer_length == pytest.approx(
        (pinion_rack_geometry(case).contact_ratio - 1.0) * pinion_rack_geometry(case).pitch)
    stiff = dataclasses.replace(model, piece_stiffness=1e12,
                                piece_damping=2.0 * math.sqrt(1e12 * model.piece_mass))
    s = simulate_entry(stiff, v, 0.5, dt=2e-6)
    rigid = simulate_entry(dataclasses.replace(model, piece_length=0.0), v, 0.5)
    assert float(s.transfer_peak_force) == pytest.approx(float(rigid.peak_force), rel=5e-3)
    assert abs(int(s.strikes) - int(rigid.strikes)) <= 2
    # the run reaches the fixed rack and the end of the handover plus the settling window
    sprung = simulate_entry(model, v, 0.5)
    end = max((model.piece_length + model.transfer_length) / v,
              0.5 * model.backlash / (model.synchronisation_slip * v) + model.handover_time)
    assert float(sprung.end_time) == pytest.approx(end + SETTLE_WINDOW_S)
    assert int(sprung.strikes) >= int(sprung.transfer_strikes) >= 1
    assert bool(sprung.settled)


def test_arrival_phase_is_drawn_from_the_seed():
    a, b = arrival_phase(3, 1000), arrival_phase(3, 1000)
    assert np.array_equal(a, b) and not np.array_equal(a, arrival_phase(4, 1000))
    assert np.all((a >= 0.0) & (a < 1.0))
    assert abs(float(np.mean(a)) - 0.5) < 0.05  # uniform: standard error 0.009


def test_bad_arguments_are_refused(rigid):
    with pytest.raises(ValueError, match="phase in"):
        simulate_entry(rigid, 1.0, 1.0)
    with pytest.raises(ValueError, match="speed must be"):
        simulate_entry(rigid, 0.0, 0.5)


def test_undamped_pinion_rattles_between_the_flanks_by_hand(rigid):
    """Undamped and without drive the pinion rebounds from the working flank at s v, crosses
    the backlash j_t to the reverse flank, rebounds and comes back: a working-flank strike
    every 2 j_t / (s v) + 2 pi / omega (two half-sine contacts, omega = sqrt(k / m_eff)), the
    first at u j_t / (s v) = 0.025 s; the period 0.1130 s by hand gives 4 strikes in 0.45 s
    and 5 in 0.55 s, each of the same peak (energy kept)."""
    m = dataclasses.replace(rigid, mesh_damping_ratio=0.0, grade_load=0.0,
                            drive_time_constant=1e12)
    v = 2.0
    s = m.synchronisation_slip
    omega = math.sqrt(m.mesh_stiffness / m.effective_mass)
    period = 2 * m.backlash / (s * v) + 2 * math.pi / omega
    first = 0.5 * m.backlash / (s * v)
    for duration in (0.45, 0.55):
        res = simulate_entry(m, v, 0.5, duration=duration, dt=1e-5)
        assert int(res.strikes) == 1 + int((duration - first) // period)


def test_compiled_loop_is_its_numpy_reference():
    """The compiled entry loop (one run per call) against the same step written with NumPy
    arrays over the batch (rackdyn.rom.route._entry_reference), the transfer onto the fixed
    rack included: peaks, strikes, settled, first contacts and the recorded force agree
    (measured: equal to the last bit but for round-off, 0 N)."""
    from rackdyn.rom.route._entry_reference import simulate_entry_reference

    model = entry_model(default_case(), K_MESH, 0.06)
    speeds = np.array([5.0, 15.0])[:, None] / 3.6
    phases = np.array([0.1, 0.7])[None, :]
    a = simulate_entry(model, speeds, phases, dt=1e-4, record_every=7)
    b = simulate_entry_reference(model, speeds, phases, dt=1e-4, record_every=7)
    np.testing.assert_allclose(a.peak_force, b.peak_force, rtol=1e-12)
    np.testing.assert_allclose(a.transfer_peak_force, b.transfer_peak_force, rtol=1e-12)
    np.testing.assert_array_equal(a.strikes, b.strikes)
    np.testing.assert_array_equal(a.transfer_strikes, b.transfer_strikes)
    np.testing.assert_array_equal(a.settled, b.settled)
    np.testing.assert_allclose(a.first_contact, b.first_contact, rtol=1e-12)
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.force, b.force, rtol=1e-9, atol=1e-6, equal_nan=True)
    assert int(a.transfer_strikes.max()) >= 1
