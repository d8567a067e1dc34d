"""One step of the flexible track's compiled loop (rackdyn.rom.dynamics.compiled_flexible), by part.

Run ``python benchmarks/bench_flexible_step.py`` (options: ``--calls N`` calls per
timing, default 20000; ``--repeats N``, default 7). The data are valid mid-run data: the
default case on ``[track] model = "flexible"`` at its time step is simulated for 0.5 s and
the arguments of the fourth ``flexible_steps`` chunk are captured. Then each piece of the step
is called ``--calls`` times in a compiled loop, best of ``--repeats`` by CPU time (the shared
machine's noise is +-30 %), and printed in us per call:

* the whole step (a chunk of ``flexible_steps`` per step, with and without recording);
* the track's -M^-1 (K q + C q') (:func:`~rackdyn.rom.track.flexible_compiled.
  track_accelerations`: the stencil in row groups plus the end blocks' rows), and the
  contact loads (``track_load``);
* the contact rows W(x) of the 8 wheels and the pinions (``contact_rows``; the positions
  move by one step's travel per call, so the element under a contact changes as in a run);
* Zhai's update of the track's q, q', q'' (``zhai_advance`` on the window's vectors);
* the track outputs of one record (``track_outputs``);
* the rest of the step by difference (window test, channel offsets and gathers, the vehicle
  by compiled.py's row functions, the contact forces on the track, Zhai's update of the
  vehicle).

The machine load (``os.getloadavg``) is printed with the figures.
"""

import os
import sys

if __name__ == "__main__":  # a script run: pin one BLAS thread before NumPy is imported
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from results import pin_threads

    pin_threads()

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from bench_dynamics import synthetic_series  # noqa: E402
from numba import njit  # noqa: E402
from rackdyn.meshes.case import default_case  # noqa: E402
from rackdyn.rom.dynamics import compiled_flexible as cf  # noqa: E402
from rackdyn.rom.dynamics.compiled import zhai_advance  # noqa: E402
from rackdyn.rom.dynamics.simulate import simulate  # noqa: E402
from rackdyn.rom.track import flexible_compiled as ct  # noqa: E402

ARGUMENTS = "state prev offsets run rec veh con mesh trk ts cp fz".split()
"""Names of flexible_steps' arguments (the argument structures), in order."""


def _copy(x):
    """A copy of an argument: arrays copied, argument structures field by field."""
    if isinstance(x, np.ndarray):
        return x.copy()
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        return type(x)(*(_copy(f) for f in x))
    return x


def captured_arguments(chunk: int = 4) -> dict:
    """flexible_steps' arguments (copies) at its ``chunk``-th call of a 0.5 s default run."""
    real, calls, got = cf.flexible_steps, [0], {}

    def spy(*args):
        calls[0] += 1
        if calls[0] == chunk:
            got.update(zip(ARGUMENTS, (_copy(a) for a in args), strict=True))
        return real(*args)

    case = default_case().replace("track", model="flexible")
    cf.flexible_steps = spy  # compiled_loop looks it up at each call
    try:
        simulate(case, synthetic_series(), duration=0.5, progress=False,
                 time_step=case.operation.time_step)
    finally:
        cf.flexible_steps = real
    if not got:
        raise RuntimeError(f"the run had fewer than {chunk} chunks")
    return got


@njit
def _repeat_accelerations(n, acc, q, v, trk):
    for _ in range(n):
        ct.track_accelerations(acc, q, v, trk)


@njit
def _repeat_load(n, acc, rows, forces, n_rail, inv_mass):
    for _ in range(n):
        ct.track_load(acc, rows, forces, n_rail, inv_mass)


@njit
def _repeat_rows(n, x_wheels, rails, x_pinions, ti, tf, nbp, rows, ds):
    xw, xp = x_wheels.copy(), x_pinions.copy()
    for r in range(n):
        for w in range(xw.size):
            xw[w] = x_wheels[w] + r * ds
        for j in range(xp.size):
            xp[j] = x_pinions[j] + r * ds
        ct.contact_rows(xw, rails, xp, ti, tf, nbp, rows)


@njit
def _repeat_zhai(n, q, v, a, prev, dt):
    for _ in range(n):
        zhai_advance(q, v, a, prev, False, dt)


@njit
def _repeat_outputs(n, out, col, q, d, s, pinion_x, origin, ti, tf, n_w):
    for _ in range(n):
        ct.track_outputs(out, col, q, d, s, pinion_x, origin, ti, tf, n_w)


WALL: dict[int, float] = {}
"""Least wall time per call (s) of the last :func:`_best` calls, by the CPU figure's id."""


def _best(fn, calls: int, repeats: int) -> float:
    """Least CPU time per call (s) of ``fn()`` (which makes ``calls`` calls); the least wall
    time per call is kept in :data:`WALL` under the returned figure's id."""
    fn()  # compile
    times, walls = [], []
    for _ in range(repeats):
        t0, w0 = time.process_time(), time.perf_counter()
        fn()
        times.append(time.process_time() - t0)
        walls.append(time.perf_counter() - w0)
    cpu = min(times) / calls
    WALL[id(cpu)] = min(walls) / calls
    return cpu


