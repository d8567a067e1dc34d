"""Benchmark of a cold ``rackdyn report`` on the default case, numba compilation excluded and
measured separately, with its peak memory and the size of its folder.

Run ``python benchmarks/bench_report.py`` (about 3-4 minutes on 2 idle cores). In a new
numba cache (``NUMBA_CACHE_DIR``, a temporary folder: what a new installation has):

1. ``rackdyn compile``: the compile time of the kernels, their build ahead of time (into the
   new result cache) included (``compile_wall_s``, ``..._cpu_s``);
2. ``rackdyn report --out DIR`` with those kernels and a result cache empty but for that
   build and what compile's short runs store (``RACKDYN_CACHE_DIR``: the FE curve and the
   stability limits are computed; ``RACKDYN_AHEAD_OF_TIME=0`` in the environment leaves the
   build unused, the notes say which): the cold
   report without compilation (``report_cold_wall_s``, target < 60 s on 2 idle cores, and
   ``report_cold_cpu_s``: user + system of the command and its worker processes); its peak
   memory, sampled every 0.1 s over the process tree (``report_peak_rss_tree_GiB``: the sum
   of the resident sets of the command and its workers at the worst moment; needs psutil)
   and the largest single process (``report_peak_rss_process_GiB``, ``ru_maxrss``); the
   folder's size (``report_folder_MB``, target < 30 MB); and the wall time of each of the
   report's stages (``stage_<name>_wall_s``, from the ``[  t s] stage`` lines it prints: from
   one stage's start to the next's), where the time goes, and the CPU time of the process
   tree in each (``stage_<name>_cpu_s``, sampled every 0.1 s with psutil): a stage's CPU
   over its wall time is the cores it kept busy, so the stages that leave a core idle show.

``--before EXE --pairs N``: then N pairs of cold reports, alternately with this installation
and another one's ``rackdyn`` (e.g. of the previous commit in its own venv), each from its own
compiled caches, so that a change is measured against the code before it in the same run.

The command runs in the user's environment (both cores, no thread pinning). The load average
at the start and end goes into the result file (benchmarks/results.py): on a shared machine
the wall time grows with the other jobs, the CPU time much less.
"""

import os
import sys

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import argparse  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPORT_TARGET_S = 60.0
"""A cold report on 2 idle cores, compilation excluded [s]."""

FOLDER_TARGET_MB = 30.0


def command() -> list[str]:
    exe = shutil.which("rackdyn")
    return [exe] if exe else [sys.executable, "-m", "rackdyn.app.cli"]


def _tree_rss(proc) -> float:
    """Resident set [bytes] of a psutil process and its descendants (0 for any gone)."""
    import psutil

    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return float(total)


def _tree_cpu(proc) -> float:
    """CPU time [s] (user + system) of a psutil process, its reaped children and its live
    descendants (a descendant that has exited but is not yet reaped is missing for a moment)."""
    import psutil

    t = proc.cpu_times()
    total = t.user + t.system + t.children_user + t.children_system
    for p in proc.children(recursive=True):
        try:
            c = p.cpu_times()
            total += c.user + c.system
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return float(total)


