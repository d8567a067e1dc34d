"""Strength and life from simulated histories: the library entry points.

::

    from rackdyn.rom.strength.life import evaluate_point, life
    point = evaluate_point(case, result)            # one SimulationResult
    res = life(case, climbing=[r50, r100, ...])     # the traffic case of case.traffic
    res.damage        # tidy tables with units in the column names
    res.points; res.stresses; res.factors

For each pinion of a run (the variables ``mesh_force``, ``reverse_flank_force`` and
``pinion_rack_position`` of its labelled histories, at ``pinion = j``):

1. the tangential tooth force of every engagement (:mod:`.tooth_load`, load shares of a
   stiffness curve; by default the analytical method's,
   :func:`rackdyn.fem.methods.stiffness_curve`); where the reverse flank carries load (a
   tooth bent both ways), every tooth's signed history (:func:`.tooth_load.signed_teeth`:
   + the working flank, - the reverse flank), counted tooth by tooth with ISO 6336-3's mean
   stress influence factor Y_M for the cycles across both flanks
   (:func:`.damage.signed_unit_damage`),
2. root stress sigma_F = F_t Y_F Y_S Y_beta Y_B Y_DT K_A K_Fbeta / (b m_n) (ISO 6336-3 method B)
   and flank stress sigma_H = Z_B|D Z_H Z_E Z_eps Z_beta sqrt(K_A K_Hbeta F_t / (d_1 b))
   (ISO 6336-2) of the pinion and the rack tooth (:mod:`.tooth_factors`),
3. rainflow cycles (ASTM E1049-85) and Palmgren-Miner damage against the ISO 6336-5 material's
   S-N curves (:mod:`.sn_curves`, :mod:`.damage`), per pinion tooth and per rack tooth
   engagement,
4. on the flexible track, the rack fastener forces (``rack_fastener_vertical_force`` and
   ``rack_fastener_longitudinal_force`` at pinion j, the support nearest it) as signed bolt
   stresses (tension: Phi F_z / (n A_s); shear: F_x / (n A_s)) against EN 1993-1-9's stress
   range curves, one piece per fastener passage,
5. K_v,sim and ISO 6336-1's K_v (:mod:`.dynamic_factor`).

:func:`life` adds the points up with the traffic case (:mod:`.traffic`): the climbing
passages from climbing runs, the descending ones from braked descents (``[braking] mode =
"descent"``, each run's metadata says which it is). The command line and the report are thin
shells over these two functions and the tables they return.

Which flank a descent loads: the rack pushes the pinion uphill in a steady braked descent as
in the climb (F_t = m g sin(theta) - W against m g sin(theta) + W), so the same working flanks
of pinion and rack carry it, and the fasteners' longitudinal force keeps its sign; what
differs is the force level, the speed, the rolling direction and the drive's braking
dynamics. The reverse flank is loaded only where the force reverses (a stop harder than
gravity, a fluctuation larger than the mean): the signed histories above count it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from rackdyn.meshes.geometry import pinion_rack_geometry

from .cycles import rainflow_cycles
from .damage import (
    MEAN_STRESS_SENSITIVITY,
    PulseDamage,
    pulse_damage,
    safety_factor_for_life,
    signed_unit_damage,
    window_pulses,
)
from .dynamic_factor import (
    IsoDynamicFactor,
    SimulatedDynamicFactor,
    iso_dynamic_factor,
    running_in_allowance,
    simulated_dynamic_factor,
)
from .sn_curves import (
    SNCurve,
    bolt_shear_sn_curve,
    bolt_tension_sn_curve,
    gear_flank_sn_curve,
    gear_root_sn_curve,
    material_limits,
)
from .summary import PointSummary, safety_symbol, summarize
from .tooth_factors import StressFactors, stress_factors
from .tooth_load import Engagements, engagements, signed_teeth
from .traffic import match_grade, traffic_weights

__all__ = ["Criterion", "PinionStrength", "PointStrength", "LifeResult", "strength_curves",
           "LamellaStrength", "base_part", "lamella_part", "check_strength",
           "evaluate_point", "stress_histories", "HISTORY_VARIABLES", "life",
           "life_from_summaries", "factor_table"]

MPA = 1e6


def lamella_part(part: str, lamella: int | None) -> str:
    """The part's name for lamella ``lamella`` (1-based) of an Abt rack: "pinion_lamella_2"
    (the pinion disc on lamella 2), "rack_tooth_lamella_2"; the part itself for None."""
    return part if lamella is None else f"{part}_lamella_{lamella}"


def base_part(part: str) -> str:
    """"pinion", "rack_tooth" or "rack_fastener" of a part name (:func:`lamella_part`)."""
    return part.split("_lamella_")[0]

#: The variables of a run's histories :func:`evaluate_point` reads (the fasteners' on the
#: flexible track only; rackdyn.rom.dynamics.channels.VARIABLES names).
HISTORY_VARIABLES = ("mesh_force", "reverse_flank_force", "lamella_mesh_force",
                     "pinion_rack_position",
                     "rack_fastener_vertical_force", "rack_fastener_longitudinal_force")


@dataclass(frozen=True)
class Criterion:
    """Damage and stresses of one part and one criterion over one history.

    Attributes
    ----------
    part : "pinion", "rack_tooth" or "rack_fastener"
    criterion : "root", "flank" (gears), "tension", "shear" (bolts)
    unit_damage : (u,) - -- Miner damage of each unit over the history: each pinion tooth
        (all its engagements), each rack tooth engagement, each fastener passage
    complete : (u,) bool -- the unit's load lies wholly inside the history
    peak : Pa -- largest stress (magnitude) of the history
    unit_peaks : (u,) Pa -- largest stress of each unit
    ranges, counts : rainflow cycles of the history: the stress each is read at on the S-N
        curve (Pa: its range, or sigma_1 / Y_M for a root cycle across both flanks,
        :func:`rackdyn.rom.strength.damage.equivalent_pulsating_stress`) and its count
    units : - -- over how many units the cycles spread (z for the pinion)
    curve : SNCurve
    """

    part: str
    criterion: str
    unit_damage: np.ndarray
    complete: np.ndarray
    peak: float
    unit_peaks: np.ndarray
    ranges: np.ndarray
    counts: np.ndarray
    units: int
    curve: SNCurve

    @property
    def mean_damage(self) -> float:
        """Mean damage of a complete unit (all units if none is complete)."""
        d = self.unit_damage[self.complete] if self.complete.any() else self.unit_damage
        return float(d.mean()) if d.size else 0.0

    @property
    def max_damage(self) -> float:
        d = self.unit_damage[self.complete] if self.complete.any() else self.unit_damage
        return float(d.max()) if d.size else 0.0


@dataclass(frozen=True)
class PinionStrength:
    """One pinion over one history: its dynamic factors and its parts' criteria."""

    index: int
    dynamic: SimulatedDynamicFactor
    iso: IsoDynamicFactor
    criteria: tuple[Criterion, ...]

    def criterion(self, part: str, criterion: str) -> Criterion:
        for c in self.criteria:
            if c.part == part and c.criterion == criterion:
                return c
        raise KeyError(f"no criterion {part}/{criterion} for pinion {self.index}")


