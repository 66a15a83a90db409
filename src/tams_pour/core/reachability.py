"""Reachability of a motion around the glass (thesis 7.3, figs. 7.10-7.12).

For every rotation of the motion about the glass axis (0-359 deg): can the arm reach the first
pose, and how much of the motion does the Cartesian path achieve from the best IK solution of
it (plan completion). All IK solutions of a rotation come from one vectorised solve and all
starts are followed at once (:func:`~tams_pour.core.cartesian.follow_branches`, the branch
continuity and jump tests of the Cartesian path); collisions are checked on every
``collision_stride``-th pose of the followed paths.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cartesian import follow_branches, interpolate_poses
from .geometry import Array, rotate_about_z
from .motion import Motion
from .planning import Pourer, PourParameters, regrasp

__all__ = ['RotationResult', 'Scan', 'scan_rotations']



@dataclass(frozen=True)
class RotationResult:
    angle: float                  # rad
    reachable: bool               # the first pose has an IK solution free of collision
    completion: float             # best share of the motion achieved (0 when unreachable)
    achieved: Array               # (n,) bool per motion pose of the best start


@dataclass
class Scan:
    motion_id: int
    results: list = field(default_factory=list)
    path_xy: Array | None = None        # (n, 2) the unrotated pour path, glass frame

    @property
    def reachable(self) -> list:
        return [r for r in self.results if r.reachable]

    @property
    def average(self) -> float:
        """Mean completion over the rotations whose first pose is reachable (fig. 7.12)."""
        r = self.reachable
        return float(np.mean([x.completion for x in r])) if r else 0.0

    @property
    def best(self) -> float:
        return max((x.completion for x in self.results), default=0.0)

    def to_json(self) -> dict:
        return {'motion': self.motion_id, 'average': self.average, 'best': self.best,
                'rotations': [{'deg': round(math.degrees(r.angle), 3), 'reachable': r.reachable,
                               'completion': round(r.completion, 4)} for r in self.results]}


def scan_rotations(pourer: Pourer, motion: Motion, q_seed: Array,
                   params: PourParameters = PourParameters(), step_deg: float = 1.0,
                   collision_stride: int = 3,
                   progress: Callable[[int, int], None] | None = None) -> Scan:
    """Completion of the motion's pour segment for rotations 0, step, ... < 360 deg."""
    segment = pourer.prepare(motion, params)
    scan = Scan(motion.meta.id, path_xy=segment.position[:, :2].copy())
    angles = np.radians(np.arange(0.0, 360.0, step_deg))
    for k, angle in enumerate(angles):
        best_completion, best_achieved, reachable = 0.0, np.zeros(len(segment), dtype=bool), False
        for side in (1.0, -1.0):
            glass2mouth = regrasp(rotate_about_z(segment.transforms(), angle), side)
            tool = pourer.tool_poses(glass2mouth)
            times, poses, source = interpolate_poses(segment.time, tool, params.eef_step)
            starts = pourer.kin.ik(poses[0], pourer.tool, seed=q_seed).solutions(0)
            if len(starts):
                starts = starts[~pourer.collision.colliding(starts)]
            if not len(starts):
                continue
            reachable = True
            last, q, _ = follow_branches(pourer.kin, pourer.tool, poses, starts, times)
            for j in range(len(starts)):
                check = np.arange(0, last[j] + 1, collision_stride)
                hit = pourer.collision.colliding(q[j, check])
                end = int(check[np.argmax(hit)]) - 1 if hit.any() else int(last[j])
                reached = source[:end + 1]
                done = int(reached[reached >= 0].max()) if np.any(reached >= 0) else 0
                completion = done / max(len(segment) - 1, 1)
                if completion > best_completion:
                    best_completion = completion
                    best_achieved = np.arange(len(segment)) <= done
        scan.results.append(RotationResult(float(angle), reachable, best_completion,
                                           best_achieved))
        if progress:
            progress(k + 1, len(angles))
    return scan
