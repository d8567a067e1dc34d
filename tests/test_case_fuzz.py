"""Property-based fuzzing (Hypothesis) of case files and stiffness-curve CSVs.

Case files are generated from the schema (every section and key of
:data:`rackdyn.meshes.case.SCHEMA`, the study's values) and broken: one key set to NaN, +-inf,
a negative, zero, a huge value, the wrong type or left out; a section left out, duplicated or
of the wrong type; an unknown key; invalid TOML; non-UTF-8 bytes. Whether a broken value is
allowed is decided here from the key's documented range (an oracle independent of the
parser's code path). Then:

* a value outside its documented range: every command that reads a case exits with status 2,
  its message names the section and the key, nothing is written, no exception escapes;
* a file that is not a case at all (TOML, UTF-8, duplicated section): the same, naming the
  file (and the section);
* a left-out key or section: the case loads and takes the study's value.

The same for the curve CSV of ``rackdyn simulate --stiffness FILE``.

Example counts: ``RACKDYN_FUZZ_EXAMPLES`` (default 300, set in ``.ci/run``) for each property
in the default run; ``RACKDYN_FUZZ_SLOW_EXAMPLES`` (default 2000) under ``@pytest.mark.slow``.
"""

import contextlib
import io
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rackdyn.meshes.case import SCHEMA, CaseError, default_case, load_case

from rackdyn.app.cli import main

FAST = int(os.environ.get("RACKDYN_FUZZ_EXAMPLES", "300"))
SLOW = int(os.environ.get("RACKDYN_FUZZ_SLOW_EXAMPLES", "2000"))


def _settings(n):
    return settings(max_examples=n, deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


BASE = default_case().to_toml_dict()
KEYS = [(section, key) for section, keys in SCHEMA.items() for key in keys]
COMMANDS = ["case", "geometry", "stiffness", "table", "simulate", "sweep", "report", "mesh"]
BREAKS = ["nan", "inf", "-inf", "negative", "zero", "huge", "text", "bool", "list", "table",
          "missing"]


# --------------------------------------------------------------------------- TOML writer
# Our own small writer (not the package's dumps_toml), so a bug there cannot hide here.

def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return str(value)


def _document(data: dict, repeat: str | None = None) -> str:
    lines = []
    for section, values in data.items():
        if not isinstance(values, dict):
            lines.insert(0, f"{section} = {_toml(values)}")
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml(v)}" for k, v in values.items()]
        if section == repeat:
            lines += [f"[{section}]", "x = 1"]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- the oracle

def _broken_value(spec, kind: str):
    """The file value a break puts in, and whether the key's documented range allows it."""
    numeric = spec.kind in ("float", "int", "floats")
    value = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "text": "abc",
             "bool": True, "list": [1.0, 2.0], "table": {"a": 1}}.get(kind)
    if kind == "negative":
        value = -1 if spec.kind == "int" else -1.5
    elif kind == "zero":
        value = 0 if spec.kind == "int" else 0.0
    elif kind == "huge":
        value = 10**18 if spec.kind == "int" else 1e300
    if not numeric:  # str choices: any number, list, table or other text is wrong
        return value, False
    if kind in ("text", "bool", "table") or (kind == "list" and spec.kind != "floats"):
        return value, False
    if kind == "list":
        return value, _in_range(spec, 1.0) and _in_range(spec, 2.0)
    if spec.kind == "floats":
        value = [value]
    v = value[0] if isinstance(value, list) else value
    return value, _in_range(spec, v)


def _in_range(spec, v) -> bool:
    if isinstance(v, float) and math.isnan(v):
        return False
    if isinstance(v, float) and math.isinf(v):
        return spec.allow_inf and v > 0
    if spec.lo is not None and (v <= spec.lo if spec.lo_open else v < spec.lo):
        return False
    return not (spec.hi is not None and (v >= spec.hi if spec.hi_open else v > spec.hi))


