"""A simulated 3-finger gripper and the bottles it can hold, without ROS.

Fingers turn at constant speed between ``open`` and ``closed``. Closing with a free bottle's
grasp point within ``grasp_tolerance`` of the tool frame grasps it (the nearest, when several
are): the fingers stop where they touch its body and the bottle then moves rigidly with the
tool frame. Opening releases it; a released bottle stands upright on the table below where it
was let go. The bottles are named (their tf frames); one, none or the cell's only bottle may be
held at the start.
"""
from __future__ import annotations

import math

import numpy as np

from ..cell.config import Bottle
from ..cell.gripper import FingerGeometry, grasp_transform
from ..geometry.transforms import Array, invert_transform, rotation_z, transform_from

__all__ = ['SimulatedGripper']


class SimulatedGripper:
    """Finger angle and bottle states on an external clock (s).

    Parameters
    ----------
    fingers : FingerGeometry
    bottles : dict, name -> (Bottle, table2bottle (4, 4)), where each stands when free
    table_frame, tool_frame : str
    held : str or None, the bottle in the gripper at the start
    grasp_tolerance : float, m
    """

    def __init__(self, fingers: FingerGeometry, bottles: dict[str, tuple[Bottle, Array]],
                 table_frame: str, tool_frame: str, held: str | None = None,
                 grasp_tolerance: float = 0.03) -> None:
        if held is not None and held not in bottles:
            raise ValueError(f'held bottle {held!r} is not one of {sorted(bottles)}')
        self.fingers = fingers
        self.bottles = {name: bottle for name, (bottle, _) in bottles.items()}
        self.table_frame = table_frame
        self.tool_frame = tool_frame
        self.grasp_tolerance = grasp_tolerance
        self._poses = {name: (grasp_transform(bottle) if name == held
                              else np.array(pose, dtype=float))
                       for name, (bottle, pose) in bottles.items()}
        self.held = held
        self._from = self._to = (self._contact(held) if held is not None else fingers.open)
        self._t0 = 0.0

    def _contact(self, name: str) -> float:
        return self.fingers.contact_angle(self.bottles[name].body_radius)

    @property
    def held_bottle(self) -> Bottle | None:
        return None if self.held is None else self.bottles[self.held]

    def parent(self, name: str) -> str:
        """The frame bottle ``name``'s pose is in: the tool frame while held, else the table."""
        return self.tool_frame if name == self.held else self.table_frame

    def pose(self, name: str) -> Array:
        """parent2bottle (4, 4) of bottle ``name``."""
        return self._poses[name]

    def finger_angle(self, t: float) -> float:
        span = self._to - self._from
        if span == 0:
            return self._to
        progress = min(1.0, (t - self._t0) * self.fingers.velocity / abs(span))
        return self._from + span * progress

    def motion_end(self) -> float:
        return self._t0 + abs(self._to - self._from) / self.fingers.velocity

    def close(self, t: float, table2tool: Array) -> bool:
        """Start closing at ``t``; returns whether a bottle is grasped.

        ``table2tool`` (4, 4) is the tool frame in the table frame now.
        """
        if self.held is None:
            reach = []
            for name, bottle in self.bottles.items():
                grasp_point = self._poses[name] @ invert_transform(grasp_transform(bottle))
                distance = float(np.linalg.norm(grasp_point[:3, 3] - table2tool[:3, 3]))
                if distance <= self.grasp_tolerance:
                    reach.append((distance, name))
            if reach:
                self.held = min(reach)[1]
                self._poses[self.held] = grasp_transform(self.bottles[self.held])
        target = self._contact(self.held) if self.held is not None else self.fingers.closed
        self._from, self._to, self._t0 = self.finger_angle(t), target, t
        return self.held is not None

    def open(self, t: float, table2tool: Array) -> tuple[str, Array] | None:
        """Start opening at ``t``; returns (name, table2bottle) of a held bottle put down."""
        released = None
        if self.held is not None:
            name = self.held
            pose = self._standing_below(table2tool @ self._poses[name], self.bottles[name])
            self._poses[name] = pose
            self.held = None
            released = (name, pose)
        self._from, self._to, self._t0 = self.finger_angle(t), self.fingers.open, t
        return released

    @staticmethod
    def _standing_below(table2bottle: Array, bottle: Bottle) -> Array:
        """Upright on the table under ``table2bottle``, keeping its heading (yaw)."""
        axis = table2bottle[:3, 0]
        yaw = math.atan2(axis[1], axis[0]) if math.hypot(axis[0], axis[1]) > 1e-6 else 0.0
        x, y = table2bottle[0, 3], table2bottle[1, 3]
        return transform_from(rotation_z(yaw)[:3, :3], [x, y, bottle.height])
