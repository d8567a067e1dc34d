"""The ``rackdyn`` command line: a thin shell over the Python API (:mod:`rackdyn`).

Every subcommand reads one case (``--case FILE``, default: the embedded study case). Bad input
(a malformed case, an unknown option, an impossible geometry) prints one plain message and
exits with status 2, never a traceback. Output files are written through a temporary file and
a rename, so an interrupted run leaves no half-written file.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
import warnings
from collections.abc import Sequence

import rackdyn
from rackdyn import load_case
from rackdyn.fem.methods import METHODS
from rackdyn.meshes.case import CaseError

__all__ = ["main", "build_parser"]

EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """A command-line value that cannot be used (exit status 2)."""


def _add_case(p: argparse.ArgumentParser) -> None:
    p.add_argument("--case", metavar="FILE", help="case file (TOML); default: the study case")


def _add_max_memory(p: argparse.ArgumentParser) -> None:
    from .limits import positive_gib

    p.add_argument("--max-memory", type=positive_gib, metavar="GIB",
                   help="refuse a request estimated to need more memory than this, in GiB "
                        "(default: this machine's memory)")


def _key_type(section: str, key: str):
    """argparse type of an option that sets a case key: its range and unit (SCHEMA)."""
    from .limits import option_value

    return lambda text: option_value(text, section, key)


def _add_sweep_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``sweep`` and ``report``."""
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    p.add_argument("--grades", type=_key_type("operation", "grade_sweep_permille"), nargs="+",
                   metavar="PERMILLE", help="grade sweep values (default: the case's)")
    p.add_argument("--speeds", type=_key_type("operation", "speed_sweep_kmh"), nargs="+",
                   metavar="KMH", help="speed sweep values (default: the case's)")
    p.add_argument("--duration", type=_key_type("operation", "duration_s"), metavar="S",
                   help="simulated time per run (default: the case's)")
    p.add_argument("--workers", type=_positive_count, metavar="N",
                   help="processes (default: all cores)")
    p.add_argument("--fresh", action="store_true",
                   help="discard results in --out made from other inputs (default: refuse "
                        "them; results of the same inputs are resumed)")
    p.add_argument("--full-histories", action="store_true",
                   help="write every channel's time histories (sweep: of every operating "
                        "point; report: of its reference points, which otherwise keep only "
                        "the mesh force its figures read); about 40 MB per point of 20 s")
    _add_max_memory(p)


def _sweep_values(args) -> tuple[list[float] | None, list[float] | None]:
    """Sweep grades (tan theta) and speeds (m/s) from the command line, or None."""
    grades = None if args.grades is None else [g * 1e-3 for g in args.grades]
    speeds = None if args.speeds is None else [v / 3.6 for v in args.speeds]
    return grades, speeds