@dataclass(frozen=True)
class PointStrength:
    """Strength of one operating point (one SimulationResult).

    Attributes
    ----------
    grade : - (tan theta); speed : m/s; direction : "climb" or "descent"
    duration : s (recorded time); distance : m (speed x duration)
    pinions : tuple of PinionStrength
    source : which history it came from ("simulated")
    """

    grade: float
    speed: float
    direction: str
    duration: float
    distance: float
    pinions: tuple[PinionStrength, ...]
    source: str = "simulated"


@dataclass(frozen=True)
class LamellaStrength:
    """One lamella of an Abt rack and its pinion disc, as the evaluation needs it.

    index : 1-based lamella number (the histories' ``lamella`` label)
    offset : m -- track x of the lamella's segment start: a pinion at X stands at X - offset
        on it (:func:`rackdyn.meshes.rack_systems.lamella_case`)
    geometry : its one-lamella PinionRackGeometry; factors : its StressFactors (face width
        the lamella's thickness); load_shares : its StiffnessCurve (analytical, one bay)
    """

    index: int
    offset: float
    geometry: object
    factors: StressFactors
    load_shares: object


@dataclass(frozen=True)
class StrengthCurves:
    """The case's factors, S-N curves and static data (what every point needs once).

    ``lamellae``: for a rack of several lamellae, one :class:`LamellaStrength` each (then
    ``factors`` and ``load_shares`` are the first lamella's); empty for one lamella."""

    factors: StressFactors
    curves: dict
    limits: dict
    load_shares: object
    iso: dict = field(default_factory=dict)
    lamellae: tuple = ()


def _lamella_strength(case) -> tuple:
    """:class:`LamellaStrength` of every lamella of a multi-lamella rack (empty for one)."""
    if getattr(case.rack, "lamellae", 1) == 1:
        return ()
    import warnings

    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.meshes.rack_systems import lamella_cases

    out = []
    for lc in lamella_cases(case):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Sainsot's range warning: the shares barely move
            curve = stiffness_curve(lc.case, "analytical", "bay")
        out.append(LamellaStrength(lc.index + 1, lc.offset, pinion_rack_geometry(lc.case),
                                   stress_factors(lc.case), curve))
    return tuple(out)


