"""Factor once, solve many right-hand sides (SPD stiffness matrices).

The 3D stiffness method (docs/theory/stiffness.md) solves the same reduced stiffness matrix for
every
mesh position: ``factorize`` it once and call ``.solve(B)`` with a dense block of right-hand
sides, or ``.bilinear(A, B)`` for read-outs ``A^T K^-1 B`` (forward substitutions only where
the backend exposes them).

Methods
-------
``"pardiso"``   Intel MKL PARDISO through ``pypardiso`` (optional dependency), real SPD
                (mtype 2) Cholesky on the upper triangle, METIS ordering (of the node graph
                with ``dof_groups``; the triangle as given with ``upper=True``),
                multithreaded; MKL called directly (``_pardiso_caller``).
``"cholmod"``   CHOLMOD supernodal Cholesky through ``scikit-sparse`` (optional; needs
                SuiteSparse headers to build, did not build on the development machine).
``"splu"``      SciPy SuperLU without pivoting (``diag_pivot_thresh=0``, ``SymmetricMode``,
                ``permc_spec="COLAMD"``, which beat "MMD_AT_PLUS_A" 3x in time and 1.7x in
                fill); always available, slow and memory-hungry on 3D meshes.
``"amg-cg"``    PyAMG smoothed aggregation (rigid-body modes as near-null space when given)
                as preconditioner of conjugate gradients, one CG run per right-hand side.
``"auto"``      ``"pardiso"`` if importable, else ``"cholmod"`` if importable, else
                ``"splu"`` up to ``AUTO_DIRECT_LIMIT`` dofs and ``"amg-cg"`` above.

Measurements (``python benchmarks/bench_solvers.py``, default sizes; 2-core x86 machine,
MKL 2 threads; steel bar 0.6 x 0.06 x 0.09 m, hex20, clamped at both ends, 100 unit line
loads as right-hand sides; amg-cg timed on 2 of them, rtol 1e-10; "peak MiB" is the
worker's peak RSS including mesh, K and the 100-column load and solution blocks;
"refac/once" = 100 (t_factor + t_rhs) / (t_factor + 100 t_rhs)):

.. code-block:: text

     h mm   method     dofs  nnz M  asm s  fact s   ms/rhs peak MiB refac/once    resid
    -----------------------------------------------------------------------------------
     10.0  pardiso    46761    7.0    2.0    1.23    21.95      888       36.5  2.3e-12
     10.0     splu    46761    7.0    0.8    8.67    23.61     1635       78.8  2.0e-12
     10.0   amg-cg    46761    7.0    0.8    4.83  3428.18      640        2.4  7.6e-11
      7.5  pardiso   106053   16.6    4.0    5.19    83.14     2108       39.1  3.7e-12
      7.5     splu   106053   16.6    2.9   45.08   502.30     5551       47.8  3.6e-12
      7.5   amg-cg   106053   16.6    2.8   22.08 13822.99     1553        2.6  5.0e-11
      5.0  pardiso   342033   55.5   11.2   28.20   282.46     7805       50.5  3.6e-12
      5.0     splu  -- skipped (~346287 dofs > --splu-max-dofs)
      5.0   amg-cg   342033   55.5    7.9   89.35 44941.11     5908        2.9  7.3e-11

(PARDISO factor: 29 M, 93 M, 469 M non-zeros, 0.36, 1.0, 4.6 GB; SuperLU L+U: 60 M,
229 M.)  Default: PARDISO, the fastest to factor (5-9x SuperLU) and to solve (6x at 106k
dofs) and the smallest in memory of the direct solvers; 100 line-load positions on the
342k-dof model take 28 s + 28 s.  AMG-CG is 150-300x slower per right-hand side than
PARDISO (28-50 CG iterations with a block Gauss-Seidel V-cycle), so for many right-hand
sides it only wins where a direct factor does not fit in memory.  Without PARDISO or
CHOLMOD, "auto" therefore takes SuperLU up to ``AUTO_DIRECT_LIMIT`` = 120,000 dofs (5.4 GiB
peak at 106k dofs, its fill grows faster than linearly) and AMG-CG above.  Memory is the
limit of the full-size models: at 342k dofs PARDISO peaks at 7.6 GiB, so 8 GiB holds about
0.35 M dofs in core; 1.5 M dofs needs a larger machine (about 4x the dofs -> more than 5x
the factor) or out-of-core PARDISO.  Factor once + 100 solves is 36-80x cheaper than
refactoring for every right-hand side with the direct solvers.
"""

