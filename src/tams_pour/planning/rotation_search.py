"""Judging many rotations of a motion about the glass axis at once (thesis 6.4.2-6.4.4).

The planner's rotation search and the reachability scan both ask, for rotations of the pour
segment about the glass axis: which IK solutions does the first pose have, and how far does
the Cartesian path get from each of them. :func:`judge_rotations` answers it for any number of
rotations in one pass, the single judgement both use (so they agree on every rotation):

- rotating the motion about the glass axis commutes with the regrasp (its tilt axis is
  horizontal in the glass frame) and with the pose interpolation (rigid motions keep step
  lengths and angles), so the interpolated tool poses are computed once per side in the glass
  frame and only turned per rotation;
- the IK of every pose of every rotation is one (compiled) call, and all starts of all
  rotations follow their branches in one pass over the poses
  (:func:`~tams_pour.planning.cartesian.follow_branches`);
- collisions are checked on every state the planner would keep, for all paths in one call;
  ``collisions`` says which paths need it: 'all' of them (the planner's thesis order, the
  reference), per rotation only as many as it takes to know the best completion ('best': the
  scan; starts in order of their collision-free completion bound, stopping when no later one
  can beat the best found), or 'none' (the planner's choice of the best rotation checks the
  candidates it ranks first with :func:`check_path`, one by one). A path whose collisions
  were not checked says so in its reason.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit, prange

from ..arm.collision import CollisionModel
from ..arm.kinematics import UR5Kinematics
from ..geometry.transforms import Array
from ..motion.motion import Motion
from .cartesian import (
    CartesianPath,
    cut_at_collision,
    follow_branches,
    followed_path,
    interpolate_poses,
)
from .parameters import PourParameters, regrasp
from .safety import Deadline

__all__ = ['RotationJudgement', 'RotationScene', 'judge_rotations', 'check_path',
           'COLLISION_MODES']

COLLISION_MODES = ('all', 'best', 'none')


class RotationScene(Protocol):
    """What the judgement reads of the planner (a :class:`~tams_pour.planning.pourer.Pourer`
    is one): the arm's kinematics and tool frame, the glass in the base frame, the bottle's
    grasp, the collision model."""

    kin: UR5Kinematics
    tool: str
    base2glass: Array
    mouth2tool: Array
    collision: CollisionModel


@dataclass(frozen=True)
class RotationJudgement:
    """One rotation and grip side: the mouth frames, and per IK start of the first pose
    (nearest the seed first) its Cartesian path, or None where the first pose collides."""

    angle: float                    # rad about the glass axis
    side: float                     # +-1, the grip's side about the bottle axis
    glass2mouth: Array              # (n, 4, 4) the rotated, regrasped motion
    starts: Array                   # (k, 6) rad
    paths: list[CartesianPath | None]
    unreachable: str                # why the first pose has no IK solution ('' if it has)

    @property
    def results(self) -> list[tuple[Array, CartesianPath | None, str]]:
        """(q_start, path or None, reason) per start, the form the planner records."""
        return [(q0, path, path.reason if path is not None else 'the first pose collides')
                for q0, path in zip(self.starts, self.paths)]

    @property
    def reachable(self) -> bool:
        """The first pose has an IK solution free of collision."""
        return any(path is not None for path in self.paths)


def _turns(angles: Array) -> Array:
    """Rotations about z (r, 4, 4) by ``angles`` (r,) rad."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.tile(np.eye(4), (len(angles), 1, 1))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
    return out


@njit(cache=True, parallel=True)
def _turned(left: Array, right: Array) -> Array:
    """left[a] @ right[i] (r, m, 4, 4) of transforms left (r, 4, 4) and right (m, 4, 4)
    (rigid: the last row kept [0, 0, 0, 1]); numpy's stacked 4 x 4 products cost ten times
    more."""
    r, m = left.shape[0], right.shape[0]
    out = np.zeros((r, m, 4, 4))
    for a in prange(r):
        for i in range(m):
            for row in range(3):
                for col in range(4):
                    out[a, i, row, col] = (left[a, row, 0] * right[i, 0, col]
                                           + left[a, row, 1] * right[i, 1, col]
                                           + left[a, row, 2] * right[i, 2, col]
                                           + left[a, row, 3] * right[i, 3, col])
            out[a, i, 3, 3] = 1.0
    return out