def check_strength(case) -> None:
    """Refuse (ValueError) what the evaluation is not written for, before any work: the ISO
    factors of the case, or of each lamella of an Abt rack
    (:func:`rackdyn.rom.strength.tooth_factors.stress_factors`)."""
    if getattr(case.rack, "lamellae", 1) == 1:
        stress_factors(case)
        return
    from rackdyn.meshes.rack_systems import lamella_cases

    for lc in lamella_cases(case):
        try:
            stress_factors(lc.case)
        except ValueError as exc:
            raise ValueError(f"lamella {lc.index + 1}: {exc}") from None


def strength_curves(case, curve=None) -> StrengthCurves:
    """Factors, material S-N curves and the load-share curve of a case (computed once).

    ``curve``: the StiffnessCurve whose load sharing splits the mesh force (None: the
    analytical method's over one bay, :func:`rackdyn.fem.methods.stiffness_curve`). A rack of
    several lamellae: each lamella's factors and analytical load sharing
    (:class:`LamellaStrength`; ``curve`` is not used).
    """
    st, g = case.strength, case.gear
    lamellae = _lamella_strength(case)
    factors = lamellae[0].factors if lamellae else stress_factors(case)
    p_lim = material_limits(st.pinion_material_class, st.pinion_material_quality,
                            st.pinion_surface_hardness,
                            "[strength] pinion_material_class / _quality / _surface_hardness_HV")
    r_lim = material_limits(st.rack_material_class, st.rack_material_quality,
                            st.rack_surface_hardness,
                            "[strength] rack_material_class / _quality / _surface_hardness_HV")
    f10 = st.life_factor_at_1e10_cycles
    curves = {
        ("pinion", "root"): gear_root_sn_curve(p_lim.bending, st.pinion_material_class,
                                               g.module, f10),
        ("pinion", "flank"): gear_flank_sn_curve(p_lim.contact, st.pinion_material_class, f10),
        ("rack_tooth", "root"): gear_root_sn_curve(r_lim.bending, st.rack_material_class,
                                                   g.module, f10),
        ("rack_tooth", "flank"): gear_flank_sn_curve(r_lim.contact, st.rack_material_class, f10),
        ("rack_fastener", "tension"): bolt_tension_sn_curve(
            st.rack_fastener_bolt_tension_category),
        ("rack_fastener", "shear"): bolt_shear_sn_curve(st.rack_fastener_bolt_shear_category),
    }
    if lamellae:
        curve = lamellae[0].load_shares
        for lam in lamellae:  # the same material curves under each lamella's part names
            for part in ("pinion", "rack_tooth"):
                for crit in ("root", "flank"):
                    curves[(lamella_part(part, lam.index), crit)] = curves[(part, crit)]
    if curve is None:
        import warnings

        from rackdyn.fem.methods import stiffness_curve

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Sainsot's range warning: the shares barely move
            curve = stiffness_curve(case, "analytical", "bay")
    from rackdyn.fem.iso6336 import iso_stiffness_for_case

    iso = iso_stiffness_for_case(case)
    return StrengthCurves(factors, curves, {"pinion": p_lim, "rack_tooth": r_lim}, curve,
                          {"stiffness": iso}, lamellae)


def _channel(histories, variable: str, j: int) -> np.ndarray:
    """One pinion's history of a per-pinion variable [its unit], float64."""
    if variable not in histories:
        raise ValueError(f"the histories have no variable {variable!r}; the strength "
                         "evaluation needs the mesh force and the pinion's rack position of "
                         "every pinion")
    return np.asarray(histories[variable].sel(pinion=j).values, dtype=float)


