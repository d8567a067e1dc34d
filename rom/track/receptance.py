"""Point receptance of the flexible track (rail and rack), and the closed forms beside it.

* :func:`point_receptance` -- the discrete model's receptance at a contact channel,
  H(omega) = w (K + i omega C - omega^2 M)^-1 w^T + local compliance (m/N), w the channel's
  contact weights (rackdyn.rom.track.flexible).
* Closed forms of the continuously supported track (smeared supports, no sleeper passing):
  - :func:`seat_dynamic_stiffness`: the support column under one rail seat (pad, half
    sleeper, ballast block, subgrade; Zhai's layers without the ballast shear);
  - :func:`beam_on_foundation_receptance`: an infinite Euler-Bernoulli beam on a foundation
    of (complex) modulus s(omega) = k(omega) - m omega^2 per length; statically
    w_0 = P beta / (2 k), beta = (k / 4 EI)^(1/4) (Hetenyi, *Beams on Elastic Foundation*,
    1946; docs/theory/flexible_track.md);
  - :func:`bar_on_foundation_receptance`: an infinite bar (EA) on a longitudinal foundation,
    statically 1 / (2 sqrt(EA k_f)) (docs/theory/flexible_track.md);
  - :func:`pinned_pinned_frequency`: the rail's bending mode between two sleepers,
    f = (pi / L)^2 sqrt(EI / m) / (2 pi) (Euler-Bernoulli; e.g. Knothe & Grassie, Vehicle
    System Dynamics 22 (1993) 209-262);
  - :func:`timoshenko_pinned_pinned_frequency`: the same mode of a Timoshenko beam (shear
    strain and rotary inertia), the lower root of the simply supported span's frequency
    equation (Timoshenko 1921; Han, Benaroya & Wei, J. Sound Vib. 225 (1999) 935-988).

Derivation of the dynamic beam formula (the static one is its omega -> 0 limit): for x > 0
w = A e^(-a x) + B e^(-b x) with a, b the two roots of r^4 = -s / EI with positive real part;
symmetry w'(0) = 0 and the shear jump EI w'''(0+) = P / 2 give w(0) = P / (2 EI a b (a + b)).
For s = k > 0 real, a, b = beta (1 +- i) and this is P / (8 EI beta^3) = P beta / (2 k).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .flexible import (
    ContactWeights,
    FlexibleTrack,
    FlexibleTrackParameters,
    build_flexible_track,
)

__all__ = [
    "bar_on_foundation_receptance",
    "beam_on_foundation_receptance",
    "held_rail_frequency",
    "pinned_pinned_frequency",
    "timoshenko_pinned_pinned_frequency",
    "point_receptance",
    "rack_foundation_stiffness",
    "seat_dynamic_stiffness",
    "standard_channels",
]


def point_receptance(track: FlexibleTrack, weights: ContactWeights, frequency) -> np.ndarray:
    """Receptance (m/N, complex) of the windowed track at each channel row of ``weights``.

    Parameters
    ----------
    track : FlexibleTrack
    weights : ContactWeights -- rows as given by ``track.rail_weights`` / ``rack_weights``
    frequency : array of Hz (0 allowed: the static compliance)

    Returns
    -------
    (n_freq, n_ch) complex: displacement of channel c per unit force at channel c.
    """
    wmat = weights.matrix(track.n_dof)
    rhs = wmat.T.toarray()
    out = []
    for f in np.atleast_1d(np.asarray(frequency, dtype=float)):
        om = 2.0 * math.pi * f
        dyn = (track.stiffness + 1j * om * track.damping - om**2 * sp.diags(track.mass)).tocsc()
        sol = spla.splu(dyn).solve(rhs.astype(complex))
        out.append(np.einsum("ij,ji->i", wmat.toarray(), sol) + weights.local)
    return np.array(out)


def seat_dynamic_stiffness(params: FlexibleTrackParameters, frequency) -> np.ndarray:
    """Dynamic stiffness (N/m, complex) of the support column under one rail seat.

    Pad (k_p + i w c_p) on the half sleeper (m_s), on the ballast spring (k_b + i w c_b), on
    the ballast block (m_b), on the subgrade (k_f + i w c_f); the ballast shear is left out.
    """
    p = params
    om = 2.0 * math.pi * np.asarray(frequency, dtype=float)
    pad = p.pad_k + 1j * om * p.pad_c
    bal = p.ballast_k + 1j * om * p.ballast_c
    below = p.subgrade_k + 1j * om * p.subgrade_c - p.ballast_mass * om**2
    sleeper = -p.half_sleeper_mass * om**2 + 1.0 / (1.0 / bal + 1.0 / below)
    return 1.0 / (1.0 / pad + 1.0 / sleeper)


def beam_on_foundation_receptance(bending_stiffness, mass_per_length, foundation,
                                  frequency) -> np.ndarray:
    """Point receptance (m/N) of an infinite Euler-Bernoulli beam on a foundation.

    Parameters
    ----------
    bending_stiffness : EI, N m^2
    mass_per_length : m, kg/m
    foundation : k(omega), N/m^2 (complex allowed), per length, broadcast with frequency
    frequency : Hz
    """
    om = 2.0 * math.pi * np.asarray(frequency, dtype=float)
    s = np.asarray(foundation, dtype=complex) - mass_per_length * om**2
    roots = np.stack([np.sqrt(np.sqrt(-s / bending_stiffness + 0j) * np.exp(1j * k * math.pi))
                      for k in (0, 1)], axis=0)
    # the four roots of r^4 = -s/EI are +-sqrt(+-sqrt(-s/EI)); keep the two with Re > 0
    roots = np.where(roots.real < 0, -roots, roots)
    a, b = roots[0], roots[1]
    return 1.0 / (2.0 * bending_stiffness * a * b * (a + b))


def bar_on_foundation_receptance(axial_stiffness, mass_per_length, foundation,
                                 frequency) -> np.ndarray:
    """Point receptance (m/N) of an infinite bar (EA) on a longitudinal foundation k(omega)
    (N/m^2): EA u'' = (k - m omega^2) u, u = U e^(-lambda |x|), 2 EA lambda U = P."""
    om = 2.0 * math.pi * np.asarray(frequency, dtype=float)
    s = np.asarray(foundation, dtype=complex) - mass_per_length * om**2
    lam = np.sqrt(s / axial_stiffness + 0j)
    lam = np.where(lam.real < 0, -lam, lam)
    return 1.0 / (2.0 * axial_stiffness * lam)


def rack_foundation_stiffness(params: FlexibleTrackParameters, frequency=0.0) -> np.ndarray:
    """Longitudinal foundation of the rack per length (N/m^2, complex): the rack fastener in
    series with the sleeper (mass and longitudinal ballast resistance), per bay. The rails'
    longitudinal fastening is left out (it adds the rails' own axial spreading)."""
    p = params
    om = 2.0 * math.pi * np.asarray(frequency, dtype=float)
    fast = p.rack_kx + 1j * om * p.rack_cx
    sleeper = p.sleeper_kx + 1j * om * p.sleeper_cx - 2.0 * p.half_sleeper_mass * om**2
    return 1.0 / (1.0 / fast + 1.0 / sleeper) / p.bay


def pinned_pinned_frequency(bending_stiffness, mass_per_length, bay) -> float:
    """Euler-Bernoulli pinned-pinned frequency (Hz) of a rail over a sleeper bay:
    f = (pi / L)^2 sqrt(EI / m) / (2 pi)."""
    return (math.pi / bay) ** 2 * math.sqrt(bending_stiffness / mass_per_length) / (2 * math.pi)


def standard_channels(track: FlexibleTrack, x: float, frequency) -> np.ndarray:
    """Receptances (n_freq, 6) of the channels the convergence studies compare, at window
    position ``x`` (m, on a sleeper): rail vertical over the sleeper and 0.3 m on, rail lateral
    (same two), rack longitudinal and rack vertical 0.3 m on (left rail)."""
    xs = x + np.array([0.0, 0.3])
    rows = [track.rail_weights(xs, np.array([0, 0])),
            track.rail_weights(xs, np.array([0, 0]), lateral=True),
            track.rack_weights(np.array([x + 0.3]), True),
            track.rack_weights(np.array([x + 0.3]), False)]
    return np.hstack([point_receptance(track, w, frequency) for w in rows])


def held_rail_frequency(params: FlexibleTrackParameters) -> float:
    """Lowest vertical bending frequency (Hz) of the discretised rail held (w = 0) at every
    sleeper of a 3-segment window, up to its last sleeper: the discrete model's pinned-pinned
    frequency, to compare with :func:`pinned_pinned_frequency`."""
    trk = build_flexible_track(params, 3)
    ne = params.rail_elements
    nodes = np.arange((trk.n_sleepers - 1) * ne + 1)
    dofs = [int(trk.rail_dof(0, g, c)) for g in nodes for c in (0, 1) if c or g % ne]
    lam = scipy.linalg.eigh(trk.stiffness[dofs][:, dofs].toarray(), np.diag(trk.mass[dofs]),
                            eigvals_only=True)[0]
    return math.sqrt(lam) / (2.0 * math.pi)


def timoshenko_pinned_pinned_frequency(ei: float, shear: float, mass: float, rotary: float,
                                       span: float) -> float:
    """Lowest frequency (Hz) of a simply supported Timoshenko beam of ``span`` m: EI (N m^2),
    shear stiffness kappa G A (N), mass rho A (kg/m), rotary inertia rho I (kg m).

    With w = W sin(k x), psi = Psi cos(k x), k = pi / span, the beam's two equations
    kappa G A (w'' - psi') = rho A w_tt and EI psi'' + kappa G A (w' - psi) = rho I psi_tt give
    (rho A rho I / kappa G A) omega^4 - (rho A + rho I k^2 + rho A EI k^2 / kappa G A) omega^2
    + EI k^4 = 0; the lower root is the bending mode (the upper one the shear mode). Without
    shear and rotary inertia it is :func:`pinned_pinned_frequency`.
    """
    k = math.pi / span
    a = mass * rotary / shear
    b = mass + rotary * k * k + mass * ei * k * k / shear
    c = ei * k**4
    omega2 = c / b if a == 0.0 else (b - math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    return math.sqrt(omega2) / (2.0 * math.pi)
