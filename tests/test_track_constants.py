"""Every constant of the flexible track where Zhai's model puts it (rackdyn.rom.track.flexible).

The assembled M, K and C are read DOF by DOF against the model's description (Zhai, Wang &
Lin, J. Sound Vib. 270 (2004) 673-683; docs/theory/flexible_track.md): the diagonal entry of a
DOF is the sum of the springs (dampers) attached to it -- two Euler-Bernoulli elements of the
textbook stiffness 12 EI / l^3, 4 EI / l, EA / l at an interior node (Przemieniecki 1968,
ch. 5), the rail seat, the ballast block's three neighbours, the rack fastener with its
lever arms -- and the off-diagonal entry of a link its negative. This is a different
computation from the assembly (one element loop there, a hand sum per DOF here), so a
constant dropped, doubled or sent to the wrong DOF in the assembly fails here: the ballast
shear damping included, which no dynamic test saw.
"""

from dataclasses import replace

import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.track.flexible import build_flexible_track, flexible_parameters

P0 = flexible_parameters(default_case())


@pytest.fixture(scope="module", params=[1, 2], ids=["1 element per bay", "2 per bay"])
def track(request):
    return build_flexible_track(replace(P0, rail_elements=request.param), 4)


def _entries(trk, i, j=None):
    j = i if j is None else j
    return trk.stiffness[i, j], trk.damping[i, j]


def test_rail_nodes(track):
    p, t = track.params, track
    l = t.element_length
    s = p.segment_bays + 2  # an interior sleeper of the second block (not a joint)
    node = s * p.rail_elements
    for rail in (0, 1):
        w, dw, v, dv, u = (t.rail_dof(rail, node, c) for c in range(5))
        ei_y, ei_z, ea = p.rail_E * p.rail_Iy, p.rail_E * p.rail_Iz, p.rail_E * p.rail_area
        assert _entries(t, w) == pytest.approx((24 * ei_y / l**3 + p.pad_k, p.pad_c), rel=1e-12)
        assert _entries(t, v) == pytest.approx((24 * ei_z / l**3 + p.fast_ky, p.fast_cy),
                                               rel=1e-12)
        assert _entries(t, u) == pytest.approx((2 * ea / l + p.fast_kx, p.fast_cx), rel=1e-12)
        assert _entries(t, dw) == pytest.approx((8 * ei_y / l, 0.0), rel=1e-12, abs=1e-9)
        assert _entries(t, dv) == pytest.approx((8 * ei_z / l, 0.0), rel=1e-12, abs=1e-9)
        # lumped (HRZ) masses: two half elements; rotations m l^3 / 39 (Hinton et al. 1976)
        assert t.mass[[w, v, u]] == pytest.approx([p.rail_mass * l] * 3, rel=1e-12)
        assert t.mass[[dw, dv]] == pytest.approx([p.rail_mass * l**3 / 39] * 2, rel=1e-12)
        # the seat: rail to its half sleeper (vertical), to the sleeper (lateral, longitudinal)
        assert _entries(t, w, t.sleeper_dof(s, rail)) == pytest.approx((-p.pad_k, -p.pad_c))
        assert _entries(t, v, t.sleeper_dof(s, 2)) == pytest.approx((-p.fast_ky, -p.fast_cy))
        assert _entries(t, u, t.sleeper_dof(s, 3)) == pytest.approx((-p.fast_kx, -p.fast_cx))
        # the neighbouring rail node along the rail: the element's coupling
        nxt = t.rail_dof(rail, node + 1, 0)
        assert _entries(t, w, nxt) == pytest.approx((-12 * ei_y / l**3, 0.0), rel=1e-12, abs=1e-9)
        if p.rail_elements > 1:  # a node between sleepers: the rail alone
            mid = t.rail_dof(rail, node + 1, 0)
            assert _entries(t, mid) == pytest.approx((24 * ei_y / l**3, 0.0), rel=1e-12, abs=1e-9)


