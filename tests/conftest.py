"""The suite's order: the longest test files first.

The suite runs on every core (pytest-xdist, ``--dist loadfile``: a file's tests on one
worker). Workers take files in collection order, so a long file collected last keeps one
worker busy after the other has finished; started first, the long files overlap the short
ones. The list is the files' time in a two-worker run (``--durations``), longest first;
a file not listed keeps its place after them.
"""

SLOWEST_FIRST = ("test_case_fuzz.py", "test_kernels.py", "test_report.py",
                 "test_study_report.py", "test_compiled.py", "test_sweep.py",
                 "test_flexible.py", "test_fe_cache.py", "test_examples.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: keeps order
