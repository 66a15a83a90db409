"""``/pourAmount`` (``tams_pour/PourAmount`` action): the core's amount-pour sequence on ROS.

The pour itself, its phases, leases, watchdogs and results are
:class:`~tams_pour.control.sequence.AmountSequence`'s; this module is its adapter: the
protocols of :mod:`tams_pour.control.devices` on the real drivers' interfaces (the
FollowJointTrajectory action and ``/joint_states`` through
:class:`~tams_pour.ros.arm_client.ArmClient`, the glass scale's ``Float64``, the wrist's
``WrenchStamped``, ROS time), the goal handle, feedback, tf for the glass, the grasp check and
the result topic. It runs on the pour service's machinery and lock
(:class:`~tams_pour.ros.pour_service.PourService`), so never two pours run at once: a goal
that arrives while any pour runs (an action goal or a ``/pour`` service call) is **rejected**
with the reason in its result (not queued).

Results: as soon as a fault or a cancel has the bottle upright, the action's result says so
(``final`` false: the arm is still on its way back, and the lock is held until it is back); the
measured outcome follows on ``/tams_pour/pour_result``. Without a fault the one result comes
when the arm is back, measured. Cancel: in ``choose`` or ``plan`` the arm never moves (the
planner stops at its next check); in ``approach`` the arm brakes and goes back; in ``pour`` the
way upright starts at once.
"""
from __future__ import annotations

import collections
import dataclasses
import gc
import math
import os
import threading
import time
import traceback

import actionlib
import numpy as np
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64

from tams_pour.msg import PourAmountAction, PourAmountFeedback, PourAmountResult

from ..arm.trajectory import JointTrajectory
from ..control.amount import AmountOutcome, Feedback
from ..control.controller import ControlParameters
from ..control.devices import GoalReport, JointReading
from ..control.guard import Topics
from ..control.learning import LearnedDatabase, Learning
from ..control.preparation import AmountRequest
from ..control.sequence import AmountSequence
from ..control.top_up import combined, first_aim, remainder, topped_up
from ..errors import ConfigError, ExecutionError, RequestRefused
from ..files import atomic_path
from ..geometry.transforms import Array
from ..motion.motion import Motion
from .arm_client import ArmClient
from .conversions import msg_from_joint_trajectory
from .pour_service import PourService
from .server_config import ServerConfig
from .wrist_zero import WristZeroing

__all__ = ['AmountService']

#: s a pour waits for the last pour's update of the learned values
LEARNING_TIMEOUT = 60.0
_STATES = {GoalStatus.PENDING: 'pending', GoalStatus.ACTIVE: 'active',
           GoalStatus.PREEMPTED: 'canceled', GoalStatus.SUCCEEDED: 'succeeded',
           GoalStatus.ABORTED: 'aborted', GoalStatus.REJECTED: 'rejected',
           GoalStatus.PREEMPTING: 'active', GoalStatus.RECALLING: 'pending',
           GoalStatus.RECALLED: 'canceled', GoalStatus.LOST: 'lost'}


class _Readings:
    """The newest stamped readings of a topic, stamped on arrival (thread-safe)."""

    def __init__(self, size: int) -> None:
        self._rows: collections.deque = collections.deque(maxlen=size)
        self._lock = threading.Lock()

    def add(self, stamp: float, value) -> None:
        with self._lock:
            self._rows.append((stamp, value))

    def readings_after(self, t: float) -> list:
        with self._lock:
            return [(s, v) for s, v in self._rows if s > t]


class RosClock:
    def now(self) -> float:
        return rospy.get_time()

    def sleep(self, seconds: float) -> None:
        rospy.sleep(seconds)


