"""Kalker's creep coefficients from the Hertz contact ellipse of a wheel on a rail.

Hertz ellipse (Johnson, *Contact Mechanics*, 1985, section 4.2, eqs. (4.39)-(4.41))
------------------------------------------------------------------------------------
Relative curvatures in the rolling (x) and lateral (y) directions::

    A = (1/R_w + 1/R_rx) / 2,  B = (1/R_wy + 1/R_ry) / 2        (R_rx = inf: a straight rail)

R_w the wheel rolling radius, R_wy the wheel's transverse profile radius (inf for a conical
tread), R_ry the rail head's transverse (crown) radius. With e the eccentricity of the ellipse,
K(e), E(e) the complete elliptic integrals (modulus e) and E* = E / (2 (1 - nu^2)) (equal
materials), Johnson's pressure distribution gives, for the semi-axis a lying along the
direction of the *smaller* curvature (the major axis)::

    B'/A' = ((a/b)^2 E(e) - K(e)) / (K(e) - E(e)),   b/a = sqrt(1 - e^2)     (A' <= B')
    a^3 = 3 N (K(e) - E(e)) / (2 pi A' E* e^2)                              (A' = min(A, B))

(circular limit A = B = 1/(2R): a^3 = 3 N R / (4 E*), the Hertz sphere). The ellipse's shape
a/b depends only on the curvatures; its area ab grows with N^(2/3).

Kalker's coefficients (Kalker 1967, *On the rolling contact of two elastic bodies in the
presence of dry friction*, thesis, Delft, table reprinted in Kalker, *Three-dimensional elastic
bodies in rolling contact*, Kluwer 1990, table E3; Garg & Dukkipati, *Dynamics of Railway
Vehicle Systems*, 1984, table 5.1; Iwnicki (ed.), *Handbook of Railway Vehicle Dynamics*,
2006, table 7.1)::

    f11 = G a b C11,   f22 = G a b C22,   f23 = G (a b)^(3/2) C23,   f33 = G (a b)^2 C33

G = E / (2 (1 + nu)) the shear modulus, a the semi-axis in the rolling direction, b the lateral
one. C_ij is tabulated against g = a/b (rows a/b = 0.1..1, then b/a = 0.9..0.1) for
nu = 0, 0.25, 0.5; this module interpolates linearly in nu and in g (in a/b for a <= b, in
b/a for a > b, the table's own abscissae). Outside the table (a/b < 0.1 or > 10) it refuses.
With ab ~ N^(2/3) the coefficients scale with N^(2/3), N^(2/3), N and N^(4/3)
(:func:`load_exponents`); the time loop applies this scaling per wheel and step
(rackdyn.rom.contact.wheel_rail.creep_forces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.roots import bisect

__all__ = [
    "KALKER_NU",
    "KALKER_TABLE",
    "CreepCoefficients",
    "HertzEllipse",
    "complete_elliptic",
    "creep_coefficients",
    "hertz_ellipse",
    "kalker_table_coefficients",
    "load_exponents",
]

KALKER_NU = np.array([0.0, 0.25, 0.5])
"""Poisson's ratios of the table columns."""

