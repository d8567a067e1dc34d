"""Zhai's explicit two-step integration of the coupled system, and its stability limit.

Scheme (Zhai 1996, "Two simple fast integration methods for large-scale dynamic problems in
engineering", Int. J. Numer. Meth. Engng 39, 4199-4214; docs/theory/dynamics.md)::

    X_{n+1} = X_n + V_n dt + (1/2 + psi) A_n dt^2 - psi A_{n-1} dt^2
    V_{n+1} = V_n + (1 + phi) A_n dt - phi A_{n-1} dt,        psi = phi = 1/2

with the first step psi = phi = 0 (A_{-1} is not known). The first-order creep-force states of
rackdyn.rom.contact.wheel_rail are advanced with the velocity formula (they are "velocity-like"
states), so
the
whole state takes one scheme. Both updates are second-order accurate.

Stability limit (derived here; psi = phi = 1/2)
------------------------------------------------
For the test oscillator x'' + 2 zeta omega x' + omega^2 x = 0 the amplification matrix has an
eigenvalue z = -1 when (insert X_n = (-1)^n X, V_n dt = (-1)^n u into the scheme):
2 X + u + 3/2 a = 0 and u = -a with a = A dt^2, i.e. a = -4 X, u = 4 X, and
Omega^2 + 8 zeta Omega - 4 = 0 (Omega = omega dt). So the scheme is stable for::

    omega dt < Omega_c(zeta) = 2 (sqrt(1 + 4 zeta^2) - 2 zeta)

which is **dt < 2 / omega_max** for an undamped system (exact) and shrinks with damping
(Omega_c = 1.64 at zeta = 0.1, 0.83 at 0.5; checked against the spectral radius of the 4x4
amplification matrix). A first-order decay x' = -lambda x advanced with the velocity formula
(two-step Adams-Bashforth) is stable for lambda dt < 1 (the zeta -> infinity limit of the same
formula, the fast root being 2 zeta omega).

:func:`stability_limit` works on the system linearised about the static equilibrium
(rackdyn.rom.dynamics.equilibrium.linearise: Hertz and mesh springs at their tangent stiffness, the
mesh at
the
largest k_m of the series, creep at the static loads) and gives three figures:

* the undamped bound 2/omega_max from the largest eigenvalue of M^-1 K (the estimate the brief
  asks for; exact for an undamped system);
* the mode-by-mode bound: complex eigenvalues p -> Omega_c(zeta)/|p|, real ones -> 1/|p|;
* the exact limit of the linearised scheme: bisection on the spectral radius of the
  amplification matrix of the whole coupled system (:func:`zhai_amplification`). This is the
  one the run enforces: the mode-by-mode bound is exact only for modally damped systems, and
  here the creep-force states couple non-normally with the light rails.

Default case at 30 km/h: undamped bound 3.0e-4 s (omega_max = 6.6e3 rad/s), mode-by-mode
2.28e-4 s (the rails on their Hertz contacts, 1038 Hz, zeta 0.15), exact 1.94e-4 s (the lateral
creep-force states of the wheels with the rails); the default dt = 1e-4 s is at half of it.
Wheel loads above the static load stiffen the Hertz springs (k ~ N^(1/3)), so the run warns
when dt exceeds 90 % of the limit. Beyond the limit the creep saturation can hold the
diverging motion in a bounded numerical limit cycle instead of an overflow, which is why the
step is refused up front.

Performance
-----------
The time loop is compiled (rackdyn.rom.dynamics.compiled.zhai_steps: one call per chunk of
CHUNK_STEPS steps evaluates the channels, contact laws, mesh lookup, the Zhai update and the
output recording without returning to Python; the excitation offsets of the chunk come from
the compiled rackdyn.rom.dynamics.compiled.excitation_offsets). The NumPy loop (about
40 small-array calls per step, 35 us per step) runs any other kernel; with the dense NumPy
kernels of rackdyn.rom.dynamics._reference it is the reference the compiled loops are tested
against (to 1e-9 over 1 s). Figures:
``python benchmarks/bench_dynamics.py`` and the README.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import warnings
from dataclasses import dataclass

import numpy as np
from rackdyn.rom.dynamics.modal import modal_analysis

__all__ = [
    "CHUNK_STEPS",
    "ChunkRecord",
    "record_steps",
    "MESH_STEPS_PER_PERIOD",
    "StabilityLimit",
    "check_time_step",
    "integrate",
    "single_thread_blas",
    "stability_limit",
    "zhai_amplification",
    "zhai_rate_amplification",
    "zhai_critical_omega",
    "zhai_update",
]

MESH_STEPS_PER_PERIOD = 20
"""Fewest time steps per mesh period 1/f_m = p/v before a warning."""

CHUNK_STEPS = 2000
"""Steps whose excitation is precomputed at once (and progress-bar granularity)."""

MAX_DISPLACEMENT_M = 1.0
"""A displacement beyond this [m] counts as divergence (the static sag is about 0.25 m); the
wheelsets' spin angles are not checked (cyclic: ``_bounded_dofs``)."""