class RosArm:
    """The :class:`~tams_pour.control.devices.Arm` protocol on an
    :class:`~tams_pour.ros.arm_client.ArmClient` (a FollowJointTrajectory driver)."""

    def __init__(self, client: ArmClient) -> None:
        self.client = client
        self._sent = math.nan
        self._accepted = math.nan
        self._count = 0
        client.start_recording()

    def latest(self) -> JointReading | None:
        return self.client.latest()

    def heartbeat(self) -> float:
        return self.client.status_time()

    def check(self, trajectory: JointTrajectory, start_state) -> None:
        self.client.check(trajectory, start_state=start_state)

    def send(self, trajectory: JointTrajectory, start: float, at: float | None = None) -> None:
        self._count += 1
        count = self._count
        self._sent, self._accepted = rospy.get_time(), math.nan

        def accepted() -> None:
            if count == self._count:
                self._accepted = rospy.get_time()
        self.client.send(trajectory, start, checked=True, active_cb=accepted, stamped_at=at)

    def cancel(self) -> None:
        self.client.cancel_all()

    def goal(self) -> GoalReport:
        if self._count == 0:
            return GoalReport('lost')
        simple = self.client.client
        state = _STATES.get(simple.get_state(), 'lost')
        text = ''
        if state in ('rejected', 'aborted', 'lost', 'canceled'):
            result = simple.get_result()
            text = (result.error_string if result is not None and result.error_string
                    else simple.get_goal_status_text())
            stopped = self.client.driver.stopped()     # the driver's goal ends say no why
            text = '; '.join(x for x in (text, stopped) if x)
        return GoalReport(state, text, self._sent, self._accepted)

    def stopped(self) -> str:
        return self.client.driver.stopped()

    def transit(self) -> float:
        # the client moves the stamp by (1 - f) of the time it spent handing the goal over
        # (stamped_at) and stamps the goal id then; the rest, the wire to the driver, is some
        # 0.1-1 ms on the robot PC and no stamp says it (the acceptance's status comes after
        # the driver's own check)
        return 0.0

    def speed_scaling(self) -> float:
        return self.client.driver.speed_scaling()

    def recorded(self) -> tuple[Array, Array, Array]:
        return self.client.stop_recording(go_on=True)

    def close(self) -> None:
        self.client.stop_recording()


