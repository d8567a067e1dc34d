"""``rackdyn life``: the tables with units and clauses, the traffic sums by hand from the
tables themselves, the same numbers as the library's life() from the histories, and the
refusals (status 2, the field named, nothing written)."""

import math
import subprocess
import sys

import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import simulate_batch
from rackdyn.rom.strength.life import life

from rackdyn.app.cli import main
from rackdyn.app.life import load_traffic

TRAFFIC = """[traffic]
passages_per_day = 20.0
operating_days_per_year = 300.0
grade_permille = [50.0, 250.0]
grade_share = [0.4, 0.6]
climbing_share = 0.5
climbing_speed_kmh = 25.0
"""


def run(*args):
    return subprocess.run([sys.executable, "-m", "rackdyn.app.cli", *args],
                          capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def life_out(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("life")
    traffic = tmp / "traffic.toml"
    traffic.write_text(TRAFFIC)
    out = tmp / "out"
    assert main(["life", "--traffic", str(traffic), "--duration", "0.4", "--workers", "1",
                 "--out", str(out)]) == 0
    return traffic, out


def test_life_tables_have_units_clauses_and_the_governing_part(life_out):
    _, out = life_out
    factors = pd.read_csv(out / "factors.csv")
    assert {"symbol", "value", "unit", "source"} <= set(factors.columns)
    # every factor names its standard and clause (the contact ratio: the geometry standard)
    assert factors.source.str.match(r"ISO (6336-[123]:2019 \d|21771:2007)").all()
    assert {"Y_F", "Y_S", "Z_H", "Z_E", "Z_epsilon"} <= set(factors.symbol)
    stresses = pd.read_csv(out / "stresses.csv")
    assert {"peak_stress_MPa", "static_limit_MPa", "fatigue_limit_MPa"} <= set(stresses.columns)
    sym = stresses.groupby("criterion").safety_factor.first()
    assert sym["root"] == "S_F" and sym["flank"] == "S_H"
    assert set(stresses.grade_permille) == {50.0, 250.0}
    assert set(stresses.speed_kmh) == {25.0}
    # the safety factors are the limits over the peak stress
    assert (stresses.safety_fatigue * stresses.peak_stress_MPa).to_numpy() == pytest.approx(
        stresses.fatigue_limit_MPa.to_numpy(), rel=1e-5)
    damage = pd.read_csv(out / "damage.csv")
    assert set(damage.part) == {"pinion", "rack_tooth", "rack_fastener"}  # flexible track
    assert damage.governs.sum() == 1
    gov = damage[damage.governs].iloc[0]
    assert gov.life_years == damage.life_years.min()
    notes = (out / "notes.txt").read_text()
    assert notes.startswith(f"governing: {gov.part} {gov.criterion}")
    assert "proxy" not in notes
    # the descents are simulated: their own sweep, braked downhill
    assert (out / "sweep_descent" / "sweep.csv").exists()
    assert set(stresses.direction) == {"climb", "descent"}
    points = pd.read_csv(out / "points.csv")
    assert {"K_v_sim_peak", "K_v_sim_p99", "K_v_iso", "mesh_frequency_Hz"} <= set(points.columns)
    # 25 km/h over a 0.1 m pitch: f_m = v / p
    assert points.mesh_frequency_Hz.iloc[0] == pytest.approx(25 / 3.6 / (math.pi * 0.031831),
                                                             rel=1e-4)


def test_life_sums_per_year_by_hand(life_out):
    """Per year = passages per day x days x (c D_climb + (1 - c) D_descent), c = 0.5, for the
    parts that stay at the governing grade (250 permille for both directions here); the
    pinion's teeth add up tooth by tooth, so at most the sum of the two directions' worst."""
    _, out = life_out
    damage = pd.read_csv(out / "damage.csv").set_index(["part", "criterion"])
    per_year = 20.0 * 300.0
    for key in (("rack_tooth", "flank"), ("rack_fastener", "tension")):
        row = damage.loc[key]
        assert row.governing_grade_permille == 250.0
        # the descent is its own run (m g s - W, braked; 0.4 s of it still holds the
        # controller's start), not the climb's history
        assert row.damage_per_passage_descent != row.damage_per_passage_climbing
        assert row.damage_per_year == pytest.approx(
            per_year * (0.5 * row.damage_per_passage_climbing
                        + 0.5 * row.damage_per_passage_descent), rel=1e-5)
        assert row.life_years == pytest.approx(1.0 / row.damage_per_year, rel=1e-5)
    row = damage.loc[("pinion", "flank")]
    assert 0 < row.damage_per_year <= per_year * (0.5 * row.damage_per_passage_climbing
                                                  + 0.5 * row.damage_per_passage_descent)
    # the fastener tension damages at these loads (EN 1993-1-9 m = 3 above the cut-off)
    assert damage.loc[("rack_fastener", "tension")].damage_per_year > 0


@pytest.mark.slow
def test_life_command_equals_the_library_from_the_histories(life_out):
    """The sweep's per-point summaries add up to what life() gives from the histories."""
    traffic, out = life_out
    case = load_traffic(default_case(), traffic)
    from rackdyn.rom.stiffness.model import stiffness_model

    model = stiffness_model(case, "analytical")
    runs = simulate_batch(case, model, grades=[0.05, 0.25], speeds=25 / 3.6, duration=0.4,
                          progress=False)
    down = case.replace("braking", mode="descent", event="none")
    descents = simulate_batch(down, model, grades=[0.05, 0.25], speeds=25 / 3.6, duration=0.4,
                              progress=False)
    res = life(case, runs, descents)
    damage = pd.read_csv(out / "damage.csv")
    for col in ("damage_per_year", "safety_factor_design_life"):
        assert damage[col].to_numpy() == pytest.approx(res.damage[col].to_numpy(), rel=1e-5)


@pytest.mark.parametrize("where, text, needle", [
    ("traffic", "[traffic]\npassages_per_day = -3.0\n", "passages_per_day"),
    ("traffic", "[traffic]\noperating_days_per_year = -1.0\n", "operating_days_per_year"),
    ("traffic", "[traffic]\ngrade_share = [0.5, 0.5, 0.5, -0.5, 0.0]\n", "grade_share"),
    ("traffic", "[gear]\nmodule_mm = 30.0\n", "must hold a [traffic] section"),
    ("case", "[strength]\npinion_material_class = \"GG\"\n", "pinion_material_class"),
    ("case", "[strength]\nrack_material_class = \"GTS\"\n", "rack_material_class"),
    ("case", "[gear]\nhelix_angle_deg = 10.0\n", "helix_angle_deg"),  # spur teeth only
])
def test_life_refusals_exit_2_naming_the_field(tmp_path, where, text, needle):
    path = tmp_path / "in.toml"
    path.write_text(text)
    out = tmp_path / "out"
    proc = run("life", f"--{where}", str(path), "--duration", "0.1", "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists() or not any(out.rglob("*.csv"))


def test_life_of_an_abt_rack_per_disc_and_lamella(tmp_path):
    """An Abt rack of two lamellae: the runs have one mesh per disc, the damage table a row
    per disc and per lamella, the governing one named."""
    case = tmp_path / "abt.toml"
    case.write_text('[rack]\nsystem = "abt"\n[track]\nmodel = "lumped"\n')
    traffic = tmp_path / "traffic.toml"
    traffic.write_text("[traffic]\ngrade_permille = [100.0]\ngrade_share = [1.0]\n"
                       "climbing_share = 1.0\n")
    out = tmp_path / "out"
    assert main(["life", "--case", str(case), "--traffic", str(traffic), "--duration", "0.3",
                 "--workers", "1", "--out", str(out)]) == 0
    damage = pd.read_csv(out / "damage.csv")
    assert set(damage.part) == {"pinion_lamella_1", "pinion_lamella_2",
                                "rack_tooth_lamella_1", "rack_tooth_lamella_2"}
    gov = damage[damage.governs].iloc[0]
    assert "_lamella_" in gov.part
    assert (out / "notes.txt").read_text().startswith(f"governing: {gov.part}")
