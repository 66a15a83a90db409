"""Cartesian path for the pour (thesis 6.4.4; MoveIt's computeCartesianPath, done here).

The tool poses of the motion are interpolated so that consecutive poses are at most
``eef_step`` apart (and ``max_angle`` in orientation), all of them are solved at once with the
analytic IK, and the path follows the solution closest to the previous joint state (branch
continuity; 2 pi representations taken into account; :func:`follow_branches` does it for many
starts at once, as the reachability scan needs). It stops at the first pose that has no
solution, jumps (a joint step above its absolute threshold, or above ``jump_threshold`` times
the mean step so far: MoveIt's relative test) or collides; the fraction of the motion achieved
is returned with the reason it stopped.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numba import njit, prange

from ..arm.collision import CollisionModel
from ..arm.ik import NO_SOLUTION_REASONS, TWO_PI
from ..arm.kinematics import UR5Kinematics
from ..geometry.transforms import (
    Array,
    Index,
    matrix_from_quaternion,
    quaternion_conjugate,
    quaternion_from_matrix,
    quaternion_multiply,
)
from .safety import Deadline

__all__ = ['CartesianPath', 'Stop', 'interpolate_poses', 'follow_branches', 'reached_fraction',
           'followed_path', 'cut_at_collision', 'cartesian_paths', 'cartesian_path']


class Stop(Enum):
    """Why a Cartesian path ended."""

    COMPLETE = 'complete'
    NO_IK = 'no IK solution'
    JOINT_JUMP = 'joint jump'
    COLLISION = 'collision'


@dataclass(frozen=True)
class CartesianPath:
    """Joint states along the motion.

    t : (m,) s on the motion's clock; q : (m, 6) rad; source : (m,) index of the motion pose
    each state reaches (-1 for interpolated ones); fraction : share of the motion achieved;
    reason : why it stopped early ('' when complete).
    """

    t: Array
    q: Array
    source: Array
    fraction: float
    reason: str
    stop: Stop = Stop.COMPLETE

    @property
    def complete(self) -> bool:
        return self.fraction >= 1.0 - 1e-12

    def at_sources(self) -> tuple[Array, Array, Array]:
        """(t, q, source index) of the states that reach motion poses."""
        keep = self.source >= 0
        return self.t[keep], self.q[keep], self.source[keep]


def _slerp(q0: Array, q1: Array, s: Array) -> Array:
    """Unit quaternions (m, 4) at fractions s (m,) between rows of q0 and q1 (m, 4), the short
    way round; nearly equal ends are interpolated linearly (then normalised)."""
    dot = np.einsum('ij,ij->i', q0, q1)
    q1 = np.where((dot < 0)[:, None], -q1, q1)
    dot = np.abs(dot)
    linear = dot > 0.9995
    theta = np.arccos(np.where(linear, 0.5, dot))             # 0.5: any value, not used
    curved = ((np.sin((1 - s) * theta)[:, None] * q0 + np.sin(s * theta)[:, None] * q1)
              / np.sin(theta)[:, None])
    out = np.where(linear[:, None], q0 + s[:, None] * (q1 - q0), curved)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def interpolate_poses(t: Array, poses: Array, eef_step: float = 0.01,
                      max_angle: float = np.radians(4)) -> tuple[Array, Array, Array]:
    """Poses (m, 4, 4) at most ``eef_step`` m / ``max_angle`` rad apart, their times and source
    indices (-1 for inserted poses). The first pose appears once (no duplicated start).

    All segments at once: each source step i-1 -> i gets n_i poses at fractions 1/n_i .. 1,
    the last one the source pose itself.
    """
    p = poses[:, :3, 3]
    q = quaternion_from_matrix(poses[:, :3, :3])
    dist = np.linalg.norm(p[1:] - p[:-1], axis=1)
    rel = quaternion_multiply(quaternion_conjugate(q[:-1]), q[1:])
    angle = 2 * np.arccos(np.minimum(1.0, np.abs(rel[:, 3])))
    counts = np.maximum(1, np.ceil(np.maximum(dist / eef_step, angle / max_angle))).astype(int)
    segment = np.repeat(np.arange(len(counts)), counts)    # source step of each new pose
    ends = np.cumsum(counts) - 1                           # where each step's last pose is
    s = (np.arange(len(segment)) - (ends - counts + 1)[segment] + 1) / counts[segment]
    T = np.tile(np.eye(4), (len(segment), 1, 1))
    T[:, :3, 3] = p[segment] + s[:, None] * (p[segment + 1] - p[segment])
    T[:, :3, :3] = matrix_from_quaternion(_slerp(q[segment], q[segment + 1], s))
    T[ends] = poses[1:]
    source = np.full(len(segment), -1)
    source[ends] = np.arange(1, len(poses))
    times = t[segment] + s * (t[segment + 1] - t[segment])
    return (np.concatenate([t[:1], times]), np.concatenate([poses[:1], T]),
            np.concatenate([np.zeros(1, dtype=int), source]))


def follow_branches(kin: UR5Kinematics, link: str, poses: Array, starts: Array, times: Array,
                    max_joint_step: float = 0.35, jump_threshold: float = 5.0,
                    deadline: Deadline | None = None, group: Index | None = None
                    ) -> tuple[Index, Array, list[Stop], list[str]]:
    """Follow poses (n, 4, 4) from each IK start (k, 6) of the first one at once; or several
    pose sets (r, n, 4, 4) at once, start j following set ``group[j]`` (k,) (the rotations of
    a motion: one IK call and one pass over the poses for all of them).

    At every pose each start takes the solution nearest to its previous state (the least
    largest joint step; 2 pi representations within the limits considered). A start stops at
    a pose without solution, at a joint step above ``max_joint_step`` rad, or (after ten
    steps) at a step norm above ``jump_threshold`` times its mean step so far (MoveIt's
    relative test). The IK of a set is seeded with its first start. The pass is compiled
    (:func:`_follow`); ``deadline`` is checked every ``DEADLINE_POSES`` poses (raises
    ``BudgetExceeded``).

    Returns
    -------
    last : (k,) index of the last pose each start reaches
    q : (k, n, 6) rad, the joint states up to ``last``
    stops : why each start stopped (Stop.COMPLETE when it reached the end)
    reasons : the same in words, with the time of ``times`` ('' when it reached the end)
    """
    sets = poses[None] if poses.ndim == 3 else poses
    r, n, k = sets.shape[0], sets.shape[1], len(starts)
    group = np.zeros(k, dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)
    first = np.full(r, -1)
    first[group[::-1]] = np.arange(k)[::-1]                 # the first start of each set
    seeds = np.where((first >= 0)[:, None], starts[np.maximum(first, 0)], 0.0)
    sols = kin.ik(sets.reshape(-1, 4, 4), link, seed=np.repeat(seeds, n, axis=0))
    solutions = np.ascontiguousarray(sols.q.reshape(r, n, -1, 6))
    counts = np.ascontiguousarray(sols.count.reshape(r, n), dtype=np.int64)
    codes = sols.reason.reshape(r, n)
    q = np.zeros((k, n, 6))
    q[:, 0] = starts
    last = np.zeros(k, dtype=np.int64)
    mean_step = np.zeros(k)
    code = np.zeros(k, dtype=np.int64)
    detail = np.zeros((k, 3))
    lower = np.asarray(kin.limits.lower, dtype=float)
    upper = np.asarray(kin.limits.upper, dtype=float)
    for begin in range(1, n, DEADLINE_POSES):
        if deadline is not None:
            deadline.check(f'following the Cartesian path at t = {times[begin]:.3f} s')
        _follow(solutions, counts, group, lower, upper, float(max_joint_step),
                float(jump_threshold), begin, min(begin + DEADLINE_POSES, n), q, last,
                mean_step, code, detail)
        if not np.any(code == _GOING):
            break
    stops, reasons = [], []
    for j in range(k):
        i, joint, value = int(detail[j, 0]), int(detail[j, 1]), float(detail[j, 2])
        if code[j] == _GOING:
            stops.append(Stop.COMPLETE)
            reasons.append('')
        elif code[j] == _NO_IK:
            stops.append(Stop.NO_IK)
            reasons.append(f'no IK solution at t = {times[i]:.3f} s '
                           f'({NO_SOLUTION_REASONS[int(codes[group[j], i])]})')
        elif code[j] == _ABSOLUTE:
            stops.append(Stop.JOINT_JUMP)
            reasons.append(f'joint jump at t = {times[i]:.3f} s: {kin.joint_names[joint]} '
                           f'would move {value:.3f} rad')
        else:
            stops.append(Stop.JOINT_JUMP)
            reasons.append(f'joint jump at t = {times[i]:.3f} s: step {value:.3f} rad is '
                           f'more than {jump_threshold} x the mean step')
    return last, q, stops, reasons


#: poses followed between two checks of the deadline
DEADLINE_POSES = 64

#: stop codes of the compiled branch following
_GOING, _NO_IK, _ABSOLUTE, _RELATIVE = 0, 1, 2, 3


@njit(cache=True, inline='always')
def _nearest_representation(cand: float, prev: float, low: float, high: float) -> float:
    """The 2 pi representation of the angle ``cand`` nearest ``prev`` if within [low, high],
    else ``cand`` itself (rad)."""
    x = cand + np.round((prev - cand) / TWO_PI) * TWO_PI
    return cand if x < low or x > high else x


@njit(cache=True, parallel=True)
def _follow(solutions: Array, counts: Index, group: Index, lower: Array, upper: Array,
            max_joint_step: float, jump_threshold: float, begin: int, end: int, q: Array,
            last: Index, mean_step: Array, code: Index, detail: Array) -> None:
    """Poses ``begin`` to ``end`` - 1 of :func:`follow_branches` for every start still going
    (``code`` 0), the starts on the cores (each is independent): solutions (r, n, 8, 6) and
    counts (r, n) of the pose sets, ``group`` (k,) the set of each start; ``q`` (k, n, 6),
    ``last`` (k,), ``mean_step`` (k,), ``code`` (k,) and ``detail`` (k, 3) (the pose where
    it stopped, the joint and the step of a jump) are updated in place."""
    for j in prange(q.shape[0]):
        g = group[j]
        for i in range(begin, end):
            if code[j] != _GOING:
                break
            if counts[g, i] == 0:
                code[j] = _NO_IK
                detail[j, 0] = i
                break
            # the solution whose largest joint step is least (the first of equals)
            best, best_max = 0, np.inf
            for c in range(counts[g, i]):
                worst = 0.0
                for m in range(6):
                    x = _nearest_representation(solutions[g, i, c, m], q[j, i - 1, m],
                                                lower[m], upper[m])
                    worst = max(worst, abs(x - q[j, i - 1, m]))
                if worst < best_max:
                    best, best_max = c, worst
            total, joint, largest = 0.0, 0, -1.0
            for m in range(6):
                step = abs(_nearest_representation(solutions[g, i, best, m], q[j, i - 1, m],
                                                   lower[m], upper[m]) - q[j, i - 1, m])
                total += step * step
                if step > largest:
                    joint, largest = m, step
            norm = np.sqrt(total)
            if best_max > max_joint_step:
                code[j] = _ABSOLUTE
                detail[j, 0], detail[j, 1], detail[j, 2] = i, joint, best_max
            elif i > 10 and norm > jump_threshold * (mean_step[j] + 1e-4):
                code[j] = _RELATIVE
                detail[j, 0], detail[j, 1], detail[j, 2] = i, joint, norm
            else:
                for m in range(6):
                    q[j, i, m] = _nearest_representation(solutions[g, i, best, m],
                                                         q[j, i - 1, m], lower[m], upper[m])
                mean_step[j] += (norm - mean_step[j]) / i
                last[j] = i


def reached_fraction(source: Array, n_source: int) -> float:
    """Share of a motion of ``n_source`` poses that states with these source indices (-1 for
    interpolated ones) achieve: the last motion pose reached, of the last one there is."""
    achieved = source[source >= 0]
    return (int(achieved.max()) if len(achieved) else 0) / max(n_source - 1, 1)


def followed_path(times: Array, q: Array, source: Array, last: int, n_source: int,
                  reason: str, stop: Stop) -> CartesianPath:
    """The path of one start followed up to state ``last`` (of ``times``, ``q`` (m, 6) and
    ``source``), with why it stopped unless it is complete; collisions not yet checked."""
    fraction = reached_fraction(source[:last + 1], n_source)
    complete = fraction >= 1
    return CartesianPath(times[:last + 1], q[:last + 1], source[:last + 1], fraction,
                         '' if complete else reason, Stop.COMPLETE if complete else stop)


def cut_at_collision(path: CartesianPath, hit: int, collision: CollisionModel,
                     n_source: int) -> CartesianPath:
    """The path up to before its first colliding state ``hit`` (at least its start), with
    the obstacle, time and clearance as the reason."""
    clearance, what = collision.clearance(path.q[hit:hit + 1])
    reason = (f'collision with the {what[0]} at t = {path.t[hit]:.3f} s '
              f'(clearance {clearance[0] * 1000:.0f} mm)')
    keep = max(hit, 1)
    return CartesianPath(path.t[:keep], path.q[:keep], path.source[:keep],
                         reached_fraction(path.source[:hit], n_source), reason, Stop.COLLISION)


def cartesian_paths(kin: UR5Kinematics, base2tool: Array, t: Array, starts: Array,
                    collision: CollisionModel | None = None, link: str = 's_model_tool0',
                    eef_step: float = 0.01, jump_threshold: float = 5.0,
                    max_joint_step: float = 0.35,
                    deadline: Deadline | None = None) -> list[CartesianPath]:
    """Follow tool poses (n, 4, 4) at times t (n,) from each IK solution ``starts`` (k, 6) of
    the first pose at once (see the module docstring), every state checked for collisions.
    ``max_joint_step`` (rad) is the absolute jump threshold per joint between consecutive
    poses. One pose set, every state of every path checked one by one: the planner and the
    scan judge many rotations at once with :func:`~tams_pour.planning.rotation_search.
    judge_rotations`, and the tests take this as its reference."""
    times, poses, source = interpolate_poses(t, base2tool, eef_step)
    ends, followed, stops, reasons = follow_branches(kin, link, poses, np.atleast_2d(starts),
                                                     times, max_joint_step, jump_threshold,
                                                     deadline)
    paths = []
    for j, (last, stop, reason) in enumerate(zip(ends, stops, reasons)):
        path = followed_path(times, followed[j], source, int(last), len(t), reason, stop)
        if collision is not None:
            hit = collision.colliding(path.q)
            if hit.any():
                path = cut_at_collision(path, int(np.argmax(hit)), collision, len(t))
        paths.append(path)
    return paths


def cartesian_path(kin: UR5Kinematics, base2tool: Array, t: Array, q_start: Array,
                   collision: CollisionModel | None = None, link: str = 's_model_tool0',
                   eef_step: float = 0.01, jump_threshold: float = 5.0,
                   max_joint_step: float = 0.35,
                   deadline: Deadline | None = None) -> CartesianPath:
    """The Cartesian path from one IK solution ``q_start`` (6,) of the first pose."""
    return cartesian_paths(kin, base2tool, t, np.asarray(q_start)[None], collision, link,
                           eef_step, jump_threshold, max_joint_step, deadline)[0]
