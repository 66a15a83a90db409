"""The pourer behind the trajectory server: /pour, /pourHumanly, /gripperControl (thesis 6.7, 6.8).

``/pour`` replays one motion (6.7). ``/pourHumanly`` keeps the request of listing 6.4 and is
served by the adaptive pour (:mod:`tams_pour.ros.amount_service`, type normal): the motion
that fits the amount and the weighed fill best, adapted, the next best where planning fails,
the loop on the glass scale; its ``initialAmount`` is checked, the wrist sensor's fill used.

Plans with :class:`tams_pour.planning.pourer.Pourer`, shows each step as markers, sends the
trajectory through the arm's FollowJointTrajectory interface (checked against the limits first),
records the executed joint states, checks the limits on them and pours the executed bottle-mouth
path through the liquid model.

A request that is bad or would spill, drop or collide (see :mod:`tams_pour.planning.safety`:
unknown id, a motion marked invalid, a motion with NaN, an unreachable or tilted glass, a glass
pose in an unknown frame, bad or too low limits, impossible amounts, no bottle in the gripper,
letting go of the bottle in mid-air) answers ``success: false`` and nothing moves. Every
outcome, success or refusal, is published with its reason on ``/tams_pour/pour_result`` (JSON:
``service``, ``success``, ``reason``, and the pour's report when it ran), since the services of
the thesis answer only ``success``.
"""
from __future__ import annotations

import json
import threading
import time
from typing import Any

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger, TriggerResponse
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from visualization_msgs.msg import MarkerArray

from tams_pour.msg import PourAmountGoal
from tams_pour.srv import (
    GripperControl,
    GripperControlResponse,
    Pour,
    PourHumanly,
    PourHumanlyResponse,
    PourResponse,
)

from ..cell.config import Cell
from ..cell.gripper import FingerGeometry
from ..control.evaluation import report_pour
from ..control.preparation import check_amount
from ..geometry.transforms import Array, transform_from
from ..motion import colours as colormaps
from ..motion.motion import Motion
from ..planning.parameters import PourParameters
from ..planning.plan import Plan
from ..planning.pourer import PlanningError, Pourer
from ..planning.safety import (
    RequestRefused,
    SafetyConfig,
    bottle_held,
    check_motion_valid,
    check_planning_limits,
    check_release,
    release_surfaces,
    upright_glass,
)
from ..planning.timing import PlanningTimeError
from .arm_client import ArmClient, ExecutionError, TrajectoryRefused
from .conversions import (
    msg_from_joint_trajectory,
    transform_from_pose,
    transform_from_transform_msg,
)
from .markers import delete_all, line_strip
from .server_config import ServerConfig

__all__ = ['PourService']