def timed(args: list[str], env: dict, exe: list[str] | None = None) -> dict:
    """Run a command; wall [s], CPU [s] (children's user + system), the largest single
    process's peak RSS [bytes] (ru_maxrss of the children), the sampled peak of the tree, and
    (with psutil) ``samples``: (time [s] from the start, the tree's CPU [s]) every 0.1 s and
    ``lines``: (time [s] from the start, line) of each line the command printed. ``exe``:
    the command (default :func:`command`, this installation's ``rackdyn``)."""
    import threading

    try:
        import psutil
    except ImportError:
        psutil = None
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    child = subprocess.Popen((exe or command()) + args, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lines: list[tuple[float, str]] = []
    err: list[str] = []

    def read(stream, into, stamped):
        for line in stream:
            into.append((time.perf_counter() - t0, line) if stamped else line)

    readers = [threading.Thread(target=read, args=(child.stdout, lines, True)),
               threading.Thread(target=read, args=(child.stderr, err, False))]
    for r in readers:
        r.start()
    peak, samples = 0.0, []
    if psutil is not None:
        proc = psutil.Process(child.pid)
        while child.poll() is None:
            try:
                peak = max(peak, _tree_rss(proc))
                samples.append((time.perf_counter() - t0, _tree_cpu(proc)))
            except psutil.NoSuchProcess:  # it ended between poll() and the sample
                break
            time.sleep(0.1)
    child.wait()
    for r in readers:
        r.join()
    wall = time.perf_counter() - t0
    if child.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({child.returncode}): "
                           f"{''.join(err)[-2000:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    samples.append((wall, cpu))  # the end: every process reaped
    return {"wall": wall, "cpu": cpu, "maxrss": after.ru_maxrss * 1024.0, "tree_peak": peak,
            "stdout": "".join(line for _, line in lines), "lines": lines, "samples": samples}


def _stage_key(name: str) -> str:
    """A printed stage's name as a key: lower case, words joined by ``_`` (``stiffness_fe``;
    ``report written: PATH`` as ``report_written``)."""
    import re

    return "_".join(re.findall(r"[a-z0-9]+", name.lower().split(":")[0] if
                               name.startswith("report written") else name.lower()))


STAGE_LINE = r"^\[\s*([0-9.]+) s\] (.+)$"
"""A stage line the report prints: its own elapsed time [s] and the stage's name."""


def _per_stage(marks, amount) -> dict[str, float]:
    """{stage key: sum of ``amount(t, t_next)``} from each stage mark (time, name) to the
    next one's (keys as :func:`_stage_key`; a stage printed twice adds up)."""
    out: dict[str, float] = {}
    for (t, name), (t_next, _) in zip(marks, marks[1:], strict=False):
        key = _stage_key(name)
        out[key] = out.get(key, 0.0) + amount(t, t_next)
    return out


def stage_times(stdout: str) -> dict[str, float]:
    """Wall time [s] of each stage the report printed (``[   12.3 s] stiffness: fe``): from
    its line to the next one's; keys as :func:`_stage_key`."""
    import re

    marks = [(float(m.group(1)), m.group(2)) for m in
             re.finditer(STAGE_LINE, stdout, flags=re.MULTILINE)]
    return _per_stage(marks, lambda t, t_next: t_next - t)


def stage_cpu(lines, samples) -> dict[str, float]:
    """CPU time [s] of the process tree in each stage: the tree's CPU (``samples``: (time,
    CPU), linearly interpolated) from the time a stage's line arrived to the next stage
    line's (``lines``: (time, line) as :func:`timed` returns them); keys as
    :func:`_stage_key`. Over the stage's wall time it is the cores the stage kept busy."""
    import re

    import numpy as np

    marks = [(t, m.group(2)) for t, line in lines
             if (m := re.match(STAGE_LINE, line.rstrip("\n")))]
    ts, cs = np.array([s[0] for s in samples]), np.array([s[1] for s in samples])
    return _per_stage(marks, lambda t, t_next: float(np.interp(t_next, ts, cs)
                                                     - np.interp(t, ts, cs)))


def folder_size(path: Path) -> float:
    return float(sum(p.stat().st_size for p in path.rglob("*") if p.is_file()))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", metavar="DIR", help="copy the cold report's folder here "
                        "(for docs/publish.py --report DIR)")
    parser.add_argument("--before-just-in-time", type=int, default=0, metavar="N",
                        help="then N pairs of cold reports, alternately with the kernels "
                        "built ahead of time loaded and not (RACKDYN_AHEAD_OF_TIME=0), each "
                        "from the same result cache as the first")
    parser.add_argument("--before", metavar="EXE", default=None,
                        help="then N pairs (--pairs) of cold reports, alternately with this "
                        "installation and another one's rackdyn executable (e.g. of the "
                        "previous commit in its own venv), each compiled into its own new "
                        "caches first")
    parser.add_argument("--pairs", type=int, default=2, metavar="N",
                        help="pairs of --before (default 2)")
    args = parser.parse_args(argv)
    if args.before and args.before_just_in_time:
        parser.error("--before and --before-just-in-time: one of them")
    if args.before_just_in_time and os.environ.get("RACKDYN_AHEAD_OF_TIME") == "0":
        parser.error("--before-just-in-time with RACKDYN_AHEAD_OF_TIME=0: nothing to compare")
    from results import Recorder

    aot = os.environ.get("RACKDYN_AHEAD_OF_TIME", "")
    rec = Recorder("bench_report", notes="new NUMBA_CACHE_DIR; rackdyn compile (its kernels "
                                         "built ahead of time in the new RACKDYN_CACHE_DIR), "
                                         "then rackdyn report with that cache, empty but for "
                                         "the build and what compile's runs store; "
                                         f"RACKDYN_AHEAD_OF_TIME={aot!r} (0: the build not "
                                         "loaded)")
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "numba"),
               "RACKDYN_CACHE_DIR": os.path.join(tmp, "cache")}
        comp = timed(["compile"], env)
        rec.add("compile_wall_s", comp["wall"], "s")
        rec.add("compile_cpu_s", comp["cpu"], "s")
        print(f"rackdyn compile (new numba cache): {comp['wall']:.1f} s wall, "
              f"{comp['cpu']:.1f} s CPU")
        snapshot = Path(tmp) / "cache0"  # the result cache as compile left it
        shutil.copytree(env["RACKDYN_CACHE_DIR"], snapshot)
        out = Path(tmp) / "report"
        rep = timed(["report", "--out", str(out)], env)
        size = folder_size(out)
        if args.keep:
            shutil.copytree(out, args.keep, dirs_exist_ok=True)
        rec.add("report_cold_wall_s", rep["wall"], "s", f"< {REPORT_TARGET_S:g}")
        rec.add("report_cold_cpu_s", rep["cpu"], "s")
        rec.add("report_peak_rss_process_GiB", rep["maxrss"] / 2**30, "GiB")
        if rep["tree_peak"]:
            rec.add("report_peak_rss_tree_GiB", rep["tree_peak"] / 2**30, "GiB")
        rec.add("report_folder_MB", size / 1e6, "MB", f"< {FOLDER_TARGET_MB:g}")
        for name, seconds in stage_times(rep["stdout"]).items():
            rec.add(f"stage_{name}_wall_s", seconds, "s")
        if len(rep["samples"]) > 1:
            for name, seconds in stage_cpu(rep["lines"], rep["samples"]).items():
                rec.add(f"stage_{name}_cpu_s", seconds, "s")
        print(f"rackdyn report, cold (result cache empty, kernels compiled): "
              f"{rep['wall']:.1f} s wall, {rep['cpu']:.1f} s CPU; peak RSS "
              f"{rep['maxrss'] / 2**30:.2f} GiB (largest process), "
              f"{rep['tree_peak'] / 2**30:.2f} GiB (process tree, sampled); folder "
              f"{size / 1e6:.1f} MB")
        if args.before_just_in_time:
            alternate(args.before_just_in_time, env, snapshot, Path(tmp), rec)
        if args.before:
            against_before(args.pairs, env, snapshot, Path(tmp), rec, [args.before])
    rec.write()


