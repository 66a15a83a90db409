"""Simulated UR5 driver: a FollowJointTrajectory action server and /joint_states at 125 Hz.

It offers what ur_robot_driver's ``scaled_pos_joint_traj_controller`` offers, so clients
cannot tell it from the real arm: goals are checked and interpolated by
:class:`tams_pour.sim.arm.SimulatedArm`; a cancel brakes within the limits. And what the
driver's node says of the control box (:class:`tams_pour.sim.ur_robot.URRobot`), under the
real names: ``/ur_hardware_interface/robot_mode``, ``safety_mode`` (ur_dashboard_msgs,
latched), ``robot_program_running`` (std_msgs/Bool, latched), ``/speed_scaling_factor``
(std_msgs/Float64 at the joint states' rate), the dashboard's std_srvs/Trigger services
(``/ur_hardware_interface/dashboard/play``, ``stop``, ``pause``, ``unlock_protective_stop``,
``power_on``, ``power_off``, ``brake_release``, ``close_safety_popup``),
``/ur_hardware_interface/set_speed_slider`` (ur_msgs) and the controller manager's
``list_controllers`` and ``switch_controller``. The speed scaling is applied to the
trajectory time as the scaled controller does. When the program stops (dashboard stop,
a protective stop, the trajectory controller switched off) the arm brakes and the running
goal is preempted without a reason, as the real controller's is; goals are then refused
("Controller is not running"). A goal counts as arrived when its client sent it (its goal id's
stamp), unless that was over :data:`ARRIVAL_SLACK` before the callback (then: at the callback):
the real driver reads a goal into its next 8 ms control cycle, within a millisecond of its
sending on the robot PC, and maps its stamp from there; this stand-in decodes a goal of some
hundred points in Python first, tens of ms on a loaded host, and on a scaled clock that delay
would shift the goal by ``(1 - f)`` of it (a jump at the join no real driver shows). A delay
on the way (a relay, the network) beyond the slack is still the driver's to see. The
simulated cell's own controls: ``~protective_stop``
(Trigger) and ``~set_slow_down`` (ur_msgs/SetSpeedSliderFraction: the safety system's
slow-down).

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
driver_ns : str, default ``/ur_hardware_interface``; controller_manager : str, default
    ``/controller_manager``; speed_topic : str, default ``/speed_scaling_factor``
    Where the driver's status, dashboard and controller manager are (a second arm elsewhere).
cell_config, bottles_config : str, paths of the cell description
"""
from __future__ import annotations