def _run(command: str, case_file: Path, out: Path) -> tuple[int, str]:
    argv = {
        "case": ["case", "--write", str(out)],
        "geometry": ["geometry"],
        "stiffness": ["stiffness", "--method", "iso", "--out", str(out)],
        "table": ["table", "--method", "iso", "--out", str(out)],
        "simulate": ["simulate", "--stiffness", "iso", "--duration", "0.1", "--out", str(out)],
        "sweep": ["sweep", "--methods", "iso", "--duration", "0.1", "--out", str(out)],
        "report": ["report", "--methods", "iso", "--duration", "0.1", "--out", str(out)],
        "mesh": ["mesh", "rack", "--out", str(out) + ".msh"],
    }[command] + ["--case", str(case_file)]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, err.getvalue()


def _refused(commands, case_file: Path, needles) -> None:
    # One empty folder for all the commands, checked empty after each (a folder per command
    # cost more than the command's refusal: creating and removing it, about 3 ms here).
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        for command in commands:
            code, err = _run(command, case_file, out)
            assert code == 2, (command, err)
            assert "Traceback" not in err and "np.float64" not in err
            assert err.startswith(f"rackdyn {command}: error: "), err
            for needle in needles:
                assert needle in err, (command, needle, err)
            assert sorted(os.listdir(tmp)) == [], (command, os.listdir(tmp))


# --------------------------------------------------------------------------- properties

broken_key = st.tuples(st.sampled_from(KEYS), st.sampled_from(BREAKS))
whole_file = st.sampled_from(["invalid_toml", "non_utf8", "duplicate_section",
                              "section_not_a_table", "missing_section", "unknown_key"])


def _check_case(example, commands, tmp: Path) -> None:
    path = tmp / "case.toml"
    data = {s: dict(v) for s, v in BASE.items()}
    if isinstance(example[0], tuple):
        (section, spec), kind = example
        if kind == "missing":
            del data[section][spec.name]
            path.write_text(_document(data), encoding="utf-8")
            assert getattr(getattr(load_case(path), section), spec.attr) == getattr(
                getattr(default_case(), section), spec.attr)
            return
        value, allowed = _broken_value(spec, kind)
        data[section][spec.name] = value
        path.write_text(_document(data), encoding="utf-8")
        if allowed:  # in the documented range: loads, or a cross-field check refuses it
            with contextlib.suppress(CaseError):
                load_case(path)
            return
        _refused(commands, path, [f"[{section}] {spec.name}"])
        return
    kind, section = example
    needles = [str(path)]
    if kind == "invalid_toml":
        path.write_text(_document(data).replace(" = ", " == ", 1), encoding="utf-8")
        needles.append("not valid TOML")
    elif kind == "non_utf8":
        path.write_bytes(_document(data).encode() + b"# \xff\xfe\n")
        needles.append("cannot be read")
    elif kind == "duplicate_section":
        path.write_text(_document(data, repeat=section), encoding="utf-8")
        needles += ["not valid TOML", section]
    elif kind == "section_not_a_table":
        data[section] = 5
        path.write_text(_document(data), encoding="utf-8")
        needles = [f"[{section}] must be a table"]
    elif kind == "unknown_key":
        data[section]["colour_mm"] = 1.0
        path.write_text(_document(data), encoding="utf-8")
        needles = [f"unknown key [{section}] colour_mm"]
    else:  # missing section: the study's values
        del data[section]
        path.write_text(_document(data), encoding="utf-8")
        assert getattr(load_case(path), section) == getattr(default_case(), section)
        return
    _refused(commands, path, needles)


case_example = st.one_of(broken_key, st.tuples(whole_file, st.sampled_from(list(SCHEMA))))


@_settings(FAST)
@given(example=case_example, command=st.sampled_from(COMMANDS))
def test_broken_case_files_are_refused_by_every_command(example, command):
    """Default run: each example through one command (all commands are drawn)."""
    with tempfile.TemporaryDirectory() as tmp:
        _check_case(example, [command], Path(tmp))


@pytest.mark.slow
@_settings(SLOW)
@given(example=case_example)
def test_broken_case_files_are_refused_by_all_commands(example):
    with tempfile.TemporaryDirectory() as tmp:
        _check_case(example, COMMANDS, Path(tmp))


