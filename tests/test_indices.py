"""Tests of rackdyn.rom.analysis.indices: Q/P from the total contact forces, the wheel-load
reduction rate against the wheel's own mean, and the axle load transfer against hand
statics."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.analysis.indices import INDEX_VARIABLES, simulation_indices
from rackdyn.rom.dynamics.channels import channel, histories_dataset
from rackdyn.rom.dynamics.simulate import simulate, simulate_batch
from rackdyn.rom.stiffness.fourier import fit_fourier
from rackdyn.rom.vehicle.drive import TRANSFER_PARTS, drive_statics

CASE = default_case()


def series():
    x = np.arange(0.0, 0.6, 0.0005)
    k = 1e9 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1))
    return fit_fourier(x, k, 0.1, 0.6)


@pytest.mark.parametrize("grade", [0.05, 0.25])
def test_simulated_axle_load_transfer_matches_hand_statics(grade):
    """Mean wheelset loads of a run on smooth track: leading minus trailing of each bogie
    within 1 % of the free-body statics (pinion pitch line, traction rods, centres of
    gravity)."""
    res = simulate(CASE, series(), grade=grade, duration=0.5, settling_time=0.1,
                   irregularity=False, progress=False)
    rows = {q: v for q, v, _ in simulation_indices(res.histories, CASE, grade, 30 / 3.6)}
    hand = drive_statics(CASE, grade)
    for bogie in (1, 2):
        assert rows[f"axle_load_transfer_bogie_{bogie}"] == pytest.approx(
            hand.transfer[bogie - 1], rel=7.6e-3)  # measured 1.5e-3
    parts = sum(rows[f"axle_load_transfer_{k}"] for k in TRANSFER_PARTS)
    assert parts == pytest.approx(hand.transfer[0], rel=1e-12)


DEFAULT_AND_VARIANTS = {
    "default": CASE,
    "mixed drive": CASE.replace("vehicle", traction_mode="mixed", adhesion_share=0.3),
    "two offset pinions": CASE.replace("vehicle", pinions_per_bogie=2, pinion_offset=0.3),
}


@pytest.mark.parametrize("name", sorted(DEFAULT_AND_VARIANTS))
@pytest.mark.parametrize("grade", [0.05, 0.1, 0.25])
def test_hand_statics_balance_the_whole_vehicle(name, grade):
    """The hand statics work bogie by bogie (traction rod, secondary springs, bogie moments);
    the whole vehicle as one free body is a different route to the same loads: along the
    track the pinions and driven wheels carry m g s + W; normal to it the wheelsets and the
    separating forces carry m g c; and the moments about the rail below the vehicle centre
    (x uphill, z up, positive nose-down) of the loads N_j at x_j, of gravity along the track
    at the centres of gravity, of the rack's forces on the pinions (F_t at the rack pitch
    line, F_t tan(alpha) up at x_p), of W at the axles and of the creep forces at the rail
    (no arm) vanish. Residuals measured below 1e-10 N and 1e-10 N m."""
    case = DEFAULT_AND_VARIANTS[name]
    v, g = case.vehicle, 9.81
    th = math.atan(grade)
    s, c = math.sin(th), math.cos(th)
    st = drive_statics(case, grade)
    m = v.car_body_mass + 2 * v.bogie_mass + 4 * v.wheelset_mass
    resistance = v.running_resistance * 1e-3 * m * g * c  # [N/kN] x weight normal to the track
    lc, w, r_w = v.bogie_centre_distance / 2, v.bogie_wheelbase, v.wheel_radius
    x_wheelsets = (lc + w / 2, lc - w / 2, -lc + w / 2, -lc - w / 2)
    # one pinion at the offset from the bogie centre, or two a quarter wheelbase either side
    spread = {1: (0.0,), 2: (w / 4, -w / 4)}[v.pinions_per_bogie]
    x_pinions = [xb + v.pinion_offset + d for xb in (lc, -lc) for d in spread]
    f_t, lift = st.pinion_tangential_force, st.separating_force
    assert lift == pytest.approx(abs(f_t) * math.tan(math.radians(14.0)), rel=1e-12)
    along = len(x_pinions) * f_t + sum(st.wheelset_longitudinal_force)
    assert along == pytest.approx(m * g * s + resistance, abs=5e-10)
    normal = sum(st.wheelset_loads) + len(x_pinions) * lift
    assert normal == pytest.approx(m * g * c, abs=5e-10)
    moment = (-sum(x * load for x, load in zip(x_wheelsets, st.wheelset_loads, strict=True))
              - g * s * (v.car_body_mass * v.car_body_cg_height
                         + 2 * v.bogie_mass * v.bogie_cg_height + 4 * v.wheelset_mass * r_w)
              + sum(case.track.rack_pitch_line_height * f_t - x * lift for x in x_pinions)
              - r_w * resistance)
    assert moment == pytest.approx(0.0, abs=5e-10)
    if name == "default":  # one frame pinion at the bogie centre, rack-only
        split = {k: val[0] for k, val in st.transfer_parts.items()}
        for k in ("separating_offset", "axle_pinion_drive", "wheel_drive", "axle_pinion_load"):
            assert split[k] == 0.0


def _hist(q_left, p_left, q_right, p_right, extra=None):
    """Labelled histories of given wheel forces on all four wheelsets (and ``extra``
    {channel: history}), 1 ms apart."""
    t = np.arange(q_left.size) * 1e-3
    data = {}
    for j in range(1, 5):
        data[channel("wheel_vertical_force", j, "left")] = p_left
        data[channel("wheel_lateral_force", j, "left")] = q_left
        data[channel("wheel_vertical_force", j, "right")] = p_right
        data[channel("wheel_lateral_force", j, "right")] = q_right
    data[channel("mesh_force", 1)] = np.ones_like(t)
    data[channel("pinion_angular_acceleration", 1)] = np.zeros_like(t)
    data.update(extra or {})
    return histories_dataset(t, np.array(list(data.values())), list(data))


def test_q_over_p_is_taken_towards_the_wheels_own_flange():
    """A left wheel pushing its rail to the left (+y) and a right wheel pushing its rail to
    the right (-y) both climb; Q/P is s Q / P with P the total vertical force."""
    n = 200
    q = np.full(n, 10e3)
    p = np.full(n, 40e3)
    rows = dict((r[0], r[1]) for r in simulation_indices(_hist(q, p, q, p), CASE, 0.1, 1.0))
    assert rows["derailment_coefficient_max"] == pytest.approx(0.25)  # the left wheel
    rows = dict((r[0], r[1]) for r in simulation_indices(_hist(-q, p, -q, p), CASE, 0.1, 1.0))
    assert rows["derailment_coefficient_max"] == pytest.approx(0.25)  # now the right wheel
    # one wheel at a time: only the wheel pushing towards its own side climbs
    zero = np.zeros(n)
    for q_left, q_right, want in ((q, zero, 0.25), (zero, -q, 0.25), (-q, zero, 0.0),
                                  (zero, q, 0.0)):
        rows = dict((r[0], r[1]) for r in simulation_indices(_hist(q_left, p, q_right, p),
                                                             CASE, 0.1, 1.0))
        assert rows["derailment_coefficient_max"] == pytest.approx(want, abs=1e-12)
    assert rows["nadal_limit"] == pytest.approx(1.3416, abs=1e-4)


def test_wheel_load_reduction_is_against_the_wheels_own_mean():
    n = 1000
    t = np.arange(n) / n
    p = 30e3 * (1 + 0.2 * np.sin(2 * np.pi * 5 * t))  # mean 30 kN, not m g / 8
    rows = dict((r[0], r[1]) for r in simulation_indices(
        _hist(np.zeros(n), p, np.zeros(n), p), CASE, 0.1, 1.0))
    assert rows["wheel_load_reduction_rate_max"] == pytest.approx(0.2, rel=1e-3)


def test_wheel_vertical_force_rms_of_known_histories():
    """Each wheel a sine of its own amplitude over whole periods about its own mean: its RMS
    about the mean is A / sqrt(2) (the means, 40 kN and 35 kN, left out); the index averages
    them over the eight wheels, takes the largest, and averages wheelset 1's two."""
    n = 1000
    t = np.arange(n) / n
    amplitude = {(j, side): 1e3 * (j + (0.5 if side == "right" else 0.0))
                 for j in range(1, 5) for side in ("left", "right")}
    data = {}
    for (j, side), a in amplitude.items():
        mean = 40e3 if side == "left" else 35e3
        data[channel("wheel_vertical_force", j, side)] = mean + a * np.sin(2 * np.pi * 3 * t)
        data[channel("wheel_lateral_force", j, side)] = np.zeros(n)
    data[channel("mesh_force", 1)] = np.ones(n)
    data[channel("pinion_angular_acceleration", 1)] = np.zeros(n)
    hist = histories_dataset(t, np.array(list(data.values())), list(data))
    rows = {q: (v, u) for q, v, u in simulation_indices(hist, CASE, 0.1, 1.0)}
    a = np.array(list(amplitude.values())) / math.sqrt(2)
    rel = 1e-15  # measured 2.2e-16 (one rounding)
    assert rows["wheel_vertical_force_rms"] == (pytest.approx(a.mean(), rel=rel), "N")
    assert rows["wheel_vertical_force_rms_max"][0] == pytest.approx(4.5e3 / math.sqrt(2),
                                                                     rel=rel)
    assert rows["wheel_vertical_force_rms_wheelset_1"][0] == pytest.approx(
        (1e3 + 1.5e3) / 2 / math.sqrt(2), rel=rel)