def _gear_criteria(eng: Engagements, sc: StrengthCurves, factors: StressFactors | None = None,
                   lamella: int | None = None) -> list[Criterion]:
    """Root and flank criteria of the pinion and the rack tooth from one pinion's engagements.

    The root stresses of both bodies are multiples of the tooth force, the flank stresses of
    its square root: one rainflow count of F_t and one of sqrt(F_t) serve both bodies (a
    rainflow count scales with its history), with the Miner sum taken per body and curve.
    """
    from .cycles import Cycles

    out = []
    f = sc.factors if factors is None else factors
    for crit, transform, per in (
            ("root", lambda x: x, lambda bf: bf.root_stress_per_force),
            ("flank", lambda x: np.sqrt(np.maximum(x, 0.0)),
             lambda bf: bf.contact_stress_per_root_force)):
        base = eng.mapped(transform)
        cyc = rainflow_cycles(base)
        for body, part in (("pinion", "pinion"), ("rack", "rack_tooth")):
            k = per(f.body(body))
            scaled = Cycles(cyc.range * k, cyc.mean * k, cyc.count, cyc.start)
            curve = sc.curves[(part, crit)]
            name = lamella_part(part, lamella)
            pdmg = pulse_damage(base * k, eng.pulse, eng.count, curve, cycles=scaled)
            if part == "pinion":  # every engagement's damage to its pinion tooth
                unit = np.bincount(eng.pinion_tooth, weights=pdmg.damage, minlength=eng.teeth)
                peaks = np.zeros(eng.teeth)
                np.maximum.at(peaks, eng.pinion_tooth, pdmg.peak)
                complete, units = np.ones(eng.teeth, bool), eng.teeth
            else:
                unit, peaks, complete, units = pdmg.damage, pdmg.peak, eng.complete, eng.count
            out.append(Criterion(name, crit, unit, complete, float(pdmg.peak.max(initial=0.0)),
                                 peaks, scaled.range, scaled.count, max(units, 1), curve))
    return out


def _signed_gear_criteria(geo, position, working, reverse, sc: StrengthCurves
                          ) -> list[Criterion]:
    """Root and flank criteria of pinion and rack tooth from every tooth's signed history
    (:func:`.tooth_load.signed_teeth`), each tooth counted alone.

    Root: the signed root stress with Y_M for cycles across both flanks
    (:func:`.damage.signed_unit_damage`). Flank: sigma_H of |F_t| with the ranges; the two
    flank surfaces of a tooth are counted as one (conservative: a tooth's damage is the sum of
    both surfaces', where each surface wears alone).
    """
    teeth = signed_teeth(geo, position, working, reverse, sc.load_shares)
    f = sc.factors
    out = []
    for crit, transform, per, sens in (
            ("root", lambda x: x, lambda bf: bf.root_stress_per_force, MEAN_STRESS_SENSITIVITY),
            ("flank", lambda x: np.sqrt(np.abs(x)),
             lambda bf: bf.contact_stress_per_root_force, None)):
        for body, part in (("pinion", "pinion"), ("rack", "rack_tooth")):
            k = per(f.body(body))
            seqs = teeth.pinion if part == "pinion" else teeth.rack
            curve = sc.curves[(part, crit)]
            ud = signed_unit_damage([transform(q) * k for q in seqs], curve, sens)
            if part == "pinion":
                complete = np.ones(len(seqs), bool)
            else:
                complete = teeth.rack_complete
            out.append(Criterion(part, crit, ud.damage, complete,
                                 float(ud.peak.max(initial=0.0)), ud.peak, ud.stress,
                                 ud.count, max(len(seqs), 1), curve))
    return out


def _lamella_criteria(hist, j: int, position, reverse, sc: StrengthCurves) -> list[Criterion]:
    """Root and flank criteria of every pinion disc and its lamella (Abt): the disc's own
    working-flank force (``lamella_mesh_force`` at pinion j, lamella l), its position on the
    lamella (x - offset: the lamella's phase), the lamella's factors (face width its
    thickness) and load sharing; parts named by :func:`lamella_part`."""
    if "lamella_mesh_force" not in hist:
        raise ValueError("the histories have no variable 'lamella_mesh_force': a rack of "
                         "several lamellae needs each disc's mesh force (the loop records it "
                         "with one mesh per lamella)")
    if np.any(reverse > 0.0):
        raise ValueError("the reverse flank carries load in this run of an Abt rack, and its "
                         "force is recorded per pinion, not per disc: the evaluation of a rack "
                         "of several lamellae is written for runs on the working flank")
    out = []
    for lam in sc.lamellae:
        ca = math.cos(lam.geometry.pressure_angle)
        f_l = np.asarray(hist["lamella_mesh_force"].sel(pinion=j, lamella=lam.index).values,
                         dtype=float)
        eng = engagements(lam.geometry, position - lam.offset, f_l * ca, lam.load_shares)
        out += _gear_criteria(eng, sc, lam.factors, lam.index)
    return out


