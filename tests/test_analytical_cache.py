"""rackdyn.fem.analytical_cache: the analytical curve from the result cache is the computed
curve, bit for bit, with its warnings; another case is another entry."""

import dataclasses
import os
import subprocess
import sys
import warnings

import numpy as np
from rackdyn.fem import analytical, analytical_cache
from rackdyn.fem.methods import stiffness_curve
from rackdyn.meshes.case import default_case

FIELDS = ("position", "mesh_stiffness", "pair_stiffness", "load_share", "pairs_in_contact")


def _recorded(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn()
    return out, [(w.category, str(w.message)) for w in caught]


def test_a_loaded_curve_is_the_computed_curve_with_its_warnings(tmp_path, monkeypatch):
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    case = default_case()
    direct, direct_warnings = _recorded(lambda: analytical.analytical_curve(case))
    # the default pinion's fillet is outside Sainsot's fitted range: one warning, which the
    # stored curve must give again
    assert any("Sainsot" in m for _, m in direct_warnings)
    first, first_warnings = _recorded(lambda: stiffness_curve(case, "analytical"))
    entries = list(tmp_path.glob("*.npz"))
    assert len(entries) == 1
    loaded, loaded_warnings = _recorded(lambda: stiffness_curve(case, "analytical"))
    assert len(list(tmp_path.glob("*.npz"))) == 1  # loaded, not stored again
    for curve in (first, loaded):
        for name in FIELDS:
            assert np.array_equal(getattr(curve, name), getattr(direct, name)), name
            assert getattr(curve, name).dtype == getattr(direct, name).dtype
        assert (curve.method, curve.pitch, curve.support_spacing) == \
            (direct.method, direct.pitch, direct.support_spacing)
        assert curve.metadata == direct.metadata
    assert first_warnings == loaded_warnings == direct_warnings


def test_another_case_is_another_entry_and_the_case_files_name_is_not_in_the_key(
        tmp_path, monkeypatch):
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    warnings.simplefilter("ignore")
    case = default_case()
    base = stiffness_curve(case, "analytical")
    stiff = case.replace("material", youngs_modulus=1.1 * case.material.youngs_modulus)
    other = stiffness_curve(stiff, "analytical")
    assert len(list(tmp_path.glob("*.npz"))) == 2
    # not the first entry's curve: every compliance of the potential-energy method (teeth,
    # fillet, contact, rack bar) is 1/E times a function of Poisson's ratio, so k_m scales
    # with E (measured 1.1 to 3.9e-10)
    ratio = other.mesh_stiffness.mean() / base.mesh_stiffness.mean()
    assert abs(ratio - 1.1) < 2e-9, ratio
    renamed = analytical_cache.analytical_curve(dataclasses.replace(case, source="elsewhere.toml"))
    assert len(list(tmp_path.glob("*.npz"))) == 2  # the same physics: the same entry
    assert renamed.metadata["case"] == "elsewhere.toml"
    assert np.array_equal(renamed.mesh_stiffness, base.mesh_stiffness)
    fewer = stiffness_curve(case, "analytical", n_positions=50)  # other positions
    assert len(list(tmp_path.glob("*.npz"))) == 3 and fewer.position.size == 50


LOAD = """
import sys, warnings
warnings.simplefilter("ignore")
from rackdyn.meshes.case import default_case
from rackdyn.fem.methods import stiffness_curve
stiffness_curve(default_case(), "analytical")
print("scipy.linalg" in sys.modules)
"""


def test_a_loaded_curve_needs_no_scipy_linalg(tmp_path):
    """What the cache saves a lumped-track command: the rack bar's banded solve, and the
    import of scipy.linalg it brings (0.16-0.18 s)."""
    env = dict(os.environ, RACKDYN_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", LOAD], env=env, capture_output=True,
                           text=True, check=True).stdout.split()[-1] for _ in range(2)]
    assert runs == ["True", "False"]  # computed, then loaded
