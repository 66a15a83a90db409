"""What a pour is planned with: the parameters of Pour.srv and the planner's own (thesis 6.7),
the part of a motion that pours, and the grip's regrasp of the mouth frames (6.4.1-6.4.2).

Lengths in m, angles in rad (Pour.srv and the parameter server say degrees: converted at the
edge), accelerations in rad/s^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..cell.config import ArmLimits
from ..geometry.transforms import Array
from ..motion.motion import Motion
from .timing import JERK_SCOPES, TOPP_METHODS

__all__ = ['PourParameters', 'ROTATION_CHOICES', 'pour_segment', 'regrasp']

ROTATION_CHOICES = ('best', 'first')


@dataclass(frozen=True)
class PourParameters:
    """The parameters of Pour.srv (thesis 6.7) and the planner's own.

    max_acceleration (rad/s^2) and max_velocity (rad/s) bound every joint (None: the cell's
    limits); max_distance (m), min_tilt (rad), min_plan_completion (0-1), point_skip (>= 1);
    angles in radians (Pour.srv and the parameter server say degrees: converted at the edge).
    """

    max_acceleration: float | None = None
    max_velocity: float | None = None
    max_distance: float = 0.25
    min_tilt: float = math.radians(35.0)  # rad: below, the upright bottle nears the table
    min_plan_completion: float = 1.0
    point_skip: int = 1
    kernels: int = 20
    angle_step: float = math.radians(10.0)  # rad between the rotations tried
    eef_step: float = 0.01              # m
    upright_tolerance: float = 0.65     # rad
    max_height: float = 1.0             # m above the table
    limit_share: float = 0.95           # plan within this share of the limits
    time_budget: float = 60.0           # s of planning before giving up
    seed: int = 0                       # of the transport planner's random samples, per plan:
                                        # the same request gives the same plan, whatever came
                                        # before it
    rotation_choice: str = 'best'       # 'best': of all rotations with a complete path the one
                                        # the arm times closest to the human; 'first': the
                                        # first in the thesis' search order (6.4.2)
    jerk: str = 'scaling'               # what the jerk limit bounds in the pour: 'scaling',
                                        # the time scaling's own jerk; 'total', all of it
                                        # (timing.follow_timeline)
    topp: str = 'compiled'              # TOPP-RA's passes: 'compiled' (planning.topp_kernels)
                                        # or 'toppra' (the library: the reference)

    def __post_init__(self) -> None:
        if self.rotation_choice not in ROTATION_CHOICES:
            raise ValueError(f'rotation_choice: expected one of {", ".join(ROTATION_CHOICES)}, '
                             f'got {self.rotation_choice!r}')
        if self.jerk not in JERK_SCOPES:
            raise ValueError(f'jerk: expected one of {", ".join(JERK_SCOPES)}, got {self.jerk!r}')
        if self.topp not in TOPP_METHODS:
            raise ValueError(f'topp: expected one of {", ".join(TOPP_METHODS)}, got {self.topp!r}')

    SERVICE_ORDER = ('max_acceleration', 'max_velocity', 'max_distance', 'min_tilt',
                     'min_plan_completion', 'point_skip')

    @classmethod
    def from_service(cls, values, base: PourParameters | None = None) -> PourParameters:
        """From Pour.srv's ``parameters``: empty, ``base`` (default: the defaults); else all six,
        in the thesis' order, replacing those of ``base``."""
        base = base if base is not None else cls()
        values = list(values)
        if not values:
            return base
        if len(values) != 6:
            raise ValueError(f'parameters: expected 0 or 6 values ({", ".join(cls.SERVICE_ORDER)})'
                             f', got {len(values)}')
        if not all(math.isfinite(v) for v in values):
            raise ValueError('parameters: contains NaN or infinite values')
        acc, vel, dist, tilt, completion, skip = values
        if skip < 1 or skip != int(skip):
            raise ValueError(f'parameters: point skip must be an integer >= 1, got {skip}')
        if not 0 < completion <= 1:
            raise ValueError(f'parameters: min plan completion must be in (0, 1], got {completion}')
        if acc <= 0 or vel <= 0 or dist <= 0:
            raise ValueError('parameters: max acceleration, velocity and distance must be > 0')
        return replace(base, max_acceleration=acc, max_velocity=vel, max_distance=dist,
                       min_tilt=math.radians(tilt), min_plan_completion=completion,
                       point_skip=int(skip))

    def limits(self, cell_limits: ArmLimits) -> ArmLimits:
        """The limits to plan with; refuses values above the arm's limits."""
        for name, value, hard in (('max acceleration', self.max_acceleration,
                                   cell_limits.acceleration),
                                  ('max velocity', self.max_velocity, cell_limits.velocity)):
            if value is not None and np.any(value > hard + 1e-9):
                raise ValueError(f'{name} {value} exceeds the arm limit {hard.min():.4g}')
        vel = np.full(6, self.max_velocity) if self.max_velocity else cell_limits.velocity
        acc = (np.full(6, self.max_acceleration) if self.max_acceleration
               else cell_limits.acceleration)
        share = self.limit_share
        return ArmLimits(cell_limits.lower, cell_limits.upper, vel * share, acc * share,
                         cell_limits.jerk * share, cell_limits.effort)


