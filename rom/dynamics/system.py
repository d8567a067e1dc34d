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
* K, C: suspension (with the drive train's shaft and coupling, rackdyn.rom.vehicle.bodies)
  and track -- linear.
* F_0: gravity on the grade.
* f: the nonlinear element forces -- Hertz normal forces N, flange forces, spin moments M_z,
  the two flanks' mesh forces F_m (working) and F_r (reverse), the drive and brake torques T
  (rackdyn.rom.vehicle.actuators: feed-forward and PI, +T on its DOF, -T on its bogie's pitch)
  and the two inputs of the reference motion (rackdyn.rom.vehicle.motion: d'Alembert's forces
  of its acceleration a_x, the running resistance -W/4 w(t) on each wheelset) -- and the
  relaxed creep forces F_c, mapped to generalised forces by the constant matrix G (columns =
  transposed contact/mesh kinematics: virtual work).

Kinematic channels
------------------
Every nonlinear force is a function of a few *channels*, linear in (q, q') plus a time-dependent
offset (irregularity, rack position, reference motion): qc = [q, q'] B + offset(t). Per wheel
(8): the normal compression, the lateral offset against the rail, the three creepages at the
set speed v0, and for a run whose speed varies their slip-velocity and geometric parts; per
pinion: the transmission error, its rate, the rack position and the pinion centre's vertical
motion relative to the rack pitch line dz and its rate (the reverse flank's compression,
rackdyn.rom.contact.mesh_force); per actuator its PI and feed-forward torques; the reference
motion's signals (:data:`TR_SIGNALS`). Formulas in rackdyn.rom.contact.wheel_rail and
rackdyn.rom.contact.mesh_force.

Creepages at a varying speed: B holds the creepages at the set speed v0 (slip velocities /
|v0| plus the geometric creepages of rolling, which carry the travel direction d), and, for a
run whose speed varies, the slip velocities and the geometric creepages as channels of their
own; the contact law takes xi = xi(v0) + f_v slip + f_g xi_geo with the regularised speed's
factors of rackdyn.rom.vehicle.motion.speed_factors (f_v = f_g = 0 at v0: a steady run is
today's). The spin-lateral coupling f23 of Kalker's law changes sign with the rolling direction
(mirror symmetry of the contact), so a descent takes d f23.

Batched compiled kernel
-----------------------
:class:`BatchKernel` evaluates the right-hand side for a batch of operating points (leading
case axis) of the same case through rackdyn.rom.dynamics.compiled: the channels and the
generalised forces as sparse products (B, Z and the output rows in compressed-column form,
built once here), the contact laws of rackdyn.rom.contact between them. The same kernel serves
the time loop (rackdyn.rom.dynamics.integrator), the static equilibrium
(rackdyn.rom.dynamics.equilibrium) and the linearisation (rackdyn.rom.dynamics.modal), so the
three see identical physics. All state lives in one row per case (see :class:`Layout`):
``[q | q' | F_c | N, F_fl, M_z, F_m, k_m, F_r, T, inputs | q'', F_c' | qc | F_j]`` (F_j
each lamella disc's working-flank force, only with one mesh per lamella).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.contact.mesh_force import mesh_damping, normal_backlash
from rackdyn.rom.contact.wheel_rail import WheelRailParameters, wheel_rail_parameters
from rackdyn.rom.dynamics.channels import Channel, channel
from rackdyn.rom.dynamics.curve import (
    STRAIGHT,
    TrackCurve,
    curve_channel_offsets,
    curve_forces,
)

# the layout and the kernel have modules of their own (the static equilibrium uses them without
# importing this builder, which calls it); their names stay importable from here
from rackdyn.rom.dynamics.kernel import BatchKernel, _sparse_columns  # noqa: F401 (API)
from rackdyn.rom.dynamics.layout import (  # noqa: F401 (API)
    N_CREEP,
    N_FEED_FORWARD,
    N_WHEELS,
    TR_SIGNALS,
    WHEEL_SIDE,
    Layout,
)
from rackdyn.rom.track.lumped import SIDES, TrackModel, build_track
from rackdyn.rom.vehicle.actuators import Actuator, actuators
from rackdyn.rom.vehicle.bodies import BOGIES, CAR, WHEELSETS, VehicleModel, build_vehicle
from rackdyn.rom.vehicle.braking import mode_statics, travel_direction
from rackdyn.rom.vehicle.drive import DriveStatics, check_adhesion
from rackdyn.rom.vehicle.motion import KIND_STEADY, motion_parameters
from rackdyn.rom.vehicle.traction import (
    TractionController,
    running_resistance,
    traction_controller,
)

__all__ = ["BatchKernel", "CoupledSystem", "Layout", "TR_SIGNALS", "build_system"]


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
    direction : int
        d: +1 travelling uphill (a climb), -1 downhill (a descent).
    motion : numpy.ndarray
        The reference motion's parameters (rackdyn.rom.vehicle.motion.MOTION_FIELDS).
    actuators : tuple of rackdyn.rom.vehicle.actuators.Actuator
    statics : rackdyn.rom.vehicle.drive.DriveStatics
        Hand statics of the steady state before any event (the mode at a_x = 0).
    backlash : float
        b_n, the backlash along the line of action [m] (inf: the one-sided mesh).
    reference_lift : numpy.ndarray (P,)
        dz_ref [m]: the pinion centres' rise where the engagement depth is nominal (the
        vehicle standing on level track, the mesh open; rackdyn.rom.dynamics.equilibrium.
        reference_lift); the lift channels dz count from it.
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
    direction: int = 1
    motion: np.ndarray | None = field(default=None, repr=False)
    actuators: tuple[Actuator, ...] = ()
    statics: DriveStatics | None = None
    backlash: float = math.inf
    reference_lift: np.ndarray | None = field(default=None, repr=False)
    curve: TrackCurve = STRAIGHT
    start_terms: tuple | None = field(default=None, repr=False)

    @property
    def variable_speed(self) -> bool:
        """True when the reference speed varies (a stop, coasting, a ramp): the creepages' parts
        are channels of their own."""
        return self.motion is not None and self.motion[0] != KIND_STEADY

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

    def excitation(self, z_irr, y_irr, z_rack, dz_rack, x_ref, feed_forward=(1.0, 1.0, 0.0)
                   ) -> np.ndarray:
        """Pack the excitation vector e (last axis) from its parts [m, m, m, m/s, m] and the
        feed-forward's (g_ff, g_ff w, g_ff a_x) [-, -, m/s^2] (default: on, moving uphill,
        no acceleration)."""
        ff = np.broadcast_to(np.asarray(feed_forward, float),
                             np.shape(x_ref)[:-1] + (N_FEED_FORWARD,))
        return np.concatenate([z_irr, y_irr, z_rack, dz_rack, x_ref, ff], axis=-1)

    def smooth_offset(self, position: float = 0.0, acceleration: float = 0.0,
                      speed: float | None = None) -> np.ndarray:
        """Channel offsets (nq,) on smooth track with the reference at ``position`` [m]
        moving at ``speed`` [m/s, signed; default the set speed in the travel direction; 0
        standing], at a quasi-static along-track acceleration a_x [m/s^2] (the statics of the
        steady state, or of a stop at full deceleration: a_x = -d a), feed-forward and PI on
        (rackdyn.rom.vehicle.motion)."""
        from rackdyn.rom.vehicle.motion import REGULARISING_SPEED, speed_factors

        if acceleration != 0.0 and not self.variable_speed:
            raise ValueError(f"acceleration={acceleration!r} m/s^2 is not allowed for a run of "
                             "constant speed (no d'Alembert forces); allowed: 0, or a system "
                             "of a stop or coasting ([braking] event)")
        lay, n_w, n_p = self.layout, N_WHEELS, self.layout.n_pinions
        v = self.direction * self.speed if speed is None else float(speed)
        w_dir, f_v, f_g, r_f = speed_factors(v, self.speed, REGULARISING_SPEED)
        e = self.excitation(np.zeros(n_w), np.zeros(n_w), np.zeros(n_p), np.zeros(n_p),
                            position + self.pinion_x, (1.0, w_dir, acceleration))
        off = self.constant_offset + e @ self.excitation_matrix
        off[lay.TR] = (acceleration, v, position, w_dir, f_v, f_g, r_f, 1.0, 1.0)
        return off


def _check_speed_grade(grade: float, speed: float) -> None:
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed={speed!r} m/s is not allowed; allowed: a finite speed > 0 m/s")
    if not (math.isfinite(grade) and 0.0 <= grade <= 0.5):
        raise ValueError(
            f"grade={grade!r} is not allowed; allowed: 0 to 0.5 (tan theta, i.e. 0-500 permille)"
        )


def build_system(case: Case, grade: float, speed: float, mesh_k0: float,
                 lamellae: int = 1, *, backlash: float | None = None,
                 lift=None, curve: TrackCurve | None = None, speed_ramp=None,
                 solve_lift: bool = True) -> CoupledSystem:
    """Assemble the coupled system of a case at one operating point.

    The case's ``[braking]`` mode and event set the travel direction, the reference motion
    (rackdyn.rom.vehicle.motion) and where the torques act (rackdyn.rom.vehicle.actuators);
    ``[drive_train]`` the pinions' drive (rackdyn.rom.vehicle.drive_train); ``[gear]
    backlash_mm`` the reverse flank (rackdyn.rom.contact.mesh_force).

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
        SI case.
    grade : float
        tan theta [-] (0.1 for 100 permille).
    speed : float
        Set speed v [m/s] (> 0; the mode gives the direction).
    mesh_k0 : float
        Mean mesh stiffness k_0 [N/m] of the stiffness series/table used (for the mesh
        damping, rackdyn.rom.contact.mesh_force.mesh_damping).
    lamellae : int
        Meshes per pinion: 1 (one mesh with the pinion's stiffness) or the case's
        ``[rack] lamellae`` (one mesh per lamella, rackdyn.rom.contact.lamella_mesh; the
        outputs add ``lamella_mesh_force``).
    backlash : float, optional
        b_n along the line of action [m]; default from ``[gear] backlash_mm``
        (rackdyn.rom.contact.mesh_force.normal_backlash); inf: the one-sided mesh law.
    lift : array_like (P,), optional
        dz_ref [m] (CoupledSystem.reference_lift); default: solved on the lumped track
        (rackdyn.rom.dynamics.equilibrium.reference_lift, cached per case; the flexible
        track's run replaces it with its own, rackdyn.rom.dynamics.simulate).
    solve_lift : bool, default True
        False: without ``lift``, dz_ref = 0 instead of the lumped track's statics, for a system
        whose lift is replaced before it is used (the flexible track's run, which solves its
        own) or whose lift is not read (a count of its output channels): the lumped statics
        cost a Newton solve and the lumped system's assembly, 30 ms of such a command.
    curve : rackdyn.rom.dynamics.curve.TrackCurve, optional
        A constant-radius curve with cant (curvature [1/m], cant [rad]) in the track-following
        frame: its constant forces join F_0 and its creepage and rack-offset terms the
        constant channel offsets (rackdyn.rom.dynamics.curve). None or straight: the
        straight-track system, unchanged.
    speed_ramp : rackdyn.rom.vehicle.motion.SpeedRamp, optional
        A change of the reference speed from ``speed_ramp.start_speed`` to ``speed`` at
        ``speed_ramp.rate`` (rackdyn.rom.vehicle.motion; a case without a ``[braking]`` event).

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
    direction = travel_direction(case)
    statics = mode_statics(case, float(grade))
    ctl = dataclasses.replace(traction_controller(case, veh, grade),
                              tangential_force=statics.pinion_tangential_force,
                              feed_forward_torque=0.0)
    acts = actuators(case, veh, float(grade))
    motion = motion_parameters(case, float(grade), float(speed), speed_ramp)
    n_p = len(veh.pinions)
    n = veh.n_dof + trk.n_dof
    lamellae = int(lamellae)
    if lamellae != 1 and lamellae != case.rack.lamellae:
        raise ValueError(f"lamellae={lamellae!r} meshes per pinion are not allowed with [rack] "
                         f"lamellae = {case.rack.lamellae}; allowed: 1 or "
                         f"{case.rack.lamellae}")
    lay = Layout.of(n, n_p, len(acts), motion[0] != KIND_STEADY, lamellae,
                    lateral=case.rack.lateral_tolerance > 0.0)
    names = veh.dof_names + trk.dof_names
    if backlash is None:
        backlash = normal_backlash(case.gear.backlash, pinion_rack_geometry(case).pressure_angle)

    mass = np.concatenate([veh.mass, trk.mass])
    k_mat = np.zeros((n, n))
    c_mat = np.zeros((n, n))
    k_mat[: veh.n_dof, : veh.n_dof] = veh.stiffness
    c_mat[: veh.n_dof, : veh.n_dof] = veh.damping
    k_mat[veh.n_dof :, veh.n_dof :] = trk.stiffness
    c_mat[veh.n_dof :, veh.n_dof :] = trk.damping
    f0 = np.concatenate([veh.gravity_force(grade), trk.gravity_force(grade)])
    resistance = running_resistance(case, veh.total_mass, grade)
    variable = motion[0] != KIND_STEADY
    disp, vel, e_mat, c0, cols = _channels(veh, con, lay, speed, direction, acts, variable)
    if curve is not None and not curve.straight:  # straight: bit for bit the old system
        f0[: veh.n_dof] += curve_forces(veh, curve, float(speed))
        c0 += curve_channel_offsets(veh, con, lay, curve, direction, variable)
    _input_columns(cols, veh, resistance, variable)
    kin = np.vstack([disp.T, vel.T])  # (2n, nq)

    # force matrix Z: rows X, V, FC, NF, FL, MZ, FM, FR, TQ, IN of the state row -> n forces
    z_mat = np.zeros((lay.A.start, n))
    z_mat[lay.X] = -k_mat.T
    z_mat[lay.V] = -c_mat.T
    for key in ("FC", "NF", "FL", "MZ", "FM", "FR", "TQ", "IN"):
        z_mat[getattr(lay, key)] = cols[key]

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
        direction=direction, motion=motion, actuators=acts, statics=statics,
        backlash=float(backlash), curve=STRAIGHT if curve is None else curve,
    )
    o_channels, o_mat, o_off = _outputs(system)
    system = dataclasses.replace(system, output_channels=o_channels, output_matrix=o_mat,
                                 output_offset=o_off)
    from rackdyn.rom.dynamics.equilibrium import with_reference_lift

    if lift is None:
        lift = _lumped_reference_lift(case) if n_p and solve_lift else np.zeros(n_p)
    return with_reference_lift(system, lift)


@functools.lru_cache(maxsize=16)
def _lumped_reference_lift(case: Case) -> np.ndarray:
    """dz_ref (P,) [m] of a case on the lumped track (independent of grade, speed and mode:
    level track, at rest, no torques; rackdyn.rom.dynamics.equilibrium.reference_lift)."""
    from rackdyn.rom.dynamics.equilibrium import reference_lift

    lumped = case if case.track.model == "lumped" else case.replace("track", model="lumped")
    system = build_system(lumped.replace("braking", mode="climb", event="none"),
                          0.0, 1.0, 1e9, lift=np.zeros(2 * case.vehicle.pinions_per_bogie))
    out = reference_lift(system)
    out.setflags(write=False)
    return out


def _input_columns(cols, veh: VehicleModel, resistance: float, variable: bool) -> None:
    """Generalised-force columns of the reference motion's inputs (rackdyn.rom.vehicle.motion):
    IN[0] = a_x, d'Alembert's forces -m a_x on every body's x, -J a_x / r on the pinions' and
    motors' rotations (their reference angle is s / r), -J_w a_x / R on the wheelsets' spins
    (reference v / R), only for a run whose speed varies (a_x = 0 otherwise: the column would
    cost 13 products a step for nothing; CoupledSystem.smooth_offset's quasi-static a_x needs
    a variable-speed system); IN[1] = w, the running resistance -W w / 4 on each wheelset's x,
    at the axle centre (rackdyn.rom.vehicle.traction.running_resistance)."""
    n = cols["IN"].shape[1]
    for ws in WHEELSETS:
        cols["IN"][1, veh.dof(ws, "x")] = -resistance / len(WHEELSETS)
    if not variable:
        return
    acc = np.zeros(n)
    for b in range(len(veh.body_mass)):
        acc[veh.dof(b, "x")] = -veh.body_mass[b]
    for j, pin in enumerate(veh.pinions):
        for dof in {veh.pinion_dof(j), veh.motor_dof(j)}:
            acc[dof] = -veh.mass[dof] / pin.pitch_radius
    for ws in WHEELSETS:
        acc[veh.dof(ws, "pitch")] = -veh.mass[veh.dof(ws, "pitch")] / veh.wheel_radius
    cols["IN"][0] = acc


def _channels(veh: VehicleModel, con: WheelRailParameters, lay: Layout, speed: float,
              direction: int, acts, variable: bool):
    """Channel rows (displacement and velocity), excitation matrix, constants, force columns.

    ``speed`` the set speed |v0| [m/s], ``direction`` d, ``acts`` the actuators, ``variable``
    True for a run whose speed varies (the creepages' parts as channels SV, SG)."""
    n, n_p, nq = lay.n, lay.n_pinions, lay.nq
    disp = np.zeros((nq, n))
    vel = np.zeros((nq, n))
    e_mat = np.zeros((lay.ne, nq))
    c0 = np.zeros(nq)
    cols = {
        "FC": np.zeros((N_CREEP, n)), "NF": np.zeros((N_WHEELS, n)),
        "FL": np.zeros((N_WHEELS, n)), "MZ": np.zeros((N_WHEELS, n)),
        "FM": np.zeros((n_p, n)), "FR": np.zeros((n_p, n)),
        "TQ": np.zeros((lay.n_actuators, n)), "IN": np.zeros((2, n)),
    }
    r, b, lam = con.radius, con.half_contact_distance, con.conicity
    d = float(direction)
    cot_flange = 1.0 / math.tan(con.flange_angle)
    for w in range(N_WHEELS):
        ws, s = WHEELSETS[w // 2], WHEEL_SIDE[w]
        x, y, z = veh.dof(ws, "x"), veh.dof(ws, "y"), veh.dof(ws, "z")
        roll, spin, yaw = veh.dof(ws, "roll"), veh.dof(ws, "pitch"), veh.dof(ws, "yaw")
        rz = veh.n_dof + TrackModel.local(w, "rail.z")
        ry = veh.n_dof + TrackModel.local(w, "rail.y")
        hz, lat = lay.HZ.start + w, lay.LAT.start + w
        # lateral offset against the rail: y_rel = y_w + R phi_w - y_r - y_irr
        disp[lat, [y, roll, ry]] = (1.0, r, -1.0)
        e_mat[N_WHEELS + w, lat] = -1.0
        # compression: z_r + z_irr - (z_w + s b phi_w - s lam y_rel)
        disp[hz, rz] += 1.0
        disp[hz, z] -= 1.0
        disp[hz, roll] -= s * b
        vertical = disp[hz].copy()  # the contact point's vertical approach, without the cone
        disp[hz] += s * lam * disp[lat]
        e_mat[w, hz] = 1.0
        e_mat[N_WHEELS + w, hz] = -s * lam
        # creepages: slip velocity / |v0| plus the geometric creepage of rolling (sign d):
        # longitudinal (rolling-radius difference), lateral (yaw angle), spin (conicity)
        slip = (([x, spin, yaw], (1.0, -r, -s * b)), ([y, roll], (1.0, r)), ([yaw], (1.0,)))
        for k, (dofs, coef) in enumerate(slip):
            vel[lay.CR.start + 3 * w + k, dofs] = tuple(ci / speed for ci in coef)
            if variable:
                vel[lay.SV.start + 3 * w + k, dofs] = coef
        geo_rows = [lay.CR.start + 3 * w]
        if variable:
            geo_rows.append(lay.SG.start + 3 * w)
        for g in geo_rows:
            disp[g] = -d * s * lam / r * disp[lat]
            e_mat[N_WHEELS + w, g] = d * s * lam / r
            disp[g + 1, yaw] = -d
            c0[g + 2] = -d * s * lam / r
        # generalised-force columns (virtual work; creep: contact-point velocity jacobian)
        cols["FC"][2 * w, [x, spin, yaw]] = (1.0, -r, -s * b)
        cols["FC"][2 * w + 1, [y, roll, ry]] = (1.0, r, -1.0)
        cols["NF"][w] = -disp[hz]
        # flange: lateral -F_fl on the wheel, and its vertical component s F_fl cot(delta_f)
        # lifting the wheel at the contact point (pressing the rail down). The vertical part
        # works on the vertical approach alone: the tread's conicity term s lam y_rel of the
        # Hertz row is the cone's geometry, not a direction of the flange's normal force (on
        # the Hertz row the flange would also push lam cot(delta_f) F_fl sideways)
        cols["FL"][w] = -disp[lat] - s * cot_flange * vertical
        cols["MZ"][w, yaw] = 1.0
    for j, pin in enumerate(veh.pinions):
        rows = np.zeros((3, n))
        rows[:, : veh.n_dof] = veh.body_point_rows(pin.carrier, (pin.x, 0.0, pin.centre_height))
        ca, sa = math.cos(pin.pressure_angle), math.sin(pin.pressure_angle)
        md, mr, mx = lay.MD.start + j, lay.MR.start + j, lay.MX.start + j
        lz, lzr = lay.LZ.start + j, lay.LZR.start + j
        row = -ca * rows[0] - sa * rows[2]
        row[veh.pinion_dof(j)] += pin.pitch_radius * ca
        disp[md] = row
        vel[mr] = row
        disp[mx] = rows[0]
        e_mat[2 * N_WHEELS + j, md] = sa
        e_mat[2 * N_WHEELS + n_p + j, mr] = sa
        e_mat[2 * N_WHEELS + 2 * n_p + j, mx] = 1.0
        # dz = z_c - z_rack, the pinion centre's rise relative to the rack pitch line
        disp[lz] = rows[2]
        vel[lzr] = rows[2]
        e_mat[2 * N_WHEELS + j, lz] = -1.0
        e_mat[2 * N_WHEELS + n_p + j, lzr] = -1.0
        cols["FM"][j] = -row
        # reverse flank: delta_r = -delta - 2 sin(a) dz - b_n (rackdyn.rom.contact.mesh_force)
        cols["FR"][j] = row + 2.0 * sa * rows[2]
        if lay.n_kw:  # the rack's offset (added to the offsets) less the pinion's, at the rack
            at = veh.body_point_rows(pin.carrier, (pin.x, 0.0, pin.centre_height
                                                   - pin.pitch_radius))
            disp[lay.KW.start + j, : veh.n_dof] = -at[1]
    ff = 2 * N_WHEELS + 3 * n_p  # e: g_ff, g_ff w, g_ff a_x
    for k, act in enumerate(acts):
        pi = lay.PI.start + k
        disp[pi, : veh.n_dof] = act.pi_displacement
        vel[pi, : veh.n_dof] = act.pi_velocity
        e_mat[ff : ff + 3, lay.FF.start + k] = act.feed_forward
        cols["TQ"][k, act.dof] += 1.0
        cols["TQ"][k, act.reaction] -= 1.0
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

    tr = {name: lay.QC.start + lay.TR.start + k for k, name in enumerate(TR_SIGNALS)}
    for j, pin in enumerate(veh.pinions):
        i = (j + 1,)
        ca = math.cos(pin.pressure_angle)
        add("mesh_force", i, unit(lay.FM.start + j))
        add("reverse_flank_force", i, unit(lay.FR.start + j))
        add("mesh_tangential_force", i,
            ca * unit(lay.FM.start + j) - ca * unit(lay.FR.start + j))
        for m in range(lay.n_lamellae if lay.FJ.stop > lay.FJ.start else 0):
            add("lamella_mesh_force", (j + 1, m + 1),
                unit(lay.FJ.start + j * lay.n_lamellae + m))
        add("mesh_stiffness", i, unit(lay.KM.start + j))
        add("transmission_error", i, unit(lay.QC.start + lay.MD.start + j))
        add("pinion_rack_position", i, unit(lay.QC.start + lay.MX.start + j))
        add("pinion_lift", i, unit(lay.QC.start + lay.LZ.start + j))
        add("pinion_angular_acceleration", i, unit(lay.A.start + veh.pinion_dof(j)))
    # the actuators' torques (rackdyn.rom.vehicle.actuators: one per pinion, one per driven
    # wheelset) and the rotation rate of the DOF each acts on: the reference's v / r plus the
    # perturbation (torque times rate is the drive's power); a wheelset without a drive
    # records a zero torque so that the variable fills its wheelset dimension
    wheel_torque = {}
    for k, act in enumerate(sys.actuators):
        kind, number = act.name.split("_")
        if kind == "pinion":
            radius = veh.pinions[int(number) - 1].pitch_radius
            add("pinion_torque", (int(number),), unit(lay.TQ.start + k))
            add("pinion_rotation_rate", (int(number),),
                unit(lay.V.start + act.dof) + unit(tr["speed"]) / radius)
        else:
            wheel_torque[int(number)] = unit(lay.TQ.start + k)
    if wheel_torque:
        for w, ws in enumerate(WHEELSETS):
            add("wheel_drive_torque", (w + 1,), wheel_torque.get(w + 1, np.zeros(lay.size)))
            add("wheelset_rotation_rate", (w + 1,),
                unit(lay.V.start + veh.dof(ws, "pitch")) + unit(tr["speed"]) / veh.wheel_radius)
    drive = veh.drive_train
    if drive is not None and not drive.rigid:
        for j in range(len(veh.pinions)):
            twist = np.zeros(lay.size)
            for sl, gain in ((lay.X, drive.stiffness), (lay.V, drive.damping)):
                twist[sl.start + veh.motor_dof(j)] += gain
                twist[sl.start + veh.pinion_dof(j)] -= gain
            add("drive_train_torque", (j + 1,), twist)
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
    for j, ws in enumerate(WHEELSETS):  # to its own track tangent (rackdyn.rom.dynamics.curve)
        add("wheelset_yaw", (j + 1,), unit(lay.X.start + veh.dof(ws, "yaw")))
    # ride accelerations on the car-body floor (case vehicle.floor_height above top of rail)
    lc, floor = veh.bogie_centre_half_distance, sys.case.vehicle.floor_height
    for pos, xp in (("front", lc), ("centre", 0.0), ("rear", -lc)):
        acc = veh.body_point_rows(CAR, (xp, 0.0, floor))
        for k, direction in ((2, "vertical"), (1, "lateral"), (0, "longitudinal")):
            row = np.zeros(lay.size)
            row[lay.A.start : lay.A.start + veh.n_dof] = acc[k]
            add("car_body_acceleration", (direction, pos), row)
    # each bogie's primary vertical spring and damper forces, compression positive: what the
    # frame presses onto its wheelsets (the climb-out margin's holding force of a frame
    # pinion, rackdyn.rom.analysis.climb_out)
    for i in range(len(BOGIES)):
        row = np.zeros(lay.size)
        for con_ in veh.connections:
            if con_.name.startswith("primary_") and int(con_.name.split("_")[1]) in (
                    2 * i + 1, 2 * i + 2):
                for r, (k_r, c_r) in enumerate(zip(con_.stiffness, con_.damping,
                                                   strict=True)):
                    jac = con_.jacobian[r]
                    ws = WHEELSETS[int(con_.name.split("_")[1]) - 1]
                    if jac[veh.dof(ws, "z")] != 1.0:
                        continue  # not the vertical row
                    row[lay.X.start : lay.X.start + veh.n_dof] += k_r * jac
                    row[lay.V.start : lay.V.start + veh.n_dof] += c_r * jac
        add("primary_vertical_force", (i + 1,), row)
    for i, bogie in enumerate(BOGIES):
        for direction, dof in (("vertical", "z"), ("lateral", "y")):
            add(f"bogie_acceleration_{direction}", (i + 1,),
                unit(lay.A.start + veh.dof(bogie, dof)))
    add("speed_deviation", (), unit(lay.V.start + veh.dof(CAR, "x")))
    add("position_deviation", (), unit(lay.X.start + veh.dof(CAR, "x")))
    add("reference_speed", (), unit(tr["speed"]))
    add("reference_position", (), unit(tr["position"]))
    add("reference_acceleration", (), unit(tr["acceleration"]))
    return tuple(chans), np.array(rows).T, np.array(const)
