"""A grade varying along the track in the dynamics (rackdyn.rom.dynamics.alignment): vertical
curves run through, checked against the hand geometry (the versine a^2 / (2 R_v) of a frame
pinion at the bogie centre, none for an axle-mounted one), the longitudinal balance
m g sin theta(s) and the vertical balance m (g cos theta + v^2 / R_v)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.dynamics.alignment import AlignmentTerms, TrackAlignment, chord_heights
from rackdyn.rom.dynamics.simulate import prepare, simulate_batch
from rackdyn.rom.route.alignment import PiecewiseLinear
from rackdyn.rom.vehicle.bodies import build_vehicle

LUMPED = default_case().replace("track", model="lumped")
SLOW = 3.0  # m/s: v^2 / R_v = 0.018 m/s^2 on R_v = 500 m, 0.2 % of g (centripetal negligible)
HALF_WHEELBASE = 0.5 * LUMPED.vehicle.bogie_wheelbase  # a = 1.1 m


def _run(case, g1, g2, radius, speed, centre, after=25.0, **kw):
    al = TrackAlignment.vertical_curve(g1, g2, radius, centre)
    length = radius * abs(math.atan(g2) - math.atan(g1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = simulate_batch(case, 1e9, g1, speed, alignment=al, irregularity=False,
                             progress=False, settling_time=0.2,
                             duration=(centre + 0.5 * length + after) / speed, **kw)[0]
    return run, al, length


def _before(t, s, centre, length):
    """Samples after the settling and before the leading wheelset (x = 6.1 m) reaches the
    curve."""
    return (t > 0.2) & (s + 6.2 < centre - 0.5 * length)


def _after(s, centre, length):
    """Samples 2 m after the trailing wheelset (x = -6.1 m) has left the curve."""
    return s - 6.2 > centre + 0.5 * length + 2.0


def _depth_change(run, al, case, centre, length):
    """Per pinion the mean lift [m] while its carrier's wheelsets are inside the vertical
    curve, less the lift the change of tractive force gives (the lift's change between the
    two grades, linear in the vehicle's mean sin theta): the geometric part."""
    h = run.histories
    t, s = h.time.values, h.reference_position.values
    veh = build_vehicle(case)
    lift = h.pinion_lift.transpose("pinion", "time").values
    theta = al.theta(s[:, None] + veh.body_x[None, :])
    msin = (veh.body_mass * np.sin(theta)).sum(1) / veh.body_mass.sum()
    before, end = _before(t, s, centre, length), _after(s, centre, length)
    out = []
    for j, pin in enumerate(veh.pinions):
        load = (lift[j, end].mean() - lift[j, before].mean()) / (msin[end].mean()
                                                                 - msin[before].mean())
        geo = lift[j] - lift[j, before].mean() - load * (msin - msin[before].mean())
        xb = veh.body_x[pin.carrier]
        inside = ((s + xb - HALF_WHEELBASE > centre - 0.5 * length + 0.5)
                  & (s + xb + HALF_WHEELBASE < centre + 0.5 * length - 0.5))
        out.append(float(geo[inside].mean()))
    return np.array(out)


@pytest.fixture(scope="module")
def sag():
    centre = 30.0
    run, al, length = _run(LUMPED, 0.2, 0.25, 500.0, SLOW, centre)
    return run, al, length, centre


def test_chord_heights_closed_form():
    """On a constant vertical curve Z = kappa_v x^2 / 2 and dZ/ds = 0 (exact integrals)."""
    al = TrackAlignment.vertical_curve(0.1, 0.2, 400.0, 0.0)
    kv = 1.0 / 400.0
    x = np.array([-6.1, -3.9, 0.0, 3.9, 6.1])
    z, dz = chord_heights(al, np.array([[0.0]]), x)
    np.testing.assert_allclose(z[0], 0.5 * kv * x * x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dz[0], 0.0, atol=1e-15)


def test_uniform_tilt_is_rigid():
    """The chord coordinates of a uniform tilt c (pitch c, z -c x, x c h: the vertical chord's
    convention, rackdyn.rom.dynamics.alignment) do no work on the suspension: a rigid motion
    of the vehicle model (its stiffness is the independent reference)."""
    veh = build_vehicle(LUMPED)
    q = np.zeros(veh.n_dof)
    c = 1e-3
    for i in range(len(veh.body_mass)):
        q[veh.dof(i, "pitch")] = c
        q[veh.dof(i, "z")] = -c * veh.body_x[i]
        q[veh.dof(i, "x")] = c * veh.body_z[i]
    f = veh.stiffness @ q
    assert np.abs(f).max() < 1e-9 * np.abs(veh.stiffness).max() * c  # measured 0


def test_constant_grade_is_the_base_run():
    """An alignment at the base grade everywhere changes nothing (to round-off), and a run
    without one takes the system's own F_0 (the compiled loops' default path)."""
    kw = dict(duration=0.3, settling_time=0.05, irregularity=True, progress=False, seed=3)
    base = simulate_batch(LUMPED, 1e9, 0.2, 8.0, **kw)[0]
    flat = TrackAlignment(PiecewiseLinear(np.array([0.0]), np.array([math.atan(0.2)])))
    same = simulate_batch(LUMPED, 1e9, 0.2, 8.0, alignment=flat, **kw)[0]
    a, b = base.histories.mesh_force.values, same.histories.mesh_force.values
    assert np.abs(a - b).max() < 1e-12 * np.abs(a).max()  # measured 2.4e-13 relative


def test_step_forces_equal_the_systems_own():
    """The compiled loop given F_0 per step (the alignment's path) with F_0 + dF at every step
    runs the same bits as a system whose own F_0 is F_0 + dF."""
    from rackdyn.rom.dynamics.integrator import integrate

    kw = dict(duration=0.1, settling_time=0.02, seed=1)
    prep = prepare(LUMPED, 1e9, [0.2], [8.0], **kw)
    rng = np.random.default_rng(0)
    df = np.zeros_like(prep.kernel.constant_force)
    df[:, :42] = 50.0 * rng.standard_normal((1, 42))
    state0 = np.stack([eq.state for eq in prep.equilibria])

    def given(steps, off, f0):
        return np.repeat((f0 + df)[None], len(steps), axis=0)

    s1 = state0.copy()
    _, out1 = integrate(prep.kernel, s1, prep.time_step, prep.n_steps, prep.offsets,
                        prep.record_start, prep.record_every, forces=given)
    prep.kernel.constant_force[...] += df
    prep.kernel._vehicle = None
    s2 = state0.copy()
    _, out2 = integrate(prep.kernel, s2, prep.time_step, prep.n_steps, prep.offsets,
                        prep.record_start, prep.record_every)
    assert np.array_equal(out1, out2)
    assert np.array_equal(s1, s2)


def test_frame_pinion_versine_over_sag_and_crest(sag):
    """The bogie frame rides on the chord through its wheelsets: its centre pinion sits
    a^2 / (2 R_v) higher (shallower) over a sag, lower over a crest (hand: 1.21 mm)."""
    run, al, length, centre = sag
    hand = HALF_WHEELBASE**2 / (2.0 * 500.0)
    geo = _depth_change(run, al, LUMPED, centre, length)
    # the trailing bogie: measured 1.2076 mm (0.2 %); the leading one 1.101 mm (9.0 %): its lift's
    # share of the tractive force changes with the car body's weight transfer, which the single
    # coefficient of the two grades does not follow
    assert geo[1] == pytest.approx(hand, rel=0.01)
    assert geo[0] == pytest.approx(hand, rel=0.12)
    crest, al_c, _ = _run(LUMPED, 0.25, 0.2, 500.0, SLOW, centre)
    geo_c = _depth_change(crest, al_c, LUMPED, centre, length)
    assert geo_c[1] == pytest.approx(-hand, rel=0.01)  # measured -1.2180 mm (0.66 %)


def test_axle_pinion_depth_unchanged():
    """An axle-mounted pinion sits on its axle, where the chord meets the track: no change of
    depth (the frame pinion's would be 1.21 mm)."""
    case = LUMPED.replace("vehicle", pinion_mounting="axle")
    run, al, length = _run(case, 0.2, 0.25, 500.0, SLOW, 30.0)
    geo = _depth_change(run, al, case, 30.0, length)
    assert np.abs(geo).max() < 0.05e-3  # measured 0.016 mm


def _grade_balance(run, al, case, grade0):
    """(t [s], s [m], the change of the weight's component along the track from the base grade
    grade0, sum m_i g (sin theta(X_i) - sin theta_0) [N], the pinions' tangential force [N])
    of a run."""
    h = run.histories
    t, s = h.time.values, h.reference_position.values
    veh = build_vehicle(case)
    theta = al.theta(s[:, None] + veh.body_x[None, :])
    bal = (veh.body_mass * GRAVITY * (np.sin(theta) - math.sin(math.atan(grade0)))).sum(1)
    return t, s, bal, h.mesh_tangential_force.sum("pinion").values


def test_mesh_force_follows_the_grade(sag):
    """The pinions' tangential force changes with the weight's component along the track,
    sum m_i g sin theta(X_i), along the curve (4 m windows) and after it."""
    run, al, length, centre = sag
    t, s, bal, fm = _grade_balance(run, al, LUMPED, 0.2)
    fm = fm - fm[_before(t, s, centre, length)].mean()
    change = bal.max()  # 13.19 kN from 200 to 250 permille
    for w0 in np.arange(centre - 0.5 * length - 6.0, centre + 0.5 * length + 10.0, 4.0):
        k = (s >= w0) & (s < w0 + 4.0)
        assert abs((fm[k] - bal[k]).mean()) < 0.02 * change  # measured 1.44 % at most
    end = _after(s, centre, length)
    assert fm[end].mean() == pytest.approx(bal[end].mean(), rel=4e-4)  # measured 8.0e-5


def test_feed_forward_follows_the_grade(sag):
    """The drives' feed-forward follows the grade, so the speed controller does not carry the
    13 kN change: the position deviation stays small through the sag (measured 9.3 mm at most,
    from the curve's dynamics; with the feed-forward at the base grade the PI carries the change
    and lags by 41 mm, with its change of the wrong sign by 78 mm). A bound, not a reference:
    the controller's lag is the code's own."""
    run = sag[0]
    assert np.abs(run.histories.position_deviation.values).max() < 0.02


def test_vertical_balance_with_centripetal_force():
    """Inside a vertical curve the wheels and the mesh carry sum m_i (g cos theta_i +
    v^2 / R_v) (sag, 30 km/h, R_v = 300 m: v^2 / R_v = 0.23 m/s^2, 2.4 % of the load)."""
    v, radius = 30.0 / 3.6, 300.0
    g1, g2 = 0.2, 0.3
    length = radius * (math.atan(g2) - math.atan(g1))
    centre = 10.0 + 0.5 * length
    run, al, _ = _run(LUMPED, g1, g2, radius, v, centre, after=10.0)
    h = run.histories
    s = h.reference_position.values
    veh = build_vehicle(LUMPED)
    x = s[:, None] + veh.body_x[None, :]
    hand = (veh.body_mass * (GRAVITY * np.cos(al.theta(x)) + v * v
                             * al.vertical_curvature(x))).sum(1)
    sa = math.sin(pinion_rack_geometry(LUMPED).pressure_angle)
    total = (h.wheel_vertical_force.sum(["wheelset", "side"]).values
             + sa * h.mesh_force.sum("pinion").values)
    inside = (s - 6.1 > centre - 0.5 * length + 1.0) & (s + 6.1 < centre + 0.5 * length - 1.0)
    assert total[inside].mean() == pytest.approx(hand[inside].mean(), rel=4e-3)  # 8.5e-4
    without = (veh.body_mass * GRAVITY * np.cos(al.theta(x))).sum(1)
    assert abs(total[inside].mean() / without[inside].mean() - 1.0) > 0.015  # 2.5 %


def test_flexible_track_vertical_curve():
    """The default, flexible track: the trailing frame pinion's versine and the mesh force's
    balance after the curve (a shorter curve than the lumped tests')."""
    case = default_case()
    radius, centre = 300.0, 18.0
    run, al, length = _run(case, 0.2, 0.23, radius, SLOW, centre, after=16.0)
    geo = _depth_change(run, al, case, centre, length)
    hand = HALF_WHEELBASE**2 / (2.0 * radius)
    assert geo[1] == pytest.approx(hand, rel=0.03)  # measured 1.0 %
    t, s, bal, fm = _grade_balance(run, al, case, 0.2)
    end, before = _after(s, centre, length), _before(t, s, centre, length)
    assert fm[end].mean() - fm[before].mean() == pytest.approx(bal[end].mean(), rel=2e-3)  # 4.8e-4


def test_alignment_refusals():
    with pytest.raises(ValueError, match="grade_angle"):
        TrackAlignment(PiecewiseLinear(np.array([0.0]), np.array([0.6])))
    with pytest.raises(ValueError, match="radius"):
        TrackAlignment.vertical_curve(0.1, 0.2, -5.0, 0.0)
    sys_ = prepare(LUMPED, 1e9, [0.2], [8.0], duration=0.01, settling_time=0.0).systems[0]
    with pytest.raises(ValueError, match="alignment"):
        AlignmentTerms(sys_, "flat")
