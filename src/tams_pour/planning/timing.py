"""Timing of joint paths (thesis 6.4.5, 6.4.6: Reflexxes there): TOPP-RA for the pour, Ruckig
for the transport.

The pour (:func:`follow_timeline`) keeps the geometric path that the Cartesian planner checked
for collisions, q(s), and times its parameter s, the human's time along the (smoothed)
motion: the human is at s = t, the robot on schedule moves at path speed s' = 1. TOPP-RA
(reachability analysis) computes the time-optimal s' within the joint velocity and
acceleration limits: the maintained ``toppra`` (``topp='toppra'``, the reference) or the same
passes compiled for these constraints (``topp='compiled'``, the default:
:mod:`.topp_kernels`: the same plans, a requested amount prepared in 0.44 s instead of
1.20 s at the median, docs/results.md; compared with toppra in the tests). Its greedy
forward pass also keeps the human's clock (:class:`_PacedTOPPRA`), so the arm is never ahead
of the human,
falls behind only where the human moved faster than the limits allow, and then catches up (the
thesis' robot ran ahead of the human in the second half and cut the pour short, fig. 7.16).
TOPP-RA's path acceleration is bang-bang: a moving average of the profile bounds the jerk
(:func:`_moving_average`; the averaged s(t) stays one curve with s' and s'', never ahead, rest
to rest). What the jerk limit bounds is a choice (``jerk``): 'scaling', the time scaling's own
jerk q' s''' (the default: the rest, q''' s'^3 + 3 q'' s' s'', is the human path's own jerk at
the speed it is replayed, and bounding it as well makes a 3 rad/s^2 pour about half again as
long), or 'total', every sample's. The sampled result is checked against the limits like every
trajectory. :func:`duration_bound` gives the least time any rest-to-rest timing of the same path
needs within the velocity and acceleration limits (time-optimal path parameterisation without
jerk or reserves), the yardstick for how well a pour keeps the human timeline.

Transport paths are timed by Ruckig (:mod:`.transport_timing`).
"""
from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.constraint
from scipy.interpolate import CubicSpline
from toppra.algorithm import TOPPRA

from ..arm.trajectory import JointTrajectory
from ..cell.config import ArmLimits
from ..errors import PlanningError
from ..geometry.transforms import Array
from . import topp_kernels
from .safety import Deadline

# toppra says at INFO which solver it picked, twice per timing: 2056 lines of a 30-pour log
logging.getLogger('toppra').setLevel(logging.WARNING)

__all__ = ['TimedPath', 'PlanningTimeError', 'follow_timeline', 'duration_bound',
           'concatenate', 'executed_jerk', 'JERK_SCOPES', 'TOPP_METHODS']

#: who runs TOPP-RA's passes: the compiled ones (:mod:`.topp_kernels`) or toppra's
TOPP_METHODS = ('compiled', 'toppra')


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


def increasing(s: Array, q: Array) -> tuple[Array, Array]:
    """The samples s (n,), q (n, ...) without those whose s does not grow (a spline of the
    path needs strictly increasing s)."""
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    return s[keep], np.asarray(q, dtype=float)[keep]


def _path_spline(s: Array, q: Array) -> CubicSpline:
    """q(s) as a cubic spline, so positions, q' and q'' agree (the controller interpolates the
    sampled positions, velocities and accelerations; they must belong to one curve)."""
    return CubicSpline(*increasing(s, q), axis=0, bc_type='natural')


def _joint_lines(d1: Array, d2: Array, amax: Array) -> tuple[Array, Array]:
    """|q' s'' + q'' x| <= a per joint as lines in x = s'^2: s'' between -alpha + beta x and
    alpha + beta x, with alpha = a / |q'|, beta = -q'' / q' (arrays shaped like d1; a joint
    that does not move on the path bounds nothing: alpha = inf, beta = 0)."""
    moving = np.abs(d1) > 1e-9
    with np.errstate(divide='ignore', invalid='ignore'):
        alpha = np.where(moving, amax / np.abs(d1), np.inf)
        beta = np.where(moving, -d2 / d1, 0.0)
    return alpha, beta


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
    # the admissible set of (s'', s'^2 = x) is a convex polygon holding (0, 0): its x range is
    # an interval [0, x*]. At fixed x each joint j allows s'' in [-alpha_j + beta_j x,
    # alpha_j + beta_j x] (:func:`_joint_lines`); the intervals meet while every pair does,
    # and the pair (j, k) with beta_j > beta_k stops meeting at x = (alpha_j + alpha_k) /
    # (beta_j - beta_k) (compiled: a loop over the samples and pairs)
    return np.sqrt(topp_kernels.max_speed_squared(
        np.ascontiguousarray(d1, dtype=float), np.ascontiguousarray(d2, dtype=float),
        np.asarray(limits.velocity, dtype=float), np.asarray(limits.acceleration, dtype=float)))


