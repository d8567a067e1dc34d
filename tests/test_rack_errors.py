"""The rack's geometric errors as an excitation (rackdyn.rom.track.rack_errors).

References: the Fourier series of a sawtooth (the bars' thermal expansion about their middles)
and of the pitch mean (a sinc), the joint's pitch against the tolerance, the straight height
between the joints, the lines at n v / L_bar in the simulated mesh force, and the ideal rack
with zero tolerances, bit for bit.
"""

import math

import numpy as np
import pytest
from quiet_calls import quiet
from rackdyn.fem.lamellae import lamella_curves
from rackdyn.meshes.case import CaseError, default_case, load_case
from rackdyn.rom.analysis.spectra import amplitude_spectrum
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.stiffness.model import fit_curve
from rackdyn.rom.track.rack_errors import rack_errors

V30 = 30 / 3.6
LUMPED = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)


@pytest.fixture(scope="module")
def series():
    return fit_curve(quiet(lamella_curves, LUMPED, "analytical").total, LUMPED)


def _run(case, series, duration, **kw):
    kw.setdefault("irregularity", False)
    return quiet(simulate, case, series, grade=0.1, speed=V30, duration=duration,
                  progress=False, settling_time=0.5, **kw)


def test_ideal_rack_without_errors():
    assert rack_errors(default_case()) is None
    assert rack_errors(LUMPED.replace("rack", bar_length=3.6, error_seed=7)) is None


def test_zero_tolerances_are_the_ideal_rack_bit_for_bit(series):
    """Bar length and seed changed, every tolerance 0: the run is the default's, bit for bit."""
    a = _run(LUMPED, series, 0.3, irregularity=True)
    b = _run(LUMPED.replace("rack", bar_length=3.6, error_seed=7), series, 0.3,
             irregularity=True)
    np.testing.assert_array_equal(a.record, b.record)


def test_thermal_sawtooth_against_its_fourier_series():
    """dT = 30 K: each bar expands about its middle, u = alpha dT (x - c); its pitch mean has
    the orders n / L_b of a sawtooth, alpha dT L_b / (pi n), times the mean's
    sin(pi n p / L_b) / (pi n p / L_b)."""
    case = LUMPED.replace("rack", temperature_difference=30.0)
    err = rack_errors(case)
    L, p, s = err.bar_length, err.pitch, 12e-6 * 30.0
    x = np.arange(0.0, 10 * L, L / 4000)  # ten bars, whole periods
    e, de = err.pitch_error(0, x)
    c = np.fft.rfft(e) / x.size * 2
    for n in (1, 2, 3, 5):
        arg = math.pi * n * p / L
        ref = s * L / (math.pi * n) * math.sin(arg) / arg
        assert abs(c[10 * n]) == pytest.approx(ref, rel=1e-5)  # measured 6.9e-8 .. 1.7e-6
    # the joint closes by alpha dT (L_b - p) across one pitch, the slope inside a bar is s
    j = err.joint_origins[0] + 3 * L
    ends, _ = err.pitch_error(0, np.array([j - p / 2, j + p / 2]))
    assert ends[0] - ends[1] == pytest.approx(s * (L - p), rel=1e-9)
    inside = np.abs(((x - err.joint_origins[0]) % L) - L / 2) < L / 2 - p
    np.testing.assert_allclose(de[inside], s, rtol=1e-9)


def test_joint_pitch_errors_within_the_tolerance():
    """Bars placed within +-tau/2: across every joint the pitch deviates by at most tau, with
    the triangular distribution of a difference of two uniform positions; the step is a
    straight ramp over one pitch."""
    tau = 0.5e-3
    err = rack_errors(LUMPED.replace("rack", joint_pitch_tolerance=tau))
    L, p = err.bar_length, err.pitch
    joints = err.joint_origins[0] + L * np.arange(1, 2001)
    before = err.tooth_displacement(0, joints - 1e-6)
    after = err.tooth_displacement(0, joints + 1e-6)
    gap = after - before
    assert np.max(np.abs(gap)) <= tau
    assert np.max(np.abs(gap)) > 0.9 * tau  # measured 0.980
    # the difference of two uniform positions is triangular on [-tau, tau]: E|gap| = tau / 3
    # (standard error over 2000 joints 0.0053 tau)
    assert np.mean(np.abs(gap)) == pytest.approx(tau / 3, rel=0.03)  # measured +4.9e-3
    assert abs(np.mean(gap)) < 0.01 * tau  # measured 4.8e-5 tau (the sum telescopes)
    # the mesh's error: u before the joint, u after it, a straight ramp over one pitch between
    k = 5
    xs = joints[k] + np.linspace(-p / 2, p / 2, 11)
    e, _ = err.pitch_error(0, xs)
    np.testing.assert_allclose(e, before[k] + (after[k] - before[k]) * np.linspace(0, 1, 11),
                               rtol=0, atol=1e-12 * tau + 1e-15)
    # the same seed gives the same bars whatever the run; another seed others
    err2 = rack_errors(LUMPED.replace("rack", joint_pitch_tolerance=tau, error_seed=2))
    assert not np.allclose(err2.tooth_displacement(0, joints + 1e-6), after)
    np.testing.assert_array_equal(err.tooth_displacement(0, joints[:10] + 1e-6), after[:10])


