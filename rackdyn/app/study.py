"""Design studies and sensitivity analysis: ``rackdyn study STUDY.toml --out DIR``.

A study varies case keys (dotted file keys such as ``supports.spacing_mm``, values in the
key's unit) and records outputs of each resulting case:

* ``design = "grid"``: every combination of the inputs' values (``values = [...]``, or
  ``range = [lo, hi]`` with ``steps``); an input with ``with = "other.key"`` varies together
  with that key (same number of values), e.g. the rack length with the support spacing;
* ``design = "morris"``: Morris elementary effects (Morris 1991, Technometrics 33(2) 161-174;
  mu* of Campolongo, Cariboni & Saltelli 2007, Environ. Model. Softw. 22 1509-1518) over the
  inputs' ranges: ``trajectories`` x (inputs + 1) runs on a ``levels``-level grid;
* ``design = "sobol"``: first-order and total Sobol indices (Sobol 2001; estimators of
  Saltelli et al. 2010, Comput. Phys. Commun. 181 259-270) from ``samples`` x (inputs + 2)
  Saltelli/Sobol' sequence runs.

The samplers and the estimators are SALib's (Herman & Usher 2017, JOSS 2(9) 97), through
:func:`sample_design` and :func:`analyse_design`.

Each output is computed by the cheapest chain that gives it: the geometry
(:mod:`rackdyn.meshes.geometry`: contact ratio, undercut), the stiffness curve over a support
bay (analytical, ISO, or FE through its result cache: mean, extremes, spectral amplitudes at
1/L and 1/p), or the dynamics (:func:`rackdyn.rom.analysis.operating_points.run_points`, i.e.
:func:`rackdyn.rom.dynamics.simulate.simulate` summarised by
:func:`rackdyn.rom.analysis.indices.simulation_indices`) at the case's grade, speed and duration,
which a study sets through its ``[fixed]`` table like any other key.

Output directory: ``study.csv``, the tidy table (one row per run and quantity: ``run``, one
column per input named by its file key with its unit, ``quantity``, ``value``, ``unit``,
``input_hash``); ``sensitivity.csv`` for sampled designs (``output``, ``input``, ``index``,
``value``, ``rank``); ``parts/<input_hash>.csv`` per run, written atomically as it finishes.
The input hash is the SHA-256 of the whole case, the stiffness method, the outputs and
:data:`STUDY_VERSION`; a rerun skips the runs whose part exists, so an interrupted study
resumes, and a changed case or output list never reuses a stale part. Runs go to the process
pool or the Dask cluster of :func:`rackdyn.rom.parallel.map_tasks` (``--scheduler``).

Study file format::

    [study]
    name = "support_spacing"          # optional label
    design = "grid"                   # grid | morris | sobol
    stiffness = "analytical"          # analytical | fe | iso (for stiffness and dynamics)
    outputs = ["mesh_stiffness_mean", "mesh_stiffness_amplitude_1_per_L"]
    # morris: trajectories = 10, levels = 4; sobol: samples = 256; both: seed = 1

    [fixed]                           # case keys set for every run (file units)
    "operation.duration_s" = 10.0

    [inputs."supports.spacing_mm"]
    range = [400.0, 1000.0]           # or values = [400.0, 600.0, 800.0]
    steps = 7                         # grid only
    label = "rack support spacing"    # optional: what it is, and the source of the range
    source = "..."

    [planned."track.some_future_key_unit"]  # an input whose case key does not exist yet:
    label = "..."                           # listed as not varied; once the key exists and
                                            # the entry has a range, varied like [inputs]

Flexible track: the rack fastener forces (``rack_fastener_{longitudinal,vertical}_force_
{max,mean,rms}``, :mod:`rackdyn.rom.analysis.indices`) exist only with ``track.model =
"flexible"``, and the flexible track's own keys (:data:`FLEXIBLE_INPUT`) act only there: a
study asking for one names ``"track.model" = "flexible"`` in its [fixed] table (never the
case's default, which may change), and may then not make the rack supports of k_m elastic
(:data:`SUPPORT_STIFFNESS_INPUT`: the track's fasteners hold them).

Refused, with the key named (:class:`StudyError`): unknown tables, study keys, case keys or
outputs; a flexible-track output or input without ``track.model = "flexible"`` in [fixed];
an empty list of values; an empty (lo = hi) or reversed (lo > hi) range; a range on a text
key; ``with`` outside a grid or with a different count; values that make an
invalid case (the case's own message, with the run's inputs).
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rackdyn.fem.methods import METHODS
from rackdyn.meshes.case import Case, CaseError, schema_key, with_overrides
from rackdyn.meshes.files import atomic_write_text
from rackdyn.meshes.toml_files import read_toml

__all__ = [
    "StudyError",
    "StudyInput",
    "Study",
    "STUDY_VERSION",
    "OUTPUTS",
    "output_unit",
    "parse_study",
    "load_study",
    "design_points",
    "sample_design",
    "analyse_design",
    "input_hash",
    "run_study",
    "study_file",
]

#: Bump when an output's definition changes (old parts are then recomputed).
STUDY_VERSION = "study-1"

DESIGNS = ("grid", "morris", "sobol")

#: Outputs of the geometry (rackdyn.meshes.geometry.PinionRackGeometry), unit "-".
GEOMETRY_OUTPUTS = {
    "contact_ratio": "-",
    "undercut": "-",  # 1 if the generating rack undercuts the pinion, else 0
    "interference": "-",  # 1 if the rack tip passes the base-tangent point, else 0
    "min_shift_no_undercut": "-",
}
#: Outputs of the stiffness curve over one support bay.
STIFFNESS_OUTPUTS = {
    "mesh_stiffness_mean": "N/m",
    "mesh_stiffness_min": "N/m",
    "mesh_stiffness_max": "N/m",
    "mesh_stiffness_rms_about_mean": "N/m",
    "mesh_stiffness_amplitude_1_per_L": "N/m",  # spectral line at the support spacing
    "mesh_stiffness_amplitude_1_per_p": "N/m",  # spectral line at the tooth pitch
}
#: Dynamics outputs that only the flexible track gives (rack fastener forces,
#: rackdyn.rom.analysis.indices): a study asking for one names ``track.model = "flexible"``.
FLEXIBLE_OUTPUT = r"rack_fastener_(longitudinal|vertical)_force_(max|mean|rms)"
#: Outputs of the dynamics: quantities of rackdyn.rom.analysis.indices.simulation_indices.
DYNAMICS_OUTPUTS = {
    r"mesh_force_(\d+_)?(mean|rms)": "N",
    r"pinion_angular_acceleration_rms": "rad/s^2",
    r"wheel_(vertical|lateral)_force_(max|min)": "N",
    r"wheelset_lateral_force_max": "N",
    r"derailment_coefficient(_2m)?_max": "-",
    r"wheel_load_reduction_rate_max": "-",
    r"car_body_acceleration_(vertical|lateral)_(front|centre|rear)_rms": "m/s^2",
    r"car_body_acceleration_longitudinal_centre_rms": "m/s^2",
    r"sperling_(vertical|lateral)_(front|centre|rear|max)": "-",
    r"axle_load_transfer_bogie_\d+": "N",
    r"axle_load_transfer_bogie_\d+_percent": "%",
    FLEXIBLE_OUTPUT: "N",
}
OUTPUTS = {**GEOMETRY_OUTPUTS, **STIFFNESS_OUTPUTS}

#: Case keys that act only on the flexible track (rackdyn.rom.track.flexible; the [track]
#: keys added later): a dynamics study varying one must name ``track.model = "flexible"``
#: in its [fixed] table, or its elementary effects would be zero by construction.
FLEXIBLE_INPUT = (r"track\.(rail_(youngs_modulus|area|vertical_inertia|lateral_inertia|"
                  r"mass_per_length)|seat_|half_sleeper_|ballast_(block|shear)_|"
                  r"subgrade_block_|sleeper_(lateral|longitudinal)_|rack_fastener_|"
                  r"rack_joint_|rail_elements_|track_window_).*")
#: Keys of elastic rack supports in the mesh stiffness: on the flexible track the fastener is
#: a spring of the track and k_m(x) must keep rigid supports (rackdyn.rom.track.flexible,
#: "Nothing counted twice"), so a flexible-track study may not vary or set them.
SUPPORT_STIFFNESS_INPUT = r"supports\.(vertical|longitudinal)_stiffness_MN_per_m"


class StudyError(ValueError):
    """A study file that cannot be run; the message names the key and what is allowed."""


def output_unit(name: str) -> str:
    """Unit of an output name; :class:`StudyError` if rackdyn has no such output."""
    if name in OUTPUTS:
        return OUTPUTS[name]
    for pattern, unit in DYNAMICS_OUTPUTS.items():
        if re.fullmatch(pattern, name):
            return unit
    import difflib

    known = list(OUTPUTS) + ["mesh_force_mean", "mesh_force_rms",
                             "pinion_angular_acceleration_rms",
                             "axle_load_transfer_bogie_1_percent",
                             "rack_fastener_vertical_force_max",
                             "rack_fastener_longitudinal_force_max"]
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise StudyError(f"[study] outputs: unknown output {name!r}{hint}; allowed: "
                     f"{', '.join(OUTPUTS)}, or a quantity of the dynamics "
                     "(mesh_force_mean, mesh_force_rms, pinion_angular_acceleration_rms, "
                     "axle_load_transfer_bogie_<i>[_percent], sperling_..., "
                     "rack_fastener_<longitudinal|vertical>_force_<max|mean|rms> on the "
                     "flexible track, ...)")


def _needs(name: str) -> str:
    if name in GEOMETRY_OUTPUTS:
        return "geometry"
    return "stiffness" if name in STIFFNESS_OUTPUTS else "dynamics"


@dataclass(frozen=True)
class StudyInput:
    """One varied case key: grid values, or the range [lo, hi] of a sampled design."""

    key: str
    values: tuple = ()
    lo: float | None = None
    hi: float | None = None
    together_with: str | None = None
    label: str = ""
    source: str = ""

    @property
    def is_int(self) -> bool:
        return schema_key(self.key).kind == "int"


@dataclass(frozen=True)
class Study:
    """A parsed, validated study file."""

    design: str
    outputs: tuple[str, ...]
    inputs: tuple[StudyInput, ...]
    stiffness: str = "analytical"
    fixed: Mapping[str, Any] = field(default_factory=dict)
    name: str = "study"
    trajectories: int = 10
    levels: int = 4
    samples: int = 256
    seed: int = 1
    source: str = "<dict>"
    planned: tuple[tuple[str, str, str], ...] = ()

    @property
    def needs(self) -> set[str]:
        """The chains the outputs need: a subset of {"geometry", "stiffness", "dynamics"}."""
        return {_needs(o) for o in self.outputs}

    @property
    def track_model(self) -> str | None:
        """The track model the study names in [fixed] (``track.model``), "varied" if it is
        an input, None if the study leaves it to the case."""
        if any(i.key == "track.model" for i in self.inputs):
            return "varied"
        return self.fixed.get("track.model")

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        return {i.key: (i.lo, i.hi) for i in self.inputs}


_STUDY_KEYS = {"name", "design", "stiffness", "outputs", "trajectories", "levels", "samples",
               "seed"}
_INPUT_KEYS = {"values", "range", "steps", "with", "label", "source"}


def _refuse_unknown(what: str, given, allowed) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise StudyError(f"{what} {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")


def _whole(where: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise StudyError(f"{where} = {value!r}: must be a whole number >= {lo}")
    return value


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{where}: {value!r} is not a finite number")
    return float(value)


def _parse_input(key: str, spec, design: str) -> StudyInput:
    where = f"[inputs.\"{key}\"]"
    try:
        k = schema_key(key)
    except CaseError as exc:
        raise StudyError(f"{where}: {exc}") from None
    if k.kind == "floats":
        raise StudyError(f"{where}: a list-valued key cannot be varied; vary a single value")
    if not isinstance(spec, Mapping):
        raise StudyError(f"{where} must be a table with values = [...] or range = [lo, hi]")
    _refuse_unknown(f"{where}: unknown entry", spec, _INPUT_KEYS)
    if ("values" in spec) == ("range" in spec):
        raise StudyError(f"{where}: give exactly one of values = [...] or range = [lo, hi]")
    with_ = spec.get("with")
    doc = {"label": str(spec.get("label", "")), "source": str(spec.get("source", ""))}
    if with_ is not None and design != "grid":
        raise StudyError(f"{where}: with = {with_!r} applies to grid designs only")
    numeric = k.kind in ("float", "int")
    if "values" in spec:
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise StudyError(f"{where} values = {values!r}: must be a non-empty list")
        if design != "grid":
            raise StudyError(f"{where}: a {design} design samples a range; give "
                             "range = [lo, hi] instead of values")
        if numeric:
            values = [_number(f"{where} values", v) for v in values]
        if k.kind == "int":
            values = [int(v) if float(v).is_integer() else v for v in values]
        return StudyInput(key, tuple(values), together_with=with_, **doc)
    rng = spec["range"]
    if not numeric:
        raise StudyError(f"{where}: {key} is a {k.kind} key; give values = [...], not a range")
    if not isinstance(rng, list) or len(rng) != 2:
        raise StudyError(f"{where} range = {rng!r}: must be [lo, hi]")
    lo, hi = (_number(f"{where} range", v) for v in rng)
    if lo == hi:
        raise StudyError(f"{where} range = {rng!r} is empty: lo must be below hi")
    if lo > hi:
        raise StudyError(f"{where} range = {rng!r} is reversed: lo must be below hi")
    if design == "grid":
        steps = _whole(f"{where} steps", spec.get("steps"), 2)
        values = np.linspace(lo, hi, steps)
        if k.kind == "int":
            values = np.round(values)
            if len(set(values)) != steps:
                raise StudyError(f"{where}: {steps} steps over {rng!r} repeat whole numbers")
            values = values.astype(int)
        return StudyInput(key, tuple(v.item() for v in values), lo, hi, together_with=with_,
                          **doc)
    if "steps" in spec:
        raise StudyError(f"{where}: steps applies to grid designs only")
    return StudyInput(key, (), lo, hi, **doc)


def parse_study(data: Mapping[str, Any], source: str = "<dict>") -> Study:
    """A validated :class:`Study` from TOML data (see the module docstring for the format)."""
    unknown = set(data) - {"study", "fixed", "inputs", "planned"}
    if unknown:
        raise StudyError(f"{source}: unknown table [{sorted(unknown)[0]}]; allowed: [study], "
                         "[fixed], [inputs.\"section.key\"], [planned.\"section.key\"]")
    head = data.get("study")
    if not isinstance(head, Mapping):
        raise StudyError(f"{source}: the [study] table is missing")
    _refuse_unknown("[study] unknown key", head, _STUDY_KEYS)
    design = head.get("design")
    if design not in DESIGNS:
        raise StudyError(f"[study] design = {design!r}: must be one of {', '.join(DESIGNS)}")
    method = head.get("stiffness", "analytical")
    if method not in METHODS:
        raise StudyError(f"[study] stiffness = {method!r}: must be one of {', '.join(METHODS)}")
    outputs = head.get("outputs")
    if not isinstance(outputs, list) or not outputs:
        raise StudyError("[study] outputs: must be a non-empty list of output names")
    for o in outputs:
        output_unit(str(o))
    fixed = data.get("fixed", {})
    if not isinstance(fixed, Mapping):
        raise StudyError("[fixed] must be a table of \"section.key\" = value")
    for key in fixed:
        try:
            schema_key(key)
        except CaseError as exc:
            raise StudyError(f"[fixed]: {exc}") from None
    raw_inputs = dict(data.get("inputs", {}))
    planned = []
    for key, spec in dict(data.get("planned", {})).items():
        spec = spec if isinstance(spec, Mapping) else {}
        label, src = str(spec.get("label", "")), str(spec.get("source", ""))
        try:  # a planned input joins the study once the case has its key and it has a range
            schema_key(key)
        except CaseError:
            planned.append((key, label, src))
            continue
        if "range" not in spec and "values" not in spec:
            planned.append((key, label, "the case has this key now: give its range and the "
                            "range's source to vary it"))
            continue
        if key in raw_inputs:
            raise StudyError(f"[planned.\"{key}\"] is also in [inputs]; keep one")
        raw_inputs[key] = spec
    if not raw_inputs:
        raise StudyError("[inputs]: a study needs at least one input "
                         "([inputs.\"section.key\"] with values or range)")
    inputs = tuple(_parse_input(k, v, design) for k, v in raw_inputs.items())
    keys = [i.key for i in inputs]
    for key in keys:
        if key in fixed:
            raise StudyError(f"[inputs.\"{key}\"] is also in [fixed]; keep one")
    for inp in inputs:
        if inp.together_with is None:
            continue
        if inp.together_with not in keys or inp.together_with == inp.key:
            raise StudyError(f"[inputs.\"{inp.key}\"] with = {inp.together_with!r}: must name "
                             f"another input ({', '.join(k for k in keys if k != inp.key)})")
        leader = inputs[keys.index(inp.together_with)]
        if leader.together_with is not None:
            raise StudyError(f"[inputs.\"{inp.key}\"] with = {inp.together_with!r}: that input "
                             "itself varies with another; name the first one")
        if len(leader.values) != len(inp.values):
            raise StudyError(f"[inputs.\"{inp.key}\"] has {len(inp.values)} values, "
                             f"{inp.together_with} has {len(leader.values)}: inputs varied "
                             "together need the same count")
    _check_track_model(fixed, inputs, [str(o) for o in outputs])
    kw = {}
    for name, lo in (("trajectories", 2), ("levels", 2), ("samples", 2), ("seed", 0)):
        if name in head:
            kw[name] = _whole(f"[study] {name}", head[name], lo)
    if design == "morris" and kw.get("levels", 4) % 2:
        raise StudyError(f"[study] levels = {kw['levels']}: Morris needs an even level count")
    n = kw.get("samples", 256)
    if design == "sobol" and n & (n - 1):
        raise StudyError(f"[study] samples = {n}: the Sobol' sequence needs a power of 2 "
                         f"(e.g. {1 << (n.bit_length() - 1)} or {1 << n.bit_length()})")
    return Study(design, tuple(str(o) for o in outputs), inputs, method, dict(fixed),
                 str(head.get("name", Path(source).stem)), source=source,
                 planned=tuple(planned), **kw)


def _check_track_model(fixed, inputs, outputs) -> None:
    """Flexible-track outputs and inputs need ``track.model = "flexible"`` named in [fixed]
    (never the case's default, which may change); the flexible track refuses elastic supports
    in k_m (they would count the fastener twice)."""
    keys = [i.key for i in inputs]
    model = "varied" if "track.model" in keys else fixed.get("track.model")
    need = "set \"track.model\" = \"flexible\" in the study's [fixed] table"
    for o in outputs:
        if re.fullmatch(FLEXIBLE_OUTPUT, o) and model != "flexible":
            now = ("track.model varies" if model == "varied" else
                   f"track.model = {model!r}" if model else "track.model is not set")
            raise StudyError(f"[study] outputs: {o!r} exists on the flexible track only "
                             f"({now}); {need}")
    if {_needs(o) for o in outputs} & {"dynamics"} and model not in ("flexible", "varied"):
        for key in keys:
            if re.fullmatch(FLEXIBLE_INPUT, key):
                raise StudyError(f"[inputs.\"{key}\"] acts on the flexible track only (track."
                                 f"model = {model!r} {'in [fixed]' if model else 'not set'});"
                                 f" {need}")
    if model == "flexible":
        for key in keys + [k for k, v in fixed.items() if v != math.inf]:
            if re.fullmatch(SUPPORT_STIFFNESS_INPUT, key):
                raise StudyError(f"{key}: elastic rack supports in the mesh stiffness are "
                                 "not allowed on the flexible track, whose rack fasteners "
                                 "already hold them (vary track.rack_fastener_vertical_"
                                 "stiffness_MN_per_m / _longitudinal_ instead); allowed: inf")


def study_file(name: str) -> Path:
    """Path of a packaged study file ``rackdyn/app/studies/<name>.toml`` (the report's design
    studies and screening)."""
    return Path(str(resources.files("rackdyn.app").joinpath("studies", f"{name}.toml")))


def load_study(path) -> Study:
    """Read and validate a study file (TOML)."""
    path = Path(path)
    return parse_study(read_toml(path, "study file", StudyError), str(path))


# --------------------------------------------------------------------------- samplers


def _problem(bounds: Mapping[str, tuple[float, float]]) -> dict:
    return {"num_vars": len(bounds), "names": list(bounds),
            "bounds": [[float(lo), float(hi)] for lo, hi in bounds.values()]}


def sample_design(design: str, bounds: Mapping[str, tuple[float, float]], n: int,
                  seed: int = 1, levels: int = 4) -> np.ndarray:
    """Sample points (runs x inputs) of a Morris or Sobol design through SALib.

    ``design="morris"``: ``n`` trajectories on a ``levels``-level grid (SALib.sample.morris,
    Morris 1991), n (d + 1) runs. ``design="sobol"``: ``n`` base samples of the scrambled
    Sobol' sequence in Saltelli's scheme without second-order terms (SALib.sample.sobol),
    n (d + 2) runs; ``n`` a power of 2 keeps the sequence's balance.
    """
    problem = _problem(bounds)
    if design == "morris":
        from SALib.sample import morris

        return morris.sample(problem, N=n, num_levels=levels, seed=seed)
    if design == "sobol":
        from SALib.sample import sobol

        return sobol.sample(problem, n, calc_second_order=False, seed=seed)
    raise StudyError(f"design = {design!r}: must be morris or sobol to be sampled")


def analyse_design(design: str, bounds: Mapping[str, tuple[float, float]], X: np.ndarray,
                   y: np.ndarray, levels: int = 4, seed: int = 1) -> pd.DataFrame:
    """Sensitivity indices of one output ``y`` (one value per run of ``X``), through SALib.

    Morris (SALib.analyze.morris): ``mu`` (mean elementary effect), ``mu_star`` (mean of its
    absolute value, Campolongo et al. 2007), ``sigma`` (its standard deviation: non-linearity
    or interaction), ``mu_star_conf`` (95 % bootstrap half-width); elementary effects in the
    output's unit per input range. Sobol (SALib.analyze.sobol, Saltelli 2010 / Jansen 1999
    estimators): ``S1``, ``ST`` and their 95 % confidence half-widths. Index: the input names.
    """
    problem = _problem(bounds)
    y = np.asarray(y, dtype=float)
    if design == "morris":
        from SALib.analyze import morris

        res = morris.analyze(problem, np.asarray(X, dtype=float), y, num_levels=levels,
                             seed=seed)
        cols = ("mu", "mu_star", "sigma", "mu_star_conf")
    elif design == "sobol":
        from SALib.analyze import sobol

        res = sobol.analyze(problem, y, calc_second_order=False, seed=seed)
        cols = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        raise StudyError(f"design = {design!r}: must be morris or sobol to be analysed")
    return pd.DataFrame({c: np.asarray(res[c], dtype=float) for c in cols},
                        index=pd.Index(problem["names"], name="input"))


def design_points(study: Study) -> tuple[list[dict[str, Any]], np.ndarray | None]:
    """The runs of a study as {key: file value} dicts, and the sample matrix (sampled only).

    Grid: the product over the inputs varied alone, each with its followers (``with``)
    zipped in. Sampled: SALib's points; whole-number keys are rounded for the case (the
    analysis uses the unrounded sample, whose level structure Morris needs).
    """
    if study.design == "grid":
        groups = [i for i in study.inputs if i.together_with is None]
        followers = {g.key: [i for i in study.inputs if i.together_with == g.key]
                     for g in groups}
        axes = []
        for g in groups:
            members = [g] + followers[g.key]
            axes.append([{m.key: m.values[j] for m in members} for j in range(len(g.values))])
        points = [dict(itertools.chain.from_iterable(d.items() for d in combo))
                  for combo in itertools.product(*axes)]
        return points, None
    n = study.trajectories if study.design == "morris" else study.samples
    X = sample_design(study.design, study.bounds, n, study.seed, study.levels)
    points = []
    for row in X:
        points.append({i.key: (int(round(v)) if i.is_int else float(v))
                       for i, v in zip(study.inputs, row, strict=True)})
    return points, X


# --------------------------------------------------------------------------- runs


def input_hash(case: Case, stiffness: str, outputs) -> str:
    """SHA-256 (hex) of everything a run's values depend on: the whole case (file values),
    the stiffness method, the sorted outputs, :data:`STUDY_VERSION` and the code version of
    what computes them (:func:`rackdyn.meshes.provenance.code_version` of meshes, fem and rom
    and of this module, whose :func:`run_one` picks each output's value), so a changed model
    never serves an old part; the command line, the report and the benchmarks are not in it."""
    from rackdyn.meshes.provenance import code_version

    record = {"version": STUDY_VERSION, "case": case.to_toml_dict(), "stiffness": stiffness,
              "outputs": sorted(outputs),
              "code": code_version("meshes", "fem", "rom", files=[__file__])}
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()


#: Per-process memo of stiffness curves and series: designs that change only non-stiffness
#: keys (damping, traction rod height, ...) share one curve. Keyed by the sections the
#: stiffness depends on; a few entries, since a study changes one design at a time.
_MEMO: dict[str, tuple] = {}
_MEMO_SIZE = 8
_STIFFNESS_SECTIONS = ("gear", "rack", "supports", "material", "stiffness")


def _stiffness(case: Case, method: str, want_series: bool):
    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.rom.stiffness.model import fit_curve

    data = case.to_toml_dict()
    key = json.dumps([method, {s: data[s] for s in _STIFFNESS_SECTIONS}], sort_keys=True,
                     default=str)
    curve, series = _MEMO.get(key, (None, None))
    if curve is None:
        curve = stiffness_curve(case, method, "bay", None, progress=False)
    if want_series and series is None:
        series = fit_curve(curve, case)
    if len(_MEMO) >= _MEMO_SIZE and key not in _MEMO:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[key] = (curve, series)
    return curve, series


def _stiffness_rows(curve, case: Case) -> dict[str, float]:
    """Stiffness outputs of a bay curve (rackdyn.rom.analysis.bay_curve.bay_summary)."""
    from rackdyn.rom.analysis.bay_curve import bay_summary

    return bay_summary(curve, case.supports.spacing).as_dict("mesh_stiffness_")


def run_one(case: Case, stiffness: str, outputs) -> pd.DataFrame:
    """The requested outputs of one case: rows (quantity, value, unit), in ``outputs`` order."""
    needs = {_needs(o) for o in outputs}
    flexible = [o for o in outputs if re.fullmatch(FLEXIBLE_OUTPUT, o)]
    if flexible and case.track.model != "flexible":
        raise StudyError(f"output {flexible[0]!r} exists on the flexible track only (this "
                         f"case: track.model = {case.track.model!r}); set \"track.model\" = "
                         "\"flexible\" in the study's [fixed] table")
    values: dict[str, float] = {}
    if "geometry" in needs:
        from rackdyn.meshes.geometry import pinion_rack_geometry

        geo = pinion_rack_geometry(case)
        values.update({name: float(getattr(geo, name)) for name in GEOMETRY_OUTPUTS})
    if needs & {"stiffness", "dynamics"}:
        curve, series = _stiffness(case, stiffness, "dynamics" in needs)
        if "stiffness" in needs:
            values.update(_stiffness_rows(curve, case))
        if "dynamics" in needs:
            from rackdyn.rom.analysis.operating_points import OperatingPoint, run_points

            op = case.operation
            [(df, _)] = run_points(case, series, [OperatingPoint(stiffness, op.grade, op.speed)])
            values.update(dict(zip(df.quantity, df.value, strict=True)))
    missing = [o for o in outputs if o not in values]
    if missing:
        raise StudyError(f"output {missing[0]!r} is not produced for this case (the dynamics "
                         "gives e.g. one axle_load_transfer_bogie_<i> per bogie)")
    return pd.DataFrame({"quantity": list(outputs), "value": [values[o] for o in outputs],
                         "unit": [output_unit(o) for o in outputs]})


def _task(case: Case, stiffness: str, outputs, digest: str):
    return digest, run_one(case, stiffness, outputs)


@dataclass
class StudyResult:
    """The tidy table of a study and, for sampled designs, its sensitivity table."""

    table: pd.DataFrame
    sensitivity: pd.DataFrame | None
    out_dir: Path

    def dataset(self):
        """The study table as an :class:`xarray.Dataset` with SI coordinates.

        Dimension ``run``; one coordinate per varied case key in SI, named by its SI
        attribute (``gear.module`` in m for the file key ``gear.module_mm``; attributes
        ``file_key`` and ``units_of_file_key``; text keys as they are); one variable per output
        with its ``units`` ("1" for the dimensionless ones).
        """
        import xarray as xr

        from rackdyn.meshes.case import schema_key

        t = self.table
        inputs = [c for c in t.columns
                  if c not in ("run", "quantity", "value", "unit", "input_hash")]
        wide = t.pivot_table(index="run", columns="quantity", values="value", sort=False)
        units = dict(zip(t.quantity, t.unit, strict=False))
        data = {q: ("run", wide[q].to_numpy(float), {"units": "1" if units[q] == "-" else
                                                      units[q]}) for q in wide.columns}
        first = t.drop_duplicates("run").set_index("run").loc[wide.index]
        coords = {"run": wide.index.to_numpy()}
        for key in inputs:
            spec = schema_key(key)
            section = key.partition(".")[0]
            values = first[key].to_numpy()
            if spec.kind in ("float", "int"):
                values = values.astype(float) * spec.scale
            coords[f"{section}.{spec.attr}"] = ("run", values,
                                                {"file_key": key,
                                                 "units_of_file_key": spec.unit or "1"})
        return xr.Dataset(data, coords=coords)


def _write_csv(path: Path, df: pd.DataFrame) -> None:
    buf = io.StringIO()
    df.to_csv(buf, index=False, float_format="%.10g")
    atomic_write_text(path, buf.getvalue())


def build_cases(study: Study, case: Case) -> tuple[list[dict], list[Case], np.ndarray | None]:
    """The design points and their validated cases (all checked before anything runs)."""
    points, X = design_points(study)
    cases = []
    for run, point in enumerate(points):
        try:
            cases.append(with_overrides(case, {**study.fixed, **point},
                                        source=f"{case.source} + {study.name} run {run}"))
        except CaseError as exc:
            shown = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v!r}"
                              for k, v in point.items())
            raise StudyError(f"{study.source}: run {run} ({shown}) is not a valid case: "
                             f"{exc}") from None
    return points, cases, X


def run_study(study: Study, case: Case, out_dir, *, workers: int | None = None,
              scheduler: str | None = None, progress: bool = True) -> StudyResult:
    """Run (or resume) a study; writes and returns its tables (see the module docstring).

    Parameters
    ----------
    study : the study (:func:`load_study`)
    case : the base case every run starts from
    out_dir : output directory
    workers : processes (default: both cores when the outputs need the dynamics, else 1:
        a geometry or analytical stiffness run takes well under a second, less than starting
        a process; FE runs use the solver's threads)
    scheduler : Dask scheduler address ``tcp://HOST:PORT``: the runs go to that cluster
    progress : show a progress bar of the runs
    """
    from rackdyn.rom.parallel import map_tasks

    out = Path(out_dir)
    points, cases, X = build_cases(study, case)
    digests = [input_hash(c, study.stiffness, study.outputs) for c in cases]
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    todo = [(c, study.stiffness, study.outputs, d) for c, d in zip(cases, digests, strict=True)
            if not (parts / f"{d}.csv").exists()]
    todo = list({t[3]: t for t in todo}.values())  # identical runs (e.g. rounded ints) once
    if workers is None:
        workers = (os.cpu_count() or 1) if "dynamics" in study.needs else 1
    bar = None
    if progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(set(digests)), initial=len(set(digests)) - len(todo),
                   desc=study.name, unit="run")

    def done(result):
        digest, df = result
        _write_csv(parts / f"{digest}.csv", df)
        if bar is not None:
            bar.update()

    try:
        map_tasks(_task, todo, done, workers=max(1, min(workers, len(todo))),
                  scheduler=scheduler)
    finally:
        if bar is not None:
            bar.close()
    return collect(study, points, digests, X, out)


def collect(study: Study, points, digests, X, out: Path) -> StudyResult:
    """Assemble ``study.csv`` (and ``sensitivity.csv``) from the parts."""
    frames = []
    for run, (point, digest) in enumerate(zip(points, digests, strict=True)):
        df = pd.read_csv(out / "parts" / f"{digest}.csv")
        for j, (key, value) in enumerate(point.items()):
            df.insert(j, key, value)
        df.insert(0, "run", run)
        df["input_hash"] = digest
        frames.append(df)
    table = pd.concat(frames, ignore_index=True)
    _write_csv(out / "study.csv", table)
    sens = None
    if X is not None:
        rows = []
        for output in study.outputs:
            y = table[table.quantity == output].sort_values("run").value.to_numpy()
            idx = analyse_design(study.design, study.bounds, X, y, study.levels, study.seed)
            main = "mu_star" if study.design == "morris" else "ST"
            rank = idx[main].rank(ascending=False, method="min").astype(int)
            for name in idx.index:
                for col in idx.columns:
                    rows.append({"output": output, "unit": output_unit(output), "input": name,
                                 "index": col, "value": float(idx.loc[name, col]),
                                 "rank": int(rank[name])})
        sens = pd.DataFrame(rows)
        _write_csv(out / "sensitivity.csv", sens)
    return StudyResult(table, sens, out)
