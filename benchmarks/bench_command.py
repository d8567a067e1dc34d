"""Benchmark of ``rackdyn simulate`` as a user runs it: its fixed cost and its cost per
simulated second on each track model, from outside (new processes).

Run ``python benchmarks/bench_command.py`` (about 2-3 minutes on 2 idle cores; options
``--repeats N`` runs of each duration, default 3; ``--fixed-runs N`` runs of the fixed cost,
default 7; ``--before EXE`` another installation's ``rackdyn`` executable, e.g. of a
checkout of the previous commit in its own venv, measured in the same run, alternately with
this one: its figures are recorded with the prefix ``before_``; ``--before-just-in-time``
the same with this installation's kernels compiled ahead of time turned off,
``RACKDYN_AHEAD_OF_TIME=0``). Every figure is measured in
a new process of the installed command, in the user's environment (all cores, the
installation's numba cache and result cache as they are: warm after one run or ``rackdyn
compile``), and the least of the runs is kept (the load of a shared machine only adds time);
the wall time and the CPU time (user + system of the child, ``resource.getrusage``) are both
recorded, and the load average at the start and end of the run goes into the result file
(benchmarks/results.py).

Figures:

* ``fixed_wall_s`` / ``fixed_cpu_s``: ``rackdyn simulate --duration 0.1`` on the lumped
  track at dt = 1e-4 s (the dynamics benchmark's case, bench_dynamics.PINNED_CASE_TOML),
  warm (one run first): imports, case, analytical stiffness and its fit, statics, stability
  check, 0.6 s simulated, both output files. Target: under 1 s.
* ``fixed_default_wall_s`` / ``..._cpu_s``: the same on the default case (the flexible track
  at its default step). Target: under 1 s.
* ``lumped_wall_s_per_simulated_s`` / ``..._cpu_...``: the slope between ``--duration 5``
  and ``--duration 40`` (run alternately, up then down, ``--repeats`` times each; least
  time per duration) on the lumped track at dt = 1e-4 s. Target 0.01 s/s (100x real time).
* ``lumped_default_...``: the same on the default case switched to the lumped track
  (``[track] model = "lumped"`` only): its own step, ``[operation] lumped_time_step_s``
  (1.6e-4 s, recording every step; held to the 1e-4 s loop by tests/test_lumped_step.py).
  An installation from before the lumped track had its own step runs it at the flexible
  track's 6e-5 s: the figure a user of the lumped track sees, before and after (a "before"
  installation whose ``rackdyn case`` prints ``lumped_time_step_s`` reads the same files).

The notes of the result file say whether the measured installation has its modules' bytecode
(``rackdyn compile`` writes it; with ``PYTHONDONTWRITEBYTECODE`` set, imports do not, and an
editable install then compiles its modules from source in every command), and whether it has
its kernels compiled ahead of time (``rackdyn compile`` builds them too).
* ``flexible_wall_s_per_simulated_s`` / ``..._cpu_...``: the same on the flexible track at
  dt = 6e-5 s (bench_dynamics.FLEXIBLE_CASE_TOML). Target 0.05 s/s (20x real time).
* ``..._peak_rss_40s_MiB``: the largest peak resident memory of the 40 s runs of each of
  the three (``ru_maxrss`` of the child).
* ``..._cpu_s_per_simulated_s_paired_median``: the median over the repeats of each repeat's
  own slope (its 5 s and 40 s runs, :func:`paired_slopes`), robust to a machine whose speed
  drifts between repeats; with ``--before``, ``..._cpu_ratio_to_before_paired_median``: the
  median over the repeats of this installation's paired slope over the other's.
"""

import os
import sys

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import argparse  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

from bench_dynamics import FLEXIBLE_CASE_TOML as FLEXIBLE_TOML  # noqa: E402
from bench_dynamics import PINNED_CASE_TOML as LUMPED_TOML  # noqa: E402

from rackdyn.app.kernels import AHEAD_OF_TIME_ENV  # noqa: E402

#: The default case on the lumped track, at the lumped track's own step.
LUMPED_DEFAULT_TOML = """\
[track]
model = "lumped"
"""


DURATIONS = (5.0, 40.0)
"""--duration values [s] of the slope (a 5 s and a 40 s run)."""


def command() -> list[str]:
    """The installed ``rackdyn`` command (else ``python -m rackdyn.app.cli``)."""
    exe = shutil.which("rackdyn")
    return [exe] if exe else [sys.executable, "-m", "rackdyn.app.cli"]


def before_text(text: str) -> str:
    """A case file for an installation from before the lumped track had its own step: one
    ``time_step_s`` for both models."""
    return text.replace("lumped_time_step_s", "time_step_s")


def knows_lumped_step(cmd: list[str]) -> bool:
    """Whether the installation of ``cmd`` has ``[operation] lumped_time_step_s`` (its
    ``rackdyn case`` prints it): then the "before" executable reads the same case files."""
    proc = subprocess.run(cmd + ["case"], capture_output=True, text=True, check=True)
    return "lumped_time_step_s" in proc.stdout


