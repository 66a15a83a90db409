"""Simulated UR5 driver: a FollowJointTrajectory action server and /joint_states at 125 Hz.

It offers what ur_robot_driver's ``scaled_pos_joint_traj_controller`` offers, so clients
cannot tell it from the real arm: goals are checked and interpolated by
:class:`tams_pour.sim.arm.SimulatedArm`; a cancel brakes within the limits.

Parameters (private)
--------------------
action_ns : str, default ``/scaled_pos_joint_traj_controller/follow_joint_trajectory``
rate : float, Hz, default 125 (joint state publishing)
feedback_rate : float, Hz, default 25
initial_positions : str (named state of the cell) or list of 6 rad, default ``pour_default``
start_tolerance : float, rad, default 0.001
state_file : str, default ``$ROS_HOME/sim_arm_state.json``; resume_within : float, s, default 60
    Where the arm stands is kept there (10 Hz, atomically); a driver restarted under the same
    master within ``resume_within`` s of its last write starts where the arm stood, as a real
    arm holds where it is while its driver is gone (else: ``initial_positions``).
cell_config, bottles_config : str, paths of the cell description
"""
from __future__ import annotations

import json
import os
import threading
import time

import actionlib
import numpy as np
import rospkg
import rospy
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryFeedback,
    FollowJointTrajectoryResult,
)
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectoryPoint

from ..files import atomic_path
from ..ros.conversions import joint_trajectory_from_msg
from ..ros.params import load_cell_from_params, param
from ..sim.arm import ErrorCode, GoalRejected, SimulatedArm


def _point(q, qd, qdd) -> JointTrajectoryPoint:
    return JointTrajectoryPoint(positions=list(q), velocities=list(qd), accelerations=list(qdd))


