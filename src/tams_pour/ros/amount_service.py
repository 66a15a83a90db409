"""``/pourAmount`` (``tams_pour/PourAmount`` action): pour a requested amount, closed loop.

Runs on the pour service's machinery (:class:`~tams_pour.ros.pour_service.PourService`: the
planner, the arm client with its limit check, tf, the grasp check, the result topic) and its
lock, so that never two pours run at once: a goal that arrives while any pour runs (an action
goal or a ``/pour`` service call) is **rejected** with the reason in its result (not queued).

Phases (feedback ``phase``): ``choose`` (the bottle weighed at rest on the wrist sensor, the
tare of the glass scale, the goal checked, the motions ranked and adapted), ``plan``,
``approach``, ``pour`` (the loop of :mod:`tams_pour.core.pour_loop` every
``control.cycle`` s on the newest scale reading; feedback ``poured`` and ``predicted``),
``return``. The cut replaces the running FollowJointTrajectory goal from the arm's state at
its start.

Cancel: in ``choose`` or ``plan`` the arm never moves; in ``approach`` the arm brakes within
the limits and goes back to where it started along a checked transport; in ``pour`` the cut
brings the bottle upright and returns; in ``return`` the return finishes. The result says
``canceled in <phase>``; its ``poured`` is what the scale got.
"""
from __future__ import annotations

import collections
import gc
import math
import os
import threading
import time
import traceback
from dataclasses import dataclass

import actionlib
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64

from tams_pour.msg import PourAmountAction, PourAmountFeedback, PourAmountResult

from ..core.amount_pour import (
    WEIGH_TIME,
    AmountRequest,
    check_request,
    fill_from_wrench,
    prepare_pour,
)
from ..core.errors import PlanningError, RequestRefused
from ..core.evaluation import executed_limits, mouth_path
from ..core.files import atomic_path
from ..core.geometry import Array, pose_tilt
from ..core.liquid import BottleModel, GlassGeometry
from ..core.motion import Motion
from ..core.pour_control import PourController
from ..core.pour_loop import PourLoop, upright_cut
from ..core.sensors import settled
from ..core.timing import PlanningTimeError
from .arm_client import ExecutionError, TrajectoryRefused
from .conversions import msg_from_joint_trajectory
from .pour_service import PourService
from .server_config import ServerConfig

__all__ = ['AmountService']

START_DELAY = 0.6               # s from sending the whole trajectory to its start
MIN_AHEAD = 0.12                # s: a cut is sent only this long before its start, or not
#                                 (the driver checks it before it takes it over, and a cut
#                                 that arrives after its start would jump)
SETTLE = 1.0                    # s after the pour before the scale is read (then settled)
SETTLE_TIMEOUT = 8.0            # s to wait for the scale to be at rest


class Canceled(Exception):
    """The goal was cancelled before the arm moved."""


@dataclass
class _Outcome:
    success: bool
    reason: str
    canceled: bool = False
    poured: float = 0.0          # kg
    spilled: float = 0.0
    motion: int = -1
    fill: float = 0.0
    predicted: float = math.nan


class _Buffer:
    """The newest stamped readings of a topic (thread-safe)."""

    def __init__(self, size: int) -> None:
        self._rows: collections.deque = collections.deque(maxlen=size)
        self._lock = threading.Lock()

    def add(self, stamp: float, value) -> None:
        with self._lock:
            self._rows.append((stamp, value))

    def since(self, t: float) -> list:
        return [v for _, v in self.stamped_since(t)]

    def stamped_since(self, t: float) -> list:
        """(stamp s, value) of the readings received at ``t`` or later."""
        with self._lock:
            return [(s, v) for s, v in self._rows if s >= t]


