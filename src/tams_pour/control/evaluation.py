"""Evaluation of an executed pour: limits on the executed samples and the liquid it poured.

The joint states the arm reported (/joint_states) are the ground truth of what it did: the
limits are checked on them (finite differences of the reported velocities: the mean
acceleration between two samples is bounded by the peak one), and the bottle-mouth path from
their forward kinematics is poured through the liquid model (thesis table 7.2: human / robot).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm.kinematics import UR5Kinematics
from ..cell.config import ArmLimits, Bottle, GlassConfig
from ..geometry.transforms import Array
from ..liquid.model import BottleModel, GlassGeometry, simulate_pour
from ..motion.motion import Motion
from ..planning.plan import Fidelity, Plan
from .adaptation import POUR_TYPES

__all__ = ['ExecutedLimits', 'executed_limits', 'Score', 'score_pour', 'mouth_path',
           'poured_with', 'Report', 'report_pour', 'batch_requests']


def batch_requests(count: int, seed: int) -> list[tuple[float, str, float]]:
    """The requests of an evaluation batch (``pour_amount_batch``, ``tune_pouring
    --validate``): (amount g, type, initial fill g), 20-150 g from 200-700 g, the four types
    in turn; the same for a seed."""
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(20, 150)), POUR_TYPES[k % 4], float(rng.uniform(200, 700)))
            for k in range(count)]


@dataclass(frozen=True)
class ExecutedLimits:
    """Largest share (1 = at the limit) of each limit over the executed samples."""

    position: float
    velocity: float
    acceleration: float

    @property
    def within(self) -> bool:
        return max(self.position, self.velocity, self.acceleration) <= 1.0 + 1e-6


def executed_limits(t: Array, q: Array, qd: Array, limits: ArmLimits) -> ExecutedLimits:
    """Limits on joint states sampled at times t (k,) s: q, qd (k, 6)."""
    t, q, qd = (np.asarray(x, dtype=float) for x in (t, q, qd))
    if len(t) < 3:
        raise ValueError('fewer than three joint states were recorded')
    position = float(np.max(np.maximum(q / limits.upper, q / limits.lower)))
    velocity = float(np.max(np.abs(qd) / limits.velocity))
    dt = np.diff(t)
    keep = dt > 1e-6
    acc = np.diff(qd, axis=0)[keep] / dt[keep, None]
    acceleration = float(np.max(np.abs(acc) / limits.acceleration)) if len(acc) else 0.0
    return ExecutedLimits(position, velocity, acceleration)


def mouth_path(kin: UR5Kinematics, q: Array, world2base: Array, tool2mouth: Array,
               tool: str) -> Array:
    """world2mouth (k, 4, 4) of joint states q (k, 6)."""
    return world2base @ kin.fk(q, tool) @ tool2mouth


@dataclass(frozen=True)
class Score:
    poured: float           # kg into the glass
    spilled: float          # kg
    left: float             # kg still in the bottle
    outflow_duration: float  # s


def poured_with(bottle: Bottle, motion: Motion) -> BottleModel:
    """The bottle as the person poured ``motion``: with the spout for the spout
    configurations (the tracked mouth is the same, the lip and the stream are not)."""
    return BottleModel(bottle, spout=bool(motion.meta.spout))


def score_pour(model: BottleModel, t: Array, world2mouth: Array, initial: float,
               glass: GlassGeometry) -> Score:
    """Pour the executed mouth path through the liquid model."""
    keep = np.concatenate([[True], np.diff(t) > 1e-6])
    result = simulate_pour(model, np.asarray(t)[keep], np.asarray(world2mouth)[keep], initial,
                           glass)
    return Score(result.poured, float(result.spilled[-1]), float(result.bottle[-1]),
                     result.outflow_duration)


@dataclass(frozen=True)
class Report:
    """What one executed pour did: the human's and the robot's amounts, the plan's fidelity,
    the limits on the executed samples (thesis table 7.2's columns, and the result topic's)."""

    motion: int
    configuration: int
    spout: bool
    initial: float                  # kg in the bottle before the pour
    human_poured: float             # kg the person poured
    score: Score                # what the robot poured, from the executed joint states
    rotation: float                 # rad about the glass axis
    planning_time: float            # s
    fidelity: Fidelity
    executed_samples: int
    limits: ExecutedLimits
    timeline: tuple[Array, Array] = (np.zeros(0), np.zeros(0))
    # s: the human's and the robot's clock at (at most 200 of) the timed waypoints (fig. 7.16)

    def to_json(self) -> dict:
        """Grams, millimetres, degrees, rounded: the keys of ``/tams_pour/pour_result``."""
        f, lim = self.fidelity, self.limits
        return {'motion': self.motion, 'configuration': self.configuration,
                'spout': self.spout, 'initial_g': round(self.initial * 1000, 1),
                'human_poured_g': round(self.human_poured * 1000, 1),
                'robot_poured_g': round(self.score.poured * 1000, 1),
                'robot_spilled_g': round(self.score.spilled * 1000, 1),
                'rotation_deg': round(float(np.degrees(self.rotation)), 1),
                'planning_s': round(self.planning_time, 3),
                'duration_ratio': round(f.duration_ratio, 4),
                'duration_ratio_bound': round(f.ratio_bound, 4),
                'pour_jerk_share': round(f.jerk_share, 4),
                'deviation_median_mm': round(f.deviation_median * 1000, 2),
                'deviation_max_mm': round(f.deviation_max * 1000, 2),
                'executed_samples': self.executed_samples,
                'executed_within_limits': lim.within,
                'executed_limit_shares': {'position': round(lim.position, 4),
                                          'velocity': round(lim.velocity, 4),
                                          'acceleration': round(lim.acceleration, 4)},
                'timeline': {'human_s': [round(float(t), 3) for t in self.timeline[0]],
                             'robot_s': [round(float(t), 3) for t in self.timeline[1]]}}


def report_pour(motion: Motion, plan: Plan, t: Array, q: Array, qd: Array,
                limits: ArmLimits, kin: UR5Kinematics, world2base: Array, base2glass: Array,
                tool2mouth: Array, tool: str, bottle: Bottle, glass: GlassConfig) -> Report:
    """Score an executed pour: joint states at times t (k,) s, q and qd (k, 6), the arm base
    and the glass in the world (4, 4); the person's bottle model (spout or not)."""
    executed = executed_limits(t, q, qd, limits)
    path = mouth_path(kin, q, world2base, tool2mouth, tool)
    initial = max(motion.meta.initial_mass, 0.0)
    model = poured_with(bottle, motion)
    score = score_pour(model, t - t[0], path, min(initial, model.capacity * 1000),
                       GlassGeometry.of(world2base @ base2glass, glass))
    n = len(plan.waypoint_time)
    keep = np.unique(np.r_[np.arange(0, n, max(1, -(-n // 200))), n - 1]) if n else []
    timeline = (plan.waypoint_time[keep], plan.pour.arrival[keep])
    return Report(motion.meta.id, motion.meta.configuration, bool(motion.meta.spout),
                      initial, motion.meta.poured_mass, score, plan.rotation,
                      plan.planning_time, plan.fidelity, len(t), executed, timeline)
