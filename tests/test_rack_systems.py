"""Rack systems in the case (presets, pitch_mm, the geometry tolerance) and the mesh stiffness
of staggered lamellae (per lamella-disc pair, shared through the pinion shaft)."""

import math
import warnings

import numpy as np
import pytest
from rackdyn.fem.analytical import analytical_curve
from rackdyn.fem.iso6336 import iso_curve
from rackdyn.fem.lamellae import lamella_curves
from rackdyn.fem.load_sharing import disc_load_sharing
from rackdyn.fem.methods import stiffness_curve
from rackdyn.meshes.case import (
    CaseError,
    default_case,
    load_case,
    parse_case,
    with_overrides,
    write_case,
)
from rackdyn.meshes.geometry import (
    GEOMETRY_TOLERANCE,
    combined_contact,
    geometry_summary,
    pinion_rack_geometry,
)
from rackdyn.meshes.rack_systems import lamella_case
from rackdyn.rom.stiffness.lamellae import lamella_series, pitch_order_amplitudes

warnings.filterwarnings("ignore", message="Sainsot fillet")

ABT2 = {"rack": {"system": "abt"}}
ABT3 = {"rack": {"system": "abt", "lamellae": 3}}


# ----------------------------------------------------------------------------- the case


def test_strub_preset_is_the_default_case_bit_for_bit():
    c, d = parse_case({"rack": {"system": "strub"}}), default_case()
    assert (c.gear, c.rack, c.supports) == (d.gear, d.rack, d.supports)


def test_abt_preset_has_its_sourced_figures():
    c = parse_case(ABT2)
    assert c.gear.pitch == pytest.approx(0.120, rel=1e-15)  # Abt: 120 mm pitch
    assert c.rack.lamella_thickness == (0.025, 0.025)  # Furka lamella, 25 mm
    assert c.rack.lamella_stagger == 0.5  # offset by half a pitch
    assert c.gear.face_width == pytest.approx(0.050)  # the sum of the lamellae
    # bar below the root from the Furka mass, 36 kg/m, by hand (docstring of rack_systems)
    depth = (2 * 0.9 + 0.166) * 0.120 / math.pi
    fill = 0.5 + 0.166 * math.tan(math.radians(14.0)) / math.pi
    assert c.rack.base_height == pytest.approx(36.0 / 7850.0 / 0.025 - fill * depth, abs=1e-3)
    c3 = parse_case(ABT3)
    assert c3.rack.lamella_stagger == pytest.approx(1 / 3) and len(c3.rack.lamella_thickness) == 3


def test_abt_case_round_trips_through_toml(tmp_path):
    c = parse_case({"rack": {"system": "abt", "disc_torsional_stiffness_MN_m_per_rad": 40.0}})
    path = tmp_path / "abt.toml"
    write_case(c, path)
    text = path.read_text()
    assert "pitch_mm = 120.0" in text and "module_mm" not in text
    back = load_case(path)
    assert (back.gear, back.rack, back.supports) == (c.gear, c.rack, c.supports)


def test_pitch_mm_in_place_of_module_mm():
    c = parse_case({"gear": {"pitch_mm": 120.0}, "rack": {"teeth": 25},
                    "supports": {"count": 6}})
    assert c.gear.size_key == "pitch_mm"
    assert c.rack.teeth * c.gear.pitch == pytest.approx(3.0, rel=1e-15)
    with pytest.raises(CaseError, match=r"module_mm = 38.197 and pitch_mm = 120.*exactly one"):
        parse_case({"gear": {"module_mm": 38.197, "pitch_mm": 120.0}})
    with pytest.raises(CaseError, match=r"pitch_mm"):
        parse_case({"gear": {"pitch_mm": -1.0}})
    # an override of one key of the pair replaces the other
    m = with_overrides(c, {"gear.module_mm": 38.197})
    assert m.gear.size_key == "module_mm" and m.gear.module == pytest.approx(0.038197)
    assert with_overrides(m, {"gear.pitch_mm": 120.0}).gear == c.gear


def test_rounded_module_is_within_the_geometry_tolerance():
    """120 mm written as module_mm = 38.197: the 25-tooth bar ends 0.0146 mm short of the
    support at 3000 mm (by hand: 3000 - 25 pi 38.197), inside the 0.1 mm tolerance; a
    module 0.7 mm short (38.19: 2999.33 mm) is refused, and the message names the tolerance."""
    assert 3000.0 - 25 * math.pi * 38.197 == pytest.approx(0.0146, abs=1e-4)
    assert GEOMETRY_TOLERANCE == 1e-4
    c = parse_case({"gear": {"module_mm": 38.197}, "rack": {"teeth": 25},
                    "supports": {"count": 6}})
    assert c.rack.teeth == 25
    with pytest.raises(CaseError, match=r"up to 0.1 mm beyond it, the geometry tolerance"):
        parse_case({"gear": {"module_mm": 38.19}, "rack": {"teeth": 25},
                    "supports": {"count": 6}})


