"""Analytical potential-energy mesh stiffness of the pinion-rack pair (docs/theory/stiffness.md).

Single pair: 1/k = 1/k_h + (1/k_b + 1/k_s + 1/k_a + 1/k_f)_pinion + (1/k_b + 1/k_s + 1/k_a)_rack
+ c_body, with the tooth terms of :mod:`rackdyn.fem.tooth_compliance` and the rack-body term of
:mod:`rackdyn.fem.rack_beam`. A ladder rack (Riggenbach) has rungs in place of milled teeth:
its rack terms are the rung's section terms plus the rung's bending, shear and torsion as a
beam between the cheeks, and its body is the two cheeks (:mod:`rackdyn.fem.ladder`). Mesh: all
pairs in contact share one transmission error; the rack body couples them (a pair's load
deflects the rack under its neighbour), so the mesh stiffness is ``1^T C^-1 1`` with C the full
compliance matrix of the loaded contacts (:mod:`rackdyn.fem.load_sharing`). The pinion-rim
coupling between neighbouring teeth is not in the analytical model (Sainsot's foundation term is
per tooth); the FE model has it.

Everything is vectorised over positions: the per-pair terms are array expressions over
(positions x pairs), the rack body is one small dense flexibility matrix built once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.case import Case
from rackdyn.meshes.geometry import PinionRackGeometry, contact_states, pinion_rack_geometry
from rackdyn.meshes.rack_systems import is_ladder, ladder_geometry

from .curve import StiffnessCurve, positions_for
from .ladder import RungSection, ladder_body_beam, rung_compliance, rung_section
from .load_sharing import mesh_stiffness_from_compliance
from .rack_beam import RackBeam, build_rack_beam
from .tooth_compliance import (
    hertz_compliance,
    pinion_tooth_compliance,
    rack_tooth_compliance,
    sainsot_fillet_compliance,
)

__all__ = ["PairCompliance", "pair_compliance", "rack_rung", "rack_body_beam",
           "analytical_curve", "contact_compliance_matrix"]


@dataclass(frozen=True)
class PairCompliance:
    """Compliance terms (m/N) of the pairs, arrays of shape (n_positions, n_pairs)."""

    pinion_bending: np.ndarray
    pinion_shear: np.ndarray
    pinion_axial: np.ndarray
    pinion_fillet: np.ndarray
    rack_bending: np.ndarray
    rack_shear: np.ndarray
    rack_axial: np.ndarray
    hertz: float
    rack_beam: np.ndarray | float = 0.0  # ladder: the rung between the cheeks (0: milled teeth)

    @property
    def local(self) -> np.ndarray:
        """Sum of every term but the rack body (m/N)."""
        return (self.pinion_bending + self.pinion_shear + self.pinion_axial + self.pinion_fillet
                + self.rack_bending + self.rack_shear + self.rack_axial + self.hertz
                + self.rack_beam)


def pair_compliance(geo: PinionRackGeometry, youngs_modulus: float, poisson_ratio: float,
                    pinion_radius, rack_height, rung: RungSection | None = None
                    ) -> PairCompliance:
    """Tooth and contact compliances at contact radius ``pinion_radius`` (m) on the pinion and
    height ``rack_height`` (m) above the rack root line (arrays of the same shape).

    ``rung``: a ladder rack's rung (:func:`rackdyn.fem.ladder.rung_section`); its section
    terms take the rack tooth's place and ``rack_beam`` holds its bending, shear and torsion
    between the cheeks. None: a milled tooth on a bar (``rack_beam`` 0).
    """
    E, nu, L = youngs_modulus, poisson_ratio, geo.face_width
    rho = np.maximum(np.asarray(pinion_radius, dtype=float), geo.base_radius)
    pb, ps, pa = pinion_tooth_compliance(rho, geo.base_radius, geo.root_radius,
                                         geo.base_half_angle, E, nu, L)
    pf = sainsot_fillet_compliance(rho, geo.base_radius, geo.root_radius, geo.base_half_angle,
                                   geo.bore_radius, E, L)
    h = np.maximum(np.asarray(rack_height, dtype=float), 1e-6)
    if rung is not None:
        h = np.minimum(h, rung.depth * (1.0 - 1e-9))
        rc = rung_compliance(rung, h, E, nu)
        return PairCompliance(pb, ps, pa, pf, rc.section_bending, rc.section_shear,
                              rc.section_axial, hertz_compliance(E, nu, L), rc.beam_total)
    rb, rs, ra = rack_tooth_compliance(h, geo.pitch, geo.dedendum, geo.pressure_angle, E, nu, L)
    return PairCompliance(pb, ps, pa, pf, rb, rs, ra, hertz_compliance(E, nu, L))


def rack_rung(case: Case, geo: PinionRackGeometry | None = None) -> RungSection | None:
    """The case's rung for a ladder rack (:func:`rackdyn.fem.ladder.rung_section`), else None."""
    if not is_ladder(case):
        return None
    geo = geo or pinion_rack_geometry(case)
    return rung_section(geo, ladder_geometry(case, geo))


