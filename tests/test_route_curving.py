"""Quasi-static curving and the pinion against the rack: Heumann's friction-centre method
against its limits and an independent force and moment balance, the chord position against
the exact circle, K_Hbeta against ISO 6336-1's formula worked by hand, the cant figures and
the versine and engagement-depth changes by hand."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.route import parse_route
from rackdyn.rom.route.alignment import alignment, equilibrium_cant
from rackdyn.rom.route.curving import (
    chord_position_pole,
    free_running_pole,
    rigid_bogie_curving,
)
from rackdyn.rom.route.misalignment import face_load_factor, mesh_misalignment
from rackdyn.rom.route.section_geometry import pinion_geometry_along, section_geometry

L, B, Q, MU = 2.2, 0.53, 35.5e3, 0.3


def _balance(cv, radius, wheelbase, b, q, mu, lateral):
    """Net lateral force and yaw moment about the bogie centre [N, N m] of every force on the
    frame, each wheel's friction against its sliding velocity computed as vectors from the
    bogie's rigid motion about the curve's centre (at (0, R) from the pole, angular speed
    v / R) less the wheels' rolling speed v along the frame, independent of the solver's
    closed equations."""
    p = cv.pole
    omega = np.array([0.0, 0.0, 1.0])  # per v/R; counter-clockwise about the centre at +y
    curve_centre = np.array([0.0, radius, 0.0])
    rolling = np.array([radius, 0.0, 0.0])  # v / (v/R) along the frame's axis
    centre = np.array([p - wheelbase / 2.0, 0.0, 0.0])
    force = np.zeros(3)
    moment = np.zeros(3)
    for x in (p, p - wheelbase):
        for y in (b, -b):
            r = np.array([x, y, 0.0])
            slip = np.cross(omega, r - curve_centre) - rolling
            f = -mu * q * slip / np.linalg.norm(slip)
            force += f
            moment += np.cross(r - centre, f)
    flange = [(np.array([p, -b, 0.0]), np.array([0.0, cv.leading_flange_force, 0.0])),
              (np.array([p - wheelbase, b, 0.0]),
               np.array([0.0, -cv.trailing_flange_force, 0.0])),
              (centre, np.array([0.0, lateral, 0.0]))]
    for at, f in flange:
        force += f
        moment += np.cross(at - centre, f)
    return force[1], moment[2], force[0]


@pytest.mark.parametrize("radius, lateral", [(80.0, 0.0), (80.0, -5e3), (300.0, 0.0),
                                             (1500.0, 0.0), (150.0, 3e3)])
def test_heumann_solution_balances_forces_and_moments(radius, lateral):
    cv = rigid_bogie_curving(radius, L, B, Q, MU, 0.008, lateral=lateral)
    fy, mz, fx = _balance(cv, radius, L, B, Q, MU, lateral)
    # measured: force 3.4e-10 N, moment 5.4e-8 N m (the free-running pole's bisection)
    assert abs(fy) < 2e-9 and abs(mz) < 3e-7 and abs(fx) < 2e-9
    assert cv.leading_flange_force > 0.0 and cv.trailing_flange_force >= 0.0


def test_heumann_long_wheelbase_limit_by_hand():
    """b -> 0 in the chord position: each axle's friction is 2 mu Q laterally, outwards ahead of
    the pole and inwards behind it, so Y_1 = 2 mu Q - H/2 and Y_2 = 2 mu Q + H/2 (moments about
    the trailing axle and the leading one, by hand)."""
    for lateral in (0.0, -4e3):
        cv = rigid_bogie_curving(80.0, L, 1e-6, Q, MU, 0.008, lateral=lateral)
        assert cv.position == "chord position"
        # measured 3e-7 relative (the b = 1e-6 m left in)
        assert cv.leading_flange_force == pytest.approx(2 * MU * Q - lateral / 2, rel=2e-6)
        assert cv.trailing_flange_force == pytest.approx(2 * MU * Q + lateral / 2, rel=2e-6)
        # the leading outer wheel pushes the rail out by Y_1 less its own friction mu Q
        assert cv.leading_outer_derailment_ratio == pytest.approx(MU - lateral / (2 * Q),
                                                                  rel=2e-6)


def test_free_running_pole_behind_the_trailing_axle():
    """Without a lateral force the free-running friction centre lies behind the trailing axle,
    beyond L + b^2 / L (the trailing axle's friction must turn the frame back: its moment
    term L (p - L) - b^2 is positive only there); in a wide curve the bogie runs free."""
    p = free_running_pole(L, B, MU * Q)
    assert p > L + B**2 / L
    cv = rigid_bogie_curving(5000.0, L, B, Q, MU, 0.008)
    assert cv.position == "free running" and cv.trailing_flange_force == 0.0
    assert cv.pole == pytest.approx(p, rel=1e-12)
    # Heumann's result: running free, the guiding force does not depend on the radius
    wide = rigid_bogie_curving(300.0, L, B, Q, MU, 0.008)
    assert wide.position == "free running"
    assert wide.leading_flange_force == pytest.approx(cv.leading_flange_force, rel=1e-12)


def test_chord_position_against_the_exact_circle():
    """In the chord position the leading axle is sigma outwards and the trailing axle sigma
    inwards of the track centre: on the exact circle a point of the frame's axis at u from the
    pole (the axis tangent there) lies sqrt(R^2 + u^2) - R off it; the parabolic u^2 / (2R)
    of the method differs by about u^4 / (8 R^3) (measured 1.9e-6 m)."""
    radius, sigma = 80.0, 0.008
    p = chord_position_pole(L, radius, sigma)
    off = [math.sqrt(radius**2 + u**2) - radius for u in (p, p - L)]
    assert off[0] - off[1] == pytest.approx(2 * sigma, abs=1e-5)


def test_face_load_factor_iso_by_hand():
    """ISO 6336-1's K_Hbeta worked in the standard's units: F_beta_y = 10 um, c_gamma_beta =
    17 N/(mm um), F_m/b = 300 N/mm: 1 + 10 x 17 / (2 x 300) = 1.28333; with 50 um:
    sqrt(2 x 50 x 17 / 300) = 2.3805 (above 2)."""
    c = 17.0 / (1e-3 * 1e-6)  # N/(mm um) -> N/m^2
    w = 300.0 / 1e-3  # N/mm -> N/m
    assert float(face_load_factor(10e-6, w, c)) == pytest.approx(1.0 + 170.0 / 600.0, rel=1e-12)
    assert float(face_load_factor(50e-6, w, c)) == pytest.approx(math.sqrt(1700.0 / 300.0),
                                                                 rel=1e-12)
    # below 2 the linear branch: ratio 1.8 gives 1.9 (the root branch would give 1.897)
    assert float(face_load_factor(1.8 * w / c, w, c)) == pytest.approx(1.9, rel=1e-12)
    # continuous where the branches meet (ratio 2)
    assert float(face_load_factor(2 * w / c, w, c)) == pytest.approx(2.0, rel=1e-12)
    # misalignment across a 60 mm face of a 1 mrad yaw at 20 degrees: 56.38 um by hand
    assert float(mesh_misalignment(1e-3, 0.060, math.radians(20.0))) == pytest.approx(
        56.3816e-6, rel=1e-5)


def test_equilibrium_cant_against_en13803():
    """EN 13803's E = 11.8 V^2 / R [mm; km/h, m] on standard gauge (b = 1.5 m): measured
    3e-4 relative (11.8 is rounded)."""
    assert 1e3 * float(equilibrium_cant(80 / 3.6, 1 / 600.0, 1.5)) == pytest.approx(
        11.8 * 80**2 / 600.0, rel=1e-3)


ROUTE = {
    "line": {"name": "hand checks"},
    "schedule": {"speed_kmh": 18.0},
    "section": [
        {"name": "approach", "length_m": 60.0, "grade_permille": 100.0, "traction": "rack"},
        {"name": "crest", "length_m": 60.0, "grade_permille": 0.0,
         "vertical_curve_radius_m": 300.0, "traction": "rack"},
        {"name": "sag", "length_m": 60.0, "grade_permille": 150.0,
         "vertical_curve_radius_m": 400.0, "traction": "rack"},
        {"name": "curve", "length_m": 80.0, "grade_permille": 150.0, "curve_radius_m": 80.0,
         "curve_direction": "right", "cant_mm": 20.0, "transition_in_m": 15.0,
         "transition_out_m": 15.0, "traction": "rack"},
    ],
}


def _rows(case):
    route = parse_route(ROUTE)
    al = alignment(route, case.track.gauge)
    return {s.name: section_geometry(case, al, s, s.schedule.speed, 1e9)
            for s in route.sections}


def test_section_figures_by_hand():
    """Frame pinion at the bogie centre (default case, a = 1.1 m): versine a^2 / (2R) on the
    80 m curve = 7.5625 mm; over the 300 m crest a^2 / (2 R_v) = 2.0167 mm deeper, over the
    400 m sag 1.5125 mm shallower; the cant figures at 18 km/h on 80 m with 20 mm cant on
    metre gauge (b = 1.06 m): u_eq = 1.06 x 5^2 / (9.81 x 80) = 33.77 mm, I = 13.77 mm."""
    rows = _rows(default_case())
    a = 1.1
    assert rows["curve"]["pinion_offset_max_mm"] == pytest.approx(1e3 * a**2 / 160.0, rel=1e-9)
    assert rows["crest"]["pinion_depth_deeper_max_mm"] == pytest.approx(1e3 * a**2 / 600.0,
                                                                        rel=1e-9)
    assert rows["sag"]["pinion_depth_shallower_max_mm"] == pytest.approx(1e3 * a**2 / 800.0,
                                                                         rel=1e-9)
    assert rows["approach"]["pinion_offset_max_mm"] == 0.0
    c = rows["curve"]
    assert c["equilibrium_cant_mm"] == pytest.approx(1e3 * 1.06 * 25 / (9.81 * 80), rel=1e-9)
    assert c["cant_deficiency_mm"] == pytest.approx(c["equilibrium_cant_mm"] - 20.0, rel=1e-12)
    assert c["unbalanced_lateral_acceleration_m_per_s2"] == pytest.approx(
        9.81 * c["cant_deficiency_mm"] * 1e-3 / 1.06, rel=1e-9)
    # an 80 m curve is far tighter than the free-running radius: the chord position, the pole
    # L/2 + 2 sigma R / L = 1.1 + 2 x 0.008 x 80 / 2.2 = 1.6818 m behind the leading axle
    assert c["curving_position"] == "chord position"
    assert c["friction_centre_behind_leading_axle_m"] == pytest.approx(1.1 + 1.28 / 2.2,
                                                                       rel=1e-12)
    assert c["leading_angle_of_attack_mrad"] == pytest.approx(1e3 * (1.1 + 1.28 / 2.2) / 80,
                                                              rel=1e-12)
    # the bogie the section hands to Heumann's method: contact points 1.06 m apart (b = 0.53),
    # the mean static wheel load, mu = 0.3, half the vehicle's unbalanced force
    from rackdyn.rom.analysis.gb5599 import static_wheel_loads

    q = float(np.mean(static_wheel_loads(default_case())))
    a_q = c["unbalanced_lateral_acceleration_m_per_s2"]
    cv = rigid_bogie_curving(80.0, 2.2, 0.53, q, 0.3, 0.008, lateral=-28973.0 * a_q / 2)
    assert c["leading_flange_force_N"] == pytest.approx(cv.leading_flange_force, rel=1e-12)


def test_axle_mounted_pinion_follows_its_rail():
    """An axle-mounted pinion sits at its axle: no offset from the rack and no depth change;
    its yaw against the rack is the wheelset's chord angle a / R on the circle."""
    case = default_case().replace("vehicle", pinion_mounting="axle")
    route = parse_route(ROUTE)
    al = alignment(route, case.track.gauge)
    centres = np.array([215.0, 225.0])  # inside the 80 m circle (195 to 245 m)
    pg = pinion_geometry_along(case, al, centres)
    assert np.all(pg["offset"] == 0.0) and np.all(pg["depth"] == 0.0)
    np.testing.assert_allclose(np.abs(pg["yaw"]), 1.1 / 80.0, rtol=1e-9)


