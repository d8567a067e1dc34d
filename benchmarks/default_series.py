"""The set-up the strength and life benchmarks share: the default case, its analytical
stiffness curve, the Fourier series fitted to it, and the time loop compiled and the track
built by a short first run, so that what a benchmark times afterwards is warm."""

from __future__ import annotations

import warnings


def default_series():
    """(case, curve, series): the default case, its analytical curve (the Sainsot range
    warnings silenced) and the fitted series, after a 0.05 s warm-up run."""
    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.dynamics.simulate import simulate
    from rackdyn.rom.stiffness.model import fit_curve

    case = default_case()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        curve = stiffness_curve(case, "analytical")
    series = fit_curve(curve, case)
    simulate(case, series, duration=0.05, progress=False)  # compile and build the track
    return case, curve, series
