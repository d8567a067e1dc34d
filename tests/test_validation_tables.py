"""The validation runs' tables as CSV files (``--out DIR``; rackdyn.validation.run_tables),
which the documentation's validation pages are built from (docs/publish.py)."""

import math

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.validation import compare_stiffness, lateral
from rackdyn.validation.run_tables import write_tables


def test_write_tables_writes_a_named_index_and_drops_a_plain_one(tmp_path):
    plain = pd.DataFrame({"x_m": [1.0, 2.0]})
    named = pd.DataFrame({"y_N": [3.0]}, index=pd.Index([0.5], name="t_s"))
    paths = write_tables(tmp_path / "out", {"plain": plain, "named": named})
    assert [p.name for p in paths] == ["plain.csv", "named.csv"]
    assert (tmp_path / "out" / "plain.csv").read_text().splitlines() == ["x_m", "1", "2"]
    assert (tmp_path / "out" / "named.csv").read_text().splitlines() == ["t_s,y_N", "0.5,3"]


def test_compare_stiffness_writes_its_table_and_the_support_line_is_where_a_bar_bends(tmp_path):
    """The ISO element and the analytical teeth without the rack body have no support
    modulation by construction (no beam on supports), so no line at 1/L; the rack bar on its
    supports puts one there."""
    compare_stiffness.main(["--no-fe", "--out", str(tmp_path)])
    df = pd.read_csv(tmp_path / "compare_stiffness.csv", index_col="method")
    assert list(df.index) == ["analytical", "analytical_without_rack_body", "iso"]
    assert df.loc["analytical", "mean_over_analytical"] == 1.0
    assert df.peak_at_1_per_L.to_dict() == {"analytical": "yes",
                                            "analytical_without_rack_body": "no", "iso": "no"}
    assert (df.peak_at_1_per_p == "yes").all()
    # the bar in series softens the mesh: 1/k_mesh gains the bar's compliance
    assert df.loc["analytical", "mean_N_per_um"] < df.loc["analytical_without_rack_body",
                                                          "mean_N_per_um"]
    assert all(c.endswith(("_N_per_um", "_analytical")) or c.startswith("peak_at")
               for c in df.columns)


def test_lateral_excitation_bands_add_up_to_the_whole_band():
    """Band RMS of one spectrum over adjacent bands add in quadrature (Parseval)."""
    df = lateral.excitation_table(5)
    for kind, grp in df.groupby("kind"):
        whole = grp[(grp.wavelength_from_m == 1.5) & (grp.wavelength_to_m == 300.0)].rms_mm
        parts = grp[~((grp.wavelength_from_m == 1.5) & (grp.wavelength_to_m == 300.0))]
        assert len(parts) == len(lateral.BANDS_M)
        assert math.sqrt((parts.rms_mm ** 2).sum()) == pytest.approx(float(whole.iloc[0]),
                                                                     rel=1e-4), kind


def test_fe_convergence_gives_the_dofs_of_a_curve_read_back_from_the_cache(tmp_path,
                                                                           monkeypatch):
    """A curve served by the FE cache carries no timings of its own: the table reads the
    dofs stored with the cache entry, the same as the run that computed it."""
    from rackdyn.validation.fe_convergence import convergence_table

    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    first = convergence_table(default_case(), [15.0])
    again = convergence_table(default_case(), [15.0])
    assert first.rack_dofs.iloc[0] > 0 and first.pinion_dofs.iloc[0] > 0
    pd.testing.assert_frame_equal(first, again)
