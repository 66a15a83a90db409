"""A simulated UR5 behind a FollowJointTrajectory interface, without ROS.

:class:`SimulatedArm` holds the motion the arm executes on the caller's clock (seconds) and
answers its state at any time. A goal is accepted only if the motion it would cause, from the
arm's current state, stays inside the limits (:func:`~tams_pour.arm.trajectory.
check_limits`); otherwise it is refused with a control_msgs error code and a readable reason,
and the arm goes on with what it was doing. :meth:`SimulatedArm.stop` brakes from the current
state to rest with Ruckig within the velocity, acceleration and jerk limits. Tracking is
ideal: the actual state is the desired one.

The arm is speed-scaled like ur_robot_driver's scaled controller
(:class:`~tams_pour.sim.speed_scaling.ScaledClock`): motions live on the trajectory time,
which advances ``f dt``; a goal's start is taken on it (``stamp - now`` ahead of the
trajectory time now), and the state at a clock time is the motion's at its trajectory time,
velocities times ``f``. At ``f = 1`` (never set) the two times are the same.
"""
from __future__ import annotations

import enum
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Trajectory

from ..arm.trajectory import JointTrajectory, Spline, check_limits, spline_through
from ..cell.config import ArmLimits
from ..geometry.transforms import Array
from .speed_scaling import ScaledClock

__all__ = ['ErrorCode', 'GoalRejected', 'SimulatedArm', 'ArmState']


#: rad: a first point this close to the current state is the current state
JOIN_EXACT = 1e-6
#: s: ur_robot_driver's servoj look-ahead (servoj_lookahead_time, default 0.03)
SERVO_LOOKAHEAD = 0.03


class ErrorCode(enum.IntEnum):
    """control_msgs/FollowJointTrajectoryResult error codes."""

    SUCCESSFUL = 0
    INVALID_GOAL = -1
    INVALID_JOINTS = -2
    OLD_HEADER_TIMESTAMP = -3
    PATH_TOLERANCE_VIOLATED = -4
    GOAL_TOLERANCE_VIOLATED = -5


