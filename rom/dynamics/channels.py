"""The output channels of a simulation: each one a value of a labelled variable.

A channel is one recorded signal (one row of the output matrix, rackdyn.rom.dynamics.system,
or one output of the flexible track, rackdyn.rom.dynamics.flexible_coupling). It belongs to a
**variable** of :data:`VARIABLES` (``mesh_force``, ``wheel_vertical_force``, ...), which has
its dimensions besides time and its SI unit, and sits at one coordinate along each of those
dimensions (``pinion=1``; ``wheelset=2, side="left"``). The table :data:`VARIABLES` is the one
place where a variable's dimensions and unit are written; adding a channel is one entry there
and one ``add(...)`` of its output row where the system builds its outputs.

The labelled histories of a run (:func:`histories_dataset`) are an :class:`xarray.Dataset`
with one data variable per variable, dimensions ``("time", *dims)`` and a ``units``
attribute. The flat name of a channel (:attr:`Channel.name`: the variable, its coordinates
and the unit, ``mesh_force_1_N``, ``wheel_vertical_force_2_left_N``,
``car_body_acceleration_vertical_front_m_per_s2``) is the column of the wide table that
``rackdyn simulate`` writes (``histories.parquet``, ``summary.csv``); it is made from the
channel, never parsed back into one.

Dimensions and their coordinates (:data:`DIMENSIONS`): ``pinion`` 1..P from the front,
``wheelset`` 1..4 from the front, ``side`` "left"/"right" in the direction of travel
(uphill), ``lamella`` 1..J (lamella j + 1 of rackdyn.meshes.rack_systems, the one whose
teeth stand j s p ahead of the first's; recorded only with one mesh per lamella),
``bogie`` 1..2 from the front, ``direction`` "vertical"/"lateral"/"longitudinal",
``position`` "front"/"centre"/"rear" (car-body floor points over the bogie centres and at
mid-car).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Channel",
    "DIMENSIONS",
    "UNIT_SUFFIXES",
    "VARIABLES",
    "Variable",
    "channel",
    "channels_from_json",
    "channels_to_json",
    "histories_dataset",
    "select_variables",
    "static_dataset",
    "variable_arrays",
    "wide_frame",
]

#: Each dimension's coordinate values in their order (``None``: 1..n, n from the system).
DIMENSIONS: dict[str, tuple | None] = {
    "pinion": None,
    "lamella": None,
    "wheelset": None,
    "side": ("left", "right"),
    "bogie": None,
    "direction": ("vertical", "lateral", "longitudinal"),
    "position": ("front", "centre", "rear"),
}

#: SI unit -> its spelling in a flat channel name.
UNIT_SUFFIXES = {"N": "N", "N/m": "N_per_m", "m": "m", "rad/s^2": "rad_per_s2", "N m": "N_m",
                 "m/s^2": "m_per_s2", "m/s": "m_per_s", "Pa": "Pa", "rad/s": "rad_per_s",
                 "rad": "rad"}


@dataclass(frozen=True)
class Variable:
    """A recorded quantity: its dimensions besides time, its SI unit and what it is."""

    dims: tuple[str, ...]
    unit: str
    description: str


#: The variables a simulation records (the one place of their dimensions and units).
#: Signs and definitions: rackdyn.rom.dynamics.system (vehicle) and
#: rackdyn.rom.dynamics.flexible_coupling (flexible track).
VARIABLES: dict[str, Variable] = {
    # pinions and the mesh
    "mesh_force": Variable(("pinion",), "N", "normal force of the working flank"),
    "reverse_flank_force": Variable(("pinion",), "N", "normal force of the reverse flank"),
    "mesh_tangential_force": Variable(("pinion",), "N",
                                      "net (F_w - F_r) cos(alpha), along the rack"),
    "lamella_mesh_force": Variable(("pinion", "lamella"), "N",
                                   "working-flank normal force of one pinion disc on its "
                                   "lamella (Abt)"),
    "mesh_stiffness": Variable(("pinion",), "N/m", "mesh stiffness k_m at the pinion's position"),
    "transmission_error": Variable(("pinion",), "m", "along the line of action"),
    "pinion_rack_position": Variable(("pinion",), "m", "rack position x of the pinion centre"),
    "pinion_angular_acceleration": Variable(("pinion",), "rad/s^2", "of the pinion"),
    "pinion_lift": Variable(("pinion",), "m",
                            "pinion centre's rise over the rack, from the nominal engagement"),
    "pinion_torque": Variable(("pinion",), "N m", "drive or brake torque the loop applies"),
    "pinion_rotation_rate": Variable(("pinion",), "rad/s",
                                     "rotation rate of the DOF the pinion's torque acts on"),
    "drive_train_torque": Variable(("pinion",), "N m",
                                   "torque in the shaft and coupling, motor to pinion"),
    # wheels and wheelsets
    "wheel_vertical_force": Variable(("wheelset", "side"), "N", "vertical contact force P"),
    "tread_normal_force": Variable(("wheelset", "side"), "N", "Hertz normal force of the tread"),
    "wheel_lateral_force": Variable(("wheelset", "side"), "N", "lateral force Q on the rail"),
    "flange_force": Variable(("wheelset", "side"), "N", "flange contact force"),
    "wheel_rail_lateral_displacement": Variable(("wheelset", "side"), "m", "wheel-rail offset"),
    "wheel_longitudinal_force": Variable(("wheelset", "side"), "N", "longitudinal creep force"),
    "wheelset_lateral_displacement": Variable(("wheelset",), "m", "wheelset-track offset"),
    "wheelset_yaw": Variable(("wheelset",), "rad",
                             "wheelset yaw to the track tangent (+ left; in a curve the "
                             "angle of attack)"),
    "wheel_drive_torque": Variable(("wheelset",), "N m",
                                   "drive or brake torque on the wheelset (0: not driven)"),
    "wheelset_rotation_rate": Variable(("wheelset",), "rad/s", "spin rate of the wheelset"),
    # car body and bogies
    "car_body_acceleration": Variable(("direction", "position"), "m/s^2", "floor acceleration"),
    "bogie_acceleration_vertical": Variable(("bogie",), "m/s^2", "bogie frame, vertical"),
    "bogie_acceleration_lateral": Variable(("bogie",), "m/s^2", "bogie frame, lateral"),
    "primary_vertical_force": Variable(("bogie",), "N",
                                       "primary springs and dampers, compression positive"),
    "speed_deviation": Variable((), "m/s", "car-body speed minus the reference speed"),
    "position_deviation": Variable((), "m", "car-body position minus the reference position"),
    "reference_speed": Variable((), "m/s", "reference motion's speed, uphill positive"),
    "reference_position": Variable((), "m", "reference motion's position along the track"),
    "reference_acceleration": Variable((), "m/s^2", "reference motion's acceleration"),
    # the flexible track (track.model = "flexible")
    "rail_deflection": Variable(("wheelset", "side"), "m", "rail deflection under the wheel"),
    "rack_longitudinal_displacement": Variable(("pinion",), "m", "rack under the pinion, along"),
    "rack_vertical_displacement": Variable(("pinion",), "m", "rack under the pinion, up"),
    "rack_fastener_longitudinal_force": Variable(("pinion",), "N", "on the fastener, forward"),
    "rack_fastener_vertical_force": Variable(("pinion",), "N", "on the fastener, up"),
    "rack_joint_min_opening": Variable((), "m", "smallest opening of the rack joints"),
    "sleeper_longitudinal_displacement_max": Variable(
        (), "m", "largest |u| of the window's sleepers along the track"),
    "sleeper_plastic_displacement_max": Variable(
        (), "m", "largest irreversible |u_p| of the window's sleepers (ballast law)"),
}


@dataclass(frozen=True)
class Channel:
    """One recorded signal: a variable of :data:`VARIABLES` at one coordinate per dimension."""

    variable: str
    coords: tuple = ()

    @property
    def spec(self) -> Variable:
        return VARIABLES[self.variable]

    @property
    def unit(self) -> str:
        """SI unit (:data:`UNIT_SUFFIXES` keys)."""
        return self.spec.unit

    @property
    def name(self) -> str:
        """The flat name: variable, coordinates and unit (``wheel_vertical_force_1_left_N``)."""
        return "_".join([self.variable, *map(str, self.coords), UNIT_SUFFIXES[self.unit]])

    def selection(self) -> dict:
        """{dimension: coordinate} of this channel."""
        return dict(zip(self.spec.dims, self.coords, strict=True))


def channel(variable: str, *coords) -> Channel:
    """A :class:`Channel`, checked against :data:`VARIABLES`."""
    if variable not in VARIABLES:
        raise ValueError(f"variable {variable!r} is not allowed; allowed: one of "
                         f"{', '.join(VARIABLES)} (rackdyn.rom.dynamics.channels.VARIABLES)")
    dims = VARIABLES[variable].dims
    if len(coords) != len(dims):
        raise ValueError(f"variable {variable!r} has dimensions {dims}; got coordinates "
                         f"{coords!r}")
    for dim, value in zip(dims, coords, strict=True):
        fixed = DIMENSIONS[dim]
        if fixed is not None and value not in fixed:
            raise ValueError(f"{dim}={value!r} is not allowed; allowed: {fixed}")
    return Channel(variable, tuple(coords))


def channels_to_json(channels: Sequence[Channel]) -> str:
    """The channel list as JSON (``[[variable, [coords...]], ...]``, in column order)."""
    return json.dumps([[c.variable, list(c.coords)] for c in channels])


def channels_from_json(text: str) -> tuple[Channel, ...]:
    """Inverse of :func:`channels_to_json`."""
    return tuple(channel(v, *coords) for v, coords in json.loads(text))


def select_variables(channels: Sequence[Channel], variables) -> tuple[Channel, ...]:
    """The channels of ``variables`` (names of :data:`VARIABLES`), in the channels' order.

    Raises ValueError naming a variable that is not in :data:`VARIABLES` (a variable of the
    table that these channels do not have, e.g. the flexible track's on the lumped track,
    selects nothing).
    """
    wanted = list(variables)
    unknown = [v for v in wanted if v not in VARIABLES]
    if unknown or not wanted or len(set(wanted)) != len(wanted):
        raise ValueError(
            f"channels={wanted[:5]!r} is not allowed (unknown: {unknown[:5]!r}); allowed: "
            f"distinct variable names of rackdyn.rom.dynamics.channels.VARIABLES "
            f"({', '.join(list(VARIABLES)[:6])}, ...), at least one")
    keep = set(wanted)
    return tuple(c for c in channels if c.variable in keep)


def _grid(channels: Sequence[Channel]):
    """Per variable (in first-appearance order): its coordinate values per dimension and the
    channel index of every grid point (an int array of the dimensions' shape).

    Raises ValueError when a variable's channels do not fill the product of its coordinates
    once each (every channel must have one place in a rectangular array).
    """
    groups: dict[str, list[tuple[int, Channel]]] = {}
    for i, c in enumerate(channels):
        groups.setdefault(c.variable, []).append((i, c))
    coords: dict[str, list] = {}
    for members in groups.values():
        for _, c in members:
            for dim, value in zip(c.spec.dims, c.coords, strict=True):
                seen = coords.setdefault(dim, [])
                if value not in seen:
                    seen.append(value)
    for dim, values in coords.items():  # the fixed order where a dimension has one
        fixed = DIMENSIONS[dim]
        coords[dim] = ([v for v in fixed if v in values] if fixed is not None
                       else sorted(values))
    out = []
    for var, members in groups.items():
        dims = VARIABLES[var].dims
        shape = tuple(len(coords[d]) for d in dims)
        index = np.full(shape, -1, np.int64)
        for i, c in members:
            at = tuple(coords[d].index(v) for d, v in zip(dims, c.coords, strict=True))
            if index[at] != -1:
                raise ValueError(f"channel {c.name!r} appears twice")
            index[at] = i
        if np.any(index < 0):
            raise ValueError(f"the channels of {var!r} do not fill its dimensions {dims} "
                             f"(coordinates {[coords[d] for d in dims]})")
        out.append((var, dims, index))
    return out, coords


def _strided_view(record: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``record[index]`` moved to (time, *index.shape), as a view where the channel indices
    are an affine function of the grid position (the common case: no copy), else a copy.

    ``record``: (channels, times), any strides.
    """
    base = int(index.flat[0])
    steps = []
    for ax in range(index.ndim):
        at = [0] * index.ndim
        if index.shape[ax] > 1:
            at[ax] = 1
            steps.append(int(index[tuple(at)]) - base)
        else:
            steps.append(0)
    grid = np.indices(index.shape)
    affine = base + sum(s * g for s, g in zip(steps, grid, strict=True)) if index.ndim else base
    if np.array_equal(affine, index):
        s_ch, s_t = record.strides
        return np.lib.stride_tricks.as_strided(
            record[base:], shape=(record.shape[1], *index.shape),
            strides=(s_t, *(s * s_ch for s in steps)), writeable=False)
    return np.moveaxis(record[index], -1, 0)


def variable_arrays(record: np.ndarray, channels: Sequence[Channel]):
    """{variable: (dims, array (time, *dims))} over ``record`` (channels, times), and the
    coordinates {dimension: values}; the arrays are views of the record where possible."""
    groups, coords = _grid(channels)
    return {var: (dims, _strided_view(record, index)) for var, dims, index in groups}, coords


def histories_dataset(time: np.ndarray, record: np.ndarray, channels: Sequence[Channel],
                      attrs: dict | None = None):
    """The labelled histories: an :class:`xarray.Dataset` over the record, without copies.

    Parameters
    ----------
    time : numpy.ndarray (m,)
        Recording times [s].
    record : numpy.ndarray (n_channels, m)
        One row per channel (any strides; the simulation's record is channel-major float64).
    channels : sequence of Channel
        The record's rows.
    attrs : dict, optional
        Dataset attributes (the run's metadata).

    Returns
    -------
    xarray.Dataset
        Coordinate ``time`` [s] and the dimensions of :data:`DIMENSIONS` the channels use;
        one data variable per variable of :data:`VARIABLES` with dims ``("time", *dims)``,
        attributes ``units`` (SI) and ``description``.
    """
    import xarray as xr

    record = np.asarray(record)
    if record.ndim != 2 or record.shape != (len(channels), np.shape(time)[0]):
        raise ValueError(f"record has shape {record.shape}; allowed: (channels, times) = "
                         f"({len(channels)}, {np.shape(time)[0]})")
    arrays, coords = variable_arrays(record, channels)
    data = {var: xr.Variable(("time", *dims), arr,
                             attrs={"units": VARIABLES[var].unit,
                                    "description": VARIABLES[var].description})
            for var, (dims, arr) in arrays.items()}
    crd = {"time": xr.Variable("time", np.asarray(time, float), attrs={"units": "s"})}
    crd.update({dim: np.asarray(values) for dim, values in coords.items()})
    return xr.Dataset(data, coords=crd, attrs=dict(attrs or {}))


def static_dataset(values: np.ndarray, channels: Sequence[Channel]):
    """A state's channel values (n_channels,) as an :class:`xarray.Dataset` without time
    (the same variables, dimensions and units as :func:`histories_dataset`)."""
    ds = histories_dataset(np.zeros(1), np.asarray(values, float)[:, None], channels)
    return ds.isel(time=0, drop=True)


def wide_frame(time: np.ndarray, record: np.ndarray, channels: Sequence[Channel]):
    """The wide table of ``histories.parquet``: ``time_s`` and one column per channel by its
    flat name (:attr:`Channel.name`), in the record's order; a view of the record where its
    layout allows (a channel-major record gives one Fortran-ordered block)."""
    import pandas as pd

    frame = pd.DataFrame(np.asarray(record).T, columns=[c.name for c in channels], copy=False)
    frame.insert(0, "time_s", np.asarray(time, float))
    return frame
