"""Route geometry along the chainage (rackdyn.rom.route.alignment), checked by hand: clothoid
ramps of curvature and cant, circular vertical curves, the equilibrium cant against EN 13803's
constant, and the versine of a frame pinion against the exact circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rackdyn.meshes.route import parse_route
from rackdyn.rom.route.alignment import (
    alignment,
    contact_distance,
    equilibrium_cant,
)

G = 9.81
METRE_GAUGE = 1.0


def _route(*rows):
    return parse_route({"schedule": {"speed_kmh": 20.0}, "section": list(rows)})


def _straight(length, grade, **kw):
    return {"length_m": length, "grade_permille": grade, "traction": "rack", **kw}


CURVE = _route(
    _straight(100.0, 0.0),
    _straight(200.0, 0.0, curve_radius_m=80.0, curve_direction="left", cant_mm=40.0,
              transition_in_m=30.0, transition_out_m=50.0),
    _straight(100.0, 0.0),
)


def test_curvature_and_cant_ramp_linearly_along_the_transitions():
    al = alignment(CURVE, METRE_GAUGE)
    # entry clothoid 100..130 m: curvature 0 -> 1/80, cant 0 -> 40 mm, linear in chainage
    assert al.curvature(115.0) == pytest.approx(0.5 / 80.0, rel=1e-12)
    assert al.cant(115.0) == pytest.approx(0.020, rel=1e-12)
    assert al.curvature(200.0) == pytest.approx(1.0 / 80.0)
    # exit clothoid 250..300 m down to straight
    assert al.curvature(290.0) == pytest.approx(0.2 / 80.0, rel=1e-12)
    assert al.cant(290.0) == pytest.approx(0.008, rel=1e-12)
    assert al.curvature(350.0) == 0.0 and al.cant(350.0) == 0.0
    # rates: (1/R) / L_t and u / L_t; none on the arc
    assert al.curvature_rate(110.0) == pytest.approx(1.0 / (80.0 * 30.0), rel=1e-12)
    assert al.curvature_rate(260.0) == pytest.approx(-1.0 / (80.0 * 50.0), rel=1e-12)
    assert al.curvature_rate(200.0) == 0.0
    b = contact_distance(METRE_GAUGE)
    assert b == pytest.approx(1.06)
    phi = math.asin(0.020 / b)
    assert al.cant_angle(115.0) == pytest.approx(phi, rel=1e-12)
    assert al.cant_angle_rate(115.0) == pytest.approx((0.040 / 30.0) / (b * math.cos(phi)))


def test_transitions_meet_at_straight_track_in_a_reverse_curve_and_ramp_between_curves():
    # reverse curve: left with an exit transition, right with an entry transition -> both
    # ramp to zero at the boundary (the inflection); compound curve: one transition only ->
    # it ramps from one radius straight to the other
    rev = _route(_straight(100.0, 0.0, curve_radius_m=100.0, curve_direction="left",
                           transition_out_m=20.0),
                 _straight(100.0, 0.0, curve_radius_m=50.0, curve_direction="right",
                           transition_in_m=40.0))
    al = alignment(rev, METRE_GAUGE)
    assert al.curvature(100.0) == 0.0
    assert al.curvature(90.0) == pytest.approx(0.5 / 100.0, rel=1e-12)
    assert al.curvature(120.0) == pytest.approx(-0.5 / 50.0, rel=1e-12)
    comp = _route(_straight(100.0, 0.0, curve_radius_m=100.0, curve_direction="left"),
                  _straight(100.0, 0.0, curve_radius_m=50.0, curve_direction="left",
                            transition_in_m=40.0))
    al = alignment(comp, METRE_GAUGE)
    assert al.curvature(100.0) == pytest.approx(0.01, rel=1e-12)
    assert al.curvature(120.0) == pytest.approx(0.015, rel=1e-12)  # halfway from 1/100 to 1/50


def test_heading_turned_through_the_curve_is_the_clothoid_and_arc_angles():
    # a clothoid of length L to radius R turns L / (2 R); the arc between turns its length / R
    al = alignment(CURVE, METRE_GAUGE)
    turned = 30.0 / (2 * 80.0) + 120.0 / 80.0 + 50.0 / (2 * 80.0)
    assert al.heading(400.0) - al.heading(0.0) == pytest.approx(turned, rel=1e-12)
    assert al.heading(130.0) == pytest.approx(30.0 / 160.0, rel=1e-12)


def test_right_curve_has_negative_curvature_and_cant():
    r = _route(_straight(100.0, 0.0, curve_radius_m=100.0, curve_direction="right",
                         cant_mm=30.0))
    al = alignment(r, METRE_GAUGE)
    assert al.curvature(50.0) == pytest.approx(-0.01) and al.cant(50.0) == pytest.approx(-0.03)


def test_equilibrium_cant_is_en13803s_constant_on_standard_gauge_and_833_on_metre_gauge():
    # EN 13803: E = 11.8 V^2 / R [mm, km/h, m] over 1500 mm; here b = 1.5 m gives
    # 1500 / (9.81 * 3.6^2) = 11.80; metre gauge (b = 1.06 m): 8.34
    v, r = 100.0 / 3.6, 1000.0
    assert 1e3 * equilibrium_cant(v, 1.0 / r, 1.5) == pytest.approx(11.8 * 100.0**2 / r,
                                                                    rel=5e-4)
    # 18 km/h on 80 m, metre gauge: 8.34 * 18^2 / 80 = 33.8 mm
    u = equilibrium_cant(18.0 / 3.6, 1.0 / 80.0, contact_distance(METRE_GAUGE))
    assert 1e3 * u == pytest.approx(8.34 * 18.0**2 / 80.0, rel=5e-4)


def test_cant_deficiency_and_unbalanced_acceleration():
    al = alignment(CURVE, METRE_GAUGE)
    v = 25.0 / 3.6
    # u_eq = b v^2 / (g R) = 1.06 * 48.225 / (9.81 * 80) = 65.14 mm; cant 40 mm
    u_eq = 1.06 * v**2 / (G * 80.0)
    assert al.cant_deficiency(200.0, v) == pytest.approx(u_eq - 0.040, rel=1e-12)
    # a_q = v^2 / R - g u / b: the centripetal acceleration less the cant's share
    assert al.unbalanced_lateral_acceleration(200.0, v) == pytest.approx(
        v**2 / 80.0 - G * 0.040 / 1.06, rel=1e-12)


SAG_CREST = _route(
    _straight(200.0, 0.0),
    _straight(300.0, 200.0, vertical_curve_radius_m=500.0),
    _straight(300.0, -100.0, vertical_curve_radius_m=400.0),
)


def test_vertical_curves_are_circular_arcs_centred_on_the_boundary():
    al = alignment(SAG_CREST, METRE_GAUGE)
    t2 = math.atan(0.2)
    half = 500.0 * t2 / 2.0  # the sag: R_v (theta_2 - theta_1), half on each side of 200 m
    assert al.grade(200.0 - half - 1e-9) == pytest.approx(0.0, abs=1e-10)
    assert al.grade(200.0 + half + 1e-9) == pytest.approx(0.2, rel=1e-9)
    assert al.grade_angle(200.0) == pytest.approx(t2 / 2.0, rel=1e-12)
    assert al.vertical_curvature(200.0) == pytest.approx(1.0 / 500.0, rel=1e-12)
    assert al.vertical_curvature(500.0) == pytest.approx(-1.0 / 400.0, rel=1e-12)
    assert al.vertical_curvature(350.0) == 0.0
    # height gained along a circular arc of radius R from theta_1 to theta_2 (ds = R dtheta):
    # R (cos theta_1 - cos theta_2), then s sin theta on the grade
    z_arc = 500.0 * (1.0 - math.cos(t2))
    assert al.elevation(200.0 + half) == pytest.approx(z_arc, rel=1e-12)
    z_grade = z_arc + (400.0 - (200.0 + half)) * math.sin(t2)
    assert al.elevation(400.0) == pytest.approx(z_grade, rel=1e-12)
    assert al.elevation(100.0) == 0.0


def test_beyond_the_ends_the_track_continues_tangent():
    al = alignment(SAG_CREST, METRE_GAUGE)
    t3 = math.atan(-0.1)
    assert al.grade(900.0) == pytest.approx(-0.1)
    assert al.elevation(810.0) - al.elevation(800.0) == pytest.approx(10.0 * math.sin(t3))
    assert al.curvature(-5.0) == 0.0 and al.elevation(-10.0) == 0.0


A, R = 1.1, 80.0  # half the default wheelbase, the demonstration line's curve


def _constant_curve():
    return alignment(_route(_straight(400.0, 0.0, curve_radius_m=R, curve_direction="left")),
                     METRE_GAUGE)


def test_frame_pinion_at_the_bogie_centre_sits_the_versine_off_the_rack():
    al = _constant_curve()
    c = 200.0
    e = float(al.lateral_offset(c + A, c - A, c))
    # 7.5625 mm, towards the centre (+y); measured 7.8e-13
    assert e == pytest.approx(A**2 / (2 * R), rel=4e-12, abs=0)
    # against the exact circle: the chord through two points a of arc either side of the
    # middle lies R (1 - cos(a / R)) inside it; the small-angle form differs by a^4/(24 R^3)
    exact = R * (1.0 - math.cos(A / R))
    assert e == pytest.approx(exact, abs=2 * A**4 / (24 * R**3))
    # a pinion 0.4 m ahead of the centre: (a^2 - x^2) / (2 R)
    assert float(al.lateral_offset(c + A, c - A, c + 0.4)) == pytest.approx(
        (A**2 - 0.4**2) / (2 * R), rel=1e-12)


def test_axle_pinion_has_no_offset_and_the_angle_of_attack_in_yaw():
    al = _constant_curve()
    c = 200.0
    assert float(al.lateral_offset(c + A, c - A, c + A)) == pytest.approx(0.0, abs=1e-12)
    # the frame's axis is the chord: at the leading axle the track has turned a / R further
    # left, so the frame (and the axle pinion) points a / R to the right of the rack
    # rounding of Y ~ s^2 / (2 R) at s = 200 m: measured 1.3e-14 rad
    assert float(al.yaw_to_track(c + A, c - A, c + A)) == pytest.approx(-A / R, abs=6e-14)
    assert float(al.yaw_to_track(c + A, c - A, c)) == pytest.approx(0.0, abs=6e-14)


def test_versine_on_a_clothoid_is_the_local_curvatures():
    # kappa = k s: Y = k s^3 / 6; the chord offset at s0 between s0 -+ a is
    # k/6 [((s0 - a)^3 + (s0 + a)^3) / 2 - s0^3] = k s0 a^2 / 2 = kappa(s0) a^2 / 2, exactly
    al = alignment(CURVE, METRE_GAUGE)
    s0 = 115.0
    assert float(al.lateral_offset(s0 + A, s0 - A, s0)) == pytest.approx(
        float(al.curvature(s0)) * A**2 / 2.0, rel=1e-10)


def test_frame_pinion_engages_shallower_over_a_sag_and_deeper_over_a_crest():
    al = alignment(SAG_CREST, METRE_GAUGE)
    assert float(al.depth_change(200.0 + A, 200.0 - A, 200.0)) == pytest.approx(
        -A**2 / (2 * 500.0), rel=1e-12)  # 1.21 mm shallower
    assert float(al.depth_change(500.0 + A, 500.0 - A, 500.0)) == pytest.approx(
        A**2 / (2 * 400.0), rel=1e-12)  # 1.51 mm deeper
    # an axle pinion follows the rail: no change; the frame pitches a / R_v to it
    assert float(al.depth_change(200.0 + A, 200.0 - A, 200.0 + A)) == pytest.approx(0.0,
                                                                                   abs=1e-12)
    assert float(al.pitch_to_track(200.0 + A, 200.0 - A, 200.0 + A)) == pytest.approx(
        -A / 500.0, rel=1e-12)


def test_max_abs_grade_finds_the_steepest_point_of_a_stretch():
    al = alignment(SAG_CREST, METRE_GAUGE)
    assert al.max_abs_grade(0.0, 800.0) == pytest.approx(0.2, rel=1e-12)
    assert al.max_abs_grade(0.0, 200.0) == pytest.approx(math.tan(math.atan(0.2) / 2))


def test_vectorised_over_chainage():
    al = alignment(CURVE, METRE_GAUGE)
    s = np.linspace(0.0, 400.0, 9)
    assert al.curvature(s).shape == (9,) and al.heading(s).shape == (9,)
    np.testing.assert_allclose(al.lateral_offset(s + A, s - A, s)[3:5], A**2 / (2 * R))
