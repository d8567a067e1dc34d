"""Drive configurations in the report: the configuration table and the frame/axle sweep.

Two results (the report, rackdyn.app.report, calls :func:`add_drive_section`):

1. **Configuration table** (:func:`configuration_table`): for each drive configuration of
   :data:`CONFIGURATIONS` at 50 and 250 permille, the mean mesh force per pinion and the axle
   load transfer (leading minus trailing wheelset load of each bogie) from the hand statics
   (rackdyn.rom.vehicle.drive.drive_statics) and from the model's static equilibrium on smooth
   track (the full nonlinear model, rackdyn.rom.dynamics.equilibrium), the adhesion use of the
   driven wheels X / (mu N), and the study's mean mesh force beside them;
   :func:`study_position_text` says in words where the study's value falls. The configurations
   are fixed, round choices (one or two pinions, frame or axle, 25 % and 50 % adhesion
   share): nothing is fitted to the study; the adhesion share that would reproduce the
   study's force is computed and stated, never used as an input.
2. **Frame- against axle-mounted pinion** (:func:`mounting_speed_sweep`): the case's speed
   sweep at its grade for the case's drive with the pinion on the bogie frame and on the
   leading axle: mesh force RMS, pinion angular acceleration RMS and the wheel-rail vertical
   force RMS (all about the mean; rackdyn.rom.analysis.statistics.rms_about_mean), same irregularity
   sample and stiffness series.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from rackdyn.meshes.case import Case
from rackdyn.rom.analysis.statics import static_channels
from rackdyn.rom.constants import GRAVITY
from rackdyn.rom.vehicle.drive import adhesion_limit_grade, drive_statics

__all__ = [
    "CONFIGURATIONS",
    "COLUMN_INDICES",
    "add_drive_section",
    "case_rows",
    "configuration_table",
    "mounting_speed_sweep",
    "study_position_text",
]

#: (label, [vehicle] changes in SI attribute names) of the configurations in the table.
CONFIGURATIONS = (
    ("rack, 1 pinion/bogie, frame", {}),
    ("rack, 2 pinions/bogie, frame", {"pinions_per_bogie": 2}),
    ("rack, 1 pinion/bogie, leading axle", {"pinion_mounting": "axle"}),
    ("rack, 1 pinion/bogie, trailing axle", {"pinion_mounting": "axle",
                                             "pinion_axle": "trailing"}),
    ("rack, 2 pinions/bogie, both axles", {"pinion_mounting": "axle", "pinions_per_bogie": 2}),
    ("mixed 25 % adhesion, 1 pinion/bogie, frame", {"traction_mode": "mixed",
                                                    "adhesion_share": 0.25}),
    ("mixed 50 % adhesion, 1 pinion/bogie, frame", {"traction_mode": "mixed",
                                                    "adhesion_share": 0.5}),
    ("adhesion only (4 driven wheelsets)", {"traction_mode": "adhesion"}),
)

_BASE = {"pinion_mounting": "bogie", "pinions_per_bogie": 1, "pinion_offset": 0.0,
         "traction_mode": "rack", "adhesion_share": 0.0, "driven_wheelsets_per_bogie": 2}


def _variant(case: Case, changes: dict) -> Case:
    return case.replace("vehicle", **{**_BASE, **changes})


def _pinion_mean(values, variable: str) -> float:
    """Mean of a per-pinion variable of a static state (NaN without pinions)."""
    if variable not in values:
        return math.nan
    return float(values[variable].mean())


def _wheelset_loads(values) -> list[float]:
    """Wheelset loads [N], front to rear, of a static state (sum over the sides)."""
    return [float(v) for v in values["wheel_vertical_force"].sum("side").values]


def _adhesion_use(values, friction: float) -> float:
    """Largest |F_x| / (mu P) over the eight wheels of a static state [-]."""
    use = abs(values["wheel_longitudinal_force"]) / (friction * values["wheel_vertical_force"])
    return float(use.max())


def configuration_table(case: Case, stiffness, study_mean: dict | None = None,
                        grades_permille=(50.0, 250.0), speed: float | None = None,
                        workers: int = 1):
    """The configuration table (one row per configuration and grade; see the module docstring).

    Parameters
    ----------
    case : Case
        Base case; each configuration changes only the drive keys of :data:`CONFIGURATIONS`.
    stiffness
        Mesh stiffness for the model's statics (series, table or N/m).
    study_mean : dict, optional
        The study's mean mesh force [N] by grade [permille].
    grades_permille : sequence of float
    speed : float, optional
        [m/s]; default the case's.
    workers : int
        Processes for the model's statics of the configurations (rackdyn.rom.parallel.
        map_tasks; the values do not depend on it).

    Returns
    -------
    pandas.DataFrame
        Indexed by (configuration, grade_permille); forces in kN, transfer also in % of
        P0 = m g cos(theta) / 4, adhesion use X / (mu N) [-] of the most-used driven wheelset
        (hand) and of the most-used wheel (model).
    """
    from rackdyn.rom.parallel import map_tasks

    speed = case.operation.speed if speed is None else speed
    variants = {label: _variant(case, changes) for label, changes in CONFIGURATIONS}
    limits = {label: adhesion_limit_grade(var) for label, var in variants.items()}
    jobs = [((label, g), variants[label], stiffness, g * 1e-3, speed)
            for label in variants for g in grades_permille if g * 1e-3 <= limits[label]]
    statics: dict = {}
    map_tasks(_tagged_statics, jobs, lambda r: statics.update([r]),
              workers=max(1, min(int(workers or 1), len(jobs))))
    rows = []
    for label, var in variants.items():
        limit = limits[label]
        for g in grades_permille:
            grade = g * 1e-3
            hand = drive_statics(var, grade)
            p0 = var.vehicle.car_body_mass + 2 * var.vehicle.bogie_mass \
                + 4 * var.vehicle.wheelset_mass
            p0 *= GRAVITY * math.cos(math.atan(grade)) / 4.0
            row = {"configuration": label, "grade_permille": g,
                   "mesh_force_mean_hand_kN": hand.mesh_force / 1e3}
            model = statics.get((label, g))  # None above the adhesion limit: refused
            if model is not None:
                row["mesh_force_mean_model_kN"] = _pinion_mean(model, "mesh_force") / 1e3
            else:
                row["mesh_force_mean_model_kN"] = math.nan
            if study_mean and g in study_mean:
                row["study_mesh_force_mean_kN"] = study_mean[g] / 1e3
                row["ratio_to_study"] = (hand.mesh_force / study_mean[g] if hand.mesh_force
                                         else math.nan)
            loads = _wheelset_loads(model) if model is not None else [math.nan] * 4
            row["adhesion_use_model_X_over_mu_N"] = (
                _adhesion_use(model, var.track.friction_coefficient) if model is not None
                else math.nan)
            for name, i in (("front", 0), ("rear", 1)):
                row[f"axle_load_transfer_{name}_bogie_hand_kN"] = hand.transfer[i] / 1e3
                row[f"axle_load_transfer_{name}_bogie_model_kN"] = (
                    loads[2 * i] - loads[2 * i + 1]) / 1e3
                row[f"axle_load_transfer_{name}_bogie_percent_of_P0"] = \
                    100.0 * hand.transfer[i] / p0
            row["least_wheelset_load_percent_of_P0"] = 100.0 * min(hand.wheelset_loads) / p0
            row["adhesion_use_X_over_mu_N"] = hand.adhesion_utilisation
            row["adhesion_limit_grade_permille"] = 1e3 * limit
            row["refused"] = grade > limit
            rows.append(row)
    return pd.DataFrame(rows).set_index(["configuration", "grade_permille"])


def _tagged_statics(tag, case: Case, stiffness, grade: float, speed: float):
    """(tag, the model's static channels) of one configuration and grade (a pool task)."""
    return tag, static_channels(case, stiffness, grade, speed)


def study_position_text(table: pd.DataFrame, study_mean: dict) -> str:
    """Where the study's mean mesh force falls among the configurations, in words."""
    parts = []
    rack1 = CONFIGURATIONS[0][0]
    for g, ref in sorted(study_mean.items()):
        sub = table.xs(g, level="grade_permille")
        sub = sub[(sub.mesh_force_mean_hand_kN > 0) & ~sub.refused]
        vals = sub.mesh_force_mean_hand_kN * 1e3
        below, above = vals[vals <= ref], vals[vals > ref]
        where = []
        for side, got, pick in (("above", below, below.max()), ("below", above, above.min())):
            if not got.empty:
                names = " = ".join(f"'{n}'" for n in got.index[np.isclose(got, pick)])
                where.append(f"{side} {names} ({pick / 1e3:.2f} kN)")
        share = 1.0 - ref / (sub.loc[rack1, "mesh_force_mean_hand_kN"] * 1e3)
        parts.append(
            f"At {g:g} permille the study's {ref / 1e3:.1f} kN lies {' and '.join(where)}; "
            f"with one pinion per bogie it would need the wheels to pull {100 * share:.0f} % "
            "of the grade force and running resistance by adhesion")
    return (". ".join(parts) + ". Two pinions per bogie would halve the rack-only force, "
            "well below the study. The study does not say its drive, so the default stays "
            "rack-only with one pinion on the bogie frame; no share is fitted.")


#: Variables the mounting sweep reads (RMS about the mean); only these are recorded.
_MOUNTING_VARIABLES = ("mesh_force", "pinion_angular_acceleration", "wheel_vertical_force")


#: The mounting sweep's columns as sweep indices (quantity, scale from its SI unit): both
#: take them from rackdyn.rom.analysis.indices' pinion_rms and wheel_vertical_rms, so a sweep
#: of the case itself gives the rows of the mounting that is the case (:func:`case_rows`).
COLUMN_INDICES = {
    "mesh_force_rms_kN": ("mesh_force_rms", 1e-3),
    "pinion_angular_acceleration_rms_rad_per_s2": ("pinion_angular_acceleration_rms", 1.0),
    "wheel_vertical_force_rms_kN": ("wheel_vertical_force_rms", 1e-3),
    "wheel_vertical_force_rms_max_kN": ("wheel_vertical_force_rms_max", 1e-3),
    "wheel_vertical_force_rms_wheelset_1_kN": ("wheel_vertical_force_rms_wheelset_1", 1e-3),
}


def _mounting_rows(case: Case, stiffness, grade, speeds, duration) -> list[dict]:
    """The columns of :func:`mounting_speed_sweep` per speed for one mounting's runs (a pool
    task): the indices' RMS values about the mean of the recorded variables."""
    from rackdyn.rom.analysis.indices import pinion_rms, wheel_vertical_rms
    from rackdyn.rom.dynamics.simulate import simulate_batch

    results = simulate_batch(case, stiffness, grades=grade, speeds=speeds, duration=duration,
                             progress=False, channels=_MOUNTING_VARIABLES)
    rows = []
    for res in results:
        values = {**pinion_rms(res.histories), **wheel_vertical_rms(res.histories)}
        rows.append({col: values[q] * scale for col, (q, scale) in COLUMN_INDICES.items()})
    return rows


def case_rows(table: pd.DataFrame, method: str, grade: float, speeds) -> dict:
    """{speed [m/s]: {column: value}} of :func:`mounting_speed_sweep`'s columns from a sweep's
    tidy table (rackdyn.app.sweep.collect: method, grade_permille, speed_kmh, quantity,
    value) for ``method`` at ``grade`` (tan(theta)), from :data:`COLUMN_INDICES`; the speeds
    the table does not hold with every column are left out."""
    sub = table[(table["method"] == method)
                & np.isclose(table["grade_permille"], 1e3 * grade, rtol=0, atol=1e-6)]
    out = {}
    for v in speeds:
        at = sub[np.isclose(sub["speed_kmh"], 3.6 * v, rtol=0, atol=1e-6)]
        values = at.drop_duplicates("quantity").set_index("quantity")["value"]
        if all(q in values.index for q, _ in COLUMN_INDICES.values()):
            out[v] = {col: float(values[q]) * scale
                      for col, (q, scale) in COLUMN_INDICES.items()}
    return out


def mounting_speed_sweep(case: Case, stiffness, speeds=None, grade: float | None = None,
                         duration: float | None = None, workers: int = 1,
                         known: dict | None = None) -> pd.DataFrame:
    """Speed sweep with the pinion on the bogie frame and on the leading axle.

    ``speeds`` in m/s (default: the case's speed sweep), ``grade`` tan(theta) (default: the
    case's). Both runs use the case's drive otherwise (traction mode, pinion count), the same seed,
    irregularity class and stiffness. Returns one row per (mounting, speed_kmh) with
    ``mesh_force_rms_kN`` (mean over the pinions), ``pinion_angular_acceleration_rms_rad_per_s2``
    (largest pinion), ``wheel_vertical_force_rms_kN`` (mean over the 8 wheels) and
    ``wheel_vertical_force_rms_max_kN`` (largest wheel) and
    ``wheel_vertical_force_rms_wheelset_1_kN`` (the leading wheelset, which carries the
    axle-mounted pinion). ``workers`` > 1: the runs go to that many processes in batches of
    speeds (rackdyn.rom.parallel.map_tasks); the values do not depend on it.

    ``known``: {speed [m/s]: {column: value}} of runs of ``case`` itself at ``grade`` with
    this stiffness and duration (:func:`case_rows` of a sweep of it, as the report's): the
    mounting whose case equals ``case`` takes its rows at those speeds from it instead of
    running them again (the report's sweep and this one then show the same values).
    """
    from rackdyn.rom.parallel import map_tasks

    speeds = [float(s) for s in (case.operation.speed_sweep if speeds is None else speeds)]
    grade = case.operation.grade if grade is None else grade
    variants = {}
    for mounting in ("bogie", "axle"):
        changes = {"pinion_mounting": mounting}
        if mounting == "axle":
            changes["pinions_per_bogie"] = min(case.vehicle.pinions_per_bogie, 2)
            changes["pinion_axle"] = "leading"
        else:
            changes["pinion_offset"] = 0.0
        variants[mounting] = case.replace("vehicle", **changes)
    done = {}
    todo = {}
    for mounting, var in variants.items():
        for v in speeds:
            if known is not None and var == case and v in known:
                done[(mounting, v)] = known[v]
            else:
                todo.setdefault(mounting, []).append(v)
    workers = max(1, int(workers or 1))
    tasks = []
    for mounting, left in todo.items():  # batches of speeds: about one per worker in all
        n = max(1, min(len(left), workers // len(todo)))
        for k in range(n):
            tasks.append((mounting, variants[mounting], stiffness, grade, left[k::n],
                          duration))

    def store(result):
        (mounting, batch), rows = result
        done.update(((mounting, v), row) for v, row in zip(batch, rows, strict=True))

    map_tasks(_tagged_mounting_rows, tasks, store, workers=max(1, min(workers, len(tasks))))
    rows = []
    for mounting in variants:
        for v in speeds:
            rows.append({"mounting": "bogie frame" if mounting == "bogie" else "leading axle",
                         "speed_kmh": round(3.6 * v, 9), **done[(mounting, v)]})
    return pd.DataFrame(rows).set_index(["mounting", "speed_kmh"])


def _tagged_mounting_rows(mounting, case, stiffness, grade, speeds, duration):
    return (mounting, tuple(speeds)), _mounting_rows(case, stiffness, grade, speeds, duration)


def add_drive_section(page, case: Case, stiffness, study_mean: dict, *,
                      duration: float | None = None, speeds=None, workers: int = 1,
                      known: dict | None = None) -> None:
    """Report section "Drive configurations" (page: the report's page, rackdyn.app.report);
    ``known``: the case's own rows of the mounting sweep (:func:`mounting_speed_sweep`)."""
    import matplotlib.pyplot as plt

    page.h("8. Drive configurations")
    table = configuration_table(case, stiffness, study_mean, workers=workers)
    page.table(table, "drive_configurations",
               "Mean mesh force per pinion and axle load transfer (leading minus trailing "
               "wheelset load of each bogie) per drive configuration on a smooth grade: hand "
               "statics (rackdyn.rom.vehicle.drive) and the model's static equilibrium (NaN "
               "above the adhesion limit, where the drive is refused), "
               "with the study's mean mesh force beside them; P0 = m g cos(theta) / 4; "
               "adhesion limit 500 permille: the wheels hold up to the model's largest grade")
    page.p(study_position_text(table, study_mean))
    sweep = mounting_speed_sweep(case, stiffness, speeds, duration=duration, workers=workers,
                                 known=known)
    page.table(sweep, "drive_mounting_speed_sweep",
               f"Pinion on the bogie frame against the pinion on the leading axle, speed sweep "
               f"at {case.operation.grade * 1e3:g} permille (RMS about the mean)")
    cols = (("mesh_force_rms_kN", "mesh force RMS [kN]"),
            ("pinion_angular_acceleration_rms_rad_per_s2", "pinion ang. acc. RMS [rad/s^2]"),
            ("wheel_vertical_force_rms_kN", "wheel vertical force RMS [kN]"))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, (col, label) in zip(axes, cols, strict=True):
        for mounting, sub in sweep[col].groupby(level="mounting"):
            ax.plot(sub.index.get_level_values("speed_kmh"), sub.to_numpy(), "o-",
                    label=mounting)
        ax.set(xlabel="speed [km/h]", ylabel=label)
        ax.legend(fontsize=8)
    page.figure(fig, "drive_mounting_speed_sweep", "Frame- against axle-mounted pinion over "
                "the speed sweep: the unsprung pinion follows the wheelset, which follows the "
                "track irregularity without the primary suspension's filtering.")
    page.p(_mounting_text(sweep))


def _mounting_text(sweep: pd.DataFrame) -> str:
    frame = sweep.xs("bogie frame", level="mounting")
    axle = sweep.xs("leading axle", level="mounting")
    ratio = axle / frame
    words = []
    for col, what in (("mesh_force_rms_kN", "mesh force RMS"),
                      ("pinion_angular_acceleration_rms_rad_per_s2",
                       "pinion angular acceleration RMS"),
                      ("wheel_vertical_force_rms_kN", "wheel vertical force RMS"),
                      ("wheel_vertical_force_rms_wheelset_1_kN",
                       "wheel vertical force RMS of the leading wheelset")):
        words.append(f"{what} {ratio[col].min():.2f} to {ratio[col].max():.2f} times")
    return ("Axle-mounted against frame-mounted pinion over the speed sweep: "
            + "; ".join(words) + " the frame-mounted values. In this model the rack follows "
            "the same vertical profile as the rails, so an axle-mounted pinion keeps its "
            "distance to the rack except for the track's own deflection, while a frame-mounted "
            "pinion moves with the sprung bogie; the pinion's carrier mass (wheelset or bogie) "
            "also sets the mesh resonance the mesh harmonics excite. The irregularity band "
            "(wavelengths of 1.5 m and more, below 7 Hz at these speeds) hardly excites the "
            "unsprung mass, so the wheel forces change little.")
