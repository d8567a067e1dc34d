"""The rack bar as a Timoshenko beam on discrete supports: the position-dependent compliance
that modulates the mesh stiffness at the support frequency f_r = v / L.

Model
-----
* The bar below the rack root line (height ``h``, the face width ``b``) is a straight beam
  along x with axial displacement ``u``, deflection ``w`` (up) and cross-section rotation
  ``theta`` (counter-clockwise) at its centroidal axis. The teeth add mass but are not counted
  in the bending section: they are separated by gaps and carry little bending stress (the FE
  model has them, so the comparison shows what this costs). Strain energy
  ``1/2 int [E I theta'^2 + kappa G A (w' - theta)^2 + E A u'^2] dx`` with
  I = b h^3 / 12, A = b h, kappa = 10 (1 + nu) / (12 + 11 nu) (Cowper 1966, rectangle).
* Finite elements: two-node linear elements with one-point (reduced) integration of the shear
  term, which is free of shear locking and converges quadratically (Hughes, "The Finite
  Element Method", section 5.3). The node spacing (default 5 mm) is far below the span, so the
  discretisation error of a span deflection is below 0.1 % (tested against the closed form).
* A support is a patch of length ``patch_length`` on the bottom face. Elastic: the support's
  vertical stiffness is shared equally among the patch nodes on ``w``, its longitudinal
  stiffness on the bottom-fibre displacement ``u_b = u + (h/2) theta`` (the FE model's patch
  springs act on the bottom face). Rigid (default) is the limit of that: a penalty stiffness
  10^6 times the bar's axial element stiffness holds ``w`` and ``u_b`` of every patch node (the
  bottom fibre is held, as the FE model's clamped patch holds it; the section above may still
  shear). A patch shorter than a node spacing is a pin at the centroidal axis (u = w = 0).
* Segment ends: the bar ends at ``x = 0`` and ``x = length`` (free beyond the supports).
  Neighbouring segments are separate beams: loads on one do not deflect the other.

A force ``F`` on the rack along ``-n`` (n = (cos a, sin a), the line of action) at the contact
point ``(x_c, e)`` (e: height above the centroidal axis) is the generalised load
``(N, V, M) = (-cos a, -sin a, e cos a) F`` on the section at ``x_c``; the work-conjugate
displacement is the contact point's displacement along ``-n``. The compliance between two
contacts is ``c_ij = g_i^T F g_j`` with F the nodal flexibility (dense inverse of the
constrained stiffness, solved for the columns the contacts touch) and ``g`` the loads
interpolated to the two nodes of the element holding the contact.

Other sections: :func:`build_section_beam` takes any section symmetric about its horizontal
centroidal axis by its area, second moment, shear coefficient and height (the ladder rack's
two cheeks, :mod:`rackdyn.fem.ladder`); :func:`build_rack_beam` is the bar's rectangle.

Coupling: two or three pairs load the same bay a pitch (0.1 m) apart on a 0.6 m span, so the
load of one pair deflects the rack under the other almost as much as under itself. The mesh
stiffness therefore uses the full compliance matrix of the loaded contacts (see
:mod:`rackdyn.fem.analytical`), not a sum of independent pair stiffnesses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RackBeam", "BeamSection", "build_rack_beam", "build_section_beam",
           "shear_coefficient"]


def shear_coefficient(poisson_ratio: float) -> float:
    """Timoshenko shear coefficient of a rectangle, kappa = 10 (1 + nu) / (12 + 11 nu)."""
    return 10.0 * (1.0 + poisson_ratio) / (12.0 + 11.0 * poisson_ratio)


@dataclass(frozen=True, eq=False)
class RackBeam:
    """Nodal flexibility of the supported rack bar.

    Attributes
    ----------
    nodes : (n,) m -- node positions along the bar
    factor : (6, n_free) -- the upper banded Cholesky factor of the constrained stiffness on
        its free dofs (LAPACK ``pbtrf``, ``scipy.linalg.cholesky_banded``; dofs per node: u,
        w, theta)
    free : (3n,) bool -- the dofs not held by a rigid point support
    height : m -- bar height h (below the rack root line)
    axis_y : m -- track-frame height of the centroidal axis
    length : m -- segment length

    The flexibility (the inverse of the constrained stiffness) is solved for the columns a
    use needs (:meth:`flexibility_block`): the contacts of a bay's positions touch 84 of the
    default bar's 1470 dofs, and the whole inverse (:attr:`flexibility`, 17 MB) took 0.1 s of
    every analytical curve. LAPACK's banded solve (``pbtrs``) solves each right-hand side on
    its own, so a column is the whole inverse's column bit for bit
    (tests/test_rack_beam.py).
    """

    nodes: np.ndarray
    factor: np.ndarray
    free: np.ndarray
    height: float
    axis_y: float
    length: float

    def flexibility_block(self, dofs) -> np.ndarray:
        """F[dofs][:, dofs] (m/N, rad/(N m)) of the flexibility for the global dofs ``dofs``
        (k,): columns solved from the factor, zero rows and columns at held dofs."""
        from scipy.linalg import cho_solve_banded

        dofs = np.asarray(dofs, dtype=np.int64)
        where = np.cumsum(self.free) - 1  # global dof -> free dof
        cols = np.nonzero(self.free[dofs])[0]
        rhs = np.zeros((self.factor.shape[1], cols.size))
        rhs[where[dofs[cols]], np.arange(cols.size)] = 1.0
        solved = cho_solve_banded((self.factor, False), rhs, check_finite=False)
        out = np.zeros((dofs.size, dofs.size))
        out[np.ix_(cols, cols)] = solved[where[dofs[cols]]]
        return out

    @property
    def flexibility(self) -> np.ndarray:
        """(3n, 3n) m/N, rad/(N m) -- the whole inverse of the constrained stiffness
        (constrained dofs have zero rows/columns)."""
        return self.flexibility_block(np.arange(self.free.size))

    def load_vectors(self, x, y, pressure_angle):
        """Interpolated generalised loads of unit contact forces at points ``(x, y)`` (m).

        Returns ``(index, weight)``: ``index`` (..., 6) global dofs and ``weight`` (..., 6).
        Points outside [0, length] are refused.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if np.any(x < -1e-12) or np.any(x > self.length + 1e-12):
            raise ValueError("contact x must lie on the rack segment [0, length]")
        ca, sa = math.cos(pressure_angle), math.sin(pressure_angle)
        e = y - self.axis_y
        nodes = self.nodes
        el = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
        xi = (x - nodes[el]) / (nodes[el + 1] - nodes[el])
        gen = np.stack([np.full_like(x, -ca), np.full_like(x, -sa), e * ca], axis=-1)
        w0 = (1.0 - xi)[..., None] * gen
        w1 = xi[..., None] * gen
        idx0 = 3 * el[..., None] + np.arange(3)
        return (np.concatenate([idx0, idx0 + 3], axis=-1),
                np.concatenate([w0, w1], axis=-1))

    def compliance_matrix(self, x, y, pressure_angle):
        """Compliance (m/N) between unit contact forces at points ``(x, y)`` of shape (..., k).

        Returns an array (..., k, k): entry (i, j) is the displacement of contact i along
        ``-n`` per unit force at contact j.
        """
        idx, wt = self.load_vectors(x, y, pressure_angle)
        dofs, at = np.unique(idx, return_inverse=True)  # the dofs the contacts touch
        at = at.reshape(idx.shape)
        F = self.flexibility_block(dofs)
        # (..., k, 6) x (..., k, 6) -> (..., k, k)
        sub = F[at[..., :, None, :, None], at[..., None, :, None, :]]
        return np.einsum("...ia,...ijab,...jb->...ij", wt, sub, wt)


