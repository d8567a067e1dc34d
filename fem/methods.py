"""One entry point to the three mesh stiffness methods.

``stiffness_curve(case, method)`` dispatches to :func:`rackdyn.fem.analytical.analytical_curve`
(potential-energy method, Chen & Shao / Sainsot / Hertz, docs/theory/stiffness.md),
:func:`rackdyn.fem.iso6336.iso_curve` (ISO 6336-1 method B, engagement only) or
:func:`rackdyn.fem.fe_stiffness.fe_curve` (3D hexahedral FE, scikit-fem). The command line,
the sweeps, the report and the Python API all call this one function. A rack of several
lamellae (Abt) gives the whole pinion's curve, every lamella-disc pair shared through the
pinion shaft (:func:`rackdyn.fem.lamellae.lamella_curves`; its ``.lamellae`` hold each
pair's curve). A ladder rack (``[rack] system = "riggenbach"``) runs through the same three:
its rungs and cheeks in the analytical method (:mod:`rackdyn.fem.ladder`) and the FE model
(:mod:`rackdyn.meshes.ladder_mesh`), its tooth engagement in ISO's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: the command line reads METHODS without pandas
    from rackdyn.meshes.case import Case

    from .curve import StiffnessCurve

__all__ = ["METHODS", "stiffness_curve"]

#: The stiffness method names, in the order the report shows them: the one list the command
#: line, the sweeps, the studies, the limits and the report read.
METHODS = ("analytical", "fe", "iso")


def stiffness_curve(case: Case, method: str, span: str = "bay", n_positions: int | None = None,
                    *, size: float | None = None, progress: bool = True,
                    max_memory: float | None = None) -> StiffnessCurve:
    """The mesh stiffness curve k_m(x) [N/m] of ``method`` over the pinion position x [m].

    Parameters
    ----------
    case : the case (SI)
    method : "analytical", "fe" or "iso"
    span : "bay" (one support bay, default) or "segment" (the whole rack segment)
    n_positions : number of pinion positions (default: from the case's [stiffness] section)
    size : FE element size at the loaded flanks [m] (method "fe" only; default the case's
        ``fe_mesh_size_mm``)
    progress : show the FE solve progress bar (method "fe")
    max_memory : memory limit [bytes] the curve's estimate
        (:func:`rackdyn.fem.resources.stiffness_estimate`) is checked against before anything
        is computed (default: this machine's memory)

    Raises
    ------
    ValueError
        An unknown method, or ``size`` given for a method other than "fe".
    CaseError
        A rack the methods do not model (:func:`rackdyn.meshes.rack_systems.check_stiffness_model`).
    rackdyn.meshes.resources.MemoryLimitError
        (a ValueError) the curve needs more memory than ``max_memory``; the message and the
        attributes ``needed``, ``available`` [bytes] and ``change`` say what to change.
    """
    if method not in METHODS:
        raise ValueError(f"method {method!r}: must be one of {', '.join(METHODS)}")
    if size is not None and method != "fe":
        raise ValueError(f"size = {size!r} m: the FE mesh size applies to method 'fe' only, "
                         f"not {method!r}")
    from rackdyn.meshes.rack_systems import check_stiffness_model

    check_stiffness_model(case)
    from rackdyn.meshes.resources import check_memory

    from .resources import curve_size, stiffness_estimate

    n = curve_size(case, method, span, n_positions)
    est = stiffness_estimate(method, n, case.stiffness.fe_mesh_size if size is None else size)
    check_memory(est, max_memory, "use fewer n_positions" + (" or a larger size [m]"
                                                             if method == "fe" else ""))
    if case.rack.lamellae > 1:  # the whole pinion: every lamella-disc pair, shared by the shaft
        from .lamellae import lamella_curves

        return lamella_curves(case, method, span=span, n_positions=n_positions, size=size,
                              progress=progress).total
    if method == "analytical":  # kept in the result cache (rackdyn.fem.analytical_cache)
        from .analytical_cache import analytical_curve

        return analytical_curve(case, span=span, n_positions=n_positions)
    if method == "iso":
        from .iso6336 import iso_curve

        return iso_curve(case, span=span, n_positions=n_positions)
    from .fe_stiffness import fe_curve

    return fe_curve(case, span=span, n_positions=n_positions, size=size, progress=progress)
