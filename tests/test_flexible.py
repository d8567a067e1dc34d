"""The flexible ballasted track with the rack (rackdyn.rom.track.flexible) against closed forms,
hand statics, the independent rack-bar code and static balance."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from rackdyn.fem.rack_beam import build_rack_beam
from rackdyn.meshes.case import CaseError, default_case, parse_case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.track.flexible import (
    build_flexible_track,
    flexible_parameters,
    hermite,
    shift_state,
    window_blocks,
)
from rackdyn.rom.track.receptance import held_rail_frequency

CASE = default_case()
P = flexible_parameters(CASE)
RIGID = 1e14  # N/m: a support far stiffer than anything in the track


def _compliance(trk, weights):
    """Static point compliance (m/N) of each channel row under a unit force on it alone."""
    out = []
    for i in range(weights.index.shape[0]):
        w = type(weights)(weights.index[i:i + 1], weights.weight[i:i + 1],
                          weights.local[i:i + 1], weights.slope[i:i + 1])
        q = trk.static_response(w, [1.0])
        out.append((w.matrix(trk.n_dof) @ q)[0] + w.local[0])
    return np.array(out)


def test_hermite_shape_functions_interpolate_a_cubic_exactly():
    # w(x) = 1 + 2x - x^2 + 0.5 x^3 on [0, l]: Hermite reproduces any cubic from end values
    l = 0.6
    f = lambda x: 1 + 2 * x - x**2 + 0.5 * x**3  # noqa: E731
    df = lambda x: 2 - 2 * x + 1.5 * x**2  # noqa: E731
    xi = np.linspace(0, 1, 7)
    n, dn = hermite(xi, l)
    nodal = np.array([f(0), df(0), f(l), df(l)])
    assert np.allclose(n @ nodal, f(xi * l), atol=1e-13)
    assert np.allclose(dn @ nodal, df(xi * l), atol=1e-12)


@pytest.mark.parametrize("elements", [1, 4])
def test_rail_static_deflection_matches_beam_on_elastic_foundation(elements):
    """w0 = P beta / (2 k), beta = (k / 4 EI)^(1/4), k = seat stiffness / sleeper spacing
    (Hetenyi 1946). The ballast shear is off (the closed form has none); the seat's static
    stiffness is its springs in series, by hand. Discrete sleepers deflect a little less over a
    sleeper and more between two; both within 1 %, for any element size."""
    p = replace(P, shear_k=0.0, rail_elements=elements)
    trk = build_flexible_track(p, 12)
    k_seat = 1.0 / (1.0 / p.pad_k + 1.0 / p.ballast_k + 1.0 / p.subgrade_k)
    k = k_seat / p.bay
    beta = (k / (4.0 * p.rail_E * p.rail_Iy)) ** 0.25
    w0 = beta / (2.0 * k)
    x = 6 * trk.block_length + np.array([0.0, 0.15, 0.3])  # over a sleeper .. mid-bay
    c = _compliance(trk, trk.rail_weights(x, np.zeros(3, dtype=int)))
    assert np.all(np.abs(c / w0 - 1.0) < 0.01), c / w0
    assert c[0] < w0 < c[2]


def test_rail_deflection_is_exact_for_any_element_size():
    # Hermite elements are nodally exact and the clamped-element term supplies the rest, so one
    # element per bay gives the deflection of eight, at any point of the bay
    x = 5 * 2.4 + np.array([0.05, 0.2, 0.37])
    side = np.array([0, 1, 0])
    c1 = _compliance(build_flexible_track(P, 10), build_flexible_track(P, 10).rail_weights(x, side))
    t8 = build_flexible_track(replace(P, rail_elements=8), 10)
    c8 = _compliance(t8, t8.rail_weights(x, side))
    assert np.allclose(c1, c8, rtol=1e-9)


def test_pinned_pinned_frequency_converges_to_euler():
    """The rail held vertically at every sleeper: its lowest mode is one bay's simply supported
    mode, f = (pi / L)^2 sqrt(EI / m) / (2 pi) = 1200.6 Hz for a 49E1 rail over 0.6 m. The
    lumped (HRZ) rotary masses make it converge from above at 1 element per bay (+26.6 %: the
    price of a diagonal mass and dt = 1e-4 s, see the README), from below with 2 and more."""
    f_euler = (math.pi / P.bay) ** 2 * math.sqrt(P.rail_E * P.rail_Iy / P.rail_mass) / (2 * math.pi)
    assert f_euler == pytest.approx(1200.6, abs=0.1)
    errors = {ne: held_rail_frequency(replace(P, rail_elements=ne)) / f_euler - 1.0
              for ne in (2, 4, 8)}
    assert abs(errors[4]) < 0.005 and abs(errors[8]) < 0.005
    assert abs(errors[2]) < 0.035


def test_rack_long_bar_point_stiffness_is_2_sqrt_EA_kf():
    """A rack bar far longer than its decay length sqrt(EA / k_f) (5 m) on sleepers: point
    stiffness over a sleeper 2 sqrt(EA k_f), k_f = (rack fastener in series with the sleeper's
    ballast resistance) / spacing (docs/theory/flexible_track.md). Rails decoupled, force at the
    bar axis."""
    p = replace(P, segment_bays=100, fast_kx=1e-6, rack_contact_height=0.0,
                rack_fastener_offset=0.0)
    trk = build_flexible_track(p, 2)
    kf = 1.0 / (1.0 / p.rack_kx + 1.0 / p.sleeper_kx) / p.bay
    closed = 2.0 * math.sqrt(p.rack_E * p.rack_area * kf)
    c = _compliance(trk, trk.rack_weights(np.array([30.0]), True))[0]
    assert 1.0 / c == pytest.approx(closed, rel=0.005)


def test_rack_segment_longitudinal_stiffness_by_hand_statics():
    """One 2.4 m segment on rigid sleepers, force along its axis at its first support: a chain
    of four bar springs EA/L with a fastener k to the ground at each of the five nodes. By hand
    (series-parallel reduction from the far end): k_4 = k, k_j = k + 1/(L/EA + 1/k_{j+1})."""
    p = replace(P, sleeper_kx=RIGID, fast_kx=1e-6, rack_contact_height=0.0,
                rack_fastener_offset=0.0, rack_load_spread=0.0)  # all on the segment ahead
    trk = build_flexible_track(p, 3)
    bar = p.rack_E * p.rack_area / p.bay
    kj = p.rack_kx
    for _ in range(4):
        kj = p.rack_kx + 1.0 / (1.0 / bar + 1.0 / kj)
    c = _compliance(trk, trk.rack_weights(np.array([trk.block_length]), True))[0]
    assert 1.0 / c == pytest.approx(kj, rel=7e-6)  # measured 1.4e-6
    # an (almost) rigid bar shares the force equally: 5 fasteners in parallel
    stiff = build_flexible_track(replace(p, rack_E=p.rack_E * 1e4), 3)
    c = _compliance(stiff, stiff.rack_weights(np.array([stiff.block_length]), True))[0]
    assert 1.0 / c == pytest.approx(5 * p.rack_kx, rel=5e-4)  # measured 9.7e-5


def test_rack_adds_support_motion_only_nothing_counted_twice():
    """k_m(x) holds the rack bar's deflection between rigid supports. The independent rack-bar
    code (rackdyn.fem.rack_beam: Timoshenko, 5 mm elements, 80 mm support patches) gives the
    compliance along the line of action with elastic supports (the rack fasteners) and with
    rigid ones; their difference is what the track must add. The flexible model's point
    compliance (sleepers held) matches it within 10 % in the bay, and the mismatch is far
    below the rigid-support compliance that a second bending model of the bar would add
    again. (Right over a support the point fastener of this model is 17 % softer than the
    distributed patch: README, flexible track.)"""
    geo = pinion_rack_geometry(CASE)
    a = geo.pressure_angle
    p = replace(P, sleeper_kx=RIGID, subgrade_k=RIGID, ballast_k=RIGID, pad_k=RIGID)
    trk = build_flexible_track(p, 3)
    kw = dict(length=geo.rack_length, height=geo.rack_base_height, face_width=geo.face_width,
              axis_y=geo.rack_root_y - geo.rack_base_height / 2.0,
              support_positions=geo.support_positions, patch_length=CASE.supports.patch_length,
              youngs_modulus=CASE.material.youngs_modulus,
              poisson_ratio=CASE.material.poisson_ratio)
    rigid = build_rack_beam(**kw)
    elastic = build_rack_beam(**kw, vertical_stiffness=p.rack_kz,
                              longitudinal_stiffness=p.rack_kx)
    g = np.array([-math.cos(a), -math.sin(a)])  # unit force on the rack along -n
    for xl in (0.7, 0.75, 0.8, 0.9):
        c_rig = rigid.compliance_matrix(np.array([xl]), np.array([0.0]), a)[0, 0]
        c_el = elastic.compliance_matrix(np.array([xl]), np.array([0.0]), a)[0, 0]
        x = np.array([trk.block_length + xl])
        wmat = np.vstack([trk.rack_weights(x, True).matrix(trk.n_dof).toarray(),
                          trk.rack_weights(x, False).matrix(trk.n_dof).toarray()])
        q = spla.spsolve(trk.stiffness.tocsc(), wmat.T @ g)
        c_track = g @ (wmat @ q)
        assert c_track == pytest.approx(c_el - c_rig, rel=0.10), xl
        assert abs(c_track - (c_el - c_rig)) < 0.2 * c_rig, xl  # measured 4.7 %, 1.7 %


def _loaded(p=P, n_blocks=14):
    """A static load case: 8 wheels and 2 pinions on the default track."""
    trk = build_flexible_track(p, n_blocks)
    x0 = 6.0 * trk.block_length + 0.17
    xw = x0 + np.array([0, 0, 2.2, 2.2, 10, 10, 12.2, 12.2])
    rails = np.array([0, 1] * 4)
    xp = x0 + np.array([1.1, 11.1])
    w = trk.contact_weights(xw, rails, xp)
    vertical = -np.array([35.1, 36.0, 35.9, 35.2, 34.8, 35.5, 35.7, 34.9]) * 1e3  # N, up +
    lateral = np.array([1.2, -0.8, 0.5, -0.3, 0.9, -1.1, 0.2, 0.4]) * 1e3
    tangential = -np.array([34.0, 35.0]) * 1e3  # the pinions push the rack downhill
    separating = -np.array([8.5, 8.7]) * 1e3
    forces = np.concatenate([vertical, lateral, tangential, separating])
    return trk, w, forces


def test_static_global_balance():
    """Sum of subgrade forces (and of ballast forces) = the vertical loads, sum of the sleepers'
    longitudinal forces on the ballast = the pinions' tangential forces, to 0.1 %."""
    trk, w, forces = _loaded()
    q = trk.static_response(w, forces)
    vertical = forces[:8].sum() + forces[18:].sum()
    assert trk.subgrade_forces(q).sum() == pytest.approx(-vertical, rel=1e-3)
    assert trk.ballast_forces(q).sum() == pytest.approx(-vertical, rel=1e-3)
    assert trk.sleeper_longitudinal_forces(q).sum() == pytest.approx(forces[16:18].sum(),
                                                                     rel=1e-3)
    fx, fz = trk.rack_fastener_forces(q)
    # all of the rack's load passes its fasteners
    assert fx.sum() == pytest.approx(forces[16:18].sum(), rel=1e-9)
    assert fz.sum() == pytest.approx(forces[18:].sum(), rel=1e-9)


