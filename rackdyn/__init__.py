"""rackdyn: mesh stiffness and vehicle-track dynamics of rack-and-pinion (cog) railways.

The packages: :mod:`rackdyn.meshes` (case, geometry, Gmsh meshes), :mod:`rackdyn.fem`
(stiffness methods), :mod:`rackdyn.rom` (Fourier model, coupled dynamics) and
:mod:`rackdyn.validation` (sweeps, report, command line).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rackdyn")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0+unknown"
