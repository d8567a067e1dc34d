"""Resource estimate of a simulation (:func:`rackdyn.rom.dynamics.simulate.simulate_batch`):
its peak memory, its time and the bytes of its files, from the number of steps, recorded rows
and channels, before anything is allocated.

:func:`rackdyn.rom.dynamics.simulate.prepare` checks :func:`simulation_estimate` against the
memory limit itself (``max_memory``), so the API refuses what the command line refuses; the
command line's limits (:mod:`rackdyn.app.limits`) call the same functions. The generic
machinery (the estimate, the limit, the refusal) is :mod:`rackdyn.meshes.resources`.
"""

from __future__ import annotations

import functools

from rackdyn.meshes.resources import Estimate

__all__ = ["SIM_FIXED_BYTES", "BYTES_PER_TRACK_SAMPLE", "HISTORY_COPIES", "SECONDS_PER_STEP",
           "SIM_SETUP_SECONDS", "history_file_bytes", "output_channels", "recorded_rows",
           "simulation_estimate", "track_samples"]

#: Fixed memory of one simulation process (system, statics, kernels, and the dense
#: eigenproblem of the stability limit: a 169 MB tracemalloc peak measured for a 1 s run with
#: the compiled loop, the same for 5 s) and per irregularity sample (x, four profiles and five
#: cubic splines of 4 coefficients: 31 floats).
SIM_FIXED_BYTES, BYTES_PER_TRACK_SAMPLE = 192e6, 31 * 8.0
#: Copies of a recorded history: the compiled loop's record, the channel arrays of the
#: DataFrame, the Arrow table and the Parquet buffer (measured growth 12.9 MB per simulated
#: second at 5 kHz and 80 channels, i.e. about 4 copies).
HISTORY_COPIES = 4
#: Seconds per time step and operating point (compiled Zhai loop: about 2 us per step plus
#: recording, 8 us per step wall at load 7 through ``rackdyn simulate``), and the set-up of a
#: run (statics and stability limit, about 2 s).
SECONDS_PER_STEP, SIM_SETUP_SECONDS = 1e-5, 2.0
#: Parquet histories (rackdyn.rom.dynamics.simulate.write_histories: plain encoding, no
#: compression): the values themselves (measured 1.0018 times rows x (channels x 4 + 8)
#: bytes for 111,112 rows x 97 channels in single precision), plus the schema with pandas'
#: metadata and a header per column chunk (measured 66 kB for 98 columns at 556 rows), with
#: a margin: 1 % of the values, 64 kB and 1 kB per column.
HISTORY_FILE_MARGIN, HISTORY_FILE_FIXED_BYTES, HISTORY_FILE_BYTES_PER_COLUMN = 0.01, 65536, 1024
#: summary.csv: a line per channel (name, mean, RMS; measured 9.2 kB for 97 channels with
#: the metadata lines), 200 bytes per channel and 4 kB, rounded up.
SUMMARY_BYTES_PER_CHANNEL, SUMMARY_FIXED_BYTES = 200.0, 4096.0


def track_samples(case, duration: float, speed: float, settling_time: float | None = None
                  ) -> float:
    """Irregularity samples of a run: the distance travelled during settling and ``duration``
    [s] at ``speed`` [m/s] plus the vehicle's length and 5 m at each end, at lambda_min / 20
    (rackdyn.rom.track.excitation)."""
    op, veh = case.operation, case.vehicle
    settle = op.settling_time if settling_time is None else settling_time
    length = (speed * (settle + duration) + veh.bogie_centre_distance
              + veh.bogie_wheelbase + 2 * 5.0)
    return length / (op.irregularity_min_wavelength / 20)


def recorded_rows(case, duration: float, time_step: float | None = None,
                  output_every: int | None = None) -> float:
    """Rows of a history: ``duration`` [s] over the recorded interval, plus t = 0."""
    op = case.operation
    dt = case.time_step if time_step is None else time_step
    every = max(1, round(op.output_interval / dt)) if output_every is None else output_every
    return duration / (every * dt) + 1


def history_file_bytes(rows: float, channels: int, value_bytes: float) -> float:
    """Bytes of a histories Parquet file of ``rows`` x ``channels`` values of ``value_bytes``
    each and a float64 ``time_s`` column (upper estimate, :data:`HISTORY_FILE_MARGIN`)."""
    values = rows * (channels * value_bytes + 8.0)
    return (values * (1 + HISTORY_FILE_MARGIN) + HISTORY_FILE_FIXED_BYTES
            + HISTORY_FILE_BYTES_PER_COLUMN * (channels + 1))