# Rows: g = a/b = 0.1 .. 1.0, then b/a = 0.9 .. 0.1 (a/b = 1/0.9 .. 10). Per coefficient the
# three columns are nu = 0, 0.25, 0.5. Kalker (1967/1990), as reprinted by Garg & Dukkipati
# (1984, table 5.1) and Iwnicki (2006, table 7.1).
_ROWS = (
    # a/b   C11 (0, .25, .5)     C22 (0, .25, .5)     C23 (0, .25, .5)      C33 (0, .25, .5)
    (0.1, 2.51, 3.31, 4.85, 2.51, 2.52, 2.53, 0.334, 0.473, 0.731, 6.42, 8.28, 11.7),
    (0.2, 2.59, 3.37, 4.81, 2.59, 2.63, 2.66, 0.483, 0.603, 0.809, 3.46, 4.27, 5.66),
    (0.3, 2.68, 3.44, 4.80, 2.68, 2.75, 2.81, 0.607, 0.715, 0.889, 2.49, 2.96, 3.72),
    (0.4, 2.78, 3.53, 4.82, 2.78, 2.88, 2.98, 0.720, 0.823, 0.977, 2.02, 2.32, 2.77),
    (0.5, 2.88, 3.62, 4.83, 2.88, 3.01, 3.14, 0.827, 0.929, 1.07, 1.74, 1.93, 2.22),
    (0.6, 2.98, 3.72, 4.91, 2.98, 3.14, 3.31, 0.930, 1.03, 1.18, 1.56, 1.68, 1.86),
    (0.7, 3.09, 3.81, 4.97, 3.09, 3.28, 3.48, 1.03, 1.14, 1.29, 1.43, 1.50, 1.60),
    (0.8, 3.19, 3.91, 5.05, 3.19, 3.41, 3.65, 1.13, 1.25, 1.40, 1.34, 1.37, 1.42),
    (0.9, 3.29, 4.01, 5.12, 3.29, 3.54, 3.82, 1.23, 1.36, 1.51, 1.27, 1.27, 1.27),
    (1.0, 3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63, 1.21, 1.19, 1.16),
    (1 / 0.9, 3.51, 4.22, 5.30, 3.51, 3.81, 4.16, 1.44, 1.59, 1.77, 1.16, 1.11, 1.06),
    (1 / 0.8, 3.65, 4.36, 5.42, 3.65, 3.99, 4.39, 1.58, 1.75, 1.94, 1.10, 1.04, 0.954),
    (1 / 0.7, 3.82, 4.54, 5.58, 3.82, 4.21, 4.67, 1.76, 1.95, 2.18, 1.05, 0.965, 0.852),
    (1 / 0.6, 4.06, 4.78, 5.80, 4.06, 4.50, 5.04, 2.01, 2.23, 2.50, 1.01, 0.892, 0.751),
    (1 / 0.5, 4.37, 5.10, 6.11, 4.37, 4.90, 5.56, 2.35, 2.62, 2.96, 0.958, 0.819, 0.650),
    (1 / 0.4, 4.84, 5.57, 6.57, 4.84, 5.48, 6.31, 2.88, 3.24, 3.70, 0.912, 0.747, 0.549),
    (1 / 0.3, 5.57, 6.34, 7.34, 5.57, 6.40, 7.51, 3.79, 4.32, 5.01, 0.868, 0.674, 0.446),
    (1 / 0.2, 6.96, 7.78, 8.82, 6.96, 8.14, 9.79, 5.72, 6.63, 7.89, 0.828, 0.601, 0.341),
    (1 / 0.1, 10.7, 11.7, 12.9, 10.7, 12.8, 16.0, 12.2, 14.6, 18.0, 0.795, 0.526, 0.228),
)
KALKER_TABLE = np.array(_ROWS)
"""Kalker's table: column 0 a/b, then C11, C22, C23, C33 at nu = 0, 0.25, 0.5 (12 columns)."""


def _table_abscissa(ratio: np.ndarray) -> np.ndarray:
    """The table's own interpolation variable: a/b up to 1, 2 - b/a beyond (monotonic)."""
    r = np.asarray(ratio, float)
    return np.where(r <= 1.0, r, 2.0 - 1.0 / r)


def kalker_table_coefficients(a_over_b: float, nu: float) -> tuple[float, float, float, float]:
    """Kalker's C11, C22, C23, C33 [-] at the semi-axis ratio a/b and Poisson's ratio nu.

    Parameters
    ----------
    a_over_b : float
        a (rolling direction) / b (lateral), 0.1 to 10 (the table's range).
    nu : float
        Poisson's ratio, 0 to 0.5.

    Returns
    -------
    tuple of float
        (C11, C22, C23, C33), linear interpolation in nu and in the table's abscissa (a/b for
        a <= b, b/a for a > b), exact at the table's nodes.
    """
    g = float(a_over_b)
    if not (math.isfinite(g) and 0.1 - 1e-12 <= g <= 10.0 + 1e-9):
        raise ValueError(
            f"a_over_b={a_over_b!r} is not allowed; allowed: 0.1 to 10 (Kalker's table)"
        )
    v = float(nu)
    if not (math.isfinite(v) and 0.0 <= v <= 0.5):
        raise ValueError(f"nu={nu!r} is not allowed; allowed: Poisson's ratio 0 to 0.5")
    xs = _table_abscissa(KALKER_TABLE[:, 0])
    x = float(_table_abscissa(np.array(g)))
    out = []
    for c in range(4):
        cols = KALKER_TABLE[:, 1 + 3 * c : 4 + 3 * c]
        at_g = np.array([np.interp(x, xs, cols[:, j]) for j in range(3)])
        out.append(float(np.interp(v, KALKER_NU, at_g)))
    return out[0], out[1], out[2], out[3]