def rack_body_beam(case: Case, geo: PinionRackGeometry | None = None) -> RackBeam:
    """The supported rack bar of the case (see :mod:`rackdyn.fem.rack_beam`); for a ladder
    rack its two cheeks (:func:`rackdyn.fem.ladder.ladder_body_beam`)."""
    geo = geo or pinion_rack_geometry(case)
    if is_ladder(case):
        return ladder_body_beam(case, geo)
    sup = case.supports
    return build_rack_beam(
        length=geo.rack_length, height=geo.rack_base_height, face_width=geo.face_width,
        axis_y=geo.rack_root_y - geo.rack_base_height / 2.0,
        support_positions=geo.support_positions, patch_length=sup.patch_length,
        youngs_modulus=case.material.youngs_modulus, poisson_ratio=case.material.poisson_ratio,
        vertical_stiffness=sup.vertical_stiffness,
        longitudinal_stiffness=sup.longitudinal_stiffness,
    )


def contact_compliance_matrix(beam: RackBeam, geo: PinionRackGeometry, contact_x, contact_y,
                              active):
    """Rack-body compliance matrix (n, k, k) of the contacts, segment-aware.

    Contacts beyond the segment load the neighbouring identical segment (position taken modulo
    the segment length); contacts on different segments do not interact.
    """
    seg = np.floor(contact_x / geo.rack_length)
    local_x = np.clip(contact_x - seg * geo.rack_length, 0.0, geo.rack_length)
    B = beam.compliance_matrix(local_x, contact_y, geo.pressure_angle)
    same = (seg[:, :, None] == seg[:, None, :]) & active[:, :, None] & active[:, None, :]
    return np.where(same, B, 0.0)


def analytical_curve(case: Case, span: str = "bay", positions=None, n_positions=None,
                     bay=None, include_rack_body: bool = True,
                     missing_teeth=()) -> StiffnessCurve:
    """Mesh stiffness k_m(x) by the potential-energy method.

    Parameters
    ----------
    case : the case
    span : "bay" (one support bay) or "segment" (the whole rack segment)
    positions : optional explicit pinion positions (m); overrides span
    n_positions : number of positions (default: case.stiffness.positions_per_pitch per pitch)
    bay : support bay index for span="bay"
    include_rack_body : False drops the beam-on-supports term (engagement and teeth only)
    missing_teeth : rack tooth indices k (as :func:`~rackdyn.meshes.geometry.contact_states`
        numbers them) that are broken off: their pairs carry nothing. Where no pair is left in
        contact the mesh stiffness is 0.
    """
    geo = pinion_rack_geometry(case)
    X = positions_for(geo, case.stiffness.positions_per_pitch, span, positions, n_positions,
                      bay)
    cs = contact_states(geo, X)
    active = cs.active & ~np.isin(cs.tooth, np.asarray(missing_teeth, dtype=int))
    E, nu = case.material.youngs_modulus, case.material.poisson_ratio
    pc = pair_compliance(geo, E, nu, cs.pinion_radius, cs.rack_height, rack_rung(case, geo))
    local = np.where(active, pc.local, np.inf)
    if include_rack_body:
        B = contact_compliance_matrix(rack_body_beam(case, geo), geo, cs.contact_x,
                                      cs.contact_y, active)
    else:
        B = np.zeros(active.shape + (active.shape[1],))
    C = B + np.einsum("ni,ij->nij", np.where(active, pc.local, 0.0), np.eye(B.shape[1]))
    rows = active.any(axis=1)
    if rows.all():
        k_mesh, share = mesh_stiffness_from_compliance(C, active)
    else:  # a missing tooth leaves positions without contact
        k_mesh, share = np.zeros(len(X)), np.zeros(active.shape)
        if rows.any():
            k_mesh[rows], share[rows] = mesh_stiffness_from_compliance(C[rows], active[rows])
    body_diag = np.diagonal(B, axis1=1, axis2=2)
    pair_k = np.where(active, 1.0 / (local + body_diag), 0.0)
    meta = {
        "method": "analytical potential energy",
        "case": case.source,
        "span": span if positions is None else "explicit",
        "rack_body": include_rack_body,
        "supports": "rigid" if math.isinf(case.supports.vertical_stiffness) else "elastic",
    }
    if is_ladder(case):
        meta["rack"] = "ladder (rungs between two cheeks)"
    if len(missing_teeth):
        meta["missing_teeth"] = [int(k) for k in missing_teeth]
    return StiffnessCurve("analytical", X, k_mesh, pair_k, share, active.sum(axis=1),
                          geo.pitch, case.supports.spacing, meta)
