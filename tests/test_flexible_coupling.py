"""The flexible track in the time loop (rackdyn.rom.dynamics.flexible_coupling): statics
against static balance and the series mesh-track compliance, a smooth run against the static
mesh force, convergence in element size (window length and time step:
tests/test_flexible_convergence.py)."""

import math
import warnings

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.contact.mesh_force import tabulate_stiffness
from rackdyn.rom.dynamics.flexible_coupling import couple_flexible, flexible_equilibrium
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.stiffness.lookup_table import StiffnessTable

CASE = default_case().replace("track", model="flexible")
K_MESH = 8e8  # N/m, constant mesh stiffness (statics and smooth runs)
DT = 5e-5  # s: the flexible track's step (the mesh damper on the rack contact: 9.0e-5 s)


@pytest.fixture(scope="module")
def statics():
    grade, speed = 0.1, 30 / 3.6
    system = build_system(CASE, grade, speed, K_MESH)
    cp = couple_flexible(system)
    k = tabulate_stiffness(StiffnessTable.constant(K_MESH))
    off0 = system.smooth_offset()
    eq, q = flexible_equilibrium(cp, k, off0, 0.0)
    return system, cp, eq, q


def test_static_balance_of_vehicle_and_track(statics):
    """Sum of subgrade (and ballast) forces = the wheels' normal loads + the mesh's separating
    forces; sum of the sleepers' longitudinal forces = the pinions' tangential forces = grade
    force + running resistance; both to 0.1 % (smooth track, at rest in the moving frame)."""
    system, cp, eq, q = statics
    lay = system.layout
    trk = cp.track
    normal = eq.state[lay.NF].sum()
    fm = eq.state[lay.FM]
    separating = (cp.sin_a * fm).sum()
    tangential = (cp.cos_a * fm).sum()
    assert trk.subgrade_forces(q).sum() == pytest.approx(normal + separating, rel=1e-3)
    assert trk.ballast_forces(q).sum() == pytest.approx(normal + separating, rel=1e-3)
    assert trk.sleeper_longitudinal_forces(q).sum() == pytest.approx(-tangential, rel=1e-3)
    m = system.vehicle.total_mass
    theta = math.atan(system.grade)
    need = m * GRAVITY * (math.sin(theta) + 2e-3 * math.cos(theta))
    assert tangential == pytest.approx(need, rel=1e-3)


def test_rack_fasteners_carry_the_whole_mesh_force(statics):
    """The rack bars touch nothing but their fasteners (open joints, self-weight state as the
    reference), so in the statics the forces of the rack on all its fasteners add up to the
    mesh force on the rack: longitudinal -sum cos(a) F_m (backward), vertical -sum sin(a) F_m
    (down), to 1e-6 -- and the fastener nearest a pinion carries only part of it (the bar
    spreads the load over its segment's supports)."""
    system, cp, eq, q = statics
    fm = eq.state[system.layout.FM]
    fx, fz = cp.track.rack_fastener_forces(q)
    assert cp.track.joint_openings(q).min() > 0.0  # the joints stay open: no other load path
    assert fx.sum() == pytest.approx(-(cp.cos_a * fm).sum(), rel=1e-6)
    assert fz.sum() == pytest.approx(-(cp.sin_a * fm).sum(), rel=1e-6)
    assert np.abs(fx).max() < 0.5 * (cp.cos_a * fm).max()


def test_mesh_compression_plus_rack_deflection_is_the_series_compliance(statics):
    """Under the static pinion force F the pinion's approach along the line of action is the
    mesh compression F / k_m plus the rack's deflection: c F from its own force, c the track's
    point compliance along the line of action (unit force alone: c = g^T K^-1 g,
    g = -(cos a W_x + sin a W_z)), plus what the other loads (wheels, other pinion) do there.
    To 1e-6: the track adds its own compliance and nothing else."""
    system, cp, eq, q = statics
    lay = system.layout
    trk = cp.track
    fm = eq.state[lay.FM]
    te = eq.state[lay.QC][lay.MD][0]
    assert te == pytest.approx(fm[0] / K_MESH, rel=1e-6)  # the mesh spring's compression
    _, xw, xp = cp.window_positions(np.array([0.0]))
    w = trk.contact_weights(xw[0], cp.wheel_rails, xp[0])
    n_p = len(cp.cos_a)
    ix, iz = 16, 16 + n_p  # pinion 1's rack channels

    def along(qq):  # rack displacement at pinion 1 towards the pinion (along +n)
        d = w.displacement(qq)
        return cp.cos_a[0] * d[ix] + cp.sin_a[0] * d[iz]

    unit = np.zeros(w.index.shape[0])
    unit[ix], unit[iz] = -cp.cos_a[0], -cp.sin_a[0]
    c = -along(trk.static_response(w, unit))
    forces = cp.contact_forces(eq.state, n_p)
    others = forces.copy()
    others[[ix, iz]] = 0.0
    cross = -along(trk.static_response(w, others))
    approach = te - along(q)  # pinion displacement along -n: mesh compression + rack's retreat
    assert approach == pytest.approx(fm[0] / K_MESH + c * fm[0] + cross, rel=1e-6)
    assert c > 2.0 / K_MESH  # the rack on its sleepers is softer than the mesh
    # the other loads are not small: the car's weight sags the sleepers and the rack with them
    assert abs(cross) > 0.1 * c * fm[0]


