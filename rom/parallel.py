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

Inside :func:`shared_pools` the process pools stay open from one :func:`map_tasks` call to the
next (one per number of workers) and are closed at its end: a spawned worker imports the
library and loads the compiled kernels before its first task (1.5-2 s of CPU each, measured
on the report's runs, before the kernels compiled ahead of time; a worker loads those if this
process did), which a report of several sections of runs (rackdyn.app.report) would
otherwise pay again for every section.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

__all__ = ["DASK_CONNECT_TIMEOUT_S", "map_tasks", "shared_pools", "shared_submit", "result_of"]

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT_S = 15


#: The open pools of :func:`shared_pools` by number of workers (None: outside it).
_SHARED: dict[int, ProcessPoolExecutor] | None = None


@contextlib.contextmanager
def shared_pools():
    """Keep the process pools of :func:`map_tasks` open inside this context, one per number
    of workers, reused by every call with that number; shut down (their tasks finished) when
    it ends. Nested uses share the outermost one's pools."""
    global _SHARED
    if _SHARED is not None:
        yield
        return
    _SHARED = {}
    try:
        yield
    finally:
        pools, _SHARED = _SHARED, None
        for pool in pools.values():
            pool.shutdown(wait=True, cancel_futures=True)


def shared_submit(fn, *args):
    """``fn(*args)`` on an open pool of :func:`shared_pools` (the one of most workers), in the
    background: a future for :func:`result_of`; None outside :func:`shared_pools` or before
    any pool is open (the caller then runs ``fn`` itself). For work between the sections'
    runs, while the workers would wait (the report's figures)."""
    if not _SHARED:
        return None
    old = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # a worker started now inherits it
    try:
        return _SHARED[max(_SHARED)].submit(_recording, fn, args)
    finally:
        if old is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = old


def result_of(future):
    """The result of a :func:`shared_submit` future, its task's warnings issued here."""
    result, recorded = future.result()
    _reissue(recorded, {})
    return result


def _pool(n: int):
    """A pool of ``n`` spawned workers: the shared one (:func:`shared_pools`) or a new one
    closed with the context."""
    import multiprocessing as mp

    if _SHARED is not None and n in _SHARED:
        return contextlib.nullcontext(_SHARED[n])
    from rackdyn.meshes import ahead_of_time

    pool = ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"), initializer=_worker_init,
                               initargs=(ahead_of_time.enabled_folder(),))
    if _SHARED is None:
        return pool  # its own context shuts it down
    _SHARED[n] = pool
    return contextlib.nullcontext(pool)


def _worker_init(ahead_of_time_folder=None) -> None:
    """A spawned worker: one OpenMP thread; the kernels compiled ahead of time that this
    process loaded (rackdyn.meshes.ahead_of_time), if any."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if ahead_of_time_folder is not None:
        from rackdyn.meshes import ahead_of_time

        ahead_of_time.enable(ahead_of_time_folder)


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
    old = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the spawned workers
    registry: dict = {}
    try:
        with _pool(n) as pool:
            futures = [pool.submit(_recording, fn, args) for args in arg_tuples]
            try:
                for fut in as_completed(futures):
                    result, recorded = fut.result()
                    _reissue(recorded, registry)
                    done(result)
            except BaseException as exc:
                for f in futures:  # the first failure ends the map: nothing more starts
                    f.cancel()
                if isinstance(exc, BrokenProcessPool) and _SHARED is not None:
                    _SHARED.pop(n, None)  # a worker died: the next call starts a new pool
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