def pour_segment(motion: Motion, params: PourParameters) -> Motion:
    """The part of the motion that pours: first to last pose tilted more than ``min_tilt`` and
    within ``max_distance`` of the glass; point skip; times from its start."""
    if len(motion) < 2:
        raise ValueError(f'motion {motion.meta.id}: has {len(motion)} poses')
    keep = (motion.tilt() > params.min_tilt) & (
        motion.distance_to_origin() <= params.max_distance)
    if keep.sum() < 2:
        raise ValueError(f'motion {motion.meta.id}: no part is tilted more than '
                         f'{math.degrees(params.min_tilt):g} deg within {params.max_distance} m '
                         f'of the glass')
    index = np.flatnonzero(keep)
    segment = motion.select(np.arange(index[0], index[-1] + 1))
    return segment.point_skip(params.point_skip).rebased()


def regrasp(glass2mouth: Array, side: float = 1.0) -> Array:
    """Mouth frames (n, 4, 4) with the same bottle axis (z) and x on the horizontal tilt axis
    ``side * (z_world x axis)``, kept continuous; where the bottle is upright the previous x.

    Vectorised over the poses (the scan calls it for every rotation and side): the tilt axes
    are computed at once, upright poses take the last tilted pose's axis (the first pose's own
    x before any), and the sign that keeps consecutive axes within 90 deg is a running product.
    """
    out = np.array(glass2mouth, dtype=float)
    n = len(out)
    if n == 0:
        return out
    z = out[:, :3, 2]
    h = np.stack([-z[:, 1], z[:, 0], np.zeros(n)], axis=1) * side     # (0, 0, 1) x z
    norm = np.linalg.norm(h, axis=1)
    tilted = norm >= 1e-3
    h[tilted] /= norm[tilted, None]
    # upright: the last tilted axis before it (forward fill), or pose 0's own x
    last = np.where(tilted, np.arange(n), -1)
    np.maximum.accumulate(last, out=last)
    h = np.where((last >= 0)[:, None], h[np.maximum(last, 0)], out[0, :3, 0])
    dots = np.einsum('ij,ij->i', h[1:], h[:-1])
    flips = np.where(dots < 0, -1.0, 1.0)
    signs = np.concatenate([[1.0], np.cumprod(flips)])
    # an exactly perpendicular successor starts over with +1 (the loop's h @ prev < 0 test)
    for k in np.flatnonzero(dots == 0) + 1:
        signs[k:] *= 1.0 / signs[k]
    h *= signs[:, None]
    y = np.cross(z, h)
    out[:, :3, 0], out[:, :3, 1] = h, y / np.linalg.norm(y, axis=1, keepdims=True)
    return out
