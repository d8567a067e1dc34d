"""The ROM error study (rackdyn.validation.rom_error): series against the full table.

Independent references: a curve that *is* three harmonics is reproduced exactly by its
three-term series, so the dynamics with series and table must agree (the only difference is
the table's linear interpolation between 300 samples); a series cut to its mean k0 loses
the stiffness modulation that drives the mesh force fluctuation, so its error must be
large.
"""

import numpy as np
import pytest
from rackdyn.fem.curve import StiffnessCurve
from rackdyn.meshes.case import default_case
from rackdyn.rom.stiffness.model import fit_curve
from rackdyn.validation.rom_error import rom_error_table, rom_error_text


def _case():
    # lumped track named explicitly, short runs: the study compares two stiffness
    # descriptions on the same dynamics, which track carries them does not enter the check
    c = default_case().replace("track", model="lumped")
    return c.replace("operation", settling_time=0.2)


def _three_harmonics(case):
    L = case.supports.spacing
    p = L / 6
    n = 300
    x = np.arange(n) * (L / n)
    k0 = 8.0e8
    k = k0 * (1 + 0.10 * np.cos(2 * np.pi * x / p) + 0.05 * np.cos(2 * np.pi * x / L)
              + 0.03 * np.sin(4 * np.pi * x / p))
    zeros = np.zeros((n, 1))
    return StiffnessCurve("analytical", x, k, zeros, zeros, np.ones(n, int), p, L)


@pytest.mark.slow
def test_error_vanishes_when_the_series_reproduces_the_table_and_not_when_cut():
    case = _case()
    curve = _three_harmonics(case)
    exact = fit_curve(curve, case, n_terms=3)
    assert exact.rms_residual_percent < 1e-6
    cut = fit_curve(curve, case, n_terms=1)  # the largest harmonic only
    t_exact = rom_error_table(case, {"analytical": curve}, {"analytical": exact},
                              duration=0.6, workers=1)
    t_cut = rom_error_table(case, {"analytical": curve}, {"analytical": cut}, duration=0.6,
                            workers=1)
    e = t_exact.loc[("analytical", "series")]
    assert abs(e.mesh_force_rms_error_percent) < 0.5
    assert abs(e.pinion_angular_acceleration_rms_error_percent) < 0.5
    assert abs(e.mesh_force_mean_error_percent) < 3.3e-5  # measured 6.5e-6 %
    c = t_cut.loc[("analytical", "series")]
    assert abs(c.mesh_force_rms_error_percent) > 5.0
    # the table rows are the same runs in both calls (same curve, same irregularity)
    assert t_cut.loc[("analytical", "table"), "mesh_force_rms_N"] == pytest.approx(
        t_exact.loc[("analytical", "table"), "mesh_force_rms_N"], rel=1e-12)
    assert t_exact.loc[("analytical", "table"), "terms"] == 300
    text = rom_error_text(t_cut, "lumped")
    assert "lumped track" in text and "1 terms" in text


def test_text_names_the_worst_method():
    import pandas as pd

    idx = pd.MultiIndex.from_tuples([("analytical", "series"), ("analytical", "table"),
                                     ("iso", "series"), ("iso", "table")],
                                    names=["method", "stiffness"])
    t = pd.DataFrame({"terms": [15, 300, 10, 300],
                      "fit_rms_residual_percent_of_k0": [5.0, 0.0, 4.7, 0.0],
                      "mesh_force_rms_error_percent": [-2.0, 0.0, -30.0, 0.0],
                      "pinion_angular_acceleration_rms_error_percent": [1.0, 0.0, 5.0, 0.0]},
                     index=idx)
    text = rom_error_text(t, "flexible")
    assert "most for the iso curve (30.0 %" in text
    assert "analytical: 15 terms" in text
    more = pd.DataFrame({"terms": [20], "fit_rms_residual_percent_of_k0": [2.8],
                         "mesh_force_rms_error_percent": [3.0],
                         "pinion_angular_acceleration_rms_error_percent": [3.0]},
                        index=pd.MultiIndex.from_tuples([("iso", "series at 1 %")],
                                                        names=["method", "stiffness"]))
    text = rom_error_text(pd.concat([t, more]), "flexible")
    assert "iso 20 terms +3.0 %" in text
    assert "the iso curve keeps 2.8 % residual with all 20 terms (target 1 %)" in text
