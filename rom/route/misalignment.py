"""The face load factor K_Hbeta of a pinion yawed against the rack (ISO 6336-1).

A pinion whose axis is yawed by psi in the plane of the track against the rack's teeth (the
rack teeth run square to the track; a frame pinion off the bogie centre, or an axle-mounted
pinion with its wheelset's angle of attack, :meth:`rackdyn.rom.route.alignment.Alignment.
yaw_to_track`) touches the rack first at one edge of the face: across the face width b the
flank lines part by psi b along the track, psi b cos(alpha) along the line of action (alpha
the pressure angle). Taken as the effective mesh misalignment F_beta_y of ISO 6336-1 (no
running-in allowance y_beta: a conservative choice), the face load factor is ISO 6336-1's

    K_Hbeta = 1 + F_beta_y c_gamma_beta / (2 w_m)            while that is <= 2,
    K_Hbeta = sqrt(2 F_beta_y c_gamma_beta / w_m)             otherwise (contact on part of b),

w_m = F / b the mean line load and c_gamma_beta the mesh stiffness per unit face width
(ISO 6336-1:2006, the face load factor by method C and the mesh stiffness c_gamma_beta =
0.85 c_gamma_alpha; clause not confirmed). Here c_gamma_beta is the mesh stiffness the
dynamics uses, per unit face width, times 0.85 (:data:`BETA_STIFFNESS_RATIO`), and the force
is the normal mesh force with the misalignment measured along the line of action: deflection
and load in the same direction (ISO writes w_m with the transverse tangential force F_t; the two
differ by cos(alpha), 6 % at 20 degrees). The linear load distribution across the face behind
the formula is the standard's model, not a result of this package.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BETA_STIFFNESS_RATIO", "face_load_factor", "mesh_misalignment"]

BETA_STIFFNESS_RATIO = 0.85
"""c_gamma_beta / c_gamma_alpha of ISO 6336-1 [-] (clause not confirmed)."""


def mesh_misalignment(yaw, face_width: float, pressure_angle: float) -> np.ndarray:
    """F_beta_y = |psi| b cos(alpha) [m]: the flank lines' separation across the face along the
    line of action for a yaw psi [rad] of the pinion against the rack (module docstring)."""
    return np.abs(np.asarray(yaw, dtype=float)) * float(face_width) * np.cos(pressure_angle)


def face_load_factor(misalignment, line_load, mesh_stiffness_per_width) -> np.ndarray:
    """K_Hbeta of ISO 6336-1 (module docstring).

    Parameters
    ----------
    misalignment : float or array_like
        F_beta_y [m] (:func:`mesh_misalignment`).
    line_load : float or array_like
        w_m = F / b [N/m] (> 0).
    mesh_stiffness_per_width : float
        c_gamma_beta [N/m per m of face width, i.e. N/m^2] (> 0).
    """
    f = np.asarray(misalignment, dtype=float)
    w = np.asarray(line_load, dtype=float)
    c = float(mesh_stiffness_per_width)
    if np.any(w <= 0.0) or not c > 0.0:
        raise ValueError(f"line_load ({line_load!r}) and mesh_stiffness_per_width ({c!r}) must "
                         "be > 0")
    ratio = f * c / w
    return np.where(ratio <= 2.0, 1.0 + ratio / 2.0, np.sqrt(2.0 * ratio))