@pytest.mark.parametrize("data, needle", [
    ({"rack": {"lamellae": 2, "lamella_thickness_mm": [30.0, 30.0]}},
     "lamellae = 2 is not allowed with system = 'strub'; allowed: 1"),
    ({"rack": {"system": "abt", "lamella_thickness_mm": [25.0]}},
     "gives 1 thickness(es) for lamellae = 2"),
    ({"rack": {"system": "abt"}, "gear": {"face_width_mm": 60.0}},
     "face_width_mm = 60 must be the sum"),
    ({"rack": {"lamella_stagger_pitch": 0.5}}, "lamella_stagger_pitch = 0.5 is not allowed"),
    ({"rack": {"disc_torsional_stiffness_MN_m_per_rad": 10.0}},
     "disc_torsional_stiffness_MN_m_per_rad = 10 is not allowed with lamellae = 1"),
    ({"rack": {"system": "abt", "lamellae": 4}}, "lamellae = 4"),
    ({"rack": {"system": "locher"}}, "system = 'locher'"),
])
def test_bad_rack_keys_are_refused_naming_them(data, needle):
    with pytest.raises(CaseError) as err:
        parse_case(data)
    assert needle in str(err.value)


def test_geometry_reports_each_lamella_and_the_combined_contact():
    """Per lamella eps = 1.585 (the study's profile, scaled). Two lamellae at p/2: each has
    2 pairs over 0.585 p and 1 pair over 0.415 p; shifted by p/2 their single-pair stretches
    never overlap, their two-pair stretches overlap over 0.085 p: 3 to 4 pairs. Three at p/3:
    the single-pair stretches (0.415 p each, p/3 apart) cover every position, never all
    three at once: 4 to 5 pairs."""
    g2, g3 = pinion_rack_geometry(parse_case(ABT2)), pinion_rack_geometry(parse_case(ABT3))
    eps = g2.contact_ratio
    assert eps == pytest.approx(pinion_rack_geometry(default_case()).contact_ratio, rel=1e-9)
    assert combined_contact(g2) == (pytest.approx(2 * eps), 3, 4)
    assert combined_contact(g3) == (pytest.approx(3 * eps), 4, 5)
    text = geometry_summary(g2)
    assert "lamella 1:   25.00 mm thick, teeth offset  60.000 mm (0.5000 p)" in text
    assert f"combined contact ratio {2 * eps:9.4f}" in text and "3 to 4" in text


# ----------------------------------------------------------------------------- stiffness


def test_one_lamella_of_full_width_is_the_single_bar():
    case = default_case()
    for method, single in (("analytical", analytical_curve), ("iso", iso_curve)):
        lam = lamella_curves(case, method)
        ref = single(case)
        assert np.max(np.abs(lam.mesh_stiffness / ref.mesh_stiffness - 1)) < 1e-9
        assert np.array_equal(lam.load_share, np.ones((len(ref.position), 1)))


def test_two_aligned_half_width_lamellae_are_the_bar():
    """Every analytical term is a compliance over the face width (tooth beams, fillet and
    Hertz ~ 1/L, the bar's EI, GA, EA ~ b), so two 30 mm lamellae without stagger, rigidly
    coupled, carry what one 60 mm bar does, half each."""
    bar = default_case()
    two = bar.replace_sections({"rack": {"system": "abt", "lamellae": 2,
                                         "lamella_thickness": (0.03, 0.03)}})
    lam = lamella_curves(two, "analytical")
    ref = analytical_curve(bar)
    # measured 2.3e-9: rounding in the bar's solve, whose rigid-support penalty (1e6 x EA/l)
    # makes its stiffness matrix ill-conditioned
    assert np.max(np.abs(lam.mesh_stiffness / ref.mesh_stiffness - 1)) < 1.1e-8
    assert np.allclose(lam.load_share, 0.5, rtol=0, atol=1e-12)