# --------------------------------------------------------------------------- curve CSVs

def _curve_text() -> str:
    from rackdyn.fem.methods import stiffness_curve

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "k.csv"
        stiffness_curve(default_case(), "analytical", "bay", 24, progress=False).write_csv(path)
        return path.read_text()


CURVE = _curve_text()
CURVE_COLUMNS = CURVE.splitlines()[0].split(",")
CELLS = ["nan", "inf", "-inf", "-1.5", "0", "1e300", "abc", ""]


def _cell_allowed(column: str, row: int, cell: str, original: str) -> bool:
    """Whether the documented rules of read_curve_csv allow ``cell`` in ``column``."""
    try:
        v = float(cell)
    except ValueError:
        return False
    if not math.isfinite(v):
        return False
    if column == "position_m":
        return v == float(original)
    if column == "mesh_stiffness_N_per_m":
        return 0 < v <= 1e12
    if column.endswith("_stiffness_N_per_m"):
        return 0 <= v <= 1e12
    if column.endswith("_load_share"):
        return 0 <= v <= 1
    if column == "pairs_in_contact":
        return 0 <= v <= 10 and v == round(v)
    return True


csv_example = st.one_of(
    st.tuples(st.just("cell"), st.sampled_from(CURVE_COLUMNS), st.integers(0, 23),
              st.sampled_from(CELLS)),
    st.tuples(st.sampled_from(["drop_column", "duplicate_column"]),
              st.sampled_from(CURVE_COLUMNS), st.just(0), st.just("")),
    st.tuples(st.sampled_from(["non_utf8", "empty", "header_only", "three_rows"]),
              st.just(""), st.just(0), st.just("")),
)


def _check_csv(example, tmp: Path) -> None:
    kind, column, row, cell = example
    lines = CURVE.splitlines()
    header = lines[0].split(",")
    path = tmp / "k.csv"
    needles = [str(path)]
    if kind == "cell":
        j = header.index(column)
        cells = lines[row + 1].split(",")
        if _cell_allowed(column, row, cell, cells[j]):
            return
        cells[j] = cell
        lines[row + 1] = ",".join(cells)
        needles.append(f"'{column}'")
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    elif kind in ("drop_column", "duplicate_column"):
        j = header.index(column)
        rows = [line.split(",") for line in lines]
        for r in rows:
            if kind == "drop_column":
                del r[j]
            else:
                r.append(r[j])
        if kind == "drop_column" and column not in ("position_m", "mesh_stiffness_N_per_m"):
            return  # optional columns may be left out
        needles.append(f"'{column}'")
        path.write_text("\n".join(",".join(r) for r in rows) + "\n", encoding="utf-8")
    elif kind == "non_utf8":
        path.write_bytes(CURVE.encode()[:200] + b"\xff\xfe" + CURVE.encode()[200:])
        needles.append("UTF-8")
    elif kind == "empty":
        path.write_text("", encoding="utf-8")
    elif kind == "header_only":
        path.write_text(lines[0] + "\n", encoding="utf-8")
    else:
        path.write_text("\n".join(lines[:4]) + "\n", encoding="utf-8")
    out = tmp / "sim"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["simulate", "--stiffness", str(path), "--duration", "0.1",
                     "--out", str(out)])
    assert code == 2, err.getvalue()
    message = err.getvalue()
    assert message.startswith("rackdyn simulate: error: ") and "Traceback" not in message
    assert "np.float64" not in message
    for needle in needles:
        assert needle in message, (needle, message)
    assert not out.exists()


@_settings(FAST)
@given(example=csv_example)
def test_broken_curve_csv_is_refused(example):
    with tempfile.TemporaryDirectory() as tmp:
        _check_csv(example, Path(tmp))


@pytest.mark.slow
@_settings(SLOW)
@given(example=csv_example)
def test_broken_curve_csv_is_refused_many(example):
    with tempfile.TemporaryDirectory() as tmp:
        _check_csv(example, Path(tmp))
