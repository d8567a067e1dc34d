"""rackdyn: mesh stiffness and vehicle-track dynamics of rack-and-pinion (cog) railways.

The Python API (SI units throughout: m, rad, kg, N, s; a grade is tan(theta), a speed m/s)::

    import rackdyn

    case = rackdyn.default_case()                  # or rackdyn.load_case("my.toml")
    geo = rackdyn.geometry(case)                   # radii [m], contact ratio [-], ...
    curve = rackdyn.stiffness_curve(case, "analytical")   # k_m(x) [N/m] over one bay
    series = rackdyn.fit_series(curve, case)       # Fourier series of k_m(x)
    result = rackdyn.simulate(case, series, grade=0.1, speed=30 / 3.6, duration=1.0)
    table = rackdyn.sweep(case, "out/sweep", ["iso"], grades=[0.05, 0.25])
    index = rackdyn.build_report(case, "out/report", ["analytical", "iso"])

=========================  ==================================================================
name                       what it is (the one implementation it re-exports)
=========================  ==================================================================
``load_case(path)``        case file (TOML, keys with units) -> validated :class:`Case`
                           (:func:`rackdyn.meshes.case.load_case`); ``None``: the default
``default_case()``         the study's case (:func:`rackdyn.meshes.case.default_case`)
``geometry(case)``         pitch/base/tip/root radii [m], path of contact [m], contact ratio
                           [-] (:func:`rackdyn.meshes.geometry.pinion_rack_geometry`)
``stiffness_curve``        ``(case, method, span="bay", n_positions=None, *, size=None [m],
                           progress=True)``: k_m(x) [N/m] of "analytical", "fe" or "iso"
                           (:func:`rackdyn.fem.methods.stiffness_curve`)
``fit_series``             ``(curve, case, n_terms=None, rms_target_percent=None)``: the
                           Fourier series of a curve, k(x) [N/m]
                           (:func:`rackdyn.rom.stiffness.model.fit_curve`)
``simulate``               ``(case, stiffness, grade=None [-], speed=None [m/s], duration=None
                           [s], seed=None, ...)``: a result whose ``histories`` are an
                           xarray Dataset (dims time, pinion, wheelset, side, ...; a ``units``
                           attribute on every variable), with ``indices()``, ``spectrum()``,
                           ``to_netcdf()``, ``to_parquet()``
                           (:func:`rackdyn.rom.dynamics.simulate.simulate`)
``sweep``                  ``(case, out_dir, methods, grades [-], speeds [m/s], ...)``: the
                           grade and speed sweeps as a tidy table (value, unit)
                           (:func:`rackdyn.app.sweep.run_sweep`)
``life``                   ``(case, out_dir, method="analytical", *, duration [s], ...)``: the
                           strength and life of pinion, rack teeth and fasteners for the
                           case's [traffic]: tidy tables with units (damage per passage and
                           per year, stresses [MPa], S_F, S_H, K_v)
                           (:func:`rackdyn.app.life.run_life`)
``route``                  ``(route, case, out_dir=None, *, stiffness="analytical", ...)``:
                           a route (file or :class:`rackdyn.meshes.route.Route`) checked and
                           run section by section: the per-section summary with units and
                           the histories along distance (:func:`rackdyn.app.route.run_route`)
``build_report``           ``(case, out_dir, methods, *, grades [-], speeds [m/s], duration
                           [s], ...)``: the HTML report, returns the path of ``index.html``
                           (:func:`rackdyn.app.report.build_report`)
``Case``, ``CaseError``    the case type and the error a bad case raises (a ValueError)
``geometry_summary``       ``(geometry)``: the geometry as readable text
                           (:func:`rackdyn.meshes.geometry.geometry_summary`)
``drive_statics``          ``(case, grade [-])``: the hand statics of the drive on a smooth
                           grade: pinion and mesh force [N], wheelset loads and axle load
                           transfer [N] with its split by cause, adhesion demand [-]
                           (:func:`rackdyn.rom.vehicle.drive.drive_statics`)
``static_mesh_force``      ``(case, grade [-])``: the mean normal mesh force per pinion [N]
                           statics requires (:func:`rackdyn.rom.analysis.statics.static_mesh_force`)
``simulation_indices``     ``(histories, case, grade [-], speed [m/s])``: the ride and safety
                           indices of a run as (quantity, value, unit) rows
                           (:func:`rackdyn.rom.analysis.indices.simulation_indices`)
``amplitude_spectrum``     ``(x, dt [s], window="boxcar")``: one-sided peak-amplitude spectrum,
                           frequencies [Hz]
                           (:func:`rackdyn.rom.analysis.spectra.amplitude_spectrum`)
``channel_spectrum``       ``(histories, variable="mesh_force", window="hann", **coords)``:
                           the spectrum of one channel of a run, e.g. ``pinion=1``
                           (:func:`rackdyn.rom.analysis.spectra.channel_spectrum`)
``find_mesh_peaks``        ``(freq [Hz], spectrum, f_mesh [Hz], f_support [Hz], ...)``: the mesh
                           line, its sidebands and harmonics located in a spectrum
                           (:func:`rackdyn.rom.analysis.spectra.find_mesh_peaks`)
``bay_summary``            ``(curve, support_spacing [m])``: mean, extremes, RMS about the mean
                           and the spectral lines at 1/L and 1/p of a bay curve [N/m]
                           (:func:`rackdyn.rom.analysis.bay_curve.bay_summary`)
``load_compiled_kernels``  ``()``: load the kernels ``rackdyn compile`` built ahead of time for
                           this installation, so that this process's kernels start without
                           numba's compiler; True if loaded (the commands do it themselves)
                           (:func:`rackdyn.app.kernels.enable_ahead_of_time`)
=========================  ==================================================================

The names are loaded on first use (PEP 562 module ``__getattr__``), so ``import rackdyn``
stays cheap. The packages: :mod:`rackdyn.meshes` (case, geometry, Gmsh meshes),
:mod:`rackdyn.fem` (stiffness methods), :mod:`rackdyn.rom` (Fourier model, coupled dynamics,
and the analysis of a run in :mod:`rackdyn.rom.analysis`), :mod:`rackdyn.validation`
(validation runs, reference data, the report's sections) and the application layer
:mod:`rackdyn.app` (command line, limits, the resumable sweep and study runners, the
report's orchestration).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING


def _version() -> str:
    """The installed distribution's version (read on first use of ``rackdyn.__version__``:
    importing importlib.metadata and scanning the installed distributions cost 20-70 ms of
    every command's start)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rackdyn")
    except PackageNotFoundError:  # running from a source tree that was not installed
        return "0+unknown"

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from rackdyn.app.kernels import enable_ahead_of_time as load_compiled_kernels
    from rackdyn.app.life import run_life as life
    from rackdyn.app.report import build_report
    from rackdyn.app.route import run_route as route
    from rackdyn.app.sweep import run_sweep as sweep
    from rackdyn.fem.methods import stiffness_curve
    from rackdyn.meshes.case import Case, CaseError, default_case, load_case
    from rackdyn.meshes.geometry import geometry_summary
    from rackdyn.meshes.geometry import pinion_rack_geometry as geometry
    from rackdyn.rom.analysis.bay_curve import bay_summary
    from rackdyn.rom.analysis.indices import simulation_indices
    from rackdyn.rom.analysis.spectra import amplitude_spectrum, channel_spectrum, find_mesh_peaks
    from rackdyn.rom.analysis.statics import static_mesh_force
    from rackdyn.rom.dynamics.simulate import simulate
    from rackdyn.rom.stiffness.model import fit_curve as fit_series
    from rackdyn.rom.vehicle.drive import drive_statics

