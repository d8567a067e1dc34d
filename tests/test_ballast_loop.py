"""The longitudinal ballast law in the flexible time loop (rackdyn.rom.track.flexible_compiled.
ballast_step, rackdyn.rom.dynamics.compiled_flexible): the loop's own step on one sleeper
against UIC 774-3's law worked by hand through a load reversal, the compiled loop with sliding
sleepers against the NumPy reference, and a stop on the flexible track: the track as a free
body at standstill (the sleepers' resistance carries the rack's load and, with wheels that
brake, the creep forces they put into the rails), the irreversible displacement kept after
the stop, and the default (loaded track) law elastic, i.e. the linear track's run."""

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics._reference import reference_kernel
from rackdyn.rom.dynamics.integrator import integrate
from rackdyn.rom.dynamics.simulate import prepare
from rackdyn.rom.track.flexible import build_flexible_track, flexible_parameters
from rackdyn.rom.track.flexible_compiled import (
    ballast_elastic_plastic,
    ballast_step,
    shift_sleepers,
    track_arrays,
    track_vectors,
)

FLEX = default_case().replace("track", model="flexible")
U0 = 2e-3  # UIC 774-3's elastic limit for ballasted track [m]
SPACING = 0.6  # the default sleeper spacing [m]


def _uic(r):
    return FLEX.replace("track", ballast_longitudinal_law="uic_774_3",
                        ballast_longitudinal_resistance=r)


def test_loop_step_on_one_sleeper_follows_uic_774_3_through_a_reversal():
    """One sleeper of the loop's track arrays driven 0 -> 3 u0 -> -3 u0 -> 0 (r = 12 kN/m,
    poorly maintained track: F_y = r s = 7.2 kN, k_e = F_y / u0). By hand (UIC 774-3's
    elastic-perfectly plastic law): R = k_e u up to F_y; back from 3 u0 with u_p = 2 u0,
    R = k_e (u - 2 u0) down to -F_y at u = u0; on to -3 u0 at -F_y (u_p = -2 u0); back up
    R = k_e (u + 2 u0) to F_y at u = -u0, F_y to 0 (u_p = -u0 at the end). The loop's
    correction k_e u - R is read back from the sleeper's acceleration."""
    track = build_flexible_track(flexible_parameters(_uic(12e3)), 4)
    trk = track_arrays(track, 2)
    one = trk._replace(sleeper_pos=trk.sleeper_pos[5:6])
    g = int(one.sleeper_pos[0])
    k_e, f_y = 12e3 * SPACING / U0, 12e3 * SPACING
    assert (trk.tf[17], trk.tf[18]) == (pytest.approx(k_e, rel=1e-15), pytest.approx(f_y))
    q, acc = track_vectors(1, track.block_size, track.n_blocks, 2)
    u_path = np.concatenate([np.linspace(0, 3 * U0, 301), np.linspace(3 * U0, -3 * U0, 601),
                             np.linspace(-3 * U0, 0, 301)])
    plastic = np.zeros(1)
    got, up = [], []
    for u in u_path:
        q[0, g], acc[0, g] = u, 0.0
        ballast_step(acc[0], q[0], plastic, one.tf, one.sleeper_pos, one.inv_mass)
        got.append(k_e * u - acc[0, g] / one.inv_mass[g])
        up.append(plastic[0])
    n1, n2 = 301, 301 + 601
    hand = np.concatenate([
        np.minimum(k_e * u_path[:n1], f_y),
        np.maximum(k_e * (u_path[n1:n2] - 2 * U0), -f_y),
        np.minimum(k_e * (u_path[n2:] + 2 * U0), f_y)])
    np.testing.assert_allclose(got, hand, rtol=0, atol=6e-16 * f_y)  # measured 1.3e-16 f_y
    assert up[n1 - 1] == pytest.approx(2 * U0, rel=1e-12)
    assert up[n2 - 1] == pytest.approx(-2 * U0, rel=1e-12)
    assert up[-1] == pytest.approx(-U0, rel=1e-12)
    # only the driven sleeper's DOF is touched
    assert np.count_nonzero(acc[0]) == 1


