"""Dynamics with one mesh per lamella (rackdyn.rom.contact.lamella_mesh): each pinion disc meshes
its own lamella, the discs joined to the shaft rigidly or through a torsional spring.

References: the grade force m g sin(arctan i) + W (statics), the single mesh's run (one
lamella; two aligned half lamellae), the width law of the analytical stiffness (unequal
lamellae share the load as their widths), the stiffness method's own load share with the
shaft coupling (rackdyn.fem.lamellae), and the stagger's cancellation of the odd pitch orders
in the spectrum of the total mesh force.
"""

import math

import numpy as np
import pytest
from quiet_calls import quiet
from rackdyn.fem.lamellae import lamella_curves
from rackdyn.meshes.case import default_case, load_case
from rackdyn.rom.analysis.spectra import amplitude_spectrum
from rackdyn.rom.contact.lamella_mesh import LamellaStiffness, lamella_stiffness
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.stiffness.lamellae import lamella_series
from rackdyn.rom.stiffness.lookup_table import StiffnessTable
from rackdyn.rom.stiffness.model import fit_curve
from rackdyn.rom.vehicle.traction import running_resistance

G = 9.81
V30 = 30 / 3.6
ABT = (load_case("examples/abt_two_lamellae.toml").replace("track", model="lumped")
       .replace("operation", lumped_time_step=1e-4))
STRUB = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)


def _series(case):
    curves = quiet(lamella_curves, case, "analytical")
    return curves, lamella_series(curves, case)


def _run(case, stiffness, duration=0.6, **kw):
    kw.setdefault("irregularity", False)
    return quiet(simulate, case, stiffness, grade=0.1, speed=V30, duration=duration,
                  progress=False, settling_time=0.2, **kw)


def _line(t, x, f0):
    """Amplitude of the line nearest f0 (Hz): the largest within two bins (Hann window)."""
    f, a = amplitude_spectrum(x, float(t[1] - t[0]))
    df = f[1] - f[0]
    near = np.abs(f - f0) <= 2.0 * df
    return float(a[near].max())


@pytest.fixture(scope="module")
def abt2():
    curves, series = _series(ABT)
    result = _run(ABT, lamella_stiffness(series, ABT), duration=1.2)
    return curves, series, result


def test_lamella_forces_sum_to_the_grade_force(abt2):
    """Statics: the lamellae's tangential forces add up to the pinion's share of the grade force
    m g sin(arctan i) + W (two pinions), within 0.5 %."""
    _, _, r = abt2
    h = r.histories
    veh = ABT.vehicle
    mass = (veh.car_body_mass + 2 * veh.bogie_mass + 4 * veh.wheelset_mass)
    theta = math.atan(0.1)
    share = (mass * G * math.sin(theta) + running_resistance(ABT, mass, 0.1)) / 2
    ca = math.cos(ABT.gear.pressure_angle)
    lam = h["lamella_mesh_force"].values  # (time, pinion, lamella)
    for j in range(2):
        tangential = ca * lam[:, j, :].sum(axis=1).mean()
        assert tangential == pytest.approx(share, rel=5e-3)  # measured -9.0e-4, +1.9e-3
    # the pinion's mesh force is the sum of its discs' (the one law, summed in the loop)
    np.testing.assert_allclose(lam.sum(axis=2), h["mesh_force"].values, rtol=1e-12)
    # each disc carries about half (25 + 25 mm): within 1 % of the mean
    assert lam.mean(axis=0) / lam.mean(axis=0).sum(axis=1, keepdims=True) == pytest.approx(
        0.5, abs=5e-3)  # measured 1.0e-3 at most


def test_one_lamella_is_the_single_mesh_bit_for_bit():
    """The Strub default as one lamella (LamellaStiffness of its series) runs the single mesh
    exactly: same histories, same bits."""
    curves = quiet(lamella_curves, STRUB, "analytical")
    series = fit_curve(curves.total, STRUB)
    a = _run(STRUB, series, duration=0.2, irregularity=True)
    b = _run(STRUB, lamella_stiffness([series], STRUB), duration=0.2, irregularity=True)
    assert a.record.shape == b.record.shape
    assert [c.name for c in a.channels] == [c.name for c in b.channels]
    np.testing.assert_array_equal(a.record, b.record)


