"""Joint trajectories, their interpolation and the UR5 limit check.

Interpolation follows ros_control's joint_trajectory_controller: between two points a quintic
when both carry accelerations, a cubic when both carry velocities. One deliberate difference:
JTC joins position-only points with straight lines, whose velocity jumps at every point (an
infinite acceleration no limit check may pass); here a point without velocities is a point of
rest (velocity and acceleration zero), so "be at q in 4 s" is a smooth rest-to-rest quintic.

The check (:func:`check_limits`) runs on the interpolated motion, sampled densely and at every
knot, not only at the given points: a spline between admissible points can overshoot.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..cell.config import ArmLimits
from ..errors import TrajectoryRefused
from ..geometry.transforms import Array

__all__ = ['JointTrajectory', 'Spline', 'LimitViolation', 'check_limits', 'spline_through',
           'check_joint_trajectory', 'sample_uniform', 'check_goal']


@dataclass(frozen=True)
class JointTrajectory:
    """Waypoints of the six arm joints.

    Attributes
    ----------
    time : array, shape (n,), s from the trajectory start, strictly increasing
    q : array, shape (n, 6), rad
    qd, qdd : array, shape (n, 6), rad/s and rad/s^2, or None where not given
    """

    time: Array
    q: Array
    qd: Array | None = None
    qdd: Array | None = None

    def __post_init__(self) -> None:
        check_joint_trajectory(self)

    @property
    def duration(self) -> float:
        return float(self.time[-1]) if len(self.time) else 0.0


def check_joint_trajectory(traj: JointTrajectory) -> None:
    """Raise ValueError unless shapes agree, values are finite and time increases."""
    n = len(traj.time)
    if traj.time.ndim != 1:
        raise ValueError(f'time: expected shape (n,), got {traj.time.shape}')
    for name in ('q', 'qd', 'qdd'):
        value = getattr(traj, name)
        if value is None:
            continue
        if value.shape != (n, 6):
            raise ValueError(f'{name}: expected shape ({n}, 6), got {value.shape}')
        if not np.all(np.isfinite(value)):
            raise ValueError(f'{name}: contains NaN or infinite values')
    if not np.all(np.isfinite(traj.time)):
        raise ValueError('time: contains NaN or infinite values')
    if n and traj.time[0] < 0:
        raise ValueError(f'time: the first point is at {traj.time[0]:.6g} s, before the start')
    steps = np.diff(traj.time)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f'time_from_start must increase strictly; point {k} is at '
                         f'{traj.time[k]:.6g} s after {traj.time[k - 1]:.6g} s')


class Spline:
    """Piecewise quintic polynomials through knots; holds the end states outside.

    Parameters
    ----------
    knots : array, shape (m + 1,), s (absolute or relative, the caller's clock)
    coefficients : array, shape (m, 6, 6)
        ``coefficients[k, j]`` are the six coefficients (tau^0 ... tau^5) of joint j on segment
        k, tau = t - knots[k].
    """

    def __init__(self, knots: Array, coefficients: Array) -> None:
        self.knots = np.asarray(knots, dtype=float)
        self.coefficients = np.asarray(coefficients, dtype=float)
        if self.coefficients.shape != (len(self.knots) - 1, 6, 6):
            raise ValueError(f'coefficients: expected ({len(self.knots) - 1}, 6, 6), '
                             f'got {self.coefficients.shape}')

    @property
    def start(self) -> float:
        return float(self.knots[0])

    @property
    def end(self) -> float:
        return float(self.knots[-1])

    def sample(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """Positions, velocities, accelerations (len(t), 6) at times ``t`` (k,) s."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        seg = np.clip(np.searchsorted(self.knots, t, side='right') - 1, 0, len(self.knots) - 2)
        tau = np.clip(t - self.knots[seg], 0.0, self.knots[seg + 1] - self.knots[seg])
        c = self.coefficients[seg]                                   # (k, 6, 6)
        powers = tau[:, None] ** np.arange(6)                        # (k, 6)
        d1 = np.arange(1, 6) * powers[:, :5]                         # d/dtau tau^1..5
        d2 = np.array([2, 6, 12, 20]) * powers[:, :4]                # d2/dtau2 tau^2..5
        q = np.einsum('kjc,kc->kj', c, powers)
        qd = np.einsum('kjc,kc->kj', c[:, :, 1:], d1)
        qdd = np.einsum('kjc,kc->kj', c[:, :, 2:], d2)
        # Outside the knots the arm holds still: at the first point before, the last after.
        outside = (t < self.knots[0]) | (t > self.knots[-1])
        qd[outside] = 0.0
        qdd[outside] = 0.0
        return q, qd, qdd


def _segment_coefficients(T: Array, p0, v0, a0, p1, v1, a1, quintic: Array) -> Array:
    """Coefficients (m, 6, 6) of segments of durations T (m,): quintic where ``quintic`` (m,),
    else cubic (accelerations ignored)."""
    T = T[:, None]
    dp = p1 - p0
    c = np.zeros(p0.shape + (6,))
    c[..., 0], c[..., 1] = p0, v0
    T2, T3, T4, T5 = T ** 2, T ** 3, T ** 4, T ** 5
    quint = np.stack([a0 / 2,
                      (20 * dp - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3),
                      (-30 * dp + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T4),
                      (12 * dp - 6 * (v1 + v0) * T - (a0 - a1) * T2) / (2 * T5)], axis=-1)
    cubic = np.stack([(3 * dp - (2 * v0 + v1) * T) / T2,
                      (-2 * dp + (v0 + v1) * T) / T3,
                      np.zeros_like(dp), np.zeros_like(dp)], axis=-1)
    c[..., 2:] = np.where(quintic[:, None, None], quint, cubic)
    return c


def spline_through(traj: JointTrajectory, t0: float = 0.0,
                   start: tuple[Array, Array, Array] | None = None) -> Spline:
    """The motion an arm executes for ``traj`` started at clock time ``t0``.

    ``start`` = (q, qd, qdd) of shape (6,) is the arm's state at ``t0``; when given and the
    first point lies after ``t0``, the motion begins there (as JTC does), else at the first
    point. Points without velocities are points of rest (see the module docstring).
    """
    n = len(traj.time)
    if n == 0:
        raise ValueError('the trajectory has no points')
    q = traj.q
    has_v = traj.qd is not None
    has_a = traj.qdd is not None
    qd: Array = traj.qd if traj.qd is not None else np.zeros_like(q)
    qdd: Array = traj.qdd if traj.qdd is not None else np.zeros_like(q)
    point_has_acc = np.full(n, has_a or not has_v)
    times = t0 + traj.time
    if start is not None and traj.time[0] > 0:
        q = np.vstack([start[0], q])
        qd = np.vstack([start[1], qd])
        qdd = np.vstack([start[2], qdd])
        times = np.concatenate([[t0], times])
        point_has_acc = np.concatenate([[True], point_has_acc])
    if len(times) == 1:                        # a single point at t0: hold it
        times = np.array([times[0], times[0] + 1e-9])
        q, qd, qdd = np.vstack([q, q]), np.zeros((2, 6)), np.zeros((2, 6))
        point_has_acc = np.array([True, True])
    quintic = point_has_acc[:-1] & point_has_acc[1:]
    coeffs = _segment_coefficients(np.diff(times), q[:-1], qd[:-1], qdd[:-1], q[1:], qd[1:],
                                   qdd[1:], quintic)
    return Spline(times, coeffs)


@dataclass(frozen=True)
class LimitViolation:
    """The first limit a motion breaks."""

    kind: str          # 'position', 'velocity', 'acceleration' or 'final velocity'
    joint: int
    value: float
    limit: float
    time: float        # s on the motion's clock

    def message(self, joint_names=None) -> str:
        name = joint_names[self.joint] if joint_names else f'joint {self.joint}'
        unit = {'position': 'rad', 'velocity': 'rad/s', 'acceleration': 'rad/s^2',
                'final velocity': 'rad/s'}[self.kind]
        if self.kind == 'final velocity':
            return (f'{name} is still moving at {self.value:+.4f} {unit} at the last point '
                    f'(t = {self.time:.3f} s); a trajectory must end at rest')
        return (f'{name} {self.kind} {self.value:+.4f} {unit} exceeds the limit '
                f'{self.limit:.4f} {unit} at t = {self.time:.3f} s')


def sample_uniform(spline: Spline, dt: float) -> Array:
    """Sample times (k,) covering the spline every ``dt`` s plus every knot."""
    grid = np.arange(spline.start, spline.end, dt)
    return np.union1d(grid, spline.knots)


def check_limits(spline: Spline, limits: ArmLimits, dt: float = 1e-3,
                 tolerance: float = 1e-6) -> LimitViolation | None:
    """First violation of the position, velocity or acceleration limits, or None.

    The motion is sampled every ``dt`` s, eight times inside each segment shorter than four
    of them (a segment that joins a late goal's first point within a millisecond hides its
    acceleration between the grid's samples), and at each knot, from both sides of it (the
    acceleration of a cubic segment jumps at knots). A motion must end at rest: the arm holds
    the last point, so a final velocity would stop with unbounded deceleration.
    ``tolerance`` is relative for rates and absolute (rad) for positions.
    """
    t = sample_uniform(spline, dt)
    tau = np.diff(spline.knots)
    short = np.flatnonzero(tau < 4 * dt)
    if len(short):
        inside = spline.knots[short, None] + tau[short, None] * np.arange(1, 8) / 8
        t = np.union1d(t, inside.ravel())
    q, qd, qdd = spline.sample(t)
    # One-sided values at knots: the left limit of each segment's end.
    ends = spline.knots[1:]
    seg = np.arange(len(ends))
    tau = ends - spline.knots[:-1]
    c = spline.coefficients
    d1 = np.arange(1, 6) * tau[:, None] ** np.arange(5)
    d2 = np.array([2, 6, 12, 20]) * tau[:, None] ** np.arange(4)
    qd_left = np.einsum('kjc,kc->kj', c[seg][:, :, 1:], d1)
    qdd_left = np.einsum('kjc,kc->kj', c[seg][:, :, 2:], d2)
    final = qd_left[-1]
    moving = np.abs(final) > tolerance * limits.velocity
    if np.any(moving):
        joint = int(np.argmax(moving))
        return LimitViolation('final velocity', joint, float(final[joint]), 0.0,
                              spline.end - spline.start)
    checks = [
        ('position', t, q, limits.lower, limits.upper, 1e-9),
        ('velocity', np.concatenate([t, ends]), np.vstack([qd, qd_left]), -limits.velocity,
         limits.velocity, tolerance),
        ('acceleration', np.concatenate([t, ends]), np.vstack([qdd, qdd_left]),
         -limits.acceleration, limits.acceleration, tolerance),
    ]
    for kind, times, values, low, high, tol in checks:
        slack = tol if kind == 'position' else tol * np.maximum(np.abs(high), 1e-9)
        bad = (values < low - slack) | (values > high + slack)
        if np.any(bad):
            order = np.argsort(times, kind='stable')
            first = order[np.argmax(bad[order].any(axis=1))]
            joint = int(np.argmax(bad[first]))
            value = float(values[first, joint])
            limit = float(high[joint] if value > 0 else low[joint])
            return LimitViolation(kind, joint, value, abs(limit),
                                  float(times[first] - spline.start))
    return None


def check_goal(traj: JointTrajectory, start_state: tuple[Array, Array, Array],
               limits: ArmLimits, joint_names=None) -> None:
    """Raise TrajectoryRefused (naming the joint, the limit and the time) if the motion an arm
    executes from ``start_state`` (q, qd, qdd (6,)) through ``traj`` breaks a position,
    velocity or acceleration limit: the check before every goal is sent."""
    violation = check_limits(spline_through(traj, 0.0, start_state), limits)
    if violation is not None:
        raise TrajectoryRefused(violation.message(joint_names))
