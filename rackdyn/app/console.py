"""A quiet console: each warning of a command printed once, in words, when the command ends.

A command's warnings come from this process and from its worker processes (which report
theirs to this one, :mod:`rackdyn.rom.parallel`). Python would print each where it is issued,
between the progress bars, with its file and line, and again for every run that issues it
with another value. :class:`WarningLog` collects them instead and, when the command ends,
prints each kind once: warnings whose messages differ only in their numbers (the same
extrapolation at theta_f = 0.0821 in one run and 0.0829 in the next) are one line, each
number that varies shown as its range ("theta_f = 0.08208 to 0.086"), with the number of
times it was issued. The message itself says what the warning means for the result.
"""

from __future__ import annotations

import re
import sys

__all__ = ["WarningLog", "merge_messages"]

#: A number in a message: sign, digits, decimals, exponent (as the messages format them).
_NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w])")


def _template(message: str) -> tuple[str, list[str]]:
    """The message with its numbers replaced by a marker, and the numbers (as written)."""
    numbers = _NUMBER.findall(message)
    return _NUMBER.sub("\0", message), numbers


def merge_messages(messages: list[str]) -> str:
    """One message for messages that differ only in their numbers: each number that varies
    shown as ``lowest to highest`` (as written in the messages)."""
    template, first = _template(messages[0])
    columns = [[n] for n in first]
    for m in messages[1:]:
        for col, n in zip(columns, _template(m)[1], strict=True):
            col.append(n)
    parts = template.split("\0")
    out = [parts[0]]
    for col, rest in zip(columns, parts[1:], strict=True):
        values = sorted(set(col), key=float)
        out.append(values[0] if len(values) == 1 else f"{values[0]} to {values[-1]}")
        out.append(rest)
    return "".join(out)


class WarningLog:
    """Collects warnings (as ``warnings.showwarning``) and prints each kind once."""

    def __init__(self):
        self._kinds: dict[tuple, list[str]] = {}

    def record(self, message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message)
        template, numbers = _template(text)
        self._kinds.setdefault((category, template, len(numbers)), []).append(text)

    def lines(self) -> list[str]:
        """One line per kind of warning: the merged message and how often it was issued."""
        out = []
        for messages in self._kinds.values():
            times = f" (issued {len(messages)} times)" if len(messages) > 1 else ""
            out.append(merge_messages(messages) + times)
        return out

    def report(self, prefix: str, stream=None) -> None:
        """Print each kind once, as ``<prefix>: warning: <message>``."""
        stream = sys.stderr if stream is None else stream
        for line in self.lines():
            print(f"{prefix}: warning: {line}", file=stream)
        self._kinds.clear()