def test_pinion_yaw_on_a_transition_and_its_face_load_factor():
    """On a clothoid (curvature rising by 1/(R L_t) per metre) the chord through the axles at
    c +- a is yawed against the tangent at the centre by a^2 / (6 R L_t) (Y = k' s^3 / 6 by
    hand): 1.21 / (6 x 80 x 15) = 0.168 mrad for the frame pinion at the bogie centre, 0 on the
    circle. K_Hbeta from it with ISO's formula: 1 + psi b cos(alpha) c_gamma_beta / (2 F / b),
    c_gamma_beta = 0.85 k / b, F the statics' mesh force on 150 permille."""
    from rackdyn.meshes.geometry import pinion_rack_geometry
    from rackdyn.rom.vehicle.drive import drive_statics

    case = default_case()
    c = _rows(case)["curve"]
    yaw = 1.1**2 / (6 * 80.0 * 15.0)
    assert c["pinion_yaw_max_mrad"] == pytest.approx(1e3 * yaw, rel=1e-9)
    geo = pinion_rack_geometry(case)
    b, f = geo.face_width, drive_statics(case, 0.15).mesh_force
    k = 1e9
    by_hand = 1.0 + yaw * b * math.cos(geo.pressure_angle) * (0.85 * k / b) / (2.0 * f / b)
    assert c["face_load_factor_KHbeta"] == pytest.approx(by_hand, rel=1e-9)


def test_cant_moves_the_flange_forces_by_the_unbalanced_force():
    """In the chord position the difference of the two flange forces takes up the lateral
    force on the bogie: more cant by du lowers Y_1 - Y_2 by half the vehicle's m g du / b
    (each bogie half of m a_q, a_q = g I / b), by hand with m = 28,973 kg, b = 1.06 m."""
    case = default_case()
    route = parse_route(ROUTE)
    al = alignment(route, case.track.gauge)
    sec = route.sections[-1]
    low = section_geometry(case, al, sec, sec.schedule.speed, 1e9)
    import dataclasses

    more = dataclasses.replace(sec, cant=sec.cant + 0.030)
    high = section_geometry(case, al, more, sec.schedule.speed, 1e9)
    assert low["curving_position"] == high["curving_position"] == "chord position"
    d_low = low["leading_flange_force_N"] - low["trailing_flange_force_N"]
    d_high = high["leading_flange_force_N"] - high["trailing_flange_force_N"]
    assert d_low - d_high == pytest.approx(28973.0 * 9.81 * 0.030 / 1.06 / 2.0, rel=1e-9)
