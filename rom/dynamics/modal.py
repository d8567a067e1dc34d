"""Modes of the linearised coupled system: frequencies, damping and what moves.

The eigenvalues p of the first-order matrix L (rackdyn.rom.dynamics.equilibrium.linearise, z = [q,
q', F_c])
give, for each oscillatory pair, the natural frequency |p| / (2 pi) and the damping ratio
zeta = -Re(p) / |p| (for a single damped oscillator p = omega (-zeta +- i sqrt(1 - zeta^2)),
so |p| = omega exactly, whatever the damping). Real eigenvalues are overdamped or first-order
motions (creep relaxation, controller). Each mode is labelled by its largest share of the
kinetic-energy-like measure M_j |v_j|^2 over the mechanical DOFs (v the eigenvector's q part).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Modes", "modal_analysis"]


@dataclass(frozen=True, eq=False)
class Modes:
    """Eigen-solution of the linearised system.

    Attributes
    ----------
    eigenvalues : numpy.ndarray (complex)
        p [1/s], one per conjugate pair (Im p >= 0) and per real root.
    natural_frequency_hz : numpy.ndarray
        |p| / (2 pi) [Hz].
    damping_ratio : numpy.ndarray
        -Re(p) / |p| [-] (1 for real negative roots).
    dominant_dof : tuple of str
        Name of the DOF with the largest energy share of each mode.
    shares : numpy.ndarray, shape (n_modes, n_dof)
        Energy shares M_j |v_j|^2 / sum, rows summing to 1 (0 rows for pure creep modes).
    dof_names : tuple of str
    """

    eigenvalues: np.ndarray
    natural_frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    dominant_dof: tuple[str, ...]
    shares: np.ndarray
    dof_names: tuple[str, ...]

    def find(self, dof: str, oscillatory: bool = True) -> int:
        """Index of the mode with the largest energy share in ``dof`` (e.g. "car_body.z").

        Parameters
        ----------
        dof : str
            DOF name.
        oscillatory : bool, default True
            Only consider modes with Im p > 0.
        """
        if dof not in self.dof_names:
            raise ValueError(f"dof={dof!r} is not allowed; allowed: {self.dof_names}")
        j = self.dof_names.index(dof)
        share = self.shares[:, j].copy()
        if oscillatory:
            share[self.eigenvalues.imag <= 0.0] = -1.0
        return int(np.argmax(share))

    def to_dataframe(self) -> pd.DataFrame:
        """Table of the modes: frequency [Hz], damping ratio, dominant DOF and its share."""
        import pandas as pd

        top = self.shares.max(axis=1)
        return pd.DataFrame({
            "natural_frequency_Hz": self.natural_frequency_hz,
            "damped_frequency_Hz": self.eigenvalues.imag / (2.0 * np.pi),
            "damping_ratio": self.damping_ratio,
            "dominant_dof": list(self.dominant_dof),
            "dominant_share": top,
        }).sort_values("natural_frequency_Hz", ignore_index=True)


def modal_analysis(matrix: np.ndarray, mass: np.ndarray, dof_names, tol: float = 1e-9) -> Modes:
    """Eigen-analysis of z' = L z (z = [q, q', ...]).

    Parameters
    ----------
    matrix : numpy.ndarray, shape (m, m)
        L from rackdyn.rom.dynamics.equilibrium.linearise.
    mass : numpy.ndarray, shape (n,)
        Diagonal mass of the n mechanical DOFs [kg, kg m^2].
    dof_names : sequence of str
        Names of the n DOFs.
    tol : float, default 1e-9
        Relative size of Im p below which a root counts as real.

    Returns
    -------
    Modes
        Pairs reduced to Im p >= 0; zero roots (cyclic coordinates) are kept with frequency 0.
    """
    lmat = np.asarray(matrix, float)
    n = int(np.asarray(mass).size)
    if lmat.ndim != 2 or lmat.shape[0] != lmat.shape[1] or lmat.shape[0] < 2 * n:
        raise ValueError(
            f"matrix has shape {lmat.shape}; allowed: square, at least 2 n = {2 * n} wide"
        )
    p, vec = np.linalg.eig(lmat)
    scale = np.maximum(np.abs(p), 1e-300)
    keep = p.imag >= -tol * scale
    p, vec = p[keep], vec[:, keep]
    real = np.abs(p.imag) <= tol * np.maximum(np.abs(p), 1e-300)
    p = np.where(real, p.real + 0j, p)
    energy = np.asarray(mass, float)[None, :] * np.abs(vec[:n].T) ** 2
    total = energy.sum(axis=1, keepdims=True)
    shares = np.divide(energy, total, out=np.zeros_like(energy), where=total > 0.0)
    names = tuple(dof_names)
    dominant = tuple(names[i] if total[k, 0] > 0 else "creep_state"
                     for k, i in enumerate(np.argmax(shares, axis=1)))
    mag = np.abs(p)
    zeta = np.divide(-p.real, mag, out=np.zeros_like(mag), where=mag > 0.0)
    order = np.argsort(mag)
    return Modes(p[order], mag[order] / (2.0 * np.pi), zeta[order],
                 tuple(dominant[i] for i in order), shares[order], names)
