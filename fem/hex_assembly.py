"""Compiled kernels of the elasticity assembly: CSR layout and element scatter (numba).

:func:`rackdyn.fem.assembly.assemble_stiffness` and
:func:`rackdyn.fem.assembly.assemble_free_upper` call these two kernels; nothing else
does.  The element stiffness of isotropic linear elasticity is

    K_ab,ij = ∫ λ ∂_i N_a ∂_j N_b + μ ∂_j N_a ∂_i N_b + μ δ_ij ∇N_a·∇N_b dV

(e.g. Hughes, *The Finite Element Method*, 2000, eq. 2.8.29 with the isotropic elasticity
tensor of eq. 2.7.11; scikit-fem's ``skfem.models.elasticity.linear_elasticity`` is the same
form, and ``tests/test_assembly.py`` checks the assembled matrix against it to 1e-12).
With T = Σ_q w_q g_q g_qᵀ, g_q the physical gradients of all element basis functions at
quadrature point q stacked as ``3 a + i`` and w_q = |det J| times the Gauss weight,
K_ab,ij = λ T[3a+i, 3b+j] + μ T[3a+j, 3b+i] + μ δ_ij Σ_k T[3a+k, 3b+k].

Why compiled (profiled on the default rack, 10.7k hex20 elements, 165k dofs): the NumPy
version spent 2.4 s building the CSR layout, 3.2 s in element-block temporaries of 3600
entries per element and 0.9 s in ``searchsorted`` + ``np.add.at``; here T is one BLAS
product per element and each entry is added straight into its CSR slot.

Symmetry: only node pairs with ``node(a) <= node(b)`` are computed (and, on a node's own
block, ``i <= j``); the full matrix receives each value at (r, c) and (c, r), so it is
exactly symmetric, and the upper-triangle matrix stores each value once.

Free dofs: ``dof_map`` gives the new index of every matrix dof, -1 for a removed
(constrained) one; it must be increasing over the kept dofs, so the kept matrix is
``K[free][:, free]`` with ``free`` sorted.

Mirror halves (:mod:`rackdyn.fem.mirror_symmetry`): the matrix may be ``T^T K T`` for a dof
map ``T`` that sends every node to a matrix node with a sign on its z component
(``ElementArrays.node`` and ``ElementArrays.flip``), each element counted
``ElementArrays.weight`` times (0: skipped). Two basis functions of one element may then
share a matrix node (a node and its mirror image in an element across the plane); their
block is added with its transpose. With the identity map and unit weights the values are
bitwise those of the plain assembly (the factor ``weight * sign * sign`` is exactly 1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from rackdyn.meshes import ahead_of_time


class ElementArrays(NamedTuple):
    """What the element loop reads, one column per element."""

    x: np.ndarray
    """float64 (3, n_geometric_nodes): coordinates of the geometric nodes, m."""
    geo: np.ndarray
    """int (n_geo, ne): geometric nodes of each element."""
    node: np.ndarray
    """int (nb, ne): matrix node of each basis function (its dofs are ``3 node + c``)."""
    flip: np.ndarray
    """bool (nb, ne): the basis function's z component enters the matrix with a minus sign."""
    weight: np.ndarray
    """float64 (ne,): times the element is counted (0: skipped, not even checked)."""


class ReferenceGradients(NamedTuple):
    """Reference gradients at the Gauss points of the cell rule."""

    dphi_geo: np.ndarray
    """(n_geo, 3, nq): gradients of the geometry basis."""
    dphi: np.ndarray
    """(nb, 3, nq): gradients of the displacement basis."""
    wq: np.ndarray
    """(nq,): Gauss weights."""


class CsrSlots(NamedTuple):
    """The node pattern and the data slot of every dof entry (from :func:`csr_layout`)."""

    p_indptr: np.ndarray
    p_indices: np.ndarray
    slot: np.ndarray