def test_stagger_shifts_the_engagement_by_half_a_pitch():
    """ISO (engagement only, no supports): lamella 1's curve is lamella 0's moved by
    s p = 60 mm. On a grid of p/40 steps that is 20 samples."""
    case = parse_case(ABT2)
    p = case.gear.pitch
    X = 0.6 + np.arange(400) * p / 40
    lam = lamella_curves(case, "iso", positions=X)
    k0, k1 = lam.disc_stiffness[:, 0], lam.disc_stiffness[:, 1]
    assert np.array_equal(k1[20:], k0[:-20])
    assert not np.array_equal(k1, k0)


def _orders(case, method, n_max=6):
    lam = lamella_curves(case, method, n_positions=600)
    return (pitch_order_amplitudes(lam.total, case, n_max),
            pitch_order_amplitudes(lam.lamellae[0], case, n_max))


def test_two_lamellae_at_half_a_pitch_cancel_the_odd_orders():
    """From the model's curves over a support bay (5 pitches): the total's orders 1/p, 3/p,
    5/p are below 2 % of its 2/p order (measured 1.05 %, 0.26 %, 0.07 %: the supports stand
    under different teeth of the two lamellae, so their curves are not exact copies), while a
    single lamella's 1/p order is the largest of its own."""
    total, one = _orders(parse_case(ABT2), "analytical")
    assert np.all(total[[0, 2, 4]] < 0.02 * total[1])
    assert one[0] > one[1] and one[0] > 50 * total[0]
    iso_total, iso_one = _orders(parse_case(ABT2), "iso")  # no supports: exact
    assert np.all(iso_total[[0, 2, 4]] < 1e-12 * iso_total[1])
    assert iso_one[0] > iso_one[1]


def test_three_lamellae_at_a_third_keep_only_multiples_of_three():
    """Orders 1, 2, 4, 5 of 1/p below 2 % of the 3/p order (measured 0.82 %, 0.23 %, 0.17 %,
    0.06 %)."""
    total, one = _orders(parse_case(ABT3), "analytical")
    assert np.all(total[[0, 1, 3, 4]] < 0.02 * total[2])
    assert one[0] > 20 * total[2] * 0.02


def test_a_missing_tooth_moves_its_load_to_the_other_lamella():
    case = parse_case(ABT2)
    p = case.gear.pitch
    X = 0.6 + np.arange(250) * p / 50
    intact = lamella_curves(case, "analytical", positions=X)
    broken = lamella_curves(case, "analytical", positions=X, missing_teeth={0: [7]})
    lost = broken.lamellae[0].pairs_in_contact < intact.lamellae[0].pairs_in_contact
    assert lost.any()
    alone = broken.lamellae[0].pairs_in_contact == 0  # tooth 7 was lamella 0's only pair
    assert alone.any()
    assert np.all(broken.load_share[alone, 1] == 1.0)
    assert np.all(broken.load_share[lost, 1] > intact.load_share[lost, 1])
    assert np.array_equal(broken.disc_stiffness[:, 1], intact.disc_stiffness[:, 1])
    assert np.all(broken.mesh_stiffness[lost] >= broken.disc_stiffness[lost, 1])
    assert np.array_equal(broken.mesh_stiffness[~lost], intact.mesh_stiffness[~lost])


def test_shaft_coupling_is_a_spring_network_solved_as_one():
    """Discs on the hub through torsional springs k_t: the network hub -(k_t / r_b^2)- disc_j
    -(k_j)- rack, solved as a linear system for a unit hub displacement, gives the hub's
    stiffness and the disc forces."""
    case = parse_case({"rack": {"system": "abt", "disc_torsional_stiffness_MN_m_per_rad": 50.0}})
    rb = pinion_rack_geometry(case).base_radius
    kt = 50e6 / rb**2
    lam = lamella_curves(case, "analytical", n_positions=40)
    rigid = lamella_curves(parse_case(ABT2), "analytical", n_positions=40)
    assert np.array_equal(lam.disc_stiffness, rigid.disc_stiffness)
    for row in range(0, 40, 7):
        k = lam.disc_stiffness[row]
        K = np.diag(k + kt)  # unknowns: disc displacements; hub held at 1
        d = np.linalg.solve(K, kt * np.ones(2))
        forces = k * d
        assert lam.mesh_stiffness[row] == pytest.approx(forces.sum(), rel=1e-12)
        assert lam.load_share[row] == pytest.approx(forces / forces.sum(), rel=1e-12)
    assert np.all(lam.mesh_stiffness < rigid.mesh_stiffness)
    # a soft coupling evens the shares out
    soft = disc_load_sharing(rigid.disc_stiffness, 1e-6)[1]
    assert np.ptp(soft[:, 0]) < 0.01 * np.ptp(rigid.load_share[:, 0])


