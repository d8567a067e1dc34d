"""The layout of a coupled system's state row and channel vector (rackdyn.rom.dynamics.system).

One row per operating point holds the mechanical state, the contact states, the algebraic
forces, the derivatives and the channels; :class:`Layout` names the slices. The constants here
(wheel count, the reference motion's signals, the feed-forward entries) fix the row's parts
that do not depend on the vehicle. A module of its own so that the kernel
(rackdyn.rom.dynamics.kernel) and the static equilibrium (rackdyn.rom.dynamics.equilibrium)
read the layout without importing the system's builder (which calls the equilibrium).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["N_CREEP", "N_FEED_FORWARD", "N_WHEELS", "TR_SIGNALS", "WHEEL_SIDE", "Layout"]

N_WHEELS = 8
N_CREEP = 2 * N_WHEELS
WHEEL_SIDE = np.tile([1.0, -1.0], 4)
"""+1 for left wheels, -1 for right wheels (wheel w = 2 (j-1) + side)."""

TR_SIGNALS = ("acceleration", "speed", "position", "resistance_direction", "creep_slip_factor",
              "creep_geometric_factor", "relaxation_factor", "feed_forward_switch",
              "pi_switch")
"""The reference motion's signals, channels TR in this order (rackdyn.rom.vehicle.motion):
a_x [m/s^2], v [m/s], s [m], w = v / V [-], f_v [s/m], f_g [-], r_f [-], g_ff, g_pi."""

N_FEED_FORWARD = 3
"""Excitation entries of the feed-forward: g_ff, g_ff w, g_ff a_x (E weighs them by each
actuator's T_g, T_w, T_a into its FF channel)."""


@dataclass(frozen=True)
class Layout:
    """Positions in the per-case state row and in the channel vector (build with ``of``).

    Row: X q, V q', FC creep states (wheel-major, (F_x, F_y) per wheel), then the algebraic
    forces NF (Hertz), FL (flange), MZ (spin moment), FM (working-flank mesh force), KM (mesh
    stiffness), FR (reverse-flank mesh force), TQ (actuator torques), IN (the two inputs
    a_x and w of the reference motion), then the derivatives A q'' and DFC F_c', then QC the
    channels. V and FC are adjacent (Y = [q', F_c], the states advanced with the velocity
    formula), and so are A and DFC.
    Channels (within QC): HZ compression, LAT lateral offset, CR creepages at v0 (wheel-major,
    3 per wheel), MD transmission error, MR its rate, MX pinion rack position, LZ pinion lift
    dz, LZR its rate, PI the actuators' PI torques, FF their feed-forward torques, SV and SG
    the creepages' slip velocities and geometric parts (wheel-major, 3 per wheel; none at
    constant speed), TR the reference motion's signals (:data:`TR_SIGNALS`), then for one mesh
    per lamella (rackdyn.rom.contact.lamella_mesh) EJ and EJR each disc's rack error along the
    line of action and its rate (pinion-major, J per pinion), and KW the rack's lateral offset
    relative to each pinion (rackdyn.rom.track.rack_errors; only with a lateral tolerance).
    After QC: FJ each disc's working-flank force (pinion-major; empty with one mesh per
    pinion, as are EJ and EJR).
    Excitation vector e (length ne): z_irr (8), y_irr (8), z_rack (P), dz_rack/dt (P),
    x_ref (P), then g_ff, g_ff w, g_ff a_x.
    """

    n: int
    n_pinions: int
    X: slice  # noqa: N815 - slices named after the symbols
    V: slice  # noqa: N815
    FC: slice  # noqa: N815
    NF: slice  # noqa: N815
    FL: slice  # noqa: N815
    MZ: slice  # noqa: N815
    FM: slice  # noqa: N815
    KM: slice  # noqa: N815
    A: slice  # noqa: N815
    DFC: slice  # noqa: N815
    QC: slice  # noqa: N815
    HZ: slice  # noqa: N815
    LAT: slice  # noqa: N815
    CR: slice  # noqa: N815
    MD: slice  # noqa: N815
    MR: slice  # noqa: N815
    MX: slice  # noqa: N815
    size: int
    nq: int
    ne: int
    n_actuators: int
    FR: slice  # noqa: N815
    TQ: slice  # noqa: N815
    IN: slice  # noqa: N815
    LZ: slice  # noqa: N815
    LZR: slice  # noqa: N815
    PI: slice  # noqa: N815
    FF: slice  # noqa: N815
    SV: slice  # noqa: N815
    SG: slice  # noqa: N815
    TR: slice  # noqa: N815
    # one mesh per lamella (rackdyn.rom.contact.lamella_mesh; empty with one mesh per pinion):
    # FJ each disc's force (pinion-major, after QC), EJ/EJR (in QC) its rack error and rate
    n_lamellae: int = 1
    FJ: slice = field(default_factory=lambda: slice(0, 0))  # noqa: N815
    EJ: slice = field(default_factory=lambda: slice(0, 0))  # noqa: N815
    EJR: slice = field(default_factory=lambda: slice(0, 0))  # noqa: N815
    # the rack's lateral offset relative to each pinion (rackdyn.rom.track.rack_errors; in
    # QC, only with a lateral tolerance): n_kw = n_pinions or 0
    KW: slice = field(default_factory=lambda: slice(0, 0))  # noqa: N815
    n_kw: int = 0

    @classmethod
    def of(cls, n: int, n_pinions: int, n_actuators: int | None = None,
           variable_speed: bool = False, n_lamellae: int = 1,
           lateral: bool = False) -> Layout:
        """Layout for n mechanical DOFs, n_pinions pinions and n_actuators drive or brake
        torques (default: one per pinion); ``variable_speed`` gives the creepages' slip and
        geometric parts channels of their own (SV, SG; empty otherwise: a steady run does
        not carry them); ``n_lamellae`` meshes per pinion (one per lamella; 1: the single
        mesh, no FJ, EJ, EJR); ``lateral``: the channels KW of the rack's lateral offset."""
        n_a = n_pinions if n_actuators is None else n_actuators
        n_sv = 3 * N_WHEELS if variable_speed else 0
        n_disc = n_pinions * n_lamellae if n_lamellae > 1 else 0
        n_kw = n_pinions if lateral else 0
        sizes = (("X", n), ("V", n), ("FC", N_CREEP), ("NF", N_WHEELS), ("FL", N_WHEELS),
                 ("MZ", N_WHEELS), ("FM", n_pinions), ("KM", n_pinions), ("FR", n_pinions),
                 ("TQ", n_a), ("IN", 2), ("A", n), ("DFC", N_CREEP))
        channels = (("HZ", N_WHEELS), ("LAT", N_WHEELS), ("CR", 3 * N_WHEELS),
                    ("MD", n_pinions), ("MR", n_pinions), ("MX", n_pinions),
                    ("LZ", n_pinions), ("LZR", n_pinions), ("PI", n_a), ("FF", n_a),
                    ("SV", n_sv), ("SG", n_sv), ("TR", len(TR_SIGNALS)),
                    ("EJ", n_disc), ("EJR", n_disc), ("KW", n_kw))
        nq = sum(length for _, length in channels)
        out, pos = {}, 0
        for name, length in sizes + (("QC", nq), ("FJ", n_disc)):
            out[name] = slice(pos, pos + length)
            pos += length
        pos_q = 0
        for name, length in channels:
            out[name] = slice(pos_q, pos_q + length)
            pos_q += length
        return cls(n=n, n_pinions=n_pinions, size=pos, nq=nq, n_actuators=n_a,
                   ne=2 * N_WHEELS + 3 * n_pinions + N_FEED_FORWARD,
                   n_lamellae=int(n_lamellae), n_kw=n_kw, **out)