from __future__ import annotations

import contextlib
import time
import weakref
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

METHODS = ("auto", "pardiso", "cholmod", "splu", "amg-cg")
"""Accepted values of ``method``."""

HALF_SOLVES = True
"""``Factorization.bilinear`` uses forward substitutions only where the backend has them;
False forces full solves (``python benchmarks/bench_fe.py --check`` compares both)."""

AUTO_DIRECT_LIMIT = 120_000
"""Without pardiso/cholmod, "auto" uses splu up to this many dofs and amg-cg above."""

_INSTALL = {
    "pardiso": "pip install pypardiso (brings Intel MKL)",
    "cholmod": "pip install scikit-sparse (needs SuiteSparse, e.g. apt-get install "
    "libsuitesparse-dev)",
    "amg-cg": "pip install pyamg",
}


class SolverUnavailableError(ImportError):
    """A requested solver backend is not installed."""


@dataclass
class Factorization:
    """A factorised (or preconditioned) SPD matrix, reusable for many right-hand sides.

    Attributes
    ----------
    method : str
        The backend actually used.
    n : int
        Matrix size.
    setup_seconds : float
        Wall time of the factorisation (or of the AMG hierarchy set-up), s.
    solve_seconds : float
        Accumulated wall time of all ``solve`` calls, s.
    n_solved : int
        Number of right-hand sides solved so far.
    info : dict
        Backend details (fill, AMG levels, CG iterations, ...).
    """

    method: str
    n: int
    setup_seconds: float
    _solve: object = field(repr=False)
    solve_seconds: float = 0.0
    n_solved: int = 0
    info: dict = field(default_factory=dict)
    _half: object = field(default=None, repr=False)

    def solve(self, B: np.ndarray) -> np.ndarray:
        """Solve K X = B.

        Parameters
        ----------
        B : ndarray, shape (n,) or (n, m)
            Right-hand side(s), e.g. forces in N.

        Returns
        -------
        ndarray, same shape as B
            Solution(s), e.g. displacements in m.
        """
        b = np.asarray(B, dtype=float)
        if b.ndim not in (1, 2) or b.shape[0] != self.n:
            raise ValueError(f"B must have shape ({self.n},) or ({self.n}, m), got {b.shape}")
        block = b[:, None] if b.ndim == 1 else b
        t0 = time.perf_counter()
        x = self._solve(block)
        self.solve_seconds += time.perf_counter() - t0
        self.n_solved += block.shape[1]
        return x[:, 0] if b.ndim == 1 else x

    def bilinear(self, A: np.ndarray, B: np.ndarray, chunk: int = 64,
                 progress=None) -> np.ndarray:
        """``A^T K^-1 B`` (m_A x m_B), e.g. read-outs (m/N) of unit loads ``B`` by ``A``.

        With a Cholesky factor ``P K P^T = L L^T`` this is ``(L^-1 P A)^T (L^-1 P B)``: two
        forward substitutions and no backward one (pardiso, phase 331). Measured on the rack
        model (165k dofs, 80 M factor non-zeros, 192 loads and read-outs): 11 s against 42 s
        for the full solves, the same numbers to 2e-12 relative. Other backends solve
        ``K X = B`` and return ``A^T X``. ``progress.update(n)`` is called per chunk of B.
        Columns go to the backend ``chunk`` at a time (each call passes over the whole factor;
        on the rack 16, 32, 64 and 192 columns took 13.1, 8.7, 5.6 and 7.9 s). Blocks in
        Fortran order (``np.asfortranarray``) reach PARDISO without a copy.
        """
        a = np.asarray(A, dtype=float)
        b = np.asarray(B, dtype=float)
        if a.ndim != 2 or b.ndim != 2 or a.shape[0] != self.n or b.shape[0] != self.n:
            raise ValueError(f"A and B must have shape ({self.n}, m), got {a.shape}, {b.shape}")
        t0 = time.perf_counter()
        out = np.empty((a.shape[1], b.shape[1]))
        ya = None
        if self._half is not None and HALF_SOLVES:
            # the forward substitutions of A written in place, chunk by chunk, into one
            # Fortran block (no per-chunk result arrays to stack)
            ya = np.empty(a.shape, order="F")
            for i in range(0, a.shape[1], chunk):
                self._half(a[:, i:i + chunk], ya[:, i:i + chunk])
        for start in range(0, b.shape[1], chunk):
            block = b[:, start:start + chunk]
            if ya is None:
                out[:, start:start + chunk] = a.T @ self._solve(block)
            else:
                out[:, start:start + chunk] = ya.T @ self._half(block)
            if progress is not None:
                progress.update(block.shape[1])
        self.solve_seconds += time.perf_counter() - t0
        self.n_solved += b.shape[1]
        return out

    def release(self) -> None:
        """Free the factor now (also done automatically when the object is collected)."""
        finalizer = getattr(self, "_finalizer", None)
        if finalizer is not None:
            finalizer()
        self._solve = _released

    @property
    def seconds_per_rhs(self) -> float:
        """Mean solve time per right-hand side so far, s (nan before the first solve)."""
        return self.solve_seconds / self.n_solved if self.n_solved else float("nan")