def test_pinion_rms_of_known_histories():
    """Two pinions, sines over whole periods about their means: the mesh force RMS is the
    mean of A / sqrt(2) over the pinions, the angular acceleration's the largest pinion's."""
    n = 1000
    t = np.arange(n) / n
    wave = np.sin(2 * np.pi * 4 * t)
    p = np.full(n, 40e3)
    hist = _hist(np.zeros(n), p, np.zeros(n), p, {
        channel("mesh_force", 1): 20e3 + 2e3 * wave, channel("mesh_force", 2): 18e3 + 5e3 * wave,
        channel("pinion_angular_acceleration", 1): 30.0 * wave,
        channel("pinion_angular_acceleration", 2): 1.0 + 10.0 * wave})
    rows = {q: (v, u) for q, v, u in simulation_indices(hist, CASE, 0.1, 1.0)}
    rel = 2e-15  # measured 4.4e-16
    assert rows["mesh_force_rms"] == (pytest.approx(3.5e3 / math.sqrt(2), rel=rel), "N")
    assert rows["pinion_angular_acceleration_rms"] == (
        pytest.approx(30.0 / math.sqrt(2), rel=rel), "rad/s^2")


def test_rack_fastener_indices_of_known_histories():
    """Two pinions' fasteners over whole periods: -3 kN +- 2 kN sine and -1 kN +- 4 kN
    cosine (longitudinal), the vertical a constant -2.5 kN: largest |F| 5 kN (3 + 2; 1 + 4),
    mean the average of the means, RMS about each mean A / sqrt(2) averaged."""
    n = 1000
    t = np.arange(n) / n
    p = np.full(n, 40e3)
    hist = _hist(np.zeros(n), p, np.zeros(n), p, {
        channel("rack_fastener_longitudinal_force", 1): -3e3 + 2e3 * np.sin(2 * np.pi * 4 * t),
        channel("rack_fastener_longitudinal_force", 2): -1e3 + 4e3 * np.cos(2 * np.pi * 4 * t),
        channel("rack_fastener_vertical_force", 1): np.full(n, -2.5e3),
        channel("rack_fastener_vertical_force", 2): np.full(n, -2.5e3),
        channel("mesh_force", 2): np.ones(n), channel("pinion_angular_acceleration", 2): t})
    rows = {q: (v, u) for q, v, u in simulation_indices(hist, CASE, 0.1, 1.0)}
    assert rows["rack_fastener_longitudinal_force_max"][0] == pytest.approx(5e3)
    assert rows["rack_fastener_longitudinal_force_mean"][0] == pytest.approx(-2e3)
    assert rows["rack_fastener_longitudinal_force_rms"][0] == pytest.approx(
        (2e3 + 4e3) / 2 / math.sqrt(2))
    assert rows["rack_fastener_vertical_force_max"] == (pytest.approx(2.5e3), "N")
    assert rows["rack_fastener_vertical_force_rms"][0] == pytest.approx(0.0, abs=1e-9)
    assert {"rack_fastener_longitudinal_force", "rack_fastener_vertical_force"} <= set(
        INDEX_VARIABLES)
    # the lumped track has no fasteners: no such rows
    rows = {q for q, _, _ in simulation_indices(_hist(np.zeros(n), p, np.zeros(n), p), CASE,
                                                0.1, 1.0)}
    assert not any(q.startswith("rack_fastener") for q in rows)


def test_index_variables_are_all_the_indices_read():
    """A sweep records only INDEX_VARIABLES (rackdyn.rom.analysis.operating_points.run_points):
    the indices of those histories must be those of the full histories, value for value,
    and fewer channels must actually be recorded."""
    kw = dict(duration=1.0, settling_time=0.1, progress=False)
    full = simulate_batch(CASE, series(), 0.1, 30 / 3.6, **kw)[0]
    part = simulate_batch(CASE, series(), 0.1, 30 / 3.6, channels=INDEX_VARIABLES, **kw)[0]
    assert 1 < len(part.channels) < len(full.channels)
    want = simulation_indices(full.histories, CASE, 0.1, 30 / 3.6)
    got = simulation_indices(part.histories, CASE, 0.1, 30 / 3.6)
    assert [q for q, _, _ in got] == [q for q, _, _ in want]
    assert [v for _, v, _ in got] == [v for _, v, _ in want]
