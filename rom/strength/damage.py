"""Palmgren-Miner damage of load pulses (ISO 6336-6:2019, clause 5; Miner 1945): the rainflow
cycles of a history (ASTM E1049-85) against an S-N curve, D = sum n_i / N(S_i), and each cycle
given to the pulse (tooth engagement, fastener passage) it starts in.

Each cycle's range is the stress the S-N curve is read at: ISO 6336-3/-2's limits are for
pulsating load (one tooth loading from 0 to the peak and back), which is the range of an
engagement's main cycle; EN 1993-1-9 is written in stress ranges. The mean of a cycle whose
extremes have one sign is not corrected for (a cycle inside a pulse, between two non-zero
loads, counts with its range as if pulsating: conservative for a pulsating-load curve, ISO
6336-6's practice).

Alternating bending (a tooth loaded on both flanks)
---------------------------------------------------
A root-stress history kept signed (+ the working flank's bending, - the reverse flank's) gives
rainflow cycles whose extremes have opposite signs. Such a cycle, with the larger magnitude
sigma_1 and the ratio R = sigma_min / sigma_max = -|sigma_2| / sigma_1 in [-1, 0), is read on
the pulsating-load curve at the equivalent stress sigma_1 / Y_M with ISO 6336-3:2019's mean
stress influence factor (its informative annex gives the guide values of M)

    Y_M = 1 / (1 - R (1 - M) / (1 + M))

(:func:`mean_stress_factor`; the Haigh line of slope M through the fully reversed and the
pulsating strength). Written out, sigma_1 / Y_M = sigma_1 + |sigma_2| (1 - M) / (1 + M): a
pulsating cycle (sigma_2 = 0) keeps its range, and the step is continuous there. **Choice:**
M = 0.4 (:data:`MEAN_STRESS_SENSITIVITY`), the value for which a fully reversed cycle gets
Y_M = 0.7, ISO 6336-5:2016's factor of 0.7 on sigma_Flim for alternating bending (idler
gears). The tooth is symmetric, so a cycle of the reverse flank alone (both extremes <= 0)
counts like one of the working flank, with its range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cycles import Cycles, rainflow_cycles
from .sn_curves import SNCurve

__all__ = ["PulseDamage", "pulse_damage", "window_pulses", "safety_factor_for_life",
           "cycle_classes", "MEAN_STRESS_SENSITIVITY", "mean_stress_factor",
           "equivalent_pulsating_stress", "UnitDamage", "signed_unit_damage"]

#: Mean stress sensitivity M of the tooth root (-): Y_M(R = -1) = (1 + M) / 2 = 0.7, ISO
#: 6336-5:2016's factor for alternating bending (module doc).
MEAN_STRESS_SENSITIVITY = 0.4


def mean_stress_factor(ratio, sensitivity: float = MEAN_STRESS_SENSITIVITY):
    """Mean stress influence factor Y_M (-) of ISO 6336-3:2019 (its annex gives the guide
    values of M):  Y_M = 1 / (1 - R (1 - M) / (1 + M)) for stress ratios -1 <= R <= 0, 1 for
    R > 0 (a pulse on one flank). ``ratio`` R (array or number), ``sensitivity`` M (0 <= M <= 1)."""
    if not 0.0 <= sensitivity <= 1.0:
        raise ValueError(f"mean stress sensitivity M = {sensitivity!r}: allowed 0 to 1")
    r = np.asarray(ratio, dtype=float)
    if np.any(r < -1.0 - 1e-12):
        raise ValueError("stress ratio R below -1: give it with the larger magnitude as "
                         "sigma_max")
    return np.where(r < 0.0, 1.0 / (1.0 - r * (1.0 - sensitivity) / (1.0 + sensitivity)), 1.0)


def equivalent_pulsating_stress(cycles: Cycles,
                                sensitivity: float = MEAN_STRESS_SENSITIVITY) -> np.ndarray:
    """The stress each rainflow cycle of a signed history is read at on a pulsating-load S-N
    curve (unit of the history): its range when both extremes have one sign, sigma_1 / Y_M
    when they have opposite signs (module doc, "Alternating bending")."""
    hi = cycles.mean + 0.5 * cycles.range
    lo = cycles.mean - 0.5 * cycles.range
    big = np.maximum(np.abs(hi), np.abs(lo))
    small = np.minimum(np.abs(hi), np.abs(lo))
    across = (hi > 0.0) & (lo < 0.0)
    ratio = np.where(across, -small / np.where(big > 0.0, big, 1.0), 0.0)
    return np.where(across, big / mean_stress_factor(ratio, sensitivity), cycles.range)


@dataclass(frozen=True)
class UnitDamage:
    """Damage of the units (teeth) of a signed history, each counted on its own.

    Attributes
    ----------
    damage : (u,) - -- Miner sum of each unit's cycles
    peak : (u,) unit of the stress -- largest magnitude of each unit
    stress : (c,) unit of the stress -- every cycle's equivalent pulsating stress
    count : (c,) - -- its count (1 or 0.5)
    """

    damage: np.ndarray
    peak: np.ndarray
    stress: np.ndarray
    count: np.ndarray


def signed_unit_damage(sequences, curve: SNCurve,
                       sensitivity: float | None = MEAN_STRESS_SENSITIVITY) -> UnitDamage:
    """Miner damage of each unit from its own signed stress sequence (Pa).

    ``sequences``: one 1-D array per unit (a tooth: its engagements in time order, each between
    zeros; working flank +, reverse flank -). Each is counted alone (ASTM E1049-85), so no
    cycle spans two teeth; ``sensitivity`` M of :func:`equivalent_pulsating_stress` (None:
    the cycles' ranges, for a criterion that is not signed).
    """
    dmg, peak, stress, count = [], [], [], []
    for seq in sequences:
        seq = np.asarray(seq, dtype=float)
        cyc = rainflow_cycles(seq)
        s = cyc.range if sensitivity is None else equivalent_pulsating_stress(cyc, sensitivity)
        with np.errstate(divide="ignore"):
            d = np.where(s > 0.0, cyc.count / curve.cycles_to_failure(s), 0.0)
        dmg.append(float(d.sum()))
        peak.append(float(np.abs(seq).max(initial=0.0)))
        stress.append(s)
        count.append(cyc.count)
    def cat(a):
        return (np.concatenate(a) if a else np.zeros(0))
    return UnitDamage(np.asarray(dmg), np.asarray(peak), cat(stress), cat(count))


@dataclass(frozen=True)
class PulseDamage:
    """Damage of every pulse of a sequence.

    Attributes
    ----------
    damage : (pulses,) - -- Miner sum of the cycles that start in each pulse
    peak : (pulses,) unit of the stress -- largest value of each pulse (by magnitude)
    cycles : Cycles -- the rainflow cycles of the whole sequence
    static_failures : int -- cycles above the curve's static limit (their damage is inf)
    """

    damage: np.ndarray
    peak: np.ndarray
    cycles: Cycles
    static_failures: int

    @property
    def total(self) -> float:
        return float(self.damage.sum())


def pulse_damage(sequence, labels, n_pulses: int, curve: SNCurve,
                 cycles: Cycles | None = None) -> PulseDamage:
    """Miner damage per pulse of ``sequence`` (stress, Pa) whose samples carry pulse
    ``labels`` (-1 between pulses). A cycle starting between pulses goes to the next pulse.
    ``cycles``: the sequence's rainflow cycles if already counted (else counted here)."""
    seq = np.asarray(sequence, dtype=float)
    lab = np.asarray(labels, dtype=np.int64)
    cyc = rainflow_cycles(seq) if cycles is None else cycles
    n = curve.cycles_to_failure(cyc.range)
    with np.errstate(divide="ignore"):
        d = np.where(cyc.range > 0.0, cyc.count / n, 0.0)
    owner = lab[cyc.start]
    nxt = lab[np.minimum(cyc.start + 1, lab.size - 1)]
    prv = lab[np.maximum(cyc.start - 1, 0)]
    owner = np.where(owner >= 0, owner, np.where(nxt >= 0, nxt, prv))
    keep = owner >= 0
    damage = np.bincount(owner[keep], weights=d[keep], minlength=n_pulses)[:n_pulses]
    peak = np.zeros(n_pulses)
    inside = lab >= 0
    np.maximum.at(peak, lab[inside], np.abs(seq[inside]))
    return PulseDamage(damage, peak, cyc, int(np.count_nonzero(np.isinf(d))))


def window_pulses(values, window) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A channel cut at the changes of ``window`` (int per sample), each piece between zeros.

    For the rack fastener force recorded at the support nearest a pinion: each piece is one
    fastener's load while the pinion is within half a bay of it, the zeros its unloaded state
    before and after. Returns ``(sequence, labels, window ids)`` (labels -1 at the zeros).
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(window)
    breaks = np.nonzero(np.diff(w) != 0)[0] + 1
    group = np.zeros(v.size, dtype=np.int64)
    group[breaks] = 1
    group = np.cumsum(group)
    n = int(group[-1]) + 1 if v.size else 0
    where = np.arange(v.size) + group + 1
    seq = np.zeros(v.size + n + 1)
    lab = np.full(seq.size, -1, dtype=np.int64)
    seq[where] = v
    lab[where] = group
    ids = w[np.concatenate(([0], breaks))] if v.size else np.zeros(0, dtype=w.dtype)
    return seq, lab, ids


def safety_factor_for_life(stress, counts, curve: SNCurve, repeats: float,
                           tol: float = 1e-6) -> float:
    """The factor s on every stress at which ``repeats`` times the cycles reach D = 1.

    ISO 6336-6:2019's safety factor for a load spectrum: how far the stresses could rise
    before the spectrum, repeated over the design life, exhausts the S-N curve. Bisection on
    log s; inf when no cycle damages (all below a cut-off at any s tried up to 1e3).
    """
    S = np.asarray(stress, float)
    c = np.asarray(counts, float) * repeats
    keep = S > 0
    S, c = S[keep], c[keep]
    if S.size == 0:
        return float("inf")

    def damage(s):
        with np.errstate(divide="ignore"):  # N = 0 above a static limit: D = inf
            return float(np.sum(c / curve.cycles_to_failure(s * S)))

    lo, hi = 1e-3, 1e3
    if damage(hi) < 1.0:
        return float("inf")
    if damage(lo) >= 1.0:
        return lo
    while hi / lo > 1.0 + tol:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if damage(mid) < 1.0 else (lo, mid)
    return float(np.sqrt(lo * hi))


#: Classes of the cycle spectrum a point's summary keeps (:func:`cycle_classes`): per decade of
#: range, and how far below the largest range cycles are still kept.
CLASSES_PER_DECADE = 100
CLASS_SPAN = 1e3


def cycle_classes(ranges, counts, per_decade: int = CLASSES_PER_DECADE,
                  span: float = CLASS_SPAN) -> tuple[np.ndarray, np.ndarray]:
    """The cycles of a spectrum in log classes of range, each class at its upper edge.

    ``ranges`` (any unit) and ``counts`` (cycles) of rainflow cycles; returns the upper edges
    of the classes that hold cycles and the cycles in each. Classes are ``per_decade`` to a
    decade (100: 2.3 % wide) from the largest range down to ``span`` below it; smaller cycles
    are dropped (a cycle 1e3 below the largest does 1e-9 of its damage on the flattest curve
    here, m = 3). Reading each class at its upper edge raises every stress by less than a class
    width: conservative, so a safety factor from the classes is at most 2.3 % below the one
    from the cycles (:func:`safety_factor_for_life`). What a sweep keeps of each point instead
    of its thousands of cycles (:mod:`.summary`).
    """
    r = np.asarray(ranges, float)
    c = np.asarray(counts, float)
    keep = (r > 0.0) & (c > 0.0)
    r, c = r[keep], c[keep]
    if r.size == 0:
        return np.zeros(0), np.zeros(0)
    top = float(r.max())
    k = np.ceil(np.log10(r / top) * per_decade - 1e-9).astype(np.int64)  # <= 0
    inside = k > -math.log10(span) * per_decade
    k, c = k[inside], c[inside]
    classes, where = np.unique(k, return_inverse=True)
    return top * 10.0 ** (classes / per_decade), np.bincount(where, weights=c)
