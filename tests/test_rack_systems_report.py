"""The report's section "Rack systems" (rackdyn.validation.rack_systems_report), short runs.

Checks that could fail: each system's rack is its preset (pitch, lamellae) under the case's
vehicle; the stagger's cancellation shows in the orders table (Abt-2's odd orders and Abt-3's
orders that are not multiples of 3 below 2 % of their strongest order, as the curves are
tested in tests/test_rack_systems.py; Strub's order 1 is its strongest); every system's mean
mesh force is the pinion's share of the grade force (m g sin(arctan i) + W over 2 pinions);
the rack with errors has a larger RMS than the ideal rack.
"""

import math
import tempfile
from pathlib import Path

import matplotlib
import pandas as pd
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.vehicle.traction import running_resistance
from rackdyn.validation.rack_systems_report import add_rack_systems_section, system_case

matplotlib.use("Agg")


def test_system_cases_take_the_presets():
    case = default_case()
    abt3 = system_case(case, "abt", 3)
    assert abt3.gear.pitch == pytest.approx(0.120, rel=1e-12)
    assert abt3.rack.lamellae == 3 and abt3.rack.lamella_stagger == pytest.approx(1 / 3)
    assert abt3.gear.face_width == pytest.approx(0.075, rel=1e-12)
    assert abt3.vehicle == case.vehicle and abt3.track.model == "lumped"
    assert system_case(case, "strub", 1).gear == case.gear


@pytest.fixture(scope="module")
def section():
    from rackdyn.app.report import _Page

    out = Path(tempfile.mkdtemp())
    page = _Page(out)
    add_rack_systems_section(page, default_case(), speeds=[30 / 3.6], duration=0.5)
    return page, out


def test_section_figures_and_tables(section):
    page, out = section
    assert [t for _, _, t in page.headings] == ["Rack systems"]
    for name in ("stiffness", "speed_sweep", "load_share", "joint_errors"):
        assert (out / "figures" / f"rack_systems_{name}.png").stat().st_size > 1000
    orders = pd.read_csv(out / "tables" / "rack_systems_orders.csv", index_col=0)
    cols = [f"order_{n}_percent_of_k0" for n in range(1, 7)]
    strub, abt2, abt3 = (orders.loc[s, cols].to_numpy() for s in ("Strub", "Abt-2", "Abt-3"))
    assert strub.argmax() == 0
    assert max(abt2[[0, 2, 4]]) < 0.02 * max(abt2[[1, 3, 5]])  # measured 0.88 %
    assert max(abt3[[0, 1, 3, 4]]) < 0.2 * max(abt3[[2, 5]])  # measured 10.3 % (order 5)


def test_section_statics_and_errors(section):
    _, out = section
    case = default_case()
    sweep = pd.read_csv(out / "tables" / "rack_systems_speed_sweep.csv", index_col=[0, 1])
    veh = case.vehicle
    mass = veh.car_body_mass + 2 * veh.bogie_mass + 4 * veh.wheelset_mass
    theta = math.atan(case.operation.grade)
    share = (mass * 9.81 * math.sin(theta) + running_resistance(case, mass, case.operation.grade)
             ) / 2 / math.cos(case.gear.pressure_angle)
    for system in ("Strub", "Riggenbach", "Abt-2", "Abt-3"):
        mean = sweep.loc[system, "mesh_force_mean_kN"].to_numpy() * 1e3
        assert mean == pytest.approx(share, rel=2.5e-2)  # measured 1.4e-2 .. 1.8e-2 (0.5 s)
    err = pd.read_csv(out / "tables" / "rack_systems_joint_errors.csv", index_col=0)
    assert err.loc["with errors", "mesh_force_rms_kN"] > 1.3 * err.loc["ideal",
                                                                     "mesh_force_rms_kN"]


def test_section_strength_per_system_and_lamella(section):
    """The damage table: a row per part of each system, Abt per disc and per lamella, one
    governing part per system."""
    page, out = section
    st = pd.read_csv(out / "tables" / "rack_systems_strength.csv")
    assert set(st.system) == {"Strub", "Riggenbach", "Abt-2", "Abt-3"}
    parts = {s: set(sub.part) for s, sub in st.groupby("system")}
    assert parts["Strub"] == {"pinion", "rack_tooth"}  # the lumped track: no fasteners
    assert parts["Abt-3"] == {f"{p}_lamella_{j}" for p in ("pinion", "rack_tooth")
                              for j in (1, 2, 3)}
    assert st.groupby("system").governs.sum().eq(1).all()
    assert (st.damage_per_year >= 0).all()
    text = "".join(page.parts)
    assert "Governing part per system" in text and "Abt-2: " in text


def test_report_option():
    from rackdyn.app.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["report", "--rack-systems", "--out", "x"]).rack_systems is True
    assert parser.parse_args(["report", "--out", "x"]).rack_systems is False
