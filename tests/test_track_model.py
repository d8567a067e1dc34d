"""Tests of rackdyn.rom.track.lumped: the lumped track column under each wheel."""

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.track.lumped import TRACK_DOFS, TrackModel, build_track

CASE = default_case()


def test_layout_and_names():
    trk = build_track(CASE)
    assert trk.n_dof == 32
    assert trk.dof_names[TrackModel.local(3, "rail.y")] == "rail_2_right.y"
    assert trk.dof_names[TrackModel.local(0, "ballast.z")] == "ballast_1_left.z"
    assert TRACK_DOFS == ("rail.z", "sleeper.z", "ballast.z", "rail.y")
    np.testing.assert_allclose(trk.stiffness, trk.stiffness.T)


def test_static_deflection_of_a_column_is_the_springs_in_series():
    t = CASE.track
    trk = build_track(CASE)
    force = 50e3  # N down on the rail of wheel 5
    f = np.zeros(trk.n_dof)
    f[TrackModel.local(5, "rail.z")] = -force
    z = np.linalg.solve(trk.stiffness, f)
    zb = -force / t.subgrade_stiffness
    zs = zb - force / t.ballast_stiffness
    zr = zs - force / t.pad_stiffness
    col = z[4 * 5 : 4 * 5 + 3]
    np.testing.assert_allclose(col, [zr, zs, zb], rtol=1e-12)
    assert np.count_nonzero(np.abs(z) > 1e-15) == 3  # other columns untouched


def test_gravity_is_carried_layer_by_layer():
    """Static equilibrium under the track's own weight on 100 permille: the pad carries the
    rail, the ballast spring rail and sleeper, the subgrade all three (force balance of each
    layer, m g cos theta); the rail's lateral DOF carries nothing."""
    t = CASE.track
    trk = build_track(CASE)
    cos = 1 / np.sqrt(1.01)
    z = np.linalg.solve(trk.stiffness, trk.gravity_force(0.1))
    for w in range(8):
        zr, zs, zb, yr = (z[TrackModel.local(w, d)] for d in TRACK_DOFS)
        weight = np.array([t.rail_mass, t.rail_mass + t.sleeper_mass,
                           t.rail_mass + t.sleeper_mass + t.ballast_mass]) * 9.81 * cos
        carried = np.array([t.pad_stiffness * (zs - zr), t.ballast_stiffness * (zb - zs),
                            -t.subgrade_stiffness * zb])
        np.testing.assert_allclose(carried, weight, rtol=1.5e-14)  # measured 2.9e-15
        assert yr == 0.0


@pytest.mark.parametrize("freq", [5.0, 60.0, 250.0])
def test_column_receptance_equals_its_impedance_chain(freq):
    """The rail's receptance of one column from the matrices, (K + i w C - w^2 M) x = F,
    against the chain of dynamic stiffnesses worked from the ground up (subgrade, ballast mass,
    ballast spring in series, sleeper mass, pad in series, rail mass): every spring, damper
    and mass of the column counts (measured to 6.7e-16). Laterally: the rail mass on its
    spring-damper."""
    t = CASE.track
    trk = build_track(CASE)
    w = 2 * np.pi * freq
    dyn = trk.stiffness + 1j * w * trk.damping - w**2 * np.diag(trk.mass)
    f = np.zeros(trk.n_dof, complex)
    f[TrackModel.local(3, "rail.z")] = 1.0
    f[TrackModel.local(3, "rail.y")] = 1.0
    x = np.linalg.solve(dyn, f)

    def series(a, b):
        return a * b / (a + b)

    ground = t.subgrade_stiffness + 1j * w * t.subgrade_damping - w**2 * t.ballast_mass
    below_sleeper = series(t.ballast_stiffness + 1j * w * t.ballast_damping, ground)
    below_rail = series(t.pad_stiffness + 1j * w * t.pad_damping,
                        below_sleeper - w**2 * t.sleeper_mass)
    vertical = 1 / (below_rail - w**2 * t.rail_mass)
    lateral = 1 / (t.rail_lateral_stiffness + 1j * w * t.rail_lateral_damping
                   - w**2 * t.rail_mass)
    assert x[TrackModel.local(3, "rail.z")] == pytest.approx(vertical, rel=3e-15)  # 6.7e-16
    assert x[TrackModel.local(3, "rail.y")] == pytest.approx(lateral, rel=3e-15)  # 1.1e-16
