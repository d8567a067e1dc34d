"""Tests of rackdyn.meshes.geometry against hand calculations of the default case."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import (
    contact_states,
    generated_tooth_profile,
    geometry_summary,
    involute,
    pinion_half_angle,
    pinion_rack_geometry,
)

M = 31.831e-3
A = math.radians(14.0)
Z = 22


@pytest.fixture(scope="module")
def geo():
    return pinion_rack_geometry(default_case())


def test_radii_match_hand_calculation(geo):
    r = Z * M / 2  # 350.141 mm
    assert geo.pitch_radius == pytest.approx(0.350141, abs=1e-6)
    assert geo.base_radius == pytest.approx(r * math.cos(A))
    assert geo.tip_radius == pytest.approx(r + 0.9 * M)  # 378.789 mm
    assert geo.root_radius == pytest.approx(r - 1.066 * M)  # 316.209 mm: below the base circle
    assert geo.root_radius < geo.base_radius
    assert geo.pitch == pytest.approx(0.1, rel=1.8e-6)  # pi x 31.831 mm: 3.6e-7 above
    assert geo.base_pitch == pytest.approx(math.pi * M * math.cos(A))


def test_contact_ratio_starts_at_the_form_circle(geo):
    """Path from the pinion's form circle (r_F = 340.02 mm, docs/theory/system.md) to its tip."""
    r = Z * M / 2
    rb, ra = r * math.cos(A), r + 0.9 * M
    approach_tip = math.sqrt(ra**2 - rb**2) - rb * math.tan(A)
    pb = math.pi * M * math.cos(A)
    # the published r_F to 0.01 mm; along the line of action that is +-0.13 mm
    s_form = r * math.sin(A) - math.sqrt(0.34002**2 - rb**2)  # 13.7 mm before the tangent point
    assert r * math.sin(A) - s_form == pytest.approx(13.7e-3, abs=0.1e-3)
    assert geo.form_radius == pytest.approx(0.34002, abs=0.005e-3)
    assert geo.s_start == pytest.approx(s_form, abs=0.13e-3)
    assert geo.contact_ratio == pytest.approx((s_form + approach_tip) / pb, abs=1.4e-3)
    assert 1.58 < geo.contact_ratio < 1.59
    eps_full = (approach_tip + 0.9 * M / math.sin(A)) / pb
    assert geo.contact_ratio_full_addendum == pytest.approx(eps_full, rel=1e-9)
    assert geo.contact_ratio_full_addendum == pytest.approx(2.07, abs=0.01)
    assert "form circle" in geo.start_reason and "tip circle" in geo.end_reason


def test_base_tangent_limit_is_kept_as_an_option():
    g = pinion_rack_geometry(default_case().replace("gear", contact_path="limit_at_base_tangent"))
    r = Z * M / 2
    rb, ra = r * math.cos(A), r + 0.9 * M
    approach_tip = math.sqrt(ra**2 - rb**2) - rb * math.tan(A)
    eps = (approach_tip + r * math.sin(A)) / (math.pi * M * math.cos(A))
    assert g.contact_ratio == pytest.approx(eps, rel=1e-9)
    assert g.contact_ratio == pytest.approx(1.726, abs=1e-3)
    assert any("undercut trochoid" in n for n in g.notes)


def test_form_circle_without_undercut_is_the_cutter_flank_end():
    """No undercut (x = 0.3): the involute is generated down to the point the cutter flank's
    tangent point with its tip round cuts, depth h_fP - rho (1 - sin a) below the datum, i.e.
    s_F = (h_fP - rho (1 - sin a) - x m) / sin a on the line of action (by hand), and the
    path starts there, before the rack tip line (h_a - x m) / sin a."""
    g = pinion_rack_geometry(default_case().replace("gear", profile_shift_coefficient=0.3))
    x, rho = 0.3, 0.25 * M
    s_f = (1.066 * M - rho * (1 - math.sin(A)) - x * M) / math.sin(A)
    rb = Z * M / 2 * math.cos(A)
    assert g.form_radius == pytest.approx(math.hypot(rb, Z * M / 2 * math.sin(A) - s_f),
                                          rel=1e-7)
    assert g.s_start == pytest.approx(s_f, rel=1e-6)
    assert g.s_start < (0.9 - x) * M / math.sin(A)
    assert g.limited and "form circle" in g.start_reason


def test_undercut_and_interference_reported(geo):
    assert geo.undercut and geo.interference and geo.limited
    assert geo.min_shift_no_undercut == pytest.approx(0.9 - Z * math.sin(A) ** 2 / 2)
    assert geo.min_shift_no_undercut == pytest.approx(0.256, abs=1e-3)
    text = geometry_summary(geo)
    assert "UNDERCUT" in text and "INTERFERENCE" in text and "RESOLUTION" in text
    assert "1.585" in text and "form circle" in text and "340.02" in text


