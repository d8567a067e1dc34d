"""Running safety from the wheel-rail forces: the derailment quotient Q/P and Nadal's limit,
the wheel load reduction rate, the wheelset lateral (track-shifting) force and the axle load
transfer of a bogie (docs/theory/indices.md).

Pure, vectorised functions on plain NumPy arrays in SI units: forces in N. Time is always
the *last* axis; any leading axes are treated as a batch (e.g. several wheels, runs or
channels) and are kept in the result. Bad input raises ``ValueError`` naming the argument,
the value and what is allowed."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from rackdyn.rom.analysis.statistics import running_mean
from rackdyn.rom.arrays import broadcastable, finite_array, same_shape

__all__ = [
    "AxleLoadTransfer",
    "axle_load_transfer",
    "derailment_coefficient",
    "max_derailment_coefficient",
    "max_wheelset_lateral_force",
    "nadal_limit",
    "wheel_load_reduction_rate",
    "wheelset_lateral_force",
]


def derailment_coefficient(
    lateral_force, vertical_force, min_vertical_force: float = 0.0, absolute: bool = True
) -> np.ndarray:
    """Derailment coefficient Q/P of each wheel, sample by sample.

    ``Q/P`` with Q the lateral wheel-rail force and P the vertical wheel-rail force of the same
    wheel (Nadal's quantity; the study reports max Q/P < 0.8, docs/theory/indices.md).

    Unloaded wheels: where ``P <= min_vertical_force`` (wheel lifted or nearly so) Q/P is not
    meaningful and NaN is returned; the unloading itself is judged by the wheel load reduction
    rate (which reaches 1 at lift-off). Use NaN-aware reductions (:func:`numpy.nanmax`, or
    :func:`max_derailment_coefficient`).

    Parameters
    ----------
    lateral_force : array_like, shape (..., n)
        Lateral wheel force Q, N.
    vertical_force : array_like, same shape
        Vertical wheel force P, N (compression positive).
    min_vertical_force : float, default 0.0
        Threshold, N, at or below which the wheel counts as unloaded.
    absolute : bool, default True
        Return |Q|/P (direction-free) instead of the signed Q/P.

    Returns
    -------
    numpy.ndarray
        Q/P, dimensionless, NaN for unloaded wheels.
    """
    q = finite_array(lateral_force, "lateral_force")
    p = finite_array(vertical_force, "vertical_force")
    same_shape(q, p, "lateral_force", "vertical_force")
    p_min = float(min_vertical_force)
    if not np.isfinite(p_min) or p_min < 0:
        raise ValueError(f"min_vertical_force must be a finite value >= 0 N, got {p_min!r}")
    loaded = p > p_min
    ratio = np.divide(q, p, out=np.full(q.shape, np.nan), where=loaded)
    return np.abs(ratio) if absolute else ratio


def max_derailment_coefficient(
    lateral_force,
    vertical_force,
    n_window: int | None = None,
    min_vertical_force: float = 0.0,
) -> np.ndarray:
    """Maximum over time of |Q|/P, optionally of its sliding mean.

    ``max_t |Q|/P`` (``n_window=None``), or ``max_t`` of the ``n_window``-sample running mean
    of |Q|/P: EN 14363 evaluates (Y/Q) as a 2 m sliding mean (``n_window =
    samples_for_distance(2.0, v, dt)``). Samples with unloaded wheels are NaN (see
    :func:`derailment_coefficient`) and make the windows containing them NaN; they are skipped
    by the maximum. All-NaN gives NaN.

    Parameters
    ----------
    lateral_force, vertical_force : array_like, shape (..., n)
        Q and P, N.
    n_window : int, optional
        Sliding-mean window, samples.
    min_vertical_force : float, default 0.0
        See :func:`derailment_coefficient`, N.

    Returns
    -------
    numpy.ndarray or float
        Maximum |Q|/P, dimensionless, shape ``(...)``.
    """
    ratio = derailment_coefficient(lateral_force, vertical_force, min_vertical_force, True)
    if ratio.ndim == 0:
        raise ValueError("lateral_force must have a time axis (ndim >= 1)")
    if n_window is not None:
        ratio = running_mean(ratio, n_window, axis=-1)
    return _nanmax_last(ratio)


def _nanmax_last(x: np.ndarray) -> np.ndarray:
    filled = np.where(np.isnan(x), -np.inf, x)
    out = np.max(filled, axis=-1)
    return np.where(np.isneginf(out), np.nan, out)


def wheel_load_reduction_rate(vertical_force, mean_load=None) -> np.ndarray:
    """Wheel load reduction rate ΔP/P̄ of each wheel, sample by sample.

    ``(P̄ - P) / P̄`` with P̄ the mean vertical load of *that wheel in the same run* (on the
    grade, with the mesh's separating force and the axle load transfer in it), as GB 5599
    and EN 14363 reference the dynamic unloading to the quasi-static load of the wheel; 0 at
    the mean, 1 at lift-off, negative when overloaded. (Referencing the static level-track
    load m g / 8 instead would count the static redistribution on the grade as "reduction".)
    Take the maximum over time for the reported value.

    Parameters
    ----------
    vertical_force : array_like, shape (..., n)
        Dynamic vertical wheel force P, N (time on the last axis).
    mean_load : float or array_like, optional
        P̄ [N] (> 0), broadcastable against ``vertical_force``; default the mean of P over
        the last axis (per wheel).

    Returns
    -------
    numpy.ndarray
        ΔP/P̄, dimensionless.
    """
    p = finite_array(vertical_force, "vertical_force")
    if mean_load is None:
        if p.ndim == 0:
            raise ValueError("vertical_force must have a time axis (ndim >= 1)")
        p_mean = p.mean(axis=-1, keepdims=True)
    else:
        p_mean = finite_array(mean_load, "mean_load")
    if np.any(p_mean <= 0):
        raise ValueError(f"mean_load must be > 0 N, got minimum {p_mean.min()}")
    broadcastable(p, p_mean, "vertical_force", "mean_load")
    return (p_mean - p) / p_mean


def nadal_limit(flange_angle: float, friction: float) -> float:
    """Nadal's limit of Q/P for flange climbing (Nadal 1908; EN 14363 background).

    ``(tan delta - mu) / (1 + mu tan delta)`` with delta the flange contact angle [rad] and
    mu the flange friction coefficient [-] (1.34 for 70 deg and mu = 0.3).
    """
    d = float(flange_angle)
    if not (np.isfinite(d) and 0.0 < d < np.pi / 2):
        raise ValueError(f"flange_angle={flange_angle!r} rad is not allowed; allowed: 0 to pi/2")
    mu = float(friction)
    if not (np.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"friction={friction!r} is not allowed; allowed: >= 0")
    t = np.tan(d)
    return float((t - mu) / (1.0 + mu * t))


def wheelset_lateral_force(left_lateral_force, right_lateral_force) -> np.ndarray:
    """Wheelset (axle) lateral force H = Q_L + Q_R, sample by sample.

    The track-shifting force: the sum of the lateral wheel-rail forces of both wheels, each
    taken positive in the same track-lateral direction.

    Parameters
    ----------
    left_lateral_force, right_lateral_force : array_like, shape (..., n)
        Lateral wheel forces, N, same sign convention.

    Returns
    -------
    numpy.ndarray
        H, N.
    """
    q_l = finite_array(left_lateral_force, "left_lateral_force")
    q_r = finite_array(right_lateral_force, "right_lateral_force")
    same_shape(q_l, q_r, "left_lateral_force", "right_lateral_force")
    return q_l + q_r


def max_wheelset_lateral_force(
    left_lateral_force, right_lateral_force, n_window: int | None = None
) -> np.ndarray:
    """Maximum over time of |H| (or of its ``n_window``-sample sliding mean, EN 14363: 2 m).

    Parameters
    ----------
    left_lateral_force, right_lateral_force : array_like, shape (..., n)
        Lateral wheel forces, N.
    n_window : int, optional
        Sliding-mean window, samples (the mean is taken of the signed H, then the absolute
        value).

    Returns
    -------
    numpy.ndarray or float
        max |H|, N, shape ``(...)``.
    """
    h = wheelset_lateral_force(left_lateral_force, right_lateral_force)
    if h.ndim == 0:
        raise ValueError("left_lateral_force must have a time axis (ndim >= 1)")
    if n_window is not None:
        h = running_mean(h, n_window, axis=-1)
    return np.max(np.abs(h), axis=-1)


class AxleLoadTransfer(NamedTuple):
    """Result of :func:`axle_load_transfer`.

    Attributes
    ----------
    difference : numpy.ndarray
        Leading minus trailing wheelset load, N (> 0: the leading wheelset is heavier).
    percent_of_static : numpy.ndarray
        ``100 * difference / static_wheelset_load``, %.
    """

    difference: np.ndarray
    percent_of_static: np.ndarray


def axle_load_transfer(leading_loads, trailing_loads, static_wheelset_load) -> AxleLoadTransfer:
    """Load transfer between the leading and trailing wheelset of a bogie (or vehicle).

    ``ΔP = P_leading - P_trailing`` and ``100 ΔP / P_0``, with P the wheelset loads (sum of
    both wheels' vertical forces) and P_0 the static wheelset load. Sign: ΔP > 0 when the
    leading wheelset carries more than the trailing one.

    Parameters
    ----------
    leading_loads, trailing_loads : array_like, same shape (..., n) or scalars
        Vertical wheelset loads, N.
    static_wheelset_load : float or array_like
        Static wheelset load P_0, N (> 0), broadcastable against the loads.

    Returns
    -------
    AxleLoadTransfer
        ``(difference [N], percent_of_static [%])``.
    """
    p_lead = finite_array(leading_loads, "leading_loads")
    p_trail = finite_array(trailing_loads, "trailing_loads")
    same_shape(p_lead, p_trail, "leading_loads", "trailing_loads")
    p0 = finite_array(static_wheelset_load, "static_wheelset_load")
    if np.any(p0 <= 0):
        raise ValueError(f"static_wheelset_load must be > 0 N, got minimum {p0.min()}")
    broadcastable(p_lead, p0, "leading_loads", "static_wheelset_load")
    diff = p_lead - p_trail
    return AxleLoadTransfer(diff, 100.0 * diff / p0)