@dataclass(frozen=True)
class HertzEllipse:
    """Hertz contact ellipse of a wheel on a rail (SI).

    Attributes
    ----------
    a, b : float
        Semi-axes in the rolling and the lateral direction [m].
    load : float
        Normal load N [N] it was computed for.
    eccentricity : float
        e = sqrt(1 - (minor/major)^2) [-].
    approach : float
        Normal approach of the two bodies delta [m] (Johnson eq. (4.41)):
        delta = (3 N / (2 pi E* a_maj)) K(e)... (see :func:`hertz_ellipse`).
    """

    a: float
    b: float
    load: float
    eccentricity: float
    approach: float

    @property
    def a_over_b(self) -> float:
        return self.a / self.b


def _positive(name: str, value: float, allow_inf: bool = False) -> float:
    v = float(value)
    if math.isinf(v) and v > 0 and allow_inf:
        return v
    if not (math.isfinite(v) and v > 0.0):
        extra = " or inf (straight profile)" if allow_inf else ""
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite value > 0{extra}")
    return v


def hertz_ellipse(load: float, wheel_radius: float, wheel_profile_radius: float,
                  rail_profile_radius: float, youngs_modulus: float,
                  poisson_ratio: float) -> HertzEllipse:
    """Semi-axes of the Hertz ellipse of a wheel on a straight rail (Johnson 1985, sec. 4.2).

    Parameters
    ----------
    load : float
        Normal load N [N], > 0.
    wheel_radius : float
        Rolling radius R_w [m].
    wheel_profile_radius : float
        Transverse radius of the wheel tread [m] (inf for a conical tread; a concave worn
        tread is not handled here).
    rail_profile_radius : float
        Transverse (crown) radius of the rail head [m].
    youngs_modulus : float
        E [Pa] of both bodies.
    poisson_ratio : float
        nu of both bodies.

    Returns
    -------
    HertzEllipse
        a along the rolling direction, b lateral; e from
        B'/A' = ((a/b)^2 E(e) - K(e)) / (K(e) - E(e)) (A' <= B' the curvature sums) and the
        major semi-axis from a_maj^3 = 3 N (K - E) / (2 pi A' E* e^2); the approach
        delta = 3 N K(e) / (2 pi a_maj E*) (Johnson eq. (4.41)).
    """
    n = _positive("load", load)
    rw = _positive("wheel_radius", wheel_radius)
    rwy = _positive("wheel_profile_radius", wheel_profile_radius, allow_inf=True)
    rry = _positive("rail_profile_radius", rail_profile_radius, allow_inf=True)
    e_mod = _positive("youngs_modulus", youngs_modulus)
    nu = float(poisson_ratio)
    if not (0.0 <= nu < 0.5):
        raise ValueError(f"poisson_ratio={poisson_ratio!r} is not allowed; allowed: 0 to 0.5")
    curv_x = 0.5 / rw
    curv_y = 0.5 * (1.0 / rwy + 1.0 / rry)
    if curv_y <= 0.0:
        raise ValueError("wheel_profile_radius and rail_profile_radius are both inf: a line "
                         "contact; allowed: a finite rail_profile_radius")
    e_star = e_mod / (2.0 * (1.0 - nu * nu))
    lo, hi = min(curv_x, curv_y), max(curv_x, curv_y)
    ratio = hi / lo
    if ratio < 1.0 + 1e-12:
        major = (3.0 * n / (8.0 * lo * e_star)) ** (1.0 / 3.0)
        approach = major * major * 2.0 * lo
        return HertzEllipse(major, major, n, 0.0, approach)

    def shape(ecc):
        k, e = complete_elliptic(ecc * ecc)
        m = ecc * ecc
        return (e / (1.0 - m) - k) / (k - e) - ratio

    # the Hertz ratio is increasing in the eccentricity (Johnson 1985, fig. 4.3): one root
    ecc = bisect(shape, 1e-6, 1.0 - 1e-14, xtol=1e-15, rtol=1e-14, what="the Hertz ratio")
    m = ecc * ecc
    k, e = complete_elliptic(m)
    major = (3.0 * n * (k - e) / (2.0 * math.pi * lo * e_star * m)) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - m)
    approach = 3.0 * n * k / (2.0 * math.pi * major * e_star)
    # the major axis lies along the direction of the smaller curvature
    a, b = (major, minor) if curv_x <= curv_y else (minor, major)
    return HertzEllipse(a, b, n, float(ecc), float(approach))