def _fastener_criteria(histories, j: int, position, case, sc: StrengthCurves
                       ) -> list[Criterion]:
    fz_name, fx_name = "rack_fastener_vertical_force", "rack_fastener_longitudinal_force"
    if fz_name not in histories or fx_name not in histories:
        return []
    st, sup = case.strength, case.supports
    area = st.rack_fastener_bolts * st.rack_fastener_bolt_stress_area
    window = np.rint((position - sup.first_support) / sup.spacing).astype(np.int64)
    out = []
    for crit, name, scale in (("tension", fz_name, st.rack_fastener_bolt_load_factor / area),
                              ("shear", fx_name, 1.0 / area)):
        seq, lab, ids = window_pulses(_channel(histories, name, j) * scale, window)
        curve = sc.curves[("rack_fastener", crit)]
        pdmg: PulseDamage = pulse_damage(seq, lab, ids.size, curve)
        complete = np.ones(ids.size, bool)
        complete[[0, -1]] = False  # the first and last passages are cut by the record
        out.append(Criterion("rack_fastener", crit, pdmg.damage, complete,
                             float(pdmg.peak.max(initial=0.0)), pdmg.peak, pdmg.cycles.range,
                             pdmg.cycles.count, max(ids.size, 1), curve))
    return out


def _iso_kv(case, sc: StrengthCurves, speed: float, tangential: float) -> IsoDynamicFactor:
    geo = pinion_rack_geometry(case)
    st, g = case.strength, case.gear
    iso = sc.iso["stiffness"]
    m_red = case.vehicle.pinion_inertia / geo.base_radius**2
    y_p = 0.5 * (running_in_allowance(st.base_pitch_deviation, st.pinion_material_class,
                                      sc.limits["pinion"].contact)
                 + running_in_allowance(st.base_pitch_deviation, st.rack_material_class,
                                        sc.limits["rack_tooth"].contact))
    y_f = 0.075 * st.profile_form_deviation
    return iso_dynamic_factor(
        speed=speed, pitch=geo.pitch, mesh_stiffness=iso.mean_mesh_stiffness,
        single_stiffness=iso.single * 1e9, reduced_mass=m_red, tangential_force=tangential,
        face_width=g.face_width, eps_gamma=geo.contact_ratio,
        pitch_deviation_eff=st.base_pitch_deviation - y_p,
        profile_deviation_eff=st.profile_form_deviation - y_f, tip_relief=st.tip_relief,
        application_factor=st.application_factor)


def _pinion_indices(histories) -> list[int]:
    if "mesh_force" not in histories:
        return []
    return [int(j) for j in histories["pinion"].values]


def run_direction(result) -> str:
    """"climb" or "descent": the run's ``[braking] mode`` (its metadata ``braking_mode``; a
    run without it is a climb, the time loop's mode before descents existed)."""
    mode = result.metadata.get("braking_mode", "climb")
    if mode not in ("climb", "descent"):
        raise ValueError(f"run metadata braking_mode = {mode!r}: must be 'climb' or 'descent'")
    return mode


def evaluate_point(case, result, *, curves: StrengthCurves | None = None,
                   direction: str | None = None, source: str = "simulated") -> PointStrength:
    """Stresses, damage and dynamic factors of one simulated operating point.

    ``result``: a :class:`rackdyn.rom.dynamics.simulate.SimulationResult` (its labelled
    histories and metadata ``grade``, ``speed_m_per_s``, ``braking_mode``).
    ``curves``: :func:`strength_curves` of the case (computed if None).
    ``direction``: "climb" or "descent"; None: the run's own (:func:`run_direction`). A
    direction other than the run's is refused (a climbing history is not a descent).
    """
    own = run_direction(result)
    if direction is None:
        direction = own
    if direction not in ("climb", "descent"):
        raise ValueError(f"direction = {direction!r}: must be 'climb' or 'descent'")
    if direction != own:
        raise ValueError(f"direction = {direction!r} for a run of braking_mode {own!r}: the "
                         f"{direction} needs a {direction} run ([braking] mode = "
                         f"{direction!r})")
    sc = strength_curves(case) if curves is None else curves
    hist, meta = result.histories, result.metadata
    t = np.asarray(hist["time"].values, dtype=float)
    if t.size < 2:
        raise ValueError("the history needs at least two samples")
    dt = float(np.median(np.diff(t)))
    duration = float(t[-1] - t[0] + dt)
    speed = float(meta.get("speed_m_per_s", case.operation.speed))
    grade = float(meta.get("grade", case.operation.grade))
    geo = pinion_rack_geometry(case)
    ca = math.cos(geo.pressure_angle)
    pinions = []
    indices = _pinion_indices(hist)
    if not indices:
        raise ValueError("the histories have no mesh_force: no pinion to evaluate")
    for j in indices:
        force = _channel(hist, "mesh_force", j)
        reverse = (_channel(hist, "reverse_flank_force", j) if "reverse_flank_force" in hist
                   else np.zeros_like(force))
        position = _channel(hist, "pinion_rack_position", j)
        # quasi-static: the mean over the run (the static response of the pinion under its
        # share of the load; the equal share of the run's statics differs by the pinions'
        # load split, 0.12 % in the default case), of the net force on the working flank
        # (a run whose mean lies on the reverse flank: K_v,sim of that flank's force)
        net = force - reverse
        quasi_static = float(np.mean(net))
        dyn = simulated_dynamic_factor(math.copysign(1.0, quasi_static) * net,
                                       abs(quasi_static))
        kv = _iso_kv(case, sc, speed, abs(quasi_static) * ca)
        if sc.lamellae:  # Abt: each disc on its lamella, its own force, phase and width
            gear = _lamella_criteria(hist, j, position, reverse, sc)
        elif np.any(reverse > 0.0):  # teeth bent both ways: each tooth's signed history
            gear = _signed_gear_criteria(geo, position, force * ca, reverse * ca, sc)
        else:
            gear = _gear_criteria(engagements(geo, position, force * ca, sc.load_shares), sc)
        crit = gear + _fastener_criteria(hist, j, position, case, sc)
        pinions.append(PinionStrength(j, dyn, kv, tuple(crit)))
    return PointStrength(grade, speed, direction, duration, speed * duration, tuple(pinions),
                         source)


