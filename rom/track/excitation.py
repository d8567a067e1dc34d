"""Track irregularity seen by each wheel and pinion, with the time lag of its position.

The four FRA irregularities (vertical profile, cross level, alignment, gauge; class 1..6,
:mod:`rackdyn.rom.track.irregularity`) are sampled once along the track from the case seed with the
trigonometric-series method (so one seed gives the same track whatever the speed or duration)
on a grid of spacing lambda_min / :data:`POINTS_PER_MIN_WAVELENGTH` and interpolated by cubic
splines (C2, no kinks that would excite the stiff contact). Per rail (Zhai 2020 section 3.1,
see rackdyn.rom.track.irregularity)::

    z_left = z_v + c/2,  z_right = z_v - c/2,  y_left = y_a + g/2,  y_right = y_a - g/2

A point at longitudinal position a on the vehicle is at track coordinate s(t) + a with
s(t) = v t (vehicle centre), so wheelset j sees the profile delayed by (a_1 - a_j)/v against the
leading one. The rack follows the vertical profile z_v (it is fixed to the sleepers).

Ramp: the irregularity is faded in over the settling time T_s before t = 0 with a half-cosine
ramp 0.5 (1 - cos(pi (t + T_s)/T_s)), so that the run starts from the static equilibrium on
smooth track and no start-up transient reaches the recorded window t >= 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.rom.track.irregularity import TrackIrregularity

__all__ = [
    "POINTS_PER_MIN_WAVELENGTH",
    "TrackExcitation",
    "UniformCubicSpline",
    "build_excitation",
    "ramp",
    "ramp_scalar",
    "spline_slope",
    "solve_tridiagonal",
    "spline_value",
]

POINTS_PER_MIN_WAVELENGTH = 20
"""Grid points per shortest irregularity wavelength for the spline table (cubic spline
interpolation error about (2 pi / 20)^4 / 384 = 3e-5 of the amplitude at lambda_min)."""

_MARGIN_M = 5.0


@njit(cache=True)
def ramp_scalar(t: float, start: float, length: float):
    """Half-cosine fade-in factor 0.5 (1 - cos(pi u)), u = (t - start)/length clipped to
    [0, 1], and its time derivative [1/s] (compiled; length <= 0 gives (1, 0))."""
    if length <= 0.0:
        return 1.0, 0.0
    u = min(max((t - start) / length, 0.0), 1.0)
    rate = 0.5 * np.pi / length * np.sin(np.pi * u) if 0.0 < u < 1.0 else 0.0
    return 0.5 * (1.0 - np.cos(np.pi * u)), rate


@njit(cache=True)
def _ramp_array(t, start, length):
    f = np.empty(t.size)
    r = np.empty(t.size)
    for i in range(t.size):
        f[i], r[i] = ramp_scalar(t[i], start, length)
    return f, r


def ramp(t, start: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-cosine fade-in factor and its time derivative [1/s] (:func:`ramp_scalar`).

    Parameters
    ----------
    t : array_like
        Times [s].
    start : float
        Start of the ramp [s].
    length : float
        Ramp duration [s]; 0 gives a factor of 1 throughout.
    """
    ts = np.asarray(t, float)
    f, r = _ramp_array(ts.ravel(), float(start), float(length))
    return f.reshape(ts.shape), r.reshape(ts.shape)


@njit(cache=True)
def _segment(x, x0, dx, nseg):
    i = int(np.floor((x - x0) / dx))
    if i < 0:
        i = 0
    elif i > nseg - 1:
        i = nseg - 1
    return i, x - (x0 + i * dx)


@njit(cache=True)
def spline_value(x: float, x0: float, dx: float, coef: np.ndarray, k: int) -> float:
    """Cubic spline k of :meth:`TrackExcitation.coefficient_table` at x [m] (compiled)."""
    i, t = _segment(x, x0, dx, coef.shape[2])
    return ((coef[k, 0, i] * t + coef[k, 1, i]) * t + coef[k, 2, i]) * t + coef[k, 3, i]


@njit(cache=True)
def spline_slope(x: float, x0: float, dx: float, coef: np.ndarray, k: int) -> float:
    """Derivative d/dx of spline k at x [-] (compiled)."""
    i, t = _segment(x, x0, dx, coef.shape[2])
    return (3.0 * coef[k, 0, i] * t + 2.0 * coef[k, 1, i]) * t + coef[k, 2, i]


