"""Curvature and cant along the track in the dynamics (rackdyn.rom.dynamics.alignment): the
constant curve is the special case (against the TrackCurve run), a long slow transition ends
in the steady curving (flange force, angle of attack), the unbalanced lateral force along a
transition against the route's cant deficiency (rackdyn.rom.route.alignment), and the cant's
twist as a rigid roll of the vehicle model."""

from __future__ import annotations

import numpy as np
import pytest
from quiet_calls import quiet
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.alignment import AlignmentTerms, TrackAlignment, chord_offsets
from rackdyn.rom.dynamics.curve import TrackCurve
from rackdyn.rom.dynamics.simulate import prepare, simulate_batch
from rackdyn.rom.route.alignment import (
    PiecewiseLinear,
    cant_deficiency,
    unbalanced_lateral_acceleration,
)
from rackdyn.rom.vehicle.bodies import build_vehicle

LUMPED = default_case().replace("track", model="lumped")
KW = dict(irregularity=False, progress=False, settling_time=0.2)
RADIUS, CANT = 200.0, 0.03  # m, rad (32 mm on metre gauge)
SPEED = 5.0  # m/s


@pytest.fixture(scope="module")
def steady():
    return quiet(simulate_batch, LUMPED, 1e9, 0.2, SPEED,
                  curve=TrackCurve(1.0 / RADIUS, CANT), duration=1.0, **KW)[0]


def test_constant_alignment_is_the_curve(steady):
    """kappa(X) = 1/R and phi(X) = phi everywhere on straight-track systems runs the
    TrackCurve's run (its statics are the steady curving): the same laws body by body
    (measured 2e-14 relative on the flange forces)."""
    const = TrackAlignment(None, PiecewiseLinear(np.array([0.0]), np.array([1.0 / RADIUS])),
                           PiecewiseLinear(np.array([0.0]), np.array([CANT])))
    same = quiet(simulate_batch, LUMPED, 1e9, 0.2, SPEED, alignment=const, duration=1.0,
                  **KW)[0]
    for var in ("wheelset_yaw", "flange_force", "wheel_lateral_force", "wheel_vertical_force"):
        a, b = steady.histories[var].values, same.histories[var].values
        assert np.abs(a - b).max() < 1e-9 * np.abs(a).max(), var


def test_long_transition_ends_in_steady_curving(steady):
    """After a 40 m transition at 5 m/s (straight to R = 200 m with 0.03 rad of cant) the
    leading flange force and the wheelsets' angles of attack are the steady curve's (measured
    8.3e-5 and 8.8e-5 relative on the two flange forces; on the yaw 6.1e-5 and 2.5e-4 on the
    bogies' leading wheelsets, 5.6e-4 and 4.4e-3 on the trailing ones' small yaw, still
    settling)."""
    length = 40.0
    tr = TrackAlignment.transition(5.0, length, 1.0 / RADIUS, CANT)
    run = quiet(simulate_batch, LUMPED, 1e9, 0.2, SPEED, alignment=tr,
                 duration=(5.0 + length + 20.0) / SPEED, **KW)[0]
    h = run.histories
    s = h.reference_position.values
    late = np.flatnonzero(s > 5.0 + length + 12.0)  # the whole vehicle 6 m into the curve
    for var, rel in (("flange_force", 4e-4), ("wheelset_yaw", 1e-2)):
        a = steady.histories[var].mean("time").values
        b = h[var].isel(time=late).mean("time").values
        big = np.abs(a) > 0.05 * np.abs(a).max()
        np.testing.assert_allclose(b[big], a[big], rtol=rel, err_msg=var)
    # along the transition the leading flange force grows with the curvature
    ff = h.flange_force.sel(wheelset=h.wheelset.values[0]).values
    ff = np.abs(ff).max(axis=-1) if ff.ndim > 1 else np.abs(ff)
    mid = (s > 5.0 + 0.4 * length) & (s < 5.0 + 0.6 * length)
    assert 0.0 < ff[mid].mean() < np.abs(steady.histories.flange_force.values).max()


def test_unbalanced_force_along_the_transition():
    """The lateral force the alignment puts on the vehicle, summed over its bodies (the
    suspension's share is internal and cancels), is -M a_q with a_q = g I / b_c from the
    route's cant deficiency I = b_c v^2 kappa / g - u at every body's own point of the
    transition (rackdyn.rom.route.alignment)."""
    prep = quiet(prepare, LUMPED, 1e9, [0.2], [SPEED], duration=0.01, settling_time=0.0)
    tr = TrackAlignment.transition(0.0, 30.0, 1.0 / RADIUS, CANT)
    terms = AlignmentTerms(prep.systems[0], tr)
    s = np.linspace(-10.0, 40.0, 51)
    f = terms.forces(s, np.full(s.size, SPEED))
    veh = build_vehicle(LUMPED)
    y = [veh.dof(i, "y") for i in range(len(veh.body_mass))]
    b_c = 1.06
    x = s[:, None] + veh.body_x[None, :]
    a_q = unbalanced_lateral_acceleration(
        cant_deficiency(SPEED, tr.curvature(x), b_c * tr.cant(x), b_c), b_c)
    np.testing.assert_allclose(f[:, y].sum(1), -(veh.body_mass * a_q).sum(1), rtol=1e-9,
                               atol=1e-6)


