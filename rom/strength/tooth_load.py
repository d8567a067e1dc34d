"""Tooth forces over time: the simulated mesh force split among the pairs in contact, and the
engagement of every tooth as its own load pulse.

At each recorded time the pinion's rack position x gives the pairs in contact and their rack
tooth indices k (:func:`rackdyn.meshes.geometry.contact_states`); each pair carries its load
share of the mesh force, F_k(t) = share_k(x) F(t). The shares come from a stiffness curve's
load sharing (:class:`rackdyn.fem.curve.StiffnessCurve`, ``load_share``, one support bay,
from the compliance matrix of :mod:`rackdyn.fem.load_sharing`), read periodically over the
bay; a pair the exact geometry finds in contact keeps its share, the others get none, and the
shares are scaled to sum to 1 (at a pair's entry or exit the curve's samples and the geometry
can disagree by one sample).

A rack tooth k meets the pinion once per passage of that pinion; a pinion tooth meets every
z-th rack tooth (it rolls without slip), so pinion tooth ``k mod z``. Every engagement is a
pulse F_k(t) >= 0 from entry to exit; :class:`Engagements` holds them end to end, each between
two zeros (the unloaded tooth), so one rainflow count gives every pulse its cycles (a cycle is
given to the pulse it starts in).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rackdyn.meshes.geometry import PinionRackGeometry, contact_states

__all__ = ["Engagements", "load_shares", "engagements", "pulse_sequence", "SignedTeeth",
           "signed_teeth", "reverse_flank_teeth"]


def load_shares(geo: PinionRackGeometry, positions, curve=None):
    """Contact state and load shares (n, pairs) at pinion positions (m).

    ``curve``: a StiffnessCurve over one support bay (its ``position`` and ``load_share``); None
    shares the load equally among the pairs in contact (the engagement-only rule of ISO
    6336-1's c_gamma). Returns ``(ContactState, share)``.
    """
    cs = contact_states(geo, positions)
    active = cs.active
    if curve is None:
        share = active / np.maximum(active.sum(axis=1, keepdims=True), 1)
        return cs, share
    x0 = float(curve.position[0])
    dx = float(curve.position[1] - curve.position[0])
    period = dx * len(curve.position)
    frac = np.mod(cs.position - x0, period)
    cols = min(curve.load_share.shape[1], active.shape[1])
    share = np.zeros(active.shape)
    xp = np.concatenate([curve.position - x0, [period]])
    for j in range(cols):
        fp = np.concatenate([curve.load_share[:, j], curve.load_share[:1, j]])
        share[:, j] = np.interp(frac, xp, fp)
    share = np.where(active, share, 0.0)
    total = share.sum(axis=1, keepdims=True)
    fallback = active / np.maximum(active.sum(axis=1, keepdims=True), 1)
    share = np.where(total > 0.0, share / np.where(total > 0.0, total, 1.0), fallback)
    return cs, share


@dataclass(frozen=True)
class Engagements:
    """Tooth engagements of one pinion over a history, as pulses laid end to end.

    Attributes
    ----------
    force : (n,) N -- the pulses of tangential tooth force, each preceded and followed by 0
    pulse : (n,) int -- index of the engagement each sample belongs to (-1 at the zeros)
    rack_tooth : (e,) int -- rack tooth index k of each engagement
    pinion_tooth : (e,) int -- pinion tooth (k mod z) of each engagement
    complete : (e,) bool -- the engagement lies wholly inside the history (entry and exit seen)
    peak : (e,) N -- the largest tangential tooth force of each engagement
    teeth : int -- pinion tooth count z
    """

    force: np.ndarray
    pulse: np.ndarray
    rack_tooth: np.ndarray
    pinion_tooth: np.ndarray
    complete: np.ndarray
    peak: np.ndarray
    teeth: int

    @property
    def count(self) -> int:
        return int(self.rack_tooth.size)

    def mapped(self, function) -> np.ndarray:
        """The pulse sequence with ``function`` applied to the forces (zeros stay 0)."""
        return np.where(self.pulse >= 0, function(self.force), 0.0)


def pulse_sequence(values, group) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lay groups of samples end to end with a 0 before and after each group.

    ``values`` (n,) and ``group`` (n,) int, samples of one group contiguous after a stable sort
    by group (their order within a group is kept). Returns ``(sequence, sample_group, groups)``:
    the sequence, the group of each of its samples (-1 at the zeros) and the group ids.
    """
    values, group = np.asarray(values, float), np.asarray(group)
    order = np.argsort(group, kind="stable")
    v, g = values[order], group[order]
    ids, first = np.unique(g, return_index=True)
    n_groups = ids.size
    # positions: every group shifted by one zero before it (and one at the very end)
    where = np.arange(v.size) + np.searchsorted(first, np.arange(v.size), side="right")
    seq = np.zeros(v.size + n_groups + 1)
    lab = np.full(seq.size, -1, dtype=np.int64)
    seq[where] = v
    lab[where] = np.searchsorted(ids, g)
    return seq, lab, ids


def engagements(geo: PinionRackGeometry, positions, tangential_force, curve=None
                ) -> Engagements:
    """Every tooth engagement of one pinion from its rack position x(t) (m) and tangential
    mesh force F_t(t) (N) (see the module doc for the load shares)."""
    x = np.asarray(positions, dtype=float)
    f = np.asarray(tangential_force, dtype=float)
    if x.shape != f.shape or x.ndim != 1:
        raise ValueError(f"positions {x.shape} and tangential_force {f.shape} must be 1-D of "
                         "equal length")
    cs, share = load_shares(geo, x, curve)
    act = cs.active
    t_idx = np.broadcast_to(np.arange(x.size)[:, None], act.shape)[act]
    k = cs.tooth[act]
    pair_force = (share * f[:, None])[act]
    order = np.lexsort((t_idx, k))  # by tooth, then time
    seq, lab, ids = pulse_sequence(pair_force[order], k[order])
    first_t = np.full(ids.size, x.size)
    last_t = np.full(ids.size, -1)
    pos = np.searchsorted(ids, k)
    np.minimum.at(first_t, pos, t_idx)
    np.maximum.at(last_t, pos, t_idx)
    complete = (first_t > 0) & (last_t < x.size - 1)
    peak = np.zeros(ids.size)
    np.maximum.at(peak, pos, pair_force)
    return Engagements(seq, lab, ids.astype(np.int64), np.mod(ids, geo.teeth).astype(np.int64),
                       complete, peak, int(geo.teeth))


def reverse_flank_teeth(mirrored_tooth, teeth: int):
    """Rack and pinion tooth of a reverse-flank contact from the working-flank index k' of the
    mirrored position -x (int arrays).

    The reverse flank's engagement at x is the working flank's at -x mirrored (docs/theory/
    descent.md): rack flank k' at -x, x_k' = (k' + 1/2) p + w_0 (the uphill flank of rack
    tooth k', :func:`rackdyn.meshes.geometry.contact_states`), lies mirrored at
    -(k' + 1/2) p - w_0 = (-k' - 1 + 1/2) p - w_0, the downhill flank of rack tooth
    j = -k' - 1. The pinion tooth on it sits in the tooth space between rack teeth j - 1 and j,
    where the working flank's pinion tooth is labelled (j - 1) mod z (a tooth on the uphill
    flank of rack tooth k is k mod z). Returns ``(rack tooth j, pinion tooth)``.
    """
    j = -np.asarray(mirrored_tooth, dtype=np.int64) - 1
    return j, np.mod(j - 1, teeth)


@dataclass(frozen=True)
class SignedTeeth:
    """Signed tangential tooth force of every tooth over a history, one sequence per tooth.

    Working-flank contacts count +, reverse-flank contacts - (the tooth bent the other way);
    each engagement (one flank's contact with one mating tooth) between zeros, in time order.

    Attributes
    ----------
    pinion : list of z arrays, N -- each pinion tooth's sequence
    rack : list of arrays, N -- each rack tooth's sequence (the teeth of ``rack_tooth``)
    rack_tooth : (r,) int -- rack tooth index of each rack sequence
    rack_complete : (r,) bool -- all the rack tooth's contacts lie inside the history
    """

    pinion: list
    rack: list
    rack_tooth: np.ndarray
    rack_complete: np.ndarray


def _unit_sequences(time, unit, engagement, value, units) -> list:
    """Per unit (of ``units``), its samples in time order with a 0 before and after every
    engagement, the engagements in the order of their first sample."""
    key = np.stack([unit, engagement], axis=1)
    pairs, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    start = np.full(pairs.shape[0], np.iinfo(np.int64).max)
    np.minimum.at(start, inv, time)
    order = np.lexsort((time, inv, start[inv], unit))
    u, g, v = unit[order], inv[order], value[order]
    # a zero where the engagement changes, and at both ends of each unit
    new = np.concatenate(([True], g[1:] != g[:-1]))
    seq = np.insert(v, np.nonzero(new)[0], 0.0)
    lab = np.insert(u, np.nonzero(new)[0], u[new])
    cut = np.nonzero(np.concatenate(([True], lab[1:] != lab[:-1])))[0]
    pieces = dict(zip(lab[cut].tolist(), np.split(seq, cut[1:]), strict=True))
    return [np.concatenate((pieces[k], [0.0])) if k in pieces else np.zeros(1)
            for k in units]


def signed_teeth(geo: PinionRackGeometry, positions, working_force, reverse_force,
                 curve=None) -> SignedTeeth:
    """Every tooth's signed tangential force from the pinion's rack position x(t) (m) and the
    tangential forces of its working and reverse flank (N, each >= 0).

    The working flank's pairs and shares as :func:`engagements`; the reverse flank's those of
    the working flank at -x (k_r(x) = k_m(-x), docs/theory/descent.md) mapped to the teeth
    they are (:func:`reverse_flank_teeth`), with the reverse flank's force shared alike.
    """
    x = np.asarray(positions, dtype=float)
    fw = np.asarray(working_force, dtype=float)
    fr = np.asarray(reverse_force, dtype=float)
    if not (x.shape == fw.shape == fr.shape) or x.ndim != 1:
        raise ValueError(f"positions {x.shape}, working_force {fw.shape} and reverse_force "
                         f"{fr.shape} must be 1-D of equal length")
    z = int(geo.teeth)
    cols = []
    for sign, force, pos in ((1.0, fw, x), (-1.0, fr, -x)):
        cs, share = load_shares(geo, pos, curve)
        act = cs.active & (force[:, None] > 0.0) if sign < 0 else cs.active
        t_idx = np.broadcast_to(np.arange(x.size)[:, None], act.shape)[act]
        k = cs.tooth[act]
        if sign > 0:
            rack, pin = k.astype(np.int64), np.mod(k, z).astype(np.int64)
        else:
            rack, pin = reverse_flank_teeth(k, z)
        flank = 0 if sign > 0 else 1
        cols.append((t_idx, rack, pin, 2 * rack + flank, sign * (share * force[:, None])[act]))
    t_idx, rack, pin, eng, val = (np.concatenate(c) for c in zip(*cols, strict=True))
    pinion = _unit_sequences(t_idx, pin, eng, val, range(z))
    teeth = np.unique(rack)
    rack_seq = _unit_sequences(t_idx, rack, eng, val, teeth.tolist())
    pos = np.searchsorted(teeth, rack)
    first_t = np.full(teeth.size, x.size)
    last_t = np.full(teeth.size, -1)
    np.minimum.at(first_t, pos, t_idx)
    np.maximum.at(last_t, pos, t_idx)
    return SignedTeeth(pinion, rack_seq, teeth, (first_t > 0) & (last_t < x.size - 1))
