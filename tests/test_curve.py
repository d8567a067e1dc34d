"""fem.curve: a curve CSV that cannot be used raises CurveFileError (a ValueError, not a
CaseError) naming the file and what is wrong."""

import numpy as np
import pytest
from rackdyn.fem.curve import CurveFileError, read_curve_csv
from rackdyn.meshes.case import CaseError


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, needle", [
    (None, "does not exist"),
    ("x_m,k\n0,1\n", "has no column 'position_m'"),
    ("position_m,mesh_stiffness_N_per_m\n0,1\n0.1,1\n", "needs >= 4 rows"),
    ("position_m,mesh_stiffness_N_per_m\n0,1\n0.1,-1\n0.2,1\n0.3,1\n", "row 2: -1 is not allowed"),
    ("position_m,mesh_stiffness_N_per_m\n0,1\n0.1,1\n0.3,1\n0.4,1\n", "increase uniformly"),
])
def test_bad_curve_file_is_a_curve_file_error(tmp_path, text, needle):
    path = tmp_path / "k.csv" if text is None else _write(tmp_path / "k.csv", text)
    with pytest.raises(CurveFileError, match=needle) as info:
        read_curve_csv(path)
    assert "k.csv" in str(info.value)
    assert isinstance(info.value, ValueError) and not isinstance(info.value, CaseError)


def test_minimal_curve_file_reads_as_one_pair(tmp_path):
    x = np.arange(6) * 0.1
    rows = "\n".join(f"{a},{1e9 + a}" for a in x)
    curve = read_curve_csv(_write(tmp_path / "k.csv", "position_m,mesh_stiffness_N_per_m\n"
                                  + rows + "\n"))
    np.testing.assert_allclose(curve.mesh_stiffness, 1e9 + x)
    assert curve.pair_stiffness.shape == (6, 1)