def step_parts(calls: int = 20000, repeats: int = 7) -> dict[str, float]:
    """CPU time (s) per call of each part of the step (module docstring), in step order."""
    a = captured_arguments()
    b = 0
    trk, ts, cp, run = a["trk"], a["ts"], a["cp"], a["run"]
    ti, tf = trk.ti, trk.tf
    q, v, acc, pq = (x[0] for x in ct.track_vectors(1, int(ti[1]), int(ti[0])))  # aligned
    for x, k in ((q, "q"), (v, "v"), (acc, "acc"), (pq, "prev")):
        x[:] = getattr(ts, k)[b]
    n_w, n_p = cp.wheel_x.size, cp.pinion_x.size
    rows = ct.new_contact_rows(2 * n_w + 2 * n_p)
    s = cp.speeds[b] * (run.t_start + run.first * run.dt)
    ds = cp.speeds[b] * run.dt
    xw, xp = s + cp.wheel_x - ts.origin[b], s + cp.pinion_x - ts.origin[b]
    # the rows at the chunk's first positions, as the step has them when it adds the loads
    # (fresh rows point every entry at DOF 0: the loads then form one chain of
    # read-modify-writes of one value, 0.42 us a call against the step's own)
    ct.contact_rows(xw, cp.wheel_rails, xp, ti, tf, ti[7], rows)

    def whole(record: bool):
        args = dict(a)
        if not record:
            args["run"] = run._replace(record_start=2**62)
        steps = a["offsets"].shape[0]
        vectors = ct.track_vectors(ts.q.shape[0], int(ti[1]), int(ti[0]))  # aligned

        def run_chunk():
            fresh = {k: _copy(x) for k, x in args.items()}
            for x, k in zip(vectors, ("q", "v", "prev", "acc"), strict=True):
                x[...] = getattr(args["ts"], k)
            fresh["ts"] = fresh["ts"]._replace(q=vectors[0], v=vectors[1], prev=vectors[2],
                                               acc=vectors[3])
            cf.flexible_steps(*(fresh[k] for k in ARGUMENTS))
        return _best(run_chunk, steps, repeats)

    out = np.zeros(a["rec"].hist.shape[1])
    n_base = a["rec"].o_ptr.size - 1
    parts = {
        "whole step, recording": whole(True),
        "whole step, no recording": whole(False),
        "track_accelerations (-M^-1 (K q + C q'))": _best(
            lambda: _repeat_accelerations(calls, acc, q, v, trk), calls, repeats),
        "track_load (M^-1 W^T F)": _best(
            lambda: _repeat_load(calls, acc, rows, ts.forces[b], 2 * n_w, trk.inv_mass),
            calls, repeats),
        "contact_rows (W(x), 8 wheels + pinions)": _best(
            lambda: _repeat_rows(calls, xw, cp.wheel_rails, xp, ti, tf, ti[7], rows, ds),
            calls, repeats),
        "zhai_advance (track)": _best(
            lambda: _repeat_zhai(calls, q, v, acc, pq, run.dt), calls, repeats),
        "track_outputs (one record)": _best(
            lambda: _repeat_outputs(calls, out, n_base, q, ts.disp[b], s, cp.pinion_x,
                                    ts.origin[b], ti, tf, n_w), calls, repeats),
    }
    pieces = [k for k in parts if not k.startswith(("whole", "track_outputs"))]
    parts["rest (by difference, no recording)"] = parts["whole step, no recording"] - sum(
        parts[k] for k in pieces)
    return parts


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000, help="calls per timing")
    parser.add_argument("--repeats", type=int, default=7, help="timings, the least is kept")
    args = parser.parse_args(argv)
    if args.calls < 1 or args.repeats < 1:
        parser.error(f"--calls={args.calls}, --repeats={args.repeats}: allowed: integers >= 1")
    from results import Recorder

    rec = Recorder("bench_flexible_step", notes=f"arguments: {vars(args)}")
    load = os.getloadavg()
    parts = step_parts(args.calls, args.repeats)
    print(f"flexible step, default case, best of {args.repeats} by CPU time "
          f"[load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after]")
    print(f"  {'part':44s} {'CPU':>7s}    {'wall':>7s}")
    for name, t in parts.items():
        wall = WALL.get(id(t))
        print(f"  {name:44s} {1e6 * t:7.3f} us" + (f" {1e6 * wall:7.3f} us" if wall else ""))
        rec.add(f"flexible_step_{_slug(name)}_us", 1e6 * t, "us")
        if wall is not None:
            rec.add(f"flexible_step_{_slug(name)}_wall_us", 1e6 * wall, "us")
    rec.write()


def _slug(name: str) -> str:
    """A figure key from a part's name: its words before the first parenthesis."""
    words = "".join(c if c.isalnum() else " " for c in name.split("(")[0].lower())
    return "_".join(words.split())


if __name__ == "__main__":
    main()
