"""Statics of a case on a smooth grade: the hand statics' mesh force, and the model's own
static equilibrium read out as the channels of a simulation.

Two independent routes to the same mean state, which the report and the tests set side by
side: :func:`static_mesh_force` is the free-body statics of the drive
(:func:`rackdyn.rom.vehicle.drive.drive_statics`, every equation in that module's docstring);
:func:`static_channels` is the Newton solution of the full nonlinear model
(:func:`rackdyn.rom.dynamics.simulate.prepare`) passed through the simulation's output rows.
"""

from __future__ import annotations

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.rom.vehicle.drive import drive_statics

__all__ = ["static_channels", "static_mesh_force"]


def static_mesh_force(case: Case, grade: float) -> float:
    """Mean normal mesh force per pinion [N] that statics requires on the grade tan(theta) [-].

    (1 - s_a) (m g sin(theta) + W) / (number of pinions) / cos(alpha): the grade force plus
    the modelled running resistance W (rackdyn.rom.vehicle.traction.running_resistance), less
    the share s_a the driven wheels pull in a mixed drive, shared equally, along the line of
    action; the ``mesh_force`` of :func:`rackdyn.rom.vehicle.drive.drive_statics`.
    """
    return drive_statics(case, grade).mesh_force


def static_channels(case: Case, stiffness, grade: float, speed: float):
    """Output channels of the model's static equilibrium on smooth track, labelled.

    ``stiffness``: a series, a table or N/m; ``grade`` tan(theta) [-]; ``speed`` [m/s]. The
    state solved by rackdyn.rom.dynamics.simulate.prepare (Newton on the time loop's kernel),
    passed through the simulation's output rows. Returns an :class:`xarray.Dataset` with the
    variables, dimensions and units of a simulation's histories, without time
    (``ds["mesh_force"].sel(pinion=1)`` [N], ``ds["wheel_vertical_force"]`` over
    (wheelset, side) [N], ...; rackdyn.rom.dynamics.channels.static_dataset).
    """
    from rackdyn.rom.dynamics.channels import static_dataset
    from rackdyn.rom.dynamics.simulate import prepare

    prep = prepare(case, stiffness, [grade], [speed], duration=1e-3, irregularity=False)
    state = prep.equilibria[0].state[None].copy()
    # the flexible track's kernel appends its own channels (rackdyn.rom.dynamics.simulate)
    chans = prep.systems[0].output_channels + getattr(prep.kernel, "track_output_channels", ())
    out = np.empty((1, len(chans)))
    prep.kernel.outputs(state, out)
    return static_dataset(out[0], chans)
