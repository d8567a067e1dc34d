"""MkDocs hooks: the API tree for mkdocstrings and the pages built from result files.

Not part of the package. ``mkdocs build --strict`` (``tests/test_docs.py``) runs them:

* ``on_config``: the repository maps its folders into the one package ``rackdyn``
  (``meshes/`` -> ``rackdyn.meshes``, ...; ``[tool.setuptools.package-dir]``), which a static
  reader of the source cannot see. A tree of symbolic links with the package's real shape is
  made under ``build/docs-api/`` for mkdocstrings (``paths`` in ``mkdocs.yml``).
* ``on_page_markdown``: markers in a page are replaced by tables made from the repository's
  result files, so that no measured figure is typed by hand:

  - ``<!-- targets -->``: every figure with a target, from the latest run that measured it,
    met or not;
  - ``<!-- benchmarks -->``: every benchmark's latest run (``benchmarks/results/*.json``:
    figures with unit and target, the commit, machine and load of the run), then each
    figure's history over all runs;
  - ``<!-- csv: PATH -->``: the CSV file at PATH (relative to the page's folder) as a table,
    its column names (which carry the units) as the header;
  - ``<!-- changelog -->``: ``CHANGELOG.md``;
  - ``<!-- case-keys -->``: every key of the case file, section by section, from the schema
    (``rackdyn.meshes.case.SCHEMA``: unit and allowed values) and the embedded default case
    (``meshes/default_case.toml``: the default value and its comment, with its source).
"""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path

from mkdocs.plugins import event_priority

ROOT = Path(__file__).resolve().parent.parent
API_TREE = ROOT / "build" / "docs-api"

#: package folder in the repository -> its name inside ``rackdyn``
MAPPED = {"meshes": "meshes", "fem": "fem", "rom": "rom", "validation": "validation"}


def _link(target: Path, link: Path) -> None:
    if link.is_symlink() or link.exists():
        if link.is_symlink() and Path(os.readlink(link)) == target:
            return
        link.unlink()
    link.symlink_to(target)


def build_api_tree() -> Path:
    """``build/docs-api/rackdyn`` with the installed package's layout, made of links."""
    pkg = API_TREE / "rackdyn"
    pkg.mkdir(parents=True, exist_ok=True)
    for entry in (ROOT / "rackdyn").iterdir():
        if entry.name != "__pycache__":
            _link(entry, pkg / entry.name)
    for folder, name in MAPPED.items():
        _link(ROOT / folder, pkg / name)
    return API_TREE


@event_priority(100)  # before mkdocstrings reads its ``paths`` (plugins run at priority 0)
def on_config(config, **kwargs):
    build_api_tree()
    return config


def _format(value: float) -> str:
    if value == 0 or 1e-3 <= abs(value) < 1e6:
        return f"{value:.4g}"
    return f"{value:.3e}"


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def load_results(folder: Path | None = None) -> list[dict]:
    """Every benchmark result file, oldest first."""
    folder = folder or ROOT / "benchmarks" / "results"
    runs = []
    for path in sorted(folder.glob("*.json")):
        try:
            runs.append(json.loads(path.read_text()))
        except (OSError, ValueError) as exc:
            raise ValueError(f"benchmark result {path}: {exc}") from exc
    return sorted(runs, key=lambda r: r.get("time_utc", ""))


def _run_context(run: dict) -> str:
    m = run.get("machine", {})
    load = run.get("load_average_1min", {})
    commit = (run.get("commit") or "?")[:10] + (" (uncommitted changes)" if run.get("dirty")
                                                 else "")
    return (f"{run.get('time_utc', '?')}, commit {commit}, {m.get('cpu', '?')}, "
            f"{m.get('cores', '?')} cores, {m.get('memory_GiB', '?')} GiB; load average "
            f"{load.get('start', '?')} at the start, {load.get('end', '?')} at the end")


_TARGET = re.compile(r"^\s*(<=|>=|<|>)\s*([-+0-9.eE]+)")
_COMPARE = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
            ">=": lambda a, b: a >= b}


def target_met(value: float, target: str) -> bool | None:
    """Whether ``value`` meets a benchmark target written as a comparison and a number
    (``"< 60"``, ``"<= 0.01 (100x real time)"``, ``">= 5 (5x real time)"``); None for a
    target in other words."""
    found = _TARGET.match(target or "")
    if not found:
        return None
    try:
        bound = float(found.group(2))
    except ValueError:
        return None
    return _COMPARE[found.group(1)](value, bound)