import gc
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
from controller_manager_msgs.msg import ControllerState
from controller_manager_msgs.srv import (
    ListControllers,
    ListControllersResponse,
    SwitchController,
    SwitchControllerResponse,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger, TriggerResponse
from trajectory_msgs.msg import JointTrajectoryPoint
from ur_dashboard_msgs.msg import RobotMode, SafetyMode
from ur_msgs.srv import SetSpeedSliderFraction, SetSpeedSliderFractionResponse

from ..files import atomic_path
from ..ros.conversions import joint_trajectory_from_msg
from ..ros.hardware_priority import run_as_hardware
from ..ros.params import load_cell_from_params, param
from ..sim.arm import ErrorCode, GoalRejected, SimulatedArm
from ..sim.ur_robot import Answer, URRobot

#: s: a goal's decoding and scheduling in this node up to this long is not the driver's
#: (module docstring)
ARRIVAL_SLACK = 0.2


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
        self._where: np.ndarray = q0         # the newest q, written by the state file's thread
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
        self.robot = URRobot()
        self._robot_interfaces(param('action_ns', '/scaled_pos_joint_traj_controller/'
                                     'follow_joint_trajectory').strip('/').split('/')[0])
        self.timer = rospy.Timer(rospy.Duration(1.0 / param('rate', 125.0)), self.on_tick)
        threading.Thread(target=self._keep_state_file, name='sim_arm state file',
                         daemon=True).start()
        rospy.loginfo('sim_arm: ready at %s, joints %s', q0.round(4).tolist(), self.names)
        gc.freeze()          # what the start made lives on: no full collection walks it again

    # -- the control box (ur_robot_driver's node) ----------------------------------------------

    def _robot_interfaces(self, controller: str) -> None:
        self.controller = controller
        ns = param('driver_ns', '/ur_hardware_interface').rstrip('/')
        manager = param('controller_manager', '/controller_manager').rstrip('/')
        self.mode_pub = rospy.Publisher(f'{ns}/robot_mode', RobotMode, queue_size=1, latch=True)
        self.safety_pub = rospy.Publisher(f'{ns}/safety_mode', SafetyMode, queue_size=1,
                                          latch=True)
        self.program_pub = rospy.Publisher(f'{ns}/robot_program_running', Bool, queue_size=1,
                                           latch=True)
        self.speed_pub = rospy.Publisher(param('speed_topic', '/speed_scaling_factor'),
                                         Float64, queue_size=10)
        robot = self.robot
        dashboard = {'play': robot.play, 'stop': robot.stop, 'pause': robot.pause,
                     'unlock_protective_stop': lambda: robot.unlock_protective_stop(
                         rospy.get_time()),
                     'power_on': robot.power_on, 'power_off': robot.power_off,
                     'brake_release': robot.brake_release,
                     'close_safety_popup': robot.close_safety_popup}
        self._services = [rospy.Service(f'{ns}/dashboard/{name}', Trigger,
                                        self._trigger(action))
                          for name, action in dashboard.items()]
        self._services += [
            rospy.Service('~protective_stop', Trigger, self._trigger(
                lambda: self._protective_stop())),
            rospy.Service(f'{ns}/set_speed_slider', SetSpeedSliderFraction,
                          lambda req: self._fraction(robot.set_speed_slider,
                                                     req.speed_slider_fraction)),
            rospy.Service('~set_slow_down', SetSpeedSliderFraction,
                          lambda req: self._fraction(self._slow_down,
                                                     req.speed_slider_fraction)),
            rospy.Service(f'{manager}/list_controllers', ListControllers,
                          self._list_controllers),
            rospy.Service(f'{manager}/switch_controller', SwitchController,
                          self._switch_controller),
        ]
        self._said: tuple = ()
        self._factor = 1.0
        self._robot_changed()

    def _protective_stop(self) -> Answer:
        self.robot.protective_stop(rospy.get_time(), 'triggered on the simulated cell')
        return Answer(True, 'protective stop')

    def _slow_down(self, factor: float) -> bool:
        try:
            self.robot.set_slow_down(factor)
        except ValueError:
            return False
        return True

    def _trigger(self, action):
        def serve(_request) -> TriggerResponse:
            with self._lock:
                answer = action()
                self._robot_changed()
            rospy.loginfo('sim_arm: dashboard: %s', answer.message)
            return TriggerResponse(success=answer.success, message=answer.message)
        return serve

    def _fraction(self, setter, value: float) -> SetSpeedSliderFractionResponse:
        with self._lock:
            ok = setter(value)
            self._robot_changed()
        return SetSpeedSliderFractionResponse(success=ok)

    def _list_controllers(self, _request) -> ListControllersResponse:
        with self._lock:
            running = self.robot.controller_running()
        states = [('joint_state_controller', 'joint_state_controller/JointStateController',
                   'running'),
                  ('speed_scaling_state_controller',
                   'ur_controllers/SpeedScalingStateController', 'running'),
                  (self.controller, 'pos_controllers/ScaledJointTrajectoryController',
                   'running' if running else 'stopped')]
        return ListControllersResponse(controller=[
            ControllerState(name=n, type=t, state=state) for n, t, state in states])

    def _switch_controller(self, request) -> SwitchControllerResponse:
        known = {self.controller, 'joint_state_controller', 'speed_scaling_state_controller'}
        names = set(request.start_controllers) | set(request.stop_controllers)
        if names - known and request.strictness == request.STRICT:
            rospy.logwarn('sim_arm: switch_controller: unknown %s', sorted(names - known))
            return SwitchControllerResponse(ok=False)
        with self._lock:
            if self.controller in request.stop_controllers:
                self.robot.switch_controller(False)
            if self.controller in request.start_controllers:
                self.robot.switch_controller(True)
            self._robot_changed()
        return SwitchControllerResponse(ok=True)

    def _robot_changed(self) -> None:
        """Apply the control box's state to the arm and say it (with ``self._lock`` held, or
        before the node runs)."""
        now = rospy.get_time()
        robot = self.robot
        reason = robot.take_stop_reason()
        if reason:
            self.arm.stop(now)
            if self._active is not None:
                # the real controller preempts the goal when it is stopped, with no reason
                self._active.set_canceled(FollowJointTrajectoryResult(
                    error_code=ErrorCode.SUCCESSFUL))
                self._active = None
            rospy.logwarn('sim_arm: %s: the arm brakes, the goal is preempted', reason)
        factor = robot.speed_scaling()
        if factor != self._factor:
            self._factor = factor
            self.arm.set_speed_scaling(now, factor)
        said = (robot.robot_mode, robot.safety_mode, robot.program_running)
        if said != self._said:
            self._said = said
            self.mode_pub.publish(RobotMode(mode=int(robot.robot_mode)))
            self.safety_pub.publish(SafetyMode(mode=int(robot.safety_mode)))
            self.program_pub.publish(Bool(data=robot.program_running))

    # -- action interface -------------------------------------------------------------------

    def on_goal(self, gh: actionlib.ServerGoalHandle) -> None:
        goal = gh.get_goal()
        now = rospy.get_time()
        sent = gh.get_goal_id().stamp.to_sec()
        arrived = sent if 0.0 < now - sent <= ARRIVAL_SLACK else now
        stamp = goal.trajectory.header.stamp.to_sec()
        if not self.robot.controller_running():
            self._reject(gh, ErrorCode.INVALID_GOAL,
                         "Can't accept new action goals. Controller is not running.")
            return
        try:
            self.arm.reorder(goal.trajectory.joint_names)    # INVALID_JOINTS before the points
            names, traj = joint_trajectory_from_msg(goal.trajectory)
            with self._lock:
                self.arm.execute(names, traj, stamp if stamp > 0 else now, now,
                                 clock=rospy.get_time, arrived=arrived)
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
        # the message's points are spent: actionlib keeps every goal for 5 s after it ends, and
        # at 8 leases a second their ~3000 Python objects each made the collector's full
        # passes stop this process (its 125 Hz tick with it) for 0.10-0.19 s
        goal.trajectory.points = []
        if previous is not None:
            previous.set_canceled(FollowJointTrajectoryResult(
                error_code=ErrorCode.SUCCESSFUL, error_string='preempted by a new goal'))
        gh.set_accepted()
        late = rospy.get_time() - stamp if stamp > 0 else 0.0
        rospy.loginfo('sim_arm: executing %d points, %.3f s%s', len(traj.time),
                      self.arm.end_time_after(now) - now,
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
        self.speed_pub.publish(Float64(data=self.arm.speed_scaling(now)))
        self._where = state.q
        with self._lock:
            gh = self._active
            if gh is None:
                return
            if not self.arm.moving(now):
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

    def _keep_state_file(self) -> None:
        """Where the arm stands, written every 0.1 s by a thread of its own: the 125 Hz cycle
        never waits on the disk (a file's create and rename may wait on the file system's
        journal while other processes write; not seen here to take over 9 ms, 200 writes
        beside a writer syncing 1 MB at a time)."""
        while not rospy.is_shutdown():
            _save(self.state_file, self._where, self.run_id)
            time.sleep(0.1)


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
    run_as_hardware('sim_arm')
    rospy.init_node('sim_arm')
    try:
        SimArmNode()
    except ValueError as err:
        rospy.logfatal('sim_arm: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
