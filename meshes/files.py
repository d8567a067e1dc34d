"""Atomic file writing: every output of rackdyn goes through a temporary file in the target
directory and an ``os.replace``, so an interrupted run never leaves a half-written file.

Two further guarantees:

* **A full disk is one typed error.** When the filesystem fills up while a file is written
  (``ENOSPC``, or ``EDQUOT`` for a quota), the temporary file is removed, the target is left
  as it was, and :func:`atomic_write` raises
  :class:`rackdyn.meshes.resources.DiskSpaceError` (a ``ValueError``) naming the file, the
  space it needs and the space free -- from whatever writer filled the disk (Python, Arrow,
  NumPy).
* **All or nothing for a group of files.** Inside ``with deferred_writes(root, ...)``, files
  written under those roots stay temporaries until the block ends; then they are renamed
  into place together. If the block raises (a full disk, an interruption), every temporary
  is removed and no file of the group replaces what was there: a report or a simulation's
  output is either all new or all as before. Files outside the roots (the parts of a
  resumable sweep) are written at once, as usual.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_file", "atomic_write", "atomic_write_text", "atomic_write_bytes",
           "deferred_writes", "is_disk_full"]

#: The errors of a full filesystem: no space, or the user's quota exceeded.
_FULL = (errno.ENOSPC, errno.EDQUOT)


def _process_umask() -> int:
    """The process's umask (os.umask can only be read by setting it: set and restore once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _process_umask()


def is_disk_full(exc: BaseException) -> bool:
    """True for the error of a full filesystem (``ENOSPC``/``EDQUOT``), also where a writer
    (Arrow) reports it as an ``OSError`` without an errno."""
    if not isinstance(exc, OSError):
        return False
    if exc.errno in _FULL:
        return True
    text = str(exc)
    return any(os.strerror(code) in text for code in _FULL) or "[Errno 28]" in text


class _Group:
    """Temporaries written under ``roots``, renamed into place by :meth:`commit`."""

    def __init__(self, roots):
        self.roots = [Path(os.path.abspath(r)) for r in roots]
        self.pending: dict[Path, str] = {}  # target -> temporary
        self.made_dirs: list[Path] = []

    def covers(self, path: Path) -> bool:
        return any(path == r or r in path.parents for r in self.roots)

    def add(self, path: Path, tmp: str) -> None:
        old = self.pending.pop(path, None)
        if old is not None:  # written twice: the last one counts
            Path(old).unlink(missing_ok=True)
        self.pending[path] = tmp

    def commit(self) -> None:
        items = list(self.pending.items())
        self.pending.clear()
        done = 0
        try:
            for path, tmp in items:
                os.replace(tmp, path)
                done += 1
        except BaseException:
            for _, tmp in items[done:]:
                Path(tmp).unlink(missing_ok=True)
            raise

    def discard(self) -> None:
        for tmp in self.pending.values():
            Path(tmp).unlink(missing_ok=True)
        self.pending.clear()
        for d in reversed(self.made_dirs):  # folders this group created, if left empty
            with contextlib.suppress(OSError):
                d.rmdir()


_GROUPS: contextvars.ContextVar[tuple[_Group, ...]] = contextvars.ContextVar(
    "rackdyn_deferred_writes", default=())


@contextlib.contextmanager
def deferred_writes(*roots: str | os.PathLike):
    """Write every file under ``roots`` (folders or files) as one group: renamed into place
    when the block ends without error, all removed if it raises (see the module docstring).

    Reading a file of the group back inside the block sees the old file (or none): the group
    is for outputs.
    """
    group = _Group(roots)
    token = _GROUPS.set(_GROUPS.get() + (group,))
    try:
        yield group
    except BaseException:
        group.discard()
        raise
    else:
        group.commit()
    finally:
        _GROUPS.reset(token)


def _group_of(path: Path) -> _Group | None:
    for group in reversed(_GROUPS.get()):
        if group.covers(path):
            return group
    return None


def _make_parent(parent: Path, group: _Group | None) -> None:
    missing = []
    p = parent
    while not p.exists() and p.parent != p:
        missing.append(p)
        p = p.parent
    parent.mkdir(parents=True, exist_ok=True)
    if group is not None:
        group.made_dirs += reversed(missing)


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, *, size_hint: float | None = None):
    """A temporary file beside ``path`` to write in the block (its name, ``str``), renamed to
    ``path`` when the block ends without error (inside :func:`deferred_writes` covering
    ``path``: when the group ends); for a file written while other work runs (a run's
    histories as it goes, rackdyn.rom.dynamics.simulate). As :func:`atomic_write` otherwise.
    """
    shown = Path(path)
    path = Path(os.path.abspath(path))
    group = _group_of(path)
    try:
        _make_parent(path.parent, group)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                                   dir=path.parent)
    except OSError as exc:
        if is_disk_full(exc):
            raise _full(shown, size_hint, 0) from exc
        raise
    os.close(fd)
    try:
        yield tmp
        # mkstemp makes the file private (0600); a result file gets the mode any new file
        # of the user gets (0666 less the umask, e.g. 0644), as if written in place.
        os.chmod(tmp, 0o666 & ~_UMASK)
        if group is not None:
            group.add(path, tmp)
        else:
            os.replace(tmp, path)
    except BaseException as exc:
        written = 0
        with contextlib.suppress(OSError):
            written = os.stat(tmp).st_size
        Path(tmp).unlink(missing_ok=True)
        if is_disk_full(exc):
            raise _full(shown, size_hint, written) from exc
        raise


def atomic_write(path: str | os.PathLike, write: Callable[[str], None], *,
                 size_hint: float | None = None) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it to ``path``
    (inside :func:`deferred_writes` covering ``path``: when the group ends).

    The temporary file keeps the target's suffix (some writers choose the format by it). On
    any error the temporary file is removed and the target is left as it was; a full disk
    raises :class:`rackdyn.meshes.resources.DiskSpaceError`, naming the file, the space it
    needs (``size_hint`` [bytes] if given, else at least what was written) and the space free.
    """
    with atomic_file(path, size_hint=size_hint) as tmp:
        write(tmp)
    return Path(path)


def _full(path: Path, size_hint: float | None, written: int):
    from .resources import disk_full

    if size_hint is not None and size_hint >= written:
        return disk_full(path, float(size_hint), lower_bound=False)
    return disk_full(path, float(max(written, 1)), lower_bound=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data), size_hint=len(data))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data), size_hint=len(data))