def test_sleepers_and_ballast(track):
    p, t = track.params, track
    s = p.segment_bays + 2  # interior, one rack fastener
    joint = p.segment_bays  # the first sleeper of the second segment: two bar ends on it
    for sl, n_fast in ((s, 1), (joint, 2)):
        for side in (0, 1):
            z = t.sleeper_dof(sl, side)
            assert _entries(t, z) == pytest.approx(
                (p.pad_k + p.ballast_k + n_fast * p.rack_kz / 4,
                 p.pad_c + p.ballast_c + n_fast * p.rack_cz / 4), rel=1e-12)
            assert t.mass[z] == pytest.approx(p.half_sleeper_mass)
        y, x = t.sleeper_dof(sl, 2), t.sleeper_dof(sl, 3)
        assert _entries(t, y) == pytest.approx((2 * p.fast_ky + p.sleeper_ky,
                                                2 * p.fast_cy + p.sleeper_cy), rel=1e-12)
        assert _entries(t, x) == pytest.approx(
            (2 * p.fast_kx + p.sleeper_kx + n_fast * p.rack_kx,
             2 * p.fast_cx + p.sleeper_cx + n_fast * p.rack_cx), rel=1e-12)
        assert t.mass[[y, x]] == pytest.approx([2 * p.half_sleeper_mass] * 2)
    for side in (0, 1):
        zb, nb = t.ballast_dof(s, side), t.ballast_dof(s + 1, side)
        assert _entries(t, zb) == pytest.approx(
            (p.ballast_k + p.subgrade_k + 2 * p.shear_k,
             p.ballast_c + p.subgrade_c + 2 * p.shear_c), rel=1e-12)
        assert _entries(t, zb, nb) == pytest.approx((-p.shear_k, -p.shear_c), rel=1e-12)
        assert _entries(t, zb, t.sleeper_dof(s, side)) == pytest.approx(
            (-p.ballast_k, -p.ballast_c), rel=1e-12)
        assert t.mass[zb] == pytest.approx(p.ballast_mass)
    # the window's first block has no block behind it: one shear neighbour
    first = t.ballast_dof(0, 0)
    assert _entries(t, first) == pytest.approx(
        (p.ballast_k + p.subgrade_k + p.shear_k, p.ballast_c + p.subgrade_c + p.shear_c))


def test_rack_nodes(track):
    p, t = track.params, track
    L, e = p.bay, p.rack_fastener_offset
    ei, ea = p.rack_E * p.rack_I, p.rack_E * p.rack_area
    arm = p.rack_fastener_length**2 / 12.0  # the patch's vertical stiffness on the rotation
    b, j = 1, 2  # an interior node of the second segment
    u, w, dw = (t.rack_dof(b, j, c) for c in range(3))
    s = b * p.segment_bays + j
    assert _entries(t, u) == pytest.approx((2 * ea / L + p.rack_kx, p.rack_cx), rel=1e-12)
    assert _entries(t, w) == pytest.approx((24 * ei / L**3 + p.rack_kz, p.rack_cz), rel=1e-12)
    assert _entries(t, dw) == pytest.approx(
        (8 * ei / L + p.rack_kx * e * e + p.rack_kz * arm,
         p.rack_cx * e * e + p.rack_cz * arm), rel=1e-12)
    assert _entries(t, u, dw) == pytest.approx((p.rack_kx * e, p.rack_cx * e), rel=1e-12)
    assert _entries(t, u, t.sleeper_dof(s, 3)) == pytest.approx((-p.rack_kx, -p.rack_cx))
    assert _entries(t, w, t.sleeper_dof(s, 0)) == pytest.approx(
        (-p.rack_kz / 2, -p.rack_cz / 2), rel=1e-12)
    assert t.mass[u] == pytest.approx(p.rack_mass * L, rel=1e-12)
    assert t.mass[w] == pytest.approx(p.rack_mass * L, rel=1e-12)
    assert t.mass[dw] == pytest.approx(p.rack_mass * L**3 / 39, rel=1e-12)
    # a segment's end node: half an element, its own fastener; no coupling across the joint
    end, nxt = t.rack_dof(b, p.segment_bays, 0), t.rack_dof(b + 1, 0, 0)
    assert _entries(t, end) == pytest.approx((ea / L + p.rack_kx, p.rack_cx), rel=1e-12)
    assert t.mass[end] == pytest.approx(p.rack_mass * L / 2, rel=1e-12)
    assert _entries(t, end, nxt) == (0.0, 0.0)


def test_default_parameters_are_zhais_in_si_units():
    """The default case's track is Zhai, Wang & Lin (2004), table 1 (as the case file quotes it
    per key): each parameter the assembly reads carries the published value in SI units, so a
    key mapped to the wrong field, a unit slip or a value lost on the way (the ballast shear
    damping set to 0 passed every dynamic test) fails here."""
    zhai = {"pad_k": 65e6, "pad_c": 75e3, "half_sleeper_mass": 125.5, "ballast_mass": 531.4,
            "ballast_k": 137.75e6, "ballast_c": 58.8e3, "shear_k": 78.4e6, "shear_c": 80e3,
            "subgrade_k": 77.5e6, "subgrade_c": 31.15e3}
    assert {k: getattr(P0, k) for k in zhai} == pytest.approx(zhai, rel=1e-12)
