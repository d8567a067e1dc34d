"""The suite's order: the longest test files first; its result cache a folder of its own.

The suite runs on every core (pytest-xdist, ``--dist loadfile``: a file's tests on one
worker). Workers take files in collection order, so a long file collected last keeps one
worker busy after the other has finished; started first, the long files overlap the short
ones. The list is the files' time in a two-worker run (``--durations``), longest first;
a file not listed keeps its place after them.

The result cache (rackdyn.fem.fe_cache: FE curves, stability limits, track windows) of a
run goes to a temporary folder, removed at the end, unless ``RACKDYN_CACHE_DIR`` is set: a
test run neither reads the user's ``~/.cache/rackdyn`` nor fills it, and every run starts
cold, as on a new machine. The folder is made before
the workers start (pytest-xdist's workers inherit the environment), so they share it.
"""

import os
import shutil
import tempfile

SLOWEST_FIRST = ("test_case_fuzz.py", "test_kernels.py", "test_report.py",
                 "test_study_report.py", "test_compiled.py", "test_sweep.py",
                 "test_flexible.py", "test_fe_cache.py", "test_examples.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: keeps order


def pytest_configure(config):
    if "RACKDYN_CACHE_DIR" not in os.environ and not hasattr(config, "workerinput"):
        folder = tempfile.mkdtemp(prefix="rackdyn-test-cache-")
        os.environ["RACKDYN_CACHE_DIR"] = folder
        config._rackdyn_test_cache = folder


def pytest_unconfigure(config):
    folder = getattr(config, "_rackdyn_test_cache", None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop("RACKDYN_CACHE_DIR", None)
