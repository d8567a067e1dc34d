"""The report: every referenced file exists, every figure has data, the study comparison is
there with its ratios."""

import re

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.validation.report import build_report, static_mesh_force, study_value


def test_study_interpolation_and_static_force():
    assert study_value("mesh_force_mean", 50) == pytest.approx(6e3)
    assert study_value("mesh_force_mean", 150) == pytest.approx(16.5e3)
    # 28,973 kg at 50 permille: 14.2 kN grade force + 0.57 kN resistance, 2 pinions, cos 14
    assert static_mesh_force(default_case(), 0.05) == pytest.approx(
        (14194 + 0.002 * 28973 * 9.81 * 0.99875) / 2 / 0.97030, rel=1e-3)


@pytest.mark.slow
def test_small_report_is_complete(tmp_path):
    index = build_report(default_case(), tmp_path, ("analytical", "iso"), grades=[0.05, 0.25],
                         speeds=[20 / 3.6, 30 / 3.6], duration=0.5, workers=1, progress=False)
    text = index.read_text()
    refs = re.findall(r'(?:src|href)="?\'?([^"\'> ]+\.(?:png|csv))', text)
    assert len(refs) > 20
    for ref in refs:
        path = tmp_path / ref
        assert path.exists(), ref
        assert path.stat().st_size > (3000 if ref.endswith(".png") else 50), ref
    pngs = [r for r in refs if r.endswith(".png")]
    assert all((tmp_path / r).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for r in pngs)
    cmp = pd.read_csv(tmp_path / "tables" / "study_comparison.csv")
    assert {"model_kN", "study_kN", "ratio_model_to_study"} <= set(cmp.columns)
    assert len(cmp) == 2 * 2 * 2  # mean and RMS, 2 grades, 2 methods
    assert "Comparison with the study" in text and "f_m" in text
    assert "figures/track_receptance.png" in refs and "tables/track_receptance.csv" in refs
