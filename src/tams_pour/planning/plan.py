"""What planning a pour gives: the plan (:class:`Plan`), the record of every rotation tried
(:class:`Attempt`, :class:`Outcome`), the fidelity to the human's motion, and the cheap
estimate the rotations' paths are ranked by before any is timed in full."""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from scipy.interpolate import CubicSpline

from ..cell.config import ArmLimits
from ..geometry.transforms import Array
from ..motion.motion import Motion
from .cartesian import CartesianPath, Stop
from .timing import TimedPath, increasing, max_path_speed

__all__ = ['Plan', 'Fidelity', 'Attempt', 'Outcome', 'rank_estimates', 'travel', 'STOP_OUTCOME']


def rank_estimates(paths: list[CartesianPath], limits: ArmLimits,
                   step: float = 0.01) -> Array:
    """A quick estimate (len(paths),) of each path's duration ratio: the human time over
    the path divided by the fastest path speed the velocity and acceleration limits allow at
    each point (:func:`~tams_pour.planning.timing.max_path_speed`, capped at the human's speed),
    on a grid every ``step`` s; the speeding up and slowing down between are left out. One
    vectorised evaluation for all paths: it ranks the candidates for full timing."""
    # paths over the same human times (all complete ones) share one spline fit, their
    # joints side by side
    groups: dict[bytes, tuple[Array, list[tuple[int, Array]]]] = {}    # by the times s
    for k, path in enumerate(paths):
        s, q, _ = path.at_sources()
        s, q = increasing(s - s[0], q)
        groups.setdefault(s.tobytes(), (s, []))[1].append((k, q))
    d1_parts: list[Array] = []
    d2_parts: list[Array] = []
    owner, widths = [], []
    for s, members in groups.values():
        spline = CubicSpline(s, np.concatenate([q for _, q in members], axis=1), axis=0)
        grid = np.arange(0.5 * step, max(float(s[-1]), step), step)
        for derivative, parts in ((1, d1_parts), (2, d2_parts)):
            values = spline(grid, derivative).reshape(len(grid), len(members), 6)
            parts.append(values.transpose(1, 0, 2).reshape(-1, 6))
        owner.append(np.repeat([k for k, _ in members], len(grid)))
        widths.append(np.full(len(grid) * len(members), step / max(float(s[-1]), 1e-9)))
    speed = np.minimum(max_path_speed(np.concatenate(d1_parts), np.concatenate(d2_parts),
                                      limits), 1.0)
    return np.asarray(np.bincount(np.concatenate(owner),
                                  np.concatenate(widths) / np.maximum(speed, 1e-3),
                                  minlength=len(paths)), dtype=float)


def travel(path: CartesianPath) -> float:
    """Joint travel (rad) along a path: the sum of all joints' steps."""
    return float(np.abs(np.diff(path.q, axis=0)).sum())



@dataclass(frozen=True)
class Fidelity:
    """How closely the robot's bottle mouth keeps the human timeline (pour part only)."""

    duration_ratio: float           # robot / human
    deviation_median: float         # m, robot mouth at human time t vs the human's at t
    deviation_max: float            # m
    lag_max: float                  # s, largest delay reaching a waypoint
    ratio_bound: float = 1.0        # the least duration ratio the arm's limits allow this path
                                    # (rest to rest, jerk and reserves left out)
    jerk_share: float = 0.0         # largest joint jerk of the timed pour / the cell's limit
                                    # (finite differences of the samples sent)

    def line(self) -> str:
        return (f'duration ratio robot/human {self.duration_ratio:.3f} (the limits allow '
                f'{self.ratio_bound:.3f} at best), time-synchronised mouth deviation median '
                f'{self.deviation_median * 1000:.1f} mm, max {self.deviation_max * 1000:.1f} mm, '
                f'largest lag {self.lag_max:.3f} s, jerk {self.jerk_share:.2f} of the limit')


class Outcome(Enum):
    """What became of one attempt (a rotation, a side and an IK start of its first pose)."""

    PLANNED = 'planned'
    UNREACHABLE = 'first pose unreachable'
    FIRST_POSE_COLLIDES = 'the first pose collides'
    NO_IK = 'no IK solution'
    JOINT_JUMP = 'joint jump'
    COLLISION = 'collision'
    INCOMPLETE = 'below the plan completion asked for'
    TIMING = 'no timing or transport'


STOP_OUTCOME = {Stop.NO_IK: Outcome.NO_IK, Stop.JOINT_JUMP: Outcome.JOINT_JUMP,
                 Stop.COLLISION: Outcome.COLLISION, Stop.COMPLETE: Outcome.INCOMPLETE}


@dataclass(frozen=True)
class Attempt:
    angle: float                    # rad about the glass axis
    side: float                     # +-1: the grip's side about the bottle axis
    q_start: Array | None           # (6,) rad, the IK start; None when there was none
    fraction: float                 # share of the motion the Cartesian path achieved
    outcome: Outcome
    detail: str = ''                # the reason in words (time, joint, obstacle)


@dataclass
class Plan:
    """A complete plan; ``trajectory`` is approach + pour + return, sampled."""

    motion: Motion                  # the pour segment as planned: glass frame, rotated
    rotation: float                 # rad about the glass axis
    cartesian: CartesianPath
    approach: TimedPath
    pour: TimedPath
    retreat: TimedPath
    trajectory: TimedPath
    human_time: Array               # (k,) s of the pour segment
    human_mouth: Array              # (k, 3) mouth positions in the base frame
    robot_mouth: Array              # (k, 3) robot mouth at the same times
    fidelity: Fidelity
    waypoint_time: Array = field(default_factory=lambda: np.zeros(0))
    # (w,) s, the human's clock at each timed waypoint; pour.arrival is the robot's (fig. 7.16)
    attempts: list[Attempt] = field(default_factory=list)
    planning_time: float = 0.0

    @property
    def pour_start(self) -> float:
        return float(self.approach.t[-1])


