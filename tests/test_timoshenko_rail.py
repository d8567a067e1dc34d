"""The Timoshenko rail (``[track] rail_beam = "timoshenko"``): shear strain and the section's
rotary inertia, against the closed form of a simply supported Timoshenko beam and a fine
mesh of the same elements."""

import math
from dataclasses import replace

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.track.flexible import (
    _beam_matrices,
    build_flexible_track,
    clamped_compliance,
    flexible_parameters,
    timoshenko_shape,
)
from rackdyn.rom.track.flexible_compiled import (
    contact_rows,
    new_contact_rows,
    timoshenko_values,
    track_arrays,
)
from rackdyn.rom.track.receptance import (
    held_rail_frequency,
    pinned_pinned_frequency,
    timoshenko_pinned_pinned_frequency,
)

CASE = default_case().replace("track", rail_beam="timoshenko")
P = flexible_parameters(CASE)
EI = P.rail_E * P.rail_Iy


def test_the_case_key_sets_shear_and_rotary_inertia():
    t = CASE.track
    assert P.rail_shear_vertical == pytest.approx(
        t.rail_shear_coefficient_vertical * t.rail_shear_modulus * t.rail_area)
    assert P.rail_rotary_vertical == pytest.approx(
        t.rail_mass_per_length / t.rail_area * t.rail_vertical_inertia)
    euler = flexible_parameters(default_case())
    assert math.isinf(euler.rail_shear_vertical) and euler.rail_rotary_vertical == 0.0


def test_pinned_pinned_frequency_converges_to_the_timoshenko_closed_form():
    """The rail held at every sleeper (w = 0, rotation free: the simply supported span).
    Closed form for the 49E1 with kappa = 0.4, G = 79.2 GPa over 0.6 m: 959 Hz, 20 % below
    Euler-Bernoulli's 1201 Hz. The discrete rail: -4.75 % at 2 elements per bay, -0.95 % at
    4, -0.05 % at 8 (measured; the lumped HRZ rotary mass adds to the section's own)."""
    f_t = timoshenko_pinned_pinned_frequency(EI, P.rail_shear_vertical, P.rail_mass,
                                             P.rail_rotary_vertical, P.bay)
    assert f_t == pytest.approx(958.9, abs=0.1)
    # without shear and rotary inertia the equation's root is Euler-Bernoulli's
    assert timoshenko_pinned_pinned_frequency(EI, math.inf, P.rail_mass, 0.0, P.bay) == \
        pytest.approx(pinned_pinned_frequency(EI, P.rail_mass, P.bay), rel=1e-12)
    err = {ne: held_rail_frequency(replace(P, rail_elements=ne)) / f_t - 1 for ne in (4, 8)}
    assert abs(err[4]) < 0.02 and abs(err[8]) < 0.0025, err


def _clamped_fine(xi, l, shear, n=64):
    """Static deflection at xi of a clamped-clamped beam of n Timoshenko elements (rotations
    and deflections of the inner nodes solved; the load at a node)."""
    m = n + 1
    k = np.zeros((2 * m, 2 * m))
    kb, _, _ = _beam_matrices(EI, 1.0, 1.0, l / n, shear)
    for e in range(n):
        d = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        k[np.ix_(d, d)] += kb
    free = np.arange(2, 2 * m - 2)
    f = np.zeros(2 * m)
    node = int(round(xi * n))
    f[2 * node] = 1.0
    u = np.linalg.solve(k[np.ix_(free, free)], f[free])
    return u[2 * node - 2]


def test_clamped_compliance_is_the_fine_mesh_of_the_clamped_element():
    """The element's local compliance (two elements condensed at the load) against 64
    elements, and Roark's a^3 b^3 / (3 EI l^3) for Euler-Bernoulli."""
    l = 0.6
    for xi in (0.25, 0.5, 0.75):
        for shear in (P.rail_shear_vertical, math.inf):
            got = float(clamped_compliance(xi, l, EI, shear))
            # measured 1.1e-11 (abs=0: these compliances are 1e-10 m/N, below approx's
            # default absolute tolerance)
            assert got == pytest.approx(_clamped_fine(xi, l, shear), rel=6e-11, abs=0)
        a, b = xi * l, (1 - xi) * l
        assert float(clamped_compliance(xi, l, EI, math.inf)) == pytest.approx(
            a**3 * b**3 / (3 * EI * l**3), rel=1e-13, abs=0)  # measured 0