@njit(cache=True, nogil=True)
def csr_layout(p_indptr, p_indices, dof_map, n_rows, upper):
    """CSR structure of the dof matrix on a node pattern, and the slot of every entry.

    Parameters
    ----------
    p_indptr, p_indices : int arrays
        Node-to-node pattern (CSR, sorted indices), n_nodes rows.
    dof_map : int64 array, shape (3 n_nodes,)
        New index of dof ``3 s + c`` (node s, component c), -1 if removed; increasing over
        the kept dofs.
    n_rows : int
        Number of kept dofs.
    upper : bool
        Keep only entries with column >= row.

    Returns
    -------
    indptr : int64 (n_rows + 1,); indices : int32 (nnz,)
    slot : int64 (9 nnz_pattern,)
        Position in the CSR data of entry (3 s + i, 3 t + j) for pattern entry k = (s, t):
        ``slot[9 k + 3 i + j]``, -1 where the entry is not stored.
    """
    n_nodes = p_indptr.size - 1
    counts = np.zeros(n_rows + 1, dtype=np.int64)
    for s in range(n_nodes):
        for i in range(3):
            r = dof_map[3 * s + i]
            if r < 0:
                continue
            for k in range(p_indptr[s], p_indptr[s + 1]):
                t = p_indices[k]
                for j in range(3):
                    c = dof_map[3 * t + j]
                    if c >= 0 and (c >= r or not upper):
                        counts[r + 1] += 1
    indptr = np.cumsum(counts)
    indices = np.empty(indptr[-1], dtype=np.int32)
    slot = np.full(9 * p_indices.size, -1, dtype=np.int64)
    for s in range(n_nodes):
        for i in range(3):
            r = dof_map[3 * s + i]
            if r < 0:
                continue
            pos = indptr[r]
            for k in range(p_indptr[s], p_indptr[s + 1]):
                t = p_indices[k]
                for j in range(3):
                    c = dof_map[3 * t + j]
                    if c >= 0 and (c >= r or not upper):
                        indices[pos] = c
                        slot[9 * k + 3 * i + j] = pos
                        pos += 1
    return indptr, indices, slot


@njit(cache=True, nogil=True)
def _pattern_entry(p_indptr, p_indices, s, t):
    """Index k of the pattern entry (s, t) by bisection in the sorted row s."""
    lo = p_indptr[s]
    hi = p_indptr[s + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if p_indices[mid] < t:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True)
