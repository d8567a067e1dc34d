"""Reading a TOML input file with one error message per way it can fail.

Every input file of rackdyn (case, route, study, traffic) is read through :func:`read_toml`,
so a missing file, an unreadable one and invalid TOML are refused in the same words, naming
the kind of file and its path, with the error type of the caller's domain (a ``CaseError``
for a case, a ``RouteError`` for a route, ...), which the command line turns into exit 2.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

__all__ = ["read_toml"]


def read_toml(path: str | os.PathLike, what: str, error: type[Exception]) -> dict:
    """The parsed TOML of the file ``path`` (UTF-8).

    Parameters
    ----------
    path : path
        The file.
    what : str
        Its kind in the message: ``"case file"``, ``"route file"``, ...
    error : exception type
        Raised (without a chained traceback) when the file does not exist, cannot be read or
        decoded, or is not valid TOML (with the parser's line and column).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{what} {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{what} {str(path)!r} cannot be read: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not valid TOML: {exc}") from None
