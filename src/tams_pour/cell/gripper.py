"""The 3-finger gripper as configured: its fingers' geometry and the grasp it holds the bottle
by (thesis 6.4.1). What the planner's and the safety checks' reasoning about fingers and
grasps needs; the simulated gripper (:mod:`tams_pour.sim.gripper`) moves these fingers.
Angles in rad, lengths in m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import Array, transform_from
from .config import Bottle, Cell

__all__ = ['FingerGeometry', 'grasp_transform', 'palm_gap']


@dataclass(frozen=True)
class FingerGeometry:
    open: float             # rad
    closed: float           # rad
    velocity: float         # rad/s
    base_offset: float      # m, finger base from the palm centre line, across the bottle
    length: float           # m

    @classmethod
    def from_cell(cls, cell: Cell) -> FingerGeometry:
        f = cell.gripper.finger
        offset = float(np.mean([abs(xyz[1]) for xyz in f.base_xyz]))
        return cls(f.open, f.closed, f.velocity, offset, f.length)

    def contact_angle(self, radius: float) -> float:
        """Finger angle (rad) at which the tips touch a body of ``radius`` m."""
        gap = max(0.0, self.base_offset - radius)
        return float(np.clip(math.asin(min(1.0, gap / self.length)), self.open, self.closed))


def grasp_transform(bottle: Bottle) -> Array:
    """tool2bottle (4, 4): the bottle axis along the tool z, its mouth half the bottle height
    above the tool frame origin (thesis 6.4.1: the gripper holds the middle of the bottle)."""
    return transform_from(np.eye(3), [0.0, 0.0, -bottle.grasp_in_mouth])


def palm_gap(cell: Cell, bottle: Bottle) -> float:
    """m between the palm's front face and the body of ``bottle`` held at its grasp: what
    keeps the palm off a bottle the fingers close on."""
    tool_in_palm = float(cell.raw['gripper']['tool_origin']['xyz'][2])
    palm_depth = float(cell.raw['gripper']['palm_size'][2])
    return tool_in_palm - palm_depth - bottle.body_radius
