"""Rack-pinion mesh force from the dynamic transmission error and a stiffness series or table.

The architecture rule: the dynamics knows the mesh stiffness only through an object with
``evaluate_space(x) -> k [N/m]``, x the rack position of the pinion centre [m]: a
:class:`rackdyn.rom.stiffness.fourier.FourierSeries` or a
:class:`rackdyn.rom.stiffness.lookup_table.StiffnessTable`. It never calls a stiffness method.

Dynamic transmission error (DTE) and mesh force
-----------------------------------------------
In the (x along the rack, z up) plane the line of action has the unit vector
n = (cos alpha, sin alpha) (:mod:`rackdyn.meshes.geometry`: the pinion drives uphill, its loaded
flanks
push the rack flanks that face +x). The rack pushes the pinion along +n, i.e. forward and
*up* (the separating force). The compression of the mesh along the line of action is::

    delta = r cos(alpha) theta - cos(alpha) x_c - sin(alpha) (z_c - z_rack)

theta the pinion rotation (positive driving uphill), (x_c, z_c) the motion of the pinion
centre with its carrier, z_rack the rack's vertical irregularity at the pinion, r the pitch
radius (r cos alpha the base radius). The mesh force is::

    F = max(k_m(x) delta + c_m d(delta)/dt, 0) if delta > 0, else 0     (loss of contact)

with x = x_0 + v t + x_c the pinion's rack position. F n acts on the carrier at the pinion
centre (F cos alpha forward, F sin alpha up) and the moment -r cos(alpha) F on the pinion; the
tangential force (the one that holds the grade) is F cos alpha. The generalised forces are
-F d(delta)/dq (virtual work). This one-sided law is the working flank alone: the teeth
separate when delta < 0 and nothing holds the reverse flank.

Both flanks and the backlash (:func:`two_flank_mesh_force`)
-----------------------------------------------------------
The working flank (the pinion flank that drives uphill; it bears on the rack flank on the
downhill side of each tooth space) is loaded in a climb and in a braked descent alike: the
rack pushes the pinion uphill in both. The reverse flank is loaded when the rack must push
the pinion downhill (a climbing vehicle braked harder than gravity decelerates it, or a
dynamic fluctuation larger than the mean). Its line of action is the mirror image,
n_r = (-cos alpha, sin alpha): it also pushes the pinion *up*. With b_n the backlash along the
line of action (:func:`normal_backlash`, b_n = j_t cos alpha for the circumferential backlash
j_t at the pitch line, ISO/TR 10064-2) and dz = z_c - z_rack the pinion centre's vertical
motion relative to the rack pitch line, the reverse flank's compression is::

    delta_r = -r cos(alpha) theta + cos(alpha) x_c - sin(alpha) dz - b_n
            = -delta - 2 sin(alpha) dz - b_n

(lifting the pinion opens both flanks: the backlash along the line of action grows by
2 sin(alpha) dz, the classical change of backlash with centre distance, Dudley, *Handbook of
Practical Gear Design*, 1984, ch. 4). Each flank carries the one-sided law above::

    F_w = mesh_force(delta, delta', k_m(x), c_m)
    F_r = mesh_force(delta_r, delta_r', k_r(x), c_m)

and the resultant on the pinion is (F_w - F_r) cos(alpha) along +x, (F_w + F_r) sin(alpha)
up, and the moment -r cos(alpha) (F_w - F_r). Between the flanks (delta < 0 and delta_r < 0)
the pinion flies free through the backlash. With b_n = inf the reverse flank is never
reached and the law is today's one-sided law exactly. The reverse flank's stiffness: tooth
pairs and rack are symmetric, and with the rack's tooth spaces centred at multiples of p and
its supports at multiples of L from the segment start (the case's geometry), the mirror
image of the working-flank engagement at pinion position x is the engagement at -x, so
k_r(x) = k_m(-x) (:func:`two_flank_mesh_force_at` looks both up in one table). The backlash
shifts the reverse contact by j_t / 2 along the rack, left out (j_t << p).

Mesh damping (case.vehicle.mesh_damping_ratio zeta_m)::

    c_m = 2 zeta_m sqrt(k_0 m_red),   1/m_red = (r cos alpha)^2 / J + 1/m_carrier

k_0 the mean stiffness, J the pinion's equivalent inertia, m_carrier the mass of the body
that carries the pinion (the usual gear-mesh damping model, e.g. Kahraman & Singh 1991).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time

__all__ = [
    "FLANKS",
    "LoopTable",
    "loaded_flank",
    "mesh_damping",
    "mesh_force",
    "mean_stiffness",
    "normal_backlash",
    "reverse_flank_compression",
    "static_flank_compressions",
    "stiffness_range",
    "tabulate_stiffness",
    "table_stiffness",
    "two_flank_mesh_force",
    "two_flank_mesh_force_at",
    "two_flank_mesh_force_table",
    "two_flank_mesh_force_tables",
]

TABLE_POINTS_PER_PERIOD = 65536
"""Grid used by :func:`tabulate_stiffness` to turn a series into a fast periodic table."""


@dataclass(frozen=True, eq=False)
class LoopTable:
    """Fast periodic linear table used inside the time loop (built by tabulate_stiffness).

    Attributes
    ----------
    period : float
        [m].
    step : float
        Grid spacing [m].
    values : numpy.ndarray
        k at 0, step, ..., period (closed: k(period) = k(0)), plus k(step) once more [N/m].
    max_error : float
        Largest |table - evaluate_space| found at the mid-points of the grid [N/m].
    """

    period: float
    step: float
    values: np.ndarray
    max_error: float

    def __post_init__(self):
        grid = self.step * np.arange(self.values.size)
        object.__setattr__(self, "_grid", grid)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        xs = np.asarray(x, float)
        return _table_array(xs.ravel(), self.period, self.step, self.values).reshape(xs.shape)


@njit(cache=True)
def table_stiffness(x: float, period: float, step: float, values: np.ndarray) -> float:
    """k(x) [N/m] of a :class:`LoopTable` (period [m], step [m], values [N/m]): compiled.

    Linear interpolation on the grid 0, step, ..., of x mod period (the lookup of the time
    loop, rackdyn.rom.dynamics.compiled). x mod period as x - floor(x / period) period (in
    [0, period], the end clamped to the last interval): 5.8 against 23 ns a lookup for the
    float remainder ``x % period`` (libm's exact fmod, a loop over the exponents), measured
    on a run's rack positions; the value differs from the exact remainder's by at most a
    rounding of x (1.2e-16 of k measured).
    """
    xm = x - math.floor(x / period) * period
    u = xm / step
    i = int(u)
    if i >= values.size - 1:
        i = values.size - 2
    t = xm - i * step
    return values[i] + (values[i + 1] - values[i]) / step * t


@njit(cache=True)
def _table_array(x, period, step, values):
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = table_stiffness(x[i], period, step, values)
    return out


def tabulate_stiffness(stiffness, points: int = TABLE_POINTS_PER_PERIOD):
    """Return a fast callable k(x) [N/m] for the time loop.

    A stiffness of one mesh per lamella (rackdyn.rom.contact.lamella_mesh.LamellaStiffness)
    gives its table of every lamella (LamellaLoopTable). A stiffness with a ``period``
    attribute (FourierSeries, StiffnessTable) is sampled once by
    its ``evaluate_space`` on ``points`` intervals of one period and interpolated linearly
    (:class:`LoopTable`, error reported in ``max_error``); any other object is called
    through ``evaluate_space`` at every step.
    """
    if not callable(getattr(stiffness, "evaluate_space", None)):
        raise ValueError(
            f"stiffness={stiffness!r} is not allowed; allowed: an object with "
            "evaluate_space(x) -> k [N/m] (FourierSeries, StiffnessTable) or a number in N/m"
        )
    if callable(getattr(stiffness, "lamella_tables", None)):  # one mesh per lamella
        return stiffness.lamella_tables(points)  # rackdyn.rom.contact.lamella_mesh
    period = getattr(stiffness, "period", None)
    if period is None or not (math.isfinite(float(period)) and float(period) > 0.0):
        return stiffness.evaluate_space
    period = float(period)
    sampler = getattr(stiffness, "periodic_samples", None)
    if callable(sampler):  # a FourierSeries: the grid and its midpoints by one inverse FFT
        both = np.asarray(sampler(2 * points), float)
        values, mid = np.append(both[0::2], both[0]), both[1::2]
    else:
        grid = np.linspace(0.0, period, points + 1)
        values = np.asarray(stiffness.evaluate_space(grid), float)
        mid = stiffness.evaluate_space(grid[:-1] + 0.5 * (grid[1] - grid[0]))
    err = float(np.max(np.abs(0.5 * (values[1:] + values[:-1]) - mid)))
    values[-1] = values[0]
    # one extra sample guards x mod P == P (rounding of tiny negative x)
    return LoopTable(period, period / points, np.append(values, values[1]), err)


def mean_stiffness(stiffness) -> float:
    """k_0 [N/m]: the ``k0`` attribute, else the mean of evaluate_space over 0..1 m."""
    k0 = getattr(stiffness, "k0", None)
    if k0 is not None:
        return float(k0)
    return float(np.mean(stiffness.evaluate_space(np.linspace(0.0, 1.0, 4001)[:-1])))


def stiffness_range(stiffness, length: float = 1.2, points: int = 24001) -> tuple[float, float]:
    """(min, max) of k(x) [N/m] over one period (or ``length`` m without a period)."""
    period = float(getattr(stiffness, "period", length) or length)
    k = np.asarray(stiffness.evaluate_space(np.linspace(0.0, period, points)), float)
    return float(k.min()), float(k.max())


def mesh_damping(ratio: float, k0: float, inertia: float, base_radius: float,
                 carrier_mass: float) -> float:
    """Mesh damping c_m = 2 zeta sqrt(k_0 m_red) [N s/m] (see the module docstring).

    Parameters
    ----------
    ratio : float
        zeta_m [-].
    k0 : float
        Mean mesh stiffness [N/m].
    inertia : float
        Pinion equivalent inertia J [kg m^2].
    base_radius : float
        r cos alpha [m].
    carrier_mass : float
        Mass of the pinion's carrier [kg].
    """
    m_red = 1.0 / (base_radius**2 / inertia + 1.0 / carrier_mass)
    return 2.0 * ratio * math.sqrt(k0 * m_red)


@njit(cache=True)
def mesh_force(compression: float, rate: float, stiffness: float, damping: float) -> float:
    """Mesh force F [N] along the line of action with loss of contact (compiled scalar law).

    Parameters
    ----------
    compression : float
        DTE delta [m].
    rate : float
        d delta / dt [m/s].
    stiffness : float
        k_m at the pinion's rack position [N/m].
    damping : float
        c_m [N s/m].

    Returns
    -------
    float
        max(k delta + c delta', 0) where delta > 0, else 0 (module docstring).
    """
    if compression <= 0.0:
        return 0.0
    f = stiffness * compression + damping * rate
    return f if f > 0.0 else 0.0


# ----------------------------------------------------------------------------- both flanks

FLANKS = ("working", "reverse")
"""Flank names: "working" (loaded in a climb and in a braked descent), "reverse"."""


def normal_backlash(circumferential_backlash: float, pressure_angle: float) -> float:
    """Backlash along the line of action b_n = j_t cos(alpha) [m] (ISO/TR 10064-2, spur gears).

    Parameters
    ----------
    circumferential_backlash : float
        j_t at the pitch line [m] (case ``gear.backlash``).
    pressure_angle : float
        alpha [rad].
    """
    return circumferential_backlash * math.cos(pressure_angle)


@njit(cache=True)
def reverse_flank_compression(compression: float, lift: float, backlash: float,
                              sin_alpha: float) -> float:
    """Compression of the reverse flank delta_r = -delta - 2 sin(alpha) dz - b_n [m].

    Parameters
    ----------
    compression : float
        Working-flank DTE delta [m] (module docstring).
    lift : float
        dz = z_c - z_rack: the pinion centre's vertical motion relative to the rack pitch
        line [m] (or its rate [m/s], with ``backlash`` 0, for the rate of delta_r).
    backlash : float
        b_n, along the line of action [m] (:func:`normal_backlash`); inf: no reverse flank.
    sin_alpha : float
        sin of the pressure angle [-].
    """
    return -compression - 2.0 * sin_alpha * lift - backlash


@njit(cache=True)
def two_flank_mesh_force(compression: float, rate: float, lift: float, lift_rate: float,
                         stiffness: float, reverse_stiffness: float, damping: float,
                         backlash: float, sin_alpha: float):
    """Normal forces of both flanks (F_w, F_r) [N], each >= 0 (compiled scalar law).

    The one-sided law :func:`mesh_force` on each flank, the reverse flank's compression from
    :func:`reverse_flank_compression` (module docstring, "Both flanks and the backlash").

    Parameters
    ----------
    compression, rate : float
        Working-flank DTE delta [m] and d delta / dt [m/s].
    lift, lift_rate : float
        Pinion centre's vertical motion relative to the rack pitch line dz [m], d dz / dt
        [m/s].
    stiffness, reverse_stiffness : float
        k_m(x) and k_r(x) = k_m(-x) [N/m].
    damping : float
        c_m [N s/m], the same on both flanks.
    backlash : float
        b_n along the line of action [m]; inf reproduces :func:`mesh_force` exactly (F_r = 0).
    sin_alpha : float
        sin of the pressure angle [-].

    Returns
    -------
    (float, float)
        F_w (working flank) and F_r (reverse flank) [N]. Resultant on the pinion:
        (F_w - F_r) cos(alpha) along +x, (F_w + F_r) sin(alpha) up.
    """
    d_r = reverse_flank_compression(compression, lift, backlash, sin_alpha)
    r_r = reverse_flank_compression(rate, lift_rate, 0.0, sin_alpha)
    return (mesh_force(compression, rate, stiffness, damping),
            mesh_force(d_r, r_r, reverse_stiffness, damping))


@njit(cache=True)
def two_flank_mesh_force_at(x: float, compression: float, rate: float, lift: float,
                            lift_rate: float, damping: float, backlash: float,
                            sin_alpha: float, period: float, step: float,
                            values: np.ndarray):
    """:func:`two_flank_mesh_force` with k_m(x) and k_r(x) = k_m(-x) from a :class:`LoopTable`.

    ``x`` is the pinion's rack position [m], ``period``, ``step`` [m] and ``values`` [N/m] the
    table (:func:`table_stiffness`); the other arguments as in :func:`two_flank_mesh_force`.
    Returns (F_w, F_r) [N].
    """
    f_w, f_r, _ = two_flank_mesh_force_table(x, compression, rate, lift, lift_rate, damping,
                                             backlash, sin_alpha, period, step, values)
    return f_w, f_r


@njit(cache=True, inline="always")
def two_flank_mesh_force_table(x: float, compression: float, rate: float, lift: float,
                               lift_rate: float, damping: float, backlash: float,
                               sin_alpha: float, period: float, step: float,
                               values: np.ndarray):
    """:func:`two_flank_mesh_force_at` that also returns k_m(x): (F_w, F_r [N], k_m [N/m])
    (the time loop's form, rackdyn.rom.dynamics.compiled). k_r(x) = k_m(-x) is looked up only
    when the reverse flank is compressed (mesh_force gives 0 otherwise: the same values).
    :func:`two_flank_mesh_force_tables` with one table and no width factor."""
    return two_flank_mesh_force_tables(x, compression, rate, lift, lift_rate, damping,
                                       backlash, sin_alpha, (period, step, values), values,
                                       1.0)


@njit(cache=True, inline="always")
def two_flank_mesh_force_tables(x: float, compression: float, rate: float, lift: float,
                                lift_rate: float, damping: float, backlash: float,
                                sin_alpha: float, table, reverse_values: np.ndarray,
                                scale: float):
    """Both flanks of one mesh with k_m(x) and k_r(x) from two tables (compiled):
    (F_w, F_r [N], f k_m(x) [N/m]).

    ``table`` = (period [m], step [m], values [N/m]) is the working flank's table k_m
    (:func:`table_stiffness`), ``reverse_values`` the values (same grid) of the table whose mirror
    image is the reverse flank's, k_r(x) = k'(-x) (the same table for a single mesh; for one
    mesh per lamella the lamella whose teeth are the mirror image of this disc's,
    rackdyn.rom.contact.lamella_mesh.mirror_lamellae); ``scale`` f multiplies both flanks'
    stiffness (the contact width factor of the rack's lateral offset,
    rackdyn.rom.contact.lamella_mesh.contact_width_factor; 1 without), ``damping`` [N s/m]
    is taken as given (the caller scales it). The other arguments as in
    :func:`two_flank_mesh_force`.
    """
    period, step, values = table
    k_w = scale * table_stiffness(x, period, step, values)
    f_w = mesh_force(compression, rate, k_w, damping)
    d_r = reverse_flank_compression(compression, lift, backlash, sin_alpha)
    if d_r <= 0.0:
        return f_w, 0.0, k_w
    r_r = reverse_flank_compression(rate, lift_rate, 0.0, sin_alpha)
    k_r = scale * table_stiffness(-x, period, step, reverse_values)
    return f_w, mesh_force(d_r, r_r, k_r, damping), k_w


def loaded_flank(tangential_force: float) -> str:
    """The flank that carries a static tangential force F_t [N] on the pinion (+x: uphill).

    "working" for F_t >= 0 (the rack pushes the pinion uphill: a climb, a braked descent,
    standing braked on the grade), "reverse" for F_t < 0 (the rack must hold the pinion back:
    a climbing vehicle braked harder than gravity decelerates it).
    """
    return FLANKS[0] if tangential_force >= 0.0 else FLANKS[1]


def static_flank_compressions(tangential_force: float, pressure_angle: float, stiffness: float,
                              reverse_stiffness: float, backlash: float,
                              lift: float = 0.0) -> tuple[float, float]:
    """Static compressions (delta, delta_r) [m] of both flanks under a tangential force F_t [N].

    The loaded flank (:func:`loaded_flank`) carries the normal force |F_t| / cos(alpha) at its
    stiffness; the other's compression follows from :func:`reverse_flank_compression`.

    Parameters
    ----------
    tangential_force : float
        F_t on the pinion along +x (uphill) [N].
    pressure_angle : float
        alpha [rad].
    stiffness, reverse_stiffness : float
        k_m and k_r at the pinion's position [N/m].
    backlash : float
        b_n [m] (:func:`normal_backlash`).
    lift : float
        dz [m] (module docstring).
    """
    normal = abs(tangential_force) / math.cos(pressure_angle)
    s = math.sin(pressure_angle)
    if tangential_force >= 0.0:
        delta = normal / stiffness
        return delta, reverse_flank_compression(delta, lift, backlash, s)
    delta_r = normal / reverse_stiffness
    return reverse_flank_compression(delta_r, lift, backlash, s), delta_r


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
