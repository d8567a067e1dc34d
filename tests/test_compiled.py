"""Tests of rackdyn.rom.dynamics.compiled: the compiled loop against the NumPy reference, and
end-to-end mutations of the contact laws (the simulation runs the laws the tests check)."""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from rackdyn.meshes.case import default_case
from rackdyn.rom.contact import wheel_rail
from rackdyn.rom.dynamics._reference import reference_kernel
from rackdyn.rom.dynamics.integrator import integrate
from rackdyn.rom.dynamics.simulate import prepare, simulate
from rackdyn.rom.stiffness.fourier import fit_fourier

# The lumped track at its step of 1e-4 s: this file checks the lumped track's compiled loop
# (rackdyn.rom.dynamics.compiled) against its NumPy reference; the flexible track's loop has
# its own file (tests/test_compiled_track.py).
CASE = default_case().replace("track", model="lumped").replace("operation", lumped_time_step=1e-4)


def series(k0=1e9, pitch=0.1, spacing=0.6):
    x = np.arange(0.0, spacing, spacing / 1200)
    k = k0 * (1 + 0.15 * np.cos(2 * np.pi * x / pitch))
    k *= 1 + 0.05 * np.cos(2 * np.pi * x / spacing)
    return fit_fourier(x, k, pitch, spacing)


def test_compiled_loop_equals_the_numpy_reference_over_one_second():
    """Sparse compiled products and the compiled Zhai update against dense NumPy products and
    the NumPy update: the recorded outputs agree to 1e-9 (relative to each channel's range)
    over 1 s on rough track, for a batch of two operating points."""
    prep = prepare(CASE, series(), [0.1, 0.2], [30 / 3.6, 20 / 3.6], duration=1.0,
                   settling_time=0.2)
    start = np.stack([eq.state for eq in prep.equilibria])
    runs = []
    for kernel in (prep.kernel, reference_kernel(prep.kernel)):
        state = start.copy()
        steps, out = integrate(kernel, state, prep.time_step, prep.n_steps, prep.offsets,
                               prep.record_start, prep.record_every)
        runs.append(out)
    fast, ref = runs
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-30
    assert np.max(np.abs(fast - ref) / scale) < 1.7e-11  # measured 3.3e-12
    assert fast.shape[1] == round(1.0 / (prep.time_step * prep.record_every)) + 1



def test_compiled_loop_records_the_reference_steps_across_chunk_boundaries():
    """Records every 7th step from step 123: the chunks of CHUNK_STEPS = 2000 steps start
    between records (2000 - 123 is not a multiple of 7), and the compiled loop's counter of
    the next recorded step must pick the steps np.arange(123, n + 1, 7) the reference
    records."""
    prep = prepare(CASE, series(), [0.1], [30 / 3.6], duration=0.45, settling_time=0.0123,
                   output_every=7)
    assert prep.record_start == 123 and prep.n_steps == 4623
    start = np.stack([eq.state for eq in prep.equilibria])
    runs = []
    for kernel in (prep.kernel, reference_kernel(prep.kernel)):
        steps, out = integrate(kernel, start.copy(), prep.time_step, prep.n_steps,
                               prep.offsets, prep.record_start, prep.record_every)
        runs.append(out)
    np.testing.assert_array_equal(steps, np.arange(123, 4624, 7))
    fast, ref = runs
    assert fast.shape == ref.shape == (1, steps.size, ref.shape[2])
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-30
    assert np.max(np.abs(fast - ref) / scale) < 2.8e-12  # measured 5.7e-13

def _lateral_rms(result):
    return result.histories["wheel_lateral_force"].std("time").values.ravel()


def _run():
    return simulate(CASE, series(), duration=0.3, settling_time=0.2, progress=False)


@pytest.mark.slow
def test_f23_and_the_hertz_constant_move_the_simulated_output(monkeypatch):
    """Halving f23 or doubling Zhai's 4.57e-8 changes the simulated wheel forces."""
    base = _run()
    real = wheel_rail.creep_coefficients

    def half_f23(*args):
        return dataclasses.replace(real(*args), f23=0.5 * real(*args).f23)

    monkeypatch.setattr(wheel_rail, "creep_coefficients", half_f23)
    f23 = _run()
    monkeypatch.undo()
    monkeypatch.setattr(wheel_rail, "hertz_constant", lambda r: 9.14e-8 * r**-0.149)
    hertz = _run()
    lat = _lateral_rms(base)
    assert np.max(np.abs(_lateral_rms(f23) / lat - 1.0)) > 0.018  # measured 0.092
    # a softer contact: the wheel-load history changes by more than 0.5 % of its fluctuation
    def vert(r):
        return r.histories["wheel_vertical_force"].sel(wheelset=1, side="left").values

    diff = np.abs(vert(hertz) - vert(base)).max()
    assert diff > 5e-3 * vert(base).std()


