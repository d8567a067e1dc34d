"""The quasi-static figures of one section of a route: cant, the bogie's curving, the pinion
against the rack in plan and in elevation.

:func:`section_geometry` evaluates, for a section run at its target speed v:

* on the circular part of a curve (radius R, cant u): the equilibrium cant b v^2 / (g R), the
  cant deficiency I and the unbalanced lateral acceleration g I / b
  (:mod:`rackdyn.rom.route.alignment`);
* the rigid bogie's quasi-static curving by Heumann's friction-centre method
  (:func:`rackdyn.rom.route.curving.rigid_bogie_curving`): position, the leading outer
  flange force, the leading wheelset's angle of attack and the leading outer wheel's Y/Q, with
  half the vehicle's unbalanced lateral force m a_q / 2 on each bogie and the case's static
  wheel load and wheel-rail friction;
* along the whole section (the bogie centre every :data:`STEP_M` from the section's start to
  its end, transitions included): the largest lateral offset of a frame-mounted pinion from the
  rack, (a^2 - x^2) / (2R) on the circle, the largest yaw of a pinion against the rack (a frame
  pinion's chord angle -x / R; an axle-mounted pinion's wheelset angle a / R) and the face load
  factor K_Hbeta from that yaw (:mod:`rackdyn.rom.route.misalignment`, with the statics' mesh
  force on the section's grade);
* the largest change of a frame pinion's engagement depth over the vertical curves in the
  section, (a^2 - x^2) / (2 R_v) deeper over a crest and shallower over a sag (an
  axle-mounted pinion follows its rail: 0).

The section's curve, its transitions and its vertical curves also run in the dynamics
(``rackdyn.app.route``, rackdyn.rom.route.dynamic_curving, rackdyn.rom.dynamics.alignment);
these are the geometric figures beside the run's.
"""

from __future__ import annotations

import math

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import pinion_rack_geometry
from rackdyn.meshes.route import Section
from rackdyn.rom.analysis.gb5599 import static_wheel_loads
from rackdyn.rom.route.alignment import (
    Alignment,
    cant_deficiency,
    equilibrium_cant,
    unbalanced_lateral_acceleration,
)
from rackdyn.rom.route.curving import rigid_bogie_curving
from rackdyn.rom.route.misalignment import (
    BETA_STIFFNESS_RATIO,
    face_load_factor,
    mesh_misalignment,
)
from rackdyn.rom.vehicle.bodies import build_vehicle
from rackdyn.rom.vehicle.drive import _pinion_layout, drive_statics

__all__ = ["STEP_M", "pinion_geometry_along", "section_geometry"]

STEP_M = 0.5
"""Spacing of the bogie-centre positions along a section [m]."""


def pinion_geometry_along(case: Case, al: Alignment, centres) -> dict[str, np.ndarray]:
    """The pinions of one bogie with its centre at the chainages ``centres`` [m].

    Returns arrays (n_pinions, n_centres): ``offset`` lateral offset from the rack [m] (+ left),
    ``yaw`` against the rack [rad], ``depth`` change of engagement depth [m] (+ deeper); an
    axle-mounted pinion sits at its axle (offset and depth 0, yaw the chord's angle there).
    Empty (0, n) without pinions.
    """
    s = np.asarray(centres, dtype=float)
    a = case.vehicle.bogie_wheelbase / 2.0
    front, rear = s + a, s - a
    rows = {"offset": [], "yaw": [], "depth": []}
    layout = _pinion_layout(case) if case.vehicle.pinions_per_bogie else []
    for mount, x, _ in layout:
        at = s + x
        rows["yaw"].append(al.yaw_to_track(front, rear, at))
        if mount == "bogie":
            rows["offset"].append(al.lateral_offset(front, rear, at))
            rows["depth"].append(al.depth_change(front, rear, at))
        else:  # on its axle, where the chord meets the track
            rows["offset"].append(np.zeros_like(s))
            rows["depth"].append(np.zeros_like(s))
    return {k: np.array(v).reshape(len(layout), s.size) for k, v in rows.items()}


