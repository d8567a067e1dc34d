"""rackdyn.rom.parallel.shared_pools: one pool of worker processes for several map_tasks calls
(the report's sections), closed at the end; a failing task does not end it."""

from __future__ import annotations

import os
import time

import pytest
from rackdyn.rom import parallel
from rackdyn.rom.parallel import map_tasks, shared_pools


def _pid(delay: float) -> int:
    time.sleep(delay)  # long enough for the pool to start both workers
    return os.getpid()


def _fail(value: float) -> float:
    raise ValueError(f"value={value!r} is not allowed")


def _pids(n_tasks: int) -> set[int]:
    got: list[int] = []
    map_tasks(_pid, [(0.3,)] * n_tasks, got.append, workers=2)
    return set(got)


@pytest.mark.slow
def test_calls_inside_shared_pools_run_in_the_same_workers():
    with shared_pools():
        first = _pids(6)
        assert len(first) == 2 and os.getpid() not in first
        with pytest.raises(ValueError, match="value=1.0 is not allowed"):
            map_tasks(_fail, [(1.0,)], lambda r: None, workers=2)
        with shared_pools():  # nested: the outer context's pools
            second = _pids(4)
        assert second <= first  # no worker started again (each import costs 1.5-2 s)
    assert parallel._SHARED is None
    assert not _pids(2) & first  # outside: a new pool, the old workers are gone
