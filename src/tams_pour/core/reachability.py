"""Reachability of a motion around the glass (thesis 7.3, figs. 7.10-7.12).

For every rotation of the motion about the glass axis (0-359 deg): can the arm reach the first
pose, and how much of the motion does the Cartesian path achieve from the best IK solution of
it (plan completion). All IK solutions of a rotation come from one vectorised solve and all
starts are followed at once (:func:`~tams_pour.core.cartesian.follow_branches`, the branch
continuity and jump tests of the Cartesian path), and every state is checked for collisions:
each rotation is judged by the planner's own :meth:`~tams_pour.core.planning.Pourer.
cartesian_for_rotation`, so the scan and the planner agree on every rotation.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .geometry import Array
from .motion import Motion
from .planning import Pourer, PourParameters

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
                   progress: Callable[[int, int], None] | None = None) -> Scan:
    """Completion of the motion's pour segment for rotations 0, step, ... < 360 deg."""
    segment = pourer.prepare(motion, params)
    scan = Scan(motion.meta.id, path_xy=segment.position[:, :2].copy())
    angles = np.radians(np.arange(0.0, 360.0, step_deg))
    for k, angle in enumerate(angles):
        best_completion, best_achieved, reachable = 0.0, np.zeros(len(segment), dtype=bool), False
        for side in (1.0, -1.0):
            _, results, _ = pourer.cartesian_for_rotation(segment, float(angle), params, q_seed,
                                                          side)
            for _, path, _ in results:
                if path is None:
                    continue
                reachable = True
                reached = path.source[path.source >= 0]
                done = int(reached.max()) if len(reached) else 0
                if path.fraction > best_completion:
                    best_completion = path.fraction
                    best_achieved = np.arange(len(segment)) <= done
        scan.results.append(RotationResult(float(angle), reachable, best_completion,
                                           best_achieved))
        if progress:
            progress(k + 1, len(angles))
    return scan
