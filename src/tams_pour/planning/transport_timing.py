"""Timing of the transports (thesis 6.4.8; Reflexxes there): phase-synchronised Ruckig segments
between vertices at rest, i.e. straight lines in joint space, exactly the lines that were
checked, jerk-limited. Ruckig's community edition is used state to state only (its
intermediate waypoints call a cloud service).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

from ..cell.config import ArmLimits
from ..geometry.transforms import Array
from .safety import Deadline
from .timing import PlanningTimeError, TimedPath

__all__ = ['move_to']


def _input(limits: ArmLimits, q0, v0, a0, q1, v1, a1, min_duration: float = 0.0,
           phase: bool = False) -> InputParameter:
    inp = InputParameter(6)
    inp.current_position, inp.current_velocity, inp.current_acceleration = (
        list(q0), list(v0), list(a0))
    inp.target_position, inp.target_velocity, inp.target_acceleration = (
        list(q1), list(v1), list(a1))
    inp.max_velocity = list(limits.velocity)
    inp.max_acceleration = list(limits.acceleration)
    inp.max_jerk = list(limits.jerk)
    if min_duration > 0:
        inp.minimum_duration = float(min_duration)
    if phase:
        inp.synchronization = Synchronization.Phase
    return inp


def _segment(limits: ArmLimits, *args, **kwargs) -> Trajectory:
    traj = Trajectory(6)
    result = Ruckig(6).calculate(_input(limits, *args, **kwargs), traj)
    if result not in (Result.Working, Result.Finished):
        if kwargs.get('phase'):
            kwargs = dict(kwargs, phase=False)
            return _segment(limits, *args, **kwargs)
        raise PlanningTimeError(f'Ruckig: {result} for the segment to {np.round(args[3], 3)}')
    return traj


def _sample(segments: Sequence[Trajectory], dt: float, deadline: Deadline | None = None):
    """Sample chained segments on one uniform grid (every dt s, plus the very end)."""
    ends = np.cumsum([seg.duration for seg in segments])
    starts = ends - np.array([seg.duration for seg in segments])
    grid = np.arange(0.0, ends[-1], dt)
    grid = np.append(grid, ends[-1]) if ends[-1] - grid[-1] > 1e-9 else grid
    index = np.minimum(np.searchsorted(ends, grid, side='right'), len(segments) - 1)
    out = np.empty((3, len(grid), segments[0].degrees_of_freedom))
    for k, (g, i) in enumerate(zip(grid, index)):
        if deadline is not None and k % 1000 == 0:
            deadline.check(f'sampling {ends[-1]:.1f} s of trajectory')
        seg = segments[i]
        out[:, k] = seg.at_time(float(min(max(g - starts[i], 0.0), seg.duration)))
    return grid, out[0], out[1], out[2], ends


def move_to(path: Sequence[Array], limits: ArmLimits, start: tuple[Array, Array, Array],
            dt: float = 0.008, deadline: Deadline | None = None) -> TimedPath:
    """Time a joint path (vertices (k, 6)) from the state ``start`` (q, qd, qdd), at rest at
    every vertex (phase-synchronised: straight lines in joint space between them)."""
    state = tuple(np.asarray(x, dtype=float) for x in start)
    rest = np.zeros(6)
    segments = []
    for target in (np.asarray(p, dtype=float) for p in path):
        segments.append(_segment(limits, *state, target, rest, rest, phase=True))
        state = (target, rest, rest)
    tt, qq, vv, aa, arrival = _sample(segments, dt, deadline)
    return TimedPath(tt, qq, vv, aa, np.concatenate([[0.0], arrival]))
