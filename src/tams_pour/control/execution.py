"""The execution of one planned amount pour (the sequence's steps 5 and 6,
:mod:`.sequence`): the control loop, the leases and the cut, the watchdogs' faults (their
state in :class:`~tams_pour.control.guard.PourGuard`), the way upright at once on a fault or
a cancel, the early report, a dead driver's return, then measuring and classifying."""
from __future__ import annotations

import math

import numpy as np

from ..errors import TrajectoryRefused
from ..geometry.transforms import Array, pose_tilt
from .amount import (
    SENSOR_NAMES,
    UPRIGHT_MARGIN,
    AmountOutcome,
    Host,
    classify,
)
from .devices import GoalReport
from .ending import (
    back_home,
    measure,
    upright_from_where_it_stands,
    wait_for_the_driver,
    wait_until_at_rest,
)
from .evaluation import executed_limits
from .feed import SensorFeed
from .guard import SENSORS, PourGuard, turn_of_gravity
from .loop import Cut, Lease, Loop
from .preparation import AmountRequest
from .watchdog import Fault
from .wrist_weight import RestWeighing

__all__ = ['Execution']


class Execution:
    """The execution of one planned pour (module docstring)."""

    def __init__(self, seq: Host, request: AmountRequest, loop: Loop,
                 q_home: Array, prepared, tare: float, tolerance: float,
                 rest: RestWeighing, scale_period: float, joint_period: float) -> None:
        self.seq, self.request, self.loop = seq, request, loop
        self.q_home, self.prepared = q_home, prepared
        self.fill, self.tare, self.tolerance = rest.fill, tare, tolerance
        self.arm, self.clock, self.config = seq.arm, seq.clock, seq.config
        self.horizon = seq.config.horizon_for(seq.control)
        self.motion_id = prepared.adaptation.motion.meta.id
        turn = turn_of_gravity(seq.pourer, seq.world2base, q_home)
        c = seq.control
        self.by_wrist = request.sensor == 'wrist'
        self.guard = PourGuard(seq.config.watch, seq.topics, (scale_period, rest.period,
                               joint_period), tare, c.scale_lag, c.k_min,
                               seq.cell.joint_names, lambda stamp: turn(self.loop.joints_at(
                                   stamp - self.t0)), c.lag_spread,
                               [s for s in SENSORS if not (self.by_wrist and s == 'scale')])
        self.executed: list = []           # (t, q, qd) of the recorded joint states
        self.feed = SensorFeed(seq, self.guard, self.by_wrist, scale_period, tare, rest,
                               q_home, self.executed)
        self.t0 = math.nan
        self.fault: Fault | None = None
        self.faults: list[Fault] = []
        self.canceled_in = ''
        self.stop_time = math.nan          # clock s of the fault or cancel
        self.stopping = False              # the bottle is on its way upright for it
        self.upright_at = math.nan
        self.landed_at_stop = math.nan
        self.stop_minimum = math.nan
        self._sent: tuple[str, Cut | Lease, float] | None = None  # kind, goal, start (clock s)
        self._handled: object = None
        self._pending_since = math.nan     # clock s: goals sent since then are all pending
        self.failed_inputs: set[str] = set()
        self.refusals = 0
        self.stopped_in = ''               # the phase the stop came in
        self.reweighed = False             # the controller has the fill of the approach's fit

    # -- sending ----------------------------------------------------------------------------

    def _send(self, kind: str, goal: Cut | Lease, start_state) -> bool:
        """Check and send ``goal`` to start at its time (s of the plan); False if it could not
        reach the arm before its start (not sent)."""
        trajectory = goal.trajectory.joint_trajectory()
        self.arm.check(trajectory, start_state)
        now = self.clock.now()
        offset, ahead = self.loop.stamp(goal.start, now - self.t0, self.arm.transit)
        start = self.t0 + offset
        if ahead < self.config.send_ahead * 0.5:
            self.seq._progress(f'a {kind} for {goal.start:.3f} s was ready {ahead:.3f} s before '
                               f'its start, too late to send; deciding again')
            return False
        self.arm.send(trajectory, start, now)
        self._sent = (kind, goal, now + ahead if math.isfinite(ahead) else math.inf)
        if isinstance(goal, Lease):
            self.loop.commit_lease(goal)
        else:
            self.loop.commit(goal)
            p = goal.prediction
            self.seq._progress(
                f'{kind} sent for {goal.start:.3f} s, {ahead:.3f} s ahead of its start' +
                ('' if p is None else
                 f' (predicted {p.final * 1000:.1f} g: landed {p.landed * 1000:.1f}, in flight '
                 f'{p.in_flight * 1000:.1f}, to come {p.to_come * 1000:.1f}, k {p.k:.2f}; '
                 f'the lease held to {self.loop._before[-1][1]:.3f} s)'))
        return True

    # -- the loop ---------------------------------------------------------------------------

    def execute(self) -> AmountOutcome:
        seq, loop, arm = self.seq, self.loop, self.arm
        loop.clock.set(0.0, arm.speed_scaling())
        first = loop.lease(0.0, loop.clock.span(self.horizon))
        try:
            arm.check(first.trajectory.joint_trajectory(), (self.q_home, *np.zeros((2, 6))))
        except TrajectoryRefused as err:
            return AmountOutcome(False, f'not executed: {err}', motion=self.motion_id,
                                 fill=self.fill, tolerance=self.tolerance)
        # the plan starts start_delay ahead on the arm's trajectory time (its stamp), which
        # at a speed factor f is start_delay / f of the clock
        sent = self.clock.now()
        self.t0 = sent + loop.clock.seconds(self.config.start_delay)
        arm.recorded()                                  # the executed motion from here
        # only readings from now on (the buffers hold older ones: a glass emptied since)
        self.guard.newest['scale'] = self.guard.newest['wrist'] = self.clock.now()
        arm.send(first.trajectory.joint_trajectory(), sent + self.config.start_delay, sent)
        self._sent = ('lease', first, self.t0)
        loop.commit_lease(first)
        last_cycle = self.clock.now()
        last_feedback = -math.inf
        period = seq.control.cycle
        while True:
            now = self.clock.now()
            t = now - self.t0
            loop.clock.set(t, arm.speed_scaling())
            gap, last_cycle = now - last_cycle, now
            phase = self._phase(t)
            stalled = self.guard.cycle(now, gap)
            if stalled and not self.stopping and self.fault is None:
                self._stalled(now, t, gap)
            self._sensors(now, t, feed=not self.request.open_loop and not self.stopping,
                          compare=not stalled)
            if not self.stopping:
                if self.fault is None:
                    self._driver_held(now)
                if self.fault is None and not stalled:
                    self._watch(now, t)
                if self.fault is None and seq.cancelled():
                    self.canceled_in = phase
                    self.fault = Fault('cancel', f'canceled in {phase}', now)
                if self.fault is not None:
                    self._begin_stop(now, t, phase)
            elif not stalled:
                self._watch_quietly(now)
            self._goal_report(now, t)
            if self.stopping and self._driver_gone(now):
                self._name_the_driver(now)
            if self.stopping and self.fault is not None:
                self._early_report(now, t)
            if self.stopping and (self.stopped_in == 'approach' or self._driver_gone(now)
                                  or self._driver_held()):
                return self._finish(now)
            if not self.stopping and self.fault is None:
                self._renew(t)
            if now - last_feedback >= 0.1 or phase != seq.phase:
                last_feedback = now
                history = loop.controller.history
                seq._feedback(phase if not self.stopping else 'stopping',
                              loop.controller.observer.landed, history[-1].final if history
                              else 0.0, self.fault.text if self.fault else '')
            if loop.plan(t) > loop.spline.end + loop.clock.span(0.2):
                return self._finish(now)
            self.clock.sleep(max(period - (self.clock.now() - now), 0.001))

    def _phase(self, t: float) -> str:
        (start, end), p = self.loop.pour_window, self.loop.plan(t)
        if p < start:
            return 'approach'
        return 'pour' if self.loop.cut is None and p < min(end, self.loop.held_until) else \
            'return'

    def _sensors(self, now: float, t: float, feed: bool, compare: bool = True) -> None:
        """Take what arrived (:class:`~tams_pour.control.feed.SensorFeed`): the scale compared
        with the wrist (``compare``: not after a stall of this process, whose backlog arrives
        at once; nor in the approach, where nothing flows and the wrist's noise read 3.6 g as
        leaving) and (``feed``) the controller, whose cycle runs here."""
        loop = self.loop
        compare = (self.fault is None and not self.stopping and compare
                   and self._phase(t) != 'approach')
        faults, reading, taken = self.feed.take(now, self.t0, loop.controller.shadow, compare,
                                                full=self._upright(loop.joints_at(t)))
        for fault in faults:
            self._fault(fault)
        if self.feed.reweighed is not None and not self.reweighed:
            # before the flow: the model's fill from the fit over the approach
            self.reweighed = True
            try:
                loop.controller.reweigh(self.fill + self.feed.reweighed)
            except ValueError as err:
                self.seq._progress(f'the rest weighing is kept as the fill: {err}')
        if feed and self.fault is None:
            cut = loop.cycle(t, reading, taken)
            if cut is not None:
                try:
                    self._send('cut', cut, (cut.trajectory.q[0], cut.trajectory.qd[0],
                                            cut.trajectory.qdd[0]))
                except TrajectoryRefused as err:
                    self._fault(Fault('goals', f'the cut was refused by the limit check: '
                                      f'{err}', now))
        else:
            loop.advance(t, reading, taken)
        self.guard.record(now, loop.controller.shadows, loop.controller.likeliest)

    def _stalled(self, now: float, t: float, gap: float) -> None:
        """This process stalled for ``gap`` s: the inputs' backlog arrives at once (their
        deadlines are judged next cycle), but the held lease may have run out meanwhile, and
        then the arm brought the bottle upright by itself: the held lease ended within the
        stall, or the stall outlasted any lease (one sent just before it, still in this
        process's send buffer, reached the arm only after it: through ROS that read as goals
        arriving late)."""
        loop = self.loop
        p = loop.plan(t)
        ran_out = (p + loop.clock.span(self.config.send_ahead * 0.5) >= loop.held_until
                   or gap > self.horizon + self.config.send_ahead)
        if loop.cut is None and ran_out and p < loop.pour_window[1]:
            self._fault(Fault('server', f'this server stalled for {gap:.2f} s: the arm\'s '
                              f'goal brought the bottle upright by itself (its horizon is '
                              f'{self.horizon:g} s)', now))

    def _watch(self, now: float, t: float) -> None:
        """Every deadline, the frozen scale and the arm's tracking."""
        reading = self.arm.latest()
        fault = self.guard.check(
            now, self.arm.heartbeat(),
            reading if reading is not None and reading.stamp > self.t0 else None,
            lambda stamp: self.loop.joints_at(stamp - self.t0))
        if fault is not None:
            self._fault(fault)

    def _watch_quietly(self, now: float) -> None:
        """While stopping: note further failed inputs (they decide what can be measured)."""
        self.failed_inputs.update(self.guard.failed(now, self.arm.heartbeat()))

    def _fault(self, fault: Fault) -> None:
        self.faults.append(fault)
        self.failed_inputs.add(fault.input)
        if self.fault is None:
            self.fault = fault
            self.seq._progress(f'fault: {fault.text}')

    def _driver_gone(self, now: float) -> bool:
        return self.guard.driver_gone(now, self.arm.heartbeat())

    def _driver_held(self, now: float | None = None) -> bool:
        """The arm may not move (a protective stop...; with ``now``: a fault from then)."""
        reason = self.arm.stopped()
        if reason and now is not None:
            self._fault(Fault('driver', f'the arm stopped: {reason}', now))
        return bool(reason)

    def _begin_stop(self, now: float, t: float, phase: str) -> None:
        """The fault or cancel ends the pour: the way upright at once (module docstring)."""
        loop, arm = self.loop, self.arm
        if math.isnan(self.stop_time):
            self.stop_time, self.stopped_in = now, phase
            self.landed_at_stop = loop.controller.observer.landed
            if phase == 'pour':
                try:
                    self.stop_minimum = loop.fastest_stop(t, self.seq.cell.limits)
                except (ValueError, RuntimeError):
                    self.stop_minimum = math.nan
        self.stopping = True
        if self.fault is not None and self.fault.input == 'driver':
            return                                  # nothing is sent to a dead driver
        if phase == 'approach':
            arm.cancel()
            return
        stop = loop.stop(loop.plan(t) + loop.clock.span(self.config.send_ahead))
        if stop is None:
            return                 # the held goal brings the bottle upright first
        try:
            if not self._send('stop', stop, (stop.trajectory.q[0], stop.trajectory.qd[0],
                                             stop.trajectory.qdd[0])):
                self.stopping = False               # again next cycle, from then
        except TrajectoryRefused as err:
            # never brake a tilted bottle (it would pour on): the held lease's way upright
            # stays the arm's goal
            self.seq._progress(f'the way upright was refused ({err}); the held goal brings '
                               f'the bottle upright')

    def _name_the_driver(self, now: float) -> None:
        """Joint states that stopped, or goals lost, were the driver dying: say so."""
        if self.fault is not None and self.fault.input not in ('driver', 'cancel'):
            gone = self.guard.driver_fault(now, self.arm.heartbeat())
            assert gone is not None
            first = self.fault
            self.fault = Fault('driver', f'{gone.text}; first seen as: {first.text}',
                               first.time)
            self.failed_inputs.add('driver')

    def _goal_report(self, now: float, t: float) -> None:
        """What the driver said of the goal sent last: a refusal withdraws it (the goal before
        runs on), an abort or a loss is a fault, a late acceptance too."""
        if self._sent is None:
            return
        kind, goal, start = self._sent
        report: GoalReport = self.arm.goal()
        if report.state == 'rejected' and self._handled is not goal:
            self._handled = goal
            self.refusals += 1
            self.loop.withdraw()
            self.seq._progress(f'the arm refused the {kind} for {goal.start:.3f} s '
                               f'({report.text}); the goal before it goes on')
            if kind == 'stop':
                self.stopping = False        # again next cycle
                self.fault = self.fault or Fault('goals', report.text, now)
                self._begin_stop(now, t, self._phase(t))
            elif kind == 'cut':
                pass                         # the loop decides again
            return
        driver_ended = report.state == 'canceled' and not self.stopping
        if (report.state in ('aborted', 'lost') or driver_ended) and self._handled is not goal:
            self._handled = goal
            if not (self.stopping and report.state == 'aborted' and self.fault
                    and self.fault.input == 'cancel'):
                self._fault(Fault('driver', f'{self.seq.topics.driver} reported the {kind} '
                                  f'{report.state}: {report.text or "no reason"}', now))
            return
        if report.state != 'pending':
            self._pending_since = math.nan
        elif math.isnan(self._pending_since):
            self._pending_since = report.sent
        if (not self.stopping and now - self._pending_since > self.config.send_ahead
                + self.config.accept_slack and self._handled is not goal):
            # goals sent since then all pending: the first of them has passed its start
            self._handled = goal
            self._fault(Fault('goals', f'the arm\'s goals arrive late: none sent since '
                              f'{now - self._pending_since:.2f} s ago was accepted, the first '
                              f'of them was to start {self.config.send_ahead:.2f} s after it '
                              f'was sent', now))
            return
        if (not self.stopping and math.isfinite(report.accepted)
                and report.accepted > start + self.config.accept_slack
                and self._handled is not goal):
            self._handled = goal
            self._fault(Fault('goals', f'the arm\'s goals arrive late: the {kind} for '
                              f'{goal.start:.2f} s was accepted {report.accepted - start:.2f} '
                              f's after its start ({report.accepted - report.sent:.2f} s '
                              f'after it was sent)', now))

    def _renew(self, t: float) -> None:
        """A new lease once the held one has less than the horizon less a renewal left."""
        loop, config = self.loop, self.config
        if loop.cut is not None or math.isinf(loop.held_until) or loop.clock.paused:
            return                  # paused: the arm stands, the held lease's way upright too
        start = loop.plan(t) + loop.clock.span(config.send_ahead)
        if loop.held_until - start >= loop.clock.span(self.horizon - config.renewal):
            return
        if self.arm.goal().state == 'pending':
            # the lease before is not yet taken: one more in flight could only arrive later
            # and pour longer (the watch names goals that stay pending)
            return
        if start >= loop.held_until:
            return                              # too late: its way upright has begun
        lease = loop.lease(start, loop.clock.span(self.horizon))
        try:
            self._send('lease', lease, loop.commanded(start))
        except TrajectoryRefused as err:
            self._fault(Fault('goals', f'a renewal was refused by the limit check: {err}',
                              self.clock.now()))

    # -- after a fault ----------------------------------------------------------------------

    def _upright(self, q: Array) -> bool:
        tilt = float(pose_tilt(self.seq.mouths(q)[0]))
        return tilt <= self.loop.controller.onset() - UPRIGHT_MARGIN

    def _early_report(self, now: float, t: float) -> None:
        """The fault's outcome as soon as the bottle is upright (or the driver is gone): by
        the joint states, or by the commanded motion when they stopped but the driver lives."""
        if self.seq.reported is not None:
            return
        how = ''
        if math.isnan(self.upright_at):
            reading = self.arm.latest()
            if self._joints_fresh() and reading is not None:
                if self._upright(reading.q):
                    self.upright_at = reading.stamp
            elif (self.arm.heartbeat() > self.guard.newest['joint_states'] + 0.05
                  and self._upright(self.loop.joints_at(t))):
                # the driver spoke after its joint states stopped: it lives and executes the
                # commanded motion (a driver that just died still has a fresh status)
                self.upright_at, how = now, ' (by its commanded motion: no joint states)'
        held = self._driver_held()
        if math.isnan(self.upright_at) and not self._driver_gone(now) and not held:
            return
        poured, by = self._moving_estimate()
        upright = (f'the bottle is upright{how}' if not math.isnan(self.upright_at) else
                   'the bottle may still be tilted (the arm is stopped; it is brought upright '
                   'once the stop is cleared)' if held else
                   'the bottle may still be tilted (the arm driver is gone; it is brought '
                   'upright when the driver returns)')
        assert self.fault is not None
        what = (self.fault.text if self.fault.input == 'cancel' else
                f'fault: {self.fault.text}; the pour was ended')
        sensor = SENSOR_NAMES.get(by, 'no sensor')
        reason = (f'{what}, {upright}; about {poured * 1000:.1f} g poured by {sensor} so far '
                  f'(the arm is on its way back)')
        self.seq._report(self._outcome(False, reason, poured, by, math.nan, final=False))

    def _moving_estimate(self) -> tuple[float, str]:
        measured_by = 'wrist' if self.by_wrist else 'scale'
        if measured_by not in self.failed_inputs:
            c = self.loop.controller
            return c.observer.landed + c.observer.k * c.shadow.in_flight, measured_by
        if 'wrist' not in self.failed_inputs:
            return max(self.guard.cross.outflow, 0.0), 'wrist'
        return math.nan, ''

    def _finish(self, now: float) -> AmountOutcome:
        """The arm back (or gone): measure and classify."""
        seq = self.seq
        if self.stopped_in == 'approach' and not self._driver_gone(now):
            # the arm braked: the transport back to where it started
            back_home(seq, self.executed, self.loop.spline.end, self.q_home,
                      self.prepared.params)
        if self._driver_gone(self.clock.now()) or self._driver_held():
            self._recover_driver()
        else:
            wait_until_at_rest(seq, self.executed, self.loop.spline.end)
        t, q, qd = self._collect()
        within = len(t) >= 3 and executed_limits(t, q, qd, seq.cell.limits).within
        seq._progress('cross-check: none (closed on the wrist, the scale only measures)'
                      if self.by_wrist else f'cross-check: {self.guard.cross.margins()}')
        self.clock.sleep(self.config.settle)
        poured, by, spilled, weigh_notes = measure(seq, self.failed_inputs, self.fill, self.tare)
        cut = self.loop.cut
        prediction = cut.prediction if cut is not None else None
        success, reason = classify(
            poured, by, weigh_notes, self.request.amount, self.tolerance, self.motion_id,
            within, self.fault,
            self.upright_at - self.stop_time if not math.isnan(self.upright_at) else math.nan,
            short=cut is None and not self.request.open_loop)
        return self._outcome(success, reason, poured, by, spilled, within_limits=within,
                             executed=(t, q, qd),
                             predicted=prediction.final if prediction else math.nan,
                             predicted_spill=prediction.spill if prediction else math.nan)

    def _outcome(self, success: bool, reason: str, poured: float, by: str, spilled: float,
                 final: bool = True, **extra) -> AmountOutcome:
        after = (poured - self.landed_at_stop if by == 'scale' and
                 not math.isnan(self.landed_at_stop) else math.nan)
        cut = self.loop.cut
        h = self.loop.controller.history
        return AmountOutcome(
            success, reason, canceled=bool(self.canceled_in),
            fault=self.fault.input if self.fault else '', poured=poured, poured_by=by,
            spilled=spilled, motion=self.motion_id, fill=self.fill,
            model_fill=self.loop.controller.fill, tare=self.tare,
            tolerance=self.tolerance,
            after_stop=after, stop_minimum=self.stop_minimum,
            upright_after=(self.upright_at - self.stop_time if not math.isnan(self.upright_at)
                           else math.nan),
            cut_time=cut.start if cut is not None else math.nan,
            duration=float(self.loop.spline.end), final=final, t0=self.t0,
            pour_window=self.loop.pour_window,
            readings=np.array(self.feed.fed, dtype=float).reshape(-1, 2),
            cycles=np.array([(p.time, p.landed, p.in_flight, p.to_come, p.final, p.k)
                             for p in h], dtype=float).reshape(-1, 6), **extra)

    def _collect(self) -> tuple[Array, Array, Array]:
        """The executed joint states from t0 (times s of the plan)."""
        t, q, qd = self.arm.recorded()
        self.executed.append((t, q, qd))
        ts = np.concatenate([x[0] for x in self.executed]) - self.t0
        qs = np.vstack([x[1] for x in self.executed])
        qds = np.vstack([x[2] for x in self.executed])
        keep = ts >= -self.config.start_delay
        return ts[keep], qs[keep], qds[keep]

    def _recover_driver(self) -> None:
        """The driver died with the arm where it stood: nothing is sent until it is back; then
        the first motion is the way upright from there (module docstring)."""
        seq = self.seq
        self._early_report(self.clock.now(), math.nan)
        waited = self.clock.now()
        seq._feedback('stopping', fault=self.fault.text if self.fault else '')
        if not wait_for_the_driver(seq, lambda: self._driver_gone(self.clock.now()),
                                   lambda: self._driver_held() or not self._joints_fresh(),
                                   waited + self.config.driver_wait):
            return
        stop = (math.inf if math.isnan(self.stop_time) else
                self.loop.plan(self.stop_time - self.t0))
        upright_from_where_it_stands(seq, self.executed, self.loop, stop)

    def _joints_fresh(self) -> bool:
        reading = self.arm.latest()
        return reading is not None and self.clock.now() - reading.stamp < \
            self.guard.watches['joint_states'].deadline