@dataclass(frozen=True)
class BeamSection:
    """Section of a beam on supports, symmetric about its horizontal centroidal axis.

    Attributes
    ----------
    area : m^2 -- A (axial stiffness E A)
    inertia : m^4 -- I about the horizontal centroidal axis (bending E I)
    shear_coefficient : - -- kappa, the shear area being kappa A (shear stiffness kappa G A)
    height : m -- h; the bottom fibre, held on the support patches, lies h / 2 below the axis
    """

    area: float
    inertia: float
    shear_coefficient: float
    height: float


def build_rack_beam(length, height, face_width, axis_y, support_positions, patch_length,
                    youngs_modulus, poisson_ratio, vertical_stiffness=math.inf,
                    longitudinal_stiffness=math.inf, node_spacing=5e-3) -> RackBeam:
    """Assemble and invert the supported rack bar (a rectangle ``face_width x height``:
    A = b h, I = b h^3 / 12, Cowper's kappa; :func:`build_section_beam`).

    Parameters
    ----------
    length : m -- segment length
    height, face_width : m -- bar section (h x b)
    axis_y : m -- height of the centroidal axis in the track frame
    support_positions : (s,) m -- support centres along the bar
    patch_length : m -- length of each support patch (clipped at the segment ends)
    youngs_modulus : Pa; poisson_ratio : -
    vertical_stiffness, longitudinal_stiffness : N/m per support (inf = rigid)
    node_spacing : m -- target element length (nodes are also put on patch edges)
    """
    if length <= 0 or height <= 0 or face_width <= 0:
        raise ValueError("length, height and face_width must be > 0 (m)")
    section = BeamSection(face_width * height, face_width * height**3 / 12.0,
                          shear_coefficient(poisson_ratio), height)
    return build_section_beam(length, section, axis_y, support_positions, patch_length,
                              youngs_modulus, poisson_ratio, vertical_stiffness,
                              longitudinal_stiffness, node_spacing)