def test_linear_law_adds_nothing_and_the_sleepers_move_with_the_window():
    """The linear spring (F_y = inf): no correction; shift_sleepers moves u_p by k segments
    of segment_bays sleepers either way, the entering sleepers at 0 (the plain shift_state
    on blocks of sleepers)."""
    track = build_flexible_track(flexible_parameters(FLEX), 4)
    trk = track_arrays(track, 2)
    q, acc = track_vectors(1, track.block_size, track.n_blocks, 2)
    q[0, trk.sleeper_pos] = 0.05
    plastic = np.zeros(trk.sleeper_pos.size)
    ballast_step(acc[0], q[0], plastic, trk.tf, trk.sleeper_pos, trk.inv_mass)
    assert not ballast_elastic_plastic(trk.tf)  # the loop does not call it
    assert not np.any(acc) and not np.any(plastic)
    nsb = track.params.segment_bays
    base = np.arange(1.0, track.n_sleepers + 1)
    for k in (1, -1, 2):
        a = base.copy()
        shift_sleepers(a, k, nsb)
        cut = abs(k) * nsb
        expect = np.zeros_like(base)
        if k > 0:
            expect[:-cut] = base[cut:]
        else:
            expect[cut:] = base[:-cut]
        np.testing.assert_array_equal(a, expect)


def test_compiled_loop_with_sliding_sleepers_equals_the_numpy_kernel():
    """r = 0.5 kN/m (a constructed case: the sleepers near the pinions slide under a 200
    permille climb at 30 km/h on rough track, 0.3 s with 0.05 s settling, the window
    moving): the compiled loop's outputs and its irreversible displacements against the
    NumPy FlexibleKernel (FlexibleTrack.ballast_correction), relative to each channel's
    range (measured 6.1e-13)."""
    runs, kernels = [], []
    for reference in (False, True):
        prep = prepare(_uic(0.5e3), 8e8, [0.2], [30 / 3.6], duration=0.3, settling_time=0.05,
                       time_step=5e-5)
        kernel = reference_kernel(prep.kernel) if reference else prep.kernel
        state = np.stack([eq.state for eq in prep.equilibria])
        _, out = integrate(kernel, state, prep.time_step, prep.n_steps, prep.offsets,
                           prep.record_start, prep.record_every)
        runs.append(out)
        kernels.append(kernel)
    fast, ref = runs
    names = list(prep.systems[0].output_names) + list(prep.kernel.track_output_names)
    slid = ref[0, :, names.index("sleeper_plastic_displacement_max_m")]
    assert slid[-1] > 1e-4  # the sleepers did slide (measured 0.91 mm)
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-30
    assert np.max(np.abs(fast - ref) / scale) < 3e-12
    np.testing.assert_allclose(kernels[0].plastic, kernels[1].plastic, rtol=0,
                               atol=3e-12 * np.abs(kernels[1].plastic).max())


def _stop(case, grade=0.25):
    """An emergency stop from 35 km/h (1.5 m/s^2) of a descent, 3 s hold, smooth track:
    the kernel after the run and the outputs by flat name."""
    case = case.replace("braking", mode="descent", event="emergency_stop", hold_time=3.0)
    prep = prepare(case, 8e8, [grade], [35 / 3.6], irregularity=False, settling_time=0.2)
    state = np.stack([eq.state for eq in prep.equilibria])
    _, out = integrate(prep.kernel, state, prep.time_step, prep.n_steps, prep.offsets,
                       prep.record_start, prep.record_every)
    names = list(prep.systems[0].output_names) + list(prep.kernel.track_output_names)
    return prep.kernel, {n: out[0, :, i] for i, n in enumerate(names)}


def _balance(kernel, h):
    """(sum of the sleepers' resistance R, the pinions' net tangential force plus the wheels'
    creep forces: what the vehicle puts into the track along it) at the end."""
    trk = kernel.couplings[0].track
    r = trk.sleeper_longitudinal_forces(kernel.q[0], plastic=kernel.plastic[0]).sum()
    fx = sum(v[-1] for n, v in h.items() if n.startswith("wheel_longitudinal_force"))
    return r, h["mesh_tangential_force_1_N"][-1] + h["mesh_tangential_force_2_N"][-1] + fx


