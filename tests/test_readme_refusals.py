"""The table of what is refused (docs/guide/refusals.md), run against the code row by row so
that it cannot drift."""

import contextlib
import io
import os
import re
import shlex
from pathlib import Path

import pytest

from rackdyn.app.cli import main

PAGE = Path(__file__).resolve().parents[1] / "docs" / "guide" / "refusals.md"
HEADING = "## Examples, checked against the code"


def _rows():
    text = PAGE.read_text(encoding="utf-8")
    section = text.split(HEADING, 1)[1]
    section = re.split(r"\n#+ ", section, maxsplit=1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`rackdyn "):
            rows.append(tuple(c.strip("`") for c in cells))
    return rows


ROWS = _rows()


def _main(command: str) -> tuple[int, str]:
    argv = shlex.split(command)
    assert argv[0] == "rackdyn"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv[1:])
        except SystemExit as exc:  # argparse errors
            code = exc.code
    return code, err.getvalue()


def test_the_table_is_there():
    assert len(ROWS) >= 16
    assert any("--grade 2000" in r[0] for r in ROWS)
    assert any("/etc/passwd/x" in r[0] for r in ROWS)


def test_every_table_row_of_the_section_is_read():
    """A row the parser would skip (a fourth column, a missing backtick) fails here instead
    of silently leaving the table unchecked."""
    section = PAGE.read_text(encoding="utf-8").split(HEADING, 1)[1]
    body = [ln for ln in section.splitlines()
            if ln.startswith("|") and not ln.startswith(("| command ", "|---"))]
    assert len(body) == len(ROWS)


@pytest.mark.parametrize("command, first, message", ROWS, ids=[r[0][8:40] for r in ROWS])
def test_refusal(tmp_path, monkeypatch, command, first, message):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RACKDYN_CACHE_DIR", str(tmp_path / ".cache"))
    if first.startswith("rackdyn "):
        assert _main(first)[0] == 0
    elif first:
        name, content = first.split(": ", 1)
        Path(name).write_text(content.replace(" / ", "\n") + "\n", encoding="utf-8")
    before = sorted(os.listdir(tmp_path))
    code, err = _main(command)
    assert code == 2, err
    assert "Traceback" not in err
    at = 0
    for fragment in (f.strip() for f in message.split("...")):
        found = err.find(fragment, at)
        assert found >= 0, f"{fragment!r} not in {err!r}"
        at = found + len(fragment)
    assert sorted(os.listdir(tmp_path)) == before  # nothing written