_AGM_STEPS = 40  # a bound far above the steps double precision needs


def complete_elliptic(m: float) -> tuple[float, float]:
    """The complete elliptic integrals K(m) and E(m) of the parameter m = e^2 (0 <= m < 1),
    by the arithmetic-geometric mean (DLMF 19.8.5 and 19.8.6; Abramowitz & Stegun 17.6):

        a_0 = 1, b_0 = sqrt(1 - m), c_0 = sqrt(m);  a_{n+1} = (a_n + b_n) / 2,
        b_{n+1} = sqrt(a_n b_n), c_{n+1} = (a_n - b_n) / 2;
        K = pi / (2 a_inf),  E = K (1 - sum_n 2^(n-1) c_n^2).

    Quadratic convergence: 5-6 steps reach double precision for m up to 1 - 1e-14. (Here
    rather than scipy.special.ellipk/ellipe, whose import, 0.3 s of scipy.special, was a
    fifth of the fixed cost of ``rackdyn simulate``; tests/test_kalker.py compares the two.)
    """
    m = float(m)
    if not (0.0 <= m < 1.0):
        raise ValueError(f"m={m!r} is not allowed; allowed: 0 <= m < 1")
    a, b = 1.0, math.sqrt(1.0 - m)
    total, power = 0.5 * m, 0.5  # the n = 0 term 2^-1 c_0^2
    for _ in range(_AGM_STEPS):  # stops when a and b agree to 2 ulp (5-6 steps)
        if a - b <= 4.5e-16 * a:
            break
        c = 0.5 * (a - b)
        a, b = 0.5 * (a + b), math.sqrt(a * b)
        power *= 2.0
        total += power * c * c
    k = math.pi / (2.0 * a)
    return k, k * (1.0 - total)


def load_exponents() -> tuple[float, float, float, float]:
    """Exponents of N in f11, f22, f23, f33: ab ~ N^(2/3) gives (2/3, 2/3, 1, 4/3)."""
    return 2.0 / 3.0, 2.0 / 3.0, 1.0, 4.0 / 3.0


@dataclass(frozen=True)
class CreepCoefficients:
    """Kalker's linear creep coefficients at one normal load (SI).

    Attributes
    ----------
    f11, f22 : float
        Longitudinal, lateral [N].
    f23 : float
        Lateral/spin [N m].
    f33 : float
        Spin [N m^2].
    load : float
        N [N] they hold for (scale with :func:`load_exponents` to another load).
    ellipse : HertzEllipse
    table : tuple of float
        (C11, C22, C23, C33) used.
    """

    f11: float
    f22: float
    f23: float
    f33: float
    load: float
    ellipse: HertzEllipse
    table: tuple[float, float, float, float]


def creep_coefficients(load: float, wheel_radius: float, wheel_profile_radius: float,
                       rail_profile_radius: float, youngs_modulus: float,
                       poisson_ratio: float) -> CreepCoefficients:
    """Kalker's f11, f22, f23, f33 of the contact at the normal load N (module docstring).

    Parameters as :func:`hertz_ellipse`.
    """
    ell = hertz_ellipse(load, wheel_radius, wheel_profile_radius, rail_profile_radius,
                        youngs_modulus, poisson_ratio)
    c11, c22, c23, c33 = kalker_table_coefficients(ell.a_over_b, poisson_ratio)
    shear = float(youngs_modulus) / (2.0 * (1.0 + float(poisson_ratio)))
    ab = ell.a * ell.b
    return CreepCoefficients(
        f11=shear * ab * c11, f22=shear * ab * c22, f23=shear * ab**1.5 * c23,
        f33=shear * ab * ab * c33, load=float(load), ellipse=ell, table=(c11, c22, c23, c33),
    )