def _released(b):
    raise RuntimeError("this factorization was released; call factorize again")


@contextlib.contextmanager
def pardiso_threads(n: int):
    """Run the PARDISO calls made from this thread on at most ``n`` threads.

    MKL's thread-local setting (``mkl_set_num_threads_local``, oneMKL Developer Reference,
    "mkl_set_num_threads_local"): other threads keep theirs. Used when two bodies are solved
    at once, one per Python thread, so that they do not ask for more threads than there are
    cores. Without MKL loaded (or without that entry point) it does nothing.
    """
    import ctypes
    import os

    setter = None
    try:
        _require("pardiso")  # loads MKL and names its library in PYPARDISO_MKL_RT
        setter = ctypes.CDLL(os.environ["PYPARDISO_MKL_RT"]).MKL_Set_Num_Threads_Local
    except (SolverUnavailableError, KeyError, OSError, AttributeError):
        pass
    if setter is None:
        yield
        return
    setter.restype = ctypes.c_int
    previous = setter(ctypes.c_int(int(n)))
    try:
        yield
    finally:
        setter(ctypes.c_int(previous))  # 0: back to the global setting


def available_methods() -> list[str]:
    """Concrete methods whose backend can be imported here (always includes "splu")."""
    out = []
    for method in ("pardiso", "cholmod", "splu", "amg-cg"):
        try:
            _require(method)
        except SolverUnavailableError:
            continue
        out.append(method)
    return out


def _require(method: str):
    """Import the backend of a method or raise SolverUnavailableError naming the install."""
    try:
        if method == "pardiso":
            import glob
            import os
            import sys

            # pypardiso globs all of sys.prefix recursively for mkl_rt when
            # PYPARDISO_MKL_RT is unset (0.7 s per new solver; 5 s of the default FE curve
            # when profiled), its import included (it makes a solver then): look in
            # sys.prefix/lib first (where the mkl wheel puts it), before the import
            if "PYPARDISO_MKL_RT" not in os.environ:
                found = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")),
                               key=len)
                if found:
                    os.environ["PYPARDISO_MKL_RT"] = found[0]
            import pypardiso

            solver = pypardiso.PyPardisoSolver()  # loads MKL; fails if mkl_rt is missing
            # give later solvers the path it found
            os.environ.setdefault("PYPARDISO_MKL_RT", solver.libmkl._name)
            return pypardiso
        if method == "cholmod":
            from sksparse import cholmod

            return cholmod
        if method == "amg-cg":
            import pyamg

            return pyamg
    except (ImportError, OSError) as exc:
        raise SolverUnavailableError(
            f"solver method {method!r} is not available ({exc}); install it with: "
            f"{_INSTALL[method]}"
        ) from exc
    return None