def test_height_straight_between_joints():
    tau = 1e-3
    err = rack_errors(LUMPED.replace("rack", height_tolerance=tau))
    L = err.bar_length
    joints = err.joint_origins[0] + L * np.arange(-3, 300)
    z, _ = err.height(joints)
    assert np.max(np.abs(z)) <= tau
    assert np.max(np.abs(z)) > 0.98 * tau  # measured 0.9974
    mid, slope = err.height(joints[:-1] + 0.5 * L)
    np.testing.assert_allclose(mid, 0.5 * (z[:-1] + z[1:]), rtol=1e-12)
    np.testing.assert_allclose(slope, np.diff(z) / L, rtol=1e-12)


def test_abt_joints_staggered_by_half_a_bar():
    err = rack_errors(load_case("examples/abt_two_lamellae.toml")
                      .replace("rack", joint_pitch_tolerance=0.5e-3))
    L, p = err.bar_length, err.pitch
    assert err.joint_origins[1] - err.joint_origins[0] == pytest.approx(L / 2 + p / 2,
                                                                         rel=1e-12)


def test_bar_length_refused_on_the_flexible_track_and_off_the_pitch():
    case = default_case().replace("rack", bar_length=3.6, joint_pitch_tolerance=0.5e-3)
    with pytest.raises(ValueError, match="bar_length_mm = 3600 is not allowed with"):
        rack_errors(case)
    with pytest.raises(CaseError, match="bar_length_mm = 2450 is not a whole number"):
        default_case().replace("rack", bar_length=2.45, height_tolerance=1e-3)
    default_case().replace("rack", bar_length=2.45)  # read only with an error set


def test_the_line_at_v_over_bar_length_in_the_mesh_force(series):
    """dT = 30 K (each joint 0.83 mm closer): the mesh force has lines at v / L_b and its
    third order, each the peak of its band (n +- 1/2) v / L_b and far above the ideal rack's
    spectrum there."""
    ideal = _run(LUMPED, series, 4.0)
    warm = _run(LUMPED.replace("rack", temperature_difference=30.0), series, 4.0)
    fb = V30 / 2.4
    spectra = []
    for r in (ideal, warm):
        f, a = amplitude_spectrum(r.histories["mesh_force"].sel(pinion=1).values,
                                  float(r.time[1] - r.time[0]))
        spectra.append(a)
    df = f[1] - f[0]
    for n, gain in ((1, 12.0), (3, 8.0)):  # measured 58x and 39x the ideal rack's
        band = (f > (n - 0.5) * fb) & (f < (n + 0.5) * fb)
        peak = f[band][np.argmax(spectra[1][band])]
        assert abs(peak - n * fb) <= df
        near = np.abs(f - n * fb) <= 2 * df
        assert spectra[1][near].max() > gain * spectra[0][near].max()