def _pass(alpha: Array, gamma: Array, ceiling: Array, step: float) -> Array:
    """s'^2 (n,) of one integration pass from rest at index 0 along the arrays (n, 6), (n,):
    at each step the largest s'^2 reachable from some start s'^2 = y in [0, x] under the
    ceiling. One step on from y is g(y) = y + 2 step min_j(alpha_j + gamma_j y), concave and
    piecewise linear, so its best start is one of its kinks (or 0, or x): taking the best start
    below x (not x itself) keeps the passes an upper bound of every admissible profile even
    where a jittery path makes the s'' bounds fall steeply with the speed. Compiled
    (:func:`~.topp_kernels.integration_pass`): each step is a few dozen multiply-adds."""
    return topp_kernels.integration_pass(np.ascontiguousarray(alpha), np.ascontiguousarray(gamma),
                                         np.ascontiguousarray(ceiling), float(step))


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
    forward = _pass(alpha, beta, ceiling, step)
    backward = _pass(alpha[::-1], -beta[::-1], ceiling[::-1], step)[::-1]
    speed = np.sqrt(np.minimum(forward, backward))
    # the clock: clock_k = max(s_k, clock_{k-1} + dt_k) unrolled, the time the speed needs
    # plus the most it ever had to wait for the human (dt finite for JSON)
    elapsed = np.concatenate([[0.0], np.cumsum(
        step / np.maximum(0.5 * (speed[1:] + speed[:-1]), 1e-9))])
    return float(elapsed[-1] + np.maximum(grid - elapsed, 0.0).max())


class _PacedTOPPRA(TOPPRA):
    """TOPP-RA whose greedy forward pass also keeps the human's clock.

    toppra's forward pass takes at every grid point the largest controllable s'^2 reachable
    from the last one. Here the next s'^2 is also capped at (1 + min(catch_up, gain * lag))^2,
    lag = robot time - human time at the current grid point: on schedule the arm moves at the
    human's speed, behind it catches up in proportion to the lag (which so decays without
    overshooting to ahead). Where braking to the cap is out of reach, it brakes as hard as
    the constraints allow.
    """

    def __init__(self, constraints, path, gridpoints: Array, catch_up: float, gain: float):
        super().__init__(constraints, path, gridpoints=gridpoints)
        self._catch_up, self._gain = catch_up, gain
        self._clock = np.zeros(len(gridpoints))            # robot time at each grid point
        self._x = np.zeros(len(gridpoints))                # s'^2 taken at each grid point

    def _forward_step(self, i, x, K_next):
        s = self.gridpoints
        if i > 0:                 # recomputed, not accumulated: toppra retries a step with
            step = s[i] - s[i - 1]                         # a slightly reduced x
            mean = 0.5 * (math.sqrt(self._x[i - 1]) + math.sqrt(max(x, 0.0)))
            self._clock[i] = self._clock[i - 1] + step / max(mean, 1e-9)
        self._x[i] = x
        lag = self._clock[i] - s[i]
        cap = (1.0 + min(self._catch_up, max(self._gain * lag, 0.0))) ** 2
        capped = super()._forward_step(i, x, (K_next[0], min(K_next[1], max(cap, K_next[0]))))
        if not np.isnan(capped[0]):
            return capped
        # the cap is out of reach: brake as hard as the constraints allow (the slowest next
        # s'^2 still controllable), not the fastest
        g = np.zeros(self.solver_wrapper.get_no_vars())
        g[0] = 2.0 * self.solver_wrapper.get_deltas()[i]
        return self.solver_wrapper.solve_stagewise_optim(i, None, g, x, x, K_next[0], K_next[1])


@dataclass(frozen=True)
class _Profile:
    """A path-speed profile sampled every h s: t, s, s', s'' (k,), s of human time."""

    t: Array
    s: Array
    sd: Array
    sdd: Array