_MUTANT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import rackdyn.rom.contact.wheel_rail as wr
    wr.SATURATION_CUBIC = float(sys.argv[1])   # before anything is compiled
    from rackdyn.meshes.case import default_case
    from rackdyn.rom.dynamics.simulate import simulate
    from rackdyn.rom.stiffness.fourier import fit_fourier
    CASE = default_case().replace("track", model="lumped").replace(
        "operation", lumped_time_step=1e-4)
    x = np.arange(0.0, 0.6, 0.0005)
    k = 1e9 * (1 + 0.15 * np.cos(2 * np.pi * x / 0.1)) * (1 + 0.05 * np.cos(2 * np.pi * x / 0.6))
    r = simulate(CASE, fit_fourier(x, k, 0.1, 0.6), duration=0.3, settling_time=0.2,
                 progress=False)
    std = r.histories["wheel_lateral_force"].std("time").values.ravel()
    print(json.dumps([float(v) for v in std]))
""")


@pytest.mark.slow
def test_the_saturation_constant_moves_the_simulated_output(tmp_path):
    """Shen-Hedrick-Elkins' 27 replaced by 20 before compilation (a fresh numba cache):
    the simulated lateral wheel forces change; with 27 (the installation's cache: the
    kernels compiled with 27) the subprocess equals the in-process run."""
    out = {}
    for value in ("27.0", "20.0"):
        env = dict(os.environ)
        if value != "27.0":
            env["NUMBA_CACHE_DIR"] = str(tmp_path / value)
        done = subprocess.run([sys.executable, "-c", _MUTANT, value], env=env, check=True,
                              capture_output=True, text=True, timeout=600)
        out[value] = np.array(json.loads(done.stdout.strip().splitlines()[-1]))
    base = _lateral_rms(_run())
    np.testing.assert_allclose(out["27.0"], base, rtol=1e-9)
    assert np.max(np.abs(out["20.0"] / base - 1.0)) > 0.037  # measured 0.19


def test_compiled_excitation_offsets_equal_the_spline_evaluation():
    """The compiled offsets (splines on their grid, ramp, sparse E) equal scipy's splines and
    the dense excitation matrix of rackdyn.rom.dynamics.system."""
    from rackdyn.rom.track.excitation import build_excitation, ramp

    prep = prepare(CASE, series(), [0.1], [30 / 3.6], duration=0.2, settling_time=0.1)
    sys0, kernel = prep.systems[0], prep.kernel
    dt, t0 = prep.time_step, -prep.record_start * prep.time_step
    steps = np.array([0, 7, 500, 1000, 2999])
    v = sys0.speed
    op = CASE.operation
    s = t0 + steps * dt
    lo = v * t0 + min(sys0.wheel_x.min(), sys0.pinion_x.min())
    hi = v * prep.n_steps * dt + v * t0 + max(sys0.wheel_x.max(), sys0.pinion_x.max())
    exc = build_excitation(lo, hi, op.track_class, op.seed, (op.irregularity_min_wavelength,
                           op.irregularity_max_wavelength), t0, prep.settling_time)
    fac, rate = ramp(s, t0, prep.settling_time)
    x_w = v * s[:, None] + sys0.wheel_x
    x_p = v * s[:, None] + sys0.pinion_x
    z, y = exc.wheel_profiles(x_w)
    zr, slope = exc.rack_profile(x_p)
    f = fac[:, None]
    ff = np.tile([1.0, 1.0, 0.0], (steps.size, 1))  # feed-forward on, climbing, a_x = 0
    e = np.concatenate([f * z, f * y, f * zr, f * slope * v + rate[:, None] * zr, x_p, ff],
                       axis=1)
    expected = sys0.constant_offset + e @ sys0.excitation_matrix
    # the reference motion's signals at constant speed (rackdyn.rom.dynamics.system.TR_SIGNALS)
    expected[:, sys0.layout.TR] = np.column_stack(
        [0 * s, v + 0 * s, v * s, 1 + 0 * s, 0 * s, 0 * s, 1 + 0 * s, 1 + 0 * s, 1 + 0 * s])
    got = prep.offsets(steps)[:, 0, :]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert kernel.layout.nq == got.shape[1]


def _random_pattern(rng, rows, cols, empty_every=3):
    """A random compressed-row pattern (ptr, idx) with some empty rows."""
    counts = rng.integers(0, 7, rows)
    counts[::empty_every] = 0
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    idx = np.concatenate([rng.choice(cols, c, replace=False) for c in counts]).astype(np.int64)
    return ptr, idx


def test_products_by_entries_equal_the_dense_products_and_the_row_form():
    """entry_channels / entry_accelerations (the time loop's form) against the dense products
    B^T [q, q'] + offset and M^-1 (F_0 - K q - C q' + F z) on random patterns with empty rows:
    equal to rounding, and bit for bit to row_channels / row_accelerations (the same sums in
    the same order)."""
    from rackdyn.rom.dynamics import compiled

    rng = np.random.default_rng(5)
    prep = prepare(CASE, series(), [0.1], [30 / 3.6], duration=0.01, settling_time=0.0)
    li = prep.kernel.vehicle().li
    n, nq, v0, a0, qc0, size = li[0], li[19], li[3], li[10], li[12], li[20]
    f_lo = li[4]  # the force columns start at F_c and end before q''
    row = rng.standard_normal(size)
    ch_ptr, ch_idx = _random_pattern(rng, nq, 2 * n)
    ch_val = rng.standard_normal(ch_idx.size)
    off = rng.standard_normal(nq)
    l_ptr, l_idx = _random_pattern(rng, n, n)
    l_val = rng.standard_normal((l_idx.size, 2))
    f_ptr, f_idx = _random_pattern(rng, n, a0 - f_lo)
    f_idx += f_lo
    f_val = rng.standard_normal(f_idx.size)
    f0, inv_mass = rng.standard_normal(n), rng.random(n) + 0.5

    dense_b = np.zeros((nq, 2 * n))
    dense_k = np.zeros((n, 2 * n))
    dense_f = np.zeros((n, size))
    for i in range(nq):
        dense_b[i, ch_idx[ch_ptr[i]:ch_ptr[i + 1]]] = ch_val[ch_ptr[i]:ch_ptr[i + 1]]
    for i in range(n):
        sl = slice(l_ptr[i], l_ptr[i + 1])
        dense_k[i, l_idx[sl]] = l_val[sl, 0]
        dense_k[i, n + l_idx[sl]] = l_val[sl, 1]
        dense_f[i, f_idx[f_ptr[i]:f_ptr[i + 1]]] = f_val[f_ptr[i]:f_ptr[i + 1]]

    veh = compiled.Vehicle(li, ch_ptr, ch_idx, ch_val[None], l_ptr, l_idx, l_val[None], f_ptr,
                           f_idx, f_val[None], f0[None], inv_mass)
    by_rows = row.copy()
    compiled.row_channels(by_rows, off, veh, 0)
    compiled.row_accelerations(by_rows, veh, 0)
    head = np.concatenate([row[:v0], row[v0:v0 + n]])

    def pattern_order(ptr):  # the entries in pattern order: (rows, identity)
        return np.repeat(np.arange(ptr.size - 1), np.diff(ptr)), np.arange(ptr[-1])

    for order in (pattern_order, compiled.entry_order):  # the time loop's: interleaved
        by_entries = row.copy()
        (ch_rows, ch_ord), (l_rows, l_ord), (f_rows, f_ord) = (order(p) for p in (ch_ptr, l_ptr,
                                                                                 f_ptr))
        compiled.entry_channels(by_entries, off, li, ch_rows, ch_idx[ch_ord], ch_val[ch_ord])
        expected = dense_b @ row[:2 * n] + off
        np.testing.assert_allclose(by_entries[qc0:qc0 + nq], expected, rtol=1e-13, atol=1e-13)
        compiled.entry_accelerations(by_entries, li, l_rows, l_idx[l_ord], l_val[l_ord],
                                     f_rows, f_idx[f_ord], f_val[f_ord], f0, inv_mass)
        expected = inv_mass * (f0 + dense_k @ head + dense_f @ by_entries)
        np.testing.assert_allclose(by_entries[a0:a0 + n], expected, rtol=1e-12, atol=1e-12)
        assert np.array_equal(by_entries, by_rows)


def test_entry_order_interleaves_rows_and_keeps_each_rows_order():
    """compiled.entry_order on a pattern with empty rows: a permutation of the entries, each
    entry with its own row, each row's entries in pattern order, and no two neighbours in
    one row while other rows have entries left (the first entries of the rows in turn, then
    the second ones, ...)."""
    from rackdyn.rom.dynamics import compiled

    ptr = np.array([0, 3, 3, 4, 8, 9], np.int64)  # rows of 3, 0, 1, 4 and 1 entries
    rows, order = compiled.entry_order(ptr)
    assert sorted(order) == list(range(9))
    owner = np.repeat(np.arange(5), np.diff(ptr))
    assert np.array_equal(rows, owner[order])
    for r in range(5):
        assert np.all(np.diff(order[rows == r]) > 0)
    # by rank: rank 0 of rows 0, 2, 3, 4; rank 1 of rows 0, 3; rank 2 of 0, 3; rank 3 of 3
    assert list(order) == [0, 3, 4, 8, 1, 5, 2, 6, 7]
    assert list(rows) == [0, 2, 3, 4, 0, 3, 0, 3, 3]