def stress_histories(case, result, *, curves: StrengthCurves | None = None):
    """Root and flank stress of the most loaded tooth of pinion and rack over time (Pa).

    ``result``: a SimulationResult or its labelled histories (an xarray.Dataset with
    ``mesh_force`` and ``pinion_rack_position``, e.g. as read_histories gives them).

    An :class:`xarray.Dataset` like the run's histories: coordinate ``time`` [s], dimension
    ``pinion``, variables ``pinion_root_stress``, ``pinion_flank_stress``,
    ``rack_root_stress``, ``rack_flank_stress`` (time, pinion) with ``units`` "Pa": at each
    time the largest over the pairs in contact of each pair's stress (its load share of the
    tangential mesh force with the ISO factors at the worst point of single contact).
    """
    import xarray as xr

    from .tooth_load import load_shares

    sc = strength_curves(case) if curves is None else curves
    hist = getattr(result, "histories", result)  # a SimulationResult or its histories
    geo = pinion_rack_geometry(case)
    ca = math.cos(geo.pressure_angle)
    pinions = _pinion_indices(hist)
    out = {f"{body}_{kind}_stress": np.empty((hist.sizes["time"], len(pinions)))
           for body in ("pinion", "rack") for kind in ("root", "flank")}
    for k, j in enumerate(pinions):
        x = _channel(hist, "pinion_rack_position", j)
        ft = _channel(hist, "mesh_force", j) * ca
        _, share = load_shares(geo, x, sc.load_shares)
        pair = (share * ft[:, None]).max(axis=1)
        for body in ("pinion", "rack"):
            bf = sc.factors.body(body)
            out[f"{body}_root_stress"][:, k] = bf.root_stress(pair)
            out[f"{body}_flank_stress"][:, k] = bf.contact_stress(pair)
    return xr.Dataset({name: (("time", "pinion"), v, {"units": "Pa"}) for name, v in out.items()},
                      coords={"time": ("time", np.asarray(hist["time"].values),
                                       {"units": "s"}), "pinion": pinions})


@dataclass(frozen=True)
class LifeResult:
    """Tidy tables of a life evaluation (units in the column names).

    factors : ISO factors with symbol, value, unit and the standard's clause
    points : per operating point and pinion: K_v,sim and ISO's K_v
    stresses : per point, pinion, part and criterion: peak stress, limits, safety factors,
        damage over the history
    damage : per part and criterion: damage per passage (climbing, descent), per year, life,
        the governing grade for parts that stay in place, the spectrum safety factor
    governing : the row of ``damage`` with the shortest life (``damage.governs`` marks it)
    notes : where ISO is used outside its usual range, and which histories stood in for others
    """

    factors: pd.DataFrame
    points: pd.DataFrame
    stresses: pd.DataFrame
    damage: pd.DataFrame
    governing: pd.Series
    notes: tuple[str, ...]