def _parameterise(path: toppra.SplineInterpolator, grid: Array, limits: ArmLimits,
                  speed_cap: Array, catch_up: float, gain: float,
                  topp: str = 'compiled') -> Array:
    """s' (len(grid),) of the paced time-optimal profile under ``speed_cap`` (len(grid),),
    by ``topp`` (:data:`TOPP_METHODS`); raises PlanningTimeError."""
    d1 = path(grid, 1)
    # the speed cap folded into the joint velocity bounds: |q'| s' <= |q'| cap
    bound = np.minimum(limits.velocity[None],
                       np.abs(d1) * np.minimum(speed_cap, 1e6)[:, None] + 1e-9)
    # grid point i takes the bounds of row round(s_i / s_N * N), a neighbour's on this
    # non-uniform grid. That is how the ladder has always read them: the right row changes
    # plans, and with them the in-process tuning tests' pours (left for its own change,
    # CHANGES.md 2026-12-24 fifth)
    last = len(grid) - 1
    bound = bound[np.minimum(np.rint(grid / grid[-1] * last).astype(int), last)]
    if topp == 'compiled':
        P, Q, limit, x_max = topp_kernels.stage_rows(d1, path(grid, 2), grid,
                                                     limits.acceleration, bound)
        deltas = np.diff(grid)
        K = topp_kernels.controllable_sets(P, Q, limit, x_max, deltas, 0.0)
        sd = np.sqrt(topp_kernels.paced_forward(P, Q, limit, deltas, grid, K, catch_up, gain))
    else:
        sd = _toppra_profile(path, grid, limits, bound, catch_up, gain)
    if sd is None or np.isnan(sd).any():
        raise PlanningTimeError('TOPP-RA found no time parameterisation of the pour path '
                                '(not controllable within the limits)')
    return sd


def _toppra_profile(path: toppra.SplineInterpolator, grid: Array, limits: ArmLimits,
                    bound: Array, catch_up: float, gain: float) -> Array | None:
    """toppra's s' (len(grid),) under the joint velocity bounds ``bound`` (len(grid), 6)."""
    table = np.stack([-bound, bound], axis=2)

    def velocity_bounds(s: float) -> Array:          # toppra asks at the grid points
        return table[min(int(np.searchsorted(grid, s - 1e-12)), len(grid) - 1)]
    constraints = [
        toppra.constraint.JointVelocityConstraintVarying(velocity_bounds),
        toppra.constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration]),
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation)]
    algorithm = _PacedTOPPRA(constraints, path, grid, catch_up, gain)
    _, sd, _ = algorithm.compute_parameterization(0.0, 0.0)
    return sd


def _grid(knots: Array, step: float) -> Array:
    """TOPP-RA's grid: the path's knots (q'' of the cubic path is linear between them, so
    the constraints hold between grid points to first order), gaps above ``step`` s split."""
    pieces = np.maximum(np.ceil(np.diff(knots) / step).astype(int), 1)
    fractions = [np.arange(k) / k for k in pieces]
    inner = np.concatenate([a + f * (b - a) for a, b, f in zip(knots[:-1], knots[1:], fractions)])
    return np.append(inner, knots[-1])


def _sample_profile(grid: Array, sd: Array, h: float) -> _Profile:
    """s(t) with constant s'' between grid points (TOPP-RA's own parameterisation), every
    h s."""
    x = sd ** 2
    ds = np.diff(grid)
    u = (x[1:] - x[:-1]) / (2.0 * ds)
    knots = np.concatenate([[0.0], np.cumsum(2.0 * ds / np.maximum(sd[1:] + sd[:-1], 1e-12))])
    t = np.arange(0.0, knots[-1] + h, h)
    i = np.clip(np.searchsorted(knots, t, side='right') - 1, 0, len(u) - 1)
    tau = np.minimum(t, knots[-1]) - knots[i]
    return _Profile(t, np.minimum(grid[i] + sd[i] * tau + 0.5 * u[i] * tau ** 2, grid[-1]),
                    np.maximum(sd[i] + u[i] * tau, 0.0), u[i])