def targets_table(runs: list[dict]) -> str:
    """Markdown: every figure with a target, from the latest run that measured it (a
    ``before_`` figure, another installation's, left out): its value, the target, whether it
    is met, and the run's date, commit and load (``runs`` oldest first)."""
    latest: dict[tuple[str, str], dict] = {}
    for run in runs:
        for key, fig in run.get("figures", {}).items():
            if fig.get("target") and not key.startswith("before_"):
                latest[(run["benchmark"], key)] = run
    if not latest:
        return "*No figure with a target in the benchmark result files yet.*"
    rows = []
    for (bench, key), run in sorted(latest.items()):
        fig = run["figures"][key]
        met = target_met(fig["value"], fig["target"])
        load = run.get("load_average_1min", {}).get("start", "")
        unit = fig.get("unit", "")
        unit = "" if unit in ("-", "1") else unit  # a ratio: no unit shown
        rows.append([bench, key, f"{_format(fig['value'])} {unit}".strip(),
                     fig["target"], {True: "met", False: "not met", None: ""}[met],
                     f"{run.get('time_utc', '?')[:10]}, {(run.get('commit') or '?')[:10]}, "
                     f"load {load}"])
    return _md_table(["benchmark", "figure", "latest", "target", "", "run (date, commit, load)"],
                     rows)


def benchmark_tables(runs: list[dict]) -> str:
    """Markdown: the latest run of each benchmark, then each figure's history."""
    if not runs:
        return "*No benchmark result files yet (`benchmarks/results/`).*"
    by_bench: dict[str, list[dict]] = {}
    for run in runs:
        by_bench.setdefault(run["benchmark"], []).append(run)
    out = []
    for name in sorted(by_bench):
        history = by_bench[name]
        last = history[-1]
        out.append(f"### {name}\n")
        out.append(f"Latest run: {_run_context(last)}.\n")
        rows = [[key, _format(f["value"]), f.get("unit", ""), f.get("target", "")]
                for key, f in last["figures"].items()]
        out.append(_md_table(["figure", "value", "unit", "target"], rows) + "\n")
        if len(history) > 1:
            keys = sorted({k for run in history for k in run["figures"]})
            rows = []
            for run in history:
                rows.append([run["time_utc"], f"{run['load_average_1min'].get('start', '')}"]
                            + [_format(run["figures"][k]["value"]) if k in run["figures"]
                               else "" for k in keys])
            out.append(f"History of {name} ({len(history)} runs):\n")
            out.append(_md_table(["run (UTC)", "load"] + keys, rows) + "\n")
    return "\n".join(out)


def csv_table(path: Path) -> str:
    """Markdown table of a CSV file (numbers to 4 significant digits)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError(f"{path}: empty CSV")

    def cell(text: str) -> str:
        try:
            return _format(float(text))
        except ValueError:
            return text.replace("|", "\\|")

    return _md_table(rows[0], [[cell(c) for c in r] for r in rows[1:]])


_KEY_LINE = re.compile(r"^([A-Za-z0-9_]+)\s*=\s*(.*?)\s*(?:#\s*(.*))?$")


def default_case_lines(path: Path | None = None) -> dict[str, dict[str, tuple[str, str]]]:
    """section -> key -> (value as written, comment) of the default case file. A comment
    block above a key (lines starting with #) is joined to the key's own comment."""
    path = path or ROOT / "meshes" / "default_case.toml"
    out: dict[str, dict[str, tuple[str, str]]] = {}
    section, pending = None, []
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if line.startswith("[") and line.endswith("]"):
            section, pending = line[1:-1].strip(), []
            out.setdefault(section, {})
        elif line.startswith("#"):
            pending.append(line.lstrip("#").strip())
        elif not line:
            pending = []
        elif section is not None and (m := _KEY_LINE.match(line)):
            key, value, comment = m.group(1), m.group(2), m.group(3) or ""
            note = " ".join([*pending, comment]).strip()
            out[section][key] = (value, note)
            pending = []
    return out


def case_key_tables() -> str:
    """Markdown: one table per case section (key, default, allowed values, note)."""
    from rackdyn.meshes.case import SCHEMA

    defaults = default_case_lines()
    out = []
    for section, keys in SCHEMA.items():
        rows = []
        for key in keys:
            value, note = defaults.get(section, {}).get(key.name, ("", ""))
            rows.append([f"`{key.name}`", f"`{value}`" if value else "(not set)",
                         key.allowed().replace("|", "\\|"), note.replace("|", "\\|")])
        out.append(f"### [{section}]\n")
        out.append(_md_table(["key", "default", "allowed", "note"], rows) + "\n")
    return "\n".join(out)


_CSV = re.compile(r"<!--\s*csv:\s*(\S+)\s*-->")


def on_page_markdown(markdown: str, page, config, files, **kwargs):
    if "<!-- targets -->" in markdown:
        markdown = markdown.replace("<!-- targets -->", targets_table(load_results()))
    if "<!-- benchmarks -->" in markdown:
        markdown = markdown.replace("<!-- benchmarks -->", benchmark_tables(load_results()))
    if "<!-- changelog -->" in markdown:
        text = (ROOT / "CHANGELOG.md").read_text()
        text = re.sub(r"^# .*\n", "", text, count=1)  # the page has its own title
        markdown = markdown.replace("<!-- changelog -->", text)
    if "<!-- case-keys -->" in markdown:
        markdown = markdown.replace("<!-- case-keys -->", case_key_tables())
    folder = Path(page.file.abs_src_path).parent

    def table(match: re.Match) -> str:
        path = (folder / match.group(1)).resolve()
        if not path.is_file():
            raise ValueError(f"{page.file.src_path}: no result file {match.group(1)}")
        return csv_table(path)

    return _CSV.sub(table, markdown)
