"""Reachability of a motion around the glass (thesis 7.3, figs. 7.10-7.12).

For every rotation of the motion about the glass axis (0-359 deg): can the arm reach the first
pose, and how much of the motion does the Cartesian path achieve from the best IK solution of
it (plan completion). Many rotations are judged at once by the planner's own judgement
(:func:`~tams_pour.planning.rotation_search.judge_rotations`: one IK solve for all poses of all
rotations, all starts followed in one pass, the branch continuity and jump tests of the
Cartesian path), collisions checked on every state of the paths that decide a rotation's best
completion, so the scan and the planner agree on every rotation.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..geometry.transforms import Array
from ..motion.motion import Motion
from .parameters import PourParameters
from .pourer import Pourer
from .rotation_search import judge_rotations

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
                   progress: Callable[[int, int], None] | None = None,
                   chunk: int = 60) -> Scan:
    """Completion of the motion's pour segment for rotations 0, step, ... < 360 deg, judged
    ``chunk`` rotations at a time (:func:`~tams_pour.planning.rotation_search.judge_rotations`,
    collisions only as far as the best completion needs them)."""
    segment = pourer.prepare(motion, params)
    scan = Scan(motion.meta.id, path_xy=segment.position[:, :2].copy())
    angles = np.radians(np.arange(0.0, 360.0, step_deg))
    n = len(segment)
    for first in range(0, len(angles), chunk):
        part = angles[first:first + chunk]
        judgements = judge_rotations(pourer, segment, part, params, q_seed, 'best')
        for k, angle in enumerate(part):
            best_completion, best_achieved = 0.0, np.zeros(n, dtype=bool)
            reachable = False
            for judgement in judgements[2 * k:2 * k + 2]:
                for path in judgement.paths:
                    if path is None:
                        continue
                    reachable = True
                    if path.fraction > best_completion:
                        reached = path.source[path.source >= 0]
                        done = int(reached.max()) if len(reached) else 0
                        best_completion = path.fraction
                        best_achieved = np.arange(n) <= done
            scan.results.append(RotationResult(float(angle), reachable, best_completion,
                                               best_achieved))
        if progress:
            progress(min(first + chunk, len(angles)), len(angles))
    return scan
