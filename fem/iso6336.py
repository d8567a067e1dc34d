"""ISO 6336-1 method B tooth stiffness: single stiffness c' and mesh stiffness c_gamma.

This is the stiffness a multibody code's gear-pair force element uses: it knows the number of
tooth pairs in contact, but nothing of rim or rack-support flexibility.

Formulas (ISO 6336-1:2019, clause 9, method B; docs/theory/stiffness.md)
-------------------------------------------------------------
* q' = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2 + C8 x1^2 + C9 x2^2
  [mm um / N] with the virtual (normal-section) tooth numbers z_n = z / (cos^2 beta_b cos beta).
  A rack has z_n2 -> infinity.
* c'_th = 1 / q' [N / (mm um)]
* c' = c'_th C_M C_R C_B cos beta, C_M = 0.8 (solid disc gears), C_R = 1 (solid wheel body),
  C_B = [1 + 0.5 (1.2 - h_fP/m_n)] [1 - 0.02 (20 deg - alpha_Pn)].
* c_gamma_alpha = c' (0.75 eps_alpha + 0.25)  (for eps_alpha >= 1.2; ISO 6336-1 eq. 9.3),
  c_gamma_beta = 0.85 c_gamma_alpha (helical gears, eq. 9.4).

Validity: ISO states the q' fit for 0 <= beta <= 45 deg, x1 >= x2, -0.5 <= x1 + x2 <= 2.0 and
basic-rack profiles close to the standard (alpha_Pn around 20 deg). The rack-pinion default
(alpha = 14 deg) lies outside the pressure-angle range the fit was made for: C_B's
pressure-angle term is ISO's own correction, but the result is an estimate, and the comparison
with the potential-energy and FE methods is the point of computing it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Q_COEFFICIENTS",
    "IsoStiffness",
    "virtual_teeth",
    "flexibility_q",
    "iso_single_stiffness",
    "engagement_stiffness_curve",
    "iso_stiffness_for_case",
    "iso_curve",
]

#: C1..C9 of ISO 6336-1 method B (table 9.1) [mm um / N].
Q_COEFFICIENTS = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529,
                  0.00182)

#: 1 N/(mm um) in SI (N/m per metre of face width): 1 N / (1e-3 m * 1e-6 m) = 1e9 N/m^2.
N_PER_MM_UM = 1e9


def virtual_teeth(teeth: float, helix_angle: float, pressure_angle: float) -> float:
    """Virtual tooth number z_n = z / (cos^2 beta_b cos beta) (ISO 6336-1 eq. 9.8).

    ``teeth = inf`` (a rack) gives ``inf``. Angles in rad.
    """
    if teeth <= 0:
        raise ValueError(f"teeth = {teeth!r}: must be > 0 (inf for a rack)")
    beta_b = math.asin(math.sin(helix_angle) * math.cos(pressure_angle))
    return teeth / (math.cos(beta_b) ** 2 * math.cos(helix_angle))


def flexibility_q(zn1: float, zn2: float, x1: float, x2: float) -> float:
    """Minimum single-pair flexibility q' [mm um / N] of ISO 6336-1 eq. 9.7."""
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = Q_COEFFICIENTS
    inv1 = 0.0 if math.isinf(zn1) else 1.0 / zn1
    inv2 = 0.0 if math.isinf(zn2) else 1.0 / zn2
    return (c1 + c2 * inv1 + c3 * inv2 + c4 * x1 + c5 * x1 * inv1 + c6 * x2 + c7 * x2 * inv2
            + c8 * x1**2 + c9 * x2**2)


@dataclass(frozen=True)
class IsoStiffness:
    """ISO 6336-1 method B stiffness values.

    Attributes
    ----------
    q : mm um / N -- flexibility q'
    single_theoretical : N/(mm um) -- c'_th
    single : N/(mm um) -- c'
    mesh_alpha : N/(mm um) -- c_gamma_alpha
    mesh_beta : N/(mm um) -- c_gamma_beta = 0.85 c_gamma_alpha
    c_b : basic rack factor C_B
    contact_ratio : eps_alpha used
    face_width : m
    """

    q: float
    single_theoretical: float
    single: float
    mesh_alpha: float
    mesh_beta: float
    c_b: float
    contact_ratio: float
    face_width: float

    @property
    def single_pair_stiffness(self) -> float:
        """c' b in N/m (stiffness of one pair over the face width)."""
        return self.single * N_PER_MM_UM * self.face_width

    @property
    def mean_mesh_stiffness(self) -> float:
        """c_gamma_alpha b in N/m (mean mesh stiffness)."""
        return self.mesh_alpha * N_PER_MM_UM * self.face_width


