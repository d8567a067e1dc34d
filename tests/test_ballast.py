"""The longitudinal ballast resistance (rackdyn.rom.track.ballast): UIC 774-3's elastic-plastic
law on a single sleeper, the permanent displacement a loading-unloading cycle leaves, the slip
of an overload pulse against the impulse-momentum closed form."""

import math

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.track import ballast as bl

CASE = default_case()
SLEEPER = 2 * CASE.track.half_sleeper_mass  # 251 kg
C_B = CASE.track.sleeper_longitudinal_damping  # 40 kN s/m
K_F = CASE.track.rack_fastener_longitudinal_stiffness  # 200 MN/m
C_F = CASE.track.rack_fastener_longitudinal_damping


def uic(u, r):
    """UIC 774-3's law per metre of track for ballasted track, first loading: r u / u0 up to
    u0 = 2 mm, then r [N/m]; sign of u."""
    return np.sign(u) * r * np.minimum(np.abs(u) / 2e-3, 1.0)


@pytest.mark.parametrize("r", [12e3, 20e3, 60e3])
def test_law_is_uic_774_3_on_first_loading(r):
    law = bl.uic_774_3_law(r, 2e-3, 0.6)
    for sign in (1.0, -1.0):
        u = sign * np.linspace(0.0, 10e-3, 1001)
        up, got = 0.0, []
        for x in u:
            f, up = bl.elastic_plastic_force(x, up, law.stiffness, law.limit)
            got.append(f)
        np.testing.assert_allclose(np.array(got) / 0.6, uic(u, r), rtol=1e-12, atol=1e-9)
    assert law.elastic_limit == pytest.approx(2e-3, rel=1e-15)


def test_default_law_is_the_flexible_tracks_spring_below_the_limit():
    """UIC 774-3 loaded track x 0.6 m / 2 mm = 18 MN/m: the flexible track's linear sleeper
    spring, so the track is unchanged until the ballast yields."""
    law = bl.ballast_law(CASE.replace("track", ballast_longitudinal_law="uic_774_3"))
    assert law.stiffness == pytest.approx(CASE.track.sleeper_longitudinal_resistance, rel=1e-12)
    assert law.limit == pytest.approx(36e3, rel=1e-12)
    linear = bl.ballast_law(CASE)
    assert (linear.stiffness, linear.limit) == (18e6, math.inf)


def _cycle(w_max, law, back_to=0.0, n=400_000, dt=1e-5):
    """The rack slowly pushes the sleeper through its fastener to w_max and back (2 n steps)."""
    up = np.linspace(0.0, w_max, n)
    down = np.linspace(w_max, back_to, n)
    return bl.single_sleeper_response(law, SLEEPER, C_B, dt, rack_displacement=np.r_[up, down],
                                      fastener_stiffness=K_F, fastener_damping=C_F)


def test_single_sleeper_pushed_by_the_rack_reproduces_the_law():
    """Fastener force against the sleeper's displacement on loading (8 mm in 16 s, after the
    0.2 s start-up ringing): UIC 774-3's law per sleeper; what is left is the ballast
    damping's 40 kN s/m at 0.5 mm/s."""
    law = bl.uic_774_3_law(60e3, 2e-3, 0.6)
    res = _cycle(8e-3, law, n=1_600_000)
    half = res.time.size // 2
    u, p = res.displacement[20000:half], res.load[20000:half]
    assert u[0] < 1e-4 and u[-1] > 7e-3  # the elastic range and the plateau
    np.testing.assert_allclose(p, uic(u, 60e3) * 0.6, rtol=0.0, atol=120.0)  # measured 27.7 N
    assert np.max(res.resistance) == pytest.approx(36e3, rel=1e-12)


