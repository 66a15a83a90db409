"""Checks that keep a pour request from spilling, dropping the bottle or colliding.

Each check raises :class:`RequestRefused` (a ``ValueError``) naming the input and the reason,
before anything moves; the trajectory server answers ``success: false`` and publishes the
reason. The limits of the arm itself are checked elsewhere (``joint_trajectory.check_limits``
on every trajectory before it is sent).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..cell.config import Cell
from ..cell.gripper import FingerGeometry
from ..errors import Canceled, PourError, RequestRefused
from ..geometry.robot_model import Tree
from ..geometry.transforms import Array, rotation_z

__all__ = ['RequestRefused', 'SafetyConfig', 'Surface', 'Deadline', 'BudgetExceeded',
           'upright_glass', 'check_motion_valid', 'check_release',
           'bottle_held', 'check_planning_limits', 'check_smooth_request', 'release_surfaces']


@dataclass(frozen=True)
class SafetyConfig:
    """What the trajectory server refuses (private parameters of the same names).

    max_glass_tilt : rad, the glass axis from the table normal
    allow_invalid_motions : replay motions the extractor marked invalid
    min_acceleration, min_velocity : rad/s^2, rad/s; lower planning limits are refused
    release_height : m, largest height of the bottle bottom above a surface to let go
    release_tilt : rad, largest tilt of the bottle axis to let go
    smooth_max_poses, smooth_max_kernels : the largest /smooth request
    check_bottle_held : refuse pours unless the fingers rest on the bottle
    driver_timeout : s without an action status from the arm driver before it counts as gone
    """

    max_glass_tilt: float = math.radians(5.0)
    allow_invalid_motions: bool = False
    min_acceleration: float = 0.1
    min_velocity: float = 0.05
    release_height: float = 0.01
    release_tilt: float = math.radians(10.0)
    smooth_max_poses: int = 20000
    smooth_max_kernels: int = 200
    check_bottle_held: bool = True
    driver_timeout: float = 1.0


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle the bottle can stand on: its centre frame in the table frame
    (top surface, z up) and the half sizes (m) along its x and y."""

    name: str
    table2surface: Array
    half_x: float
    half_y: float


def upright_glass(table2glass: Array, max_tilt: float, what: str = 'glass pose') -> Array:
    """The glass pose (4, 4) in the table frame with only its yaw kept; refuses a glass whose
    axis is more than ``max_tilt`` rad from the table normal (it would be poured beside)."""
    table2glass = np.asarray(table2glass, dtype=float)
    axis = table2glass[:3, 2]
    tilt = math.degrees(math.acos(float(np.clip(axis[2], -1.0, 1.0))))
    if tilt > math.degrees(max_tilt) + 1e-9:
        raise RequestRefused(f'{what}: the glass axis is {tilt:.1f} deg from the table normal '
                             f'(at most {math.degrees(max_tilt):.1f} deg): the glass is not '
                             f'upright')
    x = table2glass[:3, 0]
    out = rotation_z(math.atan2(x[1], x[0]) if math.hypot(x[0], x[1]) > 1e-9 else 0.0)
    out[:3, 3] = table2glass[:3, 3]
    return out


def check_motion_valid(motion_id: int, valid: bool, failure: object, allow: bool) -> None:
    """Refuse a motion the extractor marked invalid unless replaying them is allowed."""
    if not valid and not allow:
        raise RequestRefused(f'motion {motion_id} is marked invalid by the extractor '
                             f'({failure or "no reason"}); set ~allow_invalid_motions to replay it')


def release_surfaces(cell: Cell, tree: Tree) -> list[Surface]:
    """Where the cell's bottle can stand: the table top and the scale's weighing plate."""
    table, scale = cell.table, cell.scale
    return [Surface('table', np.eye(4), table.size[0] / 2, table.size[1] / 2),
            Surface('scale', tree.fixed_transform(table.frame, scale.frame), scale.size[0] / 2,
                    scale.size[1] / 2)]


