"""Every script in examples/ runs (as scikit-fem runs its docs/examples), and a figure it prints
is checked against an independent reference: a closed form or a static balance."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# the study case (meshes/default_case.toml), typed here for the hand references
MODULE, ALPHA = 31.831e-3, math.radians(14.0)
PITCH, SPACING = math.pi * MODULE, 0.6
MASS = 28973.0  # kg: car body + 2 bogies + 4 wheelsets
G, RESISTANCE = 9.81, 2e-3  # m/s^2; running resistance 2 N/kN
PINIONS = 2


def static_force(grade: float) -> float:
    """Normal mesh force per pinion that statics requires (N): grade force plus running
    resistance, shared by the pinions, along the line of action."""
    theta = math.atan(grade)
    return MASS * G * (math.sin(theta) + RESISTANCE * math.cos(theta)) / PINIONS / math.cos(ALPHA)


def run(name: str, *args: str, cwd: Path) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=cwd,
                          capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in:\n{text}"
    return float(m.group(1))


def test_every_example_has_a_test():
    tested = {"custom_case.py", "single_simulation.py", "small_sweep.py", "stiffness_methods.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


SUBPACKAGES = ("meshes", "fem", "rom", "validation", "app")


def private_uses(source: str) -> list[str]:
    """The places a script reaches past the public API: an import of ``rackdyn.<subpackage>``
    (``import rackdyn.rom...``, ``from rackdyn.rom... import``), an attribute chain
    ``rackdyn.<subpackage>...``, or a ``rackdyn.<name>`` that is not in ``rackdyn.__all__``."""
    import ast

    import rackdyn

    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("rackdyn.")]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.startswith("rackdyn."):
                found.append(node.module)
            elif node.module == "rackdyn":
                found += [f"rackdyn.{a.name}" for a in node.names
                          if a.name not in rackdyn.__all__]
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
              and node.value.id == "rackdyn"
              and (node.attr in SUBPACKAGES or node.attr not in rackdyn.__all__)):
            found.append(f"rackdyn.{node.attr}")
    return sorted(set(found))


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_examples_use_only_the_public_api(name):
    assert private_uses((EXAMPLES / name).read_text()) == []


def test_the_api_check_sees_private_imports():
    assert private_uses("from rackdyn.rom.analysis.spectra import amplitude_spectrum") == [
        "rackdyn.rom.analysis.spectra"]
    assert private_uses("import rackdyn.fem.methods") == ["rackdyn.fem.methods"]
    assert private_uses("import rackdyn\nrackdyn.rom.metrics.x") == ["rackdyn.rom"]
    assert private_uses("import rackdyn\nrackdyn.nope(1)") == ["rackdyn.nope"]
    assert private_uses("import rackdyn\nrackdyn.static_mesh_force(c, 0.1)") == []


def test_custom_case(tmp_path):
    out = run("custom_case.py", "--out", str(tmp_path), cwd=tmp_path)
    assert (tmp_path / "custom.toml").exists()
    # rack and pinion, ISO 21771: z = 30, x = 0.3, h_a* = 0.9 (rack and pinion), full addendum.
    # Approach: the rack tip line (h_a* - x) m above the working pitch line, along the line of
    # action; recess: sqrt(r_a^2 - r_b^2) - r sin(alpha) to the pinion tip circle.
    z, x, ha = 30, 0.3, 0.9
    r = MODULE * z / 2
    rb, ra = r * math.cos(ALPHA), r + (ha + x) * MODULE
    path = (ha - x) * MODULE / math.sin(ALPHA) + math.sqrt(ra**2 - rb**2) - r * math.sin(ALPHA)
    eps = path / (PITCH * math.cos(ALPHA))
    assert number(r"contact ratio\s+([\d.]+)", out) == pytest.approx(eps, abs=1e-4)
    assert re.search(r"undercut\s+no", out)


@pytest.mark.slow
def test_stiffness_methods(tmp_path):
    out = run("stiffness_methods.py", "--out", str(tmp_path), cwd=tmp_path)
    rows = {m.group(1): [float(v) for v in m.group(2).split()]
            for m in re.finditer(r"^(analytical|iso|fe)\s+([\d.\s]+)$", out, re.M)}
    assert set(rows) == {"analytical", "iso", "fe"}
    # ISO 6336-1 method B, engagement only: the mean is c_gamma_alpha b with c_gamma_alpha =
    # c' (0.75 eps_alpha + 0.25) and no support term, so no line at 1/L
    from rackdyn.fem.iso6336 import iso_stiffness_for_case
    from rackdyn.meshes.case import default_case

    iso = iso_stiffness_for_case(default_case())
    assert rows["iso"][0] == pytest.approx(iso.mesh_alpha * 60.0, rel=0.02)  # N/um, b = 60 mm
    assert rows["iso"][4] < 1e-3 * rows["iso"][3]
    # the rack bar on supports every L modulates the analytical and FE curves at 1/L
    for method in ("analytical", "fe"):
        mean, lo, hi, a_p, a_l = rows[method]
        assert lo < mean < hi and a_l > 0.05 * mean
    assert len(list(tmp_path.glob("stiffness_*.csv"))) == 3


@pytest.mark.slow
def test_single_simulation(tmp_path):
    out = run("single_simulation.py", "--duration", "1.0", cwd=tmp_path)
    mean = number(r"mean mesh force ([\d.]+) kN", out) * 1e3
    assert mean == pytest.approx(static_force(0.1), rel=0.03)
    f_m = (30 / 3.6) / PITCH  # 83.33 Hz
    assert number(r"f_m = v/p = ([\d.]+) Hz", out) == pytest.approx(f_m, rel=1e-4)
    found = number(r"f_m\s+nominal\s+[\d.]+ Hz\s+found\s+([\d.]+) Hz", out)
    assert abs(found - f_m) <= 1.0  # one line of a 1 s record
    assert re.search(r"^\s+f_m\s+.*\speak$", out, re.M)


@pytest.mark.slow
def test_small_sweep(tmp_path):
    out = run("small_sweep.py", "--out", str(tmp_path / "sweep"), cwd=tmp_path)
    rows = {float(m.group(1)): float(m.group(2)) * 1e3
            for m in re.finditer(r"^\s+(\d+)\s+([\d.]+)\s+[\d.]+\s+[\d.]+$", out, re.M)}
    assert sorted(rows) == [50.0, 150.0, 250.0]
    for g, mean in rows.items():
        assert mean == pytest.approx(static_force(g * 1e-3), rel=0.05)
    # the mean mesh force grows with the grade as statics says (slope within 2 %)
    slope = (rows[250.0] - rows[50.0]) / (static_force(0.25) - static_force(0.05))
    assert slope == pytest.approx(1.0, abs=3e-3)  # measured 6e-4
    assert (tmp_path / "sweep" / "sweep.csv").exists()