def test_two_aligned_half_lamellae_reproduce_the_single_mesh():
    """Two meshes of half the stiffness each, aligned (what two half-width lamellae without
    stagger are: every analytical term scales with the width), run the lamella loop and must
    give the single mesh of the full stiffness to 1e-9 (the damping split k_0,l / k_0 = 1/2)."""
    x = np.linspace(0.0, 0.6, 600, endpoint=False)
    k = 9.2e8 * (1 + 0.2 * np.cos(2 * np.pi * x / 0.12) + 0.05 * np.cos(2 * np.pi * x / 0.6))
    full = StiffnessTable(x, k, 0.6)
    half = StiffnessTable(x, 0.5 * k, 0.6)
    a = _run(ABT, full, duration=0.3, irregularity=True)
    b = _run(ABT, LamellaStiffness((half, half)), duration=0.3, irregularity=True)
    fa = a.histories["mesh_force"].values
    fb = b.histories["mesh_force"].values
    assert np.max(np.abs(fb - fa)) / np.max(np.abs(fa)) < 1e-9  # measured 0 (halves exact)
    lam = b.histories["lamella_mesh_force"].values
    np.testing.assert_allclose(lam[:, :, 0], lam[:, :, 1], rtol=1e-12)


def test_unequal_lamellae_share_as_their_widths():
    """Lamellae of 30 and 20 mm: the analytical stiffness scales with the width, so the discs
    carry 3/5 and 2/5 of the pinion's force (the supports under different teeth of each move
    it slightly: within 1 %, measured)."""
    case = ABT.replace_sections({"rack": {"lamella_thickness": (0.030, 0.020)}})
    _, series = _series(case)
    r = _run(case, lamella_stiffness(series, case), duration=0.3)
    lam = r.histories["lamella_mesh_force"].values.mean(axis=0)  # (pinion, lamella)
    share = lam / lam.sum(axis=1, keepdims=True)
    assert share[:, 0] == pytest.approx(0.6, rel=1e-2)  # measured -4.6e-3, -5.5e-3
    assert share[:, 1] == pytest.approx(0.4, rel=1e-2)  # measured +6.9e-3, +8.2e-3


def test_shaft_coupling_moves_the_load_share_as_the_stiffness_method_does():
    """A disc coupling of k_t = 20 MN m/rad (c_t = r_b^2 / k_t near the discs' own mesh
    compliance): each disc's force share in the run follows the
    stiffness method's quasi-static load share of the coupled discs (rackdyn.fem.lamellae, the
    case's coupling) at the pinion's rack position, and the coupling flattens it against the
    rigid discs'."""
    case = ABT.replace("rack", disc_torsional_stiffness=2e7)
    curves, series = _series(case)
    r = _run(case, lamella_stiffness(series, case), duration=0.3)
    h = r.histories
    lam = h["lamella_mesh_force"].sel(pinion=1).values
    run_share = lam[:, 0] / lam.sum(axis=1)
    x = h["pinion_rack_position"].sel(pinion=1).values
    xs = np.mod(x - curves.position[0], 0.6) + curves.position[0]
    ref = np.interp(xs, curves.position, curves.load_share[:, 0], period=0.6)
    err = np.max(np.abs(run_share - ref))
    assert err < 0.04  # measured 9.5e-3 (the rigid discs' share is 0.11 away)
    # RMS over the run: measured 3.3e-3; with twice or half the coupling 0.011 and 0.016
    assert np.sqrt(np.mean((run_share - ref) ** 2)) < 0.008
    rigid = quiet(lamella_curves, ABT, "analytical").load_share[:, 0]
    assert np.ptp(curves.load_share[:, 0]) < 0.5 * np.ptp(rigid)  # measured 0.23


