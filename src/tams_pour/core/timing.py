"""Timing of joint paths with Ruckig (thesis 6.4.5, 6.4.6: Reflexxes there).

Ruckig's community edition is used state to state only (its intermediate waypoints call a
cloud service).

The pour (:func:`follow_timeline`) keeps the geometric path that the Cartesian planner checked
for collisions, q(s), and times its parameter s, which is the human's time along the (smoothed)
motion: the human is at s = t, the robot on schedule moves at path speed s' = 1. A backward
pass over the path gives the fastest path speed from which every later joint velocity and
acceleration limit can still be met (|q'(s)| s' <= v, |q'(s) s'' + q''(s) s'^2| <= a; the
time-optimal path parameterisation idea). Then, every ``segment`` s of human time, a 1-D
Ruckig segment (state to state, ``minimum_duration`` from the human's clock) drives s' towards
the human's speed, or faster while the arm is behind (catching up), never above that ceiling,
within the s'' bounds of the speeds it passes there and the jerk limit mapped onto the path.
So the arm never leaves the checked path, falls behind only where the human moved faster than
the limits allow and then catches up (the thesis' robot ran ahead of the human in the
second half and cut the pour short, fig. 7.16; chaining joint-space segments through via
states makes the arm leave the path between them). The sampled result is checked against the
limits like every trajectory. :func:`duration_bound` gives the least time any rest-to-rest
timing of the same path needs within the velocity and acceleration limits (time-optimal path
parameterisation without jerk or reserves), the yardstick for how well a pour keeps the human
timeline.

Transport paths (:func:`move_to`) are phase-synchronised segments between vertices at rest,
i.e. straight lines in joint space, exactly the lines that were checked.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Synchronization, Trajectory
from scipy.interpolate import CubicSpline

from .cell import ArmLimits
from .errors import PlanningError
from .geometry import Array
from .joint_trajectory import JointTrajectory
from .safety import Deadline

__all__ = ['TimedPath', 'PlanningTimeError', 'follow_timeline', 'duration_bound', 'move_to',
           'concatenate']


class PlanningTimeError(PlanningError):
    """Ruckig found no trajectory (infeasible input)."""


@dataclass(frozen=True)
class TimedPath:
    """Sampled trajectory: t (k,) s, q, qd, qdd (k, 6); ``arrival`` (w,) s when each waypoint
    was reached (robot clock)."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    arrival: Array

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def joint_trajectory(self) -> JointTrajectory:
        return JointTrajectory(self.t - self.t[0], self.q, self.qd, self.qdd)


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


def _path_spline(s: Array, q: Array) -> CubicSpline:
    """q(s) as a cubic spline, so positions, q' and q'' agree (the controller interpolates the
    sampled positions, velocities and accelerations; they must belong to one curve)."""
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    return CubicSpline(s[keep], q[keep], axis=0, bc_type='natural')


def _joint_lines(d1: Array, d2: Array, amax: Array) -> tuple[Array, Array]:
    """|q' s'' + q'' x| <= a per joint as lines in x = s'^2: s'' between -alpha + beta x and
    alpha + beta x, with alpha = a / |q'|, beta = -q'' / q' (arrays shaped like d1; a joint
    that does not move on the path bounds nothing: alpha = inf, beta = 0)."""
    moving = np.abs(d1) > 1e-9
    with np.errstate(divide='ignore', invalid='ignore'):
        alpha = np.where(moving, amax / np.abs(d1), np.inf)
        beta = np.where(moving, -d2 / d1, 0.0)
    return alpha, beta


def _bounds_up_to(d1: Array, d2: Array, x_top: float, amax: Array) -> tuple[float, float]:
    """Bounds [L, U] of s'' valid on the samples d1, d2 (m, 6) at every s'^2 in [0, x_top].

    Each joint's bounds are linear in s'^2, so their extremes over the range are at its ends:
    the bounds at 0 and at x_top, intersected, hold for every speed in between.
    """
    alpha, beta = _joint_lines(d1, d2, amax)
    low = max(float(np.max(-alpha)), float(np.max(-alpha + beta * x_top)))
    high = min(float(np.min(alpha)), float(np.min(alpha + beta * x_top)))
    return min(low, -0.02), max(high, 0.02)


