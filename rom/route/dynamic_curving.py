"""A route section's curve in the dynamics: the run's curve and its curving figures.

:func:`section_curve` turns a section's circular curve and cant into the
rackdyn.rom.dynamics.curve.TrackCurve its run takes (the curvature and the cant angle in the
vehicle's frame); :func:`curving_figures` reads the run's histories for the figures that sit
beside the quasi-static ones of rackdyn.rom.route.section_geometry (Heumann's rigid bogie):

* ``leading_angle_of_attack_dynamic_mrad``: the leading wheelset's yaw to its track tangent,
  positive with its front towards the outer rail, mean over the run [mrad];
* ``leading_flange_force_dynamic_N``: the outer rail on the leading wheelset's outer flange,
  towards the curve's centre, mean [N] (Heumann's Y_1);
* ``trailing_flange_force_dynamic_N``: the inner rail on the trailing wheelset's (of the
  leading bogie) inner flange, outwards, mean [N] (Heumann's Y_2);
* ``leading_outer_derailment_ratio_dynamic``: Y/Q of the leading outer wheel, its lateral
  force on the rail outwards over its vertical force, mean [-] (beside
  ``leading_outer_derailment_ratio_quasi_static``);
* ``leading_track_shift_force_dynamic_N``: the leading wheelset's sum Y (both wheels' lateral
  forces on the rails), outwards, mean [N];
* ``flange_force_max_dynamic_N`` and ``track_shift_force_max_dynamic_N``: the largest |F_fl|
  of any wheel and the largest |sum Y| of any wheelset over the run [N] (instantaneous).

The leading wheelset is the front one in the direction of travel (wheelset 1 climbing,
wheelset 4 descending: the vehicle's x points uphill). On straight track the figures that need
an outer rail are NaN.

Curve in the vehicle's frame: the route's chainage runs in the direction of travel, the
vehicle's x uphill; running downhill (direction d = -1) the two are opposite, and a curve to
the left along the chainage turns to the right in the vehicle's frame, its cant banks to the
right too: kappa_vehicle = d kappa, phi_vehicle = d phi. The cant angle is the small-angle
phi = u / b_c (cant height over the contact distance, as the route's cant deficiency
a_q = g I / b_c, rackdyn.rom.route.alignment). The section's circular curve
(:func:`section_curve`) names the outer rail of the figures; the run itself takes the track
along it (:func:`section_alignment`), transitions included.

The track along a run in the vehicle's frame (:func:`section_alignment`): the route's grade
angle theta(c), curvature kappa(c) and cant angle u(c) / b_c along the chainage c become
f_vehicle(X) = d f(c_0 + d X) along the run's track coordinate X = s + x
(rackdyn.rom.dynamics.alignment; c_0 the chainage at the run's start, where the car body's
centre is at t = 0, so that X = 0 there): a vertical curve's gradual change of grade and a
transition's ramps of curvature and cant in the run itself. The run's system takes the curve
at its start as its constant TrackCurve (its statics are the steady curving there), the
alignment the differences along the run.
"""

from __future__ import annotations

import math

import numpy as np
from rackdyn.meshes.route import Section
from rackdyn.rom.dynamics.alignment import TrackAlignment
from rackdyn.rom.dynamics.curve import TrackCurve
from rackdyn.rom.route.alignment import Alignment, PiecewiseLinear

__all__ = ["CURVING_VARIABLES", "GRADE_REACH_M", "curving_figures", "section_alignment",
           "section_curve"]

GRADE_REACH_M = 10.0
"""Track beyond a run's ends [m] whose grade, curvature and cant the run takes (the vehicle's
axles reach 6.1 m from the car body's centre on the default case; beyond, each law stays at
its last value)."""

CURVING_VARIABLES = ("wheelset_yaw", "flange_force", "wheel_lateral_force",
                     "wheel_vertical_force")
"""The variables :func:`curving_figures` reads (a run records them with ``channels=``)."""


def section_curve(section: Section, contact_distance: float, direction: int = 1) -> TrackCurve:
    """The constant curve a section's run takes (module docstring).

    Parameters
    ----------
    section : rackdyn.meshes.route.Section
        Its ``curvature`` [1/m, + left along the chainage] and ``cant`` [m, the outer rail's
        height].
    contact_distance : float
        b_c [m] (rackdyn.rom.route.alignment.Alignment.contact_distance).
    direction : int
        d: +1 the vehicle's x along the chainage (climbing), -1 against it (descending).
    """
    if direction not in (1, -1):
        raise ValueError(f"direction={direction!r} is not allowed; allowed: 1 or -1")
    kappa = float(section.curvature)
    if kappa == 0.0:
        return TrackCurve(0.0, 0.0)
    phi = math.copysign(float(section.cant) / float(contact_distance), kappa)
    return TrackCurve(direction * kappa, direction * phi)