def test_error_offsets_compress_the_mesh_as_a_displaced_rack():
    """The offsets added to the mesh channels: cos(alpha) e(x) + sin(alpha) z(x) on the
    transmission error, and its time derivative (the fade-in's factor f and rate r: f (de/dx
    v) + r e) on its rate, at x = s(t) + x_pinion (s = v t here); the height also on the lift
    dz = z_c - z_rack (minus the rack's rise) and its rate; one mesh per lamella: each lamella's
    own."""
    from rackdyn.rom.track.rack_errors import add_rack_error_offsets

    case = LUMPED.replace("rack", joint_pitch_tolerance=0.5e-3, temperature_difference=20.0,
                          height_tolerance=1e-3)
    err = rack_errors(case)
    alpha = case.gear.pressure_angle
    t = np.linspace(0.0, 1.0, 7)
    v = np.array([5.0, 8.0])
    pin = np.array([4.0, -4.0])
    fac, rate = np.linspace(0.2, 1.0, 7), np.linspace(0.5, 0.0, 7)
    s_ref, v_ref = t[:, None] * v[None, :], np.broadcast_to(v, (7, 2))
    out = np.zeros((7, 2, 24))
    add_rack_error_offsets(out, s_ref, v_ref, pin, err, alpha,
                           {"MD": 3, "MR": 8, "EJ": 12, "EJR": 16, "LZ": 20, "LZR": 22,
                            "lamellae": 1}, (fac, rate))
    for b in range(2):
        for j in range(2):
            x = v[b] * t + pin[j]
            e, de = err.pitch_error(0, x)
            z, dz = err.height(x)
            d = math.cos(alpha) * e + math.sin(alpha) * z
            dd = math.cos(alpha) * de + math.sin(alpha) * dz
            np.testing.assert_allclose(out[:, b, 3 + j], fac * d, rtol=1e-12, atol=1e-18)
            np.testing.assert_allclose(out[:, b, 8 + j], fac * dd * v[b] + rate * d,
                                       rtol=1e-12, atol=1e-18)
            np.testing.assert_allclose(out[:, b, 20 + j], -fac * z, rtol=1e-12, atol=1e-18)
            np.testing.assert_allclose(out[:, b, 22 + j], -(fac * dz * v[b] + rate * z),
                                       rtol=1e-12, atol=1e-18)
    assert np.count_nonzero(out[:, :, 12:20]) == 0
    abt = load_case("examples/abt_two_lamellae.toml").replace(
        "track", model="lumped").replace("rack", joint_pitch_tolerance=0.5e-3)
    err2 = rack_errors(abt)
    out = np.zeros((7, 2, 20))
    add_rack_error_offsets(out, s_ref, v_ref, pin, err2, alpha,
                           {"MD": 0, "MR": 2, "EJ": 4, "EJR": 8, "lamellae": 2}, (fac, rate))
    for j in range(2):  # pinion j, lamella m at EJ + 2 j + m
        x = v[1] * t + pin[j]
        for m in range(2):
            e = err2.pitch_error(m, x)[0]
            np.testing.assert_allclose(out[:, 1, 4 + 2 * j + m], fac * math.cos(alpha) * e,
                                       rtol=1e-12, atol=1e-18)
    assert np.count_nonzero(out[:, :, 0:4]) == 0  # no height error here: nothing on MD, MR
    # the lateral offset: the rack's own plus the track's alignment, faded in, on KW
    lat = LUMPED.replace("rack", lateral_tolerance=2e-3)
    err3 = rack_errors(lat)
    out = np.zeros((7, 2, 20))
    add_rack_error_offsets(out, s_ref, v_ref, pin, err3, alpha,
                           {"MD": 0, "MR": 2, "EJ": 4, "EJR": 4, "KW": 6, "n_kw": 2,
                            "lamellae": 1}, (fac, rate), lambda x: 1e-3 * np.sin(x))
    for j in range(2):
        x = v[0] * t + pin[j]
        np.testing.assert_allclose(out[:, 0, 6 + j],
                                   fac * (err3.lateral(x)[0] + 1e-3 * np.sin(x)),
                                   rtol=1e-12, atol=1e-18)


def test_contact_width_factor_plain_formula():
    from rackdyn.rom.contact.lamella_mesh import contact_width_factor

    assert contact_width_factor(0.0, 0.0, 0.06) == 1.0
    assert contact_width_factor(-0.003, 0.001, 0.06) == pytest.approx(1 - 0.002 / 0.06,
                                                                      rel=1e-15)
    assert contact_width_factor(0.0009, 0.001, 0.06) == 1.0  # within the overhang
    assert contact_width_factor(0.08, 0.0, 0.06) == 0.0  # off the rack


