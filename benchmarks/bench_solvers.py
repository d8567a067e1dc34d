"""Benchmark: assembly and factor-once / solve-many for the 3D stiffness models.

Run as ``python benchmarks/bench_solvers.py [--size small medium large] [--rhs 100]``.

The test object is a steel bar of one rack support span, 0.6 m x 0.06 m x 0.09 m (length x
face width x height), hex20 elements of edge ``h``, clamped on both end faces (the
supports), loaded by ``--rhs`` unit line loads across the face width on the top face (the
mesh positions of docs/theory/stiffness.md).  The slender shape has the separator sizes of a rack
segment or a tooth sector, so the fill-in is representative; the full-size models are
expected at 0.3-1.5 million dofs.

Each (size, method) runs in its own subprocess so that its peak resident memory
(``ru_maxrss``) is its own.  Printed per run: dofs, assembly time, factorisation (or AMG
set-up) time, solve time per right-hand side in a block of ``--rhs``, peak RSS, and the
ratio of "refactor for every right-hand side" to "factor once + solve all":
``rhs * (t_factor + t_rhs) / (t_factor + rhs * t_rhs)``.  amg-cg is timed on
``--iterative-rhs`` right-hand sides (one CG run each, so the time per RHS does not depend
on the block size) and splu is skipped above ``--splu-max-dofs``.

Every printed figure is recorded (``benchmarks/results``, :mod:`results`), with the CPU time
(all threads) beside the wall time of each stage, the run's total, the numba compile time of
the assembly kernels measured apart (:func:`bench_fe.numba_compile_seconds`) and the load
average (by the recorder).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

SIZES = {"small": 0.010, "medium": 0.0075, "large": 0.005, "xl": 0.004}
"""Element edge h in m per named size (about 48k, 110k, 360k, 680k dofs)."""

LENGTH, WIDTH, HEIGHT = 0.6, 0.06, 0.09  # m
YOUNGS_MODULUS, POISSON_RATIO = 210e9, 0.3  # Pa, -


def _rss_mib() -> float:
    """Peak resident set size of this process in MiB (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _current_rss_mib() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def _mesh(h: float):
    from skfem import MeshHex

    n = [max(1, round(d / h)) for d in (LENGTH, WIDTH, HEIGHT)]
    axes = [np.linspace(0.0, d, k + 1) for d, k in zip((LENGTH, WIDTH, HEIGHT), n, strict=True)]
    return MeshHex.init_tensor(*axes)


def run_worker(h: float, method: str, n_rhs: int) -> dict:
    """Assemble, factorise and solve once; return the figures as a dict."""
    from rackdyn.fem import solvers
    from rackdyn.fem.assembly import assemble_stiffness
    from rackdyn.fem.boundary_conditions import clamp, rigid_body_modes
    from rackdyn.fem.loads import line_load_vector

    t0, c0 = time.perf_counter(), time.process_time()
    mesh = _mesh(h)
    K, basis = assemble_stiffness(mesh, YOUNGS_MODULUS, POISSON_RATIO, "hex20")
    t_assembly, c_assembly = time.perf_counter() - t0, time.process_time() - c0
    free = clamp(
        basis, lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], LENGTH), components="xyz"
    )
    K_free = K[free][:, free].tocsr()
    xs = np.linspace(0.05, LENGTH - 0.05, n_rhs)
    F = np.column_stack(
        [
            line_load_vector(
                basis, (x, 0.0, HEIGHT), (x, WIDTH, HEIGHT), (0.0, 0.0, -1.0), 1.0
            )[free]
            for x in xs
        ]
    )
    del K
    rss_before = _current_rss_mib()
    kwargs = {}
    if method == "amg-cg":
        kwargs = {"near_null_space": rigid_body_modes(basis, free), "block_size": 3}
    c0 = time.process_time()
    fact = solvers.factorize(K_free, method, **kwargs)
    c_factor = time.process_time() - c0
    c0 = time.process_time()
    U = fact.solve(F)
    c_solve = time.process_time() - c0
    residual = float(np.max(np.linalg.norm(F - K_free @ U, axis=0) / np.linalg.norm(F, axis=0)))
    return {
        "h_mm": 1e3 * h,
        "method": fact.method,
        "elements": int(mesh.nelements),
        "dofs": int(K_free.shape[0]),
        "nnz": int(K_free.nnz),
        "assembly_s": t_assembly,
        "assembly_cpu_s": c_assembly,
        "factor_s": fact.setup_seconds,
        "factor_cpu_s": c_factor,
        "solve_cpu_s": c_solve,
        "rhs": n_rhs,
        "per_rhs_s": fact.seconds_per_rhs,
        "rss_before_mib": rss_before,
        "peak_rss_mib": _rss_mib(),
        "residual": residual,
        "info": {k: v for k, v in fact.info.items() if not isinstance(v, list)},
    }


def _spawn(h: float, method: str, n_rhs: int, timeout: float) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", str(h), method, str(n_rhs)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {"h_mm": 1e3 * h, "method": method, "error": f"timeout after {timeout:.0f} s"}
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {"h_mm": 1e3 * h, "method": method, "error": last}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _ratio(r: dict, n: int) -> float:
    once = r["factor_s"] + n * r["per_rhs_s"]
    return n * (r["factor_s"] + r["per_rhs_s"]) / once