def section_alignment(al: Alignment, start: float, length: float, grade: float,
                      direction: int = 1) -> tuple[TrackCurve, TrackAlignment | None]:
    """The run's base curve and its alignment in the vehicle's frame (module docstring): the
    curve and cant at the run's start, and the grade, curvature and cant along the run where
    they vary within :data:`GRADE_REACH_M` of it (None where nothing varies: the run is the
    constant one, bit for bit).

    Parameters
    ----------
    al : rackdyn.rom.route.alignment.Alignment
        The route's geometry (theta(c) [rad], kappa(c) [1/m], u(c) [m] along the chainage).
    start, length : float
        Chainage of the run's start [m] and the chainage it covers [m].
    grade : float
        The run's base grade |i| [-] (its system's, rackdyn.rom.dynamics.simulate).
    direction : int
        d: +1 climbing, -1 descending.
    """
    if direction not in (1, -1):
        raise ValueError(f"direction={direction!r} is not allowed; allowed: 1 or -1")
    lo, hi = start - GRADE_REACH_M, start + length + GRADE_REACH_M
    d = float(direction)

    def law(f, knots, base):
        """f in the vehicle's frame over the run's reach, or None where it is ``base``."""
        inside = knots[(knots > lo) & (knots < hi)]
        c = np.concatenate([[lo], inside, [hi]])
        values = d * np.asarray(f(c), float)
        if np.allclose(values, base, rtol=0.0, atol=1e-12):
            return None
        x = d * (c - start)
        order = np.argsort(x)
        return PiecewiseLinear(x[order], values[order])

    b = al.contact_distance
    kappa0 = d * float(al.curvature(start))
    phi0 = d * float(al.cant(start)) / b
    curve = TrackCurve(kappa0, phi0)
    laws = (law(al.grade_angle, al.grade_angle.knots, math.atan(abs(float(grade)))),
            law(al.curvature, al.curvature.knots, kappa0),
            law(lambda c: al.cant(c) / b, al.cant.knots, phi0))
    if all(x is None for x in laws):
        return curve, None
    return curve, TrackAlignment(*laws)


def _series(hist, variable: str, **coords) -> np.ndarray:
    return np.asarray(hist[variable].sel(**coords).values, dtype=float)


def curving_figures(hist, curve: TrackCurve, direction: int = 1,
                    select=None) -> dict[str, float]:
    """The run's curving figures (module docstring) from its histories ``hist`` (an
    xarray.Dataset with :data:`CURVING_VARIABLES`) on ``curve`` (in the vehicle's frame),
    travelling in ``direction`` d; the means over the samples ``select`` (a boolean mask over
    time: the vehicle on the circular part) where given and not empty, else over the run."""
    if select is not None and np.any(select):
        hist = hist.isel(time=np.flatnonzero(select))
    lead, trail = (1, 2) if direction == 1 else (4, 3)
    fl = np.asarray(hist["flange_force"].values, dtype=float)
    y = hist["wheel_lateral_force"]
    sum_y = np.asarray(y.sum("side").values, dtype=float)
    out = {"flange_force_max_dynamic_N": float(np.max(np.abs(fl))) if fl.size else math.nan,
           "track_shift_force_max_dynamic_N": float(np.max(np.abs(sum_y))) if sum_y.size
           else math.nan}
    nan_keys = ("leading_angle_of_attack_dynamic_mrad", "leading_flange_force_dynamic_N",
                "trailing_flange_force_dynamic_N", "leading_outer_derailment_ratio_dynamic",
                "leading_track_shift_force_dynamic_N")
    if curve.curvature == 0.0:
        out.update(dict.fromkeys(nan_keys, math.nan))
        return out
    sign = 1.0 if curve.curvature > 0.0 else -1.0  # +1: centre on +y (left), outer rail right
    outer, inner = ("right", "left") if sign > 0 else ("left", "right")
    yaw = _series(hist, "wheelset_yaw", wheelset=lead)
    out["leading_angle_of_attack_dynamic_mrad"] = 1e3 * float(np.mean(-direction * sign * yaw))
    # flange_force is the force on the rail (+y): the rail on the flange is its negative
    out["leading_flange_force_dynamic_N"] = float(np.mean(
        -sign * _series(hist, "flange_force", wheelset=lead, side=outer)))
    out["trailing_flange_force_dynamic_N"] = float(np.mean(
        sign * _series(hist, "flange_force", wheelset=trail, side=inner)))
    y_out = -sign * _series(hist, "wheel_lateral_force", wheelset=lead, side=outer)
    q_out = _series(hist, "wheel_vertical_force", wheelset=lead, side=outer)
    out["leading_outer_derailment_ratio_dynamic"] = float(np.mean(y_out / q_out))
    out["leading_track_shift_force_dynamic_N"] = float(np.mean(
        -sign * np.asarray(y.sel(wheelset=lead).sum("side").values, dtype=float)))
    return out