def iso_single_stiffness(
    teeth1: float,
    teeth2: float,
    shift1: float,
    shift2: float,
    pressure_angle: float,
    helix_angle: float,
    dedendum_coefficient: float,
    contact_ratio: float,
    face_width: float,
    c_m: float = 0.8,
    c_r: float = 1.0,
) -> IsoStiffness:
    """c', c'_th and c_gamma of a gear pair by ISO 6336-1 method B.

    Parameters
    ----------
    teeth1, teeth2 : tooth numbers (``math.inf`` for a rack)
    shift1, shift2 : profile shift coefficients x1, x2
    pressure_angle : rad -- normal pressure angle of the basic rack alpha_Pn
    helix_angle : rad -- beta
    dedendum_coefficient : h_fP / m_n of the basic rack
    contact_ratio : transverse contact ratio eps_alpha
    face_width : m -- b
    c_m, c_r : ISO correction factors (0.8 and 1 for solid gears)
    """
    for name, value in (("pressure_angle", pressure_angle), ("helix_angle", helix_angle),
                        ("contact_ratio", contact_ratio), ("face_width", face_width)):
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be finite")
    if not 0 <= helix_angle < math.radians(45.0) + 1e-12:
        raise ValueError(f"helix_angle = {helix_angle!r} rad: must be in [0, 45 deg]")
    if contact_ratio < 1.0:
        raise ValueError(f"contact_ratio = {contact_ratio!r}: must be >= 1")
    if face_width <= 0:
        raise ValueError(f"face_width = {face_width!r} m: must be > 0")
    zn1 = virtual_teeth(teeth1, helix_angle, pressure_angle)
    zn2 = virtual_teeth(teeth2, helix_angle, pressure_angle)
    q = flexibility_q(zn1, zn2, shift1, shift2)
    c_th = 1.0 / q
    c_b = (1.0 + 0.5 * (1.2 - dedendum_coefficient)) * (
        1.0 - 0.02 * (20.0 - math.degrees(pressure_angle)))
    c_single = c_th * c_m * c_r * c_b * math.cos(helix_angle)
    c_gamma = c_single * (0.75 * contact_ratio + 0.25)
    return IsoStiffness(q, c_th, c_single, c_gamma, 0.85 * c_gamma, c_b, contact_ratio,
                        face_width)


def engagement_stiffness_curve(pairs_in_contact, iso: IsoStiffness, mode: str = "mean"):
    """Engagement-only mesh stiffness k_m(x) [N/m] from the number of pairs in contact.

    ``mode = "mean"`` (default): each pair carries c_gamma_alpha b / eps_alpha, so the curve
    switches between n and n+1 pair levels and its mean over a pitch is exactly
    c_gamma_alpha b, ISO's mean mesh stiffness for dynamics. ``mode = "single"``: each pair
    carries c' b (ISO's single stiffness, the maximum of one pair); the mean is then
    eps_alpha c' b, which ISO's 0.75 eps_alpha + 0.25 rule says overstates the mean.
    """
    n = np.asarray(pairs_in_contact, dtype=float)
    if mode == "mean":
        per_pair = iso.mean_mesh_stiffness / iso.contact_ratio
    elif mode == "single":
        per_pair = iso.single_pair_stiffness
    else:
        raise ValueError(f"mode = {mode!r}: must be 'mean' or 'single'")
    return n * per_pair


def iso_stiffness_for_case(case) -> IsoStiffness:
    """ISO 6336-1 method B stiffness of the case's pinion on its rack (z_2 = inf, x_2 = 0).

    The basic-rack dedendum h_fP/m_n is the case's (h_a* + c*); the contact ratio is the one
    the geometry uses (limited path of contact by default).
    """
    from rackdyn.meshes.geometry import pinion_rack_geometry

    g = case.gear
    geo = pinion_rack_geometry(case)
    return iso_single_stiffness(
        teeth1=g.pinion_teeth, teeth2=math.inf, shift1=g.profile_shift_coefficient, shift2=0.0,
        pressure_angle=g.pressure_angle, helix_angle=g.helix_angle,
        dedendum_coefficient=g.addendum_coefficient + g.clearance_coefficient,
        contact_ratio=geo.contact_ratio, face_width=g.face_width,
    )


def iso_curve(case, span: str = "bay", positions=None, n_positions=None, bay=None,
              mode: str = "mean", missing_teeth=()):
    """Engagement-only mesh stiffness curve (what a gear-pair force element sees).

    It switches with the number of pairs in contact and knows no rack supports; see
    :func:`engagement_stiffness_curve` for ``mode``. ``missing_teeth``: rack tooth indices
    whose pairs carry nothing (0 where no pair is left).

    The rack enters only as z_2 = infinity and its flank (h_fP / m in C_B), so a ladder rack
    (Riggenbach) gets the curve of a Strub rack of the same pitch and flank. What the
    engagement-only element misses there: the rung is a short beam between two cheeks, not
    a tooth on a solid bar (its bending, shear and torsion between the cheeks, which ISO's
    q' for solid gear bodies does not describe), and the cheeks' own deflection on the
    supports (the modulation at 1/L); both are in the analytical and FE methods
    (:mod:`rackdyn.fem.ladder`, :mod:`rackdyn.meshes.ladder_mesh`).
    """
    from rackdyn.meshes.geometry import contact_states, pinion_rack_geometry

    from .curve import StiffnessCurve, positions_for

    geo = pinion_rack_geometry(case)
    X = positions_for(geo, case.stiffness.positions_per_pitch, span, positions, n_positions,
                      bay)
    cs = contact_states(geo, X)
    active = cs.active & ~np.isin(cs.tooth, np.asarray(missing_teeth, dtype=int))
    iso = iso_stiffness_for_case(case)
    n = active.sum(axis=1)
    k_mesh = engagement_stiffness_curve(n, iso, mode)
    per_pair = np.where(n > 0, k_mesh / np.maximum(n, 1), 0.0)
    pair_k = np.where(active, per_pair[:, None], 0.0)
    share = np.where(active, 1.0 / np.maximum(n, 1)[:, None], 0.0)
    meta = {"method": f"ISO 6336-1 method B, mode {mode}", "case": case.source,
            "c_prime_N_per_mm_um": iso.single, "c_gamma_alpha_N_per_mm_um": iso.mesh_alpha,
            "contact_ratio": iso.contact_ratio}
    return StiffnessCurve("iso", X, k_mesh, pair_k, share, n, geo.pitch, case.supports.spacing,
                          meta)