class AmountService:
    def __init__(self, pour: PourService, motions: list[Motion], config: ServerConfig) -> None:
        self.pour = pour
        self.motions = motions
        self.config = config
        self.learning = self._learning(config)
        self._learner: threading.Thread | None = None   # the last pour's update, running
        self._scale = _Readings(200)
        self._wrench = _Readings(400)
        self._scale_sub = rospy.Subscriber(config.scale_topic, Float64, self._on_scale,
                                           queue_size=20)
        self._wrench_sub = rospy.Subscriber(config.wrench_topic, WrenchStamped,
                                            self._on_wrench, queue_size=50)
        self._active: actionlib.ServerGoalHandle | None = None
        self._cancel = threading.Event()
        self._running = False              # a sequence runs (the action's or /pourHumanly's)
        self._side_feedback = None          # a serve's pour: its feedback
        pour.amount = self                  # /pourHumanly pours through this machinery
        self.zeroing = WristZeroing(pour, self._wrench, lambda: self.config.ft_accessor)
        self.server = actionlib.ActionServer('/pourAmount', PourAmountAction, self.on_goal,
                                             self.on_cancel, auto_start=False)
        self.server.start()

    @property
    def cell(self):
        """The cell with the bottle in the hand (:meth:`PourService.hold`)."""
        return self.pour.cell

    def set_config(self, config: ServerConfig) -> None:
        self._wait_for_learning()
        self.learning = self._learning(config)
        self.config = config

    def hold(self, control: ControlParameters) -> None:
        """The controller's values for the liquid of the bottle now held (a serve's), and its
        learned entry; the pour service holds the bottle's cell already."""
        self._wait_for_learning()
        config = dataclasses.replace(self.config, control=control)
        self.learning = self._learning(config)
        self.config = config

    def pour_held(self, goal, feedback) -> AmountOutcome:
        """A pour of ``goal`` (a PourAmount goal's fields) for a serve, whose caller holds the
        pour lock: the action's sequence, synchronously, its feedback to ``feedback``
        (:class:`~tams_pour.control.amount.Feedback`), ended by :meth:`cancel`."""
        self._side_feedback = feedback
        try:
            return self._pour(None, goal)
        finally:
            self._side_feedback = None

    def cancel(self, on: bool = True) -> None:
        """End the pour running now (the way upright at once) or the next one at its start;
        ``on`` False: forget such a cancel (a new serve starts)."""
        if on:
            self._cancel.set()
        else:
            self._cancel.clear()

    # -- learning from every pour (tams_pour.control.learning) ----------------------------------

    def _learning(self, config: ServerConfig) -> Learning | None:
        """The learning of ``config.learned`` (None: off); a database that cannot be read
        raises ConfigError naming it."""
        if not config.learned:
            return None
        return Learning(LearnedDatabase(config.learned), self.cell.bottle, self.cell.liquid.name,
                        config.control)

    def _wait_for_learning(self) -> None:
        learner = self._learner
        if learner is not None and learner.is_alive():
            rospy.loginfo('/pourAmount: waiting for the last pour\'s update of the learned '
                          'values')
            learner.join(LEARNING_TIMEOUT)
            if learner.is_alive():
                rospy.logwarn('/pourAmount: the learned values\' update is still running after '
                              '%.0f s; this pour starts from the values before it',
                              LEARNING_TIMEOUT)

    def _control(self) -> ControlParameters:
        """What the controller believes for the next pour: the learned values where learning
        is on (their update from the last pour finished first)."""
        self._wait_for_learning()
        return self.learning.control() if self.learning is not None else self.config.control

    def _learn(self, sequence: AmountSequence, request: AmountRequest,
               outcome: AmountOutcome) -> None:
        """Update the learned values from the pour just ended, in a thread of its own: the
        caller has its result at once, and the next pour waits for the update."""
        learning = self.learning
        if learning is None:
            return

        def update() -> None:
            try:
                rospy.loginfo('/pourAmount: %s', learning.after_pour(sequence, request, outcome))
            except (ConfigError, OSError, ValueError) as err:
                rospy.logwarn('/pourAmount: the learned values were not updated: %s', err)
        self._learner = threading.Thread(target=update, daemon=True)
        self._learner.start()

    # -- sensors --------------------------------------------------------------------------------

    def _on_scale(self, msg: Float64) -> None:
        self._scale.add(rospy.get_time(), float(msg.data))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        self._wrench.add(rospy.get_time(), np.array([f.x, f.y, f.z]))

    # -- the action -----------------------------------------------------------------------------

    def on_goal(self, gh: actionlib.ServerGoalHandle) -> None:
        if not self.pour.lock.acquire(blocking=False):
            reason = 'refused: another pour is running (goals are not queued)'
            gh.set_rejected(PourAmountResult(success=False, reason=reason, motion_id=-1,
                                             predicted=math.nan, final=True), reason)
            self.pour.publish('/pourAmount', False, reason)
            return
        self._active = gh
        self._cancel.clear()
        gh.set_accepted()
        threading.Thread(target=self._run, args=(gh,), daemon=True).start()

    def on_cancel(self, gh: actionlib.ServerGoalHandle) -> None:
        if self._active is not None and gh.get_goal_id().id == self._active.get_goal_id().id:
            self._cancel.set()

    def stop(self) -> bool:
        """Cancel the running pour (the page's Stop); False when none runs."""
        if not self._running:
            return False
        self._cancel.set()
        return True

    def serve(self, goal, table2glass: Array, name: str) -> AmountOutcome:
        """A pour of ``goal`` (a PourAmount goal's fields) into the glass at ``table2glass``
        (4, 4), for a service (``/pourHumanly``): the same sequence as the action,
        synchronously, without feedback or cancel. Refused while any pour runs."""
        if not self.pour.lock.acquire(blocking=False):
            return AmountOutcome(False, 'refused: another pour is running')
        self._cancel.clear()
        try:
            return self._pour(None, goal, table2glass)
        except Exception as err:   # a bug: the caller still gets an answer, the log the trace
            rospy.logerr('%s: internal error:\n%s', name, traceback.format_exc())
            self.pour.arm.cancel_all()
            return AmountOutcome(False, f'internal error: {err!r}')
        finally:
            self.pour.lock.release()

    def _run(self, gh: actionlib.ServerGoalHandle) -> None:
        answered = threading.Event()

        def answer(outcome: AmountOutcome) -> None:
            """The action's result: a fault's as soon as the bottle is upright."""
            if answered.is_set():
                return
            answered.set()
            result = _result(outcome)
            if outcome.canceled:
                gh.set_canceled(result, outcome.reason)
            elif outcome.success:
                gh.set_succeeded(result, outcome.reason)
            else:
                gh.set_aborted(result, outcome.reason)
        try:
            outcome = self._pour(gh, gh.get_goal(), report=answer)
        except Exception as err:   # a bug: the caller still gets an answer, the log the trace
            rospy.logerr('/pourAmount: internal error:\n%s', traceback.format_exc())
            self.pour.arm.cancel_all()
            outcome = AmountOutcome(False, f'internal error: {err!r}')
        finally:
            self._active = None
            self.pour.lock.release()
        self.pour.publish('/pourAmount', outcome.success, outcome.reason, _report(outcome))
        (rospy.loginfo if outcome.success else rospy.logwarn)('/pourAmount: %s', outcome.reason)
        answer(outcome)

    def _pour(self, gh, goal, table2glass: Array | None = None, report=None) -> AmountOutcome:
        """One pour; ``gh`` the action's goal handle (None: a service's), ``table2glass`` the
        glass (None: the goal's frame on tf), ``report`` the early result's callback."""
        pour, cell, config = self.pour, self.cell, self.config
        request = AmountRequest(goal.amount / 1000 if math.isfinite(goal.amount) else goal.amount,
                                goal.type, goal.motion_id, goal.open_loop,
                                goal.sensor or 'scale')
        self._feedback(gh, Feedback('choose'))
        try:
            pour.arm.wait(5.0)
            if table2glass is None:
                frame = goal.glass_frame or cell.frame('glass')
                table2glass = pour.table2glass(pour.lookup(cell.frame('table'), frame),
                                               f'glass frame {frame!r} on tf')
            pour.check_bottle_held()
            world2base = pour.lookup(cell.world_frame, cell.base_frame)
        except (RequestRefused, ExecutionError, tf2_ros.TransformException) as err:
            return AmountOutcome(False, f'refused: {err}')
        try:
            control = self._control()
        except ConfigError as err:                # the learned database's entry is bad
            return AmountOutcome(False, f'refused: {err}')
        tolerance = config.sequence.tolerance_of(request.amount)
        aimed_short = first_aim(request, control) is not request

        def motion(wanted: AmountRequest, believed: ControlParameters,
                   before: list[AmountOutcome] | None) -> AmountOutcome:
            """One motion, learned from. A request's only motion (``before`` None) is
            reported as soon as it is known, unless it fell short and a top-up follows; in a
            top-up (``before``: the motions so far) only a fault or cancel is the request's
            result at once (with the grams of all)."""
            def early(o: AmountOutcome) -> None:
                if report is not None and (o.fault or o.canceled):
                    report(combined(request, (before or []) + [o], tolerance, aimed_short))

            def alone(o: AmountOutcome) -> None:
                if report is not None and (self.learning is None
                                           or remainder(request, [o], tolerance) is None):
                    report(o)
            if before:
                rospy.loginfo('/pourAmount: %.1f g to top up, on the learned values',
                              wanted.amount * 1000)
            sequence, outcome = self._motion(gh, wanted, believed, world2base, table2glass,
                                             alone if before is None else early)
            self._learn(sequence, wanted, outcome)
            return outcome
        if self.learning is None:
            return motion(request, control, None)
        # aimed short where untuned, topped up where a motion fell short: the next motion's
        # values wait for the last one's lesson
        return topped_up(request, control, tolerance, motion, self._control,
                         self._cancel.is_set)

    def _motion(self, gh, request: AmountRequest, control: ControlParameters,
                world2base: Array, table2glass: Array,
                report) -> tuple[AmountSequence, AmountOutcome]:
        """One motion of the sequence toward ``request`` with ``control``'s values."""
        pour, config = self.pour, self.config
        arm = RosArm(pour.arm)
        sequence = AmountSequence(
            pour.pourer, self.motions, arm, self._scale, self._wrench, RosClock(),
            control, config.planner, config.sequence, world2base,
            Topics(config.scale_topic, config.wrench_topic, '/joint_states', config.action_ns),
            cancelled=self._cancel.is_set, feedback=lambda f: self._feedback(gh, f),
            report=report, progress=lambda text: rospy.loginfo('/pourAmount: %s', text),
            planned=self._planned)
        # no collector pause between a goal's check and its send (a pause of 270 ms there,
        # the collector's most likely, let a cut reach the arm after its start): the heap is
        # frozen at start-up, and the cycles' garbage waits until the arm is back
        gc.disable()
        self._running = True
        try:
            outcome = sequence.run(request, pour.pourer.base2table @ table2glass)
        finally:
            self._running = False
            gc.enable()
            arm.close()
        self._record(request, outcome)
        return sequence, outcome

    def _planned(self, plan) -> None:
        """The plan on rviz and on its topic, before the arm moves."""
        self.pour.show(plan)
        self.pour.plan_pub.publish(msg_from_joint_trajectory(
            self.cell.joint_names, plan.trajectory.joint_trajectory()))

    def _feedback(self, gh, feedback: Feedback) -> None:
        if gh is None and self._side_feedback is not None:
            self._side_feedback(feedback)
        # after an early result the goal is done: its way back is not its feedback
        if gh is not None and gh.get_goal_status().status in (GoalStatus.ACTIVE,
                                                               GoalStatus.PREEMPTING):
            gh.publish_feedback(PourAmountFeedback(
                phase=feedback.phase, poured=feedback.poured * 1000,
                predicted=feedback.predicted * 1000, fault=feedback.fault))

    def _record(self, request: AmountRequest, outcome: AmountOutcome) -> None:
        """Write the pour's record to ``~pour_records`` (if set): what a pour that missed
        needs for its analysis. Times in s of the sent trajectory, masses kg, q rad."""
        folder = self.config.pour_records
        if not folder or not outcome.executed:
            return
        t, q, _ = outcome.executed
        name = (f'pour_{time.strftime("%Y%m%d_%H%M%S")}_{request.amount * 1000:.0f}g_'
                f'{request.kind}.npz')
        try:
            os.makedirs(folder, exist_ok=True)
            with atomic_path(os.path.join(folder, name)) as tmp, open(tmp, 'wb') as f:
                np.savez(f, amount=request.amount, kind=request.kind, fill=outcome.fill,
                         tare=outcome.tare, poured=outcome.poured, reason=outcome.reason,
                         fault=outcome.fault, cut_start=outcome.cut_time,
                         readings=outcome.readings, cycles=outcome.cycles,
                         cycle_columns='time landed in_flight to_come final k',
                         t=np.asarray(t, dtype=float), q=np.asarray(q, dtype=float),
                         pour_window=np.array(outcome.pour_window, dtype=float))
        except OSError as err:
            rospy.logwarn('/pourAmount: the pour record %s was not written: %s',
                          os.path.join(folder, name), err)