def section_geometry(case: Case, al: Alignment, section: Section, speed: float,
                     mesh_stiffness: float) -> dict[str, float]:
    """The section's quasi-static figures (module docstring) as summary columns.

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
        The case the section runs with (on adhesion sections
        :func:`rackdyn.rom.route.checks.adhesion_case`).
    al : rackdyn.rom.route.alignment.Alignment
    section : rackdyn.meshes.route.Section
    speed : float
        v [m/s].
    mesh_stiffness : float
        Mean mesh stiffness of the dynamics [N/m] (for c_gamma_beta).

    Returns
    -------
    dict
        Column name (unit in the name) -> value; NaN where a figure does not apply.
    """
    out: dict[str, float] = {}
    nan = math.nan
    radius = section.curve_radius
    b_contact = al.contact_distance
    curved = math.isfinite(radius)
    kappa = 1.0 / radius if curved else 0.0
    u = section.cant
    out["curve_radius_m"] = radius if curved else nan
    out["cant_mm"] = 1e3 * u if curved else nan
    out["equilibrium_cant_mm"] = 1e3 * float(equilibrium_cant(speed, kappa, b_contact)) \
        if curved else nan
    deficiency = float(cant_deficiency(speed, kappa, u, b_contact)) if curved else nan
    out["cant_deficiency_mm"] = 1e3 * deficiency
    a_q = float(unbalanced_lateral_acceleration(deficiency, b_contact)) if curved else nan
    out["unbalanced_lateral_acceleration_m_per_s2"] = a_q
    if curved:
        mass = build_vehicle(case).total_mass
        q = float(np.mean(static_wheel_loads(case)))
        cv = rigid_bogie_curving(radius, case.vehicle.bogie_wheelbase, b_contact / 2.0, q,
                                 case.track.friction_coefficient, case.track.flange_clearance,
                                 lateral=-mass * a_q / 2.0)
        out["curving_position"] = cv.position
        out["friction_centre_behind_leading_axle_m"] = cv.pole
        out["leading_flange_force_N"] = cv.leading_flange_force
        out["trailing_flange_force_N"] = cv.trailing_flange_force
        out["leading_angle_of_attack_mrad"] = 1e3 * cv.leading_angle_of_attack
        out["leading_outer_derailment_ratio_quasi_static"] = cv.leading_outer_derailment_ratio
    else:
        out["curving_position"] = "straight"
        for k in ("friction_centre_behind_leading_axle_m", "leading_flange_force_N",
                  "trailing_flange_force_N", "leading_angle_of_attack_mrad",
                  "leading_outer_derailment_ratio_quasi_static"):
            out[k] = nan
    n = max(int(math.ceil(section.length / STEP_M)), 1)
    centres = np.linspace(section.start, section.end, n + 1)
    pg = pinion_geometry_along(case, al, centres)
    rack = section.traction == "rack" and pg["yaw"].shape[0] > 0
    if rack:
        geo = pinion_rack_geometry(case)
        off, yaw, depth = pg["offset"], pg["yaw"], pg["depth"]
        out["pinion_offset_max_mm"] = 1e3 * float(np.max(np.abs(off)))
        out["pinion_yaw_max_mrad"] = 1e3 * float(np.max(np.abs(yaw)))
        width = geo.face_width
        f_n = (drive_statics(case, section.grade).mesh_force if section.grade >= 0.0 else
               drive_statics(case, -section.grade, direction=-1).mesh_force)
        c_gb = BETA_STIFFNESS_RATIO * mesh_stiffness / width
        f_by = mesh_misalignment(np.max(np.abs(yaw)), width, geo.pressure_angle)
        out["face_load_factor_KHbeta"] = float(face_load_factor(f_by, f_n / width, c_gb)) \
            if f_n > 0.0 else nan
        out["pinion_depth_deeper_max_mm"] = 1e3 * max(float(np.max(depth)), 0.0)
        out["pinion_depth_shallower_max_mm"] = 1e3 * max(float(-np.min(depth)), 0.0)
    else:
        for k in ("pinion_offset_max_mm", "pinion_yaw_max_mrad", "face_load_factor_KHbeta",
                  "pinion_depth_deeper_max_mm", "pinion_depth_shallower_max_mm"):
            out[k] = nan
    return out