#: API name -> (module, attribute) it re-exports.
_API = {
    "load_case": ("rackdyn.meshes.case", "load_case"),
    "default_case": ("rackdyn.meshes.case", "default_case"),
    "Case": ("rackdyn.meshes.case", "Case"),
    "CaseError": ("rackdyn.meshes.case", "CaseError"),
    "geometry": ("rackdyn.meshes.geometry", "pinion_rack_geometry"),
    "stiffness_curve": ("rackdyn.fem.methods", "stiffness_curve"),
    "fit_series": ("rackdyn.rom.stiffness.model", "fit_curve"),
    "simulate": ("rackdyn.rom.dynamics.simulate", "simulate"),
    "sweep": ("rackdyn.app.sweep", "run_sweep"),
    "build_report": ("rackdyn.app.report", "build_report"),
    "life": ("rackdyn.app.life", "run_life"),
    "route": ("rackdyn.app.route", "run_route"),
    "geometry_summary": ("rackdyn.meshes.geometry", "geometry_summary"),
    "drive_statics": ("rackdyn.rom.vehicle.drive", "drive_statics"),
    "static_mesh_force": ("rackdyn.rom.analysis.statics", "static_mesh_force"),
    "simulation_indices": ("rackdyn.rom.analysis.indices", "simulation_indices"),
    "amplitude_spectrum": ("rackdyn.rom.analysis.spectra", "amplitude_spectrum"),
    "channel_spectrum": ("rackdyn.rom.analysis.spectra", "channel_spectrum"),
    "find_mesh_peaks": ("rackdyn.rom.analysis.spectra", "find_mesh_peaks"),
    "bay_summary": ("rackdyn.rom.analysis.bay_curve", "bay_summary"),
    "load_compiled_kernels": ("rackdyn.app.kernels", "enable_ahead_of_time"),
}

__all__ = [
    "__version__", "load_case", "default_case", "Case", "CaseError", "geometry",
    "stiffness_curve", "fit_series", "simulate", "sweep", "build_report", "life",
    "route",
    "geometry_summary",
    "drive_statics", "static_mesh_force", "simulation_indices", "amplitude_spectrum",
    "channel_spectrum", "find_mesh_peaks", "bay_summary", "load_compiled_kernels",
]


def __getattr__(name: str):
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    try:
        module, attr = _API[name]
    except KeyError:
        raise AttributeError(f"module 'rackdyn' has no attribute {name!r}") from None
    value = getattr(import_module(module), attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API) | {"__version__"})
