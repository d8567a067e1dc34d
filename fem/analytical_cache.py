"""The analytical stiffness curve, kept in the result cache.

Every command that runs the dynamics on the analytical method computes the same curve of
its case: 0.03-0.15 s (the first call of a process the slower), and the rack bar's banded
Cholesky solve imports scipy.linalg (0.16-0.18 s more in a process that has no other use
for it, such as ``rackdyn simulate`` on the lumped track; measured warm, two idle cores).
:func:`analytical_curve` keeps the curve in the result cache
(:mod:`rackdyn.fem.fe_cache`, the FE curves' cache: ``$RACKDYN_CACHE_DIR`` or
``~/.cache/rackdyn``; about 30 kB an entry), under a key of the case's gear, rack, supports
and material sections, the pinion positions, the span and the source of rackdyn.meshes and
rackdyn.fem, and loads it from there in later runs (about 1 ms).

The warnings the computation gave (the Sainsot fillet formula's range, say) belong to the
curve: they are stored with it and issued again on every load, so a user sees the same
warnings whether the curve was computed or loaded.
"""

from __future__ import annotations

import importlib
import json
import warnings

import numpy as np

from . import fe_cache
from .curve import StiffnessCurve

__all__ = ["analytical_curve"]

#: The curve's arrays of an entry (StiffnessCurve fields).
_ARRAYS = ("position", "mesh_stiffness", "pair_stiffness", "load_share", "pairs_in_contact")


def _category(path: str) -> type[Warning]:
    """The warning class named ``module:qualname`` (UserWarning if it cannot be found)."""
    module, _, name = path.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in name.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return UserWarning
    return obj if isinstance(obj, type) and issubclass(obj, Warning) else UserWarning


def _issue(recorded) -> None:
    for category, message in recorded:
        warnings.warn(message, _category(category), stacklevel=3)


def analytical_curve(case, span: str = "bay", n_positions: int | None = None) -> StiffnessCurve:
    """:func:`rackdyn.fem.analytical.analytical_curve` of ``case`` over ``span`` with
    ``n_positions`` positions, from the result cache if it holds it (the same arrays, bit for
    bit), else computed and stored; its warnings issued either way."""
    from rackdyn.meshes.geometry import pinion_rack_geometry

    from .analytical import analytical_curve as compute
    from .analytical import positions_for

    geo = pinion_rack_geometry(case)
    x = positions_for(geo, case.stiffness.positions_per_pitch, span, None, n_positions, None)
    key = fe_cache.cache_key(case, positions=x, method="analytical", span=span)
    hit = fe_cache.load(key)
    if hit is not None:
        meta = json.loads(str(hit["metadata_json"]))
        if "case" in meta:  # the case file's name is not part of the key
            meta["case"] = case.source
        curve = StiffnessCurve("analytical", *(hit[name] for name in _ARRAYS),
                               float(hit["pitch"]), float(hit["support_spacing"]), meta)
        _issue(json.loads(str(hit["warnings_json"])))
        return curve
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        curve = compute(case, span=span, n_positions=n_positions)
    recorded = []
    for w in caught:
        entry = (f"{w.category.__module__}:{w.category.__qualname__}", str(w.message))
        if entry not in recorded:
            recorded.append(entry)
    fe_cache.store(key, {**{name: np.asarray(getattr(curve, name)) for name in _ARRAYS},
                         "pitch": np.array(curve.pitch),
                         "support_spacing": np.array(curve.support_spacing),
                         "metadata_json": np.array(json.dumps(curve.metadata)),
                         "warnings_json": np.array(json.dumps(recorded))})
    _issue(recorded)
    return curve
