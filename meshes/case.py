"""The case description: one TOML file, loaded into frozen, validated dataclasses.

Every command of rackdyn reads a :class:`Case`. The study's case (docs/theory/system.md) is embedded
as ``meshes/default_case.toml`` and is what :func:`default_case` returns.

Units
-----
In the TOML file every key carries its unit in its name (``module_mm``, ``grade_permille``,
``primary_vertical_stiffness_MN_per_m``). Inside rackdyn every attribute is SI: metres,
radians, kilograms, newtons, seconds (a stiffness in N/m, a damping in N s/m, an inertia in
kg m^2). The attribute name is the key without its unit suffix; the table ``SCHEMA`` below
holds the conversion and the allowed range of each key.

Validation
----------
A bad value raises :class:`CaseError` with one message naming the section and key, the value
found and what is allowed. Unknown keys and sections are refused (with the nearest allowed
name), so a typo never silently falls back to a default. Checks that need the geometry
(contact ratio, pointed teeth, undercut) are in :mod:`rackdyn.meshes.geometry` and run from
:func:`load_case`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any

from .errors import CaseError
from .files import atomic_write_text
from .geometry import GEOMETRY_TOLERANCE, check_gear_geometry
from .rack_systems import MAX_LAMELLAE, PRESETS, RACK_SYSTEMS, check_ladder, preset_values
from .toml_files import read_toml

__all__ = [
    "CaseError",
    "Case",
    "GearSpec",
    "RackSpec",
    "SupportSpec",
    "MaterialSpec",
    "VehicleSpec",
    "TrackSpec",
    "OperationSpec",
    "StiffnessSpec",
    "StrengthSpec",
    "TrafficSpec",
    "DriveTrainSpec",
    "BrakingSpec",
    "RackEntrySpec",
    "default_case",
    "default_case_text",
    "load_case",
    "parse_case",
    "write_case",
    "with_overrides",
    "schema_key",
]


@dataclass(frozen=True)
class Key:
    """One TOML key: its unit conversion to SI and its allowed values.

    ``scale`` multiplies the file value to give SI. ``lo``/``hi`` bound the *file* value
    (in the file's unit); ``lo_open``/``hi_open`` make a bound strict. ``kind`` is one of
    ``float``, ``int``, ``str``, ``bool``, ``floats`` (a list of floats).
    """

    name: str
    unit: str = ""
    scale: float = 1.0
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    kind: str = "float"
    choices: tuple[str, ...] = ()
    allow_inf: bool = False

    @property
    def attr(self) -> str:
        """Attribute name in SI: the key without its unit suffix."""
        suffix = "_" + self.unit if self.unit else ""
        return self.name[: -len(suffix)] if suffix and self.name.endswith(suffix) else self.name

    def allowed(self) -> str:
        if self.kind == "str":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        what = {"int": "a whole number", "floats": "a list of numbers"}.get(self.kind, "a number")
        rng = " and ".join(parts)
        unit = f" {self.unit}" if self.unit else ""
        inf = " (or inf)" if self.allow_inf else ""
        return f"{what}{' ' + rng if rng else ''}{unit}{inf}"


def _k(name, unit="", scale=1.0, lo=None, hi=None, **kw) -> Key:
    return Key(name, unit, scale, lo, hi, **kw)


DEG = math.pi / 180.0
MM = 1e-3
MN = 1e6
KN = 1e3
YEAR = 365.25 * 86400.0
"""s: the Julian year, the unit of ``[traffic] design_life_years``."""

#: ISO 6336-5 material classes with tabulated limits in rackdyn.rom.strength.sn_curves
#: (St: normalised wrought steel; V: through-hardened wrought alloy steel; Eh: case-hardened
#: wrought steel; IF: induction or flame hardened; NT: nitriding steel, nitrided; NV:
#: through-hardening steel, nitrided). ISO also lists cast steels and cast irons (not here).
MATERIAL_CLASSES = ("St", "V", "Eh", "IF", "NT", "NV")
#: ISO 6336-5 material qualities: ML (modest), MQ (industry standard), ME (highest).
MATERIAL_QUALITIES = ("ML", "MQ", "ME")

#: The schema: section -> keys, in file order.
SCHEMA: dict[str, tuple[Key, ...]] = {
    "gear": (
        _k("module_mm", "mm", MM, 0.5, 200.0),
        _k("pressure_angle_deg", "deg", DEG, 10.0, 35.0),
        _k("face_width_mm", "mm", MM, 1.0, 2000.0),
        _k("pinion_teeth", "", 1.0, 6, 400, kind="int"),
        _k("addendum_coefficient", "", 1.0, 0.3, 1.5),
        _k("clearance_coefficient", "", 1.0, 0.0, 0.6),
        _k("profile_shift_coefficient", "", 1.0, -1.0, 1.5),
        _k("helix_angle_deg", "deg", DEG, 0.0, 45.0),
        _k("cutter_tip_radius_coefficient", "", 1.0, 0.0, 0.6),
        _k("pinion_bore_radius_mm", "mm", MM, 0.0, 10000.0, lo_open=True),
        _k("contact_path", kind="str", choices=("form_circle", "limit_at_base_tangent",
                                               "full_addendum")),
        # both flanks (rackdyn.rom.contact.mesh_force.two_flank_mesh_force); cross-check in
        # _check_descent
        _k("backlash_mm", "mm", MM, 0.0, None),
        _k("flank_friction_coefficient", "", 1.0, 0.0, 1.0),
    ),
    "rack": (
        # rack systems and lamellae (rackdyn.meshes.rack_systems; cross-checks in _check_rack)
        _k("system", kind="str", choices=RACK_SYSTEMS),
        _k("teeth", "", 1.0, 6, 2000, kind="int"),
        _k("base_height_mm", "mm", MM, 5.0, 1000.0),
        _k("lamellae", "", 1.0, 1, MAX_LAMELLAE, kind="int"),
        _k("lamella_thickness_mm", "mm", MM, 1.0, 2000.0, kind="floats"),
        _k("lamella_stagger_pitch", "pitch", 1.0, 0.0, 1.0, hi_open=True),
        _k("disc_torsional_stiffness_MN_m_per_rad", "MN_m_per_rad", MN, 0.0, None,
           lo_open=True, allow_inf=True),
        # the ladder rack (system = "riggenbach"; rackdyn.meshes.rack_systems.LadderGeometry)
        _k("rung_span_mm", "mm", MM, 5.0, 2000.0),
        _k("cheek_height_mm", "mm", MM, 5.0, 1000.0),
        _k("cheek_flange_width_mm", "mm", MM, 1.0, 500.0),
        _k("cheek_web_thickness_mm", "mm", MM, 1.0, 200.0),
        _k("cheek_flange_thickness_mm", "mm", MM, 1.0, 200.0),
        # the rack's geometric errors as an excitation (rackdyn.rom.track.rack_errors)
        _k("bar_length_mm", "mm", MM, 2100.0, 3600.0),
        _k("joint_pitch_tolerance_mm", "mm", MM, 0.0, 10.0),
        _k("temperature_difference_K", "K", 1.0, -100.0, 100.0),
        _k("thermal_expansion_um_per_m_K", "um_per_m_K", 1e-6, 0.0, 50.0),
        _k("height_tolerance_mm", "mm", MM, 0.0, 20.0),
        _k("lateral_tolerance_mm", "mm", MM, 0.0, 50.0),
        _k("pinion_face_overhang_mm", "mm", MM, 0.0, 200.0),
        _k("error_seed", "", 1.0, 0, 2**31 - 1, kind="int"),
    ),
    "supports": (
        _k("spacing_mm", "mm", MM, 50.0, 10000.0),
        _k("first_support_mm", "mm", MM, 0.0, 100000.0),
        _k("count", "", 1.0, 2, 1000, kind="int"),
        _k("patch_length_mm", "mm", MM, 1.0, 1000.0),
        _k("vertical_stiffness_MN_per_m", "MN_per_m", MN, 0.0, None, lo_open=True,
           allow_inf=True),
        _k("longitudinal_stiffness_MN_per_m", "MN_per_m", MN, 0.0, None, lo_open=True,
           allow_inf=True),
    ),
    "material": (
        _k("youngs_modulus_GPa", "GPa", 1e9, 1.0, 1000.0),
        _k("poisson_ratio", "", 1.0, 0.0, 0.5, hi_open=True),
        _k("density_kg_per_m3", "kg_per_m3", 1.0, 100.0, 30000.0),
    ),
    "vehicle": (
        _k("car_body_mass_kg", "kg", 1.0, 1.0, 1e6),
        _k("bogie_mass_kg", "kg", 1.0, 1.0, 1e5),
        _k("wheelset_mass_kg", "kg", 1.0, 1.0, 1e5),
        _k("car_body_cg_height_m", "m", 1.0, 0.0, 10.0, lo_open=True),
        _k("bogie_cg_height_m", "m", 1.0, 0.0, 5.0, lo_open=True),
        _k("car_body_roll_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e8, lo_open=True),
        _k("car_body_pitch_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e9, lo_open=True),
        _k("car_body_yaw_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e9, lo_open=True),
        _k("bogie_roll_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e7, lo_open=True),
        _k("bogie_pitch_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e7, lo_open=True),
        _k("bogie_yaw_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e7, lo_open=True),
        _k("wheelset_roll_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e6, lo_open=True),
        _k("wheelset_pitch_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e6, lo_open=True),
        _k("wheelset_yaw_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e6, lo_open=True),
        _k("pinion_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e6, lo_open=True),
        _k("primary_longitudinal_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("primary_lateral_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("primary_vertical_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("secondary_longitudinal_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("secondary_lateral_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("secondary_vertical_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("primary_vertical_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("primary_lateral_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("primary_longitudinal_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("secondary_vertical_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("secondary_lateral_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("secondary_longitudinal_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("bogie_wheelbase_m", "m", 1.0, 0.5, 10.0),
        _k("bogie_centre_distance_m", "m", 1.0, 1.0, 50.0),
        _k("primary_spring_spacing_m", "m", 1.0, 0.2, 5.0),
        _k("secondary_spring_spacing_m", "m", 1.0, 0.2, 5.0),
        _k("wheel_radius_m", "m", 1.0, 0.1, 1.5),
        _k("secondary_suspension_height_m", "m", 1.0, 0.0, 5.0, lo_open=True),
        _k("floor_height_m", "m", 1.0, 0.0, 10.0, lo_open=True),
        _k("traction_rod_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4, lo_open=True),
        _k("traction_rod_height_m", "m", 1.0, 0.0, 5.0, lo_open=True),
        _k("traction_controller_bandwidth_Hz", "Hz", 1.0, 0.0, 10.0, lo_open=True),
        _k("traction_controller_damping_ratio", "", 1.0, 0.0, 5.0, lo_open=True),
        _k("pinions_per_bogie", "", 1.0, 0, 4, kind="int"),
        _k("pinion_mounting", kind="str", choices=("bogie", "axle")),
        _k("pinion_offset_m", "m", 1.0, -5.0, 5.0),
        _k("mesh_damping_ratio", "", 1.0, 0.0, 1.0),
        _k("running_resistance_N_per_kN", "N_per_kN", 1.0, 0.0, 100.0),
        # drive configuration (rackdyn.rom.vehicle.drive; cross-checks in _check_drive)
        _k("pinion_axle", kind="str", choices=("leading", "trailing")),
        _k("pinion_mass_kg", "kg", 1.0, 0.0, 1e4),
        _k("traction_mode", kind="str", choices=("rack", "mixed", "adhesion")),
        _k("adhesion_share", "", 1.0, 0.0, 1.0),
        _k("driven_wheelsets_per_bogie", "", 1.0, 1, 2, kind="int"),
        # anti-climb device (rackdyn.rom.contact.anti_climb)
        _k("anti_climb_device", kind="str", choices=("none", "stop")),
        _k("anti_climb_clearance_mm", "mm", MM, 0.0, 200.0),
        _k("anti_climb_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("anti_climb_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
    ),
    "track": (
        _k("gauge_m", "m", 1.0, 0.3, 3.0),
        _k("rack_pitch_line_height_m", "m", 1.0, -1.0, 1.0),
        _k("rail_mass_kg", "kg", 1.0, 0.0, 1e4, lo_open=True),
        _k("sleeper_mass_kg", "kg", 1.0, 0.0, 1e4, lo_open=True),
        _k("ballast_mass_kg", "kg", 1.0, 0.0, 1e5, lo_open=True),
        _k("pad_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("pad_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("ballast_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("ballast_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("subgrade_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("subgrade_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("rail_lateral_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("rail_lateral_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("tread_conicity", "", 1.0, 0.0, 0.5),
        _k("flange_clearance_mm", "mm", MM, 0.0, 50.0),
        _k("flange_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e4),
        _k("friction_coefficient", "", 1.0, 0.0, 1.0, lo_open=True),
        _k("flange_angle_deg", "deg", DEG, 45.0, 89.0),
        _k("wheel_profile_radius_m", "m", 1.0, 0.05, None, allow_inf=True),
        _k("rail_profile_radius_m", "m", 1.0, 0.05, 10.0),
        _k("creep_relaxation_length_mm", "mm", MM, 0.0, 100.0, lo_open=True),
        # flexible track (rackdyn.rom.track.flexible)
        _k("model", kind="str", choices=("lumped", "flexible")),
        _k("rail_youngs_modulus_GPa", "GPa", 1e9, 1.0, 1000.0),
        _k("rail_area_cm2", "cm2", 1e-4, 1.0, 1000.0),
        _k("rail_vertical_inertia_cm4", "cm4", 1e-8, 1.0, 1e5),
        _k("rail_lateral_inertia_cm4", "cm4", 1e-8, 1.0, 1e5),
        _k("rail_mass_per_length_kg_per_m", "kg_per_m", 1.0, 1.0, 500.0),
        _k("rail_beam", kind="str", choices=("euler-bernoulli", "timoshenko")),
        _k("rail_shear_modulus_GPa", "GPa", 1e9, 1.0, 1000.0),
        _k("rail_shear_coefficient_vertical", "", 1.0, 0.0, 1.0, lo_open=True),
        _k("rail_shear_coefficient_lateral", "", 1.0, 0.0, 1.0, lo_open=True),
        _k("seat_pad_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("seat_pad_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("seat_fastening_lateral_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("seat_fastening_lateral_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("seat_fastening_longitudinal_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5,
           lo_open=True),
        _k("seat_fastening_longitudinal_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("half_sleeper_mass_kg", "kg", 1.0, 0.0, 1e4, lo_open=True),
        _k("ballast_block_mass_kg", "kg", 1.0, 0.0, 1e5, lo_open=True),
        _k("ballast_block_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("ballast_block_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("ballast_shear_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5),
        _k("ballast_shear_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("subgrade_block_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("subgrade_block_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("sleeper_lateral_resistance_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("sleeper_lateral_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("sleeper_longitudinal_resistance_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("sleeper_longitudinal_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("rack_fastener_vertical_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("rack_fastener_vertical_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("rack_fastener_longitudinal_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5,
           lo_open=True),
        _k("rack_fastener_longitudinal_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("rack_joint_gap_mm", "mm", MM, 0.0, 100.0),
        _k("rail_elements_per_bay", "", 1.0, 1, 64, kind="int"),
        _k("track_window_margin_m", "m", 1.0, 1.0, 1000.0),
        # longitudinal ballast resistance, elastic-plastic (rackdyn.rom.track.ballast)
        _k("ballast_longitudinal_law", kind="str", choices=("linear", "uic_774_3")),
        _k("ballast_longitudinal_resistance_kN_per_m", "kN_per_m", KN, 0.0, 1000.0,
           lo_open=True),
        _k("ballast_longitudinal_elastic_limit_mm", "mm", MM, 0.0, 50.0, lo_open=True),
    ),
    "operation": (
        _k("grade_permille", "permille", 1e-3, 0.0, 500.0),
        _k("speed_kmh", "kmh", 1.0 / 3.6, 0.0, 200.0, lo_open=True),
        _k("track_class", "", 1.0, 1, 6, kind="int"),
        _k("seed", "", 1.0, 0, 2**32 - 1, kind="int"),
        _k("duration_s", "s", 1.0, 0.0, 3600.0, lo_open=True),
        _k("time_step_s", "s", 1.0, 0.0, 0.01, lo_open=True),
        _k("lumped_time_step_s", "s", 1.0, 0.0, 0.01, lo_open=True),
        _k("lumped_variable_speed_time_step_s", "s", 1.0, 0.0, 0.01, lo_open=True),
        _k("output_interval_s", "s", 1.0, 0.0, 0.01, lo_open=True),
        _k("output_precision", kind="str", choices=("single", "double")),
        _k("settling_time_s", "s", 1.0, 0.0, 600.0),
        _k("irregularity_min_wavelength_m", "m", 1.0, 0.0, 1000.0, lo_open=True),
        _k("irregularity_max_wavelength_m", "m", 1.0, 0.0, 10000.0, lo_open=True),
        _k("grade_sweep_permille", "permille", 1e-3, 0.0, 500.0, kind="floats"),
        _k("speed_sweep_kmh", "kmh", 1.0 / 3.6, 0.0, 200.0, lo_open=True, kind="floats"),
    ),
    "stiffness": (
        _k("positions_per_pitch", "", 1.0, 4, 10000, kind="int"),
        _k("fourier_residual_target_percent", "percent", 1.0, 0.0, 100.0, lo_open=True),
        _k("fourier_max_pitch_order", "", 1.0, 1, 500, kind="int"),
        _k("fourier_max_support_order", "", 1.0, 0, 50, kind="int"),
        _k("fe_mesh_size_mm", "mm", MM, 0.5, 100.0),
        _k("fe_element", kind="str", choices=("hex8", "hex20", "hex27")),
        _k("fe_positions_per_pitch", "", 1.0, 2, 1000, kind="int"),
    ),
    # strength and life (rackdyn.rom.strength; docs/guide/strength.md)
    "strength": (
        _k("pinion_material_class", kind="str", choices=MATERIAL_CLASSES),
        _k("pinion_material_quality", kind="str", choices=MATERIAL_QUALITIES),
        _k("pinion_surface_hardness_HV", "HV", 1.0, 100.0, 1000.0),
        _k("rack_material_class", kind="str", choices=MATERIAL_CLASSES),
        _k("rack_material_quality", kind="str", choices=MATERIAL_QUALITIES),
        _k("rack_surface_hardness_HV", "HV", 1.0, 100.0, 1000.0),
        _k("rack_root_radius_coefficient", "", 1.0, 0.0, 1.0, lo_open=True),
        _k("application_factor", "", 1.0, 1.0, 5.0),
        _k("face_load_factor", "", 1.0, 1.0, 5.0),
        _k("life_factor_at_1e10_cycles", "", 1.0, 0.85, 1.0),
        _k("base_pitch_deviation_um", "um", 1e-6, 0.0, 1000.0),
        _k("profile_form_deviation_um", "um", 1e-6, 0.0, 1000.0),
        _k("tip_relief_um", "um", 1e-6, 0.0, 1000.0),
        _k("rack_fastener_bolts", "", 1.0, 1, 16, kind="int"),
        _k("rack_fastener_bolt_stress_area_mm2", "mm2", 1e-6, 1.0, 1e5),
        _k("rack_fastener_bolt_load_factor", "", 1.0, 0.0, 1.0, lo_open=True),
        _k("rack_fastener_bolt_tension_category_MPa", "MPa", 1e6, 10.0, 500.0),
        _k("rack_fastener_bolt_shear_category_MPa", "MPa", 1e6, 10.0, 500.0),
    ),
    "traffic": (
        _k("passages_per_day", "", 1.0, 0.0, 1e5),
        _k("operating_days_per_year", "", 1.0, 0.0, 366.0),
        _k("line_length_km", "km", 1e3, 0.0, 1000.0, lo_open=True),
        _k("grade_permille", "permille", 1e-3, 0.0, 500.0, kind="floats"),
        _k("grade_share", "", 1.0, 0.0, 1.0, kind="floats"),
        _k("climbing_share", "", 1.0, 0.0, 1.0),
        _k("climbing_speed_kmh", "kmh", 1.0 / 3.6, 0.0, 200.0, lo_open=True),
        _k("descent_speed_kmh", "kmh", 1.0 / 3.6, 0.0, 200.0, lo_open=True),
        _k("design_life_years", "years", YEAR, 0.0, 200.0, lo_open=True),
    ),
    # the drive train behind each pinion (rackdyn.rom.vehicle.drive_train)
    "drive_train": (
        _k("pinion_own_inertia_kg_m2", "kg_m2", 1.0, 0.0, 1e6, lo_open=True),
        _k("shaft_torsional_stiffness_MN_m_per_rad", "MN_m_per_rad", MN, 0.0, None,
           lo_open=True, allow_inf=True),
        _k("coupling_torsional_stiffness_MN_m_per_rad", "MN_m_per_rad", MN, 0.0, None,
           lo_open=True, allow_inf=True),
        _k("torsional_damping_ratio", "", 1.0, 0.0, 2.0),
    ),
    # operation modes, stops and brakes (rackdyn.rom.vehicle.braking)
    "braking": (
        _k("mode", kind="str", choices=("climb", "descent")),
        _k("event", kind="str", choices=("none", "coast", "service_stop", "emergency_stop")),
        _k("event_time_s", "s", 1.0, 0.0, 3600.0),
        _k("hold_time_s", "s", 1.0, 0.0, 3600.0),
        _k("brake", kind="str", choices=("electric", "pinion_shaft")),
        _k("stop_set_by", kind="str", choices=("deceleration", "brake_force")),
        _k("service_deceleration_m_per_s2", "m_per_s2", 1.0, 0.0, 5.0, lo_open=True),
        _k("service_build_up_time_s", "s", 1.0, 0.0, 30.0),
        _k("service_brake_force_kN", "kN", KN, 0.0, 1e4),
        _k("emergency_deceleration_m_per_s2", "m_per_s2", 1.0, 0.0, 5.0, lo_open=True),
        _k("emergency_build_up_time_s", "s", 1.0, 0.0, 30.0),
        _k("emergency_brake_force_kN", "kN", KN, 0.0, 1e4),
    ),
    # the rack entry: a sprung and damped entry piece (rackdyn.rom.route.rack_entry)
    "rack_entry": (
        _k("entry_teeth", "", 1.0, 0.0, 100.0, kind="int"),
        _k("piece_mass_kg", "kg", 1.0, 0.0, 1e4, lo_open=True),
        _k("piece_stiffness_MN_per_m", "MN_per_m", MN, 0.0, 1e5, lo_open=True),
        _k("piece_damping_kN_s_per_m", "kN_s_per_m", KN, 0.0, 1e5),
        _k("synchronisation_slip", "", 1.0, 0.0, 0.5),
        _k("handover_time_s", "s", 1.0, 0.0, 60.0, lo_open=True),
        _k("drive_time_constant_s", "s", 1.0, 0.0, 60.0, lo_open=True),
    ),
}


def _make_spec(section: str, name: str, doc: str, extra: tuple = ()) -> type:
    """Build the frozen dataclass of one section from the schema (attributes in SI).

    ``extra``: further ``(name, type, dataclasses.field(...))`` entries that are not file keys.
    """
    fields = []
    for key in SCHEMA[section]:
        typ = {"float": float, "int": int, "str": str, "bool": bool, "floats": tuple}[key.kind]
        fields.append((key.attr, typ))
    fields.extend(extra)
    lines = [doc, "", "Attributes (SI)", "---------------"]
    for key in SCHEMA[section]:
        unit = _SI_UNIT.get(key.unit, "-")
        lines.append(f"{key.attr} : {unit}  (file key ``{key.name}``)")
    cls = dataclasses.make_dataclass(name, fields, frozen=True)
    cls.__module__ = __name__
    cls.__qualname__ = name  # importable by name, so cases pickle (process pools, Dask)
    cls.__doc__ = "\n".join(lines)
    return cls


_SI_UNIT = {
    "mm": "m", "m": "m", "deg": "rad", "MN_per_m": "N/m", "GPa": "Pa", "kg": "kg",
    "kg_m2": "kg m^2", "kN_s_per_m": "N s/m", "kg_per_m3": "kg/m^3", "permille": "- (tan)",
    "kmh": "m/s", "s": "s", "MN": "N", "kN_m": "N m", "kN_m2": "N m^2", "N_per_kN": "N/kN",
    "percent": "%", "Hz": "Hz", "": "-", "cm2": "m^2", "cm4": "m^4", "kg_per_m": "kg/m",
    "HV": "HV", "um": "m", "mm2": "m^2", "MPa": "Pa", "km": "m", "years": "s",
    "pitch": "- (fraction of the pitch)", "MN_m_per_rad": "N m/rad",
    "m_per_s2": "m/s^2", "kN": "N", "kN_per_m": "N/m", "K": "K", "um_per_m_K": "1/K",
}

GearSpec = _make_spec(
    "gear", "GearSpec", "Pinion-rack tooth data (docs/theory/system.md).\n\n``size_key``: which of "
    "``module_mm`` and ``pitch_mm`` the case file gave (the writer writes that one);\n"
    "``pitch``: p = pi m (m).",
    extra=(("size_key", str, dataclasses.field(default="module_mm")),),
)
GearSpec.pitch = property(lambda self: math.pi * self.module, doc="Rack pitch p = pi m (m).")
RackSpec = _make_spec(
    "rack", "RackSpec", "The rack: its system, tooth count, bar below the root line and its "
    "lamellae (rackdyn.meshes.rack_systems)."
)
SupportSpec = _make_spec(
    "supports", "SupportSpec", "Discrete rack supports (fastenings on the sleepers)."
)
MaterialSpec = _make_spec(
    "material", "MaterialSpec", "Isotropic linear-elastic material of pinion and rack."
)
VehicleSpec = _make_spec(
    "vehicle", "VehicleSpec", "Vehicle masses, inertias, suspension and layout."
)
TrackSpec = _make_spec(
    "track", "TrackSpec", "Track, wheel-rail contact and rack placement."
)
OperationSpec = _make_spec(
    "operation", "OperationSpec", "Operating point, irregularity and time integration."
)
StiffnessSpec = _make_spec(
    "stiffness", "StiffnessSpec", "Discretisation of the stiffness methods."
)
StrengthSpec = _make_spec(
    "strength", "StrengthSpec", "Materials (ISO 6336-5), load factors and rack fasteners for "
    "the strength and life evaluation (rackdyn.rom.strength)."
)
TrafficSpec = _make_spec(
    "traffic", "TrafficSpec", "The line's traffic for damage per year: passages, the share of "
    "the line at each grade, climbing against descent (rackdyn.rom.strength.traffic)."
)
DriveTrainSpec = _make_spec(
    "drive_train", "DriveTrainSpec",
    "The drive train behind each pinion: pinion, shaft and coupling, reflected motor."
)
BrakingSpec = _make_spec(
    "braking", "BrakingSpec", "Operation mode (climb or descent), the event from it, brakes."
)
RackEntrySpec = _make_spec(
    "rack_entry", "RackEntrySpec", "The rack entry's sprung and damped entry piece and the "
    "drive's handover from adhesion to the rack (rackdyn.rom.route.rack_entry)."
)

_SPEC_CLASSES = {
    "gear": GearSpec, "rack": RackSpec, "supports": SupportSpec, "material": MaterialSpec,
    "vehicle": VehicleSpec, "track": TrackSpec, "operation": OperationSpec,
    "stiffness": StiffnessSpec, "strength": StrengthSpec, "traffic": TrafficSpec,
    "drive_train": DriveTrainSpec, "braking": BrakingSpec, "rack_entry": RackEntrySpec,
}


@dataclass(frozen=True)
class Case:
    """A whole case: every section, SI inside. Build it with :func:`load_case`."""

    gear: GearSpec
    rack: RackSpec
    supports: SupportSpec
    material: MaterialSpec
    vehicle: VehicleSpec
    track: TrackSpec
    operation: OperationSpec
    stiffness: StiffnessSpec
    strength: StrengthSpec
    traffic: TrafficSpec
    drive_train: DriveTrainSpec
    braking: BrakingSpec
    rack_entry: RackEntrySpec
    source: str = "<default>"

    @property
    def speed_varies(self) -> bool:
        """Whether the case's runs change speed: a ``[braking]`` event (a coast or a stop). A
        speed ramp is a run's own (rackdyn.rom.dynamics.simulate.simulate_batch)."""
        return self.braking.event != "none"

    @property
    def time_step(self) -> float:
        """The explicit time step of the case's runs [s]: :meth:`track_time_step` of
        :attr:`speed_varies`."""
        return self.track_time_step(self.speed_varies)

    @property
    def time_step_key(self) -> str:
        """The file key of :attr:`time_step` (named in a refusal of the step)."""
        return self.track_time_step_key(self.speed_varies)

    def track_time_step(self, variable_speed: bool = False) -> float:
        """The explicit time step [s] of a run on the case's track model: ``[operation]
        time_step_s`` on the flexible track; on the lumped track ``lumped_time_step_s``, or
        for a run whose speed varies (a coast, a stop, a speed ramp) the smaller of it and
        ``lumped_variable_speed_time_step_s``.

        Why two steps for the lumped track: each model's stability limit differs
        (docs/theory/dynamics.md, "A time step per track model"), and the lumped track's
        falls at low speed, where the creep states stiffen (1.36e-4 s standing still against
        1.86e-4 s at the default sweeps' slowest point, 10 km/h): its constant-speed step
        would be refused for a stop. The flexible track's step holds standing still."""
        return self._track_step(variable_speed)[0]

    def track_time_step_key(self, variable_speed: bool = False) -> str:
        """The file key of :meth:`track_time_step` (named in a refusal of the step)."""
        return f"[operation] {self._track_step(variable_speed)[1]}"

    def _track_step(self, variable_speed: bool) -> tuple[float, str]:
        """(step [s], its key in ``[operation]``) of :meth:`track_time_step`."""
        op = self.operation
        if self.track.model != "lumped":
            return op.time_step, "time_step_s"
        if variable_speed and op.lumped_variable_speed_time_step < op.lumped_time_step:
            return op.lumped_variable_speed_time_step, "lumped_variable_speed_time_step_s"
        return op.lumped_time_step, "lumped_time_step_s"

    def replace(self, section: str, **changes: Any) -> Case:
        """A copy with SI attribute values of one section changed (validated again).

        The face width is the sum of the lamella thicknesses: a new ``gear`` face width
        scales every lamella's thickness with it (the lamellae keep their shares).
        """
        return self.replace_sections({section: changes})

    def replace_sections(self, changes: Mapping[str, Mapping[str, Any]]) -> Case:
        """A copy with SI attribute values of several sections changed, validated once
        (``{"rack": {"lamellae": 1, ...}, "gear": {...}}``)."""
        changes = {sec: dict(ch) for sec, ch in changes.items()}
        if "face_width" in changes.get("gear", {}) and \
                "lamella_thickness" not in changes.get("rack", {}):
            scale = changes["gear"]["face_width"] / self.gear.face_width
            changes.setdefault("rack", {})["lamella_thickness"] = tuple(
                t * scale for t in self.rack.lamella_thickness)
        specs = {sec: dataclasses.replace(getattr(self, sec), **ch)
                 for sec, ch in changes.items()}
        return _checked(dataclasses.replace(self, **specs))

    def to_toml_dict(self) -> dict[str, dict[str, Any]]:
        """The case as file values (units of the key names)."""
        out: dict[str, dict[str, Any]] = {}
        for section, keys in SCHEMA.items():
            spec = getattr(self, section)
            out[section] = {key.name: _to_file(key, getattr(spec, key.attr)) for key in keys}
        if self.gear.size_key == "pitch_mm":  # written as given: a rack named by its pitch
            gear = out["gear"]
            out["gear"] = {("pitch_mm" if k == "module_mm" else k):
                           (_to_file(PITCH_KEY, self.gear.pitch) if k == "module_mm" else v)
                           for k, v in gear.items()}
        return out


def _to_file(key: Key, value: Any) -> Any:
    if key.kind in ("str", "bool", "int"):
        return value
    if key.kind == "floats":
        return [round(v / key.scale, 12) for v in value]
    return value if math.isinf(value) else round(value / key.scale, 12)


def _convert(section: str, key: Key, value: Any) -> Any:
    """Check one file value against its key and convert it to SI."""
    where = f"[{section}] {key.name} = {value!r}"
    if key.kind == "str":
        if not isinstance(value, str) or value not in key.choices:
            raise CaseError(f"{where}: must be {key.allowed()}")
        return value
    if key.kind == "bool":
        if not isinstance(value, bool):
            raise CaseError(f"{where}: must be true or false")
        return value
    if key.kind == "floats":
        if not isinstance(value, list) or not value:
            raise CaseError(f"{where}: must be a non-empty list of numbers")
        return tuple(_convert_number(where, key, v) for v in value)
    return _convert_number(where, key, value)


def _convert_number(where: str, key: Key, value: Any) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{where}: expected {key.allowed()}, got text or another type")
    if key.kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise CaseError(f"{where}: must be {key.allowed()}")
        value = int(value)
    if isinstance(value, float) and math.isnan(value):
        raise CaseError(f"{where}: nan is not allowed; must be {key.allowed()}")
    if isinstance(value, float) and math.isinf(value):
        if key.allow_inf and value > 0:
            return math.inf
        raise CaseError(f"{where}: must be finite, {key.allowed()}")
    bad_lo = key.lo is not None and (value <= key.lo if key.lo_open else value < key.lo)
    bad_hi = key.hi is not None and (value >= key.hi if key.hi_open else value > key.hi)
    if bad_lo or bad_hi:
        raise CaseError(f"{where}: out of range; must be {key.allowed()}")
    return value if key.kind == "int" else float(value) * key.scale


_KALKER_NOTE = (" (removed: Kalker's creep coefficients now follow from the contact, set "
                "wheel_profile_radius_m and rail_profile_radius_m instead)")
_REMOVED_KEYS = {key: _KALKER_NOTE for key in (
    "creep_longitudinal_MN", "creep_lateral_MN", "creep_spin_lateral_kN_m", "creep_spin_kN_m2")}
"""Keys of earlier versions, with what replaces them (named in the unknown-key message)."""


def _suggest(name: str, allowed: list[str]) -> str:
    close = difflib.get_close_matches(name, allowed, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def parse_case(data: Mapping[str, Any], source: str = "<dict>", base: Case | None = None) -> Case:
    """Build a validated :class:`Case` from TOML data.

    Sections and keys that are absent take the value of ``base`` (the embedded default when
    ``base`` is None); unknown sections or keys are refused.
    """
    return _parse(data, source, _default_values() if base is None else base.to_toml_dict())


def _default_values() -> dict[str, dict[str, Any]]:
    """The default case's file values, made once per process: the values every case file's
    left-out keys take (read, never changed, by :func:`_parse`)."""
    global _DEFAULT_VALUES
    if _DEFAULT_VALUES is None:
        _DEFAULT_VALUES = default_case().to_toml_dict()
    return _DEFAULT_VALUES


_DEFAULT_VALUES: dict[str, dict[str, Any]] | None = None


#: ``[gear] pitch_mm``: the pitch p = pi m, accepted in place of ``module_mm`` (exactly one of
#: the two); the range is the module's times pi.
PITCH_KEY = Key("pitch_mm", "mm", MM, 0.5 * math.pi, 200.0 * math.pi)

#: Keys a file may give in place of a schema key: (section, key) -> the key it replaces.
ALTERNATIVE_KEYS = {("gear", "pitch_mm"): "module_mm"}


def _resolve(data: Mapping[str, Any], base_values: dict | None) -> dict:
    """The file's data with the rack preset, the tooth size and the face width resolved.

    * ``[rack] system``, when the file gives it, fills every key of its preset
      (:data:`rackdyn.meshes.rack_systems.PRESETS`) that the file does not give;
    * ``[gear] module_mm`` and ``pitch_mm``: exactly one; a file that gives neither (nor a
      preset) takes the base case's;
    * ``[gear] face_width_mm`` left out while the lamella thicknesses are given (by the file or
      its preset) is their sum.
    """
    out = {sec: dict(v) for sec, v in data.items() if isinstance(v, Mapping)}
    gear, rack = out.setdefault("gear", {}), out.setdefault("rack", {})
    if "module_mm" in gear and "pitch_mm" in gear:
        raise CaseError(
            f"[gear] module_mm = {gear['module_mm']!r} and pitch_mm = {gear['pitch_mm']!r}: "
            "give exactly one of the two (pitch = pi x module)"
        )
    system = rack.get("system")
    if isinstance(system, str) and system in PRESETS:
        lam = rack.get("lamellae")
        ok = isinstance(lam, int) and not isinstance(lam, bool) and 1 <= lam <= MAX_LAMELLAE
        for sec, values in preset_values(system, lam if ok else None).items():
            given = out[sec]
            for key, value in values.items():
                if key in ("module_mm", "pitch_mm") and ("module_mm" in given
                                                         or "pitch_mm" in given):
                    continue
                given.setdefault(key, value)
    if "module_mm" not in gear and "pitch_mm" not in gear and base_values is not None:
        size = "pitch_mm" if "pitch_mm" in base_values["gear"] else "module_mm"
        gear[size] = base_values["gear"][size]
    thick = rack.get("lamella_thickness_mm")
    if ("face_width_mm" not in gear and isinstance(thick, list) and thick
            and all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in thick)):
        gear["face_width_mm"] = float(sum(thick))
    return out


def _parse(data: Mapping[str, Any], source: str, base_values: dict | None) -> Case:
    """Parse TOML data; missing keys come from ``base_values`` or are an error if None."""
    specs = {}
    for section in data:
        if section not in SCHEMA:
            raise CaseError(
                f"unknown section [{section}]{_suggest(section, list(SCHEMA))}; "
                f"allowed sections: {', '.join(SCHEMA)}"
            )
        if not isinstance(data[section], Mapping):
            raise CaseError(f"[{section}] must be a table of keys, got {data[section]!r}")
    data = _resolve(data, base_values)
    for section, keys in SCHEMA.items():
        given = dict(data.get(section, {}))
        names = [k.name for k in keys]
        alternatives = {alt: key for (sec, alt), key in ALTERNATIVE_KEYS.items()
                        if sec == section}
        for name in given:
            if name not in names and name not in alternatives:
                allowed = names + list(alternatives)
                raise CaseError(
                    f"unknown key [{section}] {name}{_suggest(name, allowed)}"
                    f"{_REMOVED_KEYS.get(name, '')}; allowed keys: {', '.join(allowed)}"
                )
        values = {}
        for key in keys:
            if section == "gear" and key.name == "module_mm" and "pitch_mm" in given:
                values[key.attr] = _convert(section, PITCH_KEY, given["pitch_mm"]) / math.pi
                values["size_key"] = "pitch_mm"
                continue
            if key.name in given:
                raw = given[key.name]
            elif base_values is not None:
                raw = base_values[section][key.name]
            else:
                raise CaseError(f"[{section}] {key.name} is missing; must be {key.allowed()}")
            values[key.attr] = _convert(section, key, raw)
        specs[section] = _SPEC_CLASSES[section](**values)
    return _checked(Case(**specs, source=source))


def _checked(case: Case) -> Case:
    """Cross-field checks (geometry, supports, operation)."""
    op = case.operation
    if op.irregularity_min_wavelength >= op.irregularity_max_wavelength:
        raise CaseError(
            f"[operation] irregularity_min_wavelength_m = {op.irregularity_min_wavelength:g} "
            f"must be below irregularity_max_wavelength_m = {op.irregularity_max_wavelength:g}"
        )
    sup, rack = case.supports, case.rack
    pitch = math.pi * case.gear.module
    length = rack.teeth * pitch
    last = sup.first_support + (sup.count - 1) * sup.spacing
    if last > length + GEOMETRY_TOLERANCE:
        raise CaseError(
            f"[supports] count = {sup.count} at spacing_mm = {sup.spacing / MM:g} from "
            f"first_support_mm = {sup.first_support / MM:g} puts the last support at "
            f"{last / MM:g} mm, beyond the rack segment end at {length / MM:g} mm "
            f"({rack.teeth} teeth x pitch {pitch / MM:g} mm; allowed: up to "
            f"{GEOMETRY_TOLERANCE / MM:g} mm beyond it, the geometry tolerance)"
        )
    _check_rack(case)
    if sup.patch_length >= sup.spacing:
        raise CaseError(
            f"[supports] patch_length_mm = {sup.patch_length / MM:g} must be shorter than "
            f"spacing_mm = {sup.spacing / MM:g}"
        )
    check_gear_geometry(case)
    _check_drive(case)
    _check_traffic(case)
    _check_descent(case)
    return case


def _check_traffic(case: Case) -> None:
    """Cross-field checks of [traffic] and of the rack's root radius in [strength].

    * ``grade_share`` gives the share of the line at each grade of ``grade_permille``: one
      share per grade, together 1 (within 1e-9).
    * The rack's root fillet must fit in the bottom clearance below the pinion's tip:
      rho (1 - sin a) <= c* m, i.e. ``rack_root_radius_coefficient`` <= c* / (1 - sin a).
    """
    t, st, g = case.traffic, case.strength, case.gear
    if len(t.grade_share) != len(t.grade):
        raise CaseError(
            f"[traffic] grade_share has {len(t.grade_share)} values for "
            f"{len(t.grade)} values of grade_permille; must give one share per grade"
        )
    total = math.fsum(t.grade_share)
    if abs(total - 1.0) > 1e-9:
        raise CaseError(
            f"[traffic] grade_share = {list(t.grade_share)!r} sums to {total:.12g}; the shares "
            "of the line at each grade must sum to 1"
        )
    limit = g.clearance_coefficient / (1.0 - math.sin(g.pressure_angle))
    if st.rack_root_radius_coefficient > limit + 1e-12:
        raise CaseError(
            f"[strength] rack_root_radius_coefficient = {st.rack_root_radius_coefficient:g} "
            f"does not fit the bottom clearance; must be <= c* / (1 - sin a) = {limit:.4g} "
            f"([gear] clearance_coefficient = {g.clearance_coefficient:g})"
        )


def _check_rack(case: Case) -> None:
    """Cross-field checks of the rack system and its lamellae ([rack] keys; see
    :mod:`rackdyn.meshes.rack_systems`).

    * the system allows the lamella count (Strub, Riggenbach, Von Roll: one; Abt: 1 to 3);
    * one thickness per lamella, and ``[gear] face_width_mm`` is their sum (within
      :data:`~rackdyn.meshes.geometry.GEOMETRY_TOLERANCE`);
    * one lamella has no stagger (0) and no disc coupling (inf): there is nothing to offset
      and no other disc to share the load with;
    * a ladder rack (Riggenbach): its rungs and cheeks fit
      (:func:`~rackdyn.meshes.rack_systems.check_ladder`).
    """
    rack, g = case.rack, case.gear
    allowed = PRESETS[rack.system].lamellae
    if rack.lamellae not in allowed:
        raise CaseError(
            f"[rack] lamellae = {rack.lamellae} is not allowed with system = "
            f"{rack.system!r}; allowed: {' or '.join(str(n) for n in sorted(allowed))}"
        )
    t = rack.lamella_thickness
    if len(t) != rack.lamellae:
        raise CaseError(
            f"[rack] lamella_thickness_mm = {[v / MM for v in t]!r} gives {len(t)} "
            f"thickness(es) for lamellae = {rack.lamellae}; allowed: one per lamella"
        )
    if abs(sum(t) - g.face_width) > GEOMETRY_TOLERANCE:
        raise CaseError(
            f"[gear] face_width_mm = {g.face_width / MM:g} must be the sum of [rack] "
            f"lamella_thickness_mm = {[v / MM for v in t]!r} ({sum(t) / MM:g} mm, within "
            f"{GEOMETRY_TOLERANCE / MM:g} mm, the geometry tolerance); leave face_width_mm "
            f"out and it follows from the lamellae"
        )
    if rack.lamellae == 1 and rack.lamella_stagger != 0.0:
        raise CaseError(
            f"[rack] lamella_stagger_pitch = {rack.lamella_stagger:g} is not allowed with "
            "lamellae = 1 (no lamella to offset); allowed: 0"
        )
    if rack.lamellae == 1 and not math.isinf(rack.disc_torsional_stiffness):
        raise CaseError(
            f"[rack] disc_torsional_stiffness_MN_m_per_rad = "
            f"{rack.disc_torsional_stiffness / MN:g} is not allowed with lamellae = 1 (one "
            "disc shares its load with no other; the drive's own torsion is not the mesh's); "
            "allowed: inf"
        )
    if rack.system == "riggenbach":  # the ladder's rungs and cheeks
        check_ladder(case)
    errors = (rack.joint_pitch_tolerance, rack.temperature_difference, rack.height_tolerance,
              rack.lateral_tolerance)
    bar_teeth = round(rack.bar_length / g.pitch)  # read only with a rack error set
    if any(errors) and abs(bar_teeth * g.pitch - rack.bar_length) > GEOMETRY_TOLERANCE:
        raise CaseError(
            f"[rack] bar_length_mm = {rack.bar_length / MM:g} is not a whole number of pitches "
            f"({g.pitch / MM:.6g} mm; nearest {bar_teeth} x = {bar_teeth * g.pitch / MM:.6g} "
            f"mm, the geometry tolerance {GEOMETRY_TOLERANCE / MM:g} mm): a bar ends in a tooth "
            "space; allowed: a multiple of the pitch from 2100 to 3600 mm")


def _check_drive(case: Case) -> None:
    """Cross-field checks of the drive configuration (keys of [vehicle], see the TOML file).

    * ``adhesion_share`` is the share of the tractive force on the driven wheels in
      ``traction_mode = "mixed"`` only: strictly between 0 and 1 there, 0 otherwise.
    * A pinion on the bogie frame must lie within the wheelbase:
      |pinion_offset| <= wheelbase / (2 n) for n pinions per bogie (they are spaced by
      wheelbase / n about the offset).
    * The pinion centre height is not a key of its own: a pinion on the bogie frame meshes
      with the rack at its pitch circle, so its centre lies at rack_pitch_line_height + m z / 2
      (:func:`rackdyn.rom.vehicle.bodies.pinion_centre_height`); a second key would only have to
      agree with those two. An axle-mounted pinion sits at the axle height (wheel radius).
    * Axle-mounted pinions move from the bogie frame to the wheelsets (pinion_mass each):
      the bogie must keep a positive mass.
    """
    v = case.vehicle
    share = v.adhesion_share
    if v.traction_mode == "mixed" and not 0.0 < share < 1.0:
        raise CaseError(
            f"[vehicle] adhesion_share = {share:g} is not allowed with traction_mode = "
            "'mixed'; must be strictly between 0 and 1 (0: use 'rack', 1: use 'adhesion')"
        )
    if v.traction_mode != "mixed" and share != 0.0:
        raise CaseError(
            f"[vehicle] adhesion_share = {share:g} is not allowed with traction_mode = "
            f"{v.traction_mode!r}; must be 0 (the share is only used by 'mixed')"
        )
    n = max(v.pinions_per_bogie, 1)
    if v.pinion_mounting == "bogie":
        limit = v.bogie_wheelbase / (2 * n)
        if abs(v.pinion_offset) > limit + 1e-12:
            raise CaseError(
                f"[vehicle] pinion_offset_m = {v.pinion_offset:g} puts a pinion outside the "
                f"bogie (bogie_wheelbase_m = {v.bogie_wheelbase:g}, pinions_per_bogie = "
                f"{v.pinions_per_bogie}); must be between {-limit:g} and {limit:g}"
            )
    elif v.pinion_mass * n >= v.bogie_mass:
        raise CaseError(
            f"[vehicle] pinion_mass_kg = {v.pinion_mass:g} x pinions_per_bogie = "
            f"{v.pinions_per_bogie} is not allowed with pinion_mounting = 'axle'; must be "
            f"below bogie_mass_kg = {v.bogie_mass:g} (the pinions move to the wheelsets)"
        )


def _check_descent(case: Case) -> None:
    """Cross-field checks of the descent keys (docs/guide/descent.md).

    * ``[gear] backlash_mm`` (circumferential, at the pitch line) must be smaller than the
      tooth space there: the rack's space at the pinion's rolling line is the pinion's
      zero-backlash tooth thickness s = m (pi/2 + 2 x tan alpha); a backlash j_t >= s would
      leave the pinion tooth no thickness.
    * ``[drive_train] pinion_own_inertia_kg_m2`` must be below ``[vehicle]
      pinion_inertia_kg_m2`` (pinion plus reflected drive): the rest is the reflected motor
      and gearbox inertia, which must be positive.
    * ``[vehicle] anti_climb_clearance_mm`` must be below the working depth 2 h_a* m (pinion
      and rack addenda): a stop with more clearance would act only after the teeth have
      parted.
    """
    gear, v = case.gear, case.vehicle
    m, a = gear.module, gear.pressure_angle
    space = m * (math.pi / 2.0 + 2.0 * gear.profile_shift_coefficient * math.tan(a))
    if gear.backlash >= space:
        raise CaseError(
            f"[gear] backlash_mm = {gear.backlash / MM:g} is not allowed: it is not smaller "
            f"than the tooth space at the pitch line, {space / MM:.4g} mm (the pinion's "
            "zero-backlash tooth thickness m (pi/2 + 2 x tan alpha)); must be >= 0 and below "
            f"{space / MM:.4g} mm"
        )
    own = case.drive_train.pinion_own_inertia
    if own >= v.pinion_inertia:
        raise CaseError(
            f"[drive_train] pinion_own_inertia_kg_m2 = {own:g} is not allowed with [vehicle] "
            f"pinion_inertia_kg_m2 = {v.pinion_inertia:g} (pinion plus reflected drive); must "
            "be below it (the rest is the reflected motor and gearbox inertia)"
        )
    depth = 2.0 * gear.addendum_coefficient * m
    if v.anti_climb_device != "none" and v.anti_climb_clearance >= depth:
        raise CaseError(
            f"[vehicle] anti_climb_clearance_mm = {v.anti_climb_clearance / MM:g} is not "
            f"allowed: the working depth of the teeth is {depth / MM:.4g} mm (2 h_a* m), so "
            "the stop would act only after the pinion has climbed out; must be below "
            f"{depth / MM:.4g} mm"
        )


def schema_key(dotted: str) -> Key:
    """The schema entry of a dotted file key such as ``"supports.spacing_mm"``.

    Raises :class:`CaseError` naming the key (with the nearest allowed name) if there is none.
    """
    section, sep, name = str(dotted).partition(".")
    if not sep or section not in SCHEMA:
        raise CaseError(
            f"unknown key {dotted!r}{_suggest(section, list(SCHEMA))}: a key is "
            f"'section.name' with section one of {', '.join(SCHEMA)}"
        )
    for key in SCHEMA[section]:
        if key.name == name:
            return key
    if (section, name) == ("gear", "pitch_mm"):
        return PITCH_KEY
    names = [k.name for k in SCHEMA[section]] + [a for (s, a) in ALTERNATIVE_KEYS if s == section]
    raise CaseError(
        f"unknown key {dotted!r}{_suggest(name, names)}; allowed keys of [{section}]: "
        f"{', '.join(names)}"
    )


def with_overrides(case: Case, overrides: Mapping[str, Any], source: str | None = None) -> Case:
    """A new validated :class:`Case`: ``case`` with dotted file keys set to file values.

    ``overrides`` maps keys such as ``"supports.spacing_mm"`` to values in the key's unit
    (600.0 for 0.6 m). The result passes every check of :func:`load_case` again, so an
    override that breaks a cross-field rule is refused with that rule's message.
    """
    data = case.to_toml_dict()
    given = set()
    for dotted, value in overrides.items():
        schema_key(dotted)
        section, _, name = dotted.partition(".")
        data[section][name] = value
        given.add((section, name))
    base = case.to_toml_dict()
    for (section, name), other in ALTERNATIVE_KEYS.items():  # the other key of a pair goes
        for a, b in ((name, other), (other, name)):
            if (section, a) in given and (section, b) not in given:
                data[section].pop(b, None)
    if ("rack", "system") in given:  # a new system's preset fills what is not overridden
        for section, values in preset_values(data["rack"]["system"]
                                             if data["rack"]["system"] in PRESETS
                                             else "strub").items():
            for name in values:
                if (section, name) not in given:
                    data[section].pop(name, None)
        if not given & {("gear", "module_mm"), ("gear", "pitch_mm")}:
            data["gear"].pop("module_mm", None)
            data["gear"].pop("pitch_mm", None)
        if ("gear", "face_width_mm") not in given:
            data["gear"].pop("face_width_mm", None)
    if ("rack", "lamella_thickness_mm") in given and ("gear", "face_width_mm") not in given:
        data["gear"].pop("face_width_mm", None)  # follows from the lamellae
    if ("gear", "face_width_mm") in given and ("rack", "lamella_thickness_mm") not in given:
        width = data["gear"]["face_width_mm"]
        if isinstance(width, (int, float)) and not isinstance(width, bool):
            shares = base["rack"]["lamella_thickness_mm"]
            total = sum(shares)
            data["rack"]["lamella_thickness_mm"] = [t / total * width for t in shares]
    return _parse(data, case.source if source is None else source, None)


def default_case_text() -> str:
    """The embedded default case file (the study's case) as TOML text."""
    source = resources.files("rackdyn.meshes").joinpath("default_case.toml")
    return source.read_text(encoding="utf-8")


_DEFAULT: Case | None = None


def default_case() -> Case:
    """The study's case (docs/theory/system.md), parsed from the embedded TOML file."""
    global _DEFAULT
    if _DEFAULT is None:
        data = tomllib.loads(default_case_text())
        _DEFAULT = _parse(data, "<default>", None)
    return _DEFAULT


def load_case(path: str | os.PathLike | None = None) -> Case:
    """Load and validate a case file; ``None`` gives the embedded default.

    Keys that the file leaves out take the default case's values, so a case file may hold
    only what differs from the study.
    """
    if path is None:
        return default_case()
    return parse_case(read_toml(path, "case file", CaseError), source=str(path))


def write_case(case: Case | None, path: str | os.PathLike) -> None:
    """Write a case as a TOML file (the default case is written with its comments)."""
    if case is None or case is default_case():
        atomic_write_text(path, default_case_text())
        return
    atomic_write_text(path, dumps_toml(case.to_toml_dict()))


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return ("-inf" if value < 0 else "inf") if math.isinf(value) else repr(value)
    return str(value)


def dumps_toml(data: Mapping[str, Mapping[str, Any]]) -> str:
    """Serialise a two-level mapping of sections to TOML text."""
    lines = []
    for section, values in data.items():
        lines.append(f"[{section}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in values.items())
        lines.append("")
    return "\n".join(lines)
