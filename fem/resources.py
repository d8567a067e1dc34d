"""Resource estimate of a mesh stiffness curve (:func:`rackdyn.fem.methods.stiffness_curve`):
the memory and time of the method and the bytes of its CSV, before anything is allocated.

Upper estimates from per-position costs measured on the development machine (2 cores; the
figures are next to each constant) and, for the FE method, from the peak and the time of the
default FE curve scaled by the model's dofs (:func:`rackdyn.meshes.resources.mesh_dofs`).
The generic machinery (the estimate, the limit, the refusal) is
:mod:`rackdyn.meshes.resources`.
"""

from __future__ import annotations

from rackdyn.meshes.resources import MESH_REFERENCE_DOFS, Estimate, mesh_dofs

__all__ = ["BYTES_PER_POSITION", "SECONDS_PER_POSITION", "CSV_BYTES_PER_POSITION",
           "FE_REFERENCE_BYTES", "FE_REFERENCE_SECONDS", "curve_size", "fe_estimate",
           "stiffness_estimate"]

GIB = 1024.0**3

#: Peak bytes per curve position: analytical 9.5 kB, ISO 0.17 kB (tracemalloc, 20k-80k
#: positions), plus the DataFrame, CSV text and its UTF-8 copy of the result (1-2 kB per row);
#: rounded up.
BYTES_PER_POSITION = {"analytical": 14_000.0, "iso": 3_000.0, "fe": 14_000.0}
#: Seconds per position: analytical 21-37 us, ISO 0.2 us (same runs).
SECONDS_PER_POSITION = {"analytical": 4e-5, "iso": 1e-6, "fe": 0.0}
#: Bytes per row of the curve's CSV (``StiffnessCurve.write_csv``: 7 columns, position, pairs
#: in contact, stiffness and load share of each pair; measured 53 and 57 bytes per row for
#: the analytical curve of 1,000 positions over a bay and the segment, at most about 120 with
#: every field at its longest), rounded up.
CSV_BYTES_PER_POSITION = 200.0
#: Peak memory and wall time of the whole default FE curve (6 mm, 164,856 rack dofs): peak RSS
#: 1.38 GiB and 4.4 s wall, 7.9 s CPU on 2 cores at load 1.4 (benchmarks/bench_fe.py); 1.39
#: GiB peak RSS of ``rackdyn stiffness --method fe`` from a cold FE cache here. Rounded up to
#: 1.5 GiB and 5 s. Sparse direct factorisation of a 3D mesh fills like dofs^(4/3) (nested
#: dissection, George 1973) and costs like dofs^2 in time.
FE_REFERENCE_BYTES, FE_REFERENCE_SECONDS = 1.5 * GIB, 5.0


def fe_dofs(size_m: float) -> float:
    """Estimated rack dofs of the FE model at element size ``size_m`` [m]."""
    return mesh_dofs(size_m)


def fe_estimate(size_m: float) -> Estimate:
    """Memory and time of one FE stiffness computation at element size ``size_m`` [m].

    A result already in the FE cache is not recognised here (the estimate does not derive the
    cache key): a cached curve below a lowered memory limit is refused all the same.
    """
    n = fe_dofs(size_m)
    ratio = n / MESH_REFERENCE_DOFS
    return Estimate(FE_REFERENCE_BYTES * ratio ** (4 / 3), FE_REFERENCE_SECONDS * ratio**2,
                    f"FE model of about {n:,.0f} dofs at {size_m * 1e3:g} mm")


def stiffness_estimate(method: str, n_positions: int, size_m: float | None = None
                       ) -> Estimate:
    """Memory, time and CSV bytes of a stiffness curve of ``n_positions`` positions
    (``size_m``: the FE element size [m], method "fe")."""
    est = Estimate(BYTES_PER_POSITION[method] * n_positions,
                   SECONDS_PER_POSITION[method] * n_positions,
                   f"{n_positions:,} positions", CSV_BYTES_PER_POSITION * n_positions)
    if method == "fe":
        est = est + fe_estimate(size_m)
    return est


def curve_size(case, method: str, span: str = "bay", n_positions: int | None = None) -> int:
    """Number of positions a stiffness curve will have (without allocating them)."""
    from rackdyn.meshes.geometry import pinion_rack_geometry

    if n_positions is not None:
        return int(n_positions)
    geo = pinion_rack_geometry(case)
    st = case.stiffness
    per_pitch = st.fe_positions_per_pitch if method == "fe" else st.positions_per_pitch
    length = case.supports.spacing if span == "bay" else geo.rack_length
    return int(round(per_pitch * length / geo.pitch))
