"""What a sweep keeps of a point's strength evaluation: the cycle classes by hand, the JSON
round trip, and the design-life safety factor from the classes against the one from the
cycles (conservative, within one class width)."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate_batch
from rackdyn.rom.strength.damage import cycle_classes, safety_factor_for_life
from rackdyn.rom.strength.life import evaluate_point, strength_curves
from rackdyn.rom.strength.sn_curves import bolt_tension_sn_curve
from rackdyn.rom.strength.summary import PointSummary, summarize

MPA = 1e6


def test_cycle_classes_by_hand():
    # 100 classes a decade from the largest range 10: edges 10 * 10^(-k/100)
    r = np.array([10.0, 10.0 * 10 ** -0.005, 10.0 * 10 ** -0.015, 9.0, 1e-3, 0.0])
    c = np.array([1.0, 0.5, 1.0, 2.0, 5.0, 3.0])
    edges, counts = cycle_classes(r, c)
    # 10 and 10^-0.005 * 10 in the top class (edge 10); 10^-0.015 * 10 in the class with
    # edge 10^-0.01 * 10; 9 = 10^-0.04576 * 10 under edge 10^-0.04 * 10; 1e-3 is 1e4 below
    # the top, beyond the classes' span of 1e3, and a zero range is no cycle
    assert edges == pytest.approx([10 * 10 ** -0.04, 10 * 10 ** -0.01, 10.0], rel=1e-12)
    assert list(counts) == [2.0, 1.0, 1.5]
    e0, n0 = cycle_classes([], [])
    assert e0.size == 0 and n0.size == 0


def test_classes_safety_factor_is_conservative_within_a_class():
    """A spread of ranges on EN 1993-1-9's m = 3 / m = 5 curve: the factor from the classes
    is at most the one from the cycles and at most one class width (10^0.01) below it."""
    curve = bolt_tension_sn_curve(50 * MPA)
    rng = np.random.default_rng(3)
    r = 60 * MPA * rng.random(5000) ** 2
    n = np.full(r.size, 1.0)
    exact = safety_factor_for_life(r, n, curve, 1e4)
    edges, counts = cycle_classes(r, n)
    classed = safety_factor_for_life(edges, counts, curve, 1e4)
    assert classed <= exact * (1 + 1e-6)
    assert classed >= exact / 10 ** 0.01


@pytest.fixture(scope="module")
def point():
    case = default_case().replace("track", model="lumped").replace("gear", face_width=0.02)
    (res,) = simulate_batch(case, 3e8, grades=[0.1], speeds=30 / 3.6, duration=0.4,
                            progress=False)
    return case, evaluate_point(case, res, curves=strength_curves(case))


def test_summary_keeps_the_damage_and_round_trips(point):
    _, p = point
    s = summarize(p)
    back = PointSummary.from_json(s.to_json())
    assert back.grade == p.grade and back.pinions == (1, 2)
    for pin in p.pinions:
        for c in pin.criteria:
            got = back.criterion(pin.index, c.part, c.criterion)
            assert got.mean_damage == c.mean_damage and got.max_damage == c.max_damage
            if c.part == "pinion":  # every tooth's damage, to the 9 digits written
                assert got.unit_damage == pytest.approx(c.unit_damage, rel=1e-8, abs=0)
            assert got.peak == c.peak
            # the classes hold the cycles of the top three decades
            top = c.ranges.max(initial=0.0)
            kept = c.counts[c.ranges > top * 1e-3].sum()
            assert got.spectrum_count.sum() == pytest.approx(kept, rel=1e-8)
    assert [r["pinion"] for r in back.points] == [1, 2]
    assert math.isnan(back.stresses[-1]["static_limit_MPa"]) or \
        back.stresses[-1]["static_limit_MPa"] > 0