def build_section_beam(length, section: BeamSection, axis_y, support_positions, patch_length,
                       youngs_modulus, poisson_ratio, vertical_stiffness=math.inf,
                       longitudinal_stiffness=math.inf, node_spacing=5e-3) -> RackBeam:
    """Assemble and invert a beam of ``section`` on discrete supports (the model of the module
    docstring; parameters as :func:`build_rack_beam`, the section given by its properties).
    """
    height = section.height
    if length <= 0 or height <= 0 or section.area <= 0 or section.inertia <= 0:
        raise ValueError("length, section area, inertia and height must be > 0 (m, m^2, m^4)")
    if node_spacing <= 0 or node_spacing > length / 4:
        raise ValueError(f"node_spacing = {node_spacing!r} m: must be in (0, length/4]")
    sup = np.asarray(support_positions, dtype=float)
    edges = np.clip(np.concatenate([sup - patch_length / 2, sup + patch_length / 2]), 0, length)
    if patch_length < node_spacing:
        edges = np.clip(sup, 0, length)  # point supports
    n_el = max(int(math.ceil(length / node_spacing)), 4)
    nodes = np.unique(np.round(np.concatenate([np.linspace(0, length, n_el + 1), edges]), 12))
    E, G = youngs_modulus, youngs_modulus / (2 * (1 + poisson_ratio))
    A, I = section.area, section.inertia
    kGA = section.shear_coefficient * G * A
    n = len(nodes)
    le = np.diff(nodes)
    # element matrices, dofs (u1, w1, t1, u2, w2, t2), reduced shear integration
    ke = np.zeros((n - 1, 6, 6))
    ea = E * A / le
    for i, j, s in ((0, 0, 1), (0, 3, -1), (3, 0, -1), (3, 3, 1)):
        ke[:, i, j] += s * ea
    ei = E * I / le
    for i, j, s in ((2, 2, 1), (2, 5, -1), (5, 2, -1), (5, 5, 1)):
        ke[:, i, j] += s * ei
    # shear strain gamma = (w2 - w1)/l - (t1 + t2)/2 at the midpoint
    bvec = np.zeros((n - 1, 6))
    bvec[:, 1] = -1.0 / le
    bvec[:, 4] = 1.0 / le
    bvec[:, 2] = -0.5
    bvec[:, 5] = -0.5
    ke += (kGA * le)[:, None, None] * bvec[:, :, None] * bvec[:, None, :]
    ndof = 3 * n
    K = np.zeros((ndof, ndof))
    dofs = 3 * np.arange(n - 1)[:, None] + np.arange(6)[None, :]
    np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), ke)
    fixed = np.zeros(ndof, dtype=bool)
    half = height / 2.0
    # a rigid patch is the limit of an elastic one: a penalty far above the bar's own stiffness
    penalty = 1e6 * E * A / node_spacing
    for s in sup:
        lo, hi = max(s - patch_length / 2, 0.0), min(s + patch_length / 2, length)
        on = np.nonzero((nodes >= lo - 1e-12) & (nodes <= hi + 1e-12))[0]
        if len(on) == 1:  # a point support: a pin at the centroidal axis
            for dof, k in ((3 * on[0] + 1, vertical_stiffness),
                           (3 * on[0], longitudinal_stiffness)):
                if math.isinf(k):
                    fixed[dof] = True
                else:
                    K[dof, dof] += k
            continue
        kv = penalty if math.isinf(vertical_stiffness) else vertical_stiffness / len(on)
        kl = penalty if math.isinf(longitudinal_stiffness) else longitudinal_stiffness / len(on)
        K[3 * on + 1, 3 * on + 1] += kv
        # longitudinal spring on the bottom-fibre displacement u_b = u + (h/2) theta
        g = np.array([1.0, half])
        for node in on:
            ij = np.array([3 * node, 3 * node + 2])
            K[np.ix_(ij, ij)] += kl * np.outer(g, g)
    free = ~fixed
    Kf = K[np.ix_(free, free)]
    bw = 5  # half-bandwidth of the (u, w, theta) node ordering
    nf = Kf.shape[0]
    banded = np.zeros((bw + 1, nf))
    for d in range(bw + 1):
        banded[bw - d, d:] = np.diagonal(Kf, offset=d)
    try:
        import scipy.linalg  # here: importing the module needs no scipy.linalg

        factor = scipy.linalg.cholesky_banded(banded, lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        raise ValueError(
            "the rack bar is not held: the supports leave a rigid-body motion free "
            "(at least two supports, or one with both stiffnesses, are needed)"
        ) from None
    return RackBeam(nodes, factor, free, height, axis_y, length)
