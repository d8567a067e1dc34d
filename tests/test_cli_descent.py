"""``rackdyn simulate --mode`` (descent, coasting, stops): the run, the stop's report line and
the refusals (exit 2, the field named, nothing written)."""

import subprocess
import sys

import pandas as pd
import pytest

from rackdyn.app.cli import main

LUMPED = "[track]\nmodel = \"lumped\"\n[operation]\nlumped_time_step_s = 1.0e-4\n"


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "lumped.toml"
    path.write_text(LUMPED)
    return path


def _emergency_stop(case_file, speed_kmh: float, grade_permille: float, out, capsys):
    """Run ``rackdyn simulate --mode stop --downhill`` from ``speed_kmh`` on
    ``grade_permille``; (simulated, closed form) stopping distances [m] of its stop line."""
    import re

    assert main(["simulate", "--case", str(case_file), "--mode", "stop", "--downhill",
                 "--from-speed", f"{speed_kmh:g}", "--grade", f"{grade_permille:g}",
                 "--stiffness", "analytical", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    found = re.search(r"stopping distance ([\d.]+) m \(v\^2/2a with the build-up: ([\d.]+) m\)",
                      text)
    assert found, text
    return float(found.group(1)), float(found.group(2))


def _stop_distance_by_hand(v0: float, a: float = 1.5, t_b: float = 0.5) -> float:
    """v0^2 / 2a + v0 t_b / 2 - a t_b^2 / 24 [m]: a stop from v0 [m/s] at a [m/s^2] after a
    linear build-up over t_b [s] (rackdyn.rom.vehicle.braking, typed here)."""
    return v0 * v0 / (2 * a) + v0 * t_b / 2 - a * t_b * t_b / 24


def test_emergency_stop_from_the_command_line(tmp_path, case_file, capsys):
    """A descent's emergency stop from 25 km/h on 200 permille: the run ends at standstill
    plus the hold (0.5 + 5.13 + 2 s) and prints the stopping distance against the closed form
    (v0^2 / 2a + v0 t_b / 2 - a t_b^2 / 24 = 17.80 m by hand)."""
    out = tmp_path / "stop"
    simulated, hand = _emergency_stop(case_file, 25, 200, out, capsys)
    v0, a, t_b = 25 / 3.6, 1.5, 0.5
    by_hand = _stop_distance_by_hand(v0, a, t_b)
    assert hand == round(by_hand, 2)
    assert simulated == pytest.approx(by_hand, abs=0.02)  # printed 17.80 against 17.796
    hist = pd.read_parquet(out / "histories.parquet")
    assert hist["time_s"].iloc[-1] == pytest.approx(0.5 + v0 / a + t_b / 2 + 2.0, abs=2e-4)
    assert hist["reference_speed_m_per_s"].iloc[0] == pytest.approx(-v0)
    assert hist["reference_speed_m_per_s"].iloc[-1] == 0.0


def test_a_stop_on_the_lumped_track_runs_at_the_defaults(tmp_path, capsys):
    """The lumped track's constant-speed step (1.6e-4 s) is above its stability limit
    standing still (1.36e-4 s): a stop takes ``[operation] lumped_variable_speed_time_step_s``
    (1.2e-4 s) and runs with no step set in the case; recorded every second step (the 2e-4 s
    output interval in whole steps), its stopping distance the closed form's to the printed
    centimetres (v0^2 / 2a + v0 t_b / 2 - a t_b^2 / 24 = 3.25 m from 10 km/h at 1.5 m/s^2;
    printed: 3.26 m simulated)."""
    path = tmp_path / "lumped_default.toml"
    path.write_text("[track]\nmodel = \"lumped\"\n")
    out = tmp_path / "stop"
    simulated, hand = _emergency_stop(path, 10, 100, out, capsys)
    by_hand = _stop_distance_by_hand(10 / 3.6)
    assert hand == round(by_hand, 2)
    assert simulated == pytest.approx(by_hand, abs=0.02)  # measured 3.26 against 3.2528
    step = pd.read_parquet(out / "histories.parquet")["time_s"].diff().iloc[1:]
    assert step.to_numpy() == pytest.approx(2 * 1.2e-4, rel=1e-9)


@pytest.mark.parametrize("args, needle", [
    (["--mode", "stop", "--brake-force", "-5"], "--brake-force: -5 kN is not allowed"),
    (["--mode", "stop", "--deceleration", "6"], "--deceleration: 6 m/s2 is not allowed"),
    (["--mode", "stop", "--downhill", "--brake-force", "20", "--grade", "200"],
     "service_brake_force_kN|emergency_brake_force_kN = 20 is not allowed"),
    (["--stop", "service"], "--stop applies to --mode stop only"),
    (["--mode", "descent", "--downhill"], "--downhill applies to --mode coast or stop"),
    (["--mode", "stop", "--deceleration", "1", "--brake-force", "50"], "not both"),
])
def test_bad_operation_exits_2_naming_the_field(tmp_path, case_file, args, needle):
    out = tmp_path / "never"
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "simulate", "--case",
                           str(case_file), *args, "--out", str(out)], capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    import re

    assert re.search(needle, proc.stderr), proc.stderr
    assert not out.exists()


def test_a_deceleration_beyond_adhesion_is_refused(tmp_path):
    """A mixed drive braking 40 % on its wheels: at 5 m/s^2 on 250 permille a braked wheelset
    would need more than mu = 0.33 of its load; the refusal names the key and the largest
    deceleration allowed (rackdyn.rom.analysis.stop_limits)."""
    path = tmp_path / "mixed.toml"
    path.write_text(LUMPED + "[vehicle]\ntraction_mode = \"mixed\"\nadhesion_share = 0.4\n")
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "simulate", "--case",
                           str(path), "--mode", "stop", "--downhill", "--deceleration", "5",
                           "--grade", "250", "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "emergency_deceleration_m_per_s2 = 5 is not allowed" in proc.stderr
    assert "adhesion" in proc.stderr and "allowed: a deceleration up to" in proc.stderr


def test_a_backlash_beyond_the_tooth_space_is_refused(tmp_path):
    path = tmp_path / "gap.toml"
    path.write_text(LUMPED + "[gear]\nbacklash_mm = 60.0\n")
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "simulate", "--case",
                           str(path), "--mode", "descent", "--out", str(tmp_path / "x")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert "[gear] backlash_mm = 60 is not allowed" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "x").exists()


def test_a_deceleration_beyond_what_the_rack_allows_is_refused(tmp_path):
    """Axle pinions with a flank friction of 0.8: at 4 m/s^2 on 250 permille the lift
    |F_t| tan(alpha + rho) exceeds the wheelset's load holding them (climb-out); the refusal
    names the key, the rack's reason and the largest deceleration allowed, nothing written."""
    path = tmp_path / "rack.toml"
    path.write_text(LUMPED + "[vehicle]\npinion_mounting = \"axle\"\n"
                    "[gear]\nflank_friction_coefficient = 0.8\n")
    out = tmp_path / "x"
    proc = subprocess.run([sys.executable, "-m", "rackdyn.app.cli", "simulate", "--case",
                           str(path), "--mode", "stop", "--downhill", "--deceleration", "4",
                           "--grade", "250", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "emergency_deceleration_m_per_s2 = 4 is not allowed" in proc.stderr
    assert "climb-out margin exhausted" in proc.stderr
    assert "allowed: a deceleration up to" in proc.stderr
    assert not out.exists()