def test_uniform_roll_is_rigid():
    """The cant's chord coordinates of a uniform roll c (roll c, y -c h) do no work on the
    suspension: the rigid roll of the vehicle model about the track centre line."""
    veh = build_vehicle(LUMPED)
    q = np.zeros(veh.n_dof)
    c = 1e-3
    for i in range(len(veh.body_mass)):
        q[veh.dof(i, "roll")] = c
        q[veh.dof(i, "y")] = -c * veh.body_z[i]
    assert np.abs(veh.stiffness @ q).max() < 1e-9 * np.abs(veh.stiffness).max() * c


def test_chord_offsets_closed_form():
    """On a clothoid kappa = k' X from X = 0 the track's offset from its tangent at 0 is
    k' x^3 / 6 (the clothoid's cubic parabola) and its change with s is k' x^2 / 2."""
    rate = 1.0 / (200.0 * 40.0)
    al = TrackAlignment(None, PiecewiseLinear(np.array([0.0, 40.0]), np.array([0.0, 1 / 200])))
    x = np.array([1.0, 5.0, 12.0])
    y, dy = chord_offsets(al, np.array([[0.0]]), x)
    np.testing.assert_allclose(y[0], rate * x**3 / 6.0, rtol=1e-12)
    np.testing.assert_allclose(dy[0], rate * x**2 / 2.0, rtol=1e-12)


def test_transition_refusals():
    with pytest.raises(ValueError, match="curvature"):
        TrackAlignment(None, PiecewiseLinear(np.array([0.0]), np.array([0.5])))
    with pytest.raises(ValueError, match="without a law"):
        TrackAlignment()
    with pytest.raises(ValueError, match="length"):
        TrackAlignment.transition(0.0, 0.0, 0.01)


def test_cant_twist_unloads_by_hand():
    """A cant ramp phi' = 0.03 rad over 40 m (no curvature) twists the track under each bogie:
    relative to its frame the leading wheelset rolls by phi' a, the trailing one by -phi' a,
    so the primary springs (k per axle box, 2 b_p apart) move the wheel loads by
    dQ = 2 k a b_p^2 phi' / b_c in opposite senses on the two wheelsets (the left wheel of the
    leading one unloaded on a cant rising to the left ahead; hand: 1183 N). The change against
    the run without cant, leading minus trailing wheelset of each bogie, is -2 dQ: the bogie's
    own roll is common to both and cancels; the lateral load transfer of the unbalanced
    g phi, which differs between the wheelsets' creep forces, does not quite (measured 5.6 %
    and 8.1 % above the hand figure on the two bogies)."""
    length, phi = 40.0, CANT
    tr = TrackAlignment(None, None, PiecewiseLinear(np.array([5.0, 5.0 + length]),
                                                    np.array([0.0, phi])))
    kw = dict(duration=(5.0 + length) / 2.0, **KW)
    run = quiet(simulate_batch, LUMPED, 1e9, 0.2, 2.0, alignment=tr, **kw)[0]
    base = quiet(simulate_batch, LUMPED, 1e9, 0.2, 2.0, **kw)[0]
    s = run.histories.reference_position.values
    v = LUMPED.vehicle
    a, b_p, k = 0.5 * v.bogie_wheelbase, 0.5 * v.primary_spring_spacing, \
        v.primary_vertical_stiffness
    hand = 2.0 * k * a * b_p**2 * (phi / length) / 1.06
    on = np.flatnonzero((s - 6.2 > 5.0 + 2.0) & (s + 6.2 < 5.0 + length))  # all on the ramp
    q = (run.histories.wheel_vertical_force.isel(time=on).mean("time")
         - base.histories.wheel_vertical_force.isel(time=on).mean("time"))
    ws = run.histories.wheelset.values
    for lead, trail in ((ws[0], ws[1]), (ws[2], ws[3])):
        diff = float(q.sel(wheelset=lead, side="left") - q.sel(wheelset=trail, side="left"))
        assert diff == pytest.approx(-2.0 * hand, rel=0.15)


def test_sampled_forces_follow_the_exact_ones():
    """The loop's F_0 per step (:meth:`AlignmentTerms.step_forces`, evaluated every 1 cm of
    travel and linear between) against the force of every step, across a transition's and a
    vertical curve's ends at 0.3 mm per step (measured 1.2e-6 of the largest force)."""
    prep = quiet(prepare, LUMPED, 1e9, [0.2], [SPEED], duration=0.01, settling_time=0.0)
    knots = np.array([0.0, 20.0, 50.0, 80.0])
    al = TrackAlignment(PiecewiseLinear(knots, np.array([0.19, 0.19, 0.24, 0.24])),
                        PiecewiseLinear(knots, np.array([0.0, 0.0, 0.01, 0.01])),
                        PiecewiseLinear(knots, np.array([0.0, 0.0, 0.03, 0.03])))
    terms = AlignmentTerms(prep.systems[0], al)
    s = 18.0 + 3e-4 * np.arange(2000)
    v = np.full(s.size, SPEED)
    exact, sampled = terms.forces(s, v), terms.step_forces(s, v)
    assert np.abs(sampled - exact).max() < 6e-6 * np.abs(exact).max()
    np.testing.assert_array_equal(sampled[[0, -1]], exact[[0, -1]])