def resolve_method(method: str, n: int) -> str:
    """The concrete method that ``method`` stands for on a matrix of size n."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method != "auto":
        return method
    for candidate in ("pardiso", "cholmod"):
        try:
            _require(candidate)
            return candidate
        except SolverUnavailableError:
            pass
    if n <= AUTO_DIRECT_LIMIT:
        return "splu"
    try:
        _require("amg-cg")
        return "amg-cg"
    except SolverUnavailableError:
        return "splu"


def _check_matrix(K) -> sp.csr_matrix:
    if not sp.issparse(K):
        raise ValueError(f"K_free must be a scipy.sparse matrix, got {type(K).__name__}")
    if K.ndim != 2 or K.shape[0] != K.shape[1] or K.shape[0] == 0:
        raise ValueError(f"K_free must be square and non-empty, got shape {K.shape}")
    K = K.tocsr()
    if K.dtype != np.float64:
        K = K.astype(np.float64)
    if np.any(np.diff(K.indptr) == 0):
        raise ValueError("K_free has an empty row: singular (unconstrained dof?)")
    return K


def _pardiso_caller(solver, upper: sp.csr_matrix):
    """``call(phase, b)``: one MKL PARDISO call on ``upper`` (b Fortran-ordered, n x m).

    pypardiso's ``_call_pardiso`` converts the index arrays to 1-based int32 and copies the
    result to C order on every call (12 M entries on the default rack, 11 calls: about 1 s
    of the FE curve); here the 1-based indices are made once and the result stays in
    Fortran order. The argument list is MKL's ``pardiso`` (oneMKL Developer Reference,
    "pardiso"): pt, maxfct, mnum, mtype, phase, n, a, ia, ja, perm, nrhs, iparm, msglvl, b,
    x, error. Returns None when this pypardiso does not expose the MKL entry point.
    """
    import ctypes

    needed = ("_mkl_pardiso", "pt", "_pt_type", "iparm", "perm", "mtype")
    if not all(hasattr(solver, a) for a in needed):
        return None
    ia = upper.indptr.astype(np.int32) + 1
    ja = upper.indices.astype(np.int32) + 1
    data = np.ascontiguousarray(upper.data, dtype=np.float64)
    i32 = ctypes.POINTER(ctypes.c_int32)
    f64 = ctypes.POINTER(ctypes.c_double)

    def call(phase: int, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        rhs = np.asfortranarray(b, dtype=np.float64)
        # the solution is written whole by MKL (iparm[5] = 0: into x), so x need not be zeroed
        x = np.empty(rhs.shape, order="F") if out is None else out
        if x.shape != rhs.shape or x.dtype != np.float64 or not x.flags.f_contiguous:
            raise ValueError("out must be a Fortran-ordered float64 array of the rhs's shape")
        error = ctypes.c_int32(0)
        solver._mkl_pardiso(
            solver.pt.ctypes.data_as(ctypes.POINTER(solver._pt_type[0])),
            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(solver.mtype)), ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(upper.shape[0])), data.ctypes.data_as(f64),
            ia.ctypes.data_as(i32), ja.ctypes.data_as(i32), solver.perm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(1 if rhs.ndim == 1 else rhs.shape[1])),
            solver.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
            rhs.ctypes.data_as(f64), x.ctypes.data_as(f64), ctypes.byref(error))
        if error.value != 0:
            raise RuntimeError(f"PARDISO phase {phase} failed with MKL error {error.value}")
        return x

    return call


def _group_graph(upper: sp.csr_matrix, groups: np.ndarray) -> sp.csr_matrix:
    """Upper triangle of the graph of row groups (e.g. the mesh nodes of 3D elasticity).

    ``groups`` (n,): group of each row, non-decreasing. The columns of a group's first row,
    mapped to their groups, are its neighbours: exact when every pair of coupled groups
    couples all their rows, as the node blocks of an elasticity matrix do (otherwise the
    graph misses edges, which gives a valid ordering with more fill).
    """
    change = np.r_[True, groups[1:] != groups[:-1]]
    starts = np.flatnonzero(change)
    gid = np.cumsum(change) - 1  # compact group index of every row
    ng = starts.size
    lo = upper.indptr[starts].astype(np.int64)
    lens = upper.indptr[starts + 1].astype(np.int64) - lo
    idx = np.repeat(lo - np.cumsum(np.r_[0, lens[:-1]]), lens) + np.arange(lens.sum())
    cols = gid[upper.indices[idx]]
    rows = np.repeat(np.arange(ng), lens)
    keep = np.r_[True, (cols[1:] != cols[:-1]) | (rows[1:] != rows[:-1])]
    rows, cols = rows[keep], cols[keep]
    indptr = np.r_[0, np.cumsum(np.bincount(rows, minlength=ng))]
    # values only make the pattern a diagonally dominant SPD matrix; the analysis phase
    # that orders it does not use them
    data = np.where(rows == cols, float(lens.max() + 1), -1.0)
    return sp.csr_matrix((data, cols.astype(np.int32), indptr), shape=(ng, ng))


def _init_iparm(solver) -> None:
    """MKL defaults for a real SPD matrix in ``solver.iparm`` (``pardisoinit``), so that
    single entries can then be set (with iparm[0] = 0 MKL ignores all of them)."""
    import ctypes

    solver.libmkl.pardisoinit(solver.pt.ctypes.data_as(ctypes.POINTER(solver._pt_type[0])),
                              ctypes.byref(ctypes.c_int32(2)),
                              solver.iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)))


def _group_ordering(pypardiso, upper: sp.csr_matrix, groups: np.ndarray) -> np.ndarray:
    """Fill-reducing permutation of the rows (0-based, ``perm[new] = old``) from PARDISO's
    own nested dissection (METIS) on the group graph, each group's rows kept together.

    On the default rack (165k dofs, 55k nodes) the ordering of the dof matrix took 3.4 s
    of the 5.3 s analysis; on the node graph, 9x fewer non-zeros, about 1 s, with the same
    factor size (80 M non-zeros).
    """
    G = _group_graph(upper, groups)
    solver = pypardiso.PyPardisoSolver(mtype=2, size_limit_storage=0)
    _init_iparm(solver)
    solver.iparm[4] = 2  # return the computed permutation in perm (MKL iparm[4] = 2)
    solver.perm = np.zeros(G.shape[0], dtype=np.int32)
    call = _pardiso_caller(solver, G)
    try:
        call(11, np.zeros((G.shape[0], 1), order="F"))  # analysis (ordering) only
        gperm = solver.perm.astype(np.int64) - 1  # 1-based in MKL
    finally:
        solver.free_memory(everything=True)
    change = np.r_[True, groups[1:] != groups[:-1]]
    rank = np.empty(G.shape[0], dtype=np.int64)
    rank[gperm] = np.arange(G.shape[0])
    return np.argsort(rank[np.cumsum(change) - 1], kind="stable")


def _factor_pardiso(K: sp.csr_matrix, is_upper: bool = False, groups=None):
    pypardiso = _require("pardiso")
    upper = K if is_upper else sp.triu(K, format="csr")
    upper.sort_indices()
    solver = pypardiso.PyPardisoSolver(mtype=2, size_limit_storage=0)
    call = _pardiso_caller(solver, upper)
    if call is None:
        solver.factorize(upper)
    else:
        if groups is not None and hasattr(solver.libmkl, "pardisoinit"):
            perm = _group_ordering(pypardiso, upper, groups)
            _init_iparm(solver)
            solver.iparm[4] = 1  # user permutation in perm (MKL iparm[4] = 1), 1-based
            solver.perm = (perm + 1).astype(np.int32)
        call(12, np.zeros((upper.shape[0], 1), order="F"))  # analysis + numerical factor
    # MKL iparm (1-based as in pypardiso): 15 peak symbolic memory, 16 permanent memory,
    # 17 numerical factorisation memory (kB), 18 non-zeros in the factor
    info = {
        "nnz_factor": int(solver.get_iparm(18)),
        "solver_memory_mb": max(solver.get_iparm(15), solver.get_iparm(16) + solver.get_iparm(17))
        / 1024.0,
    }

    def solve(b):
        if call is None:
            return solver.solve(upper, np.asfortranarray(b))
        return call(33, b)

    def half(b, out=None):
        # forward substitution only (MKL phase 331): y = L^-1 P b with P K P^T = L L^T
        return call(331, b, out)

    def release():
        solver.free_memory(everything=True)

    return solve, info, release, (None if call is None else half)


def _factor_cholmod(K: sp.csr_matrix):
    cholmod = _require("cholmod")
    factor = cholmod.cholesky(K.tocsc())
    return (lambda b: factor(b)), {"nnz_factor": int(factor.L().nnz)}, None


def _factor_splu(K: sp.csr_matrix, permc_spec: str):
    lu = sla.splu(
        K.tocsc(),
        permc_spec=permc_spec,
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    return (lambda b: lu.solve(np.asarray(b))), {"nnz_factor": int(lu.L.nnz + lu.U.nnz)}, None


def _factor_amg(K: sp.csr_matrix, near_null_space, block_size: int, rtol: float, maxiter: int):
    pyamg = _require("amg-cg")
    A = K
    if block_size > 1 and K.shape[0] % block_size == 0:
        A = K.tobsr(blocksize=(block_size, block_size))
    B = None
    if near_null_space is not None:
        B = np.asarray(near_null_space, dtype=float)
        if B.ndim != 2 or B.shape[0] != K.shape[0]:
            raise ValueError(f"near_null_space must have shape ({K.shape[0]}, k), got {B.shape}")
    # evolution strength: 28 CG iterations to 1e-10 on hex20 (47k dofs) against 68 with the
    # default symmetric strength, and the least solve time of the variants tried
    ml = pyamg.smoothed_aggregation_solver(
        A, B=B, symmetry="hermitian", strength="evolution", max_coarse=500
    )
    iterations: list[int] = []
    info = {
        "levels": len(ml.levels),
        "operator_complexity": float(ml.operator_complexity()),
        "iterations": iterations,
    }

    def solve(b):
        x = np.empty_like(b)
        for j in range(b.shape[1]):
            res: list[float] = []
            x[:, j] = ml.solve(b[:, j], tol=rtol, maxiter=maxiter, accel="cg", residuals=res)
            iterations.append(len(res) - 1)
            r = np.linalg.norm(b[:, j] - K @ x[:, j])
            nb = np.linalg.norm(b[:, j])
            if nb > 0 and r > 10 * rtol * nb:
                raise RuntimeError(
                    f"amg-cg did not converge: relative residual {r / nb:.2e} after "
                    f"{len(res) - 1} iterations (rtol {rtol:.1e}, maxiter {maxiter})"
                )
        return x

    return solve, info, None


def factorize(
    K_free,
    method: str = "auto",
    *,
    near_null_space: np.ndarray | None = None,
    block_size: int = 1,
    rtol: float = 1e-10,
    maxiter: int = 500,
    permc_spec: str = "COLAMD",
    upper: bool = False,
    dof_groups: np.ndarray | None = None,
) -> Factorization:
    """Factorise a symmetric positive-definite matrix once for many right-hand sides.

    Parameters
    ----------
    K_free : scipy.sparse matrix, shape (n, n)
        SPD matrix, e.g. the stiffness in N/m restricted to the free dofs.  Symmetry is
        assumed, not checked (pardiso reads only the upper triangle).
    method : {"auto", "pardiso", "cholmod", "splu", "amg-cg"}
        Backend, see the module docstring.
    near_null_space : ndarray, shape (n, k), optional
        amg-cg only: near-null-space vectors, for elasticity the six rigid-body modes of the
        free dofs (``rackdyn.fem.boundary_conditions.rigid_body_modes(basis, free)``).
        Default: constants.
    block_size : int
        amg-cg only: dofs per node (3 for 3D elasticity when every node keeps all three
        components) so aggregation works on nodes.
    rtol : float
        amg-cg only: relative residual ||b - K x|| / ||b|| at which CG stops.
    maxiter : int
        amg-cg only: maximum CG iterations per right-hand side.
    permc_spec : str
        splu only: SuperLU column ordering.  "COLAMD" measured best on hex20 elasticity
        (47k dofs: 7.6 s and 60 M factor non-zeros, against 23 s and 100 M for
        "MMD_AT_PLUS_A" and 24 s and 110 M for "MMD_ATA").
    upper : bool
        ``K_free`` holds only the upper triangle (with the diagonal), e.g. from
        :func:`rackdyn.fem.assembly.assemble_free_upper`: pardiso factors it as it is (no
        triangle copy); the other backends rebuild the full matrix ``U + U^T - diag(U)``.
    dof_groups : ndarray of int, shape (n,), optional
        pardiso only: the group of every row, non-decreasing, e.g. the mesh node of each
        free dof (``free // 3``). The fill-reducing ordering is then computed on the graph of
        the groups (a third of the rows and a ninth of the non-zeros for 3D elasticity) and
        expanded, which saves most of the ordering time; the factor differs from the
        default one only in rounding.

    Returns
    -------
    Factorization
        Call ``.solve(B)``; timing in ``.setup_seconds`` and ``.solve_seconds``.

    Raises
    ------
    ValueError
        Bad matrix or argument.
    SolverUnavailableError
        The requested backend is not installed (message says how to install it).
    """
    K = _check_matrix(K_free)
    if upper:
        K.sort_indices()  # then each row's first column is its smallest (rows are non-empty)
        if np.any(K.indices[K.indptr[:-1]] < np.arange(K.shape[0])):
            raise ValueError("K_free has entries below the diagonal but upper=True was given")
    chosen = resolve_method(method, K.shape[0])
    if dof_groups is not None:
        dof_groups = np.asarray(dof_groups)
        if (dof_groups.shape != (K.shape[0],) or not np.issubdtype(dof_groups.dtype, np.integer)
                or np.any(np.diff(dof_groups) < 0)):
            raise ValueError(f"dof_groups must be {K.shape[0]} non-decreasing integers (one "
                             f"group per row), got shape {dof_groups.shape}")
    if upper and chosen != "pardiso":
        K = (K + K.T - sp.diags(K.diagonal())).tocsr()
    if not (isinstance(rtol, float | int) and 0 < rtol < 1):
        raise ValueError(f"rtol must be a number in (0, 1), got {rtol!r}")
    if isinstance(block_size, bool) or not isinstance(block_size, int) or block_size < 1:
        raise ValueError(f"block_size must be a positive integer, got {block_size!r}")
    if isinstance(maxiter, bool) or not isinstance(maxiter, int) or maxiter < 1:
        raise ValueError(f"maxiter must be a positive integer, got {maxiter!r}")
    t0 = time.perf_counter()
    half = None
    if chosen == "pardiso":
        solve, info, release, half = _factor_pardiso(K, upper, dof_groups)
    elif chosen == "cholmod":
        solve, info, release = _factor_cholmod(K)
    elif chosen == "splu":
        solve, info, release = _factor_splu(K, permc_spec)
    else:
        solve, info, release = _factor_amg(K, near_null_space, block_size, float(rtol), maxiter)
    out = Factorization(chosen, K.shape[0], time.perf_counter() - t0, solve, info=info,
                        _half=half)
    if release is not None:  # backend memory outside Python (MKL): free it with the object
        out._finalizer = weakref.finalize(out, release)
    return out
