"""Client side of the arm: every trajectory is checked against the limits before it is sent.

A violation raises :class:`TrajectoryRefused` and nothing is sent (the safety rule of the
package: refuse, never clip silently). The check is the one the simulated arm applies, on the
motion the controller will interpolate from the arm's current state. While a trajectory runs,
the action server's status (published at 5 Hz by every actionlib server) is watched: when it
stops for ``driver_timeout`` s the driver is gone and :class:`ExecutionError` says so at once,
not after the trajectory's end. The driver's own status (protective stop, robot program,
controller, speed scaling: :class:`~tams_pour.ros.driver_status.DriverStatus`) is kept too,
so a refusal or a preempted goal can say why and what to do.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import actionlib
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus, GoalStatusArray
from control_msgs.msg import FollowJointTrajectoryAction, FollowJointTrajectoryGoal
from sensor_msgs.msg import JointState

from ..arm.trajectory import JointTrajectory, check_goal
from ..cell.config import ArmLimits
from ..control.devices import JointReading
from ..errors import ExecutionError, TrajectoryRefused
from ..geometry.transforms import Array
from .conversions import msg_from_joint_trajectory
from .driver_status import DriverStatus

__all__ = ['ArmClient', 'TrajectoryRefused', 'ExecutionError', 'ExecutionResult']


_STATE_NAMES = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}


@dataclass(frozen=True)
class ExecutionResult:
    """Final actionlib goal state and the controller's error code and reason."""

    state: int
    error_code: int
    error_string: str

    @property
    def succeeded(self) -> bool:
        return self.state == GoalStatus.SUCCEEDED and self.error_code == 0

    @property
    def state_name(self) -> str:
        return _STATE_NAMES.get(self.state, str(self.state))


def _stamp_goal_ids(client: actionlib.SimpleActionClient, when) -> None:
    """Stamp the goal ids ``client`` sends with ``when()`` (the time the goal's own stamp was
    fixed; None: the time of sending, actionlib's own). A goal id's stamp is its time of
    sending; here it is the time its trajectory's stamp was made for, not some milliseconds
    later (another thread may run in between): the simulated driver takes it as the arrival
    (:mod:`tams_pour.nodes.sim_arm`), as the real one takes the goal's arrival in its next
    control cycle. Where actionlib has no ``_generate_id`` (another version) nothing
    changes."""
    manager = getattr(getattr(client, 'action_client', None), 'manager', None)
    original = getattr(manager, '_generate_id', None)
    if original is None:
        return

    def generate():
        goal_id = original()
        stamp = when()
        if stamp is not None:
            goal_id.stamp = stamp
        return goal_id
    manager._generate_id = generate                 # type: ignore[union-attr]


