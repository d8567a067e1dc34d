"""The documentation site builds with warnings as errors, and its generated pages hold what
the result files hold (docs/hooks.py)."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_site_builds_strict(tmp_path):
    if shutil.which("mkdocs") is None and importlib.util.find_spec("mkdocs") is None:
        pytest.fail("mkdocs is not installed: it is part of the [test] extra")
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                          str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / "site" / "performance" / "index.html").is_file()
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "rackdyn.rom.dynamics.simulate.simulate" in api  # the docstrings were collected


def test_benchmark_tables_show_each_figure_of_the_latest_run(tmp_path):
    hooks = _hooks()
    for i, (t, value) in enumerate((("2026-01-01T00:00:00Z", 2.5),
                                    ("2026-01-02T00:00:00Z", 1.25))):
        (tmp_path / f"{i}.json").write_text(json.dumps({
            "benchmark": "bench_x", "time_utc": t, "commit": "0123456789abcdef",
            "dirty": False, "machine": {"cpu": "cpu", "cores": 2, "memory_GiB": 8},
            "load_average_1min": {"start": 0.5, "end": 0.7},
            "figures": {"loop_s": {"value": value, "unit": "s", "target": "< 2"}}}))
    text = hooks.benchmark_tables(hooks.load_results(tmp_path))
    latest = text.split("History")[0]
    assert "| loop_s | 1.25 | s | < 2 |" in latest and "2.5" not in latest
    assert "2 runs" in text and "| 2026-01-01T00:00:00Z | 0.5 | 2.5 |" in text


@pytest.mark.parametrize("value, target, met", [
    (59.9, "< 60", True), (60.0, "< 60", False), (0.01, "<= 0.01 (100x real time)", True),
    (0.0101, "<= 0.01 (100x real time)", False), (5.0, ">= 5 (5x real time)", True),
    (4.9, ">= 5 (5x real time)", False), (3e-10, "< 1e-9", True), (1.0, "fast", None),
    (1.0, "", None)])
def test_target_met_reads_the_comparison_and_the_number(value, target, met):
    assert _hooks().target_met(value, target) is met


def test_targets_table_takes_each_figure_from_its_latest_run(tmp_path):
    """The latest run that measured a figure gives its row (an older value of it, and another
    installation's ``before_`` figure, are left out); a figure measured only in an older run
    keeps that run's value and date."""
    hooks = _hooks()
    runs = [("2026-01-01T00:00:00Z", {"loop_s": (2.5, "< 2"), "fixed_s": (0.8, "< 1")}),
            ("2026-01-02T00:00:00Z", {"loop_s": (1.25, "< 2"), "before_loop_s": (9.0, "< 2"),
                                      "untargeted_s": (3.0, "")})]
    for i, (t, figures) in enumerate(runs):
        (tmp_path / f"{i}.json").write_text(json.dumps({
            "benchmark": "bench_x", "time_utc": t, "commit": f"{i}123456789abcdef",
            "load_average_1min": {"start": 0.5 + i},
            "figures": {k: {"value": v, "unit": "s", "target": g}
                        for k, (v, g) in figures.items()}}))
    text = hooks.targets_table(hooks.load_results(tmp_path))
    assert "| bench_x | loop_s | 1.25 s | < 2 | met | 2026-01-02, 1123456789, load 1.5 |" in text
    assert "| bench_x | fixed_s | 0.8 s | < 1 | met | 2026-01-01, 0123456789, load 0.5 |" in text
    assert "before_loop_s" not in text and "untargeted_s" not in text and "2.5" not in text
    first = hooks.targets_table(hooks.load_results(tmp_path)[:1])
    assert "| bench_x | loop_s | 2.5 s | < 2 | not met |" in first


def test_csv_table_keeps_the_header_and_rounds_numbers(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("grade_permille,mesh_force_rms_N\n50,1023.456789\n")
    assert _hooks().csv_table(path).splitlines() == [
        "| grade_permille | mesh_force_rms_N |", "|---|---|", "| 50 | 1023 |"]


def test_case_key_tables_list_every_schema_key_with_its_default_and_comment():
    from rackdyn.meshes.case import SCHEMA

    hooks = _hooks()
    text = hooks.case_key_tables()
    for section, keys in SCHEMA.items():
        assert f"### [{section}]" in text
        for key in keys:
            assert f"| `{key.name}` |" in text
    row = next(r for r in text.splitlines() if r.startswith("| `module_mm` |"))
    assert "`31.831`" in row and "pitch p = pi m = 100.0 mm" in row and ">= 0.5" in row


def test_default_case_lines_join_a_comment_block_to_its_key(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[a]\n# first line\n# second line\nx_mm = 1.0   # own\n\ny = 2\n")
    lines = _hooks().default_case_lines(path)
    assert lines == {"a": {"x_mm": ("1.0", "first line second line own"), "y": ("2", "")}}


# --------------------------------------------------------------------------- the pages

DOCS = ROOT / "docs"
_CSV_MARKER = re.compile(r"<!--\s*csv:\s*(\S+)\s*-->")


def _pages():
    return sorted(DOCS.rglob("*.md"))


def test_every_csv_marker_names_a_published_file():
    """The strict build fails on a missing table; this says which, without building."""
    missing = [f"{page.relative_to(ROOT)}: {rel}" for page in _pages()
               for rel in _CSV_MARKER.findall(page.read_text(encoding="utf-8"))
               if not (page.parent / rel).is_file()]
    assert not missing, "run docs/publish.py (docs/validation/index.md): " + ", ".join(missing)


def test_validation_pages_type_no_figure_into_a_table():
    """Figures on the validation pages come from the published CSV files: a table typed into
    a page (a list of checks, of pages) holds no number outside code spans."""
    for page in sorted((DOCS / "validation").glob("*.md")):
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("|") and not line.startswith("|---"):
                text = re.sub(r"`[^`]*`", "", line)
                assert not re.search(r"\d", text), f"{page.name}: {line}"


_FORBIDDEN = {
    "a citation of the technical brief (not in the repository)": re.compile(r"\bSPEC\b"),
    "an issue number": re.compile(r"\bissues? \d+|#\d{1,4}\b", re.IGNORECASE),
    "a commit hash": re.compile(r"(?<![\w.+-])[0-9a-f]{7,40}(?![\w+-]|\.\d)"),
}


def _texts():
    hooks = _hooks()
    yield "README.md", (ROOT / "README.md").read_text(encoding="utf-8")
    yield "CHANGELOG.md", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    yield "the generated case keys", hooks.case_key_tables()
    for page in _pages():
        yield str(page.relative_to(ROOT)), page.read_text(encoding="utf-8")
    for table in sorted((DOCS / "validation" / "data").rglob("*.csv")):  # shown on the pages
        if table.name != "provenance.csv":  # its code versions are hashes by design
            yield str(table.relative_to(ROOT)), table.read_text(encoding="utf-8")


def test_docs_cite_no_spec_sections_issue_numbers_or_commits():
    bad = []
    for name, text in _texts():
        for what, pattern in _FORBIDDEN.items():
            for m in pattern.finditer(text):
                word = m.group(0)
                if what == "a commit hash" and not (re.search(r"[a-f]", word)
                                                    and re.search(r"\d", word)):
                    continue  # a number or a word, not a hash
                bad.append(f"{name}: {what}: {text[max(m.start() - 30, 0):m.end() + 10]!r}")
    assert not bad, "\n".join(bad)


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        out += _nav_pages(value) if isinstance(value, list) else [value]
    return out


def test_every_page_is_in_the_nav_once():
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = _nav_pages(config["nav"])
    pages = sorted(str(p.relative_to(DOCS)) for p in _pages())
    assert sorted(nav) == pages


def test_api_page_documents_every_public_name():
    """Each name of ``rackdyn.__all__`` has its entry: the name, then the object it
    re-exports (the very object, not one of the same name)."""
    import importlib

    import rackdyn

    text = (DOCS / "api.md").read_text(encoding="utf-8")
    entries = re.findall(r"^`rackdyn\.(\w+)`:\s*\n\s*\n::: ([\w.]+)$", text, re.MULTILINE)
    assert sorted(n for n, _ in entries) == sorted(set(rackdyn.__all__) - {"__version__"})
    for name, target in entries:
        module, attr = target.rsplit(".", 1)
        assert getattr(importlib.import_module(module), attr) is getattr(rackdyn, name), name


# --------------------------------------------------------------------------- publishing


def _publish():
    spec = importlib.util.spec_from_file_location("docs_publish", DOCS / "publish.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_publish_copies_the_report_tables_and_drops_stale_ones(tmp_path):
    pub = _publish()
    report, data = tmp_path / "report", tmp_path / "data"
    (report / "tables").mkdir(parents=True)
    (report / "index.html").write_text("<html></html>")
    (report / "tables" / "a.csv").write_text("x_m\n1\n")
    (report / "sweep").mkdir()
    (report / "sweep" / "sweep_inputs.json").write_text(json.dumps({"code": "9.9+abc"}))
    (data / "report").mkdir(parents=True)
    (data / "report" / "gone.csv").write_text("y\n2\n")
    assert pub.main(["--report", str(report), "--runs", "--data", str(data)]) == 0
    assert sorted(p.name for p in (data / "report").iterdir()) == ["a.csv"]
    assert (data / "report" / "a.csv").read_text() == "x_m\n1\n"
    rows = (data / "provenance.csv").read_text().splitlines()
    assert rows[0] == "source,command,code_version,published_utc"
    assert rows[1].startswith("report,rackdyn report --out DIR,9.9+abc,")


def test_publish_keeps_the_provenance_of_sources_not_republished(tmp_path):
    pub = _publish()
    pub.record(tmp_path, {"lateral": ("python -m rackdyn.validation.lateral", "1+a")})
    pub.record(tmp_path, {"report": ("rackdyn report --out DIR", "1+b")})
    text = (tmp_path / "provenance.csv").read_text()
    assert "lateral,python -m rackdyn.validation.lateral,1+a," in text
    assert "report,rackdyn report --out DIR,1+b," in text


def test_publish_refuses_a_folder_without_a_report(tmp_path):
    with pytest.raises(SystemExit, match="no report there"):
        _publish().publish_report(tmp_path, tmp_path / "data")
    with pytest.raises(SystemExit, match="unknown run"):
        _publish().publish_run("nope", tmp_path / "data")


def test_every_published_run_is_a_validation_module_with_an_out_option():
    import importlib
    import inspect

    for name in _publish().RUNS:
        module = importlib.import_module(f"rackdyn.validation.{name}")
        assert "--out" in inspect.getsource(module.main), name


def test_commands_page_has_every_subcommand_and_option():
    from rackdyn.app.cli import build_parser

    text = (DOCS / "guide" / "commands.md").read_text(encoding="utf-8")
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        assert f"## `rackdyn {name}`" in text, name
        section = text.split(f"## `rackdyn {name}`", 1)[1].split("\n## ", 1)[0]
        for action in parser._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    assert option in section, f"rackdyn {name} {option}"