def test_lateral_offset_narrows_the_contact(series):
    """Lateral tolerance 2 mm, no overhang, smooth track (the pinion stays on the track's
    centre to micrometres): the run's mesh stiffness is the table's times
    1 - |y_rack(x)| / width at the pinion's position (Strub: 60 mm; Abt: discs of 30 and
    20 mm, each losing its share); with an overhang above every offset the run is the ideal
    rack's, bit for bit."""
    from rackdyn.fem.lamellae import lamella_curves as curves_of
    from rackdyn.rom.contact.lamella_mesh import lamella_stiffness
    from rackdyn.rom.stiffness.lamellae import lamella_series

    case = LUMPED.replace("rack", lateral_tolerance=2e-3)
    h = _run(case, series, 2.0).histories
    x = h["pinion_rack_position"].sel(pinion=1).values
    w = h["mesh_stiffness"].sel(pinion=1).values / series.evaluate_space(x)
    ref = 1 - np.abs(rack_errors(case).lateral(x)[0]) / 0.06
    assert w.min() < 0.99  # measured 0.974
    assert np.max(np.abs(w - ref)) < 5e-4  # measured 9.4e-5
    abt = (load_case("examples/abt_two_lamellae.toml").replace("track", model="lumped")
           .replace("operation", lumped_time_step=1e-4)
           .replace_sections({"rack": {"lateral_tolerance": 2e-3,
                                       "lamella_thickness": (0.030, 0.020)}}))
    k = lamella_stiffness(lamella_series(quiet(curves_of, abt, "analytical"), abt), abt)
    h = _run(abt, k, 2.0).histories
    x = h["pinion_rack_position"].sel(pinion=1).values
    kl = k.effective(x)  # each disc loses the same width, its own share of it
    y = np.abs(rack_errors(abt).lateral(x)[0])
    ref = (kl[0] * (1 - y / 0.030) + kl[1] * (1 - y / 0.020)) / kl.sum(axis=0)
    w = h["mesh_stiffness"].sel(pinion=1).values / kl.sum(axis=0)
    assert np.max(np.abs(w - ref)) < 1.1e-3  # measured 2.3e-4 (one width for both: 1.4e-2)
    a = _run(LUMPED, series, 0.3, irregularity=True)
    b = _run(LUMPED.replace("rack", lateral_tolerance=2e-3, pinion_face_overhang=50e-3),
             series, 0.3, irregularity=True)
    np.testing.assert_array_equal(a.record, b.record)


def test_lateral_channel_is_the_rack_against_the_pinion():
    """The loop's lateral channel KW: the rack's offset (the offsets) minus the pinion's
    lateral displacement at the rack's pitch line. The bogie moved 1 m left puts the rack 1 m
    right of its pinion; the bogie rolled by phi moves the pinion's contact, h below the
    bogie's centre of gravity, by +h phi (u = theta x r)."""
    from rackdyn.rom.dynamics.system import build_system

    case = LUMPED.replace("rack", lateral_tolerance=2e-3)
    sys = build_system(case, 0.1, V30, 1e9)
    lay = sys.layout
    assert lay.n_kw == 2 and build_system(LUMPED, 0.1, V30, 1e9).layout.n_kw == 0
    col = sys.kinematics[: lay.n, lay.KW.start]  # pinion 1, on the front bogie
    h = case.vehicle.bogie_cg_height - case.track.rack_pitch_line_height
    assert col[sys.dof("bogie_1.y")] == pytest.approx(-1.0, rel=1e-15)
    assert col[sys.dof("bogie_1.roll")] == pytest.approx(-h, rel=1e-12)
    assert col[sys.dof("bogie_2.y")] == 0.0 and np.count_nonzero(sys.kinematics[lay.n:,
                                                                              lay.KW.start]) == 0


def test_error_offsets_follow_the_reference_position_of_a_stop():
    """In a stop the pinion's rack position is the reference s(t) + x_pinion (the speed falls),
    not v t: the pitch error's offset on the transmission error of a braked descent is
    f cos(alpha) e(s(t) + x_pinion) with s(t) from rackdyn.rom.vehicle.motion.reference_at."""
    from rackdyn.rom.dynamics.simulate import prepare
    from rackdyn.rom.track.excitation import ramp
    from rackdyn.rom.vehicle.motion import reference_at

    base = LUMPED.replace("braking", mode="descent", event="emergency_stop",
                          stop_set_by="deceleration", hold_time=0.5)
    case = base.replace("rack", joint_pitch_tolerance=0.5e-3)
    kw = dict(duration=1.0, irregularity=False, settling_time=0.2, time_step=1e-4)
    with_err = prepare(case, 5e8, [0.2], [25 / 3.6], **kw)
    ideal = prepare(base, 5e8, [0.2], [25 / 3.6], **kw)
    lay = with_err.systems[0].layout
    steps = np.arange(0, with_err.n_steps, 2000)
    d = (with_err.offsets(steps)[:, 0, lay.MD.start]
         - ideal.offsets(steps)[:, 0, lay.MD.start])
    dt, t0 = with_err.time_step, -with_err.record_start * with_err.time_step
    times = t0 + steps * dt
    s = np.array([reference_at(t, with_err.systems[0].motion)[0] for t in times])
    assert abs(s[-1] - s[0]) < 0.9 * abs(25 / 3.6 * (times[-1] - times[0]))  # it slows down
    x = s + with_err.systems[0].pinion_x[0]
    fac = ramp(times, t0, 0.2)[0]
    err = rack_errors(case)
    np.testing.assert_allclose(d, fac * math.cos(case.gear.pressure_angle)
                               * err.pitch_error(0, x)[0], rtol=1e-9, atol=1e-15)
    assert np.abs(d).max() > 1e-5  # the error is there
