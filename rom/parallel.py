"""Independent tasks on a pool of single-threaded processes or a Dask cluster.

:func:`map_tasks` runs ``fn(*args)`` for each argument tuple in this process, on ``workers``
spawned processes (each with one OpenMP thread: two cores and many runs are better used by
one run per core than by threads competing inside each run), or on a Dask cluster
(``scheduler="tcp://HOST:PORT"``, optional extra ``rackdyn[dask]``). The sweeps, the design
studies and the validation runs (the ROM error, the drive configurations) share it. The
thread setting is made for the spawned workers only, around the pool, and restored after.

Warnings of the tasks reach this process: a worker records the warnings of its task (each
distinct one once) and returns them with the result; they are issued again here, each
distinct one once per call, under this process's filters (so the command line can print each
once per command, and ``-W error`` turns them into errors here as it would in one process).
The first task that fails cancels the tasks not yet started.
"""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed

__all__ = ["DASK_CONNECT_TIMEOUT_S", "map_tasks"]

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT_S = 15


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _recording(fn, args):
    """``fn(*args)`` in a worker, with the distinct warnings it issued:
    (result, [(category, message, filename, lineno), ...])."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = fn(*args)
    distinct = {}
    for w in caught:
        distinct.setdefault((w.category, str(w.message)), (w.filename, w.lineno))
    return result, [(c, m, f, n) for (c, m), (f, n) in distinct.items()]


def _reissue(recorded, registry: dict) -> None:
    """Issue a worker's recorded warnings in this process (each distinct one once per
    ``registry``)."""
    for category, message, filename, lineno in recorded:
        warnings.warn_explicit(message, category, filename, lineno, registry=registry)


def map_tasks(fn, arg_tuples, done, workers: int = 1, scheduler: str | None = None) -> None:
    """Run ``fn(*args)`` for every tuple of ``arg_tuples``; ``done(result)`` as each finishes.

    In this process (``workers == 1``), on a pool of ``workers`` spawned single-threaded
    processes, or, given ``scheduler="tcp://HOST:PORT"``, on that Dask cluster. ``fn`` must be
    a module-level function (it is pickled) and ``done`` runs in this process.
    """
    if not arg_tuples:
        return
    if scheduler:
        _map_dask(scheduler, fn, arg_tuples, done)
    elif workers <= 1:
        for args in arg_tuples:
            done(fn(*args))
    else:
        _map_pool(workers, fn, arg_tuples, done)


def _map_pool(n, fn, arg_tuples, done):
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    old = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the spawned workers
    registry: dict = {}
    try:
        with ProcessPoolExecutor(n, mp_context=ctx, initializer=_worker_init) as pool:
            futures = [pool.submit(_recording, fn, args) for args in arg_tuples]
            try:
                for fut in as_completed(futures):
                    result, recorded = fut.result()
                    _reissue(recorded, registry)
                    done(result)
            except BaseException:
                for f in futures:  # the first failure ends the map: nothing more starts
                    f.cancel()
                raise
    finally:
        if old is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = old


def _map_dask(address, fn, arg_tuples, done):
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask: install the optional extra with "
            "`pip install 'rackdyn[dask]'`"
        ) from None
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--scheduler {address!r}: cannot connect ({exc})") from None
    registry: dict = {}
    with client:
        futures = [client.submit(_recording, fn, args, pure=False) for args in arg_tuples]
        for fut in dask_completed(futures):
            result, recorded = fut.result()
            _reissue(recorded, registry)
            done(result)