def test_stagger_cancels_the_odd_pitch_orders_of_the_total_force(abt2):
    """Spectrum of the total mesh force: Abt-2 (two lamellae at p/2) against one lamella of the
    same 50 mm width. The line at v/p (order 1) falls from the single lamella's strongest
    line to 3 % of it; each disc of the Abt-2 rack still carries it."""
    _, _, r2 = abt2
    single = ABT.replace_sections({"rack": {"lamellae": 1, "lamella_thickness": (0.05,),
                                            "lamella_stagger": 0.0}})
    _, s1 = _series(single)
    r1 = _run(single, s1.lamellae[0], duration=1.2)
    p = math.pi * ABT.gear.module
    f1, f2 = V30 / p, 2 * V30 / p
    t = r1.time
    one = r1.histories["mesh_force"].sel(pinion=1).values
    two = r2.histories["mesh_force"].sel(pinion=1).values
    disc = r2.histories["lamella_mesh_force"].sel(pinion=1, lamella=1).values
    a1_single, a1_abt = _line(t, one, f1), _line(r2.time, two, f1)
    ratio = a1_abt / a1_single
    assert ratio < 0.1  # measured 0.027
    # the even order stays: order 2 of Abt-2 is not suppressed like order 1
    assert _line(r2.time, two, f2) > 60 * a1_abt  # measured 334x
    # each disc alone still has the order-1 line (stronger than the single lamella's)
    assert _line(r2.time, disc, f1) > 0.28 * a1_single  # measured 1.38


def test_each_lamella_sees_its_own_joint_errors():
    """Bars placed within +-5 um (joint pitch tolerance 10 um, staggered joints): with the
    discs' compressions delta + cos(alpha) e_l, statics give disc 1's force beyond its
    stiffness share as F_0 - (k_0/k) F = (k_0 k_1 / k) cos(alpha) (e_0 - e_1). The run follows
    it to 12 % RMS (its residual is the ideal rack's, 84 N: the damping and the dynamics)."""
    from rackdyn.rom.track.rack_errors import rack_errors

    case = ABT.replace("rack", joint_pitch_tolerance=10e-6)
    _, series = _series(case)
    k_obj = lamella_stiffness(series, case)
    h = _run(case, k_obj, duration=1.0).histories
    lam = h["lamella_mesh_force"].sel(pinion=1).values
    x = h["pinion_rack_position"].sel(pinion=1).values
    k = k_obj.effective(x)
    err = rack_errors(case)
    e0, e1 = err.pitch_error(0, x)[0], err.pitch_error(1, x)[0]
    pred = k[0] * k[1] / k.sum(axis=0) * math.cos(case.gear.pressure_angle) * (e0 - e1)
    got = lam[:, 0] - k[0] / k.sum(axis=0) * lam.sum(axis=1)
    rms = np.sqrt(np.mean(pred**2))
    assert rms > 500.0  # measured 726 N: the errors matter
    assert np.sqrt(np.mean((got - pred) ** 2)) < 0.25 * rms  # measured 0.116


def test_flexible_track_lamellae_share_one_rack_beam():
    """On the flexible track the discs' forces load one rack beam through the fasteners: the
    statics hold as on the lumped track (the lamellae's tangential forces add up to the
    pinion's share of the grade force within 0.5 %)."""
    case = ABT.replace("track", model="flexible").replace("operation", time_step=6e-5)
    _, series = _series(case)
    h = _run(case, lamella_stiffness(series, case), duration=0.3).histories
    veh = case.vehicle
    mass = veh.car_body_mass + 2 * veh.bogie_mass + 4 * veh.wheelset_mass
    theta = math.atan(0.1)
    share = (mass * G * math.sin(theta) + running_resistance(case, mass, 0.1)) / 2
    lam = h["lamella_mesh_force"].values
    tangential = math.cos(case.gear.pressure_angle) * lam.sum(axis=2).mean(axis=0)
    assert tangential == pytest.approx(share, rel=5e-3)  # measured +5.6e-4, +1.0e-3
    np.testing.assert_allclose(lam.sum(axis=2), h["mesh_force"].values, rtol=1e-12)