def test_rack_joints_stay_open_under_the_pinion_force():
    """The pinion pushes its segment downhill: the joint behind it (downhill) closes by the
    segment's displacement relative to its neighbour, far less than the 3 mm gap; joints far
    from the pinions keep their gap."""
    trk, w, forces = _loaded()
    q = trk.static_response(w, forces)
    opening = trk.joint_openings(q)
    gap = trk.params.joint_gap
    loaded = int((6.0 * trk.block_length + 0.17 + 1.1) // trk.block_length)  # pinion 1
    closure = gap - opening[loaded - 1]
    u = q[trk.rack_dof(loaded, 0, 0)] - q[trk.rack_dof(loaded - 1, trk.params.segment_bays, 0)]
    assert closure == pytest.approx(-u, rel=1e-12) and 0.0 < closure < 0.2 * gap
    assert opening[0] == pytest.approx(gap, abs=1e-3 * gap)


def test_window_shift_moves_the_state_with_the_track():
    """Shifting the window by one segment and moving the loads back by one segment gives the
    same static state, renumbered (to the window's truncation, 0.4 % of the largest
    displacement with 40 segments: the rails spread the longitudinal load over ~10 m)."""
    trk, _, forces = _loaded(n_blocks=40)
    x0 = 17 * trk.block_length + 0.17
    xw = x0 + np.array([0, 0, 2.2, 2.2, 10, 10, 12.2, 12.2])
    xp = x0 + np.array([1.1, 11.1])
    rails = np.array([0, 1] * 4)
    q = trk.static_response(trk.contact_weights(xw, rails, xp), forces)
    back = trk.contact_weights(xw - trk.block_length, rails, xp - trk.block_length)
    q_back = trk.static_response(back, forces)
    shifted = shift_state(q, 1, trk.block_size)
    assert np.abs(shifted - q_back).max() < 0.01 * np.abs(q).max()
    # the entering block starts at rest in the self-weight state
    assert not np.any(shifted[-trk.block_size:])
    # back by one segment (a vehicle running downhill) and forward again: the state without
    # the front block, which the move back dropped
    bs = trk.block_size
    there_and_back = shift_state(shift_state(q, -1, bs), 1, bs)
    np.testing.assert_array_equal(there_and_back[:-bs], q[:-bs])
    assert not np.any(there_and_back[-bs:])


def test_window_size_and_contacts_outside_are_refused():
    n = window_blocks(P, 12.2)
    assert (n - 1) * 2.4 >= 12.2 + 2 * P.window_margin > (n - 2) * 2.4
    trk = build_flexible_track(P, 3)
    with pytest.raises(ValueError, match="outside the track window"):
        trk.rail_weights(np.array([trk.length + 1.0]), np.array([0]))
    with pytest.raises(ValueError, match="at least 2"):
        build_flexible_track(P, 1)


def test_highest_frequency_allows_the_default_time_step():
    """With one rail element per bay the track's highest mode (the rails' axial mode,
    2 c / l = 2 sqrt(E / rho) / 0.6 m = 17.1e3 rad/s) stays below 2 / dt for dt = 1e-4 s."""
    trk = build_flexible_track(P, 4)
    omega = trk.highest_frequency()
    axial = 2.0 * math.sqrt(P.rail_E * P.rail_area / P.rail_mass) / (P.bay / P.rail_elements)
    assert omega == pytest.approx(axial, rel=9e-3)  # measured 1.85e-3
    assert omega * CASE.operation.time_step < 2.0


def test_moving_load_is_quasi_static_and_window_shift_leaves_no_jump():
    """A constant 35 kN wheel load and a pinion's 35 kN tangential force moving at 30 km/h from
    track position 100 m (Zhai's explicit scheme, dt = 1e-4 s; the window follows
    ``window_origin`` and moves by whole segments with ``shift_state``): the deflection under
    the load follows the static one within 2 % (quasi-static) and the shift leaves no jump."""
    p = replace(P, window_margin=10.0)
    trk = build_flexible_track(p, window_blocks(p, 0.0))
    v, dt = 30.0 / 3.6, 1e-4
    forces = np.array([-35e3, -35e3])
    x_track = 100.0
    origin = trk.window_origin(x_track)

    def weights(x):
        return trk.contact_weights(np.array([x]), np.array([0]), np.array([x]))

    def pick(w):  # rail vertical and rack longitudinal channels only
        keep = [0, 2]
        return type(w)(w.index[keep], w.weight[keep], w.local[keep], w.slope[keep])

    q = trk.static_response(pick(weights(x_track - origin)), forces)
    qd = np.zeros_like(q)
    acc_prev = None
    disp, ratio, shifts = [], [], []
    n_steps = int(round(2.5 * trk.block_length / (v * dt)))
    for n in range(n_steps):
        acc = trk.accelerations(q, qd, pick(weights(x_track - origin)), forces)
        if acc_prev is None:  # first step: psi = phi = 0
            q, qd = q + qd * dt + 0.5 * acc * dt**2, qd + acc * dt
        else:  # Zhai 1996, psi = phi = 1/2
            q = q + qd * dt + (acc - 0.5 * acc_prev) * dt**2
            qd = qd + (1.5 * acc - 0.5 * acc_prev) * dt
        acc_prev = acc
        x_track += v * dt
        new = trk.window_origin(x_track)
        if new != origin:
            k = round((new - origin) / trk.block_length)
            q, qd, acc_prev = (shift_state(a, k, trk.block_size) for a in (q, qd, acc_prev))
            origin = new
            shifts.append(n)
        w = pick(weights(x_track - origin))
        disp.append(w.displacement(q))
        after_joint = (x_track % trk.block_length) < 0.4  # ringing after the load jumps a joint
        if n % 100 == 0 and n > 1000 and not after_joint:  # after the start transient
            ratio.append(disp[-1] / w.displacement(trk.static_response(w, forces)))
    assert shifts, "the window never moved"
    assert np.all(np.abs(np.array(ratio) - 1.0) < 0.02), np.abs(np.array(ratio) - 1).max(axis=0)
    step = np.abs(np.diff(np.array(disp), axis=0))
    others = np.delete(step, shifts, axis=0)[1000:].max(axis=0)
    for s in shifts:
        assert np.all(step[s - 1] <= 1.5 * others), (step[s - 1], others)


def test_contact_rate_has_the_convective_term():
    """d/dt (W(x(t)) q(t)) = W q' + v (dW/dx) q: against a central difference of W(x) q along
    a static deflection shape, for every channel kind."""
    trk, w, forces = _loaded()
    q = trk.static_response(w, forces)
    x0 = 6.0 * trk.block_length + 0.17 + np.array([0.05, 0.3, 2.51, 10.2])
    rails, xp = np.array([0, 1, 0, 1]), x0[[0, 2]] + 1.1
    h, v = 1e-5, 8.3
    num = (trk.contact_weights(x0 + h, rails, xp + h).displacement(q)
           - trk.contact_weights(x0 - h, rails, xp - h).displacement(q)) / (2 * h) * v
    got = trk.contact_weights(x0, rails, xp).rate(q, np.zeros_like(q), v)
    assert np.allclose(got, num, rtol=1e-5, atol=1e-9 * np.abs(num).max())
    # and W^T F is the transpose of W q: virtual work
    qq = np.random.default_rng(1).normal(size=trk.n_dof)
    f = np.random.default_rng(2).normal(size=w.index.shape[0])
    assert w.load(f, trk.n_dof) @ qq == pytest.approx(f @ w.displacement(qq), rel=1e-12)


def test_window_origin_follows_the_rack_joints():
    trk = build_flexible_track(P, 4)
    seg = trk.block_length
    assert trk.window_origin(100.0) == pytest.approx(math.floor((100.0 - 40.0) / seg) * seg)
    o = trk.window_origin(100.0)
    assert 40.0 <= 100.0 - o < 40.0 + seg
    assert trk.window_origin(100.0 + seg) == pytest.approx(o + seg)


def test_case_keys_and_errors():
    case = parse_case({"track": {"model": "flexible", "rack_joint_gap_mm": 5.0}})
    assert case.track.model == "flexible" and case.track.rack_joint_gap == pytest.approx(5e-3)
    assert flexible_parameters(case).joint_gap == pytest.approx(5e-3)
    with pytest.raises(CaseError, match=r"\[track\] model = 'elastic'.*'lumped', 'flexible'"):
        parse_case({"track": {"model": "elastic"}})
    with pytest.raises(CaseError, match="rack_fastener_vertical_stiffness_MN_per_m = 0"):
        parse_case({"track": {"rack_fastener_vertical_stiffness_MN_per_m": 0.0}})
    odd = parse_case({"supports": {"spacing_mm": 700.0, "count": 4}})
    with pytest.raises(ValueError, match="whole number of support bays"):
        flexible_parameters(odd)


def test_pinion_load_passes_a_rack_joint_gradually():
    """Across a joint the load moves from one segment to the next over epsilon_alpha p: the
    rows sum the two segments' rows with weights (1 - lambda, lambda); the displacement under
    the pinion is continuous in x, and at the joint half the load is on each segment."""
    trk, w, forces = _loaded()
    q = trk.static_response(w, forces)
    joint = 6 * trk.block_length
    spread = trk.params.rack_load_spread
    # the contact ratio of the default geometry, 1.585 (the study's brief; measured 1.1e-5)
    assert spread == pytest.approx(1.585 * 0.1, rel=6e-5)
    for longitudinal in (True, False):
        steps = []
        for n in (241, 481):  # 5 mm and 2.5 mm samples across the joint
            x = joint + np.linspace(-0.6, 0.6, n)
            d = trk.rack_weights(x, longitudinal).displacement(q)
            steps.append(np.max(np.abs(np.diff(d))) / np.abs(d).max())
        # continuous: the largest step shrinks with the sample spacing (a jump would not)
        assert steps[0] < 0.03 and steps[1] < 0.6 * steps[0]
    half = trk.rack_weights(np.array([joint]), True)
    fx, _ = trk.rack_fastener_forces(trk.static_response(
        type(half)(half.index, half.weight, half.local, half.slope), [1.0]))
    assert fx[5].sum() == pytest.approx(0.5, rel=1e-3) and fx[6].sum() == pytest.approx(0.5,
                                                                                      rel=1e-3)


def test_elastic_supports_in_the_mesh_stiffness_are_refused_on_the_flexible_track():
    """k_m with elastic supports plus the track's rack fasteners would count the supports'
    springs twice: the case is refused, naming the key and what is allowed."""
    case = default_case().replace("supports", vertical_stiffness=500e6)
    assert case.track.model == "flexible"
    with pytest.raises(ValueError, match=r"vertical_stiffness_MN_per_m = 500.*allowed: inf"):
        flexible_parameters(case)
    flexible_parameters(default_case())  # rigid supports (inf): accepted


def test_stored_window_is_the_built_one_and_a_changed_input_misses(tmp_path, monkeypatch):
    """rackdyn.rom.track.flexible.stored_flexible_track: the result cache's window is the
    assembled one bit for bit (matrices, masses, names, highest frequency); a second call
    loads it without assembling; another parameter or window length assembles anew."""
    import rackdyn.rom.track.flexible as flexible

    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path))
    built = []
    build = flexible.build_flexible_track

    def counting(params, n_blocks):
        built.append((params, n_blocks))
        return build(params, n_blocks)

    monkeypatch.setattr(flexible, "build_flexible_track", counting)
    ref = build(P, 3)
    first = flexible.stored_flexible_track(P, 3)
    second = flexible.stored_flexible_track(P, 3)
    assert len(built) == 1  # stored by the first call, loaded by the second
    for got in (first, second):
        assert (got.n_blocks, got.block_size, got.n_dof) == (ref.n_blocks, ref.block_size,
                                                            ref.n_dof)
        assert np.array_equal(got.mass, ref.mass) and got.dof_names == ref.dof_names
        for name in ("stiffness", "damping"):
            a, b = getattr(got, name), getattr(ref, name)
            for arr in ("data", "indices", "indptr"):
                assert np.array_equal(getattr(a, arr), getattr(b, arr)), (name, arr)
                assert getattr(a, arr).dtype == getattr(b, arr).dtype
        assert got.highest_frequency() == ref.highest_frequency()
    stiffer = replace(P, pad_k=2.0 * P.pad_k)
    other = flexible.stored_flexible_track(stiffer, 3)
    assert len(built) == 2 and built[-1][0] == stiffer  # another pad stiffness: assembled
    assert abs(other.stiffness - ref.stiffness).max() == pytest.approx(P.pad_k)  # its pads
    flexible.stored_flexible_track(P, 4)
    assert len(built) == 3  # another window length: assembled
    flexible.stored_flexible_track(P, 3)
    assert len(built) == 3
