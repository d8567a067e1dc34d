"""The build backend (PEP 517): setuptools' ``build_meta``, plus the numba kernels' cache in the
wheel, so that the first run after ``pip install .`` does not compile them.

``pyproject.toml`` names this module (``backend-path``): every hook is setuptools' own,
except that a wheel build

* asks for the packages the kernels need (numpy, scipy, numba, pandas, pyarrow,
  scikit-fem, threadpoolctl, tqdm, with the project's version bounds) beside setuptools, and
* after setuptools has written the wheel, unpacks it, runs
  :func:`rackdyn.app.kernels.compile_kernels` on the unpacked package (numba writes its cache
  into the ``__pycache__`` folders beside the sources) and adds the cache files
  (``*.nbi``, ``*.nbc``) to the wheel and its ``RECORD``.

numba keys the cache by a hash of each source file (not its time stamp, which ``pip`` does
not keep), the processor, the Python and numba versions: a wheel built by ``pip install .``
on the machine that runs it loads the kernels; anywhere else numba compiles them again on
first use, as without the cache. Set ``RACKDYN_WHEEL_KERNELS=0`` to build without it (a
faster build, e.g. a wheel to inspect); a warm-up that fails (a missing package) leaves the
wheel as setuptools wrote it, with a note on standard error. An editable install
(``pip install -e .``) keeps its cache beside the checkout's sources, as before, filled on
first use or by ``rackdyn compile``.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

__all__ = ["build_wheel", "build_sdist", "build_editable", "get_requires_for_build_wheel",
           "get_requires_for_build_sdist", "get_requires_for_build_editable",
           "prepare_metadata_for_build_wheel", "prepare_metadata_for_build_editable",
           "add_kernel_cache", "KERNEL_PACKAGES"]

#: Distributions the warm-up imports (their bounds are taken from [project] dependencies).
KERNEL_PACKAGES = ("numpy", "scipy", "pandas", "pyarrow", "numba", "scikit-fem",
                   "threadpoolctl", "tqdm")
#: The cache files numba writes: the index and the compiled code of each overload.
CACHE_SUFFIXES = (".nbi", ".nbc")


def _setuptools():
    from setuptools import build_meta

    return build_meta


def _wanted() -> bool:
    return os.environ.get("RACKDYN_WHEEL_KERNELS", "1").strip().lower() not in (
        "0", "no", "false", "off")


def _kernel_requirements() -> list[str]:
    """The [project] dependencies of :data:`KERNEL_PACKAGES`, as written in pyproject.toml."""
    import re
    import tomllib

    data = tomllib.loads(Path("pyproject.toml").read_text(encoding="utf-8"))
    out = []
    for req in data["project"]["dependencies"]:
        name = re.split(r"[\s<>=!~;\[]", req, maxsplit=1)[0].lower()
        if name in KERNEL_PACKAGES:
            out.append(req)
    return out


def get_requires_for_build_wheel(config_settings=None):
    extra = _kernel_requirements() if _wanted() else []
    return list(_setuptools().get_requires_for_build_wheel(config_settings)) + extra


def get_requires_for_build_sdist(config_settings=None):
    return _setuptools().get_requires_for_build_sdist(config_settings)


def get_requires_for_build_editable(config_settings=None):
    return _setuptools().get_requires_for_build_editable(config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    return _setuptools().prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def prepare_metadata_for_build_editable(metadata_directory, config_settings=None):
    return _setuptools().prepare_metadata_for_build_editable(metadata_directory,
                                                             config_settings)


def build_sdist(sdist_directory, config_settings=None):
    return _setuptools().build_sdist(sdist_directory, config_settings)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    return _setuptools().build_editable(wheel_directory, config_settings, metadata_directory)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    name = _setuptools().build_wheel(wheel_directory, config_settings, metadata_directory)
    if _wanted():
        try:
            added = add_kernel_cache(Path(wheel_directory) / name)
            print(f"rackdyn: {added} numba cache files added to the wheel", file=sys.stderr)
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            print(f"rackdyn: the wheel has no compiled kernels ({exc}); they are compiled on "
                  "first use (or by `rackdyn compile`)", file=sys.stderr)
    return name


def _record_hash(data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
    return f"sha256={digest.decode()}"


def add_kernel_cache(wheel: Path, warm_up: list[str] | None = None) -> int:
    """Compile the kernels of the package in ``wheel`` and add their cache files to it (the
    wheel is rewritten with the files and their RECORD lines); returns how many were added.

    ``warm_up``: the command run in the unpacked package (default: this interpreter with
    ``-m rackdyn.app.kernels``). RuntimeError if it fails.
    """
    wheel = Path(wheel)
    with tempfile.TemporaryDirectory(prefix="rackdyn-wheel-") as tmp:
        root = Path(tmp) / "root"
        with zipfile.ZipFile(wheel) as zf:
            zf.extractall(root)
            entries = [(info, zf.read(info)) for info in zf.infolist()]
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
        env.update(PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1")
        cmd = warm_up or [sys.executable, "-m", "rackdyn.app.kernels"]
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True,
                              check=False)
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"the warm-up failed: {tail[0]}")
        cache = sorted(p for p in root.rglob("*") if p.is_file()
                       and p.parent.name == "__pycache__" and p.suffix in CACHE_SUFFIXES)
        record_name = next(i.filename for i, _ in entries
                           if i.filename.endswith(".dist-info/RECORD"))
        rows = list(csv.reader(io.StringIO(next(d for i, d in entries
                                                if i.filename == record_name).decode())))
        rows = [r for r in rows if r and r[0] != record_name]
        new = Path(tmp) / wheel.name
        with zipfile.ZipFile(new, "w", zipfile.ZIP_DEFLATED) as out:
            for info, data in entries:
                if info.filename != record_name:
                    out.writestr(info, data)
            for path in cache:
                arc = path.relative_to(root).as_posix()
                data = path.read_bytes()
                out.writestr(arc, data)
                rows.append([arc, _record_hash(data), str(len(data))])
            rows.append([record_name, "", ""])
            buf = io.StringIO()
            csv.writer(buf, lineterminator="\n").writerows(rows)
            out.writestr(record_name, buf.getvalue())
        staged = wheel.with_name(f".{wheel.name}.tmp")  # beside the wheel: one filesystem
        staged.write_bytes(new.read_bytes())
        os.replace(staged, wheel)
    return len(cache)
