"""The step kernels compiled without reference counts (rackdyn.rom.kernel_options).

Each kernel is compiled again from its source with its own options (outside numba's cache, so
that its LLVM IR can be read) for the argument types a run gives it: its IR calls neither
``NRT_incref`` nor ``NRT_decref``, where the same source compiled with the runtime does (the
contact rows: the counts the option removes). Their results are the loops' own tests'
(tests/test_compiled_track.py, tests/test_compiled.py, tests/test_flexible_coupling.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from rackdyn.meshes.case import default_case
from rackdyn.rom.dynamics import compiled
from rackdyn.rom.dynamics.simulate import simulate
from rackdyn.rom.track import flexible_compiled
from rackdyn.rom.track.flexible import build_flexible_track, flexible_parameters

CASE = default_case()


def _counts(dispatcher, signature, **change) -> tuple[int, int]:
    """(increments, decrements) the LLVM IR of ``dispatcher``'s source compiled afresh for
    ``signature`` with its options (changed by ``change``) calls."""
    options = {k: v for k, v in dispatcher.targetoptions.items() if k != "nopython"}
    fresh = njit(**{**options, **change})(dispatcher.py_func)  # njit is nopython already
    fresh.compile(signature)
    ir = "\n".join(fresh.inspect_llvm().values())
    return ir.count("call void @NRT_incref("), ir.count("call void @NRT_decref(")


@pytest.fixture(scope="module")
def track_signatures():
    """The argument types of the contact rows and the stencil, as the time loop calls them."""
    from numba import typeof

    track = build_flexible_track(flexible_parameters(CASE), 8)
    trk = flexible_compiled.track_arrays(track, 2)
    rows = flexible_compiled.new_contact_rows(20)
    xw, rails, xp = np.zeros(8), np.zeros(8, np.int64), np.zeros(2)
    acc, q, v = (a[0] for a in flexible_compiled.track_vectors(1, track.block_size,
                                                                track.n_blocks, 3))
    contact = (xw, rails, xp, trk.ti, trk.tf, int(trk.ti[7]), rows)
    stencil = (acc, q, v, trk.g_idx, trk.g_val, trk.g_kind, trk.e_rows, trk.e_ptr,
               trk.e_idx, trk.e_val, int(trk.ti[0]))
    return (tuple(typeof(a) for a in contact), tuple(typeof(a) for a in stencil))


@pytest.mark.slow
def test_the_flexible_tracks_step_kernels_count_no_references(track_signatures):
    contact, stencil = track_signatures
    assert _counts(flexible_compiled.contact_rows, contact) == (0, 0)
    assert _counts(flexible_compiled.stencil_accelerations, stencil) == (0, 0)
    # the same source with the runtime counts references: what the option removes
    inc, dec = _counts(flexible_compiled.contact_rows, contact, _nrt=True)
    assert inc > 0 and dec > 0


@pytest.mark.slow
def test_the_lumped_tracks_loop_counts_no_references(monkeypatch):
    from numba import typeof

    taken = []
    loop = compiled.zhai_steps

    def spy(*args):
        taken.append(args)
        return loop(*args)

    monkeypatch.setattr(compiled, "zhai_steps", spy)  # the integrator imports it per run
    simulate(CASE.replace("track", model="lumped"), 1.2e9, duration=0.002)
    state, prev, offsets, run, rec, veh, con, mesh, forces = taken[0]
    o_rows, o_order = compiled.entry_order(rec.o_ptr)  # as zhai_steps makes them
    outputs = (o_rows, rec.o_idx[o_order], np.ascontiguousarray(rec.o_val[:, o_order]))
    buffer = np.empty((compiled.RECORD_BLOCK, rec.hist.shape[1]))
    args = (state, prev, offsets, run, rec, veh, con, mesh, forces,
            compiled.vehicle_entries(veh), outputs, buffer)
    assert _counts(compiled._zhai_chunk, tuple(typeof(a) for a in args)) == (0, 0)


@pytest.mark.slow
def test_the_excitation_offsets_loop_counts_no_references(monkeypatch):
    """The loop of the channel offsets (every step of both tracks' runs) without counts; the
    same source with the runtime counts references (each step's views)."""
    from numba import typeof
    from rackdyn.rom.dynamics import simulate as simulate_module

    taken = []
    offsets = simulate_module.excitation_offsets

    def spy(*args):
        taken.append(args)
        return offsets(*args)

    monkeypatch.setattr(simulate_module, "excitation_offsets", spy)
    simulate(CASE.replace("track", model="lumped"), 1.2e9, duration=0.002)
    out, steps, rough, exc = taken[0]
    e_rows, e_order = compiled.entry_order(exc.e_ptr)  # as excitation_offsets makes them
    e = np.empty(2 * exc.wheel_x.size + 3 * exc.pin_x.size + 3)
    args = (out, steps, rough, exc, e, e_rows, exc.e_idx[e_order], exc.e_val[:, e_order])
    signature = tuple(typeof(a) for a in args)
    assert _counts(compiled._excitation_chunk, signature) == (0, 0)
    inc, dec = _counts(compiled._excitation_chunk, signature, _nrt=True)
    assert inc > 0 and dec > 0