def test_smooth_run_keeps_the_static_mesh_force():
    """Smooth track, constant mesh stiffness, 1 s at 30 km/h on the flexible track: the mean
    pinion tangential force equals the grade force plus the running resistance (the static
    check the README quotes for the lumped track), the run stays finite."""
    r = simulate(CASE, K_MESH, duration=1.0, progress=False, irregularity=False,
                 settling_time=0.3, time_step=DT)
    h = r.histories
    geo = pinion_rack_geometry(CASE)
    m = 28973.0
    theta = math.atan(CASE.operation.grade)
    need = m * GRAVITY * (math.sin(theta) + 2e-3 * math.cos(theta)) / 2
    tangential = float(h["mesh_tangential_force"].sel(pinion=1).mean())
    assert tangential == pytest.approx(need, rel=2.2e-3)  # measured 4.4e-4
    assert np.all(np.isfinite(r.record))
    assert float(h["rail_deflection"].sel(wheelset=1, side="left").mean()) < 0
    assert float(h["rack_joint_min_opening"].min()) > 0
    assert geo.contact_ratio > 1


def _rms(case, seconds=1.5, dt=DT, stiffness=K_MESH, speed=None):
    r = simulate(case, stiffness, speed=speed, duration=seconds, progress=False,
                 settling_time=0.3, time_step=dt)
    h = r.histories
    first = {"wheelset": 1, "side": "left"}
    cols = [("mesh_force", {"pinion": 1}), ("wheel_vertical_force", first),
            ("car_body_acceleration", {"direction": "vertical", "position": "centre"}),
            ("rail_deflection", first), ("rack_longitudinal_displacement", {"pinion": 1}),
            ("pinion_angular_acceleration", {"pinion": 1})]
    return np.array([float(h[var].sel(sel).std()) for var, sel in cols])


@pytest.mark.slow
def test_rms_converges_in_element_size():
    """Halving the rail elements (1 -> 2 per bay, dt 5e-5 -> 2.5e-5 s as the stability limit
    requires) changes the RMS values of a rough-track run by 4.5e-5 at most (measured; the
    single-precision record resolves 1.2e-7)."""
    a = _rms(CASE)
    b = _rms(CASE.replace("track", rail_elements_per_bay=2), dt=2.5e-5)
    assert np.all(np.abs(a / b - 1) < 2.2e-4), a / b - 1


def test_the_default_is_the_flexible_track_at_an_accepted_step():
    """The default case runs the flexible track at a step its limit accepts without a warning
    (6e-5 s), compiled; the former default 1e-4 s is refused with the limit named (the mesh
    spring-damper on the rack's light contact point needs dt < 8.5e-5 s: at 1e-4 s the mesh
    force alternates between 0 and 36 kN from step to step)."""
    case = default_case()
    assert case.track.model == "flexible" and case.operation.time_step == 6e-5
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = simulate(case, K_MESH, duration=0.01, progress=False, settling_time=0.0)
    assert 6e-5 / r.metadata["stability_limit_s"] < 0.9
    assert r.histories["rail_deflection"].dims == ("time", "wheelset", "side")
    with pytest.raises(ValueError, match="mesh spring-damper on the rack contact"):
        simulate(case, K_MESH, duration=0.01, progress=False, settling_time=0.0,
                 time_step=1e-4)


def test_a_batch_runs_each_point_as_alone():
    from rackdyn.rom.dynamics.simulate import simulate_batch

    kw = dict(duration=0.05, progress=False, settling_time=0.02, time_step=DT)
    both = simulate_batch(CASE, K_MESH, [0.05, 0.2], 30 / 3.6, **kw)
    alone = simulate(CASE, K_MESH, 0.2, 30 / 3.6, **kw)
    for var in ("mesh_force", "rail_deflection", "rack_longitudinal_displacement"):
        assert np.allclose(both[1].histories[var], alone.histories[var], rtol=1e-9, atol=1e-12)

    def front(r):
        return float(r.histories["mesh_force"].sel(pinion=1).mean())

    assert front(both[0]) < front(alone)


def test_adhesion_only_drive_runs_on_the_flexible_track():
    """No pinion (traction_mode = adhesion): the window follows the wheels alone, there is no
    rack-contact limit, the run stays finite and the wheels sag the rails; the statics'
    channels (base outputs only) come out of the same kernel."""
    from rackdyn.rom.analysis.statics import static_channels

    case = CASE.replace("vehicle", traction_mode="adhesion")
    r = simulate(case, K_MESH, duration=0.05, progress=False, settling_time=0.02, time_step=DT)
    h = r.histories
    assert np.all(np.isfinite(r.record))
    assert float(h["rail_deflection"].sel(wheelset=1, side="left").mean()) < 0
    assert "rack contact" not in r.metadata["stability_limiting_mode"]
    assert "mesh_force" not in h and "pinion" not in h.dims
    static = static_channels(case, K_MESH, 0.05, 20 / 3.6)
    m = build_system(case, 0.05, 20 / 3.6, K_MESH).vehicle.total_mass
    theta = math.atan(0.05)
    total = float(static["wheel_vertical_force"].sum())
    assert total == pytest.approx(m * GRAVITY * math.cos(theta), rel=1e-3)
