"""One mesh per lamella: the stiffness of each pinion disc on its own lamella, for the dynamics.

A staggered (Abt) rack has ``J`` lamellae side by side, each meshing its own pinion disc
(rackdyn.meshes.rack_systems). The dynamics runs one mesh per disc
(docs/theory/rack_systems.md, "Dynamics with one mesh per lamella"): disc l of a pinion has
its own compression and force

    delta_l = delta + e_l(x),     F_l = mesh_force(delta_l, delta_l', k_l,eff(x), w_l c_m)

(rackdyn.rom.contact.mesh_force.mesh_force), delta the hub's transmission error (the pinion's,
rackdyn.rom.contact.mesh_force), e_l the rack's geometric error of lamella l along the line of
action (rackdyn.rom.track.rack_errors; 0 on an ideal rack), and the pinion carries
``F = sum_l F_l``. The discs are joined to the hub as in the stiffness methods
(rackdyn.fem.load_sharing.disc_load_sharing): rigidly, or through the torsional spring
``[rack] disc_torsional_stiffness_MN_m_per_rad`` in series with the disc's mesh,
``k_l,eff = 1 / (1 / k_l + r_b^2 / k_t)``. The disc itself is massless: its torsional mode
(the disc's inertia on k_t, kilohertz) is far above the mesh frequency, so the spring acts
quasi-statically in series (the choice is written in the theory page).

Mesh damping: the pinion's c_m (rackdyn.rom.contact.mesh_force.mesh_damping, from the mean of
the total k_0 = sum_l k_0,l) is shared among the discs in proportion to their mean stiffness,
``w_l = k_0,l / k_0``, so the discs together damp as the single mesh does, and each disc's
damping ratio on its own stiffness is the same.

With one lamella and rigid coupling the table is the single mesh's table, bit for bit
(``k_l,eff = k_l``: no division is made when the coupling is rigid).

Both flanks (rackdyn.rom.contact.mesh_force, "Both flanks and the backlash"): each disc has its
working and its reverse flank, delta_r,l = -delta_l - 2 sin(alpha) dz - b_n, with the hub's lift
dz. The reverse flank of disc l meets the mirror image of lamella l's teeth: lamella l's tooth
spaces stand at o_l + k p (o_l = l s p, rackdyn.meshes.rack_systems.lamella_offsets) over the
supports at multiples of L; mirrored (x -> -x) the supports stay and the teeth stand at
-o_l + k p, which are the teeth of the lamella l' with o_l' = -o_l (mod p). So
k_r,l(x) = k_l'(-x) when l' has l's thickness (:func:`mirror_lamellae`): for an Abt rack
(stagger 1/J) l' = (J - l) mod J, for two lamellae at p/2 each disc is its own mirror. A
stagger with no mirror lamella has no reverse-flank stiffness in these tables; the run is
refused unless the reverse flank cannot be reached (b_n = inf).

The dynamics knows the stiffness only through these series or tables: a
:class:`LamellaStiffness` holds one periodic stiffness (``evaluate_space``, ``period``) per
lamella in the track frame, e.g. the per-lamella Fourier series of
rackdyn.rom.stiffness.lamellae.lamella_series.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from rackdyn.fem.load_sharing import disc_load_sharing
from rackdyn.meshes import ahead_of_time

from .mesh_force import TABLE_POINTS_PER_PERIOD, LoopTable, tabulate_stiffness

__all__ = ["LamellaLoopTable", "LamellaStiffness", "contact_width_factor", "lamella_stiffness",
           "mirror_lamellae"]


@njit(cache=True)
def contact_width_factor(offset: float, overhang: float, width: float) -> float:
    """Share of a disc's contact width left when the rack is offset laterally (compiled).

    ``offset`` m: the rack's lateral offset relative to the pinion (rackdyn.rom.track.
    rack_errors); ``overhang`` m: how far the pinion face reaches past the rack (lamella) on
    each side; ``width`` m: the lamella's (contact) width. The rack's edge moves
    ``max(0, |offset| - overhang)`` inside the face; the mesh's stiffness and damping are taken
    proportional to the contact width (each analytical term is an integral over the width,
    docs/theory/rack_systems.md), so the factor is ``1 - max(0, |offset| - overhang) / width``,
    clipped to [0, 1].
    """
    lost = abs(offset) - overhang
    if lost <= 0.0:
        return 1.0
    f = 1.0 - lost / width
    return f if f > 0.0 else 0.0


def mirror_lamellae(case) -> np.ndarray | None:
    """For each lamella l the lamella l' whose teeth are the mirror image of l's (module
    docstring): o_l + o_l' = 0 (mod p) within 1e-9 p, and the same thickness. (J,) int64, or
    None when some lamella has no mirror (then k_r,l(x) is not in the tables)."""
    from rackdyn.meshes.rack_systems import lamella_offsets

    offsets = lamella_offsets(case)
    thick = case.rack.lamella_thickness
    p = math.pi * case.gear.module
    out = []
    for o, t in zip(offsets, thick, strict=True):
        match = [m for m, (o2, t2) in enumerate(zip(offsets, thick, strict=True))
                 if abs(math.remainder(o + o2, p)) <= 1e-9 * p and t2 == t]
        if not match:
            return None
        out.append(match[0])
    return np.array(out, np.int64)


@dataclass(frozen=True, eq=False)
class LamellaStiffness:
    """Mesh stiffness of each pinion disc on its lamella (track frame) and the shaft coupling.

    Attributes
    ----------
    lamellae : one periodic stiffness per lamella (``evaluate_space(x) -> k_l [N/m]``, x the
        pinion centre's rack position [m], all with the same ``period`` [m])
    coupling_compliance : m/N -- c_t = r_b^2 / k_t of each disc's torsional spring (0: rigid)
    """

    lamellae: tuple
    coupling_compliance: float = 0.0

    def __post_init__(self):
        parts = tuple(self.lamellae)
        if not parts:
            raise ValueError("lamellae is empty; allowed: one stiffness per lamella (1 to 3)")
        periods = []
        for j, k in enumerate(parts):
            per = getattr(k, "period", None)
            if not callable(getattr(k, "evaluate_space", None)) or per is None:
                raise ValueError(f"lamellae[{j}]={k!r} is not allowed; allowed: a periodic "
                                 "stiffness (FourierSeries, StiffnessTable)")
            periods.append(float(per))
        if max(periods) - min(periods) > 1e-12 * max(periods):
            raise ValueError(f"lamella periods {periods} m differ; allowed: one period (the "
                             "lamella series of one case)")
        c = float(self.coupling_compliance)
        if not (math.isfinite(c) and c >= 0.0):
            raise ValueError(f"coupling_compliance={self.coupling_compliance!r} m/N is not "
                             "allowed; allowed: >= 0 (0: rigidly coupled discs)")
        object.__setattr__(self, "lamellae", parts)

    @property
    def count(self) -> int:
        """J, the number of lamellae (discs)."""
        return len(self.lamellae)

    @property
    def period(self) -> float:
        """Common period [m]."""
        return float(self.lamellae[0].period)

    def effective(self, x) -> np.ndarray:
        """k_l,eff(x) (J, n) [N/m]: each disc's mesh in series with its shaft coupling."""
        xs = np.asarray(x, float).ravel()
        k = np.vstack([np.asarray(s.evaluate_space(xs), float) for s in self.lamellae])
        if self.coupling_compliance == 0.0:
            return k  # rigid: k_l itself (bit for bit)
        return disc_load_sharing(k.T, self.coupling_compliance)[2].T

    def evaluate_space(self, x) -> np.ndarray:
        """Total k(x) = sum_l k_l,eff(x) [N/m] (the pinion's mesh stiffness)."""
        xs = np.asarray(x, float)
        return self.effective(xs).sum(axis=0).reshape(xs.shape)

    def mean_effective(self) -> np.ndarray:
        """k_0,l (J,) [N/m]: the mean of each disc's k_l,eff over one period."""
        x = np.linspace(0.0, self.period, 4097)[:-1]
        return self.effective(x).mean(axis=1)

    @property
    def k0(self) -> float:
        """Mean total stiffness [N/m]."""
        return float(self.mean_effective().sum())

    def lamella_tables(self, points: int = TABLE_POINTS_PER_PERIOD) -> LamellaLoopTable:
        """The time loop's tables (:class:`LamellaLoopTable`; what
        rackdyn.rom.contact.mesh_force.tabulate_stiffness returns for this stiffness)."""
        return tabulate_lamellae(self, points)

    def __repr__(self) -> str:
        return (f"LamellaStiffness({self.count} lamellae, period {self.period:g} m, "
                f"c_t {self.coupling_compliance:.4g} m/N)")


@dataclass(frozen=True, eq=False)
class LamellaLoopTable(LoopTable):
    """Periodic tables of every disc's k_l,eff for the time loop.

    ``values`` (J, points + 2) N/m, one row per lamella on the grid of
    rackdyn.rom.contact.mesh_force.LoopTable; ``damping_share`` (J,) w_l = k_0,l / k_0.
    Called, it gives the total sum_l k_l,eff(x) (what the statics start from).
    """

    damping_share: np.ndarray = None

    def __post_init__(self):
        object.__setattr__(self, "_grid", self.step * np.arange(self.values.shape[1]))

    @property
    def count(self) -> int:
        return int(self.values.shape[0])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        xs = np.asarray(x, float)
        total = np.zeros(xs.size)
        for row in self.values:
            total += LoopTable(self.period, self.step, row, 0.0)(xs.ravel())
        return total.reshape(xs.shape)


def tabulate_lamellae(stiffness: LamellaStiffness,
                      points: int = TABLE_POINTS_PER_PERIOD) -> LamellaLoopTable:
    """Sample each disc's k_l,eff on the loop grid (rackdyn.rom.contact.mesh_force.
    tabulate_stiffness, lamella by lamella; the shaft coupling applied on the grid)."""
    rows, err = [], 0.0
    if stiffness.coupling_compliance == 0.0:
        tables = [tabulate_stiffness(s, points) for s in stiffness.lamellae]
    else:
        tables = [tabulate_stiffness(_Effective(stiffness, j), points)
                  for j in range(stiffness.count)]
    for t in tables:
        rows.append(t.values)
        err = max(err, t.max_error)
    k0 = stiffness.mean_effective()
    return LamellaLoopTable(tables[0].period, tables[0].step, np.vstack(rows), err,
                            damping_share=k0 / k0.sum())


@dataclass(frozen=True, eq=False)
class _Effective:
    """Disc j's k_j,eff as a periodic stiffness (for tabulating)."""

    parent: LamellaStiffness
    index: int

    @property
    def period(self) -> float:
        return self.parent.period

    def evaluate_space(self, x):
        xs = np.asarray(x, float)
        return self.parent.effective(xs)[self.index].reshape(xs.shape)


def lamella_stiffness(lamellae: Sequence, case=None, coupling_compliance: float | None = None
                      ) -> LamellaStiffness:
    """A :class:`LamellaStiffness` of per-lamella series, the coupling from the case.

    Parameters
    ----------
    lamellae : a rackdyn.rom.stiffness.lamellae.LamellaSeries (its ``lamellae``) or a
        sequence of periodic stiffnesses, one per lamella (track frame)
    case : the case whose ``[rack] disc_torsional_stiffness_MN_m_per_rad`` couples the discs
        (rackdyn.fem.lamellae.shaft_coupling_compliance); None with ``coupling_compliance``
    coupling_compliance : m/N, in place of the case's
    """
    parts = getattr(lamellae, "lamellae", lamellae)
    if coupling_compliance is None:
        if case is None:
            coupling_compliance = 0.0
        else:
            from rackdyn.fem.lamellae import shaft_coupling_compliance

            coupling_compliance = shaft_coupling_compliance(case)
            if len(tuple(parts)) != case.rack.lamellae:
                raise ValueError(f"{len(tuple(parts))} lamella stiffnesses for [rack] "
                                 f"lamellae = {case.rack.lamellae}; allowed: one per lamella")
    return LamellaStiffness(tuple(parts), float(coupling_compliance))


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