def _speed_change_distance(v0: float, dv: float, a: float, j: float) -> float:
    """Distance covered while changing the speed by dv (signed) from v0 with acceleration up
    to a and jerk j (a symmetric S-curve)."""
    mag = abs(dv)
    duration = 2 * np.sqrt(mag / j) if mag <= a * a / j else mag / a + a / j
    return (v0 + dv / 2) * duration


def _reachable(v0: float, distance: float, a: float, j: float, up: bool) -> float:
    """Fastest (up) or slowest end speed reachable from v0 within ``distance``."""
    lo, hi = 0.0, (50.0 if up else v0)
    for _ in range(40):
        mid = (lo + hi) / 2
        covered = _speed_change_distance(v0, mid if up else -mid, a, j)
        if (covered <= distance) if up else (covered <= distance and v0 - mid >= 0):
            lo = mid
        else:
            hi = mid
    return v0 + lo if up else max(v0 - hi, 0.0)


def max_path_speed(d1: Array, d2: Array, limits: ArmLimits) -> Array:
    """The fastest path speed s' at each sample that some s'' makes admissible (TOPP's
    maximum velocity curve): |q' s'| <= v and |q' s'' + q'' s'^2| <= a for every joint.

    Parameters
    ----------
    d1, d2 : (n, 6) q'(s) and q''(s) of the path, rad per s and rad per s^2 of path time
    limits : the joint velocity and acceleration limits

    Returns
    -------
    (n,) path speed (1 = the human's), the largest admissible at each sample
    """
    with np.errstate(divide='ignore', invalid='ignore'):
        x_velocity = np.min((limits.velocity / np.abs(d1)) ** 2, axis=1)
        x_static = np.min(np.where(np.abs(d1) < 1e-9, limits.acceleration / np.abs(d2), np.inf),
                          axis=1)

    alpha, beta = _joint_lines(d1, d2, limits.acceleration)

    def admissible(x: Array) -> Array:
        # the s'' intervals of the joints (constraints linear in s'' at fixed s'^2) must meet
        low = np.max(-alpha + beta * x[:, None], axis=1)
        high = np.min(alpha + beta * x[:, None], axis=1)
        return low <= high
    # the admissible set of (s'', s'^2) is a convex polygon holding (0, 0): its s'^2 range is
    # an interval [0, x*]; bisection finds x* per sample
    top = np.minimum(np.minimum(x_velocity, x_static), 1e6)
    lo, hi = np.zeros_like(top), top.copy()
    ok = admissible(hi)
    lo[ok] = hi[ok]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        good = admissible(mid)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.sqrt(lo)


def _fastest_next(alpha: Array, gamma: Array, x_max: float, step: float) -> float:
    """The largest s'^2 one integration step on from any s'^2 = x in [0, x_max]:
    max of x + 2 step min_j(alpha_j + gamma_j x), a concave piecewise-linear function, so
    the maximum is at an end or where two of the lines cross. Taking the best start below
    x_max (not x_max itself) keeps the pass an upper bound of every admissible profile even
    where a jittery path makes the s'' bounds fall steeply with the speed.
    """
    finite = np.isfinite(alpha)
    if not finite.any():
        return np.inf
    a, g = alpha[finite], gamma[finite]
    with np.errstate(divide='ignore', invalid='ignore'):
        crossings = ((a[None, :] - a[:, None]) / (g[:, None] - g[None, :])).ravel()
    inside = crossings[np.isfinite(crossings) & (crossings > 0) & (crossings < x_max)]
    x = np.concatenate([[0.0, x_max], inside])
    value = x + 2.0 * step * np.min(a[None, :] + g[None, :] * x[:, None], axis=1)
    return max(float(value.max()), 0.0)


