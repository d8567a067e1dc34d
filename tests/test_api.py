"""The Python API (``import rackdyn``): each name is the one implementation it documents, and
the documented behaviour holds (units, errors)."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

import rackdyn

API = ["load_case", "default_case", "Case", "CaseError", "geometry", "stiffness_curve",
       "fit_series", "simulate", "sweep", "build_report", "life", "route", "geometry_summary",
       "drive_statics",
       "static_mesh_force", "simulation_indices", "amplitude_spectrum", "channel_spectrum",
       "find_mesh_peaks", "bay_summary", "load_compiled_kernels"]


def test_api_names_are_the_package_functions():
    assert set(rackdyn.__all__) == {"__version__", *API}
    for name in API:
        module, attr = rackdyn._API[name]
        assert getattr(rackdyn, name) is getattr(importlib.import_module(module), attr), name
        assert name in dir(rackdyn)
        assert getattr(rackdyn, name).__doc__, f"{name} has no docstring"


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'stiffness'"):
        rackdyn.stiffness  # noqa: B018


def test_case_and_geometry_in_si():
    case = rackdyn.default_case()
    assert isinstance(case, rackdyn.Case)
    geo = rackdyn.geometry(case)
    # module 31.831 mm, 22 teeth: pitch radius m z / 2, pitch pi m (SI: m)
    assert geo.pitch_radius == pytest.approx(0.031831 * 22 / 2, rel=1e-4)
    assert geo.pitch == pytest.approx(math.pi * 0.031831, rel=1e-5)


def test_load_case_error_is_a_case_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gear]\nmodule_mm = -1\n")
    with pytest.raises(rackdyn.CaseError, match="module_mm"):
        rackdyn.load_case(bad)
    assert issubclass(rackdyn.CaseError, ValueError)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(method="spline"), "method 'spline': must be one of analytical, fe, iso"),
    (dict(method="iso", size=0.005), "applies to method 'fe' only"),
])
def test_stiffness_curve_refuses_bad_arguments(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        rackdyn.stiffness_curve(rackdyn.default_case(), **kwargs)


def hand_contact_ratio():
    """Transverse contact ratio of the default pinion on its rack, worked by hand (ISO 21771
    geometry): m = 31.831 mm, z = 22, alpha = 14 deg, pinion tip r + 0.9 m; the path of
    contact runs from the pinion's form circle r_F = 340.02 mm (where the undercut ends; the
    study's brief) to its tip circle, g = sqrt(r_a^2 - r_b^2) - sqrt(r_F^2 - r_b^2), over the
    base pitch p_b = pi m cos(alpha): 1.5842."""
    m, z, alpha = 31.831e-3, 22, math.radians(14.0)
    r = m * z / 2
    r_b, r_a, r_f = r * math.cos(alpha), r + 0.9 * m, 340.02e-3
    path = math.sqrt(r_a**2 - r_b**2) - math.sqrt(r_f**2 - r_b**2)
    return path / (math.pi * m * math.cos(alpha))


def test_iso_curve_switches_pairs_as_the_hand_contact_ratio_says():
    """ISO 6336-1 through the API: the engagement-only curve takes c_gamma_alpha b / eps per
    pair in contact (one or two), so its mean over a bay is c_gamma_alpha b when the share of
    positions with two pairs is eps - 1; that share, sampled at 1000 positions per pitch,
    against the hand contact ratio (measured 8e-4: r_F given to 10 um moves eps by 7.6e-4)."""
    from rackdyn.fem.iso6336 import iso_stiffness_for_case

    case = rackdyn.default_case()
    curve = rackdyn.stiffness_curve(case, "iso", n_positions=6000)
    iso = iso_stiffness_for_case(case)
    per_pair = iso.mesh_alpha * 1e9 * case.gear.face_width / iso.contact_ratio  # N/m
    np.testing.assert_allclose(np.unique(curve.mesh_stiffness), [per_pair, 2 * per_pair],
                               rtol=1e-15)
    assert curve.pairs_in_contact.mean() == pytest.approx(hand_contact_ratio(), abs=2.5e-3)
    assert curve.mean == pytest.approx(iso.mesh_alpha * 1e9 * case.gear.face_width,
                                       rel=5.5e-5)  # measured 1.1e-5 (sampling)
    series = rackdyn.fit_series(curve, case)
    assert series.k0 == pytest.approx(curve.mean, rel=7e-7)  # measured 1.4e-7
    x = np.linspace(curve.position[0], curve.position[-1], 7)
    assert np.all(series.evaluate_space(x) > 0)


def test_load_compiled_kernels_is_false_without_a_build_or_when_turned_off(tmp_path,
                                                                           monkeypatch):
    """No build in the result cache (the suite's own), or RACKDYN_AHEAD_OF_TIME=0: False, the
    kernels just in time. (True after rackdyn compile: tests/test_kernels.py.)"""
    from rackdyn.meshes import ahead_of_time

    monkeypatch.setattr(ahead_of_time, "_ENABLED", None)
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    assert rackdyn.load_compiled_kernels() is False
    monkeypatch.setenv("RACKDYN_AHEAD_OF_TIME", "0")
    assert rackdyn.load_compiled_kernels() is False
    assert ahead_of_time.enabled_folder() is None
