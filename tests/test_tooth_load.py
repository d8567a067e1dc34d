"""Tooth engagements from a mesh force history: the pair forces add up to the mesh force,
every rack tooth is met once per passage, every z-th by the same pinion tooth."""

import numpy as np
import pytest
from rackdyn.fem.methods import stiffness_curve
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.strength.tooth_load import engagements, load_shares, pulse_sequence


@pytest.fixture(scope="module")
def setup():
    case = default_case()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        curve = stiffness_curve(case, "analytical")
    return case, pinion_rack_geometry(case), curve


def test_shares_sum_to_one_and_follow_the_curve(setup):
    case, geo, curve = setup
    x = curve.position[::7] + 5 * case.supports.spacing  # the same bay five bays on
    cs, share = load_shares(geo, x, curve)
    assert np.allclose(share.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert np.all(share[~cs.active] == 0.0)
    single = cs.active.sum(axis=1) == 1
    assert np.all(share[single].max(axis=1) == 1.0)
    # where the curve's samples agree with the geometry, its shares are kept
    both = (cs.active == (curve.load_share[::7] > 0)).all(axis=1)
    assert np.allclose(share[both], curve.load_share[::7][both], atol=1e-12)
    _, equal = load_shares(geo, x, None)
    assert set(np.round(equal[cs.active], 12)) <= {0.5, 1.0}


def test_engagements_split_the_force_and_meet_each_tooth_once(setup):
    case, geo, curve = setup
    x = np.linspace(3.0, 9.0, 30001)
    f = 1e4 * (1.0 + 0.2 * np.sin(2 * np.pi * x / 0.37))
    eng = engagements(geo, x, f, curve)
    inside = eng.pulse >= 0
    # the sum over the pulses is the force over time (each sample's pairs)
    cs, share = load_shares(geo, x, curve)
    assert eng.force[inside].sum() == pytest.approx((share * f[:, None]).sum(), rel=1e-12)
    assert np.all(np.diff(eng.rack_tooth) == 1)  # consecutive teeth, each once
    assert eng.count == pytest.approx(6.0 / geo.pitch, abs=2)
    assert np.array_equal(eng.pinion_tooth, eng.rack_tooth % 22)
    assert not eng.complete[0] and not eng.complete[-1] and eng.complete[1:-1].all()
    assert np.all(eng.peak[eng.complete] > 0.99e4 * 0.8)


def test_pulse_sequence_layout():
    seq, lab, ids = pulse_sequence([5.0, 1.0, 2.0, 3.0], [7, 3, 3, 7])
    assert list(ids) == [3, 7]
    assert list(seq) == [0.0, 1.0, 2.0, 0.0, 5.0, 3.0, 0.0]
    assert list(lab) == [-1, 0, 0, -1, 1, 1, -1]


def test_reverse_flank_teeth_sit_in_the_tooth_space_of_the_contact():
    """Where a reverse-flank contact lies (the working flank's at -x, mirrored): on the
    downhill flank of rack tooth j, so between the centre j p of the tooth space it faces and
    the tooth's centre (j + 1/2) p (rack tooth k centred at (k + 1/2) p); the pinion tooth in
    that space is the one whose working flank touches rack tooth j - 1 there (label
    (j - 1) mod z). The working contacts, for comparison: on the uphill flank of k, between
    (k + 1/2) p and (k + 1) p, pinion tooth k mod z in the space centred at (k + 1) p."""
    from rackdyn.meshes.geometry import contact_states
    from rackdyn.rom.strength.tooth_load import reverse_flank_teeth

    geo = pinion_rack_geometry(default_case())
    p, z = geo.pitch, geo.teeth
    x = np.linspace(0.0, 3 * p, 301)
    work = contact_states(geo, x)
    cx, k = work.contact_x[work.active], work.tooth[work.active]
    assert np.all(((k + 0.5) * p < cx) & (cx < (k + 1) * p))
    mirror = contact_states(geo, -x)
    cx_r = -mirror.contact_x[mirror.active]  # the contact points mirrored back
    j, pin = reverse_flank_teeth(mirror.tooth[mirror.active], z)
    assert np.all((j * p < cx_r) & (cx_r < (j + 0.5) * p))
    space = np.rint(cx_r / p).astype(int)  # the tooth space the pinion tooth stands in
    assert np.array_equal(space, j)
    assert np.array_equal(pin, np.mod(space - 1, z))
