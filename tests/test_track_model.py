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


def test_lateral_rail_spring_and_gravity():
    t = CASE.track
    trk = build_track(CASE)
    i = TrackModel.local(2, "rail.y")
    assert trk.stiffness[i, i] == pytest.approx(t.rail_lateral_stiffness)
    g = trk.gravity_force(0.0)
    assert g[i] == 0.0
    assert g[TrackModel.local(2, "ballast.z")] == pytest.approx(-t.ballast_mass * 9.81)
