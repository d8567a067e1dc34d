"""Publish the tables of a report and of the validation runs into ``docs/validation/data/``.

Not part of the package (run it from a checkout, in the environment rackdyn is installed in)::

    rackdyn report --out report                   # the report of the code as it is
    python docs/publish.py --report report        # its tables, then every validation run
    python docs/publish.py --runs lateral         # only the runs named (no report)
    python docs/publish.py --report report --runs # only the report's tables

What it writes (``--data``, default ``docs/validation/data``):

* ``report/*.csv``: every table of ``REPORT/tables/`` (the report's sections write them),
  replacing the tables published before (a table the report no longer writes disappears);
* ``<run>/*.csv`` for each validation run of :data:`RUNS`: the run is started as
  ``python -m rackdyn.validation.<run> --out DATA/<run>`` in its own process (each run's
  memory is its own), after the folder's old tables are removed;
* ``provenance.csv``: one row per source published (the report or a run): the command, the
  version of the library code that made it (:func:`rackdyn.meshes.provenance.code_version`
  of ``meshes``, ``fem`` and ``rom``, as the sweep's result keys hold it; for the report, the
  one its ``sweep/sweep_inputs.json`` records) and the time; rows of sources not published
  this time are kept.

The pages under ``docs/validation/`` show these files through ``<!-- csv: data/... -->``
markers (``docs/hooks.py``); the strict build fails on a marker whose file is missing.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "validation" / "data"

#: Validation run (module of rackdyn.validation) -> its arguments beside ``--out``.
RUNS = {
    "compare_stiffness": [],
    "fe_convergence": [],
    "flexible_track": [],
    "lateral": [],
}

PROVENANCE_COLUMNS = ["source", "command", "code_version", "published_utc"]


def library_code_version() -> str:
    """The code version of the library code of this installation (module docstring)."""
    from rackdyn.meshes.provenance import code_version

    return code_version("meshes", "fem", "rom")


def report_code_version(report: Path) -> str:
    """The code version a report's sweep was made with, or "" if it records none."""
    import json

    try:
        return str(json.loads((report / "sweep" / "sweep_inputs.json").read_text())["code"])
    except (OSError, ValueError, KeyError):
        return ""


def report_command(report: Path) -> str:
    """The report's command as far as its tables tell (the dynamics studies or not)."""
    studies = (report / "tables" / "screening_ranking.csv").is_file()
    return f"rackdyn report{' --dynamics-studies' if studies else ''} --out DIR"


def _clear(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.csv"):
        old.unlink()


def publish_report(report: Path, data: Path) -> list[Path]:
    """Copy ``report/tables/*.csv`` to ``data/report/``; returns the files written."""
    tables = sorted((report / "tables").glob("*.csv"))
    if not (report / "index.html").is_file() or not tables:
        raise SystemExit(f"--report {str(report)!r}: no report there (index.html and "
                         "tables/*.csv); run `rackdyn report --out DIR` first")
    target = data / "report"
    _clear(target)
    written = []
    for path in tables:
        shutil.copyfile(path, target / path.name)
        written.append(target / path.name)
    return written


def publish_run(name: str, data: Path) -> list[Path]:
    """Run ``python -m rackdyn.validation.<name> --out data/<name>``; returns its files."""
    if name not in RUNS:
        raise SystemExit(f"--runs {name!r}: unknown run; allowed: {', '.join(RUNS)}")
    target = data / name
    _clear(target)
    cmd = [sys.executable, "-m", f"rackdyn.validation.{name}", *RUNS[name], "--out",
           str(target)]
    print("running", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, check=True)
    return sorted(target.glob("*.csv"))


def record(data: Path, rows: dict[str, tuple[str, str]]) -> Path:
    """Update ``data/provenance.csv`` with ``{source: (command, code version)}`` (module
    docstring)."""
    path = data / "provenance.csv"
    kept = {}
    if path.is_file():
        with open(path, newline="") as fh:
            kept = {r["source"]: r for r in csv.DictReader(fh)}
    now = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    for source, (command, code) in rows.items():
        kept[source] = {"source": source, "command": command, "code_version": code,
                        "published_utc": now}
    data.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, PROVENANCE_COLUMNS)
        writer.writeheader()
        for source in sorted(kept):
            writer.writerow({c: kept[source].get(c, "") for c in PROVENANCE_COLUMNS})
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", metavar="DIR", help="a report written by `rackdyn report`")
    ap.add_argument("--runs", nargs="*", metavar="RUN", default=None,
                    help=f"validation runs to publish (default: all of {', '.join(RUNS)}; "
                         "none if given without names)")
    ap.add_argument("--data", metavar="DIR", default=str(DATA), help="where to publish")
    args = ap.parse_args(argv)
    data = Path(args.data)
    runs = list(RUNS) if args.runs is None else args.runs
    sources = {}
    if args.report:
        report = Path(args.report)
        files = publish_report(report, data)
        sources["report"] = (report_command(report), report_code_version(report))
        print(f"report: {len(files)} tables -> {data / 'report'}")
    for name in runs:
        files = publish_run(name, data)
        command = f"python -m rackdyn.validation.{name} {' '.join(RUNS[name])}".strip()
        sources[name] = (command, library_code_version())
        print(f"{name}: {', '.join(p.name for p in files)}")
    if not sources:
        ap.error("nothing to publish: give --report DIR and/or --runs")
    record(data, sources)
    return 0


if __name__ == "__main__":
    sys.exit(main())