def bytecode_note() -> str:
    """Whether the measured installation has its modules' bytecode (``rackdyn compile``
    writes it; imports do not where ``PYTHONDONTWRITEBYTECODE`` is set, and every command
    then compiles the package's modules from source, docs/performance.md)."""
    import importlib.util

    origin = importlib.util.find_spec("rackdyn.app.cli").origin
    has = os.path.exists(importlib.util.cache_from_source(origin))
    return (f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}; "
            f"bytecode of rackdyn.app.cli {'present' if has else 'absent'}")


def ahead_of_time_note() -> str:
    """Whether the measured installation has its kernels compiled ahead of time (``rackdyn
    compile`` builds them; rackdyn.app.kernels)."""
    from rackdyn.app.kernels import ahead_of_time_folder

    folder = ahead_of_time_folder()
    built = (folder / "index.pickle").is_file()
    return f"kernels compiled ahead of time {'present' if built else 'absent'} ({folder})"


def run_once(args: list[str], cmd: list[str] | None = None,
             peaks: list | None = None) -> tuple[float, float]:
    """(wall [s], CPU [s]: user + system of the finished child) of one command (``cmd``:
    the executable, default :func:`command`); its peak resident memory [MiB] (``ru_maxrss``
    of that child, ``os.wait4``) is appended to ``peaks`` if given."""
    t0 = time.perf_counter()
    proc = subprocess.Popen((cmd or command()) + args, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, proc.args, stderr=err)
    if peaks is not None:
        peaks.append(usage.ru_maxrss / 1024.0)  # Linux: KiB
    return wall, usage.ru_utime + usage.ru_stime


def simulate_args(case, duration: float, out: str, j: int = 0) -> list[str]:
    """Arguments of one run; ``case``: a path, None (the default case) or a list of paths,
    one per executable (``j``: which)."""
    args = ["simulate", "--duration", f"{duration:g}", "--out", out]
    if isinstance(case, (list, tuple)):
        case = case[j]
    return args + (["--case", case] if case else [])


def fixed_cost(case: str | None, runs: int, tmp: str, cmds) -> list[tuple[float, float]]:
    """Least (wall, CPU) [s] of ``rackdyn simulate --duration 0.1`` over ``runs`` warm runs,
    for each executable of ``cmds`` (alternately, one run of each in turn)."""
    out = os.path.join(tmp, "fixed")
    for j, cmd in enumerate(cmds):
        run_once(simulate_args(case, 0.1, out, j), cmd)  # warm: kernels and result cache
    times = [[] for _ in cmds]
    for _ in range(runs):
        for j, cmd in enumerate(cmds):
            times[j].append(run_once(simulate_args(case, 0.1, out, j), cmd))
    return [(min(t[0] for t in ts), min(t[1] for t in ts)) for ts in times]


def paired_slopes(runs: list[tuple[float, float, float]]) -> list[tuple[float, float]]:
    """(wall, CPU) slopes [s/s] of each repeat: ``runs`` (duration [s], wall [s], CPU [s]) of
    one executable in run order, each repeat one run of each of :data:`DURATIONS` (either
    order); the slope of a repeat is that of its own two runs, made minutes apart at most.

    Why beside the least times: on a machine whose speed drifts (this virtual machine's step
    time changed 2.4x within minutes, docs/performance.md), the least 5 s and the least 40 s
    run can come from different states of the machine; a repeat's two runs share one.
    """
    lo, hi = DURATIONS
    if len(runs) % 2:
        raise ValueError(f"{len(runs)} runs; allowed: whole repeats of {DURATIONS}")
    out = []
    for k in range(0, len(runs), 2):
        pair = {d: (w, c) for d, w, c in runs[k:k + 2]}
        if set(pair) != {lo, hi}:
            raise ValueError(f"runs {k} and {k + 1} are of {sorted(pair)} s; allowed: one of "
                             f"each of {DURATIONS}")
        out.append(((pair[hi][0] - pair[lo][0]) / (hi - lo),
                    (pair[hi][1] - pair[lo][1]) / (hi - lo)))
    return out