def _record_pairs(rec, runs: dict[str, list[dict]], suffix: str, ratio_key: str) -> float:
    """Record the least wall and CPU time of each of the two ``runs`` modes
    (``alternate_<mode><suffix>_wall_s``, ``..._cpu_s``) and the median over the pairs of the
    first mode's CPU time over the second's (``ratio_key``), which it returns."""
    for mode, got in runs.items():
        rec.add(f"alternate_{mode}{suffix}_wall_s", min(g["wall"] for g in got), "s")
        rec.add(f"alternate_{mode}{suffix}_cpu_s", min(g["cpu"] for g in got), "s")
    first, second = runs.values()
    ratio = statistics.median(a["cpu"] / b["cpu"] for a, b in zip(first, second, strict=True))
    rec.add(ratio_key, ratio, "-")
    return ratio


def against_before(pairs: int, env: dict, snapshot: Path, tmp: Path, rec,
                   before: list[str]) -> None:
    """``pairs`` pairs of cold reports of this installation and of the ``before`` command in
    turn, each from a copy of its own compiled caches (``snapshot``: this one's, as compile
    left it; the other's made here by its ``compile`` in new caches): the least wall and CPU
    time of each, and the median over the pairs of this one's CPU time over the other's."""
    b_env = {**env, "NUMBA_CACHE_DIR": str(tmp / "numba_before"),
             "RACKDYN_CACHE_DIR": str(tmp / "cache_before")}
    comp = timed(["compile"], b_env, before)
    rec.add("before_compile_wall_s", comp["wall"], "s")
    b_snapshot = tmp / "cache_before0"
    shutil.copytree(b_env["RACKDYN_CACHE_DIR"], b_snapshot)
    runs: dict[str, list[dict]] = {"this": [], "before": []}
    for i in range(pairs):
        for mode in (("this", "before") if i % 2 == 0 else ("before", "this")):
            cache = tmp / f"cache_{mode}_{i}"
            shutil.copytree(snapshot if mode == "this" else b_snapshot, cache)
            run_env = {**(env if mode == "this" else b_env), "RACKDYN_CACHE_DIR": str(cache)}
            got = timed(["report", "--out", str(tmp / f"report_{mode}_{i}")], run_env,
                        None if mode == "this" else before)
            runs[mode].append(got)
            print(f"  pair {i + 1}, {mode}: {got['wall']:.1f} s wall, {got['cpu']:.1f} s CPU")
    ratio = _record_pairs(rec, runs, "_report",
                          "alternate_report_cpu_ratio_this_over_before_median")
    print(f"cold report, CPU of this installation over the one before, median of {pairs} "
          f"pairs: {ratio:.3f}")


def alternate(pairs: int, env: dict, snapshot: Path, tmp: Path, rec) -> None:
    """``pairs`` pairs of cold reports, with the build loaded and without, in turn (each from
    a copy of ``snapshot``): the least wall and CPU time of each, and the median over the
    pairs of the CPU time with the build over the time without."""
    runs: dict[str, list[dict]] = {"with_build": [], "without_build": []}
    for i in range(pairs):
        for mode in runs:
            cache = tmp / f"cache_{mode}_{i}"
            shutil.copytree(snapshot, cache)
            run_env = {**env, "RACKDYN_CACHE_DIR": str(cache)}
            if mode == "without_build":
                run_env["RACKDYN_AHEAD_OF_TIME"] = "0"
            got = timed(["report", "--out", str(tmp / f"report_{mode}_{i}")], run_env)
            runs[mode].append(got)
            print(f"  pair {i + 1}, {mode.replace('_', ' ')}: {got['wall']:.1f} s wall, "
                  f"{got['cpu']:.1f} s CPU")
    ratio = _record_pairs(rec, runs, "", "alternate_cpu_ratio_with_over_without_build_median")
    print(f"cold report, CPU with the build over without, median of {pairs} pairs: "
          f"{ratio:.3f}")


if __name__ == "__main__":
    main()
