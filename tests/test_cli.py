"""The rackdyn command line: subcommands, bad input gives status 2 and no traceback."""

import subprocess
import sys

import pandas as pd
import pytest

from rackdyn.app.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "rackdyn.app.cli", *args],
                          capture_output=True, text=True, check=False)


def test_geometry_prints_summary(capsys):
    assert main(["geometry"]) == 0
    out = capsys.readouterr().out
    assert "contact ratio" in out and "UNDERCUT" in out


def test_stiffness_csv(tmp_path):
    out = tmp_path / "k.csv"
    assert main(["stiffness", "--method", "analytical", "--positions", "60", "--out",
                 str(out)]) == 0
    df = pd.read_csv(out)
    assert len(df) == 60 and "mesh_stiffness_N_per_m" in df.columns


def test_simulate_with_a_curve_file(tmp_path):
    curve = tmp_path / "k.csv"
    assert main(["stiffness", "--method", "iso", "--out", str(curve)]) == 0
    assert main(["simulate", "--grade", "80", "--speed", "25", "--stiffness", str(curve),
                 "--duration", "0.3", "--out", str(tmp_path / "sim")]) == 0
    hist = pd.read_parquet(tmp_path / "sim" / "histories.parquet")
    assert "mesh_force_1_N" in hist.columns
    assert (tmp_path / "sim" / "summary.csv").exists()


def test_simulate_writes_its_histories_as_the_run_goes(tmp_path, monkeypatch):
    """The command's histories go to their file chunk by chunk (rackdyn.rom.dynamics.
    histories_file), not from a record held to the end; the file is the one read back."""
    from rackdyn.rom.dynamics.histories_file import HistoriesWriter
    from rackdyn.rom.dynamics.simulate import read_histories

    appended, records = [], []
    append, write_record = HistoriesWriter.append, HistoriesWriter.write_record
    monkeypatch.setattr(HistoriesWriter, "append",
                        lambda self, t, v: (appended.append(v.shape[1]), append(self, t, v)))
    monkeypatch.setattr(HistoriesWriter, "write_record",
                        lambda self, t, r: (records.append(r.shape), write_record(self, t, r)))
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "0.3", "--out", str(out)]) == 0
    assert len(appended) > 1 and not records  # several chunks, no whole record
    assert read_histories(out / "histories.parquet").sizes["time"] == sum(appended)


def test_sweep_full_histories_writes_every_channel(tmp_path, monkeypatch):
    """rackdyn sweep --full-histories keeps every point's full histories (default: none);
    rackdyn report passes --full-histories to build_report."""
    import pyarrow.parquet as pq

    out = tmp_path / "sw"
    assert main(["sweep", "--methods", "analytical", "--grades", "100", "--speeds", "30",
                 "--duration", "0.02", "--workers", "1", "--full-histories",
                 "--out", str(out)]) == 0
    (kept,) = (out / "parts").glob("*_histories.parquet")
    names = pq.read_table(kept).column_names
    assert {"mesh_force_1_N", "wheel_vertical_force_4_right_N",
            "rack_fastener_vertical_force_2_N"} <= set(names)
    import rackdyn

    seen = {}
    monkeypatch.setattr(rackdyn, "build_report", lambda *a, **kw: seen.update(kw) or "x")
    for flag, want in (([], False), (["--full-histories"], True)):
        assert main(["report", "--methods", "analytical", "--out", str(tmp_path / "r"),
                     *flag]) == 0
        assert seen["full_histories"] is want


@pytest.mark.parametrize("args, needle", [
    (["stiffness", "--method", "analytical", "--positions", "1", "--out", "x.csv"],
     "at least 2"),
    (["stiffness", "--method", "spline", "--out", "x.csv"], "invalid choice"),
    (["simulate", "--speed", "-3", "--out", "d"], "> 0"),
    (["simulate", "--grade", "ten", "--out", "d"], "not a number"),
    (["simulate", "--stiffness", "missing.csv", "--out", "d"], "does not exist"),
    (["mesh", "rack", "--out", "rack.stl"], ".msh or .vtu"),
    (["stiffness", "--method", "iso", "--size", "5", "--out", "x.csv"], "--size applies"),
    (["geometry", "--case", "nope.toml"], "does not exist"),
    (["report", "--comparison-duration", "-1", "--out", "r"], "-1 s is not allowed"),
    (["report", "--rom-error-duration", "0", "--out", "r"], "0 s is not allowed"),
    (["simulate", "--case", "elastic.toml", "--out", "d"], "count them twice"),
    (["sweep", "--case", "elastic.toml", "--out", "d"], "count them twice"),
])
def test_bad_input_exits_2_without_traceback(tmp_path, args, needle):
    (tmp_path / "elastic.toml").write_text("[supports]\nvertical_stiffness_MN_per_m = 500.0\n")
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", *args], cwd=tmp_path,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr
    assert "Traceback" not in proc.stderr