def test_stop_on_sliding_ballast_keeps_its_irreversible_displacement():
    """r = 1 kN/m (constructed: F_y = 600 N per sleeper) under a stop on 250 permille: the
    sleepers slide; the track as a free body at standstill (nothing else holds it along the
    track: the rails ride on the sleepers) has the sleepers' resistance sum R = -(F_t1 + F_t2
    + sum F_cx), the pinions' load on the rack and the wheels' on the rails (measured
    1.4e-4 after the 3 s hold); the irreversible displacement stays after the stop (the
    largest at the end is the run's largest)."""
    kernel, h = _stop(_uic(1e3))
    up = h["sleeper_plastic_displacement_max_m"]
    assert up[-1] > 1e-3 and up[-1] == up.max()  # measured 16.7 mm
    assert np.all(np.diff(up) >= -1e-15)  # never recovered while the window stands
    r, ft = _balance(kernel, h)
    assert r == pytest.approx(-ft, rel=7e-4)


def test_default_ballast_stays_elastic_under_a_stop_and_reproduces_the_linear_track():
    """UIC 774-3's loaded track (60 kN/m: F_y = 36 kN per sleeper) under a stop on 250
    permille: no sleeper yields (the rack spreads the 69 kN over many sleepers: largest
    displacement measured 0.28 mm, well inside u0), so the run is the linear spring's run
    exactly (same k_e, zero correction); the track's free body as above (measured 9.9e-8)."""
    kernel, h = _stop(_uic(60e3))
    lin_kernel, lin = _stop(FLEX)
    assert h["sleeper_plastic_displacement_max_m"].max() == 0.0
    assert h["sleeper_longitudinal_displacement_max_m"].max() < U0 / 2
    for name in ("mesh_force_1_N", "rack_fastener_longitudinal_force_1_N",
                 "sleeper_longitudinal_displacement_max_m"):
        np.testing.assert_array_equal(h[name], lin[name])
    r, ft = _balance(kernel, h)
    assert r == pytest.approx(-ft, rel=5e-7)


def test_wheels_braking_load_the_rails_and_the_track_carries_the_whole_brake_force():
    """A mixed drive (40 % through the wheels) stopping on 120 permille: the wheels' creep
    forces load the rails (not the ground), so at standstill the sleepers' resistance
    carries the pinions' and the wheels' forces together, sum R = -(F_t1 + F_t2 + sum F_cx)
    (measured 1.6e-6; sum F_cx is 40 % of the total: with the creep forces to ground the
    balance would miss by that)."""
    mixed = FLEX.replace("vehicle", traction_mode="mixed", adhesion_share=0.4)
    kernel, h = _stop(mixed, grade=0.12)
    r, ft = _balance(kernel, h)
    fx = sum(v[-1] for n, v in h.items() if n.startswith("wheel_longitudinal_force"))
    assert fx > 0.3 * ft  # ft: the pinions' and the wheels' together
    assert r == pytest.approx(-ft, rel=1e-5)


def test_the_statics_put_the_wheels_creep_forces_on_the_rails():
    """The vehicle-track statics of a steady descent of a mixed drive (40 % braked through
    its wheels) on 120 permille: the track's free body, sum k_e u of the sleepers =
    -(F_t1 + F_t2 + sum F_cx) from the static state (measured 1.4e-14)."""
    mixed = FLEX.replace("vehicle", traction_mode="mixed", adhesion_share=0.4).replace(
        "braking", mode="descent")
    prep = prepare(mixed, 8e8, [0.12], [25 / 3.6], duration=0.01, irregularity=False)
    kernel = prep.kernel
    out = np.empty((1, kernel.output_matrix.shape[-1]))
    kernel.outputs(np.stack([eq.state for eq in prep.equilibria]), out)
    names = list(prep.systems[0].output_names) + list(kernel.track_output_names)
    h = {n: out[:, i] for i, n in enumerate(names)}
    r, ft = _balance(kernel, h)
    fx = sum(v[-1] for n, v in h.items() if n.startswith("wheel_longitudinal_force"))
    assert fx > 0.3 * ft
    assert r == pytest.approx(-ft, rel=7e-14)
