"""An anti-climb device: a vertical stop between the pinion's mounting and the rack.

Rack systems hold the pinion in the teeth with a device that grips the rack: Strub's hooks
round the rail head, the guide pin between Abt's lamellae, the discs under the rack's flanges
on Locher's horizontal rack. Modelled as a one-sided vertical stop (case ``[vehicle]
anti_climb_*``): free while the pinion's rise dz relative to the rack pitch line stays below
the clearance g, then a spring-damper::

    F_d = max(k_d (dz - g) + c_d dz', 0) if dz > g, else 0                 [N]

the same unilateral Kelvin-Voigt contact as one tooth flank
(rackdyn.rom.contact.mesh_force.mesh_force, here on the penetration dz - g), pressing the
mounting down at the pinion (and the rack up). dz is measured from the position where the
engagement depth is nominal (rackdyn.rom.analysis.climb_out). ``anti_climb_device = "none"``:
no stop (:func:`anti_climb_force` with an infinite clearance gives 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit
from rackdyn.meshes import ahead_of_time
from rackdyn.meshes.case import Case
from rackdyn.rom.contact.mesh_force import mesh_force

__all__ = ["AntiClimbStop", "anti_climb_force", "anti_climb_stop"]


@njit(cache=True)
def anti_climb_force(lift: float, lift_rate: float, clearance: float, stiffness: float,
                     damping: float) -> float:
    """Force of the stop F_d >= 0 [N] pressing the mounting down (compiled; module docstring).

    Parameters
    ----------
    lift, lift_rate : float
        dz [m] and dz' [m/s], the pinion's rise relative to the rack pitch line.
    clearance : float
        g [m] (inf: no device).
    stiffness, damping : float
        k_d [N/m], c_d [N s/m].
    """
    return mesh_force(lift - clearance, lift_rate, stiffness, damping)


@dataclass(frozen=True)
class AntiClimbStop:
    """The case's stop (SI): clearance g [m] (inf without a device), stiffness k_d [N/m],
    damping c_d [N s/m]."""

    clearance: float
    stiffness: float
    damping: float

    def force(self, lift: float, lift_rate: float = 0.0) -> float:
        """:func:`anti_climb_force` of this stop [N]."""
        return anti_climb_force(lift, lift_rate, self.clearance, self.stiffness, self.damping)


def anti_climb_stop(case: Case) -> AntiClimbStop:
    """The stop of ``[vehicle] anti_climb_*`` (clearance inf for ``anti_climb_device =
    "none"``)."""
    v = case.vehicle
    gap = v.anti_climb_clearance if v.anti_climb_device == "stop" else math.inf
    return AntiClimbStop(gap, v.anti_climb_stiffness, v.anti_climb_damping)


ahead_of_time.attach(__name__)  # the kernels compiled ahead of time, if enabled