class SimArmNode:
    def __init__(self) -> None:
        cell = load_cell_from_params()
        initial = rospy.get_param('~initial_positions', 'pour_default')
        if isinstance(initial, str):
            if initial not in cell.named_states:
                raise ValueError(f'~initial_positions: no named state {initial!r} in the cell '
                                 f'({sorted(cell.named_states)})')
            q0 = cell.named_states[initial]
        else:
            q0 = np.array(initial, dtype=float)
        self.state_file = param('state_file', os.path.join(rospkg.get_ros_home(),
                                                           'sim_arm_state.json'))
        self.run_id = rospy.get_param('/run_id', '')
        resumed = _resumed(self.state_file, param('resume_within', 60.0), cell.limits,
                           self.run_id)
        if resumed is not None:
            rospy.logwarn('sim_arm: restarted; the arm stands where it was left %s',
                          resumed.round(4).tolist())
            q0 = resumed
        self._saved = 0.0
        self.arm = SimulatedArm(cell.joint_names, cell.limits, q0,
                                start_tolerance=param('start_tolerance', 1e-3))
        self.names = list(cell.joint_names)
        self._lock = threading.Lock()
        self._active: actionlib.ServerGoalHandle | None = None
        self._stopping = False
        self._feedback_period = 1.0 / param('feedback_rate', 25.0)
        self._last_feedback = 0.0
        self.pub = rospy.Publisher('joint_states', JointState, queue_size=10)
        self.server = actionlib.ActionServer(
            param('action_ns', '/scaled_pos_joint_traj_controller/follow_joint_trajectory'),
            FollowJointTrajectoryAction, self.on_goal, self.on_cancel, auto_start=False)
        self.server.start()
        self.timer = rospy.Timer(rospy.Duration(1.0 / param('rate', 125.0)), self.on_tick)
        rospy.loginfo('sim_arm: ready at %s, joints %s', q0.round(4).tolist(), self.names)

    # -- action interface -------------------------------------------------------------------

    def on_goal(self, gh: actionlib.ServerGoalHandle) -> None:
        goal = gh.get_goal()
        now = rospy.get_time()
        stamp = goal.trajectory.header.stamp.to_sec()
        try:
            self.arm.reorder(goal.trajectory.joint_names)    # INVALID_JOINTS before the points
            names, traj = joint_trajectory_from_msg(goal.trajectory)
            with self._lock:
                spline = self.arm.execute(names, traj, stamp if stamp > 0 else now, now,
                                          clock=rospy.get_time)
                previous, self._active, self._stopping = self._active, gh, False
        except GoalRejected as err:
            late = now - stamp if stamp > 0 else 0.0
            # a late stamp is the cause of what follows from it (points dropped, a jump that
            # breaks a limit): say it first
            self._reject(gh, err.code, (f'late stamp: the goal arrived {late:.3f} s after its '
                                        f'stamp, its earlier points were dropped, and then: '
                                        if late > 0.01 else '') + err.reason)
            return
        except ValueError as err:
            self._reject(gh, ErrorCode.INVALID_GOAL, str(err))
            return
        if previous is not None:
            previous.set_canceled(FollowJointTrajectoryResult(
                error_code=ErrorCode.SUCCESSFUL, error_string='preempted by a new goal'))
        gh.set_accepted()
        late = rospy.get_time() - stamp if stamp > 0 else 0.0
        rospy.loginfo('sim_arm: executing %d points, %.3f s%s', len(traj.time),
                      spline.end - max(now, spline.start),
                      f' (accepted {late:.3f} s after its stamp)' if late > 0 else '')

    def _reject(self, gh, code: ErrorCode, reason: str) -> None:
        rospy.logwarn('sim_arm: goal refused (%s): %s', code.name, reason)
        gh.set_rejected(FollowJointTrajectoryResult(error_code=int(code), error_string=reason),
                        reason)

    def on_cancel(self, gh: actionlib.ServerGoalHandle) -> None:
        with self._lock:
            if self._active is None or gh.get_goal_id().id != self._active.get_goal_id().id:
                return
            end = self.arm.stop(rospy.get_time())
            self._stopping = True
        rospy.loginfo('sim_arm: cancel, braking to rest in %.3f s', end - rospy.get_time())

    # -- cycle --------------------------------------------------------------------------------

    def on_tick(self, event: rospy.timer.TimerEvent) -> None:
        now = rospy.get_time()
        state = self.arm.state(now)
        msg = JointState(name=self.names, position=state.q.tolist(), velocity=state.qd.tolist())
        msg.header.stamp = rospy.Time.from_sec(now)
        self.pub.publish(msg)
        if now - self._saved >= 0.1:
            self._saved = now
            _save(self.state_file, state.q, self.run_id)
        with self._lock:
            gh = self._active
            if gh is None:
                return
            if now >= self.arm.end_time:
                self._active = None
                result = FollowJointTrajectoryResult(error_code=ErrorCode.SUCCESSFUL)
                if self._stopping:
                    gh.set_canceled(result, 'canceled; the arm stopped')
                else:
                    gh.set_succeeded(result, 'trajectory executed')
                return
        if now - self._last_feedback >= self._feedback_period:
            self._last_feedback = now
            feedback = FollowJointTrajectoryFeedback(joint_names=self.names)
            feedback.header.stamp = msg.header.stamp
            feedback.desired = _point(state.q, state.qd, state.qdd)
            feedback.actual = _point(state.q, state.qd, state.qdd)
            feedback.error = _point(np.zeros(6), np.zeros(6), np.zeros(6))
            gh.publish_feedback(feedback)


def _save(path: str, q, run_id: str) -> None:
    try:
        os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
        with atomic_path(path) as tmp, open(tmp, 'w') as f:
            json.dump({'time': time.time(), 'run_id': run_id, 'q': [float(x) for x in q]}, f)
    except OSError as err:
        rospy.logwarn_throttle(30.0, 'sim_arm: the state file %s: %s', path, err)


def _resumed(path: str, within: float, limits, run_id: str):
    """Where the arm was left (6,) if ``path`` was written within ``within`` s under the same
    master (``run_id``: a restart, not a new session), else None."""
    try:
        with open(path) as f:
            saved = json.load(f)
        q = np.array(saved['q'], dtype=float)
        if (time.time() - float(saved['time']) > within or saved.get('run_id') != run_id
                or q.shape != (6,)
                or np.any(q < limits.lower) or np.any(q > limits.upper)):
            return None
        return q
    except (OSError, ValueError, KeyError, TypeError):
        return None


def main() -> None:
    rospy.init_node('sim_arm')
    try:
        SimArmNode()
    except ValueError as err:
        rospy.logfatal('sim_arm: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