def test_each_disc_share_fluctuates_more_than_the_total():
    lam = lamella_curves(parse_case(ABT2), "analytical", n_positions=300)
    rel = np.ptp(lam.disc_stiffness, axis=0) / lam.disc_stiffness.mean(axis=0)
    assert np.all(rel > np.ptp(lam.mesh_stiffness) / lam.mesh_stiffness.mean())


def test_stiffness_curve_gives_the_whole_pinion_and_series_fit():
    case = parse_case(ABT2)
    total = stiffness_curve(case, "analytical")
    lam = lamella_curves(case, "analytical")
    assert np.array_equal(total.mesh_stiffness, lam.mesh_stiffness)
    assert total.pair_stiffness.shape[1] == sum(c.pair_stiffness.shape[1] for c in lam.lamellae)
    assert np.allclose(total.load_share.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    series = lamella_series(lam, case)
    assert series.total.k0 == pytest.approx(lam.mesh_stiffness.mean(), rel=1e-12)
    for s, c in zip(series.lamellae, lam.lamellae, strict=True):
        assert s.k0 == pytest.approx(c.mean, rel=1e-12)
        err = s.evaluate_space(c.position) - c.mesh_stiffness
        assert np.sqrt(np.mean(err**2)) <= 0.05 * s.k0 * 1.0001  # the case's 5 % target


def test_models_the_stiffness_methods_do_not_have_are_refused():
    soft = parse_case({"rack": {"system": "abt"},
                       "supports": {"vertical_stiffness_MN_per_m": 500.0}})
    with pytest.raises(CaseError, match="elastic supports are not allowed with"):
        stiffness_curve(soft, "analytical")


def test_lamella_case_carries_every_support():
    """Lamella 1 of Abt-2 (o = 60 mm): its bar gains a tooth and starts 60 mm before the first
    support, so all five supports (0 .. 2.4 m) stand under it, 60 mm into its frame."""
    case = parse_case(ABT2)
    one = lamella_case(case, 1)
    assert one.offset == pytest.approx(-0.06) and one.case.rack.teeth == 21
    assert one.case.supports.first_support == pytest.approx(0.06)
    assert one.case.supports.count == 5 and one.case.gear.face_width == 0.025


@pytest.mark.slow
def test_fe_per_lamella_is_within_the_bars_band_of_the_analytical_curve(tmp_path, monkeypatch):
    """The coarse FE curve (15 mm, hex20) of each Abt lamella-disc pair against the analytical
    curve of the same pair, within the band measured for the bar
    (tests/test_fe_stiffness.py: mean within 25 %; measured there +23.6 %, pointwise ratios
    0.98-1.38). Measured per lamella: mean +1.5 % and +2.0 %, pointwise 0.93-1.13."""
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    case = parse_case(ABT2)
    fe = lamella_curves(case, "fe", n_positions=20, size=0.015)
    ana = lamella_curves(case, "analytical", positions=fe.position)
    for j in range(2):
        ratio = fe.disc_stiffness[:, j] / ana.disc_stiffness[:, j]
        assert ratio.mean() == pytest.approx(1.0, abs=0.25)
        assert np.all(np.abs(ratio - 1.0) < 0.38)
    assert np.allclose(fe.load_share.sum(axis=1), 1.0)
    # the FE lamellae are the same plate under different teeth: their means agree closely
    assert fe.disc_stiffness[:, 1].mean() == pytest.approx(fe.disc_stiffness[:, 0].mean(),
                                                           rel=0.02)  # measured 0.2 %


def test_example_abt_case_and_its_csv(tmp_path):
    from pathlib import Path

    from rackdyn.fem.curve import read_curve_csv

    path = Path(__file__).resolve().parents[1] / "examples" / "abt_two_lamellae.toml"
    case = load_case(path)
    assert (case.gear, case.rack) == (parse_case(ABT2).gear, parse_case(ABT2).rack)
    curve = stiffness_curve(case, "iso")
    curve.write_csv(tmp_path / "k.csv")
    df = __import__("pandas").read_csv(tmp_path / "k.csv")
    assert {"lamella_0_load_share", "lamella_1_stiffness_N_per_m"} <= set(df.columns)
    assert np.allclose(df["lamella_0_load_share"] + df["lamella_1_load_share"], 1.0)
    back = read_curve_csv(tmp_path / "k.csv")
    assert back.load_share.shape[1] == curve.pair_stiffness.shape[1]