def _moving_average(profile: _Profile, samples: int) -> _Profile:
    """The profile averaged over a window of ``samples`` of its steps, looking back from t.

    A window of length w bounds s''' by the spread of s'' within it over w (TOPP-RA's
    bang-bang switches are jumps of s''); s(t), s'(t) and s''(t) are all averaged, so they
    stay one curve; rest to rest stays rest to rest (w longer). Since the window looks back,
    the averaged s(t) is at most the original's, which is at most t: never ahead.
    """
    if samples <= 1:
        return profile
    h = float(profile.t[1] - profile.t[0])
    end = float(profile.s[-1])

    def average(values: Array, after: float) -> Array:
        # running sums, not a convolution: O(n) whatever the window (up to 300 samples)
        padded = np.concatenate([np.zeros(samples), values, np.full(samples - 1, after)])
        sums = np.cumsum(padded)
        return (sums[samples:] - sums[:-samples]) / samples
    s, sd, sdd = average(profile.s, end), average(profile.sd, 0.0), average(profile.sdd, 0.0)
    return _Profile(np.arange(len(s)) * h, np.minimum(s, end), sd, sdd)


def _jerk_speed_cap(path: toppra.SplineInterpolator, grid: Array, jerk: float) -> Array:
    """Path speed (len(grid),) at which the path's own third derivative alone makes ``jerk``
    rad/s^3 (|q'''| s'^3; q''' of the cubic path is constant between knots: both sides of each
    grid point are taken)."""
    d3 = np.maximum(np.abs(path.cspl(grid, 3)).max(axis=1),
                    np.abs(path.cspl(np.minimum(grid + 1e-5, grid[-1]), 3)).max(axis=1))
    return np.cbrt(jerk / np.maximum(d3, 1e-9))


@dataclass(frozen=True)
class _Samples:
    """The joint motion along a profile, every output step: t (k,) s; q, qd, qdd (k, 6);
    the time scaling's own jerk q'(s) s''' (k - 1, 6) rad/s^3, by finite differences."""

    t: Array
    q: Array
    qd: Array
    qdd: Array
    scaling_jerk: Array


def _joint_samples(path: toppra.SplineInterpolator, profile: _Profile, every: int) -> _Samples:
    """The path along the profile at every ``every``-th of its samples and the last."""
    index = np.arange(0, len(profile.t), every)
    if index[-1] != len(profile.t) - 1:
        index = np.append(index, len(profile.t) - 1)
    t, s = profile.t[index], profile.s[index]
    sd, sdd = profile.sd[index, None], profile.sdd[index, None]
    sd[-1], sdd[-1] = 0.0, 0.0                      # the averages end at rest to rounding
    d1, d2 = path(s, 1), path(s, 2)
    sddd = np.diff(sdd, axis=0) / np.diff(t)[:, None]
    return _Samples(t, path(s), d1 * sd, d2 * sd ** 2 + d1 * sdd,
                    0.5 * (d1[1:] + d1[:-1]) * sddd)


def _worst_share(samples: _Samples, limits: ArmLimits, jerk: str) -> tuple[float, str]:
    """The largest share of a velocity, acceleration or jerk limit on the samples and which.
    ``jerk``: 'total' checks the finite differences of the sampled accelerations (what the
    executed samples show), 'scaling' only the time scaling's own part of them."""
    if jerk == 'total':
        values = np.diff(samples.qdd, axis=0) / np.diff(samples.t)[:, None]
    else:
        values = samples.scaling_jerk
    shares = {'velocity': float((np.abs(samples.qd) / limits.velocity).max()),
              'acceleration': float((np.abs(samples.qdd) / limits.acceleration).max()),
              'jerk': float((np.abs(values) / limits.jerk).max()) if len(values) else 0.0}
    kind = max(shares, key=lambda k: shares[k])
    return shares[kind], kind


def executed_jerk(timed: TimedPath) -> Array:
    """Largest |jerk| per joint (6,) rad/s^3 of a sampled trajectory, by finite differences
    of its accelerations (what the samples sent to the arm command)."""
    if len(timed.t) < 2:
        return np.zeros(timed.q.shape[1])
    return np.abs(np.diff(timed.qdd, axis=0) / np.diff(timed.t)[:, None]).max(axis=0)


WINDOWS = (0.0, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3)   # s, moving-average lengths tried
ATTEMPTS = 8                                   # TOPP-RA runs before giving up
JERK_SCOPES = ('scaling', 'total')


