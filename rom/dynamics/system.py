"""The coupled vehicle-track-mesh system: matrices, state layout and the array kernel.

Equations of motion (docs/theory/dynamics.md)::

    M q'' = F_0 - K q - C q' + G f(q, q', F_c, t)        (mechanical DOFs q, n of them)
    tau F_c' = F_ss(q, q', t) - F_c                        (16 creep-force states,
    rackdyn.rom.contact.wheel_rail)

* q: 42 rigid-body DOFs (rackdyn.rom.vehicle.bodies: car body, 2 bogies, 4 wheelsets, 6 each), one
rotation
  per pinion, 32 track DOFs (rackdyn.rom.track.lumped: rail/sleeper/ballast vertical and rail
  lateral
  under each of the 8 wheels). M is diagonal (body coordinates at the centres of gravity).
* K, C: suspension, track and the traction controller (rackdyn.rom.vehicle.traction; with
  adhesion-only traction the wheel drives' speed controller, rackdyn.rom.vehicle.drive, whose
  K and C are not symmetric) -- all linear.
* F_0: gravity on the grade, the drive's feed-forward torques (+T_ff on each pinion, -T_ff on
  its bogie), the driven wheelsets' torques of a mixed drive (+T_w on the wheelset spin, -T_w
  on its bogie; rackdyn.rom.vehicle.drive) and the running resistance (-W/4 on each wheelset).
* f: the nonlinear element forces -- Hertz normal forces N, flange forces, spin moments M_z,
  mesh forces F_m -- and the relaxed creep forces F_c, mapped to generalised forces by the
  constant matrix G (columns = transposed contact/mesh kinematics: virtual work).

Kinematic channels
------------------
Every nonlinear force is a function of a few *channels*, linear in (q, q') plus a time-dependent
offset (irregularity, rack position): qc = [q, q'] B + offset(t). Per wheel (8): the normal
compression, the lateral offset against the rail, the three creepages; per pinion: the
transmission error, its rate and the rack position (formulas in rackdyn.rom.contact.wheel_rail and
rackdyn.rom.contact.mesh_force). B depends on the speed (creepages are slip velocities / v).

Batched compiled kernel
-----------------------
:class:`BatchKernel` evaluates the right-hand side for a batch of operating points (leading
case axis) of the same case through rackdyn.rom.dynamics.compiled: the channels and the
generalised forces as sparse products (B, Z and the output rows in compressed-column form,
built once here), the contact laws of rackdyn.rom.contact between them. The same kernel serves
the time loop (rackdyn.rom.dynamics.integrator), the static equilibrium
(rackdyn.rom.dynamics.equilibrium) and the linearisation (rackdyn.rom.dynamics.modal), so the
three see identical physics. All state lives in one row per case (see :class:`Layout`):
``[q | q' | F_c | N, F_fl, M_z, F_m, k_m | q'', F_c' | qc]``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.rom.contact.mesh_force import mesh_damping
from rackdyn.rom.contact.wheel_rail import WheelRailParameters, wheel_rail_parameters
from rackdyn.rom.dynamics.channels import Channel, channel
from rackdyn.rom.track.lumped import SIDES, TrackModel, build_track
from rackdyn.rom.vehicle.bodies import BOGIES, CAR, WHEELSETS, VehicleModel, build_vehicle
from rackdyn.rom.vehicle.drive import check_adhesion, wheel_drive_torques, wheel_speed_gains
from rackdyn.rom.vehicle.traction import (
    TractionController,
    running_resistance,
    traction_controller,
)

__all__ = ["BatchKernel", "CoupledSystem", "Layout", "build_system"]

N_WHEELS = 8
N_CREEP = 2 * N_WHEELS
WHEEL_SIDE = np.tile([1.0, -1.0], 4)
"""+1 for left wheels, -1 for right wheels (wheel w = 2 (j-1) + side)."""


@dataclass(frozen=True)
class Layout:
    """Positions in the per-case state row and in the channel vector (build with ``of``).

    Row: X q, V q', FC creep states (wheel-major, (F_x, F_y) per wheel), then the algebraic
    forces NF (Hertz), FL (flange), MZ (spin moment), FM (mesh force), KM (mesh stiffness),
    then the derivatives A q'' and DFC F_c', then QC the channels. V and FC are adjacent
    (Y = [q', F_c], the states advanced with the velocity formula), and so are A and DFC.
    Channels (within QC): HZ compression, LAT lateral offset, CR creepages (wheel-major, 3 per
    wheel), MD transmission error, MR its rate, MX pinion rack position.
    Excitation vector e (length ne): z_irr (8), y_irr (8), z_rack (P), dz_rack/dt (P),
    x_ref (P).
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
    def of(cls, n: int, n_pinions: int, n_lamellae: int = 1, lateral: bool = False) -> Layout:
        """Layout for n mechanical DOFs, n_pinions pinions and n_lamellae meshes per pinion
        (one per lamella; 1: the single mesh, no FJ, EJ, EJR); ``lateral``: the channels KW
        of the rack's lateral offset."""
        sizes = (("X", n), ("V", n), ("FC", N_CREEP), ("NF", N_WHEELS), ("FL", N_WHEELS),
                 ("MZ", N_WHEELS), ("FM", n_pinions), ("KM", n_pinions), ("A", n),
                 ("DFC", N_CREEP))
        n_disc = n_pinions * n_lamellae if n_lamellae > 1 else 0
        n_kw = n_pinions if lateral else 0
        nq = 5 * N_WHEELS + 3 * n_pinions + 2 * n_disc + n_kw
        out, pos = {}, 0
        for name, length in sizes + (("QC", nq), ("FJ", n_disc)):
            out[name] = slice(pos, pos + length)
            pos += length
        pos_q = 0
        for name, length in (("HZ", N_WHEELS), ("LAT", N_WHEELS), ("CR", 3 * N_WHEELS),
                             ("MD", n_pinions), ("MR", n_pinions), ("MX", n_pinions),
                             ("EJ", n_disc), ("EJR", n_disc), ("KW", n_kw)):
            out[name] = slice(pos_q, pos_q + length)
            pos_q += length
        return cls(n=n, n_pinions=n_pinions, size=pos, nq=nq,
                   ne=2 * N_WHEELS + 3 * n_pinions, n_lamellae=int(n_lamellae), n_kw=n_kw,
                   **out)


@dataclass(frozen=True, eq=False)
class CoupledSystem:
    """One operating point (grade, speed) of a case, assembled (SI units throughout).

    Attributes
    ----------
    case : rackdyn.meshes.case.Case
    grade : float
        tan theta [-].
    speed : float
        v [m/s].
    vehicle, track, contact, controller
        The parts (rackdyn.rom.vehicle.bodies, rackdyn.rom.track.lumped,
        rackdyn.rom.contact.wheel_rail,
        rackdyn.rom.vehicle.traction).
    layout : Layout
    dof_names : tuple of str
    mass : numpy.ndarray (n,)
    stiffness, damping : numpy.ndarray (n, n)
        Linear K, C (suspension, track, controller).
    constant_force : numpy.ndarray (n,)
        F_0 [N, N m].
    kinematics : numpy.ndarray (2n, nq)
        B: channels = [q, q'] B + offset.
    force_matrix : numpy.ndarray (layout.A.start, n)
        Z: generalised forces = row[:A.start] Z (includes -K, -C and G).
    excitation_matrix : numpy.ndarray (ne, nq)
        offset = constant_offset + e E.
    constant_offset : numpy.ndarray (nq,)
    mesh_damping : numpy.ndarray (P,)
        c_m [N s/m].
    mesh_k0 : float
        Mean mesh stiffness used for c_m [N/m].
    relaxation_rate : float
        1/tau = v / l [1/s].
    wheel_x : numpy.ndarray (8,)
        Vehicle coordinate of each wheel [m].
    pinion_x : numpy.ndarray (P,)
        Vehicle coordinate of each pinion centre [m].
    output_channels : tuple of rackdyn.rom.dynamics.channels.Channel
        The output channels (variable, coordinates; their flat names are
        :attr:`output_names`), one per column of the output matrix.
    output_matrix : numpy.ndarray (layout.size, n_out)
    output_offset : numpy.ndarray (n_out,)
    """

    case: Case
    grade: float
    speed: float
    vehicle: VehicleModel
    track: TrackModel
    contact: WheelRailParameters
    controller: TractionController
    layout: Layout
    dof_names: tuple[str, ...]
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    constant_force: np.ndarray
    kinematics: np.ndarray
    force_matrix: np.ndarray
    excitation_matrix: np.ndarray
    constant_offset: np.ndarray
    mesh_damping: np.ndarray
    mesh_k0: float
    relaxation_rate: float
    wheel_x: np.ndarray
    pinion_x: np.ndarray
    output_channels: tuple[Channel, ...] = field(default=())
    output_matrix: np.ndarray | None = field(default=None, repr=False)
    output_offset: np.ndarray | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return self.layout.n

    @property
    def output_names(self) -> tuple[str, ...]:
        """Flat names of the output channels (``mesh_force_1_N``, ...; the wide table's
        columns)."""
        return tuple(c.name for c in self.output_channels)

    def dof(self, name: str) -> int:
        """Index of a DOF by name, e.g. "car_body.z", "pinion_1.rotation", "rail_1_left.z"."""
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise ValueError(f"dof {name!r} is not allowed; allowed: {self.dof_names}") from None

    def excitation(self, z_irr, y_irr, z_rack, dz_rack, x_ref) -> np.ndarray:
        """Pack the excitation vector e (last axis) from its parts [m, m, m, m/s, m]."""
        return np.concatenate([z_irr, y_irr, z_rack, dz_rack, x_ref], axis=-1)


def _check_speed_grade(grade: float, speed: float) -> None:
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed={speed!r} m/s is not allowed; allowed: a finite speed > 0 m/s")
    if not (math.isfinite(grade) and 0.0 <= grade <= 0.5):
        raise ValueError(
            f"grade={grade!r} is not allowed; allowed: 0 to 0.5 (tan theta, i.e. 0-500 permille)"
        )


def build_system(case: Case, grade: float, speed: float, mesh_k0: float,
                 lamellae: int = 1) -> CoupledSystem:
    """Assemble the coupled system of a case at one operating point.

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
        SI case.
    grade : float
        tan theta [-] (0.1 for 100 permille).
    speed : float
        v [m/s].
    mesh_k0 : float
        Mean mesh stiffness k_0 [N/m] of the stiffness series/table used (for the mesh
        damping, rackdyn.rom.contact.mesh_force.mesh_damping).
    lamellae : int
        Meshes per pinion: 1 (one mesh with the pinion's stiffness) or the case's
        ``[rack] lamellae`` (one mesh per lamella, rackdyn.rom.contact.lamella_mesh; the
        outputs add ``lamella_mesh_force``).

    Returns
    -------
    CoupledSystem
    """
    _check_speed_grade(float(grade), float(speed))
    check_adhesion(case, float(grade))
    if not (math.isfinite(mesh_k0) and mesh_k0 > 0.0):
        raise ValueError(f"mesh_k0={mesh_k0!r} is not allowed; allowed: a stiffness > 0 N/m")
    veh = build_vehicle(case)
    trk = build_track(case)
    con = wheel_rail_parameters(case, veh.total_mass)
    ctl = traction_controller(case, veh, grade)
    n_p = len(veh.pinions)
    n = veh.n_dof + trk.n_dof
    lamellae = int(lamellae)
    if lamellae != 1 and lamellae != case.rack.lamellae:
        raise ValueError(f"lamellae={lamellae!r} meshes per pinion are not allowed with [rack] "
                         f"lamellae = {case.rack.lamellae}; allowed: 1 or "
                         f"{case.rack.lamellae}")
    lay = Layout.of(n, n_p, lamellae, lateral=case.rack.lateral_tolerance > 0.0)
    names = veh.dof_names + trk.dof_names

    mass = np.concatenate([veh.mass, trk.mass])
    k_mat = np.zeros((n, n))
    c_mat = np.zeros((n, n))
    k_mat[: veh.n_dof, : veh.n_dof] = veh.stiffness
    c_mat[: veh.n_dof, : veh.n_dof] = veh.damping
    k_mat[veh.n_dof :, veh.n_dof :] = trk.stiffness
    c_mat[veh.n_dof :, veh.n_dof :] = trk.damping
    f0 = np.concatenate([veh.gravity_force(grade), trk.gravity_force(grade)])
    resistance = running_resistance(case, veh.total_mass, grade)
    for ws in WHEELSETS:
        f0[veh.dof(ws, "x")] -= resistance / len(WHEELSETS)
    for j, pin in enumerate(veh.pinions):
        d = np.zeros(n)
        d[veh.pinion_dof(j)] = 1.0
        d[veh.dof(pin.bogie, "pitch")] = -1.0
        k_mat += ctl.stiffness * np.outer(d, d)
        c_mat += ctl.damping * np.outer(d, d)
        f0 += ctl.feed_forward_torque * d
    k_w, c_w = wheel_speed_gains(case, veh)  # zero unless the wheels alone pull
    for ws, bogie, torque in wheel_drive_torques(case, veh, grade):  # mixed, adhesion
        f0[veh.dof(ws, "pitch")] += torque
        f0[veh.dof(bogie, "pitch")] -= torque
        for mat, gain in ((k_mat, k_w), (c_mat, c_w)):  # T_w = R (X_ff - k_w x - c_w x')
            mat[veh.dof(ws, "pitch"), veh.dof(CAR, "x")] += veh.wheel_radius * gain
            mat[veh.dof(bogie, "pitch"), veh.dof(CAR, "x")] -= veh.wheel_radius * gain

    disp, vel, e_mat, c0, cols = _channels(veh, con, lay, speed)
    kin = np.vstack([disp.T, vel.T])  # (2n, nq)

    # force matrix Z: rows X, V, FC, NF, FL, MZ, FM, KM of the state row -> n forces
    z_mat = np.zeros((lay.A.start, n))
    z_mat[lay.X] = -k_mat.T
    z_mat[lay.V] = -c_mat.T
    for key, sl in (("FC", lay.FC), ("NF", lay.NF), ("FL", lay.FL), ("MZ", lay.MZ),
                    ("FM", lay.FM)):
        z_mat[sl] = cols[key]

    cm = np.array([
        mesh_damping(case.vehicle.mesh_damping_ratio, mesh_k0, p.inertia,
                     p.pitch_radius * math.cos(p.pressure_angle), veh.body_mass[p.carrier])
        for p in veh.pinions
    ])
    wheel_x = np.repeat(veh.wheelset_x, 2)
    system = CoupledSystem(
        case=case, grade=float(grade), speed=float(speed), vehicle=veh, track=trk,
        contact=con, controller=ctl, layout=lay, dof_names=names, mass=mass,
        stiffness=k_mat, damping=c_mat, constant_force=f0, kinematics=kin,
        force_matrix=z_mat, excitation_matrix=e_mat, constant_offset=c0, mesh_damping=cm,
        mesh_k0=float(mesh_k0), relaxation_rate=float(speed) / con.relaxation_length,
        wheel_x=wheel_x, pinion_x=np.array([p.x for p in veh.pinions]),
    )
    o_channels, o_mat, o_off = _outputs(system)
    return dataclasses.replace(system, output_channels=o_channels, output_matrix=o_mat,
                               output_offset=o_off)


def _channels(veh: VehicleModel, con: WheelRailParameters, lay: Layout, speed: float):
    """Channel rows (displacement and velocity), excitation matrix, constants, force columns."""
    n, n_p, nq = lay.n, lay.n_pinions, lay.nq
    disp = np.zeros((nq, n))
    vel = np.zeros((nq, n))
    e_mat = np.zeros((lay.ne, nq))
    c0 = np.zeros(nq)
    cols = {
        "FC": np.zeros((N_CREEP, n)), "NF": np.zeros((N_WHEELS, n)),
        "FL": np.zeros((N_WHEELS, n)), "MZ": np.zeros((N_WHEELS, n)),
        "FM": np.zeros((n_p, n)),
    }
    r, b, lam = con.radius, con.half_contact_distance, con.conicity
    cot_flange = 1.0 / math.tan(con.flange_angle)
    for w in range(N_WHEELS):
        ws, s = WHEELSETS[w // 2], WHEEL_SIDE[w]
        x, y, z = veh.dof(ws, "x"), veh.dof(ws, "y"), veh.dof(ws, "z")
        roll, spin, yaw = veh.dof(ws, "roll"), veh.dof(ws, "pitch"), veh.dof(ws, "yaw")
        rz = veh.n_dof + TrackModel.local(w, "rail.z")
        ry = veh.n_dof + TrackModel.local(w, "rail.y")
        hz, lat = lay.HZ.start + w, lay.LAT.start + w
        cx, cy, csp = (lay.CR.start + 3 * w + i for i in range(3))
        # lateral offset against the rail: y_rel = y_w + R phi_w - y_r - y_irr
        disp[lat, [y, roll, ry]] = (1.0, r, -1.0)
        e_mat[N_WHEELS + w, lat] = -1.0
        # compression: z_r + z_irr - (z_w + s b phi_w - s lam y_rel)
        disp[hz, rz] += 1.0
        disp[hz, z] -= 1.0
        disp[hz, roll] -= s * b
        disp[hz] += s * lam * disp[lat]
        e_mat[w, hz] = 1.0
        e_mat[N_WHEELS + w, hz] = -s * lam
        # creepages
        vel[cx, [x, spin, yaw]] = (1.0 / speed, -r / speed, -s * b / speed)
        disp[cx] = -s * lam / r * disp[lat]
        e_mat[N_WHEELS + w, cx] = s * lam / r
        vel[cy, [y, roll]] = (1.0 / speed, r / speed)
        disp[cy, yaw] = -1.0
        vel[csp, yaw] = 1.0 / speed
        c0[csp] = -s * lam / r
        # generalised-force columns (virtual work; creep: contact-point velocity jacobian)
        cols["FC"][2 * w, [x, spin, yaw]] = (1.0, -r, -s * b)
        cols["FC"][2 * w + 1, [y, roll, ry]] = (1.0, r, -1.0)
        cols["NF"][w] = -disp[hz]
        # flange: lateral -F_fl on the wheel, and its vertical component s F_fl cot(delta_f)
        # lifting the wheel at the contact point (pressing the rail down)
        cols["FL"][w] = -disp[lat] - s * cot_flange * disp[hz]
        cols["MZ"][w, yaw] = 1.0
    for j, pin in enumerate(veh.pinions):
        rows = np.zeros((3, n))
        rows[:, : veh.n_dof] = veh.body_point_rows(pin.carrier, (pin.x, 0.0, pin.centre_height))
        ca, sa = math.cos(pin.pressure_angle), math.sin(pin.pressure_angle)
        md, mr, mx = lay.MD.start + j, lay.MR.start + j, lay.MX.start + j
        row = -ca * rows[0] - sa * rows[2]
        row[veh.pinion_dof(j)] += pin.pitch_radius * ca
        disp[md] = row
        vel[mr] = row
        disp[mx] = rows[0]
        e_mat[2 * N_WHEELS + j, md] = sa
        e_mat[2 * N_WHEELS + n_p + j, mr] = sa
        e_mat[2 * N_WHEELS + 2 * n_p + j, mx] = 1.0
        cols["FM"][j] = -row
        if lay.n_kw:  # the rack's offset (added to the offsets) less the pinion's, at the rack
            at = veh.body_point_rows(pin.carrier, (pin.x, 0.0, pin.centre_height
                                                   - pin.pitch_radius))
            disp[lay.KW.start + j, : veh.n_dof] = -at[1]
    return disp, vel, e_mat, c0, cols


# ----------------------------------------------------------------------------- outputs


def _outputs(sys: CoupledSystem) -> tuple[tuple[Channel, ...], np.ndarray, np.ndarray]:
    """Output channels as rows on the state row (+ a constant).

    Each ``add(variable, coords, row)`` records one channel of a variable of
    rackdyn.rom.dynamics.channels.VARIABLES (where its dimensions and unit are written).
    """
    lay, veh, con = sys.layout, sys.vehicle, sys.contact
    chans, rows, const = [], [], []

    def add(variable, coords, row, c=0.0):
        chans.append(channel(variable, *coords))
        rows.append(row)
        const.append(c)

    def unit(index):
        row = np.zeros(lay.size)
        row[index] = 1.0
        return row

    for j, pin in enumerate(veh.pinions):
        i = (j + 1,)
        ca = math.cos(pin.pressure_angle)
        add("mesh_force", i, unit(lay.FM.start + j))
        for m in range(lay.n_lamellae if lay.FJ.stop > lay.FJ.start else 0):
            add("lamella_mesh_force", (j + 1, m + 1),
                unit(lay.FJ.start + j * lay.n_lamellae + m))
        add("mesh_tangential_force", i, ca * unit(lay.FM.start + j))
        add("mesh_stiffness", i, unit(lay.KM.start + j))
        add("transmission_error", i, unit(lay.QC.start + lay.MD.start + j))
        add("pinion_rack_position", i, unit(lay.QC.start + lay.MX.start + j))
        add("pinion_angular_acceleration", i, unit(lay.A.start + veh.pinion_dof(j)))
        torque = np.zeros(lay.size)
        for sl in (lay.X, lay.V):
            gain = sys.controller.stiffness if sl is lay.X else sys.controller.damping
            torque[sl.start + veh.pinion_dof(j)] -= gain
            torque[sl.start + veh.dof(pin.bogie, "pitch")] += gain
        add("pinion_torque", i, torque, sys.controller.feed_forward_torque)
    for w in range(N_WHEELS):
        at = (w // 2 + 1, SIDES[w % 2])
        s = WHEEL_SIDE[w]
        # total vertical contact force P: tread (Hertz) plus the flange's vertical component
        cot_flange = 1.0 / math.tan(con.flange_angle)
        add("wheel_vertical_force", at,
            unit(lay.NF.start + w) + s * cot_flange * unit(lay.FL.start + w))
        add("tread_normal_force", at, unit(lay.NF.start + w))
        # force of the wheel on the rail, +y (left): -(F_c,y - s lambda N - F_fl)
        lateral = (-unit(lay.FC.start + 2 * w + 1) + s * con.conicity * unit(lay.NF.start + w)
                   + unit(lay.FL.start + w))
        add("wheel_lateral_force", at, lateral)
        add("flange_force", at, unit(lay.FL.start + w))
        add("wheel_rail_lateral_displacement", at, unit(lay.QC.start + lay.LAT.start + w))
        add("wheel_longitudinal_force", at, unit(lay.FC.start + 2 * w))
    for j in range(4):
        row = 0.5 * (unit(lay.QC.start + lay.LAT.start + 2 * j)
                     + unit(lay.QC.start + lay.LAT.start + 2 * j + 1))
        add("wheelset_lateral_displacement", (j + 1,), row)
    # ride accelerations on the car-body floor (case vehicle.floor_height above top of rail)
    lc, floor = veh.bogie_centre_half_distance, sys.case.vehicle.floor_height
    for pos, xp in (("front", lc), ("centre", 0.0), ("rear", -lc)):
        acc = veh.body_point_rows(CAR, (xp, 0.0, floor))
        for k, direction in ((2, "vertical"), (1, "lateral"), (0, "longitudinal")):
            row = np.zeros(lay.size)
            row[lay.A.start : lay.A.start + veh.n_dof] = acc[k]
            add("car_body_acceleration", (direction, pos), row)
    for i, bogie in enumerate(BOGIES):
        for direction, dof in (("vertical", "z"), ("lateral", "y")):
            add(f"bogie_acceleration_{direction}", (i + 1,),
                unit(lay.A.start + veh.dof(bogie, dof)))
    add("speed_deviation", (), unit(lay.V.start + veh.dof(CAR, "x")))
    return tuple(chans), np.array(rows).T, np.array(const)


# ----------------------------------------------------------------------------- kernel


def _sparse_columns(dense_stack: np.ndarray):
    """Compressed columns of a stack of matrices (batch, rows, cols) with one shared pattern.

    Returns (ptr (cols + 1,), idx (nnz,), val (batch, nnz)): column c has the rows
    idx[ptr[c]:ptr[c + 1]] and, for batch row b, the values val[b, ptr[c]:ptr[c + 1]].
    """
    mats = np.asarray(dense_stack, float)
    pattern = np.any(mats != 0.0, axis=0)  # (rows, cols)
    rows, cols = np.nonzero(pattern.T)  # column-major order: (col, row) pairs
    ptr = np.zeros(pattern.shape[1] + 1, np.int64)
    np.add.at(ptr, rows + 1, 1)
    ptr = np.cumsum(ptr)
    idx = cols.astype(np.int64)
    val = np.ascontiguousarray(mats[:, idx, rows])
    return ptr, idx, val


def _column_of(ptr: np.ndarray) -> np.ndarray:
    """Column index of every entry of a compressed-column pointer array."""
    return np.repeat(np.arange(ptr.size - 1), np.diff(ptr))


def _wheel_parameter(system: CoupledSystem, name: str) -> float:
    """One entry of the compiled kernel's contact parameter vector (SI)."""
    con = system.contact
    if name == "relaxation_rate":
        return system.relaxation_rate
    if name in ("f11", "f22", "f23", "f33"):
        return getattr(con.creep, name)
    return getattr(con, name)


def _layout_vector(lay: Layout) -> np.ndarray:
    from rackdyn.rom.dynamics.compiled import LAYOUT_FIELDS

    out = []
    for name in LAYOUT_FIELDS:
        value = getattr(lay, name)
        out.append(value.start if isinstance(value, slice) else value)
    return np.array(out, np.int64)


class BatchKernel:
    """Right-hand side of a batch of operating points of one case (compiled, sparse).

    Parameters
    ----------
    systems : sequence of CoupledSystem
        Same case and layout; grade and speed may differ.
    stiffness : rackdyn.rom.contact.mesh_force.LoopTable or periodic stiffness
        k(x) [N/m] of the pinion's rack position (a FourierSeries or StiffnessTable is
        tabulated with rackdyn.rom.contact.mesh_force.tabulate_stiffness).

    Notes
    -----
    :meth:`evaluate` reads q, q', F_c from ``state`` (shape (batch, layout.size)) and the
    channel offsets (batch, nq), and writes the algebraic forces, q'' and F_c' (and the
    channels) into ``state`` in place, through rackdyn.rom.dynamics.compiled.evaluate_batch
    (the function the time loop runs). The dense NumPy form of the same products, the test
    reference of the sparse ones, is rackdyn.rom.dynamics._reference.DenseKernel.
    """

    def __init__(self, systems, stiffness):
        from rackdyn.rom.contact.mesh_force import LoopTable, tabulate_stiffness

        systems = list(systems)
        if not systems:
            raise ValueError("systems is empty; allowed: at least one CoupledSystem")
        s0 = systems[0]
        lay = s0.layout
        for s in systems[1:]:
            if s.layout != lay or s.case is not s0.case:
                raise ValueError("systems must share one case and layout (batch of one case)")
        if not isinstance(stiffness, LoopTable):
            stiffness = tabulate_stiffness(stiffness)
        if not isinstance(stiffness, LoopTable):
            raise ValueError(
                f"stiffness={stiffness!r} is not allowed; allowed: a periodic stiffness "
                "(FourierSeries, StiffnessTable, LoopTable) for the compiled time loop"
            )
        n_tab = stiffness.values.shape[0] if stiffness.values.ndim == 2 else 1
        if n_tab not in (1, lay.n_lamellae):  # 1: the pinion's total (e.g. a linearisation)
            raise ValueError(f"stiffness has {n_tab} lamella tables for {lay.n_lamellae} "
                             "meshes per pinion; allowed: 1 or one per lamella")
        self.systems = systems
        self.layout = lay
        self.batch = len(systems)
        self.stiffness = stiffness
        self.kinematics = np.stack([s.kinematics for s in systems])
        self.force_matrix = np.stack([s.force_matrix for s in systems])
        self.constant_force = np.ascontiguousarray(np.stack([s.constant_force for s in systems]))
        self.inv_mass = 1.0 / s0.mass
        self.output_matrix = np.stack([s.output_matrix for s in systems])
        self.output_offset = np.ascontiguousarray(np.stack([s.output_offset for s in systems]))
        self.excitation_matrix = np.stack([s.excitation_matrix for s in systems])
        self.constant_offset = np.stack([s.constant_offset for s in systems])
        self.ex = _sparse_columns(self.excitation_matrix)  # offsets over e
        self.li = _layout_vector(lay)
        self.ch = _sparse_columns(self.kinematics)  # channels over [q, q']
        # forces: -K, -C on their shared pattern (q_j, q'_j) and the nonlinear columns
        fm = self.force_matrix
        n = lay.n
        nonlinear = _sparse_columns(fm[:, lay.FC.start :, :])
        self.fz = (nonlinear[0], nonlinear[1] + lay.FC.start, nonlinear[2])
        lin = _sparse_columns(np.abs(fm[:, :n, :]) + np.abs(fm[:, n : 2 * n, :]))  # union
        self.fl = (lin[0], lin[1], np.ascontiguousarray(np.stack(
            [fm[:, lin[1], _column_of(lin[0])], fm[:, n + lin[1], _column_of(lin[0])]],
            axis=-1)))
        self.out = _sparse_columns(self.output_matrix)  # outputs over the whole row
        from rackdyn.rom.dynamics.compiled import WHEEL_PARAMETERS

        self.wheel_parameters = np.array([
            [_wheel_parameter(s, name) for name in WHEEL_PARAMETERS] for s in systems
        ])
        self.mesh_damping = np.ascontiguousarray(np.stack([s.mesh_damping for s in systems]))
        self.side = np.ascontiguousarray(WHEEL_SIDE)
        self._vehicle = None

    def vehicle(self):
        """The vehicle's linear part for the compiled loops
        (rackdyn.rom.dynamics.compiled.Vehicle)."""
        from rackdyn.rom.dynamics.compiled import Vehicle

        if self._vehicle is None:
            self._vehicle = Vehicle(self.li, *self.ch, *self.fl, *self.fz, self.constant_force,
                                    self.inv_mass)
        return self._vehicle

    def contact(self):
        """The contact laws' parameters (rackdyn.rom.dynamics.compiled.Contact)."""
        from rackdyn.rom.dynamics.compiled import Contact

        return Contact(self.wheel_parameters, self.mesh_damping, self.side)

    def mesh(self):
        """The mesh stiffness table (rackdyn.rom.dynamics.compiled.MeshTable)."""
        from rackdyn.rom.dynamics.compiled import MeshTable

        k = self.stiffness
        values = k.values if k.values.ndim == 2 else k.values[None, :]
        share = getattr(k, "damping_share", None)
        share = np.ones(1) if share is None else np.ascontiguousarray(share, float)
        rack = self.systems[0].case.rack
        widths = (np.asarray(rack.lamella_thickness, float) if values.shape[0] > 1 else
                  np.array([sum(rack.lamella_thickness) / rack.lamellae]))
        return MeshTable(float(k.period), float(k.step), values, share, widths,
                         float(rack.pinion_face_overhang))

    def record(self, hist):
        """The output rows with the record ``hist`` (batch, n_out, records)
        (rackdyn.rom.dynamics.compiled.Record)."""
        from rackdyn.rom.dynamics.compiled import Record

        return Record(hist, *self.out, self.output_offset)

    def offsets(self, excitation) -> np.ndarray:
        """Channel offsets (..., batch, nq) from excitation vectors (..., batch, ne)."""
        e = np.asarray(excitation, float)
        return self.constant_offset + np.einsum("...bi,biq->...bq", e, self.excitation_matrix)

    def _check(self, state: np.ndarray, offset) -> np.ndarray:
        if state.shape != (self.batch, self.layout.size) or state.dtype != np.float64:
            raise ValueError(
                f"state has shape {state.shape}; allowed: float ({self.batch}, "
                f"{self.layout.size})"
            )
        return np.ascontiguousarray(np.broadcast_to(offset, (self.batch, self.layout.nq)),
                                    dtype=float)

    def evaluate(self, state: np.ndarray, offset: np.ndarray) -> None:
        """Fill the forces, q'' and F_c' of ``state`` (batch, size) in place.

        Parameters
        ----------
        state : numpy.ndarray, shape (batch, layout.size)
            Rows with q [m, rad], q' [m/s, rad/s] and F_c [N] set (C-contiguous).
        offset : numpy.ndarray, shape (batch, nq)
            Channel offsets at this time (:meth:`offsets`).
        """
        from rackdyn.rom.dynamics.compiled import evaluate_batch

        off = self._check(state, offset)
        evaluate_batch(state, off, self.vehicle(), self.contact(), self.mesh())

    def outputs(self, state: np.ndarray, out: np.ndarray) -> None:
        """Write the output channels of ``state`` (batch, size) into out (batch, n_out)."""
        from rackdyn.rom.dynamics.compiled import outputs_batch

        outputs_batch(state, out, self.record(out[:, :, None]))
