"""The rack railcar as rigid bodies: layout, degrees of freedom, masses, suspension, gravity.

One car body, two bogies and four wheelsets, each a rigid body with six degrees of freedom
(small motions about a reference that moves along the grade at the set speed), plus one
rotation per pinion. Everything here is linear: the suspension springs and dampers, the
traction controller of :mod:`rackdyn.rom.vehicle.traction` and gravity. The wheel-rail contact, the
track
and
the rack-pinion mesh are added by :mod:`rackdyn.rom.dynamics.system`.

Frame and sign conventions (track frame, moving with the reference)
-------------------------------------------------------------------
* ``x`` along the track, uphill and in the direction of travel; ``y`` lateral, positive to
  the left (seen in the direction of travel); ``z`` normal to the track plane, upwards. On a
  grade i the frame is tilted by theta = arctan(i), so gravity has the components
  ``(-m g sin theta, 0, -m g cos theta)``.
* Body DOFs, in this order: ``x, y, z, roll, pitch, yaw``; roll, pitch and yaw are
  right-handed rotations about x, y and z. Positive roll lifts the left side, positive pitch
  lowers the front (nose down), positive yaw turns the front to the left.
* A point at offset ``r = (rx, ry, rz)`` from a body's centre of gravity moves by
  ``u = t + rot x r`` (small rotations), i.e. ``u_x = x + pitch rz - yaw ry``,
  ``u_y = y + yaw rx - roll rz``, ``u_z = z + roll ry - pitch rx`` (:func:`point_jacobian`).
* Body order: 0 car body, 1 leading bogie (front, +x), 2 trailing bogie, 3..6 wheelsets 1..4
  from the front. Longitudinal positions are measured from the car-body centre, heights from
  the top of rail.
* The wheelset "pitch" is the perturbation of its spin about the nominal rolling rate v/R; it
  only enters through the creepages (the contact point is geometric, not a material point),
  so it carries no stiffness. The pinion rotation is the perturbation of the pinion angle
  about v t / r, positive in the sense that drives the vehicle uphill (about +y).
* Coordinates are displacements from the unstressed geometry; the static sag under gravity is
  part of the solution (:mod:`rackdyn.rom.dynamics.system` solves the static equilibrium). All
  geometry is
  linearised about the nominal (unsagged) positions.

Suspension (docs/theory/system.md: values per spring)
----------------------------------------------
* Primary: one three-axis spring-damper per axle box (8), between wheelset and bogie, at the
  axle centre height (= wheel radius R), laterally at +-primary_spring_spacing/2.
* Secondary: one per bogie side (4), between bogie and car body at the height
  case ``secondary_suspension_height``, laterally at +-secondary_spring_spacing/2.
* Traction rod: one longitudinal spring per bogie (case ``traction_rod_stiffness``) at the
  height case ``traction_rod_height`` (by default the same height as the secondary springs,
  so that the car-body/bogie longitudinal force acts at one height; see the statics test).
* The ride accelerations of the car body are taken on its floor, at the height case
  ``floor_height`` (:mod:`rackdyn.rom.dynamics.system`).
* The pinion's translational mass is part of its carrier (bogie frame or wheelset); the pinion
  adds its equivalent rotary inertia (case ``pinion_inertia``, pinion plus reflected drive).

Pinions
-------
``pinions_per_bogie`` (1..4) pinions per bogie, numbered from the front; none with
``traction_mode = "adhesion"`` (the wheels alone pull; the pinions are not engaged).
``pinion_mounting = "bogie"``: on the bogie frame at x = pinion_offset - (j - (n - 1)/2)
wheelbase / n from the bogie centre, centre height :func:`pinion_centre_height` (= the rack
pitch line height + r, r the pitch radius). ``"axle"``: concentric with a
wheelset axle (1 pinion: the wheelset case ``pinion_axle``, leading or trailing, of each bogie;
2: both axles), centre height R, so the pitch line then sits at R - r above the rail
(``track.rack_pitch_line_height`` is not used). An axle-mounted pinion is unsprung: its
translational mass (case ``pinion_mass``) moves from the bogie frame to its wheelset, so the
vehicle's total mass (the study's 28,973 kg) stays the same in every configuration. In both
cases the drive's stator is on the bogie frame: the drive torque acts on the pinion and its
reaction on the bogie pitch (rackdyn.rom.vehicle.drive has the statics of every arrangement).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.rom.constants import GRAVITY

__all__ = [
    "BODY_DOFS",
    "BODY_NAMES",
    "Connection",
    "Pinion",
    "VehicleModel",
    "build_vehicle",
    "connection_matrices",
    "point_jacobian",
]

BODY_DOFS = ("x", "y", "z", "roll", "pitch", "yaw")
BODY_NAMES = ("car_body", "bogie_1", "bogie_2",
              "wheelset_1", "wheelset_2", "wheelset_3", "wheelset_4")
N_BODIES = len(BODY_NAMES)
CAR, BOGIES, WHEELSETS = 0, (1, 2), (3, 4, 5, 6)


def point_jacobian(offset) -> np.ndarray:
    """Small-motion displacement of a body point in terms of the body's six DOFs.

    Parameters
    ----------
    offset : array_like, shape (3,)
        Point offset r = (rx, ry, rz) from the body's centre of gravity [m].

    Returns
    -------
    numpy.ndarray, shape (3, 6)
        T with u = T q, q = (x, y, z, roll, pitch, yaw) [m, rad]: u = t + theta x r
        (first-order rigid-body kinematics, e.g. Shabana, *Dynamics of Multibody Systems*,
        small rotations).
    """
    rx, ry, rz = (float(v) for v in offset)
    return np.array(
        [
            [1.0, 0.0, 0.0, 0.0, rz, -ry],
            [0.0, 1.0, 0.0, -rz, 0.0, rx],
            [0.0, 0.0, 1.0, ry, -rx, 0.0],
        ]
    )


@dataclass(frozen=True)
class Connection:
    """A linear spring-damper acting on a relative motion (one row per direction).

    The relative motion is d = D q (D of shape (m, n_dof)); the element force is
    -k d - c d' per row, so it adds D^T diag(k) D to K and D^T diag(c) D to C.
    """

    name: str
    jacobian: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray


def connection_matrices(connections, n_dof: int) -> tuple[np.ndarray, np.ndarray]:
    """Assemble K and C [N/m, N s/m, N m/rad ...] from a list of :class:`Connection`.

    Parameters
    ----------
    connections : iterable of Connection
        Elements with jacobians of width ``n_dof``.
    n_dof : int
        Number of DOFs.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Symmetric K and C, shape (n_dof, n_dof).
    """
    k_mat = np.zeros((n_dof, n_dof))
    c_mat = np.zeros((n_dof, n_dof))
    for con in connections:
        d = con.jacobian
        k_mat += d.T @ (con.stiffness[:, None] * d)
        c_mat += d.T @ (con.damping[:, None] * d)
    return k_mat, c_mat


@dataclass(frozen=True)
class Pinion:
    """One pinion: its carrier, position and mesh geometry (SI units).

    Attributes
    ----------
    carrier : int
        Body index of the carrier (a bogie or a wheelset).
    bogie : int
        Body index of the bogie that holds the drive (torque reaction).
    x : float
        Longitudinal position of the pinion centre from the car-body centre [m].
    centre_height : float
        Height of the pinion centre above the rail [m].
    pitch_line_height : float
        Height of the rack pitch line above the rail [m].
    pitch_radius, pressure_angle : float
        r [m], alpha [rad] (from :func:`rackdyn.meshes.geometry.pinion_rack_geometry`).
    inertia : float
        Equivalent rotary inertia J [kg m^2].
    """

    carrier: int
    bogie: int
    x: float
    centre_height: float
    pitch_line_height: float
    pitch_radius: float
    pressure_angle: float
    inertia: float


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """The vehicle's linear part: DOFs, masses, suspension and layout.

    Attributes
    ----------
    n_dof : int
        42 body DOFs plus one per pinion.
    dof_names : tuple of str
        "car_body.x", ..., "wheelset_4.yaw", "pinion_1.rotation", ...
    mass : numpy.ndarray
        Diagonal of the mass matrix [kg, kg m^2].
    stiffness, damping : numpy.ndarray
        Suspension K [N/m, N m/rad] and C [N s/m, N m s/rad] (traction controller excluded).
    body_x, body_z : numpy.ndarray
        Longitudinal position and height of each body's centre of gravity [m].
    body_mass : numpy.ndarray
        Mass of each body [kg].
    wheelset_x : numpy.ndarray
        Longitudinal positions of the wheelsets (front first) [m].
    wheelset_bogie : numpy.ndarray
        Body index of each wheelset's bogie.
    pinions : tuple of Pinion
    wheel_radius, contact_half_distance : float
        R and b [m] (see :mod:`rackdyn.rom.contact.wheel_rail`).
    bogie_centre_half_distance : float
        l_c [m] (bogie centres at +-l_c).
    total_mass : float
        Car body + bogies + wheelsets [kg].
    connections : tuple of Connection
        The suspension elements (for inspection).
    """

    n_dof: int
    dof_names: tuple[str, ...]
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    body_x: np.ndarray
    body_z: np.ndarray
    body_mass: np.ndarray
    wheelset_x: np.ndarray
    wheelset_bogie: np.ndarray
    pinions: tuple[Pinion, ...]
    wheel_radius: float
    bogie_centre_half_distance: float
    total_mass: float
    connections: tuple[Connection, ...] = field(repr=False)

    def dof(self, body: int, name: str) -> int:
        """Global index of DOF ``name`` (one of BODY_DOFS) of body ``body``."""
        return 6 * body + BODY_DOFS.index(name)

    def pinion_dof(self, j: int) -> int:
        """Global index of the rotation of pinion j (0-based)."""
        return 6 * N_BODIES + j

    def body_point_rows(self, body: int, point) -> np.ndarray:
        """Rows (3, n_dof) giving the displacement of a point [m, vehicle coordinates]."""
        rows = np.zeros((3, self.n_dof))
        offset = np.asarray(point, float) - np.array([self.body_x[body], 0.0, self.body_z[body]])
        rows[:, 6 * body : 6 * body + 6] = point_jacobian(offset)
        return rows

    def gravity_force(self, grade: float) -> np.ndarray:
        """Generalised gravity force [N] on the grade i (theta = arctan i).

        Each body gets (-m g sin theta, 0, -m g cos theta) at its centre of gravity.
        """
        theta = math.atan(grade)
        f = np.zeros(self.n_dof)
        for b in range(N_BODIES):
            f[6 * b] = -self.body_mass[b] * GRAVITY * math.sin(theta)
            f[6 * b + 2] = -self.body_mass[b] * GRAVITY * math.cos(theta)
        return f


def _check_layout(case: Case) -> None:
    v = case.vehicle
    if v.pinions_per_bogie < 1 and v.traction_mode != "adhesion":
        raise ValueError(
            f"case.vehicle.pinions_per_bogie={v.pinions_per_bogie!r} is not allowed; allowed: "
            "1 to 4 (rack and mixed traction need a pinion; traction_mode = 'adhesion' has "
            "hand statics only, rackdyn.rom.vehicle.drive)"
        )
    if v.pinion_mounting == "axle" and v.pinions_per_bogie > 2:
        raise ValueError(
            f"case.vehicle.pinions_per_bogie={v.pinions_per_bogie!r} with pinion_mounting="
            "'axle' is not allowed; allowed: 1 or 2 (one pinion per axle at most)"
        )
    if v.bogie_centre_distance <= v.bogie_wheelbase:
        raise ValueError(
            f"case.vehicle.bogie_centre_distance={v.bogie_centre_distance!r} m is not allowed "
            f"with bogie_wheelbase={v.bogie_wheelbase!r} m; allowed: a distance larger than "
            "the wheelbase (the bogies must not overlap)"
        )


def pinion_centre_height(case: Case) -> float:
    """Centre height [m] above top of rail of a pinion on the bogie frame.

    Its pitch circle rolls on the rack pitch line: rack_pitch_line_height + m z / 2 (the pitch
    radius of a pinion meshing with a rack; a profile shift moves the rack's datum line, not
    the rolling circle). Derived, so that no second key can disagree with the geometry.
    """
    return case.track.rack_pitch_line_height + pinion_rack_geometry(case).pitch_radius


def _pinions(case: Case, body_x, body_z) -> tuple[Pinion, ...]:
    v, geo = case.vehicle, pinion_rack_geometry(case)
    n = v.pinions_per_bogie if v.traction_mode != "adhesion" else 0  # adhesion: no pinion
    out = []
    for bi, bogie in enumerate(BOGIES):
        for j in range(n):
            if v.pinion_mounting == "bogie":
                x = body_x[bogie] + v.pinion_offset - (j - (n - 1) / 2.0) * v.bogie_wheelbase / n
                centre = pinion_centre_height(case)
                out.append(Pinion(bogie, bogie, x, centre, centre - geo.pitch_radius,
                                  geo.pitch_radius, geo.pressure_angle, v.pinion_inertia))
            else:
                ws = WHEELSETS[2 * bi + _axle_index(case, j)]
                out.append(Pinion(ws, bogie, body_x[ws], v.wheel_radius,
                                  v.wheel_radius - geo.pitch_radius, geo.pitch_radius,
                                  geo.pressure_angle, v.pinion_inertia))
    return tuple(out)


def _axle_index(case: Case, j: int) -> int:
    """Wheelset of a bogie (0 leading, 1 trailing) that carries its axle-mounted pinion j."""
    if case.vehicle.pinions_per_bogie == 1:
        return 0 if case.vehicle.pinion_axle == "leading" else 1
    return j


def build_vehicle(case: Case) -> VehicleModel:
    """Build the linear vehicle model of a case.

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
        SI case; uses ``case.vehicle`` (masses, inertias, suspension per spring and its
        heights, layout, pinions), ``case.track.rack_pitch_line_height`` and the gear
        geometry.

    Returns
    -------
    VehicleModel
        DOF layout, diagonal masses, suspension K and C, positions.

    Raises
    ------
    ValueError
        No pinion, more than two axle-mounted pinions per bogie, or overlapping bogies.
    """
    _check_layout(case)
    v = case.vehicle
    lc, half_wb, r_w = v.bogie_centre_distance / 2.0, v.bogie_wheelbase / 2.0, v.wheel_radius
    body_x = np.array([0.0, lc, -lc, lc + half_wb, lc - half_wb, -lc + half_wb, -lc - half_wb])
    body_z = np.array([v.car_body_cg_height, v.bogie_cg_height, v.bogie_cg_height] + [r_w] * 4)
    body_mass = np.array([v.car_body_mass] + [v.bogie_mass] * 2 + [v.wheelset_mass] * 4)
    inertia = np.array(
        [[v.car_body_roll_inertia, v.car_body_pitch_inertia, v.car_body_yaw_inertia]]
        + [[v.bogie_roll_inertia, v.bogie_pitch_inertia, v.bogie_yaw_inertia]] * 2
        + [[v.wheelset_roll_inertia, v.wheelset_pitch_inertia, v.wheelset_yaw_inertia]] * 4
    )
    pinions = _pinions(case, body_x, body_z)
    for p in pinions:  # an axle-mounted pinion is unsprung: its mass moves to the wheelset
        if p.carrier != p.bogie:
            body_mass[p.carrier] += v.pinion_mass
            body_mass[p.bogie] -= v.pinion_mass
    n_dof = 6 * N_BODIES + len(pinions)
    mass = np.concatenate(
        [np.concatenate([[m] * 3, inertia[b]]) for b, m in enumerate(body_mass)]
        + [np.array([p.inertia for p in pinions])]
    )
    names = tuple(f"{b}.{d}" for b in BODY_NAMES for d in BODY_DOFS) + tuple(
        f"pinion_{j + 1}.rotation" for j in range(len(pinions))
    )
    model = VehicleModel(
        n_dof=n_dof, dof_names=names, mass=mass, stiffness=np.zeros((n_dof, n_dof)),
        damping=np.zeros((n_dof, n_dof)), body_x=body_x, body_z=body_z, body_mass=body_mass,
        wheelset_x=body_x[list(WHEELSETS)], wheelset_bogie=np.array([1, 1, 2, 2]),
        pinions=pinions, wheel_radius=r_w, bogie_centre_half_distance=lc,
        total_mass=float(body_mass.sum()), connections=(),
    )
    cons = _suspension(case, model)
    k_mat, c_mat = connection_matrices(cons, n_dof)
    return dataclasses.replace(model, stiffness=k_mat, damping=c_mat, connections=tuple(cons))


def _spring(model: VehicleModel, name, body_a, body_b, point, k, c) -> Connection:
    """Three-axis spring-damper between the same point on two bodies (b = None: ground)."""
    d = model.body_point_rows(body_a, point)
    if body_b is not None:
        d = d - model.body_point_rows(body_b, point)
    k, c = np.asarray(k, float), np.asarray(c, float)
    keep = (k != 0.0) | (c != 0.0)
    return Connection(name, d[keep], k[keep], c[keep])


def _suspension(case: Case, model: VehicleModel) -> list[Connection]:
    v = case.vehicle
    cons = []
    k1 = (v.primary_longitudinal_stiffness, v.primary_lateral_stiffness,
          v.primary_vertical_stiffness)
    c1 = (v.primary_longitudinal_damping, v.primary_lateral_damping, v.primary_vertical_damping)
    k2 = (v.secondary_longitudinal_stiffness, v.secondary_lateral_stiffness,
          v.secondary_vertical_stiffness)
    c2 = (v.secondary_longitudinal_damping, v.secondary_lateral_damping,
          v.secondary_vertical_damping)
    for j, ws in enumerate(WHEELSETS):
        bogie = int(model.wheelset_bogie[j])
        for side, sgn in (("left", 1.0), ("right", -1.0)):
            point = (model.body_x[ws], sgn * v.primary_spring_spacing / 2.0, v.wheel_radius)
            cons.append(_spring(model, f"primary_{j + 1}_{side}", ws, bogie, point, k1, c1))
    for i, bogie in enumerate(BOGIES):
        for side, sgn in (("left", 1.0), ("right", -1.0)):
            point = (model.body_x[bogie], sgn * v.secondary_spring_spacing / 2.0,
                     v.secondary_suspension_height)
            cons.append(_spring(model, f"secondary_{i + 1}_{side}", CAR, bogie, point, k2, c2))
        point = (model.body_x[bogie], 0.0, v.traction_rod_height)
        cons.append(_spring(model, f"traction_rod_{i + 1}", CAR, bogie, point,
                            (v.traction_rod_stiffness, 0.0, 0.0), (0.0, 0.0, 0.0)))
    return cons