def duration_bound(s: Array, q: Array, limits: ArmLimits) -> float:
    """A lower bound on the time any rest-to-rest timing of the path q (n, 6) at human times
    s (n,) s needs within the velocity and acceleration limits, if it never runs ahead of the
    human.

    The time-optimal path parameterisation by numerical integration: the fastest path speed
    profile that starts and ends at rest and stays under :func:`max_path_speed` (forward pass
    at the largest admissible s'', backward pass at the smallest), on a grid of at most 2 ms of
    human time; then the clock, never ahead of the human's. The jerk limit and the reserves a
    sampled controller needs are left out, so every real timing takes longer. Its ratio to the
    human's duration says how far the limits let a pour keep the human timeline.
    """
    s = np.asarray(s, dtype=float) - float(s[0])
    path = _path_spline(s, q)
    grid = np.linspace(0.0, float(s[-1]), max(500, int(np.ceil(s[-1] / 0.002)) + 1))
    step = float(grid[1] - grid[0])
    d1, d2 = path(grid, 1), path(grid, 2)
    ceiling = max_path_speed(d1, d2, limits) ** 2                       # s'^2
    alpha, beta = _joint_lines(d1, d2, limits.acceleration)
    forward, backward = np.zeros(len(grid)), np.zeros(len(grid))
    for i in range(len(grid) - 1):
        forward[i + 1] = min(ceiling[i + 1],
                             _fastest_next(alpha[i], beta[i], forward[i], step))
    for i in range(len(grid) - 1, 0, -1):
        backward[i - 1] = min(ceiling[i - 1],
                              _fastest_next(alpha[i], -beta[i], backward[i], step))
    speed = np.sqrt(np.minimum(forward, backward))
    clock = 0.0
    for k in range(1, len(grid)):
        mean = 0.5 * (speed[k - 1] + speed[k])
        clock = max(float(grid[k]), clock + step / max(mean, 1e-9))      # finite for JSON
    return clock


@dataclass(frozen=True)
class _Stretches:
    """The path cut at waypoints every ``segment`` s of human time, with per stretch the speed
    cap, the jerk limit mapped onto the path, and the path derivatives for the s'' bounds."""

    s: Array                            # (n,) human times of the path samples, from 0
    index: list[int]                    # waypoint sample indices, first and last included
    caps: list[float]                   # largest path speed s' per stretch
    jerks: list[float]                  # largest path jerk per stretch
    derivatives: list[tuple[Array, Array]]   # q' and q'' (m, 6) of each stretch
    amax: Array                         # (6,) rad/s^2 the s'' bounds are taken for

    def gap(self, k: int) -> float:
        return float(self.s[self.index[k + 1]] - self.s[self.index[k]])

    def bounds(self, k: int, top_speed: float) -> tuple[float, float]:
        """s'' bounds on stretch k for every speed up to ``top_speed`` (not the cap: near rest
        the path allows far more)."""
        return _bounds_up_to(*self.derivatives[k], top_speed ** 2, self.amax)


def _stretches(s: Array, d1: Array, d2: Array, limits: ArmLimits, catch_up: float,
               segment: float) -> _Stretches:
    # a reserve for what the sampled time scaling does between its cycles
    vmax, amax, jmax = limits.velocity * 0.97, limits.acceleration * 0.9, limits.jerk
    with np.errstate(divide='ignore'):
        x_cap = np.minimum(np.min((vmax / np.abs(d1)) ** 2, axis=1),
                           np.min(0.7 * amax / np.abs(d2), axis=1))           # s'^2
    v_point = np.sqrt(np.minimum(x_cap, (1 + catch_up) ** 2))
    index = [0]
    for i in range(1, len(s)):
        if s[i] - s[index[-1]] >= segment or i == len(s) - 1:
            index.append(i)
    caps, jerks, derivatives = [], [], []
    for i0, i1 in zip(index[:-1], index[1:]):
        caps.append(float(v_point[i0:i1 + 1].min()))
        grad = np.abs(d1[i0:i1 + 1]).max(axis=0)
        jerks.append(float(np.clip(np.min(np.where(grad > 1e-9, jmax / np.maximum(grad, 1e-9),
                                                   np.inf)), 1.0, 2000.0)))
        derivatives.append((d1[i0:i1 + 1], d2[i0:i1 + 1]))
    return _Stretches(s, index, caps, jerks, derivatives, amax)


