"""rackdyn.meshes.toml_files: every way a TOML input file can fail, in the caller's error."""

import pytest
from rackdyn.meshes.toml_files import read_toml


class _Refused(Exception):
    pass


def test_a_valid_file_is_parsed(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text('[traffic]\npassages_per_day = 12\nname = "Zahnradbahn"\n', encoding="utf-8")
    assert read_toml(f, "traffic file", _Refused) == {
        "traffic": {"passages_per_day": 12, "name": "Zahnradbahn"}}


@pytest.mark.parametrize(("make", "words"), [
    (lambda p: None, "does not exist"),
    (lambda p: p.mkdir(), "cannot be read"),
    (lambda p: p.write_bytes(b"a = '\xff\xfe'\n"), "cannot be read"),
    (lambda p: p.write_text("a = [1, 2\n", encoding="utf-8"), "is not valid TOML"),
])
def test_each_failure_names_the_kind_and_the_file_in_the_callers_error(tmp_path, make, words):
    f = tmp_path / "line.toml"
    make(f)
    with pytest.raises(_Refused) as info:
        read_toml(f, "route file", _Refused)
    message = str(info.value)
    assert message.startswith(f"route file {str(f)!r} {words}")
    assert info.value.__cause__ is None and info.value.__suppress_context__


def test_invalid_toml_gives_the_parsers_line(tmp_path):
    f = tmp_path / "case.toml"
    f.write_text("[vehicle]\nmass_kg = 1\nmass_kg = 2\n", encoding="utf-8")
    with pytest.raises(_Refused, match=r"line 3"):
        read_toml(f, "case file", _Refused)