def judge_rotations(pourer: RotationScene, segment: Motion, angles: Sequence[float],
                    params: PourParameters, seed: Array, collisions: str = 'all',
                    deadline: Deadline | None = None) -> list[RotationJudgement]:
    """Judgements of every rotation in ``angles`` (rad) for both grip sides (+1 then -1 per
    angle), see the module docstring; ``seed`` (6,) rad orders the IK starts."""
    if collisions not in COLLISION_MODES:
        raise ValueError(f'collisions: expected one of {COLLISION_MODES}, got {collisions!r}')
    turn = np.asarray(angles, dtype=float)
    turns = _turns(turn)
    n_source = len(segment)
    judged: dict[tuple[int, float], RotationJudgement] = {}
    # (judgement key, index among its paths, the path) of every start followed, for the
    # collision pass
    pending = []
    for side in (1.0, -1.0):
        glass2mouth = regrasp(segment.transforms(), side)
        times, glass2tool, source = interpolate_poses(segment.time,
                                                      glass2mouth @ pourer.mouth2tool,
                                                      params.eef_step)
        base2tool = _turned(pourer.base2glass @ turns, glass2tool)          # (r, m, 4, 4)
        first = pourer.kin.ik(base2tool[:, 0], pourer.tool, seed=seed)
        counts = first.count
        starts = [first.q[a, :counts[a]] for a in range(len(turn))]
        every = np.concatenate(starts) if counts.sum() else np.zeros((0, 6))
        free = ~pourer.collision.colliding(every) if len(every) else np.zeros(0, dtype=bool)
        free_of = np.split(free, np.cumsum(counts)[:-1])
        group = np.concatenate([np.full(int(f.sum()), a) for a, f in enumerate(free_of)]
                               ).astype(int)
        if len(group):
            followed_starts = np.concatenate([s[f] for s, f in zip(starts, free_of)])
            last, q, stops, reasons = follow_branches(
                pourer.kin, pourer.tool, base2tool, followed_starts, times,
                jump_threshold=5.0, deadline=deadline, group=group)
        else:
            last, q, stops, reasons = np.zeros(0, dtype=int), np.zeros((0, 0, 6)), [], []
        cursor = 0
        for a, angle in enumerate(turn):
            paths: list[CartesianPath | None] = []
            for ok in free_of[a]:
                if not ok:
                    paths.append(None)
                    continue
                j = cursor
                cursor += 1
                path = followed_path(times, q[j], source, int(last[j]), n_source, reasons[j],
                                     stops[j])
                paths.append(path)
                pending.append(((a, side), len(paths) - 1, path))
            why = '' if counts[a] else f'first pose unreachable: {first.why(a)}'
            judged[(a, side)] = RotationJudgement(
                float(angle), side, turns[a] @ glass2mouth, starts[a], paths, why)
    _check_collisions(pourer, judged, pending, params, collisions, n_source)
    return [judged[(a, side)] for a in range(len(turn)) for side in (1.0, -1.0)]


UNCHECKED = 'collisions not checked'


def _unchecked(path: CartesianPath) -> CartesianPath:
    reason = f'{path.reason}; {UNCHECKED}' if path.reason else UNCHECKED
    return CartesianPath(path.t, path.q, path.source, path.fraction, reason, path.stop)


def check_path(pourer: RotationScene, path: CartesianPath, n_source: int) -> CartesianPath:
    """The path of a 'none' judgement with its collisions checked: cut before the first
    colliding state (with the reason), else as it was (its reason without the note)."""
    hit = pourer.collision.first_collisions([path.q])[0]
    if hit >= 0:
        return cut_at_collision(path, hit, pourer.collision, n_source)
    reason = path.reason.replace(f'; {UNCHECKED}', '').replace(UNCHECKED, '')
    return CartesianPath(path.t, path.q, path.source, path.fraction, reason, path.stop)


def _check_collisions(pourer: RotationScene, judged: dict, pending: list, params: PourParameters,
                      mode: str, n_source: int) -> None:
    """Replace the followed paths in ``judged`` by their collision-checked versions (see the
    module docstring for ``mode``)."""
    def apply(items):
        hits = pourer.collision.first_collisions([path.q for _, _, path in items])
        for (key, index, path), hit in zip(items, hits):
            if hit >= 0:
                judged[key].paths[index] = cut_at_collision(path, hit, pourer.collision,
                                                            n_source)
    if mode == 'all':
        apply(pending)
        return
    if mode == 'none':
        for key, index, path in pending:
            judged[key].paths[index] = _unchecked(path)
        return
    # 'best': per rotation (both sides), starts by their collision-free bound, until no
    # unchecked start can beat the best checked completion
    by_angle: dict[int, list] = {}
    for item in pending:
        by_angle.setdefault(item[0][0], []).append(item)
    queues = {a: sorted(items, key=lambda it: -it[2].fraction) for a, items in by_angle.items()}
    best = {a: -1.0 for a in queues}
    checked: set[tuple] = set()                    # (judgement key, path index)
    while True:
        wave = []
        for a, queue in queues.items():
            while queue and queue[0][2].fraction <= best[a]:
                queue.pop(0)                       # cannot beat the best: left unchecked
            if queue:
                wave.append(queue.pop(0))
        if not wave:
            break
        apply(wave)
        for key, index, _ in wave:
            checked.add((key, index))
            best[key[0]] = max(best[key[0]], judged[key].paths[index].fraction)
    for key, index, path in pending:
        if (key, index) not in checked:
            judged[key].paths[index] = _unchecked(path)