def factor_table(factors: StressFactors) -> pd.DataFrame:
    """The ISO factors of the case as a table (symbol, body, value, unit, source clause)."""
    rows = []
    for b in (factors.pinion, factors.rack):
        for sym, val, unit, src in (
                ("Y_F", b.Y_F, "-", "ISO 6336-3:2019 6.2 (method B)"),
                ("Y_S", b.Y_S, "-", "ISO 6336-3:2019 7.2"),
                ("Y_beta", b.Y_beta, "-", "ISO 6336-3:2019 8.1"),
                ("Y_B", b.Y_B, "-", "ISO 6336-3:2019 8.2"),
                ("Y_DT", b.Y_DT, "-", "ISO 6336-3:2019 8.3"),
                ("Y_epsilon", b.Y_eps, "-", "ISO 6336-3:2019 6 (method B: load at single contact)"),
                ("s_Fn", b.root.chord, "m", "ISO 6336-3:2019 6.2"),
                ("h_Fe", b.root.lever_arm, "m", "ISO 6336-3:2019 6.2"),
                ("rho_F", b.root.fillet_radius, "m", "ISO 6336-3:2019 6.2"),
                ("alpha_Fen", b.root.load_angle, "rad", "ISO 6336-3:2019 6.2"),
                ("q_s", b.root.notch_parameter, "-", "ISO 6336-3:2019 7.2"),
                ("Z_B" if b.body == "pinion" else "Z_D", b.Z_BD, "-", "ISO 6336-2:2019 6.2"),
                ("sigma_F_per_F_t", b.root_stress_per_force, "Pa/N", "ISO 6336-3:2019 5"),
                ("sigma_H_per_sqrt_F_t", b.contact_stress_per_root_force, "Pa/N^0.5",
                 "ISO 6336-2:2019 5")):
            rows.append({"body": b.body, "symbol": sym, "value": val, "unit": unit,
                         "source": src})
    for sym, val, unit, src in (("Z_H", factors.Z_H, "-", "ISO 6336-2:2019 6"),
                                ("Z_E", factors.Z_E, "Pa^0.5", "ISO 6336-2:2019 7"),
                                ("Z_epsilon", factors.Z_eps, "-", "ISO 6336-2:2019 8"),
                                ("Z_beta", factors.Z_beta, "-", "ISO 6336-2:2019 9"),
                                ("K_A", factors.application_factor, "-", "ISO 6336-1:2019 6.2"),
                                ("K_Hbeta=K_Fbeta", factors.face_load_factor, "-",
                                 "ISO 6336-1:2019 7 (case value)"),
                                ("eps_alpha", factors.contact_ratio, "-",
                                 "ISO 21771:2007 (the path of contact used)")):
        rows.append({"body": "pair", "symbol": sym, "value": val, "unit": unit, "source": src})
    return pd.DataFrame(rows)


def _match(points: Sequence[PointSummary], weights, direction: str) -> list[PointSummary]:
    out = []
    for g in weights.grades:
        found = [p for p in points if p.direction == direction
                 and match_grade(p.grade, [g]) is not None]
        if not found:
            raise ValueError(
                f"no {direction} history at {1e3 * g:g} permille, a grade of [traffic] "
                f"grade_permille; give one for every grade with passages "
                f"(have: {sorted({round(1e3 * p.grade, 6) for p in points})})")
        out.append(found[0])
    return out


def life(case, climbing: Sequence = (), descending: Sequence = (), *,
         curve=None) -> LifeResult:
    """Damage per passage and per year of the pinions, the rack teeth and the rack fasteners
    for the case's traffic (``case.traffic``), with the stresses, safety factors and dynamic
    factors of every operating point.

    Parameters
    ----------
    case : rackdyn.meshes.case.Case
    climbing : SimulationResults of climbing runs, one per grade of [traffic] grade_permille
    descending : SimulationResults of braked descents (``[braking] mode = "descent"``) at those
        grades; needed when [traffic] climbing_share < 1
    curve : the StiffnessCurve whose load sharing splits the mesh force (None: analytical)

    Each point is evaluated (:func:`evaluate_point`, which refuses a run of the other
    direction), reduced to its summary (:func:`rackdyn.rom.strength.summary.summarize`) and
    the summaries are added up by :func:`life_from_summaries`, as for a sweep's parts.

    Returns
    -------
    LifeResult
    """
    traffic_weights(case.traffic)  # refuse a bad traffic case before any evaluation
    sc = strength_curves(case, curve)
    climb = [summarize(evaluate_point(case, r, curves=sc, direction="climb"))
             for r in climbing]
    desc = [summarize(evaluate_point(case, r, curves=sc, direction="descent"))
            for r in descending]
    return life_from_summaries(case, climb, desc, curves=sc)