@njit(cache=True)
def solve_tridiagonal(sub, diag, sup, rhs):
    """x of the tridiagonal system sub[i-1] x[i-1] + diag[i] x[i] + sup[i] x[i+1] = rhs[i]
    (n unknowns; sub, sup (n - 1,)) by Gaussian elimination without pivoting (the Thomas
    algorithm; Golub & Van Loan, *Matrix Computations*, 4th ed., 2013, alg. 4.3.6), exact
    in n steps for a matrix whose elimination meets no zero pivot, as the spline's below
    (the pivots of the not-a-knot rows are 1 and 2, then >= 2 up to the last row's).

    Here instead of scipy.linalg.solve_banded: importing scipy.linalg was 0.19 s of the
    fixed cost of ``rackdyn simulate``, for one tridiagonal solve per run. The same
    elimination LAPACK's dgbtrf/dgbtrs perform on this matrix (it swaps no rows), so the
    same solution (tests/test_excitation.py: the same bits against solve_banded here,
    held to 1e-14).
    """
    n = diag.size
    d = np.empty(n)
    x = np.empty(n)
    d[0] = diag[0]
    x[0] = rhs[0]
    for i in range(1, n):
        m = sub[i - 1] / d[i - 1]
        d[i] = diag[i] - m * sup[i - 1]
        x[i] = rhs[i] - m * x[i - 1]
    x[n - 1] /= d[n - 1]
    for i in range(n - 2, -1, -1):
        x[i] = (x[i] - sup[i] * x[i + 1]) / d[i]
    return x


class UniformCubicSpline:
    """The not-a-knot cubic spline through (x_i, y_i) on a uniform grid x (m), as
    scipy.interpolate.CubicSpline(x, y) (de Boor, *A Practical Guide to Splines*, 1978,
    ch. IV): the slopes s_i solve s_{i-1} + 4 s_i + s_{i+1} = 3 (d_{i-1} + d_i) inside
    (d_i = (y_{i+1} - y_i) / h), and not-a-knot (a continuous third derivative at x_1 and
    x_{n-2}) folded into the first and last rows: s_0 + 2 s_1 = (5 d_0 + d_1) / 2 and
    2 s_{n-2} + s_{n-1} = (d_{n-3} + 5 d_{n-2}) / 2, a tridiagonal system.

    Written here for a uniform grid because importing scipy.interpolate (which imports
    scipy.optimize) was 0.27 s of the fixed cost of ``rackdyn simulate``; tested against
    CubicSpline (tests/test_excitation.py). Attributes as CubicSpline's: ``x`` (n,) and
    ``c`` (4, n - 1), segment i the polynomial sum_m c[m, i] (x - x_i)^(3 - m).
    """

    def __init__(self, x, y):
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        n = x.size
        if n < 4 or y.shape != x.shape:
            raise ValueError(f"x has {n} points and y the shape {y.shape}; allowed: at least "
                             "4 points, y of the same shape as x")
        h = float(x[1] - x[0])
        if not (h > 0.0 and np.allclose(np.diff(x), h, rtol=1e-9, atol=0.0)):
            raise ValueError("x is not an increasing uniform grid; allowed: x_i = x_0 + i h")
        d = np.diff(y) / h
        sub, diag, sup = np.ones(n - 1), np.full(n, 4.0), np.ones(n - 1)
        diag[0], sup[0] = 1.0, 2.0
        sub[-1], diag[-1] = 2.0, 1.0
        rhs = np.empty(n)
        rhs[1:-1] = 3.0 * (d[:-1] + d[1:])
        rhs[0] = 0.5 * (5.0 * d[0] + d[1])
        rhs[-1] = 0.5 * (d[-2] + 5.0 * d[-1])
        s = solve_tridiagonal(sub, diag, sup, rhs)
        self.x = x
        self.c = np.stack([(s[:-1] + s[1:] - 2.0 * d) / h**2,
                           (3.0 * d - 2.0 * s[:-1] - s[1:]) / h, s[:-1], y[:-1]])

    def __call__(self, x, nu: int = 0) -> np.ndarray:
        """The spline (nu = 0) or its slope (nu = 1) at x (m); beyond the grid the end
        segments' polynomials (as CubicSpline extrapolates)."""
        xs = np.asarray(x, float)
        h = self.x[1] - self.x[0]
        i = np.clip(np.floor((xs - self.x[0]) / h).astype(np.int64), 0, self.c.shape[1] - 1)
        t = xs - self.x[i]
        c3, c2, c1, c0 = self.c[0, i], self.c[1, i], self.c[2, i], self.c[3, i]
        if nu == 0:
            return ((c3 * t + c2) * t + c1) * t + c0
        if nu == 1:
            return (3.0 * c3 * t + 2.0 * c2) * t + c1
        raise ValueError(f"nu={nu!r} is not allowed; allowed: 0 or 1")