def slope(case: str, repeats: int, tmp: str, cmds) -> list[dict]:
    """Least time per duration of :data:`DURATIONS`, run alternately (durations up then
    down, and the executables of ``cmds`` in turn); the slope [s/s] of each executable, and
    the median of its repeats' own slopes (:func:`paired_slopes`)."""
    best = [{} for _ in cmds]
    rows = [[] for _ in cmds]
    peaks = [[] for _ in cmds]  # of the longest runs
    for j, cmd in enumerate(cmds):
        run_once(simulate_args(case, 0.1, os.path.join(tmp, "warm"), j), cmd)
    for r in range(repeats):
        for d in DURATIONS if r % 2 == 0 else DURATIONS[::-1]:
            for j, cmd in enumerate(cmds):
                wall, cpu = run_once(simulate_args(case, d, os.path.join(tmp, f"{d:g}"), j), cmd,
                                     peaks[j] if d == max(DURATIONS) else None)
                rows[j].append((d, round(wall, 3), round(cpu, 3)))
                lo_w, lo_c = best[j].get(d, (math.inf, math.inf))
                best[j][d] = (min(lo_w, wall), min(lo_c, cpu))
    lo, hi = DURATIONS
    return [{"wall": (b[hi][0] - b[lo][0]) / (hi - lo), "cpu": (b[hi][1] - b[lo][1]) / (hi - lo),
             "paired": paired_slopes(rw), "runs": rw, "peak_mib": max(pk)}
            for b, rw, pk in zip(best, rows, peaks, strict=True)]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of each duration")
    parser.add_argument("--fixed-runs", type=int, default=7, help="runs of the fixed cost")
    parser.add_argument("--before", default=None,
                        help="another installation's rackdyn executable, measured alternately")
    parser.add_argument("--before-just-in-time", action="store_true",
                        help="as --before: this installation with its kernels compiled ahead "
                        "of time turned off (RACKDYN_AHEAD_OF_TIME=0)")
    parser.add_argument("--only", default=None, help="comma-separated figures to measure "
                        "(fixed, fixed_default, lumped, lumped_default, flexible); default all")
    args = parser.parse_args(argv)
    from results import Recorder

    rec = Recorder("bench_command", notes=f"arguments: {vars(args)}; least of the runs; "
                                          "CPU = user + system of the child; "
                                          f"{bytecode_note()}; {ahead_of_time_note()}")
    if args.before and args.before_just_in_time:
        parser.error("--before and --before-just-in-time: one of them")
    if args.before_just_in_time:  # the "before": this installation, just in time
        cmds = [command(), ["env", f"{AHEAD_OF_TIME_ENV}=0"] + command()]
    else:
        cmds = [command()] + ([[args.before]] if args.before else [])
    # a "before" executable that already has the lumped track's own step reads the same files
    convert = len(cmds) == 2 and not knows_lumped_step(cmds[-1])
    tags = ["", "before_"][:len(cmds)]
    with tempfile.TemporaryDirectory() as tmp:
        only = set(args.only.split(",")) if args.only else None
        cases = {}
        for name, text in (("lumped", LUMPED_TOML), ("lumped_default", LUMPED_DEFAULT_TOML),
                           ("flexible", FLEXIBLE_TOML)):
            cases[name] = []
            for j in range(len(cmds)):  # the "before" executable: its own file format
                path = os.path.join(tmp, f"{name}_{j}.toml")
                with open(path, "w", encoding="utf-8") as fh:
                    fh.write(before_text(text) if j and convert else text)
                cases[name].append(path)
        for case, key, label in ((cases["lumped"], "fixed", "lumped, dt = 1e-4 s"),
                                 (None, "fixed_default", "the default case")):
            if only is not None and key not in only:
                continue
            for tag, (wall, cpu) in zip(tags, fixed_cost(case, args.fixed_runs, tmp, cmds),
                                        strict=True):
                rec.add(f"{tag}{key}_wall_s", wall, "s", "< 1")
                rec.add(f"{tag}{key}_cpu_s", cpu, "s")
                print(f"{tag}rackdyn simulate --duration 0.1 ({label}, warm), least of "
                      f"{args.fixed_runs}: {wall:.3f} s wall, {cpu:.3f} s CPU")
        for name, target in (("lumped", "<= 0.01 (100x real time)"),
                             ("lumped_default", "<= 0.01 (100x real time)"),
                             ("flexible", "<= 0.05 (20x real time)")):
            if only is not None and name not in only:
                continue
            got_all = slope(cases[name], args.repeats, tmp, cmds)
            for tag, got in zip(tags, got_all, strict=True):
                paired_cpu = float(statistics.median(c for _, c in got["paired"]))
                rec.add(f"{tag}{name}_wall_s_per_simulated_s", got["wall"], "s/s", target)
                rec.add(f"{tag}{name}_cpu_s_per_simulated_s", got["cpu"], "s/s")
                rec.add(f"{tag}{name}_cpu_s_per_simulated_s_paired_median", paired_cpu, "s/s")
                rec.add(f"{tag}{name}_peak_rss_40s_MiB", got["peak_mib"], "MiB")
                print(f"{tag}{name}: {got['wall']:.4f} s wall, {got['cpu']:.4f} s CPU per "
                      f"simulated second (--duration 5 and 40, least of {args.repeats}; the "
                      f"median of the repeats' own slopes {paired_cpu:.4f} s CPU); peak "
                      f"memory of the 40 s runs {got['peak_mib']:.0f} MiB; runs "
                      f"(duration, wall, CPU): {got['runs']}")
            if len(got_all) == 2:  # after against before, repeat by repeat
                ratio = float(statistics.median([a[1] / b[1] for a, b in zip(
                    got_all[0]["paired"], got_all[1]["paired"], strict=True)]))
                rec.add(f"{name}_cpu_ratio_to_before_paired_median", ratio, "-")
                print(f"{name}: CPU per simulated second against before, the median of the "
                      f"repeats' ratios: {ratio:.3f}")
    rec.write()


if __name__ == "__main__":
    main()
