"""A simulated 3-finger gripper holding (or not) the bottle, without ROS.

Fingers turn at constant speed between ``open`` and ``closed``. Closing with the bottle's grasp
point within ``grasp_tolerance`` of the tool frame grasps it: the fingers stop where they touch
the bottle body and the bottle then moves rigidly with the tool frame. Opening releases it; a
released bottle stands upright on the table below where it was let go.
"""
from __future__ import annotations

import math

import numpy as np

from ..cell.config import Bottle
from ..cell.gripper import FingerGeometry, grasp_transform
from ..geometry.transforms import Array, invert_transform, rotation_z, transform_from

__all__ = ['SimulatedGripper']


class SimulatedGripper:
    """Finger angle and bottle state on an external clock (s).

    ``bottle_pose`` is parent2bottle in the frame named by ``bottle_parent``: the tool frame
    while held, the table frame while free.
    """

    def __init__(self, fingers: FingerGeometry, bottle: Bottle, table_frame: str,
                 tool_frame: str, table2bottle: Array, grasped: bool = False,
                 grasp_tolerance: float = 0.03) -> None:
        self.fingers = fingers
        self.bottle = bottle
        self.table_frame = table_frame
        self.tool_frame = tool_frame
        self.grasp_tolerance = grasp_tolerance
        self.tool2bottle = grasp_transform(bottle)
        self._contact = fingers.contact_angle(bottle.body_radius)
        self.held = grasped
        self._pose = self.tool2bottle if grasped else np.array(table2bottle, dtype=float)
        self._from = self._to = self._contact if grasped else fingers.open
        self._t0 = 0.0

    @property
    def bottle_parent(self) -> str:
        return self.tool_frame if self.held else self.table_frame

    @property
    def bottle_pose(self) -> Array:
        return self._pose

    def finger_angle(self, t: float) -> float:
        span = self._to - self._from
        if span == 0:
            return self._to
        progress = min(1.0, (t - self._t0) * self.fingers.velocity / abs(span))
        return self._from + span * progress

    def motion_end(self) -> float:
        return self._t0 + abs(self._to - self._from) / self.fingers.velocity

    def close(self, t: float, table2tool: Array) -> bool:
        """Start closing at ``t``; returns whether the bottle is grasped.

        ``table2tool`` (4, 4) is the tool frame in the table frame now.
        """
        if not self.held:
            grasp_point = self._pose @ invert_transform(self.tool2bottle)
            distance = float(np.linalg.norm(grasp_point[:3, 3] - table2tool[:3, 3]))
            if distance <= self.grasp_tolerance:
                self.held = True
                self._pose = self.tool2bottle
        target = self._contact if self.held else self.fingers.closed
        self._from, self._to, self._t0 = self.finger_angle(t), target, t
        return self.held

    def open(self, t: float, table2tool: Array) -> Array | None:
        """Start opening at ``t``; returns table2bottle where a held bottle was put down."""
        released = None
        if self.held:
            released = self._standing_below(table2tool @ self.tool2bottle)
            self._pose = released
            self.held = False
        self._from, self._to, self._t0 = self.finger_angle(t), self.fingers.open, t
        return released

    def _standing_below(self, table2bottle: Array) -> Array:
        """Upright on the table under ``table2bottle``, keeping its heading (yaw)."""
        axis = table2bottle[:3, 0]
        yaw = math.atan2(axis[1], axis[0]) if math.hypot(axis[0], axis[1]) > 1e-6 else 0.0
        x, y = table2bottle[0, 3], table2bottle[1, 3]
        return transform_from(rotation_z(yaw)[:3, :3], [x, y, self.bottle.height])
