"""The one scalar root find of the package: bisection of a sign change.

Used where a root is bracketed and the function is cheap (the pinion's form point,
:func:`rackdyn.meshes.geometry.pinion_form_point`; the Hertz ellipse's eccentricity,
:func:`rackdyn.rom.contact.kalker.hertz_ellipse`). Bisection rather than
``scipy.optimize.brentq``: it cannot miss a bracketed root, 50-60 halvings reach double
precision, and importing ``scipy.optimize`` (with the ``scipy.special`` and ``scipy.fft``
it imports) cost 0.3-0.5 s of CPU in every command that loads a case.
"""

from __future__ import annotations

__all__ = ["bisect"]

#: Halvings before giving up: 2^-200 of any bracket is far below a double's resolution.
MAX_HALVINGS = 200


def bisect(f, lo: float, hi: float, xtol: float = 1e-15, rtol: float = 4.5e-16,
           what: str = "f") -> float:
    """A root of ``f`` in [lo, hi], where f(lo) and f(hi) differ in sign (or one is 0), to
    ``xtol + rtol |x|``; the midpoint of the last bracket.

    Raises ValueError naming ``what`` if the ends do not bracket a root.
    """
    lo, hi = float(lo), float(hi)
    f_lo, f_hi = f(lo), f(hi)
    if f_lo == 0.0:
        return lo
    if f_hi == 0.0:
        return hi
    if (f_lo < 0.0) == (f_hi < 0.0):
        raise ValueError(f"no root of {what} in [{lo:g}, {hi:g}] (f = {f_lo:.3g}, "
                         f"{f_hi:.3g}: the same sign at both ends)")
    rising = f_lo < 0.0
    for _ in range(MAX_HALVINGS):
        if hi - lo <= xtol + rtol * max(abs(lo), abs(hi)):
            break
        mid = 0.5 * (lo + hi)
        f_mid = f(mid)
        if f_mid == 0.0:
            return mid
        if (f_mid < 0.0) == rising:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
