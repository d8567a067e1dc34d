"""The dynamic factor: K_v,sim of a quasi-static run is 1; ISO 6336-1's resonance ratio and
K_v branches against the standard's own units and formulas written out here."""

import math

import numpy as np
import pytest
from rackdyn.fem.iso6336 import iso_stiffness_for_case
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.strength.dynamic_factor import (
    iso_dynamic_factor,
    running_in_allowance,
    simulated_dynamic_factor,
)
from rackdyn.rom.strength.life import evaluate_point, strength_curves


def test_quasi_static_run_has_k_v_sim_of_one():
    """Rigid rack (lumped track), constant mesh stiffness, smooth track, no settling
    transient: the mesh force stays at its static value. The lumped track because it is
    uniform along the track: on the flexible default the pinions pass over rack supports
    and the wheels over sleepers, which modulate the mesh force even on a smooth track."""
    case = default_case().replace("track", model="lumped")
    res = simulate(case, 9e8, duration=1.0, irregularity=False, progress=False,
                   settling_time=0.0)
    point = evaluate_point(case, res, curves=strength_curves(case, curve=None))
    for pin in point.pinions:
        # measured exactly 1 (the recorded force is constant to the last digit); the bound
        # asked of the library is 1e-3
        assert pin.dynamic.peak_factor == pytest.approx(1.0, abs=1e-12)
        assert pin.dynamic.p99_factor == pytest.approx(1.0, abs=1e-12)
    forces = [float(res.histories["mesh_force"].sel(pinion=j).mean()) for j in (1, 2)]
    share = res.metadata["static_tangential_force_per_pinion_N"] / math.cos(math.radians(14))
    # the two pinions share the load 0.12 % unequally; their sum is the statics' total
    assert sum(forces) == pytest.approx(2 * share, rel=2.4e-7)  # measured 4.8e-8


def test_simulated_dynamic_factor_by_hand():
    f = np.linspace(0.0, 20.0, 101)  # the 99th percentile of 0, 0.2, ..., 20 is 19.8
    d = simulated_dynamic_factor(f, 10.0)
    assert d.peak_factor == 2.0
    assert d.p99_factor == pytest.approx(1.98, rel=1e-12)
    with pytest.raises(ValueError, match="quasi_static"):
        simulated_dynamic_factor(f, 0.0)


def test_iso_resonance_ratio_in_the_standards_units():
    """ISO 6336-1: n_E1 = 30000 / (pi z_1) sqrt(c_gamma_alpha / m_red) [1/min] with c in
    N/(mm um) and m_red in kg/mm; N = n_1 / n_E1, n_1 = 60 v / (pi d_1)."""
    case = default_case()
    geo = pinion_rack_geometry(case)
    iso = iso_stiffness_for_case(case)
    b_mm = 60.0
    m_red = 439.0 / (geo.base_radius**2) / b_mm  # kg/mm
    n_e1 = 30000 / (math.pi * 22) * math.sqrt(iso.mesh_alpha / m_red)
    v = 30 / 3.6
    n_1 = 60 * v / (math.pi * 2 * geo.pitch_radius)
    kv = iso_dynamic_factor(speed=v, pitch=geo.pitch, mesh_stiffness=iso.mean_mesh_stiffness,
                            single_stiffness=iso.single * 1e9, reduced_mass=439.0
                            / geo.base_radius**2, tangential_force=14400.0, face_width=0.06,
                            eps_gamma=1.585, pitch_deviation_eff=40e-6,
                            profile_deviation_eff=50e-6)
    assert kv.resonance_ratio == pytest.approx(n_1 / n_e1, rel=1e-9)
    # main resonance range: K_v = C_v1 B_p + C_v2 B_f + C_v4 B_k + 1, line load in N/mm
    w = 14400.0 / b_mm
    bp, bf = iso.single * 40 / w, iso.single * 50 / w
    assert kv.range == "main resonance"
    assert kv.K_v == pytest.approx(0.32 * bp + 0.34 * bf + 0.90 * 1.0 + 1.0, rel=1e-12)


def test_iso_k_v_branches_join():
    base = dict(pitch=0.1, mesh_stiffness=1e9, single_stiffness=1.4e10, reduced_mass=3800.0,
                tangential_force=14400.0, face_width=0.06, eps_gamma=1.585,
                pitch_deviation_eff=40e-6, profile_deviation_eff=50e-6)
    f_e = math.sqrt(1e9 / 3800.0) / (2 * math.pi)
    at = {n: iso_dynamic_factor(speed=n * f_e * 0.1, **base) for n in (1.15, 1.1500001, 1.5,
                                                                        1.4999999, 0.2)}
    assert at[1.15].K_v == pytest.approx(at[1.1500001].K_v, rel=2e-7)  # measured 3.3e-8
    assert at[1.5].K_v == pytest.approx(at[1.4999999].K_v, rel=2e-7)  # measured 3.7e-8
    assert at[0.2].range == "subcritical" and at[1.5].range == "supercritical"
    assert running_in_allowance(46e-6, "Eh", 1500e6) == 3e-6
    assert running_in_allowance(46e-6, "V", 714e6) == pytest.approx(160 / 714 * 46e-6)