def scatter_elasticity(data, elements, reference, lam, mu, slots, both):
    """Add the element stiffness matrices of all elements into CSR ``data`` (N/m).

    Parameters
    ----------
    data : float64 (nnz,), accumulated in place
    elements : :class:`ElementArrays`
    reference : :class:`ReferenceGradients`
    lam, mu : Lamé parameters, Pa
    slots : :class:`CsrSlots`, the node pattern and slots from :func:`csr_layout`
    both : bool
        Also add the transposed entry (full matrix); False for the upper triangle.

    Returns
    -------
    (n_bad, first_bad) : elements whose Jacobian determinant vanishes or changes sign
    across the quadrature points, and the first of them (-1 if none); those elements are
    not added.
    """
    x, geo, node, flip, weight = elements
    dphi_geo, dphi, wq = reference
    p_indptr, p_indices, slot = slots
    n_geo, ne = geo.shape
    nb = node.shape[0]
    nq = wq.size
    nd = 3 * nb
    g = np.empty((nq, nd))
    jac = np.empty((3, 3))
    n_bad = 0
    first_bad = -1
    for e in range(ne):
        if weight[e] == 0.0:
            continue
        sign0 = 0.0
        bad = False
        for q in range(nq):
            for i in range(3):
                for k in range(3):
                    acc = 0.0
                    for a in range(n_geo):
                        acc += x[i, geo[a, e]] * dphi_geo[a, k, q]
                    jac[i, k] = acc
            det = (jac[0, 0] * (jac[1, 1] * jac[2, 2] - jac[1, 2] * jac[2, 1])
                   - jac[0, 1] * (jac[1, 0] * jac[2, 2] - jac[1, 2] * jac[2, 0])
                   + jac[0, 2] * (jac[1, 0] * jac[2, 1] - jac[1, 1] * jac[2, 0]))
            if det == 0.0 or (q > 0 and det * sign0 < 0.0):
                bad = True
                break
            if q == 0:
                sign0 = 1.0 if det > 0.0 else -1.0
            # inverse Jacobian by cofactors: inv[k, i] = dX_k / dx_i
            inv00 = (jac[1, 1] * jac[2, 2] - jac[1, 2] * jac[2, 1]) / det
            inv01 = (jac[0, 2] * jac[2, 1] - jac[0, 1] * jac[2, 2]) / det
            inv02 = (jac[0, 1] * jac[1, 2] - jac[0, 2] * jac[1, 1]) / det
            inv10 = (jac[1, 2] * jac[2, 0] - jac[1, 0] * jac[2, 2]) / det
            inv11 = (jac[0, 0] * jac[2, 2] - jac[0, 2] * jac[2, 0]) / det
            inv12 = (jac[0, 2] * jac[1, 0] - jac[0, 0] * jac[1, 2]) / det
            inv20 = (jac[1, 0] * jac[2, 1] - jac[1, 1] * jac[2, 0]) / det
            inv21 = (jac[0, 1] * jac[2, 0] - jac[0, 0] * jac[2, 1]) / det
            inv22 = (jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]) / det
            sw = np.sqrt(abs(det) * wq[q])
            for a in range(nb):
                d0 = dphi[a, 0, q]
                d1 = dphi[a, 1, q]
                d2 = dphi[a, 2, q]
                # physical gradient: d N_a / d x_i = sum_k dN_a/dX_k dX_k/dx_i
                g[q, 3 * a] = sw * (d0 * inv00 + d1 * inv10 + d2 * inv20)
                g[q, 3 * a + 1] = sw * (d0 * inv01 + d1 * inv11 + d2 * inv21)
                g[q, 3 * a + 2] = sw * (d0 * inv02 + d1 * inv12 + d2 * inv22)
        if bad:
            n_bad += 1
            if first_bad < 0:
                first_bad = e
            continue
        t = np.dot(g.T, g)  # T[3a+i, 3b+j] = ∫ ∂_i N_a ∂_j N_b dV
        w = weight[e]
        for a in range(nb):
            na = node[a, e]
            for b in range(nb):
                nbb = node[b, e]
                if na > nbb or (na == nbb and a > b):  # the pair is added as (b, a)
                    continue
                own = a == b
                shared = na == nbb and not own  # a node and its mirror image
                k = _pattern_entry(p_indptr, p_indices, na, nbb)
                kt = _pattern_entry(p_indptr, p_indices, nbb, na) if both else -1
                lap = t[3 * a, 3 * b] + t[3 * a + 1, 3 * b + 1] + t[3 * a + 2, 3 * b + 2]
                for i in range(3):
                    si = -w if (i == 2 and flip[a, e]) else w
                    for j in range(i if own else 0, 3):
                        v = lam * t[3 * a + i, 3 * b + j] + mu * t[3 * a + j, 3 * b + i]
                        if i == j:
                            v += mu * lap
                        v *= -si if (j == 2 and flip[b, e]) else si
                        p = slot[9 * k + 3 * i + j]
                        if p >= 0:
                            data[p] += v
                        if shared:  # block (a, b) and its transpose (b, a) on one node
                            pt = slot[9 * k + 3 * j + i]
                            if pt >= 0:
                                data[pt] += v
                        elif both and not (own and i == j):
                            pt = slot[9 * kt + 3 * j + i]
                            if pt >= 0:
                                data[pt] += v
    return n_bad, first_bad


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