def _result(outcome: AmountOutcome) -> PourAmountResult:
    return PourAmountResult(
        success=outcome.success, poured=outcome.poured * 1000,
        spilled=outcome.spilled * 1000, reason=outcome.reason, motion_id=outcome.motion,
        fill=outcome.fill * 1000, predicted=outcome.predicted * 1000,
        tolerance=outcome.tolerance * 1000, fault=outcome.fault, poured_by=outcome.poured_by,
        after_stop=outcome.after_stop * 1000, stop_minimum=outcome.stop_minimum * 1000,
        final=outcome.final)


def _report(outcome: AmountOutcome) -> dict:
    """The outcome's numbers for the result topic (g)."""
    def grams(x: float) -> float:
        return round(x * 1000, 1)
    return {'poured_g': grams(outcome.poured), 'spilled_g': grams(outcome.spilled),
            'motion': outcome.motion, 'fill_g': grams(outcome.fill),
            'predicted_g': grams(outcome.predicted), 'tolerance_g': grams(outcome.tolerance),
            'fault': outcome.fault, 'poured_by': outcome.poured_by,
            'after_stop_g': grams(outcome.after_stop),
            'stop_minimum_g': grams(outcome.stop_minimum),
            'upright_after_s': round(outcome.upright_after, 2)}