def simulation_estimate(case, duration: float, speed: float, channels: int,
                        batch: int = 1, *, time_step: float | None = None,
                        output_every: int | None = None,
                        settling_time: float | None = None,
                        streamed: bool = False) -> Estimate:
    """Memory, time and files of simulating ``batch`` points of ``duration`` s at ``speed``
    m/s recording ``channels`` channels (step, interval and settling time: the case's unless
    given, as in :func:`rackdyn.rom.dynamics.simulate.prepare`).

    Time steps (settling + duration) / dt; recorded rows duration / output interval times
    ``channels`` (+ time) per point, :data:`HISTORY_COPIES` copies in memory, or for a run
    that writes its histories as it goes (``streamed``, rackdyn.rom.dynamics.histories_file)
    two row groups (the writer's two buffers, one filled while the other is written; Arrow's
    own pages while it writes a group measured 2 % of one: rackdyn.rom.dynamics.
    histories_file); the
    irregularity sampled at lambda_min / 20 over the distance travelled
    (rackdyn.rom.track.excitation). Output: ``histories.parquet`` and ``summary.csv`` per
    point (:func:`history_file_bytes`).
    """
    op = case.operation
    dt = case.time_step if time_step is None else time_step
    settle = op.settling_time if settling_time is None else settling_time
    steps = (settle + duration) / dt
    rows = recorded_rows(case, duration, dt, output_every)
    value_bytes = 4.0 if op.output_precision == "single" else 8.0  # + time_s in float64
    if streamed:
        from .histories_file import ROW_GROUP_RECORDS

        hist = min(rows, ROW_GROUP_RECORDS) * (channels * value_bytes + 8.0) * 2 * batch
    else:
        hist = rows * (channels * value_bytes + 8.0) * HISTORY_COPIES * batch
    track = track_samples(case, duration, speed, settle) * BYTES_PER_TRACK_SAMPLE
    files = batch * (history_file_bytes(rows, channels, value_bytes)
                     + SUMMARY_FIXED_BYTES + SUMMARY_BYTES_PER_CHANNEL * channels)
    return Estimate(SIM_FIXED_BYTES + hist + track,
                    SIM_SETUP_SECONDS + steps * SECONDS_PER_STEP * batch,
                    f"{steps:,.0f} time steps, {rows:,.0f} recorded rows x {channels} channels"
                    f"{f' x {batch} points' if batch > 1 else ''}", files)


def channels_of(case, vehicle_channels: int) -> int:
    """Recorded channels of a run: the vehicle's (``vehicle_channels``) plus, on the flexible
    track, the track's own (rackdyn.rom.dynamics.flexible_coupling.track_output_names)."""
    if case.track.model != "flexible":
        return vehicle_channels
    from rackdyn.rom.dynamics.flexible_coupling import track_output_names
    from rackdyn.rom.vehicle.bodies import build_vehicle

    return vehicle_channels + len(track_output_names(len(build_vehicle(case).pinions)))


@functools.lru_cache(maxsize=8)
def output_channels(case) -> int:
    """Number of recorded channels of a simulation of the case with every channel (from the
    assembled system, plus the flexible track's)."""
    from rackdyn.rom.dynamics.system import build_system

    op = case.operation
    system = build_system(case, op.grade, op.speed, 1e9, solve_lift=False)  # a count only
    return channels_of(case, len(system.output_names))


def variable_channels(case, variables=None) -> int:
    """Number of recorded channels of the case's run that belong to ``variables`` (names of
    rackdyn.rom.dynamics.channels.VARIABLES; None: every channel, :func:`output_channels`):
    what a history file restricted to those variables holds."""
    if variables is None:
        return output_channels(case)
    from rackdyn.rom.dynamics.channels import select_variables
    from rackdyn.rom.dynamics.system import build_system

    op = case.operation
    chans = tuple(build_system(case, op.grade, op.speed, 1e9, solve_lift=False).output_channels)
    if case.track.model == "flexible":
        from rackdyn.rom.dynamics.flexible_coupling import track_output_channels
        from rackdyn.rom.vehicle.bodies import build_vehicle

        chans += track_output_channels(len(build_vehicle(case).pinions))
    return len(select_variables(chans, variables))