def follow_timeline(s: Array, q: Array, limits: ArmLimits, dt: float = 0.008,
                    catch_up: float = 1.0, gain: float = 4.0, grid_step: float = 0.005,
                    jerk: str = 'scaling', deadline: Deadline | None = None,
                    topp: str = 'compiled') -> TimedPath:
    """Time the path q (n, 6) given at human times s (n,) s (see the module docstring).

    1. TOPP-RA (``topp``: the compiled passes or ``toppra``; joint velocity and acceleration
       constraints on a grid every ``grid_step`` s of human time) with the human's clock in
       its forward pass
       (:class:`_PacedTOPPRA`): never ahead; behind, it catches up at up to ``1 + catch_up``
       times the human's speed, ``gain`` (1/s) per second of lag;
    2. jerk: TOPP-RA's s'' jumps (bang-bang), so the profile is averaged over the shortest
       window of :data:`WINDOWS` that brings the jerk within the limit: with ``jerk`` =
       'scaling' the time scaling's own jerk q' s''' (the part a timing adds to the path),
       with 'total' all of it, the path's own q''' s'^3 + 3 q'' s' s'' included. Where no
       window does, TOPP-RA runs again (up to :data:`ATTEMPTS` times) with what stopped the
       least violating window: for jerk the path speed capped where the path's third
       derivative makes too much of it (|q'''| s'^3 <= a share of the limit, 0.7 times the
       last, and a 15 % larger acceleration reserve), for acceleration (the averaging moves
       s'' away from where TOPP-RA balanced q'' s'^2 with it) a 10 % larger reserve, for
       velocity 3 %.

    Each candidate is sampled every ``dt`` s and checked against ``limits``; the first within
    them is returned, at rest at both ends. ``arrival`` holds the robot time at which each
    path sample is reached (robot time minus human time is the lag). Raises
    PlanningTimeError when none is.
    """
    if jerk not in JERK_SCOPES:
        raise ValueError(f'jerk: expected one of {", ".join(JERK_SCOPES)}, got {jerk!r}')
    if topp not in TOPP_METHODS:
        raise ValueError(f'topp: expected one of {", ".join(TOPP_METHODS)}, got {topp!r}')
    s = np.asarray(s, dtype=float) - float(s[0])
    s, q = increasing(s, q)
    if len(s) < 3 or s[-1] <= 0:
        raise PlanningTimeError('the pour path needs at least three poses over a positive time')
    path = toppra.SplineInterpolator(s, q)
    grid = _grid(s, grid_step)
    every = 8                                       # profile steps per output sample
    h = dt / every
    jerk_share, acceleration_share, velocity_share = math.inf, 1.0, 1.0
    best = (math.inf, '')
    for _ in range(ATTEMPTS):
        if deadline is not None:
            deadline.check('timing the pour')
        cap = (np.full(len(grid), math.inf) if math.isinf(jerk_share) else
               _jerk_speed_cap(path, grid, jerk_share * float(limits.jerk.min())))
        planning = limits.scaled(velocity_share, acceleration_share, 1.0)
        profile = _sample_profile(grid, _parameterise(path, grid, planning, cap, catch_up,
                                                      gain, topp), h)
        tried = []
        for window in WINDOWS:
            smooth = _moving_average(profile, int(round(window / h)))
            samples = _joint_samples(path, smooth, every)
            peak, kind = _worst_share(samples, limits, jerk)
            if peak <= 1.0 + 1e-6:
                return TimedPath(samples.t, samples.q, samples.qd, samples.qdd,
                                 np.interp(s, smooth.s, smooth.t))
            tried.append((peak, kind))
        least = min(tried)
        best = min(best, least)
        # what stopped the least violating window decides the next attempt: jerk -> less
        # speed where the path's third derivative is large and smaller s'' swings to average
        # (a larger acceleration reserve), acceleration or velocity -> a larger reserve of it
        # (the averaging moves s' and s'' a little off the limits TOPP-RA rode)
        if least[1] == 'jerk':
            jerk_share = 1.0 if math.isinf(jerk_share) else jerk_share * 0.7
            acceleration_share *= 0.85
        elif least[1] == 'velocity':
            velocity_share *= 0.97
        else:
            acceleration_share *= 0.9
    raise PlanningTimeError(f'no timing of the pour within the limits: at best '
                            f'{best[0]:.2f} x the {best[1]} limit')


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