@dataclass(frozen=True, eq=False)
class TrackExcitation:
    """Splines of the rail irregularities along the track [m] and the ramp.

    Attributes
    ----------
    x_range : (float, float)
        Track coordinates covered [m].
    enabled : bool
        False: a perfectly smooth track (all irregularities zero).
    ramp_start, ramp_length : float
        [s].
    """

    x_range: tuple[float, float]
    enabled: bool
    ramp_start: float
    ramp_length: float
    _z_left: UniformCubicSpline | None
    _z_right: UniformCubicSpline | None
    _y_left: UniformCubicSpline | None
    _y_right: UniformCubicSpline | None
    _z_mean: UniformCubicSpline | None

    def wheel_profiles(self, x_left_right) -> tuple[np.ndarray, np.ndarray]:
        """Vertical and lateral rail irregularity under wheels [m].

        Parameters
        ----------
        x_left_right : numpy.ndarray, shape (..., 8)
            Track coordinates of the wheels, ordered wheelset-major, left then right [m].

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            z_irr and y_irr of each wheel's rail, same shape.
        """
        x = np.asarray(x_left_right, float)
        if not self.enabled:
            return np.zeros_like(x), np.zeros_like(x)
        self._check(x)
        z = np.empty_like(x)
        y = np.empty_like(x)
        z[..., 0::2] = self._z_left(x[..., 0::2])
        z[..., 1::2] = self._z_right(x[..., 1::2])
        y[..., 0::2] = self._y_left(x[..., 0::2])
        y[..., 1::2] = self._y_right(x[..., 1::2])
        return z, y

    def rack_profile(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Rack vertical irregularity z_v [m] and its slope dz_v/dx [-] at positions x [m]."""
        xs = np.asarray(x, float)
        if not self.enabled:
            return np.zeros_like(xs), np.zeros_like(xs)
        self._check(xs)
        return self._z_mean(xs), self._z_mean(xs, 1)

    def rack_alignment(self, x) -> np.ndarray:
        """The track centre's lateral irregularity y_a = (y_left + y_right) / 2 [m] at x [m]:
        where the rack, fixed to the sleepers, stands laterally."""
        xs = np.asarray(x, float)
        if not self.enabled:
            return np.zeros_like(xs)
        self._check(xs)
        return 0.5 * (self._y_left(xs) + self._y_right(xs))

    def coefficient_table(self) -> tuple[float, float, np.ndarray]:
        """(x0 [m], dx [m], coef (5, 4, segments)) of the splines z_left, z_right, y_left,
        y_right, z_v on their uniform grid (the compiled time loop's copy; an empty table for
        a smooth track). Segment i covers [x0 + i dx, x0 + (i + 1) dx] with the polynomial
        sum_m coef[k, m, i] (x - x_i)^(3 - m) (scipy's PPoly layout)."""
        if not self.enabled:
            return 0.0, 1.0, np.zeros((5, 4, 1))
        splines = (self._z_left, self._z_right, self._y_left, self._y_right, self._z_mean)
        x = splines[0].x
        coef = np.ascontiguousarray(np.stack([sp.c for sp in splines]))
        return float(x[0]), float(x[1] - x[0]), coef

    def _check(self, x: np.ndarray) -> None:
        lo, hi = self.x_range
        if x.size and (x.min() < lo - 1e-9 or x.max() > hi + 1e-9):
            raise ValueError(
                f"track position {x.min():.6g}..{x.max():.6g} m is outside the sampled "
                f"irregularity {lo:.6g}..{hi:.6g} m; allowed: positions inside it"
            )


def build_excitation(x_min: float, x_max: float, track_class: int, seed: int,
                     wavelength_band: tuple[float, float], ramp_start: float,
                     ramp_length: float, enabled: bool = True) -> TrackExcitation:
    """Sample the four FRA irregularities over [x_min, x_max] (plus a margin) [m].

    Parameters
    ----------
    x_min, x_max : float
        Track coordinates the vehicle's wheels and pinions will visit [m].
    track_class : int
        FRA class 1..6.
    seed : int
        Random seed (each kind has its own stream, rackdyn.rom.track.irregularity).
    wavelength_band : (float, float)
        (lambda_min, lambda_max) [m].
    ramp_start, ramp_length : float
        Fade-in start and duration [s] (see :func:`ramp`).
    enabled : bool, default True
        False for a smooth track.
    """
    lo, hi = float(x_min) - _MARGIN_M, float(x_max) + _MARGIN_M
    if not enabled:
        return TrackExcitation((lo, hi), False, ramp_start, ramp_length,
                               None, None, None, None, None)
    dx = float(wavelength_band[0]) / POINTS_PER_MIN_WAVELENGTH
    # grid anchored at multiples of dx: any run that covers a position samples it identically
    i_lo, i_hi = math.floor(lo / dx), math.ceil(hi / dx)
    x = dx * np.arange(i_lo, i_hi + 1)
    irr = TrackIrregularity.sample(x, track_class=track_class, seed=seed,
                                   wavelength_band=wavelength_band, method="series")
    z_l, z_r = irr.rail_vertical()
    y_l, y_r = irr.rail_lateral()
    return TrackExcitation(
        (float(x[0]), float(x[-1])), True, ramp_start, ramp_length,
        UniformCubicSpline(x, z_l), UniformCubicSpline(x, z_r), UniformCubicSpline(x, y_l),
        UniformCubicSpline(x, y_r), UniformCubicSpline(x, irr.vertical),
    )


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