@pytest.mark.parametrize("r", [20e3, 60e3])
def test_loading_unloading_cycle_leaves_the_permanent_displacement(r):
    """Quasi-static displacement control through the fastener: yield at a fastener force
    F_y, slide with u = w - F_y / k_f, so at w_max the sleeper has u_max = w_max - F_y / k_f;
    unloaded to zero force it keeps u_p = u_max - u0. Back through zero to -w_max and again
    to zero force: u_p = -(w_max - F_y / k_f - u0)."""
    law = bl.uic_774_3_law(r, 2e-3, 0.6)
    w_max, fy = 6e-3, r * 0.6
    expected = w_max - fy / K_F - 2e-3
    res = _cycle(w_max, law, back_to=-w_max)
    zero = np.nonzero(np.diff(np.sign(res.load)) != 0)[0]
    first = zero[zero > res.time.size // 4][0]
    assert res.plastic_displacement[first] == pytest.approx(expected, rel=7.5e-4)  # meas. 1.55e-4
    # the reverse half of the cycle: yield at -F_y, then unload from -w_max to zero force
    back = bl.single_sleeper_response(law, SLEEPER, C_B, 1e-5, rack_displacement=np.r_[
        np.linspace(0, w_max, 300_000), np.linspace(w_max, -w_max, 600_000),
        np.linspace(-w_max, 0.0, 300_000)], fastener_stiffness=K_F, fastener_damping=C_F)
    last = np.nonzero(np.diff(np.sign(back.load)) != 0)[0][-1]
    assert back.plastic_displacement[last] == pytest.approx(-expected, rel=1.4e-3)  # 2.9e-4
    assert np.min(back.resistance) == pytest.approx(-fy, rel=1e-12)


def test_overload_pulse_slips_the_sleeper_by_the_closed_form():
    """A force P0 > F_y on the sleeper for T, then P1 = F_y / 2 (no damping). Elastic until
    u0 at cos(w t1) = 1 - F_y / P0 with v1 = (P0/k) w sin(w t1); sliding at (P0 - F_y) / m
    until T; then decelerating at (F_y - P1) / m to rest: u_p = s_2 + s_3 with
    s_2 = v1 (T - t1) + (P0 - F_y)(T - t1)^2 / 2m, s_3 = m v(T)^2 / (2 (F_y - P1)); after that
    it rings elastically between R = F_y and 0 and slips no more."""
    law = bl.uic_774_3_law(60e3, 2e-3, 0.6)
    k, fy, m = law.stiffness, law.limit, SLEEPER
    p0, p1, t_pulse, dt = 1.5 * fy, 0.5 * fy, 0.02, 2e-7
    omega = math.sqrt(k / m)
    t1 = math.acos(1.0 - fy / p0) / omega
    v1 = p0 / k * omega * math.sin(omega * t1)
    s2 = v1 * (t_pulse - t1) + (p0 - fy) * (t_pulse - t1) ** 2 / (2 * m)
    v_t = v1 + (p0 - fy) * (t_pulse - t1) / m
    s3 = m * v_t**2 / (2 * (fy - p1))
    t = np.arange(0.0, 0.08, dt)
    res = bl.single_sleeper_response(law, m, 0.0, dt, force=np.where(t < t_pulse, p0, p1))
    assert res.plastic_displacement[-1] == pytest.approx(s2 + s3, rel=7e-10)  # measured 1.4e-10
    assert np.all(res.resistance >= -1e-6 * fy)  # no reverse slip while it rings


def test_defaults_are_uic_774_3s_ballasted_track():
    """UIC 774-3 (2001), ballasted track: elastic up to u0 = 2 mm; the default sleeper
    spacing 0.6 m takes r s per sleeper (20 kN/m unloaded: 12 kN)."""
    law = bl.uic_774_3_law(20e3)
    assert law.elastic_limit == pytest.approx(2e-3, rel=1e-12)
    assert law.limit == pytest.approx(20e3 * 0.6, rel=1e-12)


def test_vector_kernel_is_the_scalar_law():
    law = bl.uic_774_3_law(20e3)
    rng = np.random.default_rng(5)
    u = rng.normal(0.0, 4e-3, 50)
    up = rng.normal(0.0, 1e-3, 50)
    out, up2 = np.empty(50), up.copy()
    bl.ballast_forces(u, up2, law.stiffness, law.limit, out)
    for i in range(50):
        f, p = bl.elastic_plastic_force(u[i], up[i], law.stiffness, law.limit)
        assert (out[i], up2[i]) == (f, p)
    assert np.all(np.abs(out) <= law.limit)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="exactly one"):
        bl.single_sleeper_response(bl.uic_774_3_law(20e3), SLEEPER, C_B, 1e-5)
    with pytest.raises(ValueError, match="time_step"):
        bl.single_sleeper_response(bl.uic_774_3_law(20e3), SLEEPER, C_B, 0.1,
                                   force=np.zeros(3))
    with pytest.raises(ValueError, match="resistance_per_length"):
        bl.uic_774_3_law(-1.0)
