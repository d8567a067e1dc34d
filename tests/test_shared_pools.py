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


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    f = np.linspace(1.0, 200.0, 400)
    ax.semilogy(f, 1.0 / f**2, lw=0.8, label="analytical")
    ax.axvline(50.0, color="r", ls="--")
    ax.set(xlabel="frequency [Hz]", ylabel="amplitude [kN]")
    ax.legend(loc="upper right")
    return fig


@pytest.mark.slow
def test_a_figure_drawn_on_a_worker_is_the_figure_drawn_here(tmp_path):
    """The report's page inside the shared pool sends its figures to a worker and writes them
    with the page: the same PNG bytes as drawn in this process."""
    from rackdyn.app.report import _Page, png_bytes

    here = png_bytes(_figure())
    page = _Page(tmp_path)
    with shared_pools():
        _pids(2)  # the report's first runs open the pool
        page.figure(_figure(), "spectrum", "a spectrum")
        assert page.pending and not (tmp_path / "figures" / "spectrum.png").exists()
        page.write("test")
    assert (tmp_path / "figures" / "spectrum.png").read_bytes() == here
    assert not page.pending
    outside = _Page(tmp_path / "outside")  # no pool: drawn and written at once
    outside.figure(_figure(), "spectrum", "a spectrum")
    assert (tmp_path / "outside" / "figures" / "spectrum.png").read_bytes() == here