def _backward_pass(st: _Stretches) -> Array:
    """The fastest path speed (waypoints,) from which the arm can still slow down to every
    later waypoint (S-curve deceleration within the stretch's bounds and jerk); 0 at both
    ends (rest)."""
    ceiling = np.zeros(len(st.index))
    for k in range(len(st.index) - 2, -1, -1):
        top = min(st.caps[k], st.caps[k - 1] if k else st.caps[k])
        lo, hi = float(ceiling[k + 1]), max(top, float(ceiling[k + 1]))
        for _ in range(24):                  # largest v whose braking fits, bounds taken up to v
            mid = 0.5 * (lo + hi)
            if _speed_change_distance(mid, ceiling[k + 1] - mid, -st.bounds(k, mid)[0],
                                      st.jerks[k]) <= 0.9 * st.gap(k):
                lo = mid
            else:
                hi = mid
        ceiling[k] = min(top, lo)
    ceiling[0] = 0.0                                   # starts at rest
    return ceiling


def _forward_pass(st: _Stretches, ceiling: Array, catch_up: float,
                  deadline: Deadline | None) -> list[Trajectory]:
    """One 1-D Ruckig segment of s per stretch, towards the human's speed (faster while
    behind, up to ``1 + catch_up``), under the ceiling, at rest at the end."""
    s = st.s
    otg = Ruckig(1)
    segments: list[Trajectory] = []
    state = (0.0, 0.0, 0.0)
    clock = 0.0
    for k, (i0, i1) in enumerate(zip(st.index[:-1], st.index[1:])):
        if deadline is not None:
            deadline.check(f'timing the pour at s = {s[i0]:.3f} s')
        gap = st.gap(k)
        behind = clock - float(s[i0])                    # robot time - human time
        wanted = 1.0 + float(np.clip(2.0 * behind, 0.0, catch_up))
        guess = max(state[1], min(wanted, ceiling[k + 1]))
        low, high = st.bounds(k, guess)
        fastest = _reachable(state[1], 0.9 * gap, high, st.jerks[k], up=True)
        slowest = _reachable(state[1], 0.9 * gap, -low, st.jerks[k], up=False)
        desired = min(wanted, ceiling[k + 1], fastest)
        # a jerk-limited slow-down covers less ground the more it takes off beyond 2/3 of the
        # speed, so the slowest end speed found from below is not the only one reachable: the
        # ceiling the backward pass planned for is tried as such
        if desired < slowest and _speed_change_distance(
                state[1], desired - state[1], -low, st.jerks[k]) <= 0.9 * gap:
            slowest = desired
        target_speed = float(max(desired, slowest))
        if k == len(st.index) - 2:
            target_speed = 0.0
        top_speed = max(state[1], target_speed)
        low, high = st.bounds(k, top_speed)
        traj = _stretch_segment(otg, state, float(s[i1]), target_speed, top_speed, low, high,
                                st.jerks[k], float(s[i1] - clock))
        if traj is None:
            raise PlanningTimeError(f'Ruckig found no time scaling at s = {s[i0]:.3f} s '
                                    f'(speed {state[1]:.3f} -> {target_speed:.3f})')
        segments.append(traj)
        clock += traj.duration
        state = (float(s[i1]), target_speed, 0.0)
    return segments


