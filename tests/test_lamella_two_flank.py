"""Both flanks on every pinion disc of a staggered rack (rackdyn.rom.dynamics.compiled.
row_lamellae): each disc's working and reverse flank with the backlash and the hub's lift, the
reverse flank's stiffness from the mirror-image lamella (rackdyn.rom.contact.lamella_mesh.
mirror_lamellae), against the plain two-flank formula written out and the hand statics of a
climb braked harder than gravity decelerates it."""

import math

import numpy as np
import pytest
from quiet_calls import quiet
from rackdyn.fem.lamellae import lamella_curves
from rackdyn.meshes.case import default_case, load_case
from rackdyn.meshes.rack_systems import lamella_offsets
from rackdyn.rom.analysis.flank_contact import flank_contacts
from rackdyn.rom.contact.lamella_mesh import lamella_stiffness, mirror_lamellae
from rackdyn.rom.dynamics.compiled import row_lamellae
from rackdyn.rom.dynamics.kernel import BatchKernel
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.dynamics.system import build_system
from rackdyn.rom.stiffness.lamellae import lamella_series
from rackdyn.rom.vehicle.drive import drive_statics

ABT2 = (load_case("examples/abt_two_lamellae.toml").replace("track", model="lumped")
        .replace("operation", lumped_time_step=1e-4, output_precision="double"))
ABT3 = ABT2.replace_sections({"rack": {"lamellae": 3, "lamella_thickness": (0.02,) * 3,
                                       "lamella_stagger": 1.0 / 3.0},
                              "gear": {"face_width": 0.06}})


def _stiffness(case):
    return lamella_stiffness(lamella_series(quiet(lamella_curves, case, "analytical"), case),
                             case)


def test_mirror_lamellae_of_the_rack_systems():
    """Lamella l's teeth at o_l = l p / J mirrored stand at -o_l = (J - l) p / J (mod p): Abt-2
    each disc its own mirror, Abt-3 lamellae 1 and 2 swapped; the single bar itself; a
    lamella of another thickness is no mirror."""
    assert mirror_lamellae(default_case()).tolist() == [0]
    assert mirror_lamellae(ABT2).tolist() == [0, 1]
    assert mirror_lamellae(ABT3).tolist() == [0, 2, 1]
    p = math.pi * ABT3.gear.module
    o = lamella_offsets(ABT3)
    assert (o[1] + o[2]) == pytest.approx(p, rel=1e-12)  # the mirror relation by hand
    uneven = ABT3.replace_sections({"rack": {"lamella_thickness": (0.02, 0.015, 0.025)}})
    assert mirror_lamellae(uneven) is None


def test_no_mirror_lamella_is_refused_with_the_fields_named():
    uneven = ABT3.replace_sections({"rack": {"lamella_thickness": (0.02, 0.025, 0.015)}})
    k = _stiffness(uneven)
    sys = build_system(uneven, 0.1, 8.0, k.k0, 3)
    with pytest.raises(ValueError, match="lamella_stagger_pitch.*lamella_thickness_mm"):
        BatchKernel([sys], k)
    # with the reverse flank out of reach the one-sided discs run
    BatchKernel([build_system(uneven, 0.1, 8.0, k.k0, 3, backlash=math.inf)], k)