class ArmClient:
    """FollowJointTrajectory client with a limit check and the latest /joint_states."""

    def __init__(self, joint_names: Sequence[str], limits: ArmLimits,
                 action_ns: str = '/scaled_pos_joint_traj_controller/follow_joint_trajectory',
                 joint_states: str = '/joint_states', driver_timeout: float = 1.5,
                 driver_ns: str = '/ur_hardware_interface') -> None:
        self.joint_names = list(joint_names)
        self.driver = DriverStatus(driver_ns, controller=action_ns.strip('/').split('/')[0])
        self.driver_timeout = driver_timeout
        self._last_status = 0.0
        self._status_stamp = -math.inf        # ROS time of the last action status
        self._latest: JointReading | None = None
        self._status_sub = rospy.Subscriber(action_ns + '/status', GoalStatusArray,
                                            self._on_status, queue_size=5)
        self.limits = limits
        self._q: Array | None = None
        self._record: list | None = None
        self._lock = threading.Lock()
        self._sub = rospy.Subscriber(joint_states, JointState, self._on_joint_states,
                                     queue_size=50)
        self.client = actionlib.SimpleActionClient(action_ns, FollowJointTrajectoryAction)
        self.action_ns = action_ns
        self._set_aside = False
        self._goal_time: rospy.Time | None = None
        _stamp_goal_ids(self.client, lambda: self._goal_time)

    def _on_status(self, msg: GoalStatusArray) -> None:
        self._last_status = time.monotonic()
        self._status_stamp = rospy.get_time()

    def status_time(self) -> float:
        """ROS time (s) the driver's action status last arrived (-inf: never)."""
        return self._status_stamp

    def latest(self) -> JointReading | None:
        """The newest joint state, stamped when it arrived (ROS time)."""
        with self._lock:
            return self._latest

    def _on_joint_states(self, msg: JointState) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(n in index for n in self.joint_names):
            q = np.array([msg.position[index[n]] for n in self.joint_names])
            qd = (np.array([msg.velocity[index[n]] for n in self.joint_names])
                  if len(msg.velocity) == len(msg.name) else np.zeros(6))
            with self._lock:
                self._q = q
                self._latest = JointReading(rospy.get_time(), q, qd)
                if self._record is not None and len(msg.velocity) == len(msg.name):
                    self._record.append((msg.header.stamp.to_sec(), q, qd))

    def start_recording(self) -> None:
        """Keep every joint state from now on (for checking what was executed)."""
        with self._lock:
            self._record = []

    def stop_recording(self, go_on: bool = False) -> tuple[Array, Array, Array]:
        """Stamps (k,) s, positions and velocities (k, 6) since start_recording() (or the
        last call with ``go_on``, which keeps recording)."""
        with self._lock:
            rows, self._record = self._record or [], ([] if go_on else None)
        if not rows:
            return np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6))
        return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]))

    def wait(self, timeout: float = 30.0) -> Array:
        """Wait for the action server and a first joint state; returns the arm's joint
        positions (6,) rad; raises ExecutionError."""
        if not self.client.wait_for_server(rospy.Duration(timeout)):
            raise ExecutionError(f'no FollowJointTrajectory server at {self.action_ns} '
                                 f'after {timeout:.0f} s')
        deadline = rospy.get_time() + timeout
        while (q := self.current()) is None:
            if rospy.get_time() > deadline or rospy.is_shutdown():
                raise ExecutionError('no /joint_states with the arm joints')
            rospy.sleep(0.02)
        return q

    def current(self) -> Array | None:
        with self._lock:
            return None if self._q is None else self._q.copy()

    def check(self, traj: JointTrajectory, start: Array | None = None,
              start_state: tuple[Array, Array, Array] | None = None) -> None:
        """Raise TrajectoryRefused if the motion from ``start`` (default: the current state,
        at rest), or from the moving ``start_state`` (q, qd, qdd), through ``traj`` breaks a
        position, velocity or acceleration limit."""
        if start_state is None:
            q0 = self.current() if start is None else start
            if q0 is None:
                raise TrajectoryRefused('the arm state is unknown (no /joint_states yet)')
            start_state = (q0, np.zeros(6), np.zeros(6))
        check_goal(traj, start_state, self.limits, self.joint_names)

    def execute(self, traj: JointTrajectory, timeout_margin: float = 10.0) -> ExecutionResult:
        """Check, send and wait for the result; raises ExecutionError when the driver goes
        away (no action status for ``driver_timeout`` s) or gives no result in time."""
        self.send(traj)
        return self.wait_result(traj.duration, timeout_margin)

    def send(self, traj: JointTrajectory, stamp: float = 0.0,
             start_state: tuple[Array, Array, Array] | None = None,
             checked: bool = False, active_cb=None, stamped_at: float | None = None) -> None:
        """Check and send without waiting. ``stamp`` (s, ROS time; 0: now) starts the points'
        times; with ``start_state`` (the arm's state at ``stamp``) the goal *replaces* the
        running one, which goes on until ``stamp`` (joint_trajectory_controller's rule).
        ``checked``: the caller has just run :meth:`check` on it with that state;
        ``active_cb()`` is called when the driver accepts it. ``stamped_at`` (s, ROS time):
        when ``stamp`` was computed for the goal's arrival; the scaled controller takes the
        stamp's lead at arrival, so on a slowed arm the stamp moves ``(1 - f)`` of the time
        spent since (the message of some hundred points takes milliseconds to build in
        Python, tens of them on a loaded host: a jump on the plan at the join)."""
        if not checked:
            self.check(traj, start_state=start_state)
        message = msg_from_joint_trajectory(self.joint_names, traj)
        now = rospy.get_time()
        if stamp > 0:
            if stamped_at is not None:
                stamp += (1.0 - self.driver.speed_scaling()) * max(now - stamped_at, 0.0)
            message.header.stamp = rospy.Time.from_sec(stamp)
        self._goal_time = rospy.Time.from_sec(now)
        self._set_aside = False
        self.client.send_goal(FollowJointTrajectoryGoal(trajectory=message),
                              active_cb=active_cb)
        self._last_status = max(self._last_status, time.monotonic())

    def rejected(self) -> bool:
        """The driver refused the goal sent last outright (it never ran: the one before it
        goes on)."""
        return self.client.get_state() == GoalStatus.REJECTED and not self._set_aside

    def set_aside(self) -> None:
        """The caller has handled the refusal of the goal sent last (:meth:`rejected`): the
        goal before it still runs, and :meth:`refusal` is '' until the next :meth:`send`."""
        self._set_aside = True

    def cancel(self) -> None:
        """Cancel the running goal (the driver brakes within the limits)."""
        self.client.cancel_goal()

    def refusal(self) -> str:
        """'' while the goal sent last is pending, running or done (or its refusal was
        :meth:`set_aside`); else what the driver said when it refused or aborted it."""
        state = self.client.get_state()
        if state not in (GoalStatus.REJECTED, GoalStatus.ABORTED, GoalStatus.LOST) or \
                self._set_aside:
            return ''
        result = self.client.get_result()
        return (f'reported {_STATE_NAMES.get(state, state)}: '
                f'{result.error_string if result else "no result"}')

    def cancel_all(self) -> None:
        """Cancel every goal on the driver, also one this client no longer tracks (a goal
        replaced by one the driver then refused goes on running)."""
        self.client.cancel_all_goals()

    def wait_at_rest(self, still: float = 0.2, timeout: float = 10.0) -> Array:
        """Wait until the joint states have not changed for ``still`` s; returns them."""
        deadline = time.monotonic() + timeout
        last, since = self.current(), time.monotonic()
        while time.monotonic() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.02)
            q = self.current()
            if q is None or last is None or np.abs(q - last).max() > 1e-9:
                last, since = q, time.monotonic()
            elif time.monotonic() - since >= still:
                return q
        raise ExecutionError(f'the arm did not come to rest within {timeout:.0f} s')

    def wait_result(self, duration: float, timeout_margin: float = 10.0) -> ExecutionResult:
        """Wait for the result of the goal sent last (``duration`` s long); raises
        ExecutionError as :meth:`execute` does."""
        end = time.monotonic() + duration + timeout_margin
        last = time.monotonic()
        while not self.client.wait_for_result(rospy.Duration(0.1)):
            now = time.monotonic()
            # a speed-scaled arm takes longer: the time it did not advance moves the end
            end += (now - last) * (1.0 - min(max(self.driver.speed_scaling(), 0.0), 1.0))
            last = now
            if rospy.is_shutdown():
                raise ExecutionError('shutting down while the arm moved')
            if now - self._last_status > self.driver_timeout:
                raise ExecutionError(f'the arm driver at {self.action_ns} went away: no action '
                                     f'status for {now - self._last_status:.1f} s')
            if now > end:
                self.client.cancel_goal()
                raise ExecutionError(f'no result {timeout_margin:.0f} s after the trajectory '
                                     f'end')
        result = self.client.get_result()
        return ExecutionResult(self.client.get_state(), result.error_code if result else -99,
                               result.error_string if result else 'no result')