def _stretch_segment(otg: Ruckig, state: tuple[float, float, float], target: float,
                     target_speed: float, top_speed: float, low: float, high: float,
                     jerk: float, time_left: float) -> Trajectory | None:
    """The Ruckig segment of one stretch; where its bounds (conservative: the worst speed over
    the stretch) leave no solution, wider ones are tried: the limit check of the result has
    the last word. ``time_left``: until the human reaches the waypoint."""
    for widen in (1.0, 1.5, 2.5, 4.0):
        inp = InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = (
            [state[0]], [state[1]], [state[2]])
        inp.target_position, inp.target_velocity, inp.target_acceleration = (
            [target], [target_speed], [0.0])
        inp.max_velocity = [top_speed + 1e-9]       # the bounds hold up to this speed
        inp.min_velocity = [0.0]
        inp.max_acceleration = [min(high * widen, 100.0)]
        inp.min_acceleration = [max(low * widen, -100.0)]
        inp.max_jerk = [jerk * widen]
        if time_left > 1e-4:
            inp.minimum_duration = time_left
        candidate = Trajectory(1)
        try:
            result = otg.calculate(inp, candidate)
        except RuckigError:
            continue
        if result in (Result.Working, Result.Finished):
            return candidate
    return None


def follow_timeline(s: Array, q: Array, limits: ArmLimits, dt: float = 0.008,
                    catch_up: float = 0.5, segment: float = 0.05,
                    deadline: Deadline | None = None) -> TimedPath:
    """Time the path q (n, 6) given at human times s (n,) s (see the module docstring).

    Starts and ends at rest. ``arrival`` holds the robot time at which each path sample is
    reached; robot time minus human time is the lag, which the arm makes up at up to
    ``1 + catch_up`` times the human's speed. The passes: waypoints and their bounds
    (:func:`_stretches`), the backward pass (:func:`_backward_pass`), the forward pass of
    Ruckig segments (:func:`_forward_pass`), then the sampled s(t) mapped onto the path.
    """
    s = np.asarray(s, dtype=float) - float(s[0])
    S = float(s[-1])
    if S <= 0 or len(s) < 3:
        raise PlanningTimeError('the pour path needs at least three poses over a positive time')
    path = _path_spline(s, q)
    st = _stretches(s, path(s, 1), path(s, 2), limits, catch_up, segment)
    segments = _forward_pass(st, _backward_pass(st), catch_up, deadline)
    times, *profile, _ = _sample(segments, dt, deadline)
    sp = np.concatenate(profile, axis=1)               # (k, 3) s, s', s''
    sp[-1] = (S, 0.0, 0.0)
    position, g1, g2 = path(sp[:, 0]), path(sp[:, 0], 1), path(sp[:, 0], 2)
    velocity = g1 * sp[:, 1:2]
    acceleration = g2 * sp[:, 1:2] ** 2 + g1 * sp[:, 2:3]
    arrival = np.interp(s, sp[:, 0], times)
    return TimedPath(times, position, velocity, acceleration, arrival)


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


def concatenate(parts: Sequence[TimedPath]) -> TimedPath:
    """One trajectory of parts that start where the previous ended (shared states once)."""
    t, q, v, a, arrival = [parts[0].t], [parts[0].q], [parts[0].qd], [parts[0].qdd], []
    offset = parts[0].t[-1]
    arrival.append(parts[0].arrival)
    for part in parts[1:]:
        if np.abs(part.q[0] - q[-1][-1]).max() > 1e-6:
            raise ValueError('the parts do not join: '
                             f'{np.abs(part.q[0] - q[-1][-1]).max():.3g} rad apart')
        t.append(part.t[1:] - part.t[0] + offset)
        q.append(part.q[1:])
        v.append(part.qd[1:])
        a.append(part.qdd[1:])
        arrival.append(part.arrival + offset)
        offset = t[-1][-1]
    return TimedPath(np.concatenate(t), np.concatenate(q), np.concatenate(v), np.concatenate(a),
                     np.concatenate(arrival))