def check_release(table2bottom: Array, surfaces: Sequence[Surface], keep_out: Sequence[tuple],
                  radius: float, max_height: float, max_tilt: float) -> str:
    """Where the bottle would stand if let go now; refuses unless it stands on a surface.

    table2bottom : (4, 4), the centre of the bottle's base, z along the bottle axis (table frame)
    keep_out : (name, x, y, r) circles on the table (the glass) the bottle must not land on
    radius : m, the bottle's base radius
    Returns the surface's name; raises RequestRefused naming the reason.
    """
    tilt = math.acos(float(np.clip(table2bottom[2, 2], -1.0, 1.0)))
    if tilt > max_tilt:
        raise RequestRefused(f'the bottle is tilted {math.degrees(tilt):.0f} deg (at most '
                             f'{math.degrees(max_tilt):.0f} deg to let go): it would fall')
    p = table2bottom[:3, 3]
    for name, x, y, r in keep_out:
        if math.hypot(p[0] - x, p[1] - y) < r + radius:
            raise RequestRefused(f'the bottle would be put down on the {name}')
    heights = []
    for s in surfaces:
        local = np.linalg.solve(s.table2surface, np.append(p, 1.0))[:3]
        if abs(local[0]) <= s.half_x and abs(local[1]) <= s.half_y:
            if -0.005 <= local[2] <= max_height:
                return s.name
            heights.append(f'{local[2] * 1000:.0f} mm above the {s.name}')
    where = ', '.join(heights) if heights else 'over no surface it can stand on'
    raise RequestRefused(f'the bottle is held {where} (at most {max_height * 1000:.0f} mm to '
                         f'let go): it would drop')


def bottle_held(finger_angles: Array, fingers: FingerGeometry, body_radius: float,
                tolerance: float = 0.015) -> bool:
    """Whether the fingers (angles in rad) rest where they touch the bottle body, i.e. stopped
    on the bottle; open fingers or fingers closed on nothing hold no bottle."""
    contact = fingers.contact_angle(body_radius)
    angles = np.asarray(finger_angles, dtype=float)
    return bool(len(angles)) and bool(np.all(np.abs(angles - contact) <= tolerance))


def check_planning_limits(acceleration, velocity, config: SafetyConfig) -> None:
    """Refuse planning limits so low that the planner cannot finish a pour in its budget
    (a joint move of 1 rad at 0.1 rad/s^2 already takes 6.3 s)."""
    for name, value, least, unit in (('max acceleration', acceleration, config.min_acceleration,
                                      'rad/s^2'),
                                     ('max velocity', velocity, config.min_velocity, 'rad/s')):
        if value is not None and np.any(np.asarray(value) < least):
            raise RequestRefused(f'{name} {np.min(value):g} {unit} is below the least the '
                                 f'pourer plans with ({least:g} {unit}, ~min_{name.split()[1]})')


def check_smooth_request(poses: int, kernels: int, config: SafetyConfig) -> None:
    if kernels < 0:
        raise RequestRefused(f'kernels must be an integer >= 0, got {kernels}')
    if poses > config.smooth_max_poses:
        raise RequestRefused(f'{poses} poses: at most {config.smooth_max_poses} '
                             f'(~smooth_max_poses)')
    if kernels > config.smooth_max_kernels:
        raise RequestRefused(f'{kernels} kernels: at most {config.smooth_max_kernels} '
                             f'(~smooth_max_kernels)')


class BudgetExceeded(PourError, RuntimeError):
    """The planning time budget was used up; the message says during what. Not a
    PlanningError on purpose: the planner's per-attempt handlers must not swallow it."""


class Deadline:
    """A planning time budget, checked inside the planner's loops (not only between rotations).

    ``clock`` is injectable so that tests can count checks instead of timing them; ``abort``
    (a cancel) makes the next check raise :class:`~tams_pour.errors.Canceled`.
    """

    def __init__(self, seconds: float, clock: Callable[[], float] = time.perf_counter,
                 abort: Callable[[], bool] | None = None) -> None:
        self.seconds = seconds
        self.clock = clock
        self.abort = abort
        self.end = clock() + seconds

    def check(self, doing: str) -> None:
        if self.abort is not None and self.abort():
            raise Canceled(f'cancelled while planning ({doing})')
        if self.clock() > self.end:
            raise BudgetExceeded(f'planning time budget of {self.seconds:g} s used up '
                                 f'({doing})')

    @classmethod
    def never(cls) -> Deadline:
        return cls(math.inf)
