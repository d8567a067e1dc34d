"""The alignment's chord terms (rackdyn.rom.dynamics.alignment.AlignmentTerms) against
numerical derivatives: the rates the terms give are d/dt = v d/ds of their positions, and the
part of F_0 that is odd in the speed is the suspension's damping on the chord's rate (a
vehicle moving along its chord at the chord's rate deflects no damper)."""

from __future__ import annotations

import warnings

import numpy as np
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.alignment import AlignmentTerms, TrackAlignment
from rackdyn.rom.dynamics.simulate import prepare
from rackdyn.rom.route.alignment import PiecewiseLinear

LUMPED = default_case().replace("track", model="lumped")
# grade 190 -> 240 permille over 20..80 m (a vertical curve of R_v = 1,200 m), curvature and
# cant ramping over the same stretch (a transition into R = 100 m, 0.03 rad of cant)
KNOTS = np.array([0.0, 20.0, 80.0, 100.0])
ALIGNMENT = TrackAlignment(PiecewiseLinear(KNOTS, np.array([0.19, 0.19, 0.24, 0.24])),
                           PiecewiseLinear(KNOTS, np.array([0.0, 0.0, 0.01, 0.01])),
                           PiecewiseLinear(KNOTS, np.array([0.0, 0.0, 0.03, 0.03])))
# reference positions with the bodies (at most 6.1 m from the centre) on both sides of the
# knots, none within 0.8 m of one
S = np.array([17.3, 23.1, 76.9, 82.7])
H = 1e-3  # m, central differences (the laws are polynomials of degree <= 3 in s near each S)
SPEED = 5.0  # m/s


def _terms():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prep = prepare(LUMPED, 1e9, [0.2], [SPEED], duration=0.01, settling_time=0.0)
    return AlignmentTerms(prep.systems[0], ALIGNMENT)


def _positions_and_rates(terms, s):
    v = np.full(s.size, SPEED)
    _, _, qv, dqv = terms.body_terms(s, v)
    _, _, ql, dql = terms.lateral_terms(s, v)
    return np.array(qv + ql), np.array(dqv + dql)  # (6 parts: x, z, pitch, y, roll, yaw)


def test_chord_rates_are_the_speed_times_the_change_along_the_track():
    terms = _terms()
    q_plus, _ = _positions_and_rates(terms, S + H)
    q_minus, _ = _positions_and_rates(terms, S - H)
    _, rates = _positions_and_rates(terms, S)
    numeric = SPEED * (q_plus - q_minus) / (2 * H)
    scale = np.abs(rates).max(axis=(1, 2), keepdims=True)
    assert np.all(scale > 0)
    # measured 9.1e-9 of the part's largest rate (y: the clothoid's cubic, h^2/6 of its third
    # derivative), 6.3e-10 (z), below 4e-11 (the others)
    assert np.all(np.abs(rates - numeric) <= 4.5e-8 * scale)


def test_the_part_of_f0_odd_in_speed_is_the_damping_on_the_chord_rate():
    """F_0(v) - F_0(-v) = 2 C dq^c/dt: gravity, the chord's spring part, the vertical curve's
    centripetal force and the unbalanced force are even in v; only the damper sees the
    chord's rate, v dq^c/ds, here by central differences of the chord's positions."""
    terms = _terms()
    v = np.full(S.size, SPEED)
    odd = 0.5 * (terms.forces(S, v) - terms.forces(S, -v))
    q_plus, _ = _positions_and_rates(terms, S + H)
    q_minus, _ = _positions_and_rates(terms, S - H)
    dq = np.zeros((S.size, terms.n_veh))
    for k, name in enumerate(("x", "z", "pitch", "y", "roll", "yaw")):
        dq[:, terms.dof[name]] += SPEED * (q_plus[k] - q_minus[k]) / (2 * H)
    expected = dq @ terms.damping.T
    assert np.abs(expected).max() > 10.0  # N: the chord's rate loads the dampers
    # measured 2.6e-8 of the largest (the differences of y, as above)
    assert np.abs(odd - expected).max() <= 1.3e-7 * np.abs(expected).max()
