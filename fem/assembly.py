"""Stiffness matrix of linear isotropic 3D elasticity on hexahedral meshes.

The generic finite-element kernel of the 3D stiffness method (``docs/theory/fe.md``): the
stiffness matrix (full, or the upper triangle on the free dofs that a Cholesky solver reads,
or that of the symmetric half of a mirror-symmetric body,
:mod:`rackdyn.fem.mirror_symmetry`) and the strain energy.  Nothing here knows about gears.
The element matrices and their scatter are the compiled kernels of
:mod:`rackdyn.fem.hex_assembly`; the elements and the dof numbering are those of
:mod:`rackdyn.fem.hex_basis`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import Basis

from .hex_basis import (
    DEFAULT_ELEMENT,
    ELEMENTS,
    check_mesh,
    check_vector_basis,
    dof_basis,
    element_name,
    intorder_for,
    reference_basis,
    scalar_element,
)

# ----------------------------------------------------------------------------- material


def lame_parameters(youngs_modulus: float, poisson_ratio: float) -> tuple[float, float]:
    """Lamé parameters of an isotropic material.

    Parameters
    ----------
    youngs_modulus : float
        Young's modulus E in Pa, finite and > 0.
    poisson_ratio : float
        Poisson's ratio ν (dimensionless), -1 < ν < 0.5.

    Returns
    -------
    lam, mu : float
        First Lamé parameter λ = E ν / ((1 + ν)(1 - 2ν)) and shear modulus
        μ = G = E / (2 (1 + ν)), both in Pa.

    Raises
    ------
    ValueError
        If E is not a finite positive number or ν is outside (-1, 0.5).
    """
    e = float(youngs_modulus)
    nu = float(poisson_ratio)
    if not np.isfinite(e) or e <= 0.0:
        raise ValueError(f"youngs_modulus must be a finite number > 0 Pa, got {youngs_modulus!r}")
    if not np.isfinite(nu) or not -1.0 < nu < 0.5:
        raise ValueError(f"poisson_ratio must lie in (-1, 0.5), got {poisson_ratio!r}")
    return e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu))


# ----------------------------------------------------------------------------- stiffness


def _block_pattern(node_dofs: np.ndarray, n_nodes: int) -> sp.csr_matrix:
    """Node-to-node sparsity pattern (sorted CSR) from element node dofs (nb, ne)."""
    nb, ne = node_dofs.shape
    incidence = sp.csr_matrix(
        (np.ones(nb * ne, dtype=np.int8), node_dofs.T.ravel(), np.arange(0, nb * ne + 1, nb)),
        shape=(ne, n_nodes),
    )
    pattern = (incidence.T @ incidence).tocsr()
    pattern.sort_indices()
    return pattern


def _assemble(basis, youngs_modulus, poisson_ratio, intorder, keep, upper: bool, mirror=None):
    """Stiffness on the kept matrix dofs ``keep`` (sorted; None: all), full or upper triangle.

    The matrix dofs are the body's, or with ``mirror`` (a
    :class:`~rackdyn.fem.mirror_symmetry.MirrorSymmetry`) those of its symmetric half, the
    matrix then being ``T^T K T``. The element matrices and their scatter into the CSR
    storage are the compiled kernels of :mod:`rackdyn.fem.hex_assembly`.
    """
    from skfem.quadrature import get_quadrature

    from .hex_assembly import (
        CsrSlots,
        ElementArrays,
        ReferenceGradients,
        csr_layout,
        scatter_elasticity,
    )

    lam, mu = lame_parameters(youngs_modulus, poisson_ratio)
    mesh = basis.mesh
    elem = scalar_element(basis)
    name = next(k for k, v in ELEMENTS.items() if type(elem) is v)
    order = intorder_for(name, intorder)
    xq, wq = get_quadrature(mesh.refdom, order)
    _, dphi_geo = reference_basis(mesh.elem(), xq)
    _, dphi = reference_basis(elem, xq)

    vdofs = basis.dofs.element_dofs  # (3 nb, ne), local row 3 a + c
    node_dofs = vdofs[0::3] // 3
    if not all(np.array_equal(vdofs[c::3], 3 * node_dofs + c) for c in range(3)):
        raise RuntimeError("unexpected vector dof numbering in scikit-fem (expected 3 s + c)")
    if mirror is None:
        # int64 as the mirror's node map gives: one compiled specialisation of the kernel for
        # both, which rackdyn compile's small assembly compiles (and builds ahead of time)
        node, flip = node_dofs.astype(np.int64), np.zeros(node_dofs.shape, dtype=bool)
        weight, n_nodes = np.ones(node_dofs.shape[1]), basis.N // 3
        pattern = _block_pattern(node, n_nodes)
    else:
        node, flip = mirror.node_map[node_dofs], mirror.upper[node_dofs]
        weight, n_nodes = mirror.element_weight, mirror.n_half_nodes
        pattern = _block_pattern(node[:, weight > 0], n_nodes)
    dof_map = np.full(3 * n_nodes, -1, dtype=np.int64)
    keep = np.arange(3 * n_nodes) if keep is None else keep
    dof_map[keep] = np.arange(keep.size)
    indptr, indices, slot = csr_layout(pattern.indptr, pattern.indices, dof_map, keep.size,
                                       upper)
    data = np.zeros(indices.size)
    elements = ElementArrays(np.ascontiguousarray(mesh.doflocs, dtype=float),
                             mesh.dofs.element_dofs, node, flip, weight)
    n_bad, first = scatter_elasticity(
        data, elements, ReferenceGradients(dphi_geo, dphi, wq), lam, mu,
        CsrSlots(pattern.indptr, pattern.indices, slot), not upper)
    if n_bad:
        raise ValueError(
            f"mesh has {n_bad} element(s) with a vanishing or sign-changing Jacobian "
            f"determinant (first: element {first}); fix the mesh"
        )
    del slot, pattern
    K = sp.csr_matrix((data, indices, indptr), shape=(keep.size, keep.size))
    K.has_sorted_indices = True
    return K


def assemble_stiffness(
    mesh,
    youngs_modulus: float,
    poisson_ratio: float,
    element: str = DEFAULT_ELEMENT,
    intorder: int | None = None,
) -> tuple[sp.csr_matrix, Basis]:
    """Assemble the linear-elastic stiffness matrix on a hexahedral mesh.

    Element by element in the compiled kernel of :mod:`rackdyn.fem.hex_assembly` (one BLAS
    product per element, each entry added straight into its CSR slot; node pairs computed
    once and written to both triangles, so K is exactly symmetric).

    Parameters
    ----------
    mesh : skfem.MeshHex or skfem.MeshHex2
        Hexahedral mesh (trilinear or triquadratic geometry), coordinates in m.
    youngs_modulus : float
        Young's modulus E in Pa.
    poisson_ratio : float
        Poisson's ratio ν (dimensionless).
    element : {"hex8", "hex20", "hex27"}
        Displacement element, default ``"hex20"`` (see the module docstring).
    intorder : int, optional
        Cell quadrature order (scikit-fem convention); default 3 for hex8, 5 for hex20/hex27
        (2^3, 3^3, 3^3 Gauss points: full integration).

    Returns
    -------
    K : scipy.sparse.csr_matrix
        Symmetric positive semi-definite stiffness, shape (N, N), N/m; sorted indices.
    basis : skfem.CellBasis
        The light dof basis of :func:`dof_basis` (dof numbering ``3 s + c``, ``doflocs``,
        ``get_dofs``).  Not for ``skfem.asm`` (one quadrature point per element).

    Raises
    ------
    ValueError
        Bad material data, element name, quadrature order, or an element whose Jacobian
        determinant vanishes or changes sign.
    """
    lame_parameters(youngs_modulus, poisson_ratio)  # validates before the basis is built
    check_mesh(mesh)
    name = element_name(element)
    intorder_for(name, intorder)
    basis = dof_basis(mesh, name)
    return _assemble(basis, youngs_modulus, poisson_ratio, intorder, None, False), basis


def assemble_free_upper(basis, youngs_modulus: float, poisson_ratio: float, free: np.ndarray,
                        intorder: int | None = None) -> sp.csr_matrix:
    """Upper triangle of the stiffness restricted to the free dofs, ``triu(K[free][:, free])``.

    What a Cholesky solver reads (PARDISO mtype 2), built without the full matrix: on the
    default rack (165k dofs) it saves the ``K[free][:, free]`` extraction and the triangle
    copy (about 1.5 s) and half the scatter.  The values are those of
    :func:`assemble_stiffness`, added in the same order (bitwise equal; tested).

    Parameters
    ----------
    basis : skfem.CellBasis
        The dof basis of the mesh (:func:`dof_basis`), whose element gives the displacement
        interpolation.
    youngs_modulus, poisson_ratio : float
        E in Pa and ν, see :func:`lame_parameters`.
    free : array_like of int
        Sorted unique free dof indices (e.g. from :func:`free_dofs`).
    intorder : int, optional
        Cell quadrature order, see :func:`assemble_stiffness`.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_free, n_free)
        Entries on and above the diagonal, N/m; sorted indices.
    """
    check_vector_basis(basis)
    keep = np.asarray(free, dtype=np.int64).ravel()
    if keep.size == 0 or keep[0] < 0 or keep[-1] >= basis.N or np.any(np.diff(keep) <= 0):
        raise ValueError(f"free must be sorted unique dof indices in 0..{basis.N - 1}, "
                         f"got {keep.size} value(s)")
    return _assemble(basis, youngs_modulus, poisson_ratio, intorder, keep, True)


def assemble_half_upper(basis, youngs_modulus: float, poisson_ratio: float, mirror,
                        free: np.ndarray, intorder: int | None = None) -> sp.csr_matrix:
    """Upper triangle of the symmetric half's stiffness ``T^T K T`` on its free dofs.

    For a body mirror-symmetric about a plane (``mirror`` from
    :func:`rackdyn.fem.mirror_symmetry.mirror_symmetry`, which explains ``T``): the
    elements below the plane are assembled with weight 2, those across it with weight 1,
    those above not at all; equal to ``triu((T^T K T)[free][:, free])`` to rounding (tested).

    Parameters
    ----------
    basis : skfem.CellBasis
        The dof basis of the mesh (:func:`rackdyn.fem.hex_basis.dof_basis`).
    youngs_modulus, poisson_ratio : float
        E in Pa and ν, see :func:`lame_parameters`.
    mirror : rackdyn.fem.mirror_symmetry.MirrorSymmetry
        The mesh's symmetry.
    free : array_like of int
        Sorted unique free dofs of the half (``mirror.half_free_dofs(free_dofs_of_body)``).
    intorder : int, optional
        Cell quadrature order, see :func:`assemble_stiffness`.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_free, n_free)
        Entries on and above the diagonal, N/m; sorted indices.
    """
    check_vector_basis(basis)
    keep = np.asarray(free, dtype=np.int64).ravel()
    n = mirror.n_half_dofs
    if mirror.node_map.size != basis.N // 3:
        raise ValueError(f"mirror is of a mesh with {mirror.node_map.size} nodes, the basis "
                         f"has {basis.N // 3}")
    if keep.size == 0 or keep[0] < 0 or keep[-1] >= n or np.any(np.diff(keep) <= 0):
        raise ValueError(f"free must be sorted unique dof indices of the half in 0..{n - 1}, "
                         f"got {keep.size} value(s)")
    return _assemble(basis, youngs_modulus, poisson_ratio, intorder, keep, True, mirror)


def strain_energy(K: sp.spmatrix, u: np.ndarray) -> float | np.ndarray:
    """Strain energy U = ½ uᵀ K u.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (N, N)
        Stiffness matrix in N/m.
    u : ndarray, shape (N,) or (N, m)
        Displacement vector(s) in m.

    Returns
    -------
    float or ndarray of shape (m,)
        Strain energy in J, per column for a block of displacements.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim not in (1, 2) or u.shape[0] != K.shape[0]:
        raise ValueError(f"u must have shape ({K.shape[0]},) or ({K.shape[0]}, m), got {u.shape}")
    energy = 0.5 * np.einsum("i...,i...->...", u, K @ u)
    return float(energy) if u.ndim == 1 else energy


