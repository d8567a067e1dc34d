"""Gauss-Legendre quadrature on the unit interval, shared by the tooth-compliance integrals
(:mod:`rackdyn.fem.tooth_compliance`) and the FE line loads and chord read-outs
(:mod:`rackdyn.fem.fe_stiffness`)."""

from __future__ import annotations

import numpy as np

__all__ = ["gauss_unit"]


def gauss_unit(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights of the n-point Gauss-Legendre rule mapped to [0, 1] (weights sum to
    1; exact for polynomials of degree <= 2n - 1; Abramowitz & Stegun 25.4.29)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w