def test_each_disc_carries_both_flanks_as_the_plain_law():
    """Abt-3: the pinion's channels set by hand (transmission error delta, rate, lift dz and its
    rate, each disc's rack error e_l), the compiled discs against the two-flank law written
    out: F_w,l = max(k_l (delta + e_l) + c_l (delta' + e_l'), 0) for delta + e_l > 0,
    F_r,l = max(k_r,l d_r + c_l d_r', 0) for d_r = -(delta + e_l) - 2 sin(alpha) dz - b_n > 0,
    k_r,l = k_l'(-x) with l' the mirror lamella, c_l = w_l c_m; FM, FR, KM the sums. The
    stiffness from the series themselves (the loop reads a table of 65536 points a period:
    measured up to 1.2e-7 relative)."""
    k = _stiffness(ABT3)
    sys = build_system(ABT3, 0.1, 8.0, k.k0, 3)
    kern = BatchKernel([sys], k)
    lay, mesh, con = kern.layout, kern.mesh(), kern.contact()
    sa, bn, cm = con.sa[0], con.bn[0, 0], con.cm[0, 0]
    share = mesh.damping_share
    qc = lay.QC.start
    rng = np.random.default_rng(7)
    cases = [(0.0317, 2e-5, 1e-3, 1e-4, 2e-4), (0.2113, -bn - 3e-5, -2e-3, -4e-6, 1e-3),
             (0.4471, -bn - 1e-5, 5e-3, 2e-6, -1e-3), (0.0905, -2e-6, 0.0, 0.0, 0.0)]
    reverse_seen = 0
    for x, d, r, dz, dzr in cases:
        e, er = rng.normal(0.0, 3e-6, 3), rng.normal(0.0, 1e-4, 3)
        row = np.zeros(lay.size)
        row[qc + lay.MX.start] = x
        row[qc + lay.MD.start] = d
        row[qc + lay.MR.start] = r
        row[qc + lay.LZ.start] = dz
        row[qc + lay.LZR.start] = dzr
        row[qc + lay.EJ.start : qc + lay.EJ.start + 3] = e
        row[qc + lay.EJR.start : qc + lay.EJR.start + 3] = er
        row_lamellae(row, kern.li, 0, cm, bn, sa, mesh)
        kw = k.effective(np.array([x]))[:, 0]
        kr = k.effective(np.array([-x]))[:, 0]
        fw_hand, fr_hand = np.zeros(3), np.zeros(3)
        for m, mirror in enumerate((0, 2, 1)):
            c = cm * share[m]
            dw, dwr = d + e[m], r + er[m]
            if dw > 0.0:
                fw_hand[m] = max(kw[m] * dw + c * dwr, 0.0)
            dr = -dw - 2.0 * sa * dz - bn
            drr = -dwr - 2.0 * sa * dzr
            if dr > 0.0:
                fr_hand[m] = max(kr[mirror] * dr + c * drr, 0.0)
        reverse_seen += int(np.count_nonzero(fr_hand))
        fj = row[lay.FJ.start : lay.FJ.start + 3]
        np.testing.assert_allclose(fj, fw_hand, rtol=5e-7, atol=1e-9)  # measured 1.2e-7
        assert row[lay.FM.start] == pytest.approx(fw_hand.sum(), rel=5e-7)
        assert row[lay.FR.start] == pytest.approx(fr_hand.sum(), rel=5e-7)  # 6.5e-8
        assert row[lay.KM.start] == pytest.approx(kw.sum(), rel=2.5e-7)  # 5.0e-8
    assert reverse_seen >= 4  # the reverse flank was struck in the cases that reach it


def test_braking_a_climb_harder_than_gravity_loads_every_discs_reverse_flank():
    """Abt-2, a climbing emergency stop at 1.5 m/s^2 on 50 permille (gravity alone decelerates
    by 0.49 m/s^2): every disc's working flank separates and the pinion's discs carry the hand
    statics' |F_t| on their reverse flanks at full deceleration (drive_statics, a_x = -1.5),
    as the single mesh does (tests/test_descent_loop.py)."""
    case = ABT2.replace("braking", mode="climb", event="emergency_stop",
                        stop_set_by="deceleration", hold_time=0.5)
    k = _stiffness(case)
    res = quiet(simulate, case, k, 0.05, 25 / 3.6, progress=False, irregularity=False,
                 output_every=1)
    h = res.to_dataframe()
    hand = drive_statics(case, 0.05, direction=1, acceleration=-1.5)
    assert hand.pinion_tangential_force < 0.0
    t = h.time_s.to_numpy()
    full = (t > case.braking.event_time + 2.0) & (t < case.braking.event_time + 3.0)
    for j in (1, 2):
        fc = flank_contacts(h[f"mesh_force_{j}_N"].to_numpy(),
                            h[f"reverse_flank_force_{j}_N"].to_numpy())
        assert fc.separations >= 1 and fc.reverse_strikes >= 1
        for m in (1, 2):
            assert h[f"lamella_mesh_force_{j}_{m}_N"][full].max() == 0.0
        assert -h[f"mesh_tangential_force_{j}_N"][full].mean() == pytest.approx(
            -hand.pinion_tangential_force, rel=1e-2)