def test_shape_functions_are_the_exact_unloaded_span():
    """A Timoshenko span loaded only at its ends deflects as the interpolation of its end
    motion: the fine mesh's inner deflections under end displacements and rotations."""
    l, n = 0.6, 64
    shear = P.rail_shear_vertical
    phi = 12 * EI / (shear * l * l)
    kb, _, _ = _beam_matrices(EI, 1.0, 1.0, l / n, shear)
    m = n + 1
    k = np.zeros((2 * m, 2 * m))
    for e in range(n):
        d = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        k[np.ix_(d, d)] += kb
    ends = np.array([0, 1, 2 * m - 2, 2 * m - 1])
    inner = np.setdiff1d(np.arange(2 * m), ends)
    xi = np.arange(m) / n
    shapes, _ = timoshenko_shape(xi, l, phi)
    for j in range(4):
        u = np.zeros(2 * m)
        u[ends[j]] = 1.0
        u[inner] = np.linalg.solve(k[np.ix_(inner, inner)], -k[np.ix_(inner, ends)] @ u[ends])
        assert np.allclose(u[0::2], shapes[:, j], atol=1e-9 * max(1.0, l))


def test_rail_deflection_is_exact_for_any_element_size():
    """Statics under a wheel with the Timoshenko rail: 1 and 8 elements per bay give the same
    contact compliance W K^-1 W^T + local (the shape functions and the local compliance are
    the exact static solution), mid-bay and off-centre."""
    def compliance(ne, x):
        trk = build_flexible_track(replace(P, rail_elements=ne, shear_k=0.0), 4)
        w = trk.rail_weights(np.array([x]), np.array([0]))
        q = trk.static_response(w, np.array([1.0]))
        return float(w.displacement(q)[0] + w.local[0])

    for x in (4.2 + 0.3, 4.2 + 0.17):
        assert compliance(1, x) == pytest.approx(compliance(8, x), rel=1e-9)


def test_compiled_rows_are_the_numpy_rows():
    """The compiled rail rows and local compliance of the Timoshenko rail (vertical and
    lateral shear differ) equal the NumPy contact weights."""
    trk = build_flexible_track(replace(P, rail_elements=2), 4)
    tr = track_arrays(trk, 2)
    rng = np.random.default_rng(2)
    xw = np.repeat(rng.uniform(0.0, trk.length - 0.7, 4), 2)
    rails = np.array([w % 2 for w in range(8)], np.int64)
    xp = np.array([1.0, 3.0])
    ref = trk.contact_weights(xw, rails, xp)
    rows = new_contact_rows(20)
    contact_rows(xw, rails, xp, tr.ti, tr.tf, 0, rows)
    assert np.allclose(rows.wt[:16, :4], ref.weight[:16, :4], rtol=1e-12, atol=1e-14)
    assert np.allclose(rows.sl[:16, :4], ref.slope[:16, :4], rtol=1e-12, atol=1e-12)
    assert np.array_equal(rows.idx[:16, :4], ref.index[:16, :4])
    assert np.allclose(rows.local, ref.local, rtol=1e-12, atol=0.0)
    phi = 12 * EI / (P.rail_shear_vertical * 0.3**2)
    n, dn = timoshenko_shape(0.37, 0.3, phi)
    assert np.allclose(timoshenko_values(0.37, 0.3, phi), np.concatenate([n, dn]), rtol=1e-13)


def test_a_run_on_the_timoshenko_rail_keeps_the_static_mesh_force():
    """Two Timoshenko elements per bay (pinned-pinned mode within 5 % of the closed form) run
    at 4.5e-5 s: the track's highest mode is then the rails' axial element mode 2c/l
    (34,200 rad/s, 2/omega = 5.85e-5 s, 5.3e-5 s with the track's damping; 66,600 rad/s and
    3.0e-5 s for Euler-Bernoulli elements, whose bending is stiffer), and a smooth run keeps
    the grade force plus the running resistance on the pinions (1 %)."""
    from rackdyn.rom.constants import GRAVITY
    from rackdyn.rom.dynamics.simulate import simulate

    case = CASE.replace("track", rail_elements_per_bay=2)
    omega = build_flexible_track(flexible_parameters(case), 8).highest_frequency()
    assert 2.0 / omega == pytest.approx(5.85e-5, rel=4.3e-3)  # measured 8.5e-4
    r = simulate(case, 8e8, duration=0.3, progress=False, irregularity=False,
                 settling_time=0.1, time_step=4.5e-5)
    theta = math.atan(case.operation.grade)
    need = 28973.0 * GRAVITY * (math.sin(theta) + 2e-3 * math.cos(theta)) / 2
    assert float(r.histories["mesh_tangential_force"].sel(pinion=1).mean()) == pytest.approx(
        need, rel=7e-3)  # measured 1.4e-3
