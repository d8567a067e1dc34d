"""A call with its warnings silenced, for fixtures whose runs warn about things the test does
not check (the analytical method's Sainsot range, a step near its limit)."""

import warnings


def quiet(fn, *args, **kwargs):
    """fn(*args, **kwargs) with every warning it raises ignored."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)