class PourService:
    def __init__(self, cell: Cell, motions: list[Motion], config: ServerConfig) -> None:
        self.cell = cell
        self.motions = {m.meta.id: m for m in motions}
        self.config = config
        safety = config.safety
        self.pourer = Pourer(cell)
        self.kin = self.pourer.kin
        self.lock = threading.Lock()
        self.amount: Any = None         # the AmountService, which serves /pourHumanly too
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.arm = ArmClient(cell.joint_names, cell.limits, config.action_ns,
                             driver_timeout=safety.driver_timeout)
        self.fingers = FingerGeometry.from_cell(cell)
        self.finger_joints = list(cell.gripper.finger.joints)
        self._finger_angles: dict = {}
        self._finger_sub = rospy.Subscriber('/joint_states', JointState, self._on_joint_states,
                                            queue_size=20)
        self.marker_pub = rospy.Publisher('/tams_pour/pour_markers', MarkerArray, queue_size=2,
                                          latch=True)
        self.plan_pub = rospy.Publisher('/tams_pour/planned_trajectory', JointTrajectoryMsg,
                                        queue_size=2, latch=True)
        self.result_pub = rospy.Publisher('/tams_pour/pour_result', String, queue_size=10,
                                          latch=True)
        self.gripper = rospy.ServiceProxy(config.gripper_service, GripperControl)
        self.services = [rospy.Service('/pour', Pour, self.on_pour),
                         rospy.Service('/pourHumanly', PourHumanly, self.on_pour_humanly),
                         rospy.Service('/gripperControl', GripperControl, self.on_gripper),
                         rospy.Service('/gripperControl/force_open', Trigger, self.on_force_open),
                         rospy.Service('/tams_pour/stop', Trigger, self.on_stop)]
        self._replaying = False           # a /pour's trajectory runs
        self._stopped = False             # ... and /tams_pour/stop came for it

    @property
    def safety(self) -> SafetyConfig:
        return self.config.safety

    def hold(self, cell: Cell, pourer: Pourer) -> None:
        """Pour from another bottle from now on (a serve's, taken from the rack): ``cell`` with
        that bottle and its liquid, and its ``pourer``."""
        self.cell, self.pourer = cell, pourer

    def set_config(self, config: ServerConfig) -> None:
        """New parameters (from ``~reload``) for the requests from now on."""
        self.config = config
        self.arm.driver_timeout = config.safety.driver_timeout

    # -- state of the cell ----------------------------------------------------------------------

    def lookup(self, parent: str, child: str) -> Array:
        msg = self.buffer.lookup_transform(parent, child, rospy.Time(0), rospy.Duration(3.0))
        return transform_from_transform_msg(msg.transform)

    def _on_joint_states(self, msg: JointState) -> None:
        angles = {n: p for n, p in zip(msg.name, msg.position) if n in self.finger_joints}
        if angles:
            self._finger_angles.update(angles)

    def finger_angles(self) -> list[float] | None:
        """The finger joints' angles (rad) from their joint states; None while one is unknown."""
        known = [self._finger_angles.get(n) for n in self.finger_joints]
        angles = [float(a) for a in known if a is not None]
        return angles if len(angles) == len(known) else None

    def bottle_in_gripper(self, angles: list[float]) -> bool:
        """Whether fingers at ``angles`` (rad) rest on the bottle."""
        return bool(bottle_held(np.array(angles), self.fingers, self.cell.bottle.body_radius))

    def check_bottle_held(self) -> None:
        """Refuse a pour unless the fingers rest on the bottle (from their joint states)."""
        if not self.safety.check_bottle_held:
            return
        angles = self.finger_angles()
        if angles is None:
            raise RequestRefused(f'no bottle: the finger joints {self.finger_joints} are not on '
                                 f'/joint_states, so the grasp is unknown')
        if not self.bottle_in_gripper(angles):
            raise RequestRefused(f'no bottle in the gripper (finger angles '
                                 f'{np.round(angles, 3).tolist()} rad, on the bottle at '
                                 f'{self.fingers.contact_angle(self.cell.bottle.body_radius):.3f})')

    def table2glass(self, table2glass: Array, what: str) -> Array:
        """The glass pose in the table frame, upright (yaw only) or refused."""
        return upright_glass(table2glass, self.safety.max_glass_tilt, what)

    def release_surface(self) -> str:
        """The surface the held bottle would stand on if let go now; refuses in mid-air."""
        q = self.arm.wait(5.0)
        table2tool = self.pourer.table2base @ self.kin.fk(q, self.cell.tool_frame)
        bottle = self.cell.bottle
        table2bottom = table2tool @ self.pourer.tool2mouth @ transform_from(
            np.eye(3), [0.0, 0.0, -bottle.height])
        glass = self.pourer.table2base @ self.pourer.base2glass
        return check_release(table2bottom, release_surfaces(self.cell, self.pourer.tree),
                             [('glass', glass[0, 3], glass[1, 3],
                               self.cell.glass.footprint_radius)],
                             bottle.body_radius, self.safety.release_height,
                             self.safety.release_tilt)

    # -- services -------------------------------------------------------------------------------

    def on_gripper(self, request) -> GripperControlResponse:
        name = '/gripperControl'
        if not request.close:
            try:
                if self._holding():
                    surface = self.release_surface()
                    rospy.loginfo('%s: putting the bottle down on the %s', name, surface)
            except (RequestRefused, ExecutionError) as err:
                return self._refuse(name, f'not opening: {err}; '
                                          f'/gripperControl/force_open opens anyway',
                                    GripperControlResponse)
        ok, reason = self._call_gripper(request.close)
        self.publish(name, ok, reason, {'close': bool(request.close)})
        return GripperControlResponse(success=ok)

    def on_stop(self, request) -> TriggerResponse:
        """The page's Stop: a running /pourAmount is cancelled (the way upright at once); a
        running /pour brakes within the limits and goes back to where it started."""
        said = []
        if self.amount is not None and self.amount.stop():
            said.append('/pourAmount cancelled: the bottle comes upright at once')
        if self._replaying:
            self._stopped = True
            self.arm.cancel_all()
            said.append('/pour stopped: the arm brakes within its limits and goes back')
        message = '; '.join(said) or 'nothing to stop: no pour is running'
        rospy.logwarn('/tams_pour/stop: %s', message)
        return TriggerResponse(success=bool(said), message=message)

    def on_force_open(self, request) -> TriggerResponse:
        """Open wherever the arm is (the bottle may drop): only when asked for by name."""
        rospy.logwarn('/gripperControl/force_open: opening without the put-down check')
        ok, reason = self._call_gripper(False)
        self.publish('/gripperControl/force_open', ok, reason, {'close': False})
        return TriggerResponse(success=ok, message=reason)

    def _holding(self) -> bool:
        try:
            self.check_bottle_held()
        except RequestRefused:
            return False
        return True

    def _call_gripper(self, close: bool) -> tuple[bool, str]:
        try:
            self.gripper.wait_for_service(5.0)
            ok = self.gripper(close).success
        except (rospy.ServiceException, rospy.ROSException) as err:
            rospy.logerr('gripper: the driver did not answer: %s', err)
            return False, (f'the gripper driver ({self.config.gripper_service}) did not answer: '
                           f'{err}')
        if not ok:
            return False, 'the gripper driver reported failure'
        return True, 'closed' if close else 'opened'

    def on_pour(self, request) -> PourResponse:
        name = '/pour'
        try:
            if request.id not in self.motions:
                raise RequestRefused(f'unknown motion id {request.id} (ids '
                                     f'{min(self.motions)}..{max(self.motions)})')
            motion = self.motions[request.id]
            check_motion_valid(motion.meta.id, motion.meta.valid, motion.meta.failure,
                               self.safety.allow_invalid_motions)
            params = PourParameters.from_service(request.parameters, self.config.planner)
            check_planning_limits(params.max_acceleration, params.max_velocity, self.safety)
            table = self.cell.frame('table')
            glass = self.table2glass(self.lookup(table, self.cell.frame('glass')),
                                     f'glass frame {self.cell.frame("glass")!r} on tf')
            base2glass = self.pourer.base2table @ glass
            self.check_bottle_held()
        except (ValueError, tf2_ros.TransformException) as err:
            return self._refuse(name, err, PourResponse, {'motion': request.id})
        return PourResponse(success=self.pour(motion, base2glass, params, name))

    def on_pour_humanly(self, request) -> PourHumanlyResponse:
        name = '/pourHumanly'
        frame = self.config.glass_pose_frame
        try:
            frame2glass = transform_from_pose(request.glassPose, 'glassPose')
            if abs(request.glassPose.position.z) < 1e-9:          # on the table, as the cell's
                frame2glass[2, 3] = self.lookup(frame, self.cell.frame('glass'))[2, 3]
            table = self.cell.frame('table')
            glass = self.table2glass(self.lookup(table, frame) @ frame2glass,
                                     f'glassPose (in {frame})')
            check_amount(request.pouredAmount / 1000, request.initialAmount / 1000,
                         self.cell.glass.capacity * 1000.0, known_by='the initial amount',
                         bottle_capacity=self.cell.bottle.capacity * 1000.0)
        except (ValueError, tf2_ros.TransformException) as err:
            return self._refuse(name, err, PourHumanlyResponse,
                                {'poured_amount_g': request.pouredAmount,
                                 'initial_amount_g': request.initialAmount})
        # the adaptive pour's machinery, type normal: the best fitting motion adapted to the
        # weighed fill, the next one where it cannot be planned, the loop on the glass scale
        goal = PourAmountGoal(amount=request.pouredAmount, type='normal', motion_id=-1)
        outcome = self.amount.serve(goal, glass, name)
        report = {'poured_amount_g': request.pouredAmount,
                  'initial_amount_g': request.initialAmount, 'motion': outcome.motion,
                  'poured_g': round(outcome.poured * 1000, 1),
                  'fill_g': round(outcome.fill * 1000, 1),
                  'predicted_g': round(outcome.predicted * 1000, 1)}
        (rospy.loginfo if outcome.success else rospy.logerr)('%s: %s', name, outcome.reason)
        self.publish(name, outcome.success, outcome.reason, report)
        return PourHumanlyResponse(success=outcome.success)

    def _refuse(self, name: str, err, response, extra: dict | None = None):
        rospy.logerr('%s refused: %s', name, err)
        self.publish(name, False, f'refused: {err}', extra)
        return response(success=False)

    def publish(self, name: str, success: bool, reason: str, report: dict | None = None) -> None:
        """One outcome on the result topic (strict JSON for the web page)."""
        out = {'service': name, 'success': bool(success), 'reason': str(reason),
               'stamp': rospy.get_time()}
        out.update(report or {})
        self.result_pub.publish(String(data=json.dumps(finite_or_null(out), allow_nan=False)))

    # -- the pour -------------------------------------------------------------------------------

    def pour(self, motion: Motion, base2glass: Array, params: PourParameters, name: str) -> bool:
        if not self.lock.acquire(blocking=False):
            rospy.logerr('%s refused: another pour is running', name)
            self.publish(name, False, 'refused: another pour is running',
                         {'motion': motion.meta.id})
            return False
        try:
            ok, reason, report = self._pour(motion, base2glass, params, name)
        finally:
            self.lock.release()
        (rospy.loginfo if ok else rospy.logerr)('%s: motion %d: %s', name, motion.meta.id, reason)
        self.publish(name, ok, reason, report)
        return ok

    def _pour(self, motion: Motion, base2glass: Array, params: PourParameters,
              name: str) -> tuple[bool, str, dict]:
        """(success, reason, report) of one pour."""
        started = time.time()
        report: dict = {'motion': motion.meta.id}
        stopped = self.arm.driver.stopped()
        if stopped:
            return False, f'refused: the arm may not move: {stopped}', report
        try:
            q_now = self.arm.wait(5.0)
            self.pourer.set_glass(base2glass)
            plan = self.pourer.plan(motion, q_now, params,
                                    progress=lambda text: rospy.loginfo('%s: %s', name, text))
        except (ValueError, PlanningError, PlanningTimeError, ExecutionError) as err:
            return False, f'no plan: {err}', report
        rospy.loginfo('%s: motion %d planned in %.2f s (rotation %.0f deg): %s', name,
                      motion.meta.id, plan.planning_time, np.degrees(plan.rotation),
                      plan.fidelity.line())
        self.show(plan)
        traj = plan.trajectory.joint_trajectory()
        self.plan_pub.publish(msg_from_joint_trajectory(self.cell.joint_names, traj))
        self.arm.start_recording()
        self._replaying, self._stopped = True, False
        try:
            result = self.arm.execute(traj)
        except (TrajectoryRefused, ExecutionError) as err:
            self.arm.stop_recording()
            return False, f'not executed: {err}', report
        finally:
            self._replaying = False
        t, q, qd = self.arm.stop_recording()
        if self._stopped:
            return False, self._back_after_stop(q_now, params), report
        if not result.succeeded:
            why = self.arm.driver.stopped()          # a preempted goal carries no reason
            return False, (f'the arm reported {result.state_name} ({result.error_code}): '
                           f'{result.error_string}' + (f'; {why}' if why else '')), report
        try:
            report = self.evaluate(motion, plan, t, q, qd)
        except (ValueError, tf2_ros.TransformException) as err:     # e.g. no joint states
            return False, f'executed, but not scored: {err}', report
        report['seconds'] = round(time.time() - started, 2)
        return True, (f'poured {report["robot_poured_g"]:.1f} g (human '
                      f'{report["human_poured_g"]:.1f} g), spilled {report["robot_spilled_g"]:.1f}'
                      f' g; executed within the limits: {report["executed_within_limits"]}'), report

    def _back_after_stop(self, q_start: Array, params: PourParameters) -> str:
        """After the page's Stop: the arm braked; the checked transport back to the start."""
        try:
            q_now = self.arm.wait_at_rest()
            if np.abs(q_now - q_start).max() < 1e-4:
                return 'stopped before the arm moved'
            back = self.pourer.return_path(q_now, q_start, params)
            result = self.arm.execute(back.joint_trajectory())
        except (PlanningError, TrajectoryRefused, ExecutionError) as err:
            return f'stopped (the arm braked); no way back to the start: {err}'
        if not result.succeeded:
            return (f'stopped (the arm braked); going back the arm reported '
                    f'{result.state_name}: {result.error_string}')
        return 'stopped: the arm braked within its limits and went back to where it started'

    def evaluate(self, motion: Motion, plan: Plan, t, q, qd) -> dict:
        world2base = self.lookup(self.cell.world_frame, self.cell.base_frame)
        return report_pour(motion, plan, t, q, qd, self.cell.limits, self.kin, world2base,
                           self.pourer.base2glass, self.pourer.tool2mouth, self.cell.tool_frame,
                           self.cell.bottle, self.cell.glass).to_json()

    def show(self, plan: Plan) -> None:
        """The human pour segment (blue) and the planned robot mouth (red), in the base frame."""
        base = self.cell.base_frame
        human = Motion.from_arrays(plan.human_time, plan.human_mouth,
                                   np.tile([0, 0, 0, 1.0], (len(plan.human_time), 1)), base)
        robot_q = plan.trajectory.q
        tool = self.kin.fk(robot_q, self.cell.tool_frame)
        robot_mouth = (tool @ self.pourer.tool2mouth)[:, :3, 3]
        robot = Motion.from_arrays(plan.trajectory.t, robot_mouth,
                                   np.tile([0, 0, 0, 1.0], (len(robot_q), 1)), base)
        array = MarkerArray(markers=[delete_all(base)])
        array.markers.append(line_strip(human, np.tile(colormaps.BLUE, (len(human), 1)), 0,
                                        'human', 0.004))
        array.markers.append(line_strip(robot, np.tile(colormaps.RED, (len(robot), 1)), 1,
                                        'robot', 0.003))
        self.marker_pub.publish(array)


def finite_or_null(value):
    """``value`` with every float that is not finite replaced by None (JSON null)."""
    if isinstance(value, dict):
        return {k: finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_null(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