def format_table(rows: list[dict], n_rhs: int) -> str:
    """Plain-text table of benchmark rows (wall time, and CPU time of all threads after it)."""
    head = (
        f"{'h mm':>5} {'method':>8} {'dofs':>8} {'nnz M':>6} {'asm s/CPU':>10} "
        f"{'fact s/CPU':>12} {'ms/rhs':>8} {'solve CPU':>9} {'peak MiB':>8} {'refac/once':>10} "
        f"{'resid':>8}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['h_mm']:5.1f} {r['method']:>8}  -- {r['error']}")
            continue
        lines.append(
            f"{r['h_mm']:5.1f} {r['method']:>8} {r['dofs']:8d} {r['nnz'] / 1e6:6.1f} "
            f"{r['assembly_s']:5.1f}/{r['assembly_cpu_s']:4.1f} "
            f"{r['factor_s']:6.2f}/{r['factor_cpu_s']:5.2f} {1e3 * r['per_rhs_s']:8.2f} "
            f"{r['solve_cpu_s']:9.2f} {r['peak_rss_mib']:8.0f} {_ratio(r, n_rhs):10.1f} "
            f"{r['residual']:8.1e}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--size",
        nargs="+",
        default=["small", "medium", "large"],
        help=f"named sizes {sorted(SIZES)} or element edges in m",
    )
    parser.add_argument("--rhs", type=int, default=100, help="right-hand sides per block")
    parser.add_argument(
        "--iterative-rhs", type=int, default=2, help="right-hand sides timed for amg-cg"
    )
    parser.add_argument(
        "--methods", nargs="+", default=None, help="methods to run (default: every available one)"
    )
    parser.add_argument("--splu-max-dofs", type=int, default=150_000)
    parser.add_argument("--timeout", type=float, default=600.0, help="s per run")
    parser.add_argument(
        "--worker", nargs=3, metavar=("H", "METHOD", "NRHS"), help=argparse.SUPPRESS
    )
    args = parser.parse_args(argv)

    if args.worker:
        h, method, n_rhs = float(args.worker[0]), args.worker[1], int(args.worker[2])
        print(json.dumps(run_worker(h, method, n_rhs)))
        return 0

    from bench_fe import numba_compile_seconds
    from rackdyn.fem import solvers
    from results import Recorder

    rec = Recorder("bench_solvers", notes=f"arguments: {vars(args)}")
    try:
        _run(args, solvers.available_methods(), numba_compile_seconds, rec)
    finally:
        rec.write()
    return 0


def _record_row(rec, row: dict, n_rhs: int) -> None:
    """Every figure of a table row, keyed ``solvers_<h>mm_<method>_<figure>``."""
    tag = f"solvers_{row['h_mm']:g}mm_{row['method']}".replace(".", "p")
    if "error" in row:
        return
    rec.add(f"{tag}_dofs", row["dofs"], "1")
    rec.add(f"{tag}_nnz", row["nnz"], "1")
    rec.add(f"{tag}_assembly_wall_s", row["assembly_s"], "s")
    rec.add(f"{tag}_assembly_cpu_s", row["assembly_cpu_s"], "s")
    rec.add(f"{tag}_factor_wall_s", row["factor_s"], "s")
    rec.add(f"{tag}_factor_cpu_s", row["factor_cpu_s"], "s")
    rec.add(f"{tag}_solve_wall_s_per_rhs", row["per_rhs_s"], "s")
    rec.add(f"{tag}_solve_cpu_s", row["solve_cpu_s"], "s", rhs=row["rhs"])
    rec.add(f"{tag}_peak_rss_MiB", row["peak_rss_mib"], "MiB")
    rec.add(f"{tag}_refactor_over_factor_once", _ratio(row, n_rhs), "1")
    rec.add(f"{tag}_relative_residual", row["residual"], "1")


def _run(args, available, compile_seconds, rec) -> None:
    compiling, cached = compile_seconds()
    print(f"numba: first assembly compiling {compiling:.2f} s, from the cache {cached:.2f} s "
          f"(not part of the assembly times below)")
    rec.add("numba_compile_first_assembly_s", compiling, "s")
    rec.add("numba_cached_first_assembly_s", cached, "s")
    methods = args.methods or available
    t_start, c_start = time.perf_counter(), time.process_time()
    c_children = resource.getrusage(resource.RUSAGE_CHILDREN)
    c_start -= c_children.ru_utime + c_children.ru_stime
    rows = []
    for size in args.size:
        h = SIZES[size] if size in SIZES else float(size)
        for method in methods:
            n_rhs = args.iterative_rhs if method == "amg-cg" else args.rhs
            if method == "splu":
                mesh = _mesh(h)
                approx = 3 * (mesh.nvertices + mesh.nedges)
                if approx > args.splu_max_dofs:
                    rows.append(
                        {
                            "h_mm": 1e3 * h,
                            "method": method,
                            "error": f"skipped (~{approx} dofs > --splu-max-dofs)",
                        }
                    )
                    continue
            row = _spawn(h, method, n_rhs, args.timeout)
            rows.append(row)
            _record_row(rec, row, args.rhs)
            print(json.dumps(row), file=sys.stderr, flush=True)
    print(format_table(rows, args.rhs))
    total = time.perf_counter() - t_start
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c_start + children.ru_utime + children.ru_stime
    print(
        f"refac/once = {args.rhs} x (factor + 1 solve) / (factor + {args.rhs} solves); "
        f"amg-cg timed on {args.iterative_rhs} RHS; total {total:.0f} s wall, {cpu:.0f} s CPU "
        f"(workers included)"
    )
    rec.add("solvers_total_wall_s", total, "s")
    rec.add("solvers_total_cpu_s", cpu, "s")


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    raise SystemExit(main())