def test_full_addendum_is_reachable_by_choice():
    c = default_case().replace("gear", contact_path="full_addendum")
    g = pinion_rack_geometry(c)
    assert g.contact_ratio == pytest.approx(2.074, abs=1e-3)
    assert any("WARNING" in n for n in g.notes)


def test_profile_shift_removes_undercut_and_interference():
    c = default_case().replace("gear", profile_shift_coefficient=0.26)
    g = pinion_rack_geometry(c)
    assert not g.undercut and not g.interference
    assert not g.notes


def test_pairs_in_contact_fraction_matches_contact_ratio(geo):
    X = np.linspace(0.6, 1.2, 60000, endpoint=False)
    n = contact_states(geo, X).pairs_in_contact
    assert set(np.unique(n)) == {1, 2}
    # time fraction with two pairs = eps - 1
    assert np.mean(n == 2) == pytest.approx(geo.contact_ratio - 1, abs=1e-4)  # 1.8e-5


def test_contact_point_kinematics(geo):
    cs = contact_states(geo, np.array([0.9]))
    act = cs.active[0]
    s = cs.s[0, act]
    # contact point lies on the line of action through the pitch point
    assert np.allclose(cs.contact_y[0, act], s * math.sin(A))
    assert np.allclose(cs.contact_x[0, act], 0.9 + s * math.cos(A))
    # neighbouring pairs are one base pitch apart along the line of action
    assert np.allclose(np.diff(cs.s[0]), geo.base_pitch)
    # the contact radius on the pinion: distance from the centre (X, r)
    d = np.hypot(cs.contact_x[0] - 0.9, cs.contact_y[0] - geo.pitch_radius)
    assert np.allclose(d, cs.pinion_radius[0])


def test_contact_moves_down_the_path_as_pinion_advances(geo):
    cs = contact_states(geo, np.array([0.90, 0.901]))
    assert np.all(np.diff(cs.s, axis=0) == pytest.approx(-0.001 * math.cos(A)))


def test_involute_half_angle_at_reference_circle(geo):
    s = math.pi * M / 2  # zero shift: half the pitch
    assert pinion_half_angle(geo, geo.pitch_radius) == pytest.approx(s / (2 * geo.pitch_radius))
    assert involute(0.0) == 0.0


def test_generated_profile_equals_involute_above_form_circle_and_is_undercut(geo):
    r, half = generated_tooth_profile(geo)
    upper = r > 0.355
    assert np.allclose(half[upper], pinion_half_angle(geo, r[upper]), atol=6e-5)
    # the undercut: just below the base circle the generated tooth is thinner than the
    # constant base-circle thickness that the straight-segment model assumes
    h_b = geo.base_radius * math.sin(geo.base_half_angle)
    near = (r > geo.base_radius - 8e-3) & (r < geo.base_radius - 1e-3)
    assert np.all(r[near] * np.sin(half[near]) < h_b - 1e-4)


def test_no_undercut_with_shift_generated_profile_is_involute():
    g = pinion_rack_geometry(default_case().replace("gear", profile_shift_coefficient=0.3))
    r, half = generated_tooth_profile(g)
    upper = r > g.base_radius + 2e-3
    assert np.allclose(half[upper], pinion_half_angle(g, r[upper]), atol=6e-5)


def test_positions_must_be_finite(geo):
    with pytest.raises(ValueError, match="finite"):
        contact_states(geo, [0.1, math.nan])


def test_active_profile_rack_tip_round_and_bad_input():
    """A rack tip round of radius rho ends the rack's straight flank rho (1 - sin a) below its
    tip line; with x = 0.3 and rho = 0.3 m that comes before the pinion's form circle."""
    from rackdyn.meshes.geometry import active_profile

    g = pinion_rack_geometry(default_case().replace("gear", profile_shift_coefficient=0.3))
    rho = 0.3 * M
    act = active_profile(g, "form_circle", rack_tip_round=rho)
    hand = ((0.9 - 0.3) * M - rho * (1 - math.sin(A))) / math.sin(A)
    assert act.s_start == pytest.approx(hand, rel=1e-12) and hand < g.s_pinion_form
    assert "tip round" in act.start_reason and act.s_end == g.s_pinion_tip
    assert active_profile(g, "full_addendum").s_start == pytest.approx(g.s_rack_tip)
    with pytest.raises(ValueError, match="contact_path"):
        active_profile(g, "somewhere")
    with pytest.raises(ValueError, match="rack_tip_round"):
        active_profile(g, rack_tip_round=-1.0)
