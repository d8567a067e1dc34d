"""The analytical mesh stiffness curve on the default case."""

import math

import numpy as np
import pytest
from rackdyn.fem.analytical import analytical_curve, pair_compliance
from rackdyn.fem.iso6336 import iso_stiffness_for_case
from rackdyn.fem.load_sharing import mesh_stiffness_from_compliance
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import contact_states, pinion_rack_geometry


@pytest.fixture(scope="module")
def case():
    return default_case()


@pytest.fixture(scope="module")
def segment(case):
    return analytical_curve(case, span="segment", n_positions=4800)


def amplitude(curve, freq):
    k = curve.mesh_stiffness - curve.mean
    spec = np.abs(np.fft.rfft(k)) * 2 / len(k)
    f = np.fft.rfftfreq(len(k), d=curve.position[1] - curve.position[0])
    return f, spec, spec[np.argmin(np.abs(f - freq))]


def test_spectrum_has_pitch_and_support_peaks(segment):
    f, spec, a_p = amplitude(segment, 1 / 0.1)
    _, _, a_l = amplitude(segment, 1 / 0.6)
    background = np.median(spec[(f > 0) & (f < 30)])
    assert a_p > 20 * background
    assert a_l > 20 * background
    # the support line is a true peak: above its neighbours
    i = np.argmin(np.abs(f - 1 / 0.6))
    assert spec[i] > spec[i - 1] and spec[i] > spec[i + 1]


def test_without_rack_body_curve_has_pitch_period_only(case):
    curve = analytical_curve(case, include_rack_body=False, n_positions=600)
    k = curve.mesh_stiffness.reshape(6, 100)  # 6 pitches of 100 samples
    assert np.allclose(k, k[0], rtol=1e-6)  # p = 100.00004 mm: 6 p differs from L by 0.2 um


def test_single_pair_peak_is_near_isos_theoretical_single_stiffness(case):
    """ISO 6336-1's theoretical single stiffness c'_th (its fit to the deformation of one
    tooth pair of solid gears, before the correction C_M for measured values), corrected to
    this basic rack by C_B, is the stiffest single pair: the analytical pair without the rack
    body peaks 10.8 % above it in the single-pair zone (measured; 4.0 % above c'_th alone).
    Different theories of the same teeth: within 15 %."""
    iso = iso_stiffness_for_case(case)
    theoretical = iso.single_theoretical * iso.c_b * 1e9 * case.gear.face_width  # N/m
    curve = analytical_curve(case, include_rack_body=False, n_positions=600)
    peak = curve.mesh_stiffness[curve.pairs_in_contact == 1].max()
    assert peak == pytest.approx(theoretical, rel=0.15)  # measured +10.8 %


def test_rack_body_softens_and_elastic_supports_soften_more(case):
    rigid = analytical_curve(case).mean
    no_body = analytical_curve(case, include_rack_body=False).mean
    soft = analytical_curve(case.replace("supports", vertical_stiffness=50e6,
                                         longitudinal_stiffness=50e6)).mean
    near_rigid = analytical_curve(case.replace("supports", vertical_stiffness=1e15,
                                               longitudinal_stiffness=1e15)).mean
    assert soft < rigid < no_body
    assert near_rigid == pytest.approx(rigid, rel=9e-5)  # measured 1.9e-5


def test_single_pair_is_series_of_compliances(case):
    geo = pinion_rack_geometry(case)
    curve = analytical_curve(case, include_rack_body=False, n_positions=300)
    cs = contact_states(geo, curve.position)
    single = cs.pairs_in_contact == 1
    i = np.nonzero(single)[0][0]
    j = np.nonzero(cs.active[i])[0][0]
    pc = pair_compliance(geo, case.material.youngs_modulus, case.material.poisson_ratio,
                         cs.pinion_radius[i, j], cs.rack_height[i, j])
    total = (pc.pinion_bending + pc.pinion_shear + pc.pinion_axial + pc.pinion_fillet
             + pc.rack_bending + pc.rack_shear + pc.rack_axial + pc.hertz)
    assert curve.mesh_stiffness[i] == pytest.approx(1 / total, rel=1e-12)


def test_coupled_two_pair_mesh_by_hand():
    c1, c2, b12 = 1.0e-9, 2.0e-9, 0.4e-9
    C = np.array([[[c1 + 0.5e-9, b12], [b12, c2 + 0.5e-9]]])
    k, share = mesh_stiffness_from_compliance(C, np.array([[True, True]]))
    inv = np.linalg.inv(C[0])
    assert k[0] == pytest.approx(inv.sum())
    assert share[0].sum() == pytest.approx(1.0)
    # coupling through the rack lowers the stiffness below the sum of independent pairs
    assert k[0] < 1 / (c1 + 0.5e-9) + 1 / (c2 + 0.5e-9)


def test_inactive_pairs_carry_no_load():
    C = np.array([[[1e-9, 5e-10], [5e-10, 1e-9]]])
    k, share = mesh_stiffness_from_compliance(C, np.array([[True, False]]))
    assert k[0] == pytest.approx(1e9) and share[0, 1] == 0.0


def test_curve_csv_round_trip(tmp_path, case):
    from rackdyn.fem.curve import read_curve_csv

    curve = analytical_curve(case, n_positions=120)
    path = tmp_path / "k.csv"
    curve.write_csv(path)
    back = read_curve_csv(path)
    assert np.allclose(back.mesh_stiffness, curve.mesh_stiffness, rtol=1e-8)
    header = path.read_text().splitlines()[0]
    assert "position_m" in header and "mesh_stiffness_N_per_m" in header


def test_full_addendum_case_has_three_pair_zones():
    case = default_case().replace("gear", contact_path="full_addendum")
    curve = analytical_curve(case, n_positions=600)
    assert set(np.unique(curve.pairs_in_contact)) == {2, 3}
    assert math.isfinite(curve.mean)


def test_single_pair_positions_carry_the_whole_load_through_that_pair(case):
    """Load balance of the pairs: at every position the shares sum to 1; where one pair is
    in contact it carries everything, so its pair stiffness (teeth, Hertz and the rack body
    under it) is the mesh stiffness (measured to 2e-16)."""
    curve = analytical_curve(case, n_positions=300)
    np.testing.assert_allclose(curve.load_share.sum(axis=1), 1.0, rtol=1e-15)
    single = curve.pairs_in_contact == 1
    col = np.argmax(curve.load_share[single], axis=1)
    np.testing.assert_allclose(curve.pair_stiffness[single, col], curve.mesh_stiffness[single],
                               rtol=1e-15)


def test_rack_body_axis_is_the_bars_mid_height(case):
    """The beam's axis is the centroid of the bar below the rack root line: 60 mm high in
    the default case, so 30 mm below the root line."""
    from rackdyn.fem.analytical import rack_body_beam

    geo = pinion_rack_geometry(case)
    assert case.rack.base_height == pytest.approx(0.060)
    assert rack_body_beam(case, geo).axis_y == pytest.approx(geo.rack_root_y - 0.030,
                                                             abs=1e-15)