def life_from_summaries(case, climbing: Sequence[PointSummary],
                        descending: Sequence[PointSummary] = (), *,
                        curves: StrengthCurves | None = None) -> LifeResult:
    """The traffic sums of :func:`life` from point summaries (a sweep's life parts).

    ``climbing``, ``descending``: :class:`rackdyn.rom.strength.summary.PointSummary` of the
    climbing and descending points (one per grade of [traffic] grade_permille; more are kept in
    the points and stresses tables); ``curves``: :func:`strength_curves` of the case (for the
    S-N curves of the design-life safety factor; computed if None).
    """
    weights = traffic_weights(case.traffic)
    sc = strength_curves(case) if curves is None else curves
    climb_pts = list(climbing)
    desc_pts = list(descending or ())
    notes = list(sc.factors.notes)
    for pts, want in ((climb_pts, "climb"), (desc_pts, "descent")):
        wrong = [p for p in pts if p.direction != want]
        if wrong:
            raise ValueError(f"the {want} points hold a {wrong[0].direction} history at "
                             f"{1e3 * wrong[0].grade:g} permille; give each direction its own "
                             "runs")
    if weights.descent > 0 and not desc_pts:
        raise ValueError(
            f"[traffic] climbing_share = {weights.climbing:g} leaves {weights.descent:g} of the "
            "passages descending, and no descending histories were given; give braked descents "
            "([braking] mode = \"descent\") at the traffic's grades, or set climbing_share = 1")
    by_dir = {"climb": _match(climb_pts, weights, "climb") if weights.climbing > 0 else [],
              "descent": _match(desc_pts, weights, "descent") if weights.descent > 0 else []}

    prow, srow = [], []
    for p in climb_pts + desc_pts:
        prow += p.points
        srow += p.stresses

    first = (by_dir["climb"] or by_dir["descent"])[0]
    pinions = list(first.pinions)
    rows = []
    years = weights.design_life_years
    for part, crit in first.parts():
        per_pass = {}
        spectrum_r, spectrum_n = [], []
        worst_grade = math.nan
        per_year_grade = np.zeros(len(weights.grades))
        tooth_year = None
        for direction in weights.directions():
            share = weights.share(direction)
            pts = by_dir[direction]
            if base_part(part) == "pinion":  # travels the line: per tooth, share-weighted
                per_pin = []
                for j in pinions:
                    acc = 0.0
                    for g_i, p in enumerate(pts):
                        c = p.criterion(j, part, crit)
                        w = weights.shares[g_i] * weights.line_length / p.distance
                        acc = acc + w * c.unit_damage
                        spectrum_r.append(c.spectrum_range)
                        spectrum_n.append(c.spectrum_count * w * weights.passages_per_year
                                          * share / c.units)
                    per_pin.append(acc)
                per_pass[direction] = max(float(np.max(v)) for v in per_pin)
                yr = [weights.passages_per_year * share * v for v in per_pin]
                tooth_year = yr if tooth_year is None else [a + b for a, b in
                                                            zip(tooth_year, yr, strict=True)]
            else:  # stays at its grade: every pinion passes it once per passage
                vals = []
                for g_i, p in enumerate(pts):
                    d = 0.0
                    for j in p.pinions:
                        if not p.has(j, part, crit):
                            continue
                        c = p.criterion(j, part, crit)
                        d += c.mean_damage
                        spectrum_r.append(c.spectrum_range)
                        spectrum_n.append(c.spectrum_count * weights.passages_per_year * share
                                          / c.units)
                    vals.append(d)
                    per_year_grade[g_i] += weights.passages_per_year * share * d
                per_pass[direction] = max(vals) if vals else 0.0
        if base_part(part) == "pinion":
            d_year = max(float(np.max(v)) for v in tooth_year)
        else:
            g_best = int(np.argmax(per_year_grade))
            d_year = float(per_year_grade[g_best])
            worst_grade = 1e3 * weights.grades[g_best]
        curve_ = sc.curves[(part, crit)]
        ranges = np.concatenate(spectrum_r) if spectrum_r else np.zeros(0)
        counts = np.concatenate(spectrum_n) if spectrum_n else np.zeros(0)
        s_life = safety_factor_for_life(ranges, counts, curve_, years)
        rows.append({"part": part, "criterion": crit,
                     "damage_per_passage_climbing": per_pass.get("climb", 0.0),
                     "damage_per_passage_descent": per_pass.get("descent", 0.0),
                     "damage_per_year": d_year,
                     "life_years": 1.0 / d_year if d_year > 0 else math.inf,
                     "damage_over_design_life": d_year * years,
                     "governing_grade_permille": worst_grade,
                     "safety_factor": safety_symbol(crit),
                     "safety_factor_design_life": s_life, "curve": curve_.name})
    damage = pd.DataFrame(rows)
    governing_i = damage["life_years"].idxmin()
    damage["governs"] = damage.index == governing_i
    return LifeResult(factor_table(sc.factors), pd.DataFrame(prow), pd.DataFrame(srow), damage,
                      damage.loc[governing_i], tuple(notes))