class GoalRejected(Exception):
    def __init__(self, code: ErrorCode, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


@dataclass(frozen=True)
class ArmState:
    """Joint positions (6,) rad, velocities (6,) rad/s, accelerations (6,) rad/s^2."""

    q: Array
    qd: Array
    qdd: Array


class _Motion(Protocol):
    @property
    def end(self) -> float: ...

    def sample(self, t) -> tuple[Array, Array, Array]: ...


class _Hold:
    def __init__(self, q: Array, t: float) -> None:
        self.q = np.array(q, dtype=float)
        self.end = t

    def sample(self, t):
        k = len(np.atleast_1d(t))
        return np.tile(self.q, (k, 1)), np.zeros((k, 6)), np.zeros((k, 6))


class _Braking:
    """Ruckig velocity-interface motion to rest, then holding."""

    def __init__(self, state: ArmState, t0: float, limits: ArmLimits) -> None:
        inp = InputParameter(6)
        inp.control_interface = ControlInterface.Velocity
        inp.current_position = state.q.tolist()
        inp.current_velocity = state.qd.tolist()
        inp.current_acceleration = np.clip(state.qdd, -limits.acceleration,
                                           limits.acceleration).tolist()
        inp.target_velocity = [0.0] * 6
        inp.target_acceleration = [0.0] * 6
        inp.max_velocity = limits.velocity.tolist()
        inp.max_acceleration = limits.acceleration.tolist()
        inp.max_jerk = limits.jerk.tolist()
        self._trajectory = Trajectory(6)
        result = Ruckig(6).calculate(inp, self._trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f'Ruckig could not compute a stop from {state}: {result}')
        self.t0 = t0
        self.end = t0 + self._trajectory.duration
        self._final = np.array(self._trajectory.at_time(self._trajectory.duration)[0])

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((3, len(t), 6))
        for i, ti in enumerate(t):
            if ti >= self.end:
                out[:, i] = (self._final, np.zeros(6), np.zeros(6))
            else:
                out[:, i] = self._trajectory.at_time(max(0.0, ti - self.t0))
        return out[0], out[1], out[2]


class _Spliced:
    """The running motion until ``begin``, the new one from there (a goal that starts later
    than it arrives: joint_trajectory_controller keeps the old trajectory until then)."""

    def __init__(self, old: _Motion, new: Spline, begin: float) -> None:
        self.old, self.new, self.begin = old, new, begin
        self.end = new.end

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        before = t < self.begin
        out = [np.empty((len(t), 6)) for _ in range(3)]
        for mask, motion in ((before, self.old), (~before, self.new)):
            if mask.any():
                for k, x in enumerate(motion.sample(t[mask])):
                    out[k][mask] = x
        return out[0], out[1], out[2]


class SimulatedArm:
    """The executed motion of a six-joint arm on an external clock.

    Parameters
    ----------
    joint_names : sequence of 6 str
    limits : ArmLimits
    q0 : array, shape (6,), rad
        Initial positions, at rest.
    start_tolerance : float, rad
        How far a first point at time 0 may be from the current positions.
    check_dt : float, s
        Sampling step of the limit check.
    """

    def __init__(self, joint_names: Sequence[str], limits: ArmLimits, q0: Array,
                 start_tolerance: float = 1e-3, check_dt: float = 1e-3) -> None:
        self.joint_names = tuple(joint_names)
        self.limits = limits
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (6,) or np.any(q0 < limits.lower) or np.any(q0 > limits.upper):
            raise ValueError(f'initial positions must be 6 values inside the limits, got {q0}')
        self.start_tolerance = start_tolerance
        self.check_dt = check_dt
        self._motion: _Motion = _Hold(q0, -np.inf)
        self._lock = threading.Lock()
        self.scaling = ScaledClock()

    def set_speed_scaling(self, t: float, factor: float) -> None:
        """From clock time ``t``, move the speed scaling to ``factor`` (0..1)."""
        with self._lock:
            self.scaling.set(t, factor)

    def speed_scaling(self, t: float) -> float:
        with self._lock:
            return self.scaling.factor(t)

    def state(self, t: float) -> ArmState:
        with self._lock:
            q, qd, qdd = self._motion.sample([self.scaling.tau(t)])
            f, df = self.scaling.factor(t), self.scaling.rate(t)
        # d/dt of qd(tau) f: qdd f^2 + qd f'
        return ArmState(q[0], qd[0] * f, qdd[0] * f * f + qd[0] * df)

    def moving(self, t: float) -> bool:
        with self._lock:
            return self.scaling.tau(t) < self._motion.end

    def end_time_after(self, now: float) -> float:
        """When (clock s) the running motion ends at the present speed scaling (inf while
        paused)."""
        with self._lock:
            return self.scaling.clock_at(self._motion.end, now)

    def reorder(self, names: Sequence[str]) -> Array:
        """Column permutation (6,) from ``names`` to the arm's order; raises INVALID_JOINTS."""
        names = list(names)
        unknown = sorted(set(names) - set(self.joint_names))
        missing = [n for n in self.joint_names if n not in names]
        if unknown or missing or len(names) != len(set(names)):
            parts = []
            if unknown:
                parts.append(f'unknown joints {unknown}')
            if missing:
                parts.append(f'missing joints {missing}')
            if len(names) != len(set(names)):
                parts.append('repeated joint names')
            raise GoalRejected(ErrorCode.INVALID_JOINTS,
                               '; '.join(parts) + f' (the arm has {list(self.joint_names)})')
        return np.array([names.index(n) for n in self.joint_names])

    def execute(self, names: Sequence[str], traj: JointTrajectory, start: float,
                now: float, clock: Callable[[], float] | None = None,
                arrived: float | None = None) -> Spline:
        """Replace the current motion by ``traj`` starting at clock time ``start``.

        Points whose time lies before ``now`` are dropped, as JTC does; a start after ``now``
        keeps the running motion until then and starts from its state there. Returns the motion
        that will be executed, on the trajectory time (module docstring); raises
        :class:`GoalRejected` and leaves the arm unchanged when the goal is not admissible.
        With ``clock``, a goal that was to start at once starts when its check is done (a real
        controller accepts within a cycle; the check here takes longer, and the arm must not
        jump ahead by that time). ``arrived`` (default ``now``): the clock time the goal
        counts as arrived at, where its stamp's lead is taken onto the trajectory time (a
        speed-scaled one runs ``f`` of the clock's since).
        """
        order = self.reorder(names)
        with self._lock:                     # the goal on the trajectory time (module docstring)
            tau_now = self.scaling.tau(now)
            arrived = now if arrived is None else min(arrived, now)
            start = self.scaling.tau(arrived) + (start - arrived)
        now = tau_now
        traj = JointTrajectory(traj.time, traj.q[:, order],
                               None if traj.qd is None else traj.qd[:, order],
                               None if traj.qdd is None else traj.qdd[:, order])
        # a late goal keeps the points still ahead (strictly: one a rounding before now would
        # get a negative time)
        keep = (start + traj.time >= now - 1e-9 if start >= now else
                start + traj.time > now + 1e-9)
        if not np.any(keep):
            raise GoalRejected(ErrorCode.OLD_HEADER_TIMESTAMP,
                               f'every point lies in the past (trajectory ends '
                               f'{now - start - traj.duration:.3f} s before now)')
        begin = max(start, now)
        traj = JointTrajectory(start + traj.time[keep] - begin, traj.q[keep],
                               None if traj.qd is None else traj.qd[keep],
                               None if traj.qdd is None else traj.qdd[keep])
        with self._lock:
            current = self._motion.sample([begin])
            state = ArmState(current[0][0], current[1][0], current[2][0])
            if traj.time[0] <= 1e-9:
                gap = np.abs(traj.q[0] - state.q)
                if np.any(gap > self.start_tolerance):
                    j = int(np.argmax(gap))
                    raise GoalRejected(
                        ErrorCode.INVALID_GOAL,
                        f'the first point is at time_from_start 0 but {self.joint_names[j]} is '
                        f'{gap[j]:.4f} rad from the current position (tolerance '
                        f'{self.start_tolerance} rad)')
                # The point is the current state: the motion starts from there. Nearly: a
                # goal stamped on a speed-scaled clock joins a few tens of urad off (its
                # transit shifts it by (1 - f) of that time); the UR's servoj joins that over
                # its look-ahead, so the points within it are left to the join.
                after = 1 if gap.max() <= JOIN_EXACT else max(
                    1, int(np.searchsorted(traj.time, SERVO_LOOKAHEAD)))
                if len(traj.time) <= after:
                    traj = JointTrajectory(np.zeros(1), state.q[None])
                else:
                    traj = JointTrajectory(traj.time[after:], traj.q[after:],
                                           None if traj.qd is None else traj.qd[after:],
                                           None if traj.qdd is None else traj.qdd[after:])
            spline = spline_through(traj, begin, (state.q, state.qd, state.qdd))
            violation = check_limits(spline, self.limits, self.check_dt)
            if violation is not None:
                raise GoalRejected(ErrorCode.INVALID_GOAL, violation.message(self.joint_names))
            if clock is not None and begin == now and now >= self._motion.end:
                # holding still: start from the same state
                late = self.scaling.tau(clock()) - now
                if late > 0:
                    spline = Spline(spline.knots + late, spline.coefficients)
            # until a later start, the running motion goes on (and is continuous with it there)
            self._motion = _Spliced(self._motion, spline, begin) if begin > now else spline
        return spline

    def stop(self, now: float) -> float:
        """Brake to rest from the state at ``now``; returns the (clock) time the arm is still
        (the braking is on the trajectory time: JTC's stop trajectory is scaled too)."""
        with self._lock:
            tau = self.scaling.tau(now)
            q, qd, qdd = (x[0] for x in self._motion.sample([tau]))
            if not np.any(np.abs(qd) > 1e-9) and not np.any(np.abs(qdd) > 1e-9):
                self._motion = _Hold(q, tau)
            else:
                self._motion = _Braking(ArmState(q, qd, qdd), tau, self.limits)
            return self.scaling.clock_at(self._motion.end, now)

    def hold(self, q: Array | None = None, now: float = 0.0) -> None:
        """Stand still at ``q`` (default: where the arm is at ``now``)."""
        with self._lock:
            tau = self.scaling.tau(now)
            if q is None:
                q = self._motion.sample([tau])[0][0]
            self._motion = _Hold(np.asarray(q, dtype=float), tau)