def _whole_number(minimum: int):
    """argparse type: a whole number >= ``minimum``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be at least {minimum}")
        return value
    return parse


_positive_int = _whole_number(2)
_positive_count = _whole_number(1)


# --------------------------------------------------------------------------- subcommands


def cmd_case(args) -> int:
    from rackdyn.meshes.case import default_case_text, write_case

    from . import limits

    if args.write:
        limits.check_output(args.write, "--write")
    case = load_case(args.case)
    if args.write:
        write_case(None if args.case is None else case, args.write)
        print(f"case written to {args.write}")
    else:
        sys.stdout.write(default_case_text() if args.case is None else
                         _dump(case))
    return 0


def _dump(case) -> str:
    from rackdyn.meshes.case import dumps_toml

    return dumps_toml(case.to_toml_dict())


def cmd_geometry(args) -> int:
    from rackdyn.meshes.geometry import geometry_summary

    print(geometry_summary(rackdyn.geometry(load_case(args.case))))
    return 0


def cmd_stiffness(args) -> int:
    from . import limits

    limits.check_output(args.out)
    case = load_case(args.case)
    size = None if args.size is None else args.size * 1e-3
    if size is not None and args.method != "fe":
        raise UsageError("--size applies to --method fe only")
    limits.check_stiffness_request(case, args.method, args.span, args.positions, size,
                                   args.max_memory, out=args.out)
    curve = rackdyn.stiffness_curve(case, args.method, args.span, args.positions, size=size,
                                    max_memory=args.max_memory)
    curve.write_csv(args.out)
    k = curve.mesh_stiffness
    print(f"{args.method}: {len(k)} positions, mean mesh stiffness {k.mean() / 1e6:.1f} N/um, "
          f"min {k.min() / 1e6:.1f}, max {k.max() / 1e6:.1f} N/um -> {args.out}")
    return 0


def cmd_table(args) -> int:
    from rackdyn.rom.stiffness.table_files import write_tables

    from . import limits

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    size = None if args.size is None else args.size * 1e-3
    limits.check_stiffness_request(case, args.method, "bay", args.positions, size,
                                   args.max_memory, out=args.out)
    curve = rackdyn.stiffness_curve(case, args.method, "bay", args.positions, size=size,
                                    max_memory=args.max_memory)
    series = rackdyn.fit_series(curve, case, n_terms=args.terms)
    extra = {"span": "bay", "positions": len(curve.position)}
    if args.method == "fe":
        extra["mesh_size_m"] = size if size is not None else case.stiffness.fe_mesh_size
    paths = write_tables(args.out, case, curve, series, extra)
    print(f"{args.method}: k0 = {series.k0 / 1e6:.1f} N/um, {len(series.frequencies)} terms, "
          f"RMS residual {series.rms_residual_percent:.2f} % of k0 (max "
          f"{series.max_residual_percent:.1f} %)")
    for p in paths:
        print(f"  wrote {p}")
    return 0


def cmd_mesh(args) -> int:
    from rackdyn.meshes.hexcheck import verify_hex_mesh
    from rackdyn.meshes.mesh_io import write_mesh

    from . import limits

    for out in args.out:
        if not out.endswith((".msh", ".vtu")):
            raise UsageError(f"--out {out!r}: the suffix must be .msh or .vtu")
        limits.check_output(out)
    case = load_case(args.case)
    size = None if args.size is None else args.size * 1e-3
    limits.check_mesh_request(case, size, args.max_memory, out=args.out[0],
                              files=len(args.out))
    if args.body == "pinion":
        from rackdyn.meshes.pinion_mesh import build_pinion_mesh

        mesh = build_pinion_mesh(case, size=size, teeth=args.teeth)
    else:
        from rackdyn.meshes.rack_mesh import build_rack_mesh

        mesh = build_rack_mesh(case, size=size, refine_bay=args.refine_bay)
    quality = verify_hex_mesh(mesh)
    outputs = args.out
    for out in outputs:
        write_mesh(mesh, out)
    print(f"{args.body} mesh: {quality.summary()}")
    for out in outputs:
        print(f"  wrote {out}")
    return 0


def cmd_simulate(args) -> int:
    from pathlib import Path

    from rackdyn.meshes.files import deferred_writes
    from rackdyn.rom.dynamics.simulate import write_simulation
    from rackdyn.rom.stiffness.model import stiffness_model

    from . import limits

    limits.check_output(args.out, kind="dir")
    case = _operation_case(load_case(args.case), args)
    grade = case.operation.grade if args.grade is None else args.grade * 1e-3
    speed = case.operation.speed if args.speed is None else args.speed / 3.6
    if args.from_speed is not None:
        speed = args.from_speed / 3.6
    from rackdyn.rom.analysis.stop_limits import check_stop
    from rackdyn.rom.vehicle.drive import check_adhesion

    check_adhesion(case, grade)  # refuse an impossible drive before computing any stiffness
    check_stop(case, grade)  # and a stop beyond what adhesion and the rack allow
    from rackdyn.rom.vehicle.braking import stop_kind

    # The command reads no histories back, but for a stop's line: the histories go to their
    # file as the run goes, no record held (rackdyn.rom.dynamics.simulate); a stop keeps its.
    streamed = stop_kind(case) is None
    limits.check_simulation_request(case, args.stiffness, args.duration, speed,
                                    args.max_memory, out=args.out, streamed=streamed)
    from rackdyn.rom.dynamics.integrator import single_thread_blas

    # One BLAS thread: the Fourier fit's least squares took 2.8 s instead of 0.3 s with
    # threads spinning on a busy 2-core machine (the command's fixed cost).
    with single_thread_blas():
        model = stiffness_model(case, args.stiffness)
        with deferred_writes(args.out):  # both files or neither (a full disk, a failed run)
            result = rackdyn.simulate(
                case, model, grade, speed, duration=args.duration, seed=args.seed,
                progress=True, max_memory=args.max_memory,
                histories_to=Path(args.out) / "histories.parquet" if streamed else None)
            paths = write_simulation(result, args.out)
    meta = result.metadata
    print(f"simulated {meta.get('simulated_time_s', 0):.1f} s at {grade * 1e3:g} permille, "
          f"{speed * 3.6:g} km/h in {meta.get('wall_time_s', 0):.1f} s")
    rows = [(c.name, m, r) for c, m, r in zip(result.channels, *result.statistics, strict=True)
            if c.name.startswith("mesh_force_")]  # the summary's values, without pandas
    for name, mean, rms in rows[:4]:
        print(f"  {name}: mean {mean / 1e3:.2f} kN, RMS {rms / 1e3:.2f} kN")
    _print_stop(case, result, grade, speed)
    for p in paths.values():
        print(f"  wrote {p}")
    return 0


def _operation_case(case, args):
    """The case with the command line's operation (``--mode``, ``--stop``, ``--deceleration``,
    ``--brake-force``, ``--downhill``) in its ``[braking]`` section."""
    if args.mode is None:
        for opt in ("stop", "from_speed", "deceleration", "brake_force"):
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt.replace('_', '-')} applies to --mode stop only")
        if args.downhill:
            raise UsageError("--downhill applies to --mode coast or stop")
        return case
    if args.mode in ("climb", "descent"):
        for opt in ("stop", "from_speed", "deceleration", "brake_force"):
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt.replace('_', '-')} applies to --mode stop only")
        if args.downhill:
            raise UsageError("--downhill applies to --mode coast or stop (--mode descent "
                             "already runs downhill)")
        return case.replace("braking", mode=args.mode, event="none")
    if args.mode == "coast" and any(getattr(args, o) is not None for o in
                                    ("stop", "from_speed", "deceleration", "brake_force")):
        raise UsageError("--stop, --from-speed, --deceleration and --brake-force apply to "
                         "--mode stop only")
    direction = "descent" if args.downhill else case.braking.mode
    if args.mode == "coast":
        return case.replace("braking", mode=direction, event="coast")
    kind = args.stop or "emergency"
    changes = {"mode": direction, "event": f"{kind}_stop"}
    if args.deceleration is not None and args.brake_force is not None:
        raise UsageError("give --deceleration or --brake-force, not both")
    if args.deceleration is not None:
        changes.update(stop_set_by="deceleration",
                       **{f"{kind}_deceleration": args.deceleration})
    if args.brake_force is not None:
        changes.update(stop_set_by="brake_force", **{f"{kind}_brake_force": args.brake_force * 1e3})
    return case.replace("braking", **changes)


def _print_stop(case, result, grade, speed) -> None:
    """Stopping distance and time of a simulated stop against the closed form."""
    from rackdyn.rom.analysis.stops import simulated_stop
    from rackdyn.rom.vehicle.braking import stop_kind, stop_schedule

    if stop_kind(case) is None:
        return
    sim = simulated_stop(result.histories, case.braking.event_time)
    hand = stop_schedule(case, grade, speed)
    print(f"  {stop_kind(case)} stop from {speed * 3.6:g} km/h at {hand.deceleration:.3g} m/s^2: "
          f"stopping distance {sim.distance:.2f} m (v^2/2a with the build-up: "
          f"{hand.stop_distance:.2f} m), time {sim.time:.2f} s ({hand.stop_time:.2f} s)")


def cmd_route(args) -> int:
    from rackdyn.meshes.route import load_route

    from . import limits
    from .route import run_route

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    route = load_route(args.route)
    res = run_route(route, case, args.out, stiffness=args.stiffness, seed=args.seed,
                    progress=True, full_histories=args.full_histories,
                    max_memory=args.max_memory, workers=args.workers)
    run = res.summary[res.summary["simulated"]]
    print(f"route {route.name!r}: {len(res.summary)} sections, {len(run)} run, "
          f"{res.simulated_time:.1f} s simulated in {res.wall_time:.1f} s "
          f"({res.real_time_factor:.1f} times real time)")
    for _, st in res.stops.iterrows():
        print(f"  stop {st['stop']!r} at {st['at_m']:g} m: {st['stop_distance_m']:.2f} m in "
              f"{st['stop_time_s']:.2f} s from {st['speed_kmh']:g} km/h (by hand "
              f"{st['stop_distance_hand_m']:.2f} m, {st['stop_time_hand_s']:.2f} s)")
    for _, ex in res.exits.iterrows():
        print(f"  rack exit at {ex['at_m']:g} m: adhesion {ex['adhesion_required']:.3f} of "
              f"{ex['adhesion_available']:g} needed at {ex['exit_grade_permille']:.0f} permille")
    for p in res.paths.values():
        print(f"  wrote {p}")
    return 0


def cmd_sweep(args) -> int:
    from . import limits

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    grades, speeds = _sweep_values(args)
    limits.check_sweep_request(case, args.methods, grades, speeds, args.duration, args.workers,
                               args.max_memory, out=args.out)
    table = rackdyn.sweep(case, args.out, args.methods, grades, speeds,
                          duration=args.duration, seed=args.seed, workers=args.workers,
                          scheduler=args.scheduler, fresh=args.fresh,
                          max_memory=args.max_memory,
                          keep_histories="all" if args.full_histories else ())
    print(f"sweep: {table[['method', 'grade_permille', 'speed_kmh']].drop_duplicates().shape[0]}"
          f" operating points, {len(table)} rows -> {args.out}/sweep.csv")
    return 0


def cmd_study(args) -> int:
    from . import limits
    from .study import load_study, run_study

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    study = load_study(args.study)
    res = run_study(study, case, args.out, workers=args.workers, scheduler=args.scheduler)
    runs = res.table["run"].nunique()
    print(f"study {study.name} ({study.design}): {runs} runs, {len(res.table)} rows -> "
          f"{args.out}/study.csv")
    if res.sensitivity is not None:
        main = "mu_star" if study.design == "morris" else "ST"
        sel = res.sensitivity[res.sensitivity["index"] == main]
        for output, grp in sel.groupby("output", sort=False):
            order = ", ".join(grp.sort_values("rank").input)
            print(f"  {output}: by {main}: {order}")
        print(f"  indices -> {args.out}/sensitivity.csv")
    return 0


def cmd_report(args) -> int:
    from . import limits
    from .report import FIGURE_VARIABLES

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    grades, speeds = _sweep_values(args)
    limits.check_report_request(case, args.methods, grades, speeds, args.duration,
                                args.workers, args.max_memory, out=args.out,
                                comparison_duration=args.comparison_duration,
                                history_variables=None if args.full_histories
                                else FIGURE_VARIABLES)
    index = rackdyn.build_report(case, args.out, args.methods, grades=grades, speeds=speeds,
                                 duration=args.duration, workers=args.workers, fresh=args.fresh,
                                 max_memory=args.max_memory,
                                 dynamics_studies=args.dynamics_studies,
                                 comparison_duration=args.comparison_duration,
                                 rom_error_duration=args.rom_error_duration,
                                 full_histories=args.full_histories,
                                 rack_systems=True if args.rack_systems else None)
    print(f"report: {index}")
    return 0


def cmd_life(args) -> int:
    from . import limits
    from .life import load_traffic, run_life, traffic_points

    limits.check_output(args.out, kind="dir")
    case = load_case(args.case)
    if args.traffic is not None:
        case = load_traffic(case, args.traffic)
    from rackdyn.rom.strength.life import check_strength

    check_strength(case)  # refuse what the evaluation is not written for, before any work
    from rackdyn.rom.strength.traffic import traffic_weights

    directions = traffic_weights(case.traffic).directions()
    for direction in directions:  # each direction's sweep (the descents: braked, downhill)
        sweep_case, grades = traffic_points(case, args.stiffness, direction)
        limits.check_sweep_request(sweep_case, [args.stiffness], grades, [], args.duration,
                                   args.workers, args.max_memory, out=args.out, life=True)
    res = run_life(case, args.out, args.stiffness, duration=args.duration, seed=args.seed,
                   workers=args.workers, fresh=args.fresh, max_memory=args.max_memory)
    d = res.damage
    t = case.traffic
    ways = {"climb": f"climbing at {t.climbing_speed * 3.6:g} km/h",
            "descent": f"braked descents at {t.descent_speed * 3.6:g} km/h"}
    print(f"life: {len(t.grade)} grades, {' and '.join(ways[w] for w in directions)}, "
          f"{case.traffic.passages_per_day:g} passages a day, "
          f"{case.traffic.operating_days_per_year:g} days a year")
    for _, row in d.iterrows():
        print(f"  {row['part']:13s} {row['criterion']:7s} damage per year "
              f"{row['damage_per_year']:9.3g}  life {row['life_years']:9.3g} years  "
              f"{row['safety_factor']} (design life) {row['safety_factor_design_life']:.3g}")
    g = res.governing
    print(f"  governing: {g['part']} {g['criterion']}, life {g['life_years']:.3g} years")
    print(f"  tables -> {args.out}/damage.csv, stresses.csv, points.csv, factors.csv")
    return 0


def cmd_compile(args) -> int:
    from .kernels import ahead_of_time_folder, compile_bytecode, compile_installation

    t0 = time.perf_counter()
    for folder in compile_bytecode():  # the modules' bytecode, where it is not written
        print(f"  bytecode not written in {folder} (not writable): imports compile it",
              file=sys.stderr)
    if not args.just_in_time:
        print("compiling the kernels ahead of time for this processor ...", flush=True)
    done = compile_installation(lambda text: print(f"compiling {text} ...", flush=True),
                                workers=os.cpu_count() or 1,  # a process per workload
                                ahead_of_time=not args.just_in_time)
    for name, seconds in done.workloads:
        print(f"  {name}: {seconds:.1f} s")
    if done.error is not None:
        print(f"rackdyn compile: warning: {done.error}. The kernels compiled just in time "
              "serve every command; each command's first kernel costs about 0.4 s more. A C "
              "compiler and setuptools are what the ahead-of-time build needs.",
              file=sys.stderr)
    elif done.functions:
        print(f"  {done.functions} kernel functions built in {done.build_seconds:.1f} s -> "
              f"{ahead_of_time_folder()}; the commands load them without numba's compiler")
    print(f"the kernels compiled or loaded in {time.perf_counter() - t0:.1f} s "
          f"({done.processes} processes); later runs load them from the cache")
    return 0


# --------------------------------------------------------------------------- parser

#: The commands that run numba kernels: they load the kernels compiled ahead of time, if
#: ``rackdyn compile`` built them for this installation (rackdyn.app.kernels).
KERNEL_COMMANDS = frozenset({"stiffness", "table", "simulate", "route", "sweep", "study",
                             "report", "life"})




def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rackdyn",
        description="Mesh stiffness and vehicle-track dynamics of rack-and-pinion railways.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("case", help="print the case or write it to a file")
    _add_case(p)
    p.add_argument("--write", metavar="FILE", help="write the case as TOML to FILE")
    p.set_defaults(func=cmd_case)

    p = sub.add_parser("geometry", help="print the geometry summary (radii, contact ratio)")
    _add_case(p)
    p.set_defaults(func=cmd_geometry)

    p = sub.add_parser("stiffness", help="compute a mesh stiffness curve k_m(x) as CSV")
    _add_case(p)
    p.add_argument("--method", required=True, choices=METHODS)
    p.add_argument("--span", default="bay", choices=("bay", "segment"),
                   help="one support bay (default) or the whole rack segment")
    p.add_argument("--positions", type=_positive_int, metavar="N",
                   help="number of rack positions (default: from the case)")
    p.add_argument("--size", type=_key_type("stiffness", "fe_mesh_size_mm"), metavar="MM",
                   help="FE mesh size in mm (method fe)")
    _add_max_memory(p)
    p.add_argument("--out", required=True, metavar="CSV")
    p.set_defaults(func=cmd_stiffness)

    p = sub.add_parser("table", help="write stiffness lookup tables (curve + Fourier series)")
    _add_case(p)
    p.add_argument("--method", required=True, choices=METHODS)
    p.add_argument("--positions", type=_positive_int, metavar="N",
                   help="number of rack positions over the support bay")
    p.add_argument("--terms", type=_positive_int, metavar="N",
                   help="number of Fourier terms (default: the case's residual target)")
    p.add_argument("--size", type=_key_type("stiffness", "fe_mesh_size_mm"), metavar="MM",
                   help="FE mesh size in mm")
    _add_max_memory(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("simulate", help="vehicle-track dynamics at one grade and speed")
    _add_case(p)
    p.add_argument("--grade", type=_key_type("operation", "grade_permille"), metavar="PERMILLE",
                   help="grade in permille (default: the case's)")
    p.add_argument("--speed", type=_key_type("operation", "speed_kmh"), metavar="KMH",
                   help="speed in km/h (default: the case's)")
    p.add_argument("--stiffness", default="analytical", metavar="|".join(METHODS) + "|FILE",
                   help="stiffness method, or a curve CSV as written by `rackdyn stiffness`")
    p.add_argument("--duration", type=_key_type("operation", "duration_s"), metavar="S",
                   help="simulated time in s (default: the case's)")
    p.add_argument("--seed", type=_key_type("operation", "seed"), metavar="N",
                   help="irregularity seed")
    p.add_argument("--mode", choices=("climb", "descent", "coast", "stop"),
                   help="operation (default: the case's [braking]): climb or descent at a "
                        "constant speed, coasting or a stop from it (docs/guide/descent.md)")
    p.add_argument("--downhill", action="store_true",
                   help="coast or stop from a descent (default: the case's [braking] mode)")
    p.add_argument("--stop", choices=("service", "emergency"),
                   help="the stop of --mode stop (default: emergency)")
    p.add_argument("--from-speed", type=_key_type("operation", "speed_kmh"), metavar="KMH",
                   help="speed the stop starts from in km/h (default: --speed, else the "
                        "case's)")
    p.add_argument("--deceleration", type=_key_type("braking",
                                                    "emergency_deceleration_m_per_s2"),
                   metavar="M_PER_S2", help="the stop's full deceleration in m/s^2")
    p.add_argument("--brake-force", type=_key_type("braking", "emergency_brake_force_kN"),
                   metavar="KN", help="the stop's total brake force in kN (the deceleration "
                   "follows from the grade)")
    _add_max_memory(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("route", help="run the vehicle along a line, section after section "
                       "(continued runs, descent, stops; curves and vertical curves "
                       "quasi-static)")
    _add_case(p)
    p.add_argument("route", metavar="ROUTE.toml", help="route file (TOML, or a CSV of sections)")
    p.add_argument("--stiffness", default="analytical", metavar="|".join(METHODS) + "|FILE",
                   help="stiffness method, or a curve CSV as written by `rackdyn stiffness`")
    p.add_argument("--seed", type=_key_type("operation", "seed"), metavar="N",
                   help="irregularity seed of the first section (a chain of continued "
                        "sections starting at section k: N + k - 1)")
    p.add_argument("--full-histories", action="store_true",
                   help="also write every section's full-rate histories (sections/NN/)")
    p.add_argument("--workers", type=_positive_count, default=2, metavar="N",
                   help="processes for the independent chains of sections (default 2)")
    _add_max_memory(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_route)

    p = sub.add_parser("sweep", help="grade and speed sweeps for each stiffness method")
    _add_case(p)
    _add_sweep_options(p)
    p.add_argument("--seed", type=_key_type("operation", "seed"), metavar="N")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the simulations on this Dask cluster")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("study", help="design study or sensitivity analysis over case keys")
    _add_case(p)
    p.add_argument("study", metavar="STUDY.toml",
                   help="study file: inputs (values or ranges), design, outputs")
    p.add_argument("--workers", type=int, metavar="N",
                   help="processes (default: all cores if the outputs need the dynamics)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the study's runs on this Dask cluster")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("report", help="the whole comparison report (HTML, PNG, CSV)")
    _add_case(p)
    _add_sweep_options(p)
    p.add_argument("--dynamics-studies", action="store_true",
                   help="also run the dynamics design studies and the sensitivity screening "
                        "(about 10 minutes on 2 cores)")
    p.add_argument("--comparison-duration", type=_key_type("operation", "duration_s"),
                   metavar="S", help="simulated time per run of the lumped-against-flexible "
                   "sweeps (default: --duration, else the case's)")
    p.add_argument("--rom-error-duration", type=_key_type("operation", "duration_s"),
                   metavar="S", help="simulated time per run of the ROM error study, Fourier "
                   "series against the full stiffness table (default: 5 s)")
    p.add_argument("--rack-systems", action="store_true",
                   help="add the section 'Rack systems' (Strub, Riggenbach, Abt-2, Abt-3 and "
                        "the rack's geometric errors; about 30 s); always there for a case "
                        "whose rack is not Strub")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("life", help="strength and life of pinion, rack teeth and fasteners "
                       "for the case's traffic")
    _add_case(p)
    p.add_argument("--traffic", metavar="FILE",
                   help="traffic file: a [traffic] section (default: the case's)")
    p.add_argument("--stiffness", default="analytical", choices=METHODS,
                   help="stiffness method of the simulations (default: analytical)")
    p.add_argument("--duration", type=_key_type("operation", "duration_s"), metavar="S",
                   help="simulated time per grade (default: the case's)")
    p.add_argument("--seed", type=_key_type("operation", "seed"), metavar="N")
    p.add_argument("--workers", type=_positive_count, metavar="N",
                   help="processes (default: all cores)")
    p.add_argument("--fresh", action="store_true",
                   help="discard results in --out made from other inputs")
    _add_max_memory(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_life)

    p = sub.add_parser("compile", help="compile the numba kernels and the modules' bytecode "
                       "ahead of the first run (once per installation, and after an upgrade "
                       "of numba), and the kernels into an extension module for this "
                       "processor that the commands load without numba's compiler")
    p.add_argument("--just-in-time", action="store_true",
                   help="only fill numba's cache (no extension module; no C compiler needed)")
    p.set_defaults(func=cmd_compile)

    p = sub.add_parser("mesh", help="build an all-hexahedral mesh of the pinion or the rack")
    _add_case(p)
    p.add_argument("body", choices=("pinion", "rack"))
    p.add_argument("--size", type=_key_type("stiffness", "fe_mesh_size_mm"), metavar="MM",
                   help="element size at the loaded flanks in mm (default: from the case)")
    _add_max_memory(p)
    p.add_argument("--teeth", type=int, default=3, help="pinion sector teeth (odd, >= 3)")
    p.add_argument("--refine-bay", type=int, metavar="J",
                   help="rack: refine only the teeth of support bay J")
    p.add_argument("--out", required=True, nargs="+", metavar="FILE",
                   help="output file(s): .msh (gmsh) and/or .vtu (ParaView)")
    p.set_defaults(func=cmd_mesh)
    return parser


@functools.cache
def _parser() -> argparse.ArgumentParser:
    """The command line's parser, built once per process: building it (about 30 ms, most
    of a refusal's time) is repeated by every in-process call of :func:`main` otherwise;
    parsing leaves no state in it (no ``append`` actions, no default mutated by a command)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rackdyn`` command; returns the exit status.

    Warnings (of this process and of its workers) are printed once each, in words, when the
    command ends (:class:`rackdyn.app.console.WarningLog`); a refusal, a full disk or bad
    input prints one message and returns 2.
    """
    from .console import WarningLog

    args = _parser().parse_args(argv)
    prefix = f"rackdyn {args.command}"
    log = WarningLog()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")  # every one reaches the log, which merges them
            warnings.showwarning = log.record
            if args.command in KERNEL_COMMANDS:
                from .kernels import enable_ahead_of_time

                enable_ahead_of_time()
            return int(args.func(args) or 0)
    except (CaseError, UsageError, ValueError) as exc:
        print(f"{prefix}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the final flush
        return 0
    except OSError as exc:
        from rackdyn.meshes.files import is_disk_full

        if not is_disk_full(exc):
            raise
        # a writer that does not go through rackdyn.meshes.files (which names the file)
        from rackdyn.meshes.resources import disk_full

        out = getattr(args, "out", None)
        where = exc.filename or (out[0] if isinstance(out, list) else out) or os.getcwd()
        print(f"{prefix}: error: {disk_full(where, None)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prefix}: interrupted", file=sys.stderr)
        return 130
    finally:
        log.report(prefix)


def run() -> None:
    """The ``rackdyn`` console script: :func:`main`, then the process ends without the
    interpreter's teardown.

    Ending a process that has loaded the compiled kernels took 0.3-1 s of a short command
    (measured: ``rackdyn simulate --duration 0.1``, the time from the command's end to the
    process's), spent freeing numba's and LLVM's objects one by one, which the operating system
    frees at once. The exit handlers (``atexit``: logging, process pools, temporary folders)
    still run and the standard streams are flushed; every output file is closed by then (they
    are written through rackdyn.meshes.files). An exception that :func:`main` does not turn
    into a status ends the process as usual, with its traceback.
    """
    import atexit

    status = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to write
            pass
    atexit._run_exitfuncs()  # CPython: the handlers the interpreter would run on exit
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    run()
