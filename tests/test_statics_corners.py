"""The statics converge at the corners of the case's ranges: both ends of the grade and speed
sweeps, every stiffness method, both track models, the modes (climb, descent, a stop), with
and without settling time (the vehicle's starting position: with none the pinions start at
the segment start, where the ISO stiffness jumps; rackdyn.rom.dynamics.equilibrium, Notes).
Each converged state is an equilibrium: the largest force residual below 1e-6 of the static
wheel load (the Newton tolerance) and the pinions' mean tangential force the hand statics'."""

import math

import numpy as np
import pytest
from rackdyn.fem.methods import METHODS
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics.simulate import prepare
from rackdyn.rom.stiffness.model import stiffness_model
from rackdyn.rom.vehicle.braking import mode_statics

CASE = default_case()
OP = CASE.operation
GRADES = (min(OP.grade_sweep), max(OP.grade_sweep))
SPEEDS = (min(OP.speed_sweep), max(OP.speed_sweep))
MODES = {"climb": {"mode": "climb", "event": "none"},
         "descent": {"mode": "descent", "event": "none"},
         "descent stop": {"mode": "descent", "event": "emergency_stop"}}


@pytest.fixture(scope="module")
def models():
    return {m: stiffness_model(CASE, m) for m in METHODS}


@pytest.mark.slow
@pytest.mark.parametrize("settle", [0.0, 0.5])
@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("track", ["lumped", "flexible"])
@pytest.mark.parametrize("method", METHODS)
def test_statics_converge_at_the_corners(models, method, track, mode, settle):
    case = CASE.replace("track", model=track).replace("braking", **MODES[mode])
    if track == "lumped":
        case = case.replace("operation", lumped_time_step=1e-4)
    grades = [g for g in GRADES for _ in SPEEDS]
    speeds = [v for _ in GRADES for v in SPEEDS]
    prep = prepare(case, models[method], grades, speeds, duration=1e-3,
                   settling_time=settle, irregularity=False)
    tol = 1e-6 * prep.systems[0].contact.reference_load
    for g, sys_, eq in zip(grades, prep.systems, prep.equilibria, strict=True):
        assert eq.residual < tol
        lay = sys_.layout
        ca = math.cos(sys_.vehicle.pinions[0].pressure_angle)
        tangential = ca * np.mean(eq.state[lay.FM] - eq.state[lay.FR])
        assert tangential == pytest.approx(mode_statics(case, g).pinion_tangential_force,
                                           abs=2 * tol)  # measured 0.009 N