class AmountService:
    def __init__(self, pour: PourService, motions: list[Motion], config: ServerConfig) -> None:
        self.pour = pour
        self.cell = pour.cell
        self.motions = motions
        self.config = config
        self._scale = _Buffer(200)
        self._wrench = _Buffer(400)
        self._scale_sub = rospy.Subscriber(config.scale_topic, Float64, self._on_scale,
                                           queue_size=20)
        self._wrench_sub = rospy.Subscriber(config.wrench_topic, WrenchStamped,
                                            self._on_wrench, queue_size=50)
        self._active: actionlib.ServerGoalHandle | None = None
        self._cancel = threading.Event()
        self._phase = ''
        pour.amount = self                  # /pourHumanly pours through this machinery
        self.server = actionlib.ActionServer('/pourAmount', PourAmountAction, self.on_goal,
                                             self.on_cancel, auto_start=False)
        self.server.start()

    def set_config(self, config: ServerConfig) -> None:
        self.config = config

    # -- sensors --------------------------------------------------------------------------------

    def _on_scale(self, msg: Float64) -> None:
        self._scale.add(rospy.get_time(), float(msg.data))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        self._wrench.add(rospy.get_time(), (f.x, f.y, f.z))

    def _readings(self, buffer: _Buffer, duration: float, least: int, what: str) -> list:
        """``least`` readings or more of the last ``duration`` s (waiting for them)."""
        start = rospy.get_time()
        deadline = start + duration + 3.0
        while True:
            rows = buffer.since(start)
            if len(rows) >= least and rospy.get_time() >= start + duration:
                return rows
            if rospy.get_time() > deadline or rospy.is_shutdown():
                raise RequestRefused(f'no {what}: {len(rows)} readings in '
                                     f'{rospy.get_time() - start:.1f} s')
            rospy.sleep(0.02)

    def weigh_bottle(self) -> float:
        """The liquid in the held bottle (kg): the wrist sensor at rest less the empty bottle."""
        forces = np.array(self._readings(self._wrench, WEIGH_TIME, 10,
                                         f'wrist sensor readings on {self.config.wrench_topic}'))
        return fill_from_wrench(forces, self.config.control.empty_mass(self.cell.bottle))

    def read_scale(self) -> float:
        """The glass scale at rest (kg): the mean of its readings over 0.5 s once they are
        :func:`~tams_pour.core.sensors.settled`."""
        deadline = rospy.get_time() + SETTLE_TIMEOUT
        while True:
            rows = self._readings(self._scale, 0.5, 3,
                                  f'glass scale readings on {self.config.scale_topic}')
            if settled(rows):
                return float(np.mean(rows))
            if rospy.get_time() > deadline:
                spread = max(rows) - min(rows)
                raise RequestRefused(f'the glass scale on {self.config.scale_topic} does not '
                                     f'settle: its readings vary by {spread * 1000:.1f} g '
                                     f'over 0.5 s after {SETTLE_TIMEOUT:.0f} s')

    # -- the action -----------------------------------------------------------------------------

    def on_goal(self, gh: actionlib.ServerGoalHandle) -> None:
        if not self.pour.lock.acquire(blocking=False):
            reason = 'refused: another pour is running (goals are not queued)'
            gh.set_rejected(PourAmountResult(success=False, reason=reason, motion_id=-1,
                                             predicted=math.nan), reason)
            self.pour.publish('/pourAmount', False, reason)
            return
        self._active = gh
        self._cancel.clear()
        gh.set_accepted()
        threading.Thread(target=self._run, args=(gh,), daemon=True).start()

    def on_cancel(self, gh: actionlib.ServerGoalHandle) -> None:
        if self._active is not None and gh.get_goal_id().id == self._active.get_goal_id().id:
            self._cancel.set()

    def serve(self, goal, table2glass: Array, name: str) -> _Outcome:
        """A pour of ``goal`` (a PourAmount goal's fields) into the glass at ``table2glass``
        (4, 4), for a service (``/pourHumanly``): the same choice, adaptation, fallback to the
        next motion, planning and loop as the action, synchronously, without feedback or
        cancel. Refused while any pour runs."""
        if not self.pour.lock.acquire(blocking=False):
            return _Outcome(False, 'refused: another pour is running')
        self._cancel.clear()
        try:
            return self._pour(None, goal, table2glass)
        except Exception as err:   # a bug: the caller still gets an answer, the log the trace
            rospy.logerr('%s: internal error:\n%s', name, traceback.format_exc())
            self.pour.arm.cancel_all()
            return _Outcome(False, f'internal error: {err!r}')
        finally:
            self.pour.lock.release()

    def _run(self, gh: actionlib.ServerGoalHandle) -> None:
        try:
            outcome = self._pour(gh, gh.get_goal())
        except Canceled:
            outcome = _Outcome(False, f'canceled in {self._phase} (the arm did not move)', True)
        except Exception as err:   # a bug: the caller still gets an answer, the log the trace
            rospy.logerr('/pourAmount: internal error:\n%s', traceback.format_exc())
            self.pour.arm.cancel_all()
            outcome = _Outcome(False, f'internal error: {err!r}')
        finally:
            self._active = None
            self.pour.lock.release()
        result = PourAmountResult(success=outcome.success, poured=outcome.poured * 1000,
                                  spilled=outcome.spilled * 1000, reason=outcome.reason,
                                  motion_id=outcome.motion, fill=outcome.fill * 1000,
                                  predicted=outcome.predicted * 1000)
        self.pour.publish('/pourAmount', outcome.success, outcome.reason,
                          {'poured_g': round(result.poured, 1),
                           'spilled_g': round(result.spilled, 1), 'motion': outcome.motion,
                           'fill_g': round(result.fill, 1),
                           'predicted_g': round(result.predicted, 1)})
        (rospy.loginfo if outcome.success else rospy.logwarn)('/pourAmount: %s', outcome.reason)
        if outcome.canceled:
            gh.set_canceled(result, outcome.reason)
        elif outcome.success:
            gh.set_succeeded(result, outcome.reason)
        else:
            gh.set_aborted(result, outcome.reason)

    def _feedback(self, gh, phase: str, poured: float = 0.0, predicted: float = 0.0) -> None:
        self._phase = phase
        if gh is not None:
            gh.publish_feedback(PourAmountFeedback(phase=phase, poured=poured * 1000,
                                                   predicted=predicted * 1000))

    def _check_cancel(self) -> None:
        if self._cancel.is_set():
            raise Canceled()

    def _pour(self, gh, goal, table2glass: Array | None = None) -> _Outcome:
        """One pour; ``gh`` the action's goal handle (None: a service's), ``table2glass`` the
        glass (None: the goal's frame on tf)."""
        pour, cell = self.pour, self.cell
        self._feedback(gh, 'choose')
        request = AmountRequest(goal.amount / 1000 if math.isfinite(goal.amount) else goal.amount,
                                goal.type, goal.motion_id, goal.open_loop)
        try:
            pour.arm.wait(5.0)
            q_home = pour.arm.wait_at_rest()     # the state the trajectory starts from, settled
            if table2glass is None:
                frame = goal.glass_frame or cell.frame('glass')
                table2glass = pour.table2glass(pour.lookup(cell.frame('table'), frame),
                                               f'glass frame {frame!r} on tf')
            base2glass = pour.pourer.base2table @ table2glass
            pour.check_bottle_held()
            fill = self.weigh_bottle()
            tare = self.read_scale()
            in_glass = max(tare - cell.glass.empty_mass, 0.0)
            model = BottleModel(cell.bottle, spout=request.kind == 'spout',
                                liquid=self.config.control.liquid)
            room = cell.glass.capacity * model.liquid.density - in_glass
            check_request(request, fill, room, {m.meta.id: m for m in self.motions})
        except (RequestRefused, ExecutionError, tf2_ros.TransformException) as err:
            return _Outcome(False, f'refused: {err}')
        self._check_cancel()
        self._feedback(gh, 'plan')
        pour.pourer.set_glass(base2glass)
        glass_frame = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
        try:
            prepared = prepare_pour(pour.pourer, self.motions, request, fill, q_home,
                                    self.config.planner, model, glass_frame,
                                    progress=lambda text: rospy.loginfo('/pourAmount: %s', text),
                                    control=self.config.control)
        except (RequestRefused, PlanningError, PlanningTimeError, ValueError) as err:
            return _Outcome(False, f'no plan: {err}', fill=fill)
        self._check_cancel()
        plan = prepared.plan
        motion_id = prepared.adaptation.motion.meta.id
        rospy.loginfo('/pourAmount: %.0f g (%s) from %.0f g: motion %d, tilt %+.1f deg, flow '
                      'x%.2f, expected %.0f g open loop; planned in %.2f s', request.amount * 1000,
                      request.kind, fill * 1000, motion_id,
                      math.degrees(prepared.adaptation.tilt_shift), prepared.adaptation.stretch,
                      prepared.adaptation.expected * 1000, plan.planning_time)
        pour.show(plan)
        pour.plan_pub.publish(msg_from_joint_trajectory(cell.joint_names,
                                                        plan.trajectory.joint_trajectory()))
        world2base = pour.lookup(cell.world_frame, cell.base_frame)
        world2glass = world2base @ base2glass

        def world2mouth(q: Array) -> Array:
            return mouth_path(pour.kin, np.atleast_2d(q), world2base, pour.pourer.tool2mouth,
                              cell.tool_frame)
        controller = PourController(cell.bottle, GlassGeometry.of(world2glass, cell.glass),
                                    self.config.control, fill, request.amount,
                                    request.kind == 'spout')
        controller.set_tare(tare)
        limits = prepared.params.limits(cell.limits)
        loop = PourLoop.for_plan(plan, controller, world2mouth, limits,
                                 lambda q: pour.pourer.collision.first_collisions([q])[0] < 0)
        outcome = _Outcome(False, '', motion=motion_id, fill=fill)
        pour.arm.start_recording()
        fed: list[tuple[float, float]] = []        # (s after t0, kg) the readings the loop got
        t0 = rospy.get_time() + START_DELAY
        # no collector pause between a cut's check and its send (a pause of 270 ms there, the
        # collector's most likely, let a cut reach the arm after its start): the heap is
        # frozen at start-up, and the cycle's garbage waits until the arm is back
        gc.disable()
        try:
            whole = plan.trajectory.joint_trajectory()
            pour.arm.check(whole)                # first: the start must not pass meanwhile
            t0 = rospy.get_time() + START_DELAY
            pour.arm.send(whole, t0, checked=True)
            canceled_in = self._execute(gh, loop, plan, t0, q_home, prepared.params,
                                        request.open_loop, fed)
        except (TrajectoryRefused, ExecutionError, PlanningError) as err:
            gc.enable()
            pour.arm.cancel_all()               # whatever runs: brake within the limits
            q_now = pour.arm.wait_at_rest()
            pour.arm.stop_recording()
            outcome.reason = f'not executed: {err}'
            upright = self._upright(loop, q_now, rospy.get_time() - t0, world2mouth)
            if upright:
                outcome.reason += f'; {upright}'
            rospy.sleep(SETTLE)
            try:                                # what did land reaches the caller too
                outcome.poured = self.read_scale() - tare
            except RequestRefused as weigh_error:
                outcome.reason += f'; not weighed: {weigh_error}'
            return outcome
        finally:
            gc.enable()
        t, q, qd = pour.arm.stop_recording()
        rospy.sleep(SETTLE)
        try:
            outcome.poured = self.read_scale() - tare
        except RequestRefused as err:
            outcome.reason = f'poured, but not weighed: {err}'
            self._record(request, fill, tare, loop, fed, np.asarray(t) - t0, q, outcome)
            return outcome
        try:
            outcome.spilled = max((fill - self.weigh_bottle()) - outcome.poured, 0.0)
        except RequestRefused:
            outcome.spilled = math.nan
        cut = loop.cut
        outcome.predicted = cut.prediction.final if cut and cut.prediction else math.nan
        within = len(t) >= 3 and executed_limits(t, q, qd, cell.limits).within
        error = outcome.poured - request.amount
        text = (f'poured {outcome.poured * 1000:.1f} g of {request.amount * 1000:.1f} g '
                f'({error * 1000:+.1f} g), motion {motion_id}, executed within the limits: '
                f'{within}')
        if canceled_in:
            outcome.canceled, outcome.reason = True, f'canceled in {canceled_in}; {text}'
        elif not within:
            outcome.reason = f'a limit was exceeded on the executed joint states; {text}'
        elif cut is None and not request.open_loop:
            outcome.reason = f'short: the motion ended before the target was reached; {text}'
        else:
            outcome.success, outcome.reason = True, text
        self._record(request, fill, tare, loop, fed, np.asarray(t) - t0, q, outcome)
        return outcome

    def _execute(self, gh, loop: PourLoop, plan, t0: float, q_home: Array, params,
                 open_loop: bool, fed: list) -> str:
        """Run the sent trajectory with the loop until the arm is back; returns the phase a
        cancel came in ('' without one). The scale readings the loop gets go to ``fed``."""
        pour = self.pour
        pour_start, pour_end = loop.pour_window
        period = loop.controller.p.cycle
        canceled_in = ''
        aside = False                 # the last goal was a refused cut: the one before runs
        last_reading = last_feedback = rospy.get_time()
        while not rospy.is_shutdown():
            now = rospy.get_time()
            t = now - t0
            end = loop.spline.end
            phase = ('approach' if t < pour_start else
                     'pour' if loop.cut is None and t < pour_end else 'return')
            if self._cancel.is_set() and not canceled_in:
                canceled_in = phase
                if phase == 'approach':
                    self._feedback(gh, phase)
                    self._back_home(q_home, params)
                    return canceled_in
                if phase == 'pour':
                    cut = loop.cancel(t)
                    if cut is not None:
                        if self._send_cut(loop, cut, t0):
                            aside = False
                        else:
                            canceled_in = ''        # too late for this one: again next cycle
            readings = self._scale.stamped_since(last_reading)
            if readings:                          # each reading once, by its own stamp
                last_reading = readings[-1][0] + 1e-6
            if not open_loop:
                stamp, reading = readings[-1] if readings else (t0, None)
                if reading is not None:
                    fed.append((stamp - t0, reading))
                cut = loop.cycle(t, reading, stamp - t0)
                if cut is not None and self._send_cut(loop, cut, t0):
                    aside = False
            history = loop.controller.history
            latest = history[-1] if history else None
            if phase != self._phase or now - last_feedback >= 0.1:
                last_feedback = now
                self._feedback(gh, phase, loop.controller.observer.landed,
                               latest.final if latest else 0.0)
            refusal = pour.arm.refusal()
            if refusal and loop.cut is not None and pour.arm.rejected():
                # a cut that reached the arm after its start (this process stalled between
                # the check and the send): the driver refused it whole, so the motion before
                # it runs on; decide again (a refused cancel is sent again)
                withdrawn = loop.withdraw()
                pour.arm.set_aside()
                rospy.logwarn('/pourAmount: the arm %s, for the cut at %.3f s; the motion '
                              'before it goes on, deciding again', refusal, withdrawn.start)
                aside, refusal = True, ''
                if withdrawn.prediction is None:
                    canceled_in = ''
            if refusal:
                raise ExecutionError(f'the arm {refusal}')
            if t > end + 0.2:
                break
            rospy.sleep(max(period - (rospy.get_time() - now), 0.001))
        if aside:                     # the goal before the refused cut ran to its end
            pour.arm.wait_at_rest()
            return canceled_in
        result = pour.arm.wait_result(0.0, 5.0)
        if not result.succeeded:
            raise ExecutionError(f'the arm reported {result.state_name} ({result.error_code}): '
                                 f'{result.error_string}')
        return canceled_in

    def _record(self, request: AmountRequest, fill: float, tare: float, loop: PourLoop,
                fed: list, t: Array, q: Array, outcome: _Outcome) -> None:
        """Write the pour's record to ``~pour_records`` (if set): what a pour that missed
        needs for its analysis. Times in s of the sent trajectory, masses kg, q rad."""
        folder = self.config.pour_records
        if not folder:
            return
        h = loop.controller.history
        cut = loop.cut
        name = (f'pour_{time.strftime("%Y%m%d_%H%M%S")}_{request.amount * 1000:.0f}g_'
                f'{request.kind}.npz')
        try:
            os.makedirs(folder, exist_ok=True)
            with atomic_path(os.path.join(folder, name)) as tmp, open(tmp, 'wb') as f:
                np.savez(f, amount=request.amount, kind=request.kind, fill=fill, tare=tare,
                         poured=outcome.poured, reason=outcome.reason,
                         cut_start=cut.start if cut else math.nan,
                         readings=np.array(fed, dtype=float).reshape(-1, 2),
                         cycles=np.array([(p.time, p.landed, p.in_flight, p.to_come,
                                           p.final, p.k) for p in h],
                                         dtype=float).reshape(-1, 6),
                         cycle_columns='time landed in_flight to_come final k',
                         t=np.asarray(t, dtype=float), q=np.asarray(q, dtype=float),
                         pour_window=np.array(loop.pour_window, dtype=float))
        except OSError as err:
            rospy.logwarn('/pourAmount: the pour record %s was not written: %s',
                          os.path.join(folder, name), err)

    def _send_cut(self, loop: PourLoop, cut, t0: float) -> bool:
        """Send the cut if it can still reach the arm before its start (and commit it);
        False: too late, the running goal goes on."""
        traj = cut.trajectory
        joint_trajectory = traj.joint_trajectory()
        self.pour.arm.check(joint_trajectory, start_state=(traj.q[0], traj.qd[0], traj.qdd[0]))
        ahead = t0 + cut.start - rospy.get_time()
        if ahead < MIN_AHEAD:
            rospy.logwarn('/pourAmount: a cut for %.3f s was ready %.3f s before its start, too '
                          'late to send; deciding again', cut.start, ahead)
            return False
        self.pour.arm.send(joint_trajectory, t0 + cut.start, checked=True)
        loop.commit(cut)
        p = cut.prediction
        # the cycles before, for a cut that overshoots (a late cycle, or k moving)
        before = '' if p is None else '; '.join(
            f'{h.final * 1000:.1f} g k {h.k:.2f} at {(h.time - p.time) * 1000:+.0f} ms'
            for h in loop.controller.history[-4:-1])
        rospy.loginfo('/pourAmount: cut sent for %.3f s, %.3f s ahead of its start%s',
                      cut.start, ahead, '' if p is None else
                      f' (predicted {p.final * 1000:.1f} g: landed {p.landed * 1000:.1f}, in '
                      f'flight {p.in_flight * 1000:.1f}, to come {p.to_come * 1000:.1f}, '
                      f'k {p.k:.2f}, {p.reach * 1000:.0f} ms on; before: {before})')
        return True

    def _upright(self, loop: PourLoop, q_now: Array, t: float, world2mouth) -> str:
        """After a failed execution, the arm braked to ``q_now`` (6,) at ``t`` s of the sent
        trajectory: bring a tilted bottle upright the way a cut does, from rest (a bottle
        left tilted goes on pouring). Returns what happened ('' when it was upright)."""
        tilt = math.degrees(float(pose_tilt(world2mouth(q_now)[0])))
        if tilt < math.degrees(loop.controller.onset()) - 10.0:
            return ''
        still = np.zeros(6)
        way = upright_cut((q_now, still, still), loop.via_state(t, forward=False),
                          loop.retreat.q[0], loop.retreat, loop.limits)
        try:
            result = self.pour.arm.execute(way.joint_trajectory())
        except (TrajectoryRefused, ExecutionError) as err:
            text = f'the bottle stopped {tilt:.0f} deg tilted and could not be brought upright'
            rospy.logerr('/pourAmount: %s: %s', text, err)
            return f'{text}: {err}'
        if not result.succeeded:
            return (f'the bottle stopped {tilt:.0f} deg tilted; bringing it upright the arm '
                    f'reported {result.state_name}: {result.error_string}')
        return f'the bottle stopped {tilt:.0f} deg tilted and was brought upright'

    def _back_home(self, q_home: Array, params) -> None:
        """A cancelled approach: brake, then the transport back to ``q_home``."""
        arm = self.pour.arm
        arm.cancel()
        q_now = arm.wait_at_rest()
        if np.abs(q_now - q_home).max() < 1e-4:
            return                               # cancelled before it moved
        back = self.pour.pourer.return_path(q_now, q_home, params)
        result = arm.execute(back.joint_trajectory())
        if not result.succeeded:
            raise ExecutionError(f'the way back: the arm reported {result.state_name}: '
                                 f'{result.error_string}')