WARN_FRACTION = 0.9
"""Warn when dt exceeds this fraction of the stability limit."""

_LIMIT_CACHE: dict[str, StabilityLimit] = {}  # the bisection costs ~10 eigenproblems


def single_thread_blas():
    """Context limiting BLAS/LAPACK to one thread (threadpoolctl when installed, else no-op).

    The matrices here are small (at most 336 x 336): threads buy nothing and, on a loaded
    machine, spin-waiting BLAS threads made the stability bisection 50 times slower.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def zhai_update(x: np.ndarray, v: np.ndarray, acc: np.ndarray, prev: np.ndarray | None,
                dt: float) -> None:
    """One step of Zhai's explicit scheme (psi = phi = 1/2) on arrays, in place.

    X += V dt + (A_n - A_{n-1}/2) dt^2, V += (3/2 A_n - 1/2 A_{n-1}) dt; ``prev`` None (the
    first step) takes A_{-1} = A_n, i.e. psi = phi = 0 (module docstring). For linear DOFs that
    advance beside the vehicle's state, e.g. the flexible track
    (rackdyn.rom.dynamics.flexible_coupling); the vehicle's own loops are the compiled one and
    :func:`_loop`.
    """
    prev = acc if prev is None else prev
    x += (v + (acc - 0.5 * prev) * dt) * dt
    v += (1.5 * acc - 0.5 * prev) * dt


def zhai_critical_omega(zeta) -> np.ndarray:
    """Critical Omega_c = omega dt of Zhai's method (psi = phi = 1/2) at damping ratio zeta.

    Omega_c(zeta) = 2 (sqrt(1 + 4 zeta^2) - 2 zeta) (derivation in the module docstring).
    """
    z = np.asarray(zeta, float)
    return 2.0 * (np.sqrt(1.0 + 4.0 * z * z) - 2.0 * z)


@dataclass(frozen=True)
class StabilityLimit:
    """Stability limit of the explicit step for a linearised system.

    Attributes
    ----------
    time_step : float
        Largest stable dt [s]: the spectral radius of the linearised scheme (all coupling and
        damping included) stays at 1 up to here.
    modal_estimate : float
        Mode-by-mode bound min Omega_c(zeta_i) / omega_i (complex p) and 1/|p| (real p) [s].
    undamped_bound : float
        2 / omega_max [s], omega_max^2 the largest eigenvalue of M^-1 K.
    omega_max : float
        [rad/s].
    mode_frequency_hz, mode_damping_ratio : float
        The mode that sets the mode-by-mode bound (|p| / 2 pi, zeta): the stiffest element.
    mode_dof : str
        Its dominant DOF ("rail_1_left.z", ...).
    critical_state : str
        The state that dominates the eigenvector that leaves the unit circle at time_step.
    """

    time_step: float
    modal_estimate: float
    undamped_bound: float
    omega_max: float
    mode_frequency_hz: float
    mode_damping_ratio: float
    mode_dof: str
    critical_state: str = ""

    def describe(self) -> str:
        """One line naming the limit and the stiffest element."""
        return (
            f"stability limit of Zhai's explicit method (psi = phi = 1/2) dt < "
            f"{self.time_step:.4g} s (spectral radius of the linearised scheme; the unstable "
            f"motion there is mostly {self.critical_state or 'unknown'}); stiffest mode "
            f"{self.mode_frequency_hz:.4g} Hz (damping ratio {self.mode_damping_ratio:.3g}, "
            f"mostly {self.mode_dof}) with the mode-by-mode bound {self.modal_estimate:.4g} s; "
            f"undamped bound 2/omega_max = {self.undamped_bound:.4g} s with omega_max = "
            f"{self.omega_max:.5g} rad/s from M^-1 K"
        )


def zhai_amplification(matrix: np.ndarray, n: int, time_step: float) -> np.ndarray:
    """Amplification matrix of Zhai's step for z' = L z, z = [X (n), Y] with X' = Y[:n].

    State [X_n, Y_n, X_{n-1}, Y_{n-1}]; X_{n+1} = X + dt V + dt^2 (A_n - A_{n-1}/2),
    Y_{n+1} = Y + dt (3/2 Y'_n - 1/2 Y'_{n-1}), Y' = L[n:] z.

    Parameters
    ----------
    matrix : numpy.ndarray (m, m)
        L.
    n : int
        Number of second-order DOFs.
    time_step : float
        dt [s].
    """
    now, prev, rate = _zhai_step_parts(matrix, n, time_step)
    m = now.shape[0]
    out = np.zeros((2 * m, 2 * m))
    out[:m, :m] = now
    out[:m, m:] = prev @ rate
    out[m:, :m] = np.eye(m)
    return out


def zhai_rate_amplification(matrix: np.ndarray, n: int, time_step: float) -> np.ndarray:
    """Zhai's step for z' = L z as :func:`zhai_amplification`, on the smaller state
    [z_n, Y'_{n-1}] (2m - n instead of 2m): the previous state enters the step only through
    its rates Y'_{n-1} = L[n:] z_{n-1}, so

        [z_{n+1}; Y'_n] = [[P, B], [L[n:], 0]] [z_n; Y'_{n-1}]

    with z_{n+1} = P z_n + B Y'_{n-1} (:func:`_zhai_step_parts`). Its eigenvalues are the
    nonzero eigenvalues of :func:`zhai_amplification` (an eigenvector (x, y) of the full
    matrix with eigenvalue mu != 0 has y = x / mu, and (x, L[n:] x / mu) is one of this
    matrix's; the full matrix's other n eigenvalues are 0), so the spectral radius is the
    same (tests/test_integrator.py), and the first m entries of an eigenvector are the same
    x. The stability limit's bisection (:func:`stability_limit`) takes about ten spectra; on
    the vehicle's linearised system (m = 168, n = 76: 260 against 336 states) the limit
    takes 0.075 against 0.106 s (0.112 against 0.141 in a second run) on the flexible track
    and 0.147 against 0.221 s (0.148 against 0.219) on the lumped one, the same figures to
    the bit (one BLAS thread, least of 5, alternately in one process). The parameters are
    :func:`zhai_amplification`'s (L (m, m), the number n of second-order DOFs, dt [s]).
    """
    now, prev, rate = _zhai_step_parts(matrix, n, time_step)
    m = now.shape[0]
    out = np.zeros((2 * m - n, 2 * m - n))
    out[:m, :m] = now
    out[:m, m:] = prev
    out[m:, :m] = rate
    return out


def _zhai_step_parts(matrix, n: int, time_step: float):
    """Zhai's step for z' = L z as z_{n+1} = P z_n + B Y'_{n-1} with Y' = L[n:] z (the
    accelerations A and the first-order states' rates): X_{n+1} = X + dt V + dt^2 (A_n -
    A_{n-1}/2), Y_{n+1} = Y + dt (3/2 Y'_n - 1/2 Y'_{n-1}) (psi = phi = 1/2). Returns
    (P (m, m), B (m, m - n), L[n:] (m - n, m))."""
    lmat = np.asarray(matrix, float)
    m = lmat.shape[0]
    dt = float(time_step)
    rate = lmat[n:]  # Y' = rate @ z, shape (m - n, m)
    now = np.eye(m)
    now[:n, n : 2 * n] = dt * np.eye(n)
    now[:n, :m] += dt * dt * rate[:n]
    now[n:m, :m] += 1.5 * dt * rate
    prev = np.zeros((m, m - n))
    prev[:n, :n] = -0.5 * dt * dt * np.eye(n)
    prev[n:m, :] = -0.5 * dt * np.eye(m - n)
    return now, prev, rate


def _numerical_radius(matrix, n, dt, names=None):
    """Largest |z| of the scheme away from z = 1 (physical motions have z = exp(p dt) ~ 1),
    and (with ``names``) the state dominating its eigenvector."""
    amp = zhai_rate_amplification(matrix, n, dt)
    if names is None:
        ev = np.linalg.eigvals(amp)
        far = np.abs(ev - 1.0) > 0.2
        return (float(np.abs(ev[far]).max()) if np.any(far) else 0.0), ""
    ev, vec = np.linalg.eig(amp)
    far = np.abs(ev - 1.0) > 0.2
    if not np.any(far):
        return 0.0, ""
    k = np.flatnonzero(far)[np.argmax(np.abs(ev[far]))]
    part = np.abs(vec[: len(names), k])
    return float(np.abs(ev[k])), names[int(np.argmax(part))]


def stability_limit(matrix: np.ndarray, mass: np.ndarray, dof_names,
                    rel_tol: float = 1e-2) -> StabilityLimit:
    """Largest stable time step for the linearised system z' = L z.

    Parameters
    ----------
    matrix : numpy.ndarray
        L (rackdyn.rom.dynamics.equilibrium.linearise), z = [q, q', F_c].
    mass : numpy.ndarray (n,)
        Diagonal mass [kg, kg m^2].
    dof_names : sequence of str
    rel_tol : float, default 1e-2
        Relative accuracy of the bisection (the limit returned is on the stable side).

    Returns
    -------
    StabilityLimit
        The exact limit by bisection on the spectral radius of :func:`zhai_amplification`
        (eigenvalues within 0.2 of z = 1 are physical motions and left out, so that a
        physically unstable mode -- hunting -- does not count as numerical), started from the
        mode-by-mode estimate (modes with Re p >= 0 skipped there).
    """
    lmat = np.asarray(matrix, float)
    key = hashlib.sha1(lmat.tobytes() + np.asarray(mass, float).tobytes()
                       + repr((tuple(dof_names), rel_tol)).encode()).hexdigest()
    if key in _LIMIT_CACHE:
        return _LIMIT_CACHE[key]
    limit = _stored_limit(key)
    if limit is None:
        with single_thread_blas():
            limit = _stability_limit(lmat, mass, dof_names, rel_tol)
        _store_limit(key, limit)
    _LIMIT_CACHE[key] = limit
    return limit


# The bisection's ~10 eigenproblems of the 2m x 2m amplification matrix (m = 92 on the lumped
# track) were 0.1-0.2 s of every run's set-up: the limit is a pure function of (L, M, names,
# rel_tol), so it is kept in the result cache (rackdyn.fem.fe_cache: $RACKDYN_CACHE_DIR)
# under the hash of those inputs and NumPy's version (its LAPACK), and a later run with the
# same linearised system and the same code loads the same figures (tests/test_integrator.py).
_LIMIT_FLOATS = ("time_step", "modal_estimate", "undamped_bound", "omega_max",
                 "mode_frequency_hz", "mode_damping_ratio")


def _limit_key(key: str) -> str:
    """The cache key: the inputs' hash, NumPy's version and the source of the code that
    computes the limit (this module and rackdyn.rom.dynamics.modal), so that an edit of it
    never serves an old limit."""
    from rackdyn.meshes.provenance import code_version
    from rackdyn.rom.dynamics import modal

    code = code_version(files=(__file__, modal.__file__))
    return hashlib.sha256(f"zhai stability limit\0{key}\0numpy {np.__version__}\0{code}"
                          .encode()).hexdigest()


def _stored_limit(key: str) -> StabilityLimit | None:
    from rackdyn.fem import fe_cache

    hit = fe_cache.load(_limit_key(key))
    if hit is None or "floats" not in hit or hit["floats"].shape != (len(_LIMIT_FLOATS),):
        return None
    return StabilityLimit(**{k: float(v) for k, v in zip(_LIMIT_FLOATS, hit["floats"],
                                                          strict=True)},
                          mode_dof=str(hit["mode_dof"]), critical_state=str(hit["state"]))


def _store_limit(key: str, limit: StabilityLimit) -> None:
    from rackdyn.fem import fe_cache

    arrays = {"floats": np.array([getattr(limit, k) for k in _LIMIT_FLOATS], float),
              "mode_dof": np.array(limit.mode_dof), "state": np.array(limit.critical_state)}
    with contextlib.suppress(OSError):  # a read-only or full cache costs only the next run
        fe_cache.store(_limit_key(key), arrays)


def _stability_limit(lmat, mass, dof_names, rel_tol) -> StabilityLimit:
    modes = modal_analysis(lmat, mass, dof_names)
    p = modes.eigenvalues
    mag = np.abs(p)
    ok = (p.real < -1e-9 * mag) & (mag > 1e-9)
    dt = np.full(p.shape, np.inf)
    osc = ok & (p.imag > 0.0)
    dt[osc] = zhai_critical_omega(modes.damping_ratio[osc]) / mag[osc]
    real = ok & (p.imag == 0.0)
    dt[real] = 1.0 / mag[real]
    k = int(np.argmin(dt))
    n = int(np.asarray(mass).size)
    omega2 = np.linalg.eigvals(-lmat[n : 2 * n, :n]).real.max()
    omega_max = math.sqrt(max(float(omega2), 0.0))
    names = list(dof_names) + [f"d/dt {d}" for d in dof_names] + [
        f"creep_force_{'xy'[i % 2]}_{i // 4 + 1}_{('left', 'right')[(i // 2) % 2]}"
        for i in range(lmat.shape[0] - 2 * n)
    ]
    # bracket [lo, hi] with lo stable and hi unstable, starting at the modal estimate (the
    # exact limit is at or a little below it when the coupling is non-normal)
    lo, hi = 0.5 * float(dt[k]), float(dt[k])
    for _ in range(8):
        if _numerical_radius(lmat, n, hi)[0] > 1.0 + 1e-9:
            break
        lo, hi = hi, 2.0 * hi
    while _numerical_radius(lmat, n, lo)[0] > 1.0 + 1e-9 and lo > 1e-6 * dt[k]:
        lo, hi = 0.5 * lo, lo
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if _numerical_radius(lmat, n, mid)[0] > 1.0 + 1e-9:
            hi = mid
        else:
            lo = mid
    _, state = _numerical_radius(lmat, n, hi, names)
    return StabilityLimit(
        time_step=lo,
        modal_estimate=float(dt[k]),
        undamped_bound=2.0 / omega_max if omega_max > 0 else math.inf,
        omega_max=omega_max,
        mode_frequency_hz=float(modes.natural_frequency_hz[k]),
        mode_damping_ratio=float(modes.damping_ratio[k]),
        mode_dof=modes.dominant_dof[k],
        critical_state=state,
    )


def check_time_step(time_step: float, limit: StabilityLimit, mesh_frequency: float,
                    name: str = "time_step") -> None:
    """Refuse an unstable step, warn about a marginal one or a poorly resolved mesh.

    Parameters
    ----------
    time_step : float
        dt [s].
    limit : StabilityLimit
    mesh_frequency : float
        f_m = v / p [Hz].
    name : str
        What the messages call the step (the argument, or the case key it came from).

    Raises
    ------
    ValueError
        dt above the stability limit (the message gives the limit and the stiffest mode).

    Warns
    -----
    UserWarning
        dt above 90 % of the limit, or fewer than MESH_STEPS_PER_PERIOD steps per 1/f_m.
    """
    dt = float(time_step)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"{name}={time_step!r} s is not allowed; allowed: a step > 0 s")
    if dt > limit.time_step:
        raise ValueError(
            f"{name}={dt:.4g} s is not allowed: it is above the {limit.describe()}; "
            f"allowed: {name} <= {limit.time_step:.4g} s"
        )
    if dt > WARN_FRACTION * limit.time_step:
        warnings.warn(
            f"{name}={dt:.4g} s is within {100 * (1 - WARN_FRACTION):.0f} % of the "
            f"{limit.describe()}; wheel loads above the static load lower the limit",
            stacklevel=3,
        )
    steps = 1.0 / (mesh_frequency * dt)
    if steps < MESH_STEPS_PER_PERIOD:
        warnings.warn(
            f"{name}={dt:.4g} s resolves the mesh frequency f_m = {mesh_frequency:.4g} Hz "
            f"with only {steps:.1f} steps per period (fewer than {MESH_STEPS_PER_PERIOD}); "
            f"use {name} <= {1.0 / (MESH_STEPS_PER_PERIOD * mesh_frequency):.3g} s",
            stacklevel=3,
        )


def integrate(kernel, state, time_step: float, n_steps: int, offsets, record_start: int,
              record_every: int, *, progress: bool = False, description: str = "simulate",
              output_dtype=np.float64, on_records=None, forces=None):
    """Advance a batch with Zhai's method and record the output channels.

    Parameters
    ----------
    kernel : rackdyn.rom.dynamics.system.BatchKernel
    state : numpy.ndarray (batch, layout.size)
        Initial rows (q, q', F_c at step 0); modified in place (ends at the last step).
    time_step : float
        dt [s].
    n_steps : int
        Number of steps; the states 0..n_steps are evaluated.
    offsets : callable
        offsets(steps) -> (len(steps), batch, nq) channel offsets at those step indices.
    record_start, record_every : int
        Record the outputs at the steps record_start + k record_every.
    progress : bool, default False
        Show a tqdm bar.
    description : str
        Bar label.
    output_dtype : numpy dtype, default float64
        Of the recorded outputs (float32: rackdyn.rom.dynamics.simulate with the case's
        ``output_precision = "single"``). The state is integrated in float64 either way; each
        recorded value is the float64 output rounded once, on its store into the record.
        None (with ``on_records``, the compiled loops): no record is kept, the outputs reach
        ``on_records`` only; the returned outputs have no records.
    on_records : callable, optional
        Called after each chunk with that chunk's records in float64, (batch, n_out, k)
        (k >= 1), in time order (the compiled loops; :class:`ChunkRecord`): what a record in
        single precision takes its statistics from. The record holds the same values.
    forces : callable, optional
        forces(steps, offsets, f0) -> (len(steps), batch, n): the constant force F_0 [N, N m]
        of each step from the chunk's offsets and the kernel's F_0 (batch, n) (the track
        along distance, rackdyn.rom.dynamics.alignment); None: the kernel's constant F_0 at
        every step. Only the compiled loops take it.

    Notes
    -----
    The loop that runs depends on the kernel: a rackdyn.rom.dynamics.system.BatchKernel (it
    has ``vehicle``) runs the compiled loop (rackdyn.rom.dynamics.compiled.zhai_steps, one
    call per chunk of CHUNK_STEPS steps); a kernel with ``compiled_loop`` (the flexible track,
    rackdyn.rom.dynamics.flexible_coupling.CompiledFlexibleKernel) runs that; any other object
    with ``evaluate``, ``outputs``, ``layout`` and ``output_matrix`` (a test oscillator, the
    NumPy reference kernels of rackdyn.rom.dynamics._reference) runs the NumPy loop.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Recorded step indices (m,) and outputs (batch, m, n_out).

    Raises
    ------
    RuntimeError
        If the state becomes non-finite or a displacement exceeds MAX_DISPLACEMENT_M (checked
        at the end of each chunk of CHUNK_STEPS steps; the message gives the step).
    """
    lay = kernel.layout
    n, dt = lay.n, float(time_step)
    b = state.shape[0]
    rec_steps = record_steps(record_start, n_steps, record_every)
    n_out = kernel.output_matrix.shape[-1]
    compiled = hasattr(kernel, "vehicle")
    bar = progress_bar(n_steps + 1, progress, description)
    # a diverging run overflows before it is caught at the end of its chunk: no warnings
    with single_thread_blas(), np.errstate(over="ignore", invalid="ignore"):
        try:
            if hasattr(kernel, "compiled_loop"):  # the flexible track
                hist = kernel.compiled_loop(state, n_steps, offsets, record_start,
                                            record_every, rec_steps.size, dt, bar,
                                            output_dtype, on_records=on_records,
                                            forces=forces)
            elif not compiled:
                if on_records is not None or forces is not None:
                    raise ValueError("on_records and forces are not allowed with the NumPy "
                                     "loop; allowed: a compiled kernel (BatchKernel, the "
                                     "flexible track's)")
                hist = np.empty((rec_steps.size, b, n_out), output_dtype)
                x = state[:, lay.X]
                v = state[:, lay.V]
                y = state[:, lay.V.start : lay.FC.stop]
                d = state[:, lay.A.start : lay.DFC.stop]
                work = (x, v, y, d, np.empty_like(d), np.empty_like(d), np.empty_like(d),
                        np.empty((b, n)))
                _loop(state, lay, n_steps, offsets, kernel.evaluate, kernel.outputs, rec_steps,
                      hist, np.empty((b, n_out)), work, dt, bar)
                hist = np.moveaxis(hist, 0, 1)
            else:
                hist = _compiled_loop(kernel, state, n_steps, offsets, record_start,
                                      record_every, rec_steps.size, n_out, dt, bar,
                                      output_dtype, on_records=on_records, forces=forces)
        finally:
            bar.close()
    return rec_steps, hist


def record_steps(record_start: int, n_steps: int, record_every: int) -> np.ndarray:
    """The recorded step indices of a run of ``n_steps`` steps (the states 0..n_steps):
    record_start + k record_every up to n_steps (:func:`integrate`)."""
    return np.arange(record_start, n_steps + 1, record_every)


class _NoBar:
    """The progress bar of a run that shows none (its ``update`` and ``close`` do nothing)."""

    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(total: int, progress: bool, description: str | None = None):
    """A tqdm bar of ``total`` steps, or a bar that shows nothing when ``progress`` is False
    (tqdm.auto is imported only for a bar shown: with its asyncio and ssl it is 0.04-0.1 s of a
    command's fixed cost, docs/performance.md)."""
    if not progress:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=description, unit="step", leave=False, mininterval=0.5)


@functools.lru_cache(maxsize=8)
def _bounded_dofs(n: int) -> np.ndarray:
    """The DOFs (of n) whose displacement is bounded: all but the wheelsets' spin angles,
    cyclic coordinates that drift without bound at a spin-rate perturbation (a driven or
    curving wheelset rolls at a steady creep: in a curve 0.06 rad/s, 1 rad in 15 s). Their
    indices (read-only), made once per n: the check of every chunk takes them (made per
    chunk they were 0.1-0.2 ms per simulated second of the lumped command, profiled)."""
    from rackdyn.rom.vehicle.bodies import BODY_DOFS, N_BODIES, WHEELSETS

    keep = np.ones(n, bool)
    if n >= len(BODY_DOFS) * N_BODIES:  # a vehicle's state (not a test's small system)
        keep[[len(BODY_DOFS) * w + BODY_DOFS.index("pitch") for w in WHEELSETS]] = False
    index = np.flatnonzero(keep)
    index.flags.writeable = False
    return index


def _check_chunk(state, lay, last, dt) -> None:
    head = state[:, : lay.FC.stop]
    disp = state[:, lay.X][:, _bounded_dofs(lay.n)]
    if not np.all(np.isfinite(head)) or np.abs(disp).max() > MAX_DISPLACEMENT_M:
        raise RuntimeError(
            f"the integration diverged before step {last} (dt = {dt:g} s): the "
            f"state is no longer finite or a displacement exceeds {MAX_DISPLACEMENT_M:g}"
            " m; use a smaller time_step"
        )


class ChunkRecord:
    """Where a compiled loop's records go (channel-major, (batch, n_out, n_rec) of
    ``output_dtype``: :attr:`hist`): straight into the record, or, given ``on_records``,
    into a float64 buffer of one chunk (:attr:`target`, from index :attr:`start`) that
    :meth:`taken` copies into the record (each value rounded once, as a store into it
    rounds) after handing it to ``on_records``. A run recorded in single precision then
    holds half the memory of the float64 record and still sees every float64 output (its
    statistics, rackdyn.rom.dynamics.simulate). ``output_dtype`` None (with
    ``on_records``): no record is kept (:attr:`hist` has no records); the outputs reach
    ``on_records`` only (a run writing its histories file as it goes)."""

    def __init__(self, batch: int, n_out: int, n_rec: int, output_dtype, record_every: int,
                 on_records=None):
        if output_dtype is None and on_records is None:
            raise ValueError("output_dtype=None keeps no record; allowed with on_records only")
        self.keep = output_dtype is not None
        self.hist = np.empty((batch, n_out, n_rec if self.keep else 0),
                             np.float64 if output_dtype is None else output_dtype)
        self.on_records = on_records
        self.buf = (None if on_records is None else
                    np.empty((batch, n_out, CHUNK_STEPS // max(int(record_every), 1) + 1)))
        self.k = 0  # records taken

    @property
    def target(self) -> np.ndarray:
        """The array the loop records into."""
        return self.hist if self.buf is None else self.buf

    @property
    def start(self) -> int:
        """The record index the next chunk starts at in :attr:`target`."""
        return self.k if self.buf is None else 0

    def taken(self, k_next: int) -> None:
        """After a chunk whose loop returned the next record index ``k_next``."""
        if self.buf is None:
            self.k = int(k_next)
            return
        if k_next <= 0:
            return
        part = self.buf[:, :, :k_next]
        self.on_records(part)
        if self.keep:
            self.hist[:, :, self.k:self.k + k_next] = part
        self.k += int(k_next)


def _compiled_loop(kernel, state, n_steps, offsets, record_start, record_every, n_rec, n_out,
                   dt, bar, output_dtype=np.float64, *, on_records=None, forces=None):
    """Chunks of CHUNK_STEPS steps through rackdyn.rom.dynamics.compiled.zhai_steps."""
    from rackdyn.rom.dynamics.compiled import Steps, zhai_steps

    lay = kernel.layout
    if not state.flags.c_contiguous:
        raise ValueError("state is not C-contiguous; allowed: a C-contiguous float array")
    out = ChunkRecord(state.shape[0], n_out, n_rec, output_dtype, record_every, on_records)
    prev = np.empty((state.shape[0], lay.n + lay.FC.stop - lay.FC.start))
    veh, con, mesh = kernel.vehicle(), kernel.contact(), kernel.mesh()
    rec = kernel.record(out.target)  # channel-major (zhai_steps)
    for c0 in range(0, n_steps + 1, CHUNK_STEPS):
        steps = np.arange(c0, min(c0 + CHUNK_STEPS, n_steps + 1))
        off = np.ascontiguousarray(offsets(steps), dtype=float)
        run = Steps(int(c0), int(n_steps), float(dt), int(record_start), int(record_every),
                    int(out.start), 0.0)
        k_next = zhai_steps(state, prev, off, run, rec, veh, con, mesh,
                            chunk_forces(forces, steps, off, veh.f0))
        bar.update(steps.size)
        _check_chunk(state, lay, steps[-1], dt)
        out.taken(k_next)
    return out.hist.transpose(0, 2, 1)  # (batch, records, n_out), each point Fortran-ordered


def chunk_forces(forces, steps, off, f0) -> np.ndarray:
    """F_0 of a chunk's steps for the compiled loops: forces(steps, off, f0) as a C-contiguous
    (m, batch, n) array, or the empty (0, batch, n) without ``forces`` (the loops then take
    F_0 = f0 (batch, n) at every step)."""
    if forces is None:
        return np.empty((0,) + f0.shape)
    out = np.ascontiguousarray(forces(steps, off, f0), dtype=float)
    if out.shape != (len(steps),) + f0.shape:
        raise ValueError(f"forces gave shape {out.shape}; allowed: "
                         f"{(len(steps),) + f0.shape}")
    return out


def _loop(state, lay, n_steps, offsets, evaluate, outputs, rec_steps, hist, out_row, work, dt,
          bar):
    """The NumPy time loop (reference of the compiled one; arrays updated in place)."""
    x, v, y, d, d_prev, h, t1, t2 = work
    n = lay.n
    k_rec = 0
    next_rec = rec_steps[0] if rec_steps.size else -1
    for c0 in range(0, n_steps + 1, CHUNK_STEPS):
        steps = np.arange(c0, min(c0 + CHUNK_STEPS, n_steps + 1))
        off = offsets(steps)
        for i, step in enumerate(steps):
            evaluate(state, off[i])
            if step == next_rec:
                outputs(state, out_row)
                hist[k_rec] = out_row
                k_rec += 1
                next_rec = rec_steps[k_rec] if k_rec < rec_steps.size else -1
            if step == n_steps:
                break
            if step == 0:
                d_prev[...] = d  # first step: psi = phi = 0
            np.multiply(d_prev, 0.5, out=t1)
            np.subtract(d, t1, out=h)  # A_n - A_{n-1}/2
            np.multiply(h[:, :n], dt, out=t2)
            t2 += v
            t2 *= dt
            np.multiply(d, 0.5, out=t1)
            t1 += h  # 3/2 A_n - 1/2 A_{n-1}
            t1 *= dt
            x += t2
            y += t1
            d_prev[...] = d
        bar.update(steps.size)
        _check_chunk(state, lay, steps[-1], dt)
    return k_rec
