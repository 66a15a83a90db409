"""The one amount-pour sequence: weigh, tare, check, prepare, control, execute, classify.

``/pourAmount`` (:mod:`tams_pour.ros.amount_service`) and the in-process cell
(:mod:`tams_pour.sim.cell`) both run :class:`AmountSequence` over the protocols of
:mod:`tams_pour.control.devices`, so every fault is handled by the same code in both, and tested
in process at exact times as well as through ROS.

1. **weigh**: the bottle at rest on the wrist sensor for
   :data:`~tams_pour.control.preparation.WEIGH_TIME` s: the fill, and the sensor's rate;
2. **tare**: the glass scale once it is at rest: the tare, and the scale's rate;
3. **check** the goal against the fill and the glass's room;
4. **prepare**: choose, adapt, plan (:func:`~tams_pour.control.preparation.prepare_pour`), the
   planner stopping at its next check when the caller cancels;
5. **control and execute**: every ``control.cycle`` s the loop
   (:class:`~tams_pour.control.loop.PourLoop`) on the newest scale reading, the watchdogs of
   :mod:`tams_pour.control.watchdog`, and the lease: the goal the arm holds is the plan for the
   next :attr:`SequenceConfig.horizon` s and then the way upright, renewed every
   :attr:`SequenceConfig.renewal` s while every input is healthy. A dead, frozen or
   unreachable server therefore leaves the arm a goal that ends with the bottle upright;
6. **classify**: ``success`` only within :meth:`SequenceConfig.tolerance_of` of the request,
   without a fault, within the limits; ``poured`` by the scale, or by the wrist sensor when the
   scale failed; ``spilled`` 0 within the wrist's noise.

**Faults and cancels.** A missed deadline, a frozen scale, the two weights disagreeing, the arm
off its commanded motion, a goal the driver aborts or loses, or this process stalling past the
lease: the pour ends at once (:meth:`~tams_pour.control.loop.PourLoop.stop`, the cut that
starts as soon as it can reach the arm), the result names the input, what was seen, and what
the other sensor says was poured, as soon as the bottle is upright (``report``), and the arm
finishes its way back. A cancel in the pour does the same; in planning the planner stops at its
next check; in the approach the arm brakes and goes back. A driver that dies leaves the arm
where it stands: nothing more is sent until it returns, and then the first motion is the way
upright from where the arm stands.

Masses kg, times s (the clock's; trajectory times from the sent plan's start ``t0``).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..cell.sensors import settled
from ..errors import Canceled, ExecutionError, PlanningError, RequestRefused, TrajectoryRefused
from ..geometry.transforms import Array, pose_tilt
from ..liquid.model import GRAVITY, BottleModel, GlassGeometry
from ..motion.motion import Motion
from ..planning.parameters import PourParameters
from ..planning.pourer import Pourer, PourPlan
from .controller import ControlParameters, PourController
from .devices import Arm, Clock, GoalReport, Scale, Wrist
from .evaluation import executed_limits, mouth_path
from .loop import Cut, Lease, PourLoop, upright_cut
from .preparation import WEIGH_TIME, AmountRequest, check_request, fill_from_wrench, prepare_pour
from .watchdog import (
    MODEL_TIMING,
    Fault,
    FlowCrossCheck,
    FrozenScale,
    InputWatch,
    TrackingCheck,
    WatchParameters,
    period_of,
)

__all__ = ['SequenceConfig', 'AmountOutcome', 'Feedback', 'AmountSequence', 'Topics']

#: the bottle counts as upright once its mouth is this far below the onset of what it holds
UPRIGHT_MARGIN = math.radians(10.0)
#: s of a default horizon beyond the least (with the send-ahead, the cut then has 0.15 s to
#: spare over a held lease's way upright while the renewals keep their rate)
HORIZON_MARGIN = 0.03


@dataclass(frozen=True)
class SequenceConfig:
    """How the sequence runs a pour (the server's ``~control/*``; module docstring).

    ``horizon`` s of pouring each goal holds before its way upright, renewed every ``renewal``
    s (the horizon must exceed the controller's latency plus a renewal and a cycle, so that the
    controller's own cut always comes before a lease's way upright; None: that least plus
    :data:`HORIZON_MARGIN`, 0.4 s with the shipped 0.25 s latency: the shorter the horizon,
    the less a dead server or a slow network pours on); ``send_ahead`` s from
    sending a goal to its start (a goal that reaches the driver after its start would jump);
    ``tolerance`` kg and ``tolerance_share`` of the request: success within the larger;
    ``accept_slack`` s a goal may reach the driver after its start before the goals count as
    late (a lease that lands a little late drops only points the arm has passed).
    """

    horizon: float | None = None
    renewal: float = 0.1
    send_ahead: float = 0.12
    start_delay: float = 0.6
    settle: float = 1.0
    settle_timeout: float = 8.0
    tolerance: float = 0.002
    tolerance_share: float = 0.03
    accept_slack: float = 0.2             # s a goal may be accepted after its start
    driver_wait: float = 120.0            # s to wait for a driver that died, for the upright
    watch: WatchParameters = field(default_factory=WatchParameters)

    def __post_init__(self) -> None:
        if not (self.renewal > 0 and (self.horizon is None or self.horizon > self.renewal)
                and self.send_ahead > 0
                and self.start_delay > self.send_ahead and self.settle >= 0
                and self.settle_timeout > 0 and self.tolerance > 0
                and 0 <= self.tolerance_share < 1 and self.driver_wait > 0
                and self.accept_slack >= 0):
            raise ValueError(f'sequence parameters out of range: {self}')

    def tolerance_of(self, amount: float) -> float:
        """kg a pour of ``amount`` kg may miss and still succeed."""
        return max(self.tolerance, self.tolerance_share * amount)

    def horizon_for(self, control: ControlParameters) -> float:
        """The horizon (s) with ``control``'s latency and cycle (class docstring)."""
        least = control.latency + self.renewal + control.cycle
        return least + HORIZON_MARGIN if self.horizon is None else self.horizon

    def check_against(self, control: ControlParameters) -> None:
        """Refuse a horizon the controller's cut could come after (ValueError)."""
        least = control.latency + self.renewal + control.cycle
        if self.horizon is not None and self.horizon <= least:
            raise ValueError(f'horizon {self.horizon:g} s: must exceed the latency, a renewal '
                             f'and a cycle ({least:g} s), or the controller\'s cut can come '
                             f'after a lease\'s way upright')


@dataclass(frozen=True)
class Topics:
    """How the inputs are named in the texts of faults (topics through ROS)."""

    scale: str = 'the glass scale'
    wrist: str = 'the wrist sensor'
    joint_states: str = 'the joint states'
    driver: str = 'the arm driver'


@dataclass(frozen=True)
class Feedback:
    """``phase`` choose | plan | approach | pour | return | stopping; kg; the fault's text."""

    phase: str
    poured: float = 0.0
    predicted: float = 0.0
    fault: str = ''


@dataclass(frozen=True)
class AmountOutcome:
    """What a pour did (kg, s). ``fault`` names the failed input (watchdog.INPUTS) or '';
    ``poured_by`` 'scale' or 'wrist'; ``after_stop`` what landed after a cancel or fault and
    ``stop_minimum`` what the fastest stop the arm's limits allow would have let land;
    ``upright_after`` s from the fault or cancel to the bottle upright; ``final`` False for
    the early report of a fault (the arm still on its way back)."""

    success: bool
    reason: str
    canceled: bool = False
    fault: str = ''
    poured: float = 0.0
    poured_by: str = ''
    spilled: float = 0.0
    motion: int = -1
    fill: float = 0.0
    tare: float = math.nan
    predicted: float = math.nan
    predicted_spill: float = math.nan
    tolerance: float = math.nan
    after_stop: float = math.nan
    stop_minimum: float = math.nan
    upright_after: float = math.nan
    cut_time: float = math.nan
    duration: float = 0.0
    within_limits: bool = True
    final: bool = True
    t0: float = math.nan
    pour_window: tuple[float, float] = (math.nan, math.nan)   # s from t0
    executed: tuple = field(default=(), repr=False)       # (t (k,), q, qd (k, 6)) from t0
    readings: Array = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    cycles: Array = field(default_factory=lambda: np.zeros((0, 6)), repr=False)


class _Stopped(Exception):
    """The pour cannot go on (its outcome says why)."""

    def __init__(self, outcome: AmountOutcome) -> None:
        super().__init__(outcome.reason)
        self.outcome = outcome


class AmountSequence:
    """One pour of a requested amount over the cell's protocols (module docstring).

    Parameters
    ----------
    pourer : Pourer
        The planner, its glass at ``base2glass`` once :meth:`run` sets it.
    motions : list of Motion
    arm, scale, wrist, clock : the cell (:mod:`tams_pour.control.devices`)
    control : ControlParameters
    planner : PourParameters
    config : SequenceConfig
    world2base : array, shape (4, 4)
        The arm's base in the world frame of the controller.
    topics : Topics
    cancelled : callable () -> bool
        True once the caller cancels.
    feedback, report, progress, planned : callables or None
        Feedback as it changes; the outcome as soon as it is known (a fault's before the arm
        is back); log lines; the plan before the arm moves (to show it).
    """

    def __init__(self, pourer: Pourer, motions: Sequence[Motion], arm: Arm, scale: Scale,
                 wrist: Wrist, clock: Clock, control: ControlParameters,
                 planner: PourParameters, config: SequenceConfig, world2base: Array,
                 topics: Topics | None = None, cancelled: Callable[[], bool] = lambda: False,
                 feedback: Callable[[Feedback], None] | None = None,
                 report: Callable[[AmountOutcome], None] | None = None,
                 progress: Callable[[str], None] | None = None,
                 planned: Callable[[PourPlan], None] | None = None) -> None:
        config.check_against(control)
        self.pourer, self.motions = pourer, list(motions)
        self.arm, self.scale, self.wrist, self.clock = arm, scale, wrist, clock
        self.control, self.planner, self.config = control, planner, config
        self.world2base = np.asarray(world2base, dtype=float)
        self.topics = topics or Topics()
        self.cancelled = cancelled
        self._feedback_cb, self._report_cb, self._progress_cb = feedback, report, progress
        self._planned_cb = planned
        self.cell = pourer.cell
        self.phase = ''
        self.reported: AmountOutcome | None = None

    # -- small helpers ----------------------------------------------------------------------

    def _progress(self, text: str) -> None:
        if self._progress_cb is not None:
            self._progress_cb(text)

    def _feedback(self, phase: str, poured: float = 0.0, predicted: float = 0.0,
                  fault: str = '') -> None:
        self.phase = phase
        if self._feedback_cb is not None:
            self._feedback_cb(Feedback(phase, poured, predicted, fault))

    def _report(self, outcome: AmountOutcome) -> None:
        if self.reported is None:
            self.reported = outcome
            if self._report_cb is not None:
                self._report_cb(outcome)

    def mouths(self, q: Array) -> Array:
        """Mouth poses (n, 4, 4) in the world frame of joint states ``q`` (n, 6)."""
        return mouth_path(self.pourer.kin, np.atleast_2d(q), self.world2base,
                          self.pourer.tool2mouth, self.pourer.tool)

    def _wait(self, seconds: float) -> None:
        self.clock.sleep(seconds)

    # -- measuring at rest ------------------------------------------------------------------

    def wait_at_rest(self, still: float = 0.2, timeout: float = 10.0,
                     keep: list | None = None) -> tuple[Array, float]:
        """The arm's positions (6,) once they have not changed for ``still`` s, and the joint
        states' period (s); raises ExecutionError. The joint states recorded meanwhile go to
        ``keep`` (a list of (t, q, qd))."""
        start = self.clock.now()
        last = self.arm.latest()
        since, stamps = start, []
        while self.clock.now() < start + timeout:
            self._wait(0.02)
            now = self.clock.now()
            reading = self.arm.latest()
            rows = self.arm.recorded()
            if keep is not None:
                keep.append(rows)
            stamps += list(rows[0])
            if reading is None or last is None or np.abs(reading.q - last.q).max() > 1e-9:
                last, since = reading, now
            elif now - since >= still and len(stamps) >= 3:
                return last.q.copy(), period_of(stamps, self.topics.joint_states)
        raise ExecutionError(f'the arm did not come to rest within {timeout:.0f} s'
                             if last is not None else
                             f'no joint states ({self.topics.joint_states}) in {timeout:.0f} s')

    def _readings(self, sensor, duration: float, least: int, what: str) -> list:
        start = self.clock.now()
        deadline = start + duration + 3.0
        while True:
            rows = sensor.readings_after(start)
            now = self.clock.now()
            if len(rows) >= least and now >= start + duration:
                return rows
            if now > deadline:
                raise RequestRefused(f'no {what}: {len(rows)} readings in '
                                     f'{now - start:.1f} s')
            self._wait(0.02)

    def _weighed(self, seconds: float) -> tuple[float, Array, list]:
        """The fill (kg) by the wrist at rest over ``seconds``, its forces (k, 3) N and rows."""
        rows = self._readings(self.wrist, seconds, 10,
                              f'wrist sensor readings on {self.topics.wrist}')
        forces = np.array([f for _, f in rows])
        return fill_from_wrench(forces, self.control.empty_mass(self.cell.bottle)), forces, rows

    def weigh(self) -> tuple[float, float, float]:
        """The fill (kg), the norm of the wrist's mean force at rest (N) and its period (s)."""
        fill, forces, rows = self._weighed(WEIGH_TIME)
        return (fill, float(np.linalg.norm(forces.mean(axis=0))),
                period_of([s for s, _ in rows], self.topics.wrist))

    def weigh_noise(self, seconds: float = WEIGH_TIME) -> tuple[float, float]:
        """The fill (kg) weighed again and the standard error of one such weighing (kg)."""
        fill, forces, _ = self._weighed(seconds)
        norms = np.linalg.norm(forces, axis=1)
        return fill, float(np.std(norms) / math.sqrt(len(norms)) / GRAVITY)

    def read_scale(self) -> tuple[float, float]:
        """The glass scale at rest (kg, the mean over 0.5 s once settled) and its period."""
        deadline = self.clock.now() + self.config.settle_timeout
        while True:
            rows = self._readings(self.scale, 0.5, 3,
                                  f'glass scale readings on {self.topics.scale}')
            values = [v for _, v in rows]
            if settled(values):
                return float(np.mean(values)), period_of([s for s, _ in rows],
                                                         self.topics.scale)
            if self.clock.now() > deadline:
                raise RequestRefused(f'the glass scale on {self.topics.scale} does not settle: '
                                     f'its readings vary by '
                                     f'{(max(values) - min(values)) * 1000:.1f} g over 0.5 s '
                                     f'after {self.config.settle_timeout:.0f} s')

    # -- the sequence -----------------------------------------------------------------------

    def run(self, request: AmountRequest, base2glass: Array | None = None) -> AmountOutcome:
        """Pour ``request`` into the glass at ``base2glass`` (4, 4; None: the pourer's)."""
        self._feedback('choose')
        cell = self.cell
        try:
            q_home, joint_period = self.wait_at_rest()
            if base2glass is not None:
                self.pourer.set_glass(base2glass)
            fill, rest_force, wrist_period = self.weigh()
            tare, scale_period = self.read_scale()
            in_glass = max(tare - cell.glass.empty_mass, 0.0)
            model = BottleModel(cell.bottle, spout=request.kind == 'spout',
                                liquid=self.control.liquid)
            room = cell.glass.capacity * model.liquid.density - in_glass
            check_request(request, fill, room, {m.meta.id: m for m in self.motions})
        except (RequestRefused, ExecutionError, ValueError) as err:
            return self._done(AmountOutcome(False, f'refused: {err}'))
        tolerance = self.config.tolerance_of(request.amount)
        if self.cancelled():
            return self._done(AmountOutcome(False, 'canceled in choose (the arm did not move)',
                                            True, 'cancel', fill=fill, tolerance=tolerance))
        self._feedback('plan')
        glass_frame = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
        try:
            prepared = prepare_pour(self.pourer, self.motions, request, fill, q_home,
                                    self.planner, model, glass_frame, progress=self._progress,
                                    control=self.control, abort=self.cancelled)
        except Canceled:
            return self._done(AmountOutcome(False, 'canceled in plan (the arm did not move)',
                                            True, 'cancel', fill=fill, tolerance=tolerance))
        except (RequestRefused, PlanningError, ValueError) as err:
            return self._done(AmountOutcome(False, f'no plan: {err}', fill=fill,
                                            tolerance=tolerance))
        if self.cancelled():
            return self._done(AmountOutcome(False, 'canceled in plan (the arm did not move)',
                                            True, 'cancel', fill=fill, tolerance=tolerance))
        adaptation = prepared.adaptation
        self._progress(f'{request.amount * 1000:.0f} g ({request.kind}) from {fill * 1000:.0f} '
                       f'g: motion {adaptation.motion.meta.id}, tilt '
                       f'{math.degrees(adaptation.tilt_shift):+.1f} deg, flow '
                       f'x{adaptation.stretch:.2f}, expected {adaptation.expected * 1000:.0f} g '
                       f'open loop; planned in {prepared.plan.planning_time:.2f} s')
        if self._planned_cb is not None:
            self._planned_cb(prepared.plan)
        base2glass = self.pourer.base2glass
        controller = PourController(cell.bottle, GlassGeometry.of(self.world2base @ base2glass,
                                                                  cell.glass),
                                    self.control, fill, request.amount, request.kind == 'spout')
        controller.set_tare(tare)
        limits = prepared.params.limits(cell.limits)
        loop = PourLoop.for_plan(prepared.plan, controller, self.mouths, limits,
                                 lambda q: self.pourer.collision.first_collisions([q])[0] < 0)
        run = _Run(self, request, loop, q_home, prepared, fill, tare, tolerance, rest_force,
                   wrist_period, scale_period, joint_period)
        return self._done(run.execute())

    def _done(self, outcome: AmountOutcome) -> AmountOutcome:
        self._report(outcome)
        return outcome


class _Run:
    """The execution of one planned pour (the sequence's steps 5 and 6)."""

    def __init__(self, seq: AmountSequence, request: AmountRequest, loop: PourLoop,
                 q_home: Array, prepared, fill: float, tare: float, tolerance: float,
                 rest_force: float, wrist_period: float, scale_period: float,
                 joint_period: float) -> None:
        self.seq, self.request, self.loop = seq, request, loop
        self.q_home, self.prepared = q_home, prepared
        self.fill, self.tare, self.tolerance = fill, tare, tolerance
        self.arm, self.clock, self.config = seq.arm, seq.clock, seq.config
        self.horizon = seq.config.horizon_for(seq.control)
        self.motion_id = prepared.adaptation.motion.meta.id
        w, topics = seq.config.watch, seq.topics
        self.watches = {
            'scale': InputWatch.of_rate('scale', topics.scale, scale_period, w.periods,
                                        w.scale_floor),
            'wrist': InputWatch.of_rate('wrist', topics.wrist, wrist_period, w.periods,
                                        w.wrist_floor),
            'joint_states': InputWatch.of_rate('joint_states', topics.joint_states,
                                               joint_period, w.periods, w.joints_floor),
            'driver': InputWatch('driver', f'{topics.driver} (its action status)',
                                 w.driver_timeout)}
        # a cycle this much later than the last is a stall of this process (the inputs'
        # backlog arrives at once)
        self.stall_gap = 0.5 * min(w.deadline for w in self.watches.values())
        self.frozen = FrozenScale(topics.scale, w.frozen_change, seq.control.k_min)
        self.cross = FlowCrossCheck(rest_force, tare, seq.control.scale_lag, w)
        self.tracking = TrackingCheck(w.tracking, seq.cell.joint_names)
        self.newest = {'scale': -math.inf, 'wrist': -math.inf, 'joint_states': -math.inf}
        self.model_landed: list[tuple[float, float]] = []
        self.model_left: list[tuple[float, float]] = []       # (s, kg left the bottle)
        # kg the model says the scale shows (k = 1), least and most over its timing
        self._model_seen = (0.0, 0.0)
        self.fed: list[tuple[float, float]] = []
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
        self.executed: list = []           # (t, q, qd) of the recorded joint states

    # -- sending ----------------------------------------------------------------------------

    def _send(self, kind: str, goal: Cut | Lease, start_state) -> bool:
        """Check and send ``goal`` to start at its time (s of the plan); False if it could not
        reach the arm before its start (not sent)."""
        trajectory = goal.trajectory.joint_trajectory()
        self.arm.check(trajectory, start_state)
        start = self.t0 + goal.start
        ahead = start - self.clock.now()
        if ahead < self.config.send_ahead * 0.5:
            self.seq._progress(f'a {kind} for {goal.start:.3f} s was ready {ahead:.3f} s before '
                               f'its start, too late to send; deciding again')
            return False
        self.arm.send(trajectory, start)
        self._sent = (kind, goal, start)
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
        rest = np.zeros(6)
        first = loop.lease(0.0, self.horizon)
        try:
            arm.check(first.trajectory.joint_trajectory(), (self.q_home, rest, rest))
        except TrajectoryRefused as err:
            return AmountOutcome(False, f'not executed: {err}', motion=self.motion_id,
                                 fill=self.fill, tolerance=self.tolerance)
        self.t0 = self.clock.now() + self.config.start_delay
        arm.recorded()                                  # the executed motion from here
        # only readings from now on (the buffers hold older ones: a glass emptied since)
        self.newest['scale'] = self.newest['wrist'] = self.clock.now()
        arm.send(first.trajectory.joint_trajectory(), self.t0)
        self._sent = ('lease', first, self.t0)
        loop.commit_lease(first)
        last_cycle = self.clock.now()
        last_feedback = -math.inf
        period = seq.control.cycle
        while True:
            now = self.clock.now()
            t = now - self.t0
            gap, last_cycle = now - last_cycle, now
            phase = self._phase(t)
            stalled = gap > self.stall_gap
            if stalled and not self.stopping and self.fault is None:
                self._stalled(now, t, gap)
            self._sensors(now, t, feed=not self.request.open_loop and not self.stopping,
                          compare=not stalled)
            if not self.stopping:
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
            if self.stopping and (self.stopped_in == 'approach' or self._driver_gone(now)):
                return self._finish(now)
            if not self.stopping and self.fault is None:
                self._renew(t)
            if now - last_feedback >= 0.1 or phase != seq.phase:
                last_feedback = now
                history = loop.controller.history
                seq._feedback(phase if not self.stopping else 'stopping',
                              loop.controller.observer.landed,
                              history[-1].final if history else 0.0,
                              self.fault.text if self.fault else '')
            if t > loop.spline.end + 0.2:
                return self._finish(now)
            self.clock.sleep(max(period - (self.clock.now() - now), 0.001))

    def _phase(self, t: float) -> str:
        start, end = self.loop.pour_window
        if t < start:
            return 'approach'
        if self.loop.cut is None and t < min(end, self.loop.held_until):
            return 'pour'
        return 'return'

    def _sensors(self, now: float, t: float, feed: bool, compare: bool = True) -> None:
        """Take what arrived: wrist into the cross-check, the scale into the frozen check, the
        cross-check (``compare``: not after a stall of this process, whose backlog arrives at
        once) and (``feed``) the controller, whose cycle runs here."""
        loop, seq = self.loop, self.seq
        for stamp, force in seq.wrist.readings_after(self.newest['wrist']):
            self.newest['wrist'] = stamp
            self.cross.wrist(stamp, force)
        self.cross.advance(t, self._not_landed(loop.controller.shadow))
        at = now - self.seq.control.scale_lag
        self._model_seen = (self._model_landed(at - MODEL_TIMING),
                            self._model_landed(min(at + MODEL_TIMING, now)))
        rows = seq.scale.readings_after(self.newest['scale'])
        for stamp, value in rows:
            self.newest['scale'] = stamp
            self.frozen.reading(stamp, value)
            if self.fault is None and not self.stopping and compare:
                fault = self.cross.scale(stamp, value, self._model_seen)
                if fault is not None and fault.input == 'scale':
                    fault = Fault('scale', fault.text + self.frozen.repeated(), fault.time)
                if fault is not None:
                    self._fault(fault)
        joints = self.arm.latest()
        if joints is not None:
            self.newest['joint_states'] = joints.stamp
        stamp, value = rows[-1] if rows else (self.t0, math.nan)
        if not math.isnan(value):
            self.fed.append((stamp - self.t0, value - self.tare))
        weight = None if math.isnan(value) else value
        if feed and self.fault is None:
            cut = loop.cycle(t, weight, stamp - self.t0)
            if cut is not None:
                try:
                    self._send('cut', cut, (cut.trajectory.q[0], cut.trajectory.qd[0],
                                            cut.trajectory.qdd[0]))
                except TrajectoryRefused as err:
                    self._fault(Fault('goals', f'the cut was refused by the limit check: '
                                      f'{err}', now))
        else:
            loop.advance(t, weight, stamp - self.t0)
        shadow = loop.controller.shadow
        self.model_landed.append((now, shadow.landed))
        self.model_left.append((now, shadow.landed + shadow.in_flight))

    def _not_landed(self, shadow) -> float:
        """kg the model says had left the bottle by the wrist's view time and not landed by
        now (:meth:`FlowCrossCheck.advance`)."""
        view = self.cross.view_time
        if view is None or not self.model_left:
            return shadow.in_flight
        times, left = zip(*self.model_left)
        return float(np.interp(view, times, left)) - shadow.landed

    def _model_landed(self, at: float) -> float:
        rows = self.model_landed
        if not rows:
            return 0.0
        times = [r[0] for r in rows]
        k = int(np.searchsorted(times, at, side='right')) - 1
        return rows[max(k, 0)][1] if k >= 0 else 0.0

    def _stalled(self, now: float, t: float, gap: float) -> None:
        """This process stalled for ``gap`` s: the inputs' backlog arrives at once (their
        deadlines are judged next cycle), but the held lease may have run out meanwhile, and
        then the arm brought the bottle upright by itself: the held lease ended within the
        stall, or the stall outlasted any lease (one sent just before it, still in this
        process's send buffer, reached the arm only after it: through ROS that read as goals
        arriving late)."""
        loop = self.loop
        ran_out = (t + self.config.send_ahead * 0.5 >= loop.held_until
                   or gap > self.horizon + self.config.send_ahead)
        if loop.cut is None and ran_out and t < loop.pour_window[1]:
            self._fault(Fault('server', f'this server stalled for {gap:.2f} s: the arm\'s '
                              f'goal brought the bottle upright by itself (its horizon is '
                              f'{self.horizon:g} s)', now))

    def _watch(self, now: float, t: float) -> None:
        """Every deadline, the frozen scale and the arm's tracking."""
        loop = self.loop
        for name in ('scale', 'wrist', 'joint_states'):
            fault = self.watches[name].check(now, self.newest[name])
            if fault is not None:
                return self._fault(fault)
        fault = self.watches['driver'].check(now, self.arm.heartbeat())
        if fault is not None:
            return self._fault(fault)
        fault = self.frozen.check(now, self._model_landed_lagged)
        if fault is not None:
            return self._fault(fault)
        reading = self.arm.latest()
        if reading is not None and reading.stamp > self.t0:
            commanded = loop.spline.sample([reading.stamp - self.t0])[0][0]
            fault = self.tracking.check(reading.stamp, reading.q, commanded)
            if fault is not None:
                return self._fault(fault)

    def _watch_quietly(self, now: float) -> None:
        """While stopping: note further failed inputs (they decide what can be measured)."""
        for name in ('scale', 'wrist', 'joint_states'):
            if self.watches[name].check(now, self.newest[name]) is not None:
                self.failed_inputs.add(name)
        if self.watches['driver'].check(now, self.arm.heartbeat()) is not None:
            self.failed_inputs.add('driver')

    def _model_landed_lagged(self, t: float) -> float:
        return self._model_landed(t - self.seq.control.scale_lag)

    def _fault(self, fault: Fault) -> None:
        self.faults.append(fault)
        self.failed_inputs.add(fault.input)
        if self.fault is None:
            self.fault = fault
            self.seq._progress(f'fault: {fault.text}')

    def _driver_gone(self, now: float) -> bool:
        return self.watches['driver'].check(now, self.arm.heartbeat()) is not None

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
        stop = loop.stop(t + self.config.send_ahead)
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
            gone = self.watches['driver'].check(now, self.arm.heartbeat())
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
        if report.state in ('aborted', 'lost') and self._handled is not goal:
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
        if loop.cut is not None or math.isinf(loop.held_until):
            return
        start = t + config.send_ahead
        if loop.held_until - start >= self.horizon - config.renewal:
            return
        if self.arm.goal().state == 'pending':
            # the lease before is not yet taken: one more in flight could only arrive later
            # and pour longer (the watch names goals that stay pending)
            return
        if start >= loop.held_until:
            return                              # too late: its way upright has begun
        lease = loop.lease(start, self.horizon)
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
            elif (self.arm.heartbeat() > self.newest['joint_states'] + 0.05
                  and self._upright(self.loop.commanded(t)[0])):
                # the driver spoke after its joint states stopped: it lives and executes the
                # commanded motion (a driver that just died still has a fresh status)
                self.upright_at, how = now, ' (by its commanded motion: no joint states)'
        if math.isnan(self.upright_at) and not self._driver_gone(now):
            return
        poured, by = self._moving_estimate()
        upright = (f'the bottle is upright{how}' if not math.isnan(self.upright_at) else
                   'the bottle may still be tilted (the arm driver is gone; it is brought '
                   'upright when the driver returns)')
        assert self.fault is not None
        what = (self.fault.text if self.fault.input == 'cancel' else
                f'fault: {self.fault.text}; the pour was ended')
        reason = (f'{what}, {upright}; about '
                  f'{poured * 1000:.1f} g poured by {_sensor_name(by)} so far (the arm is on '
                  f'its way back)')
        self.seq._report(self._outcome(False, reason, poured, by, math.nan, final=False))

    def _moving_estimate(self) -> tuple[float, str]:
        if 'scale' not in self.failed_inputs:
            c = self.loop.controller
            return c.observer.landed + c.observer.k * c.shadow.in_flight, 'scale'
        if 'wrist' not in self.failed_inputs:
            return max(self.cross.outflow, 0.0), 'wrist'
        return math.nan, ''

    def _finish(self, now: float) -> AmountOutcome:
        """The arm back (or gone): measure and classify."""
        seq = self.seq
        if self.stopped_in == 'approach' and not self._driver_gone(now):
            self._back_home()
        if self._driver_gone(self.clock.now()):
            self._recover_driver()
        else:
            self._wait_until_at_rest()
        t, q, qd = self._collect()
        within = len(t) >= 3 and executed_limits(t, q, qd, seq.cell.limits).within
        seq._progress(f'cross-check: {self.cross.margins()}')
        self.clock.sleep(self.config.settle)
        poured, by, spilled, weigh_notes = self._measure()
        cut = self.loop.cut
        prediction = cut.prediction if cut is not None else None
        error = poured - self.request.amount if by else math.nan
        text = (f'poured {poured * 1000:.1f} g of {self.request.amount * 1000:.1f} g '
                f'({error * 1000:+.1f} g, tolerance {self.tolerance * 1000:.1f} g) by '
                f'{_sensor_name(by)}, motion {self.motion_id}, executed within the limits: '
                f'{within}' if by else
                f'nothing could weigh what was poured ({weigh_notes}), motion '
                f'{self.motion_id}')
        if weigh_notes and by:
            text += f'; {weigh_notes}'
        success = False
        if self.fault is not None and self.fault.input == 'cancel':
            reason = f'{self.fault.text}; {text}'
        elif self.fault is not None:
            reason = f'fault: {self.fault.text}; {text}'
            if not math.isnan(self.upright_at):
                reason += f'; upright {self.upright_at - self.stop_time:.2f} s after the fault'
        elif not within:
            reason = f'a limit was exceeded on the executed joint states; {text}'
        elif cut is None and not self.request.open_loop:
            reason = f'short: the motion ended before the target was reached; {text}'
        elif not abs(error) <= self.tolerance:
            reason = f'missed: {text}'
        else:
            success, reason = True, text
        outcome = self._outcome(success, reason, poured, by, spilled, within_limits=within,
                                executed=(t, q, qd),
                                predicted=prediction.final if prediction else math.nan,
                                predicted_spill=prediction.spill if prediction else math.nan)
        return outcome

    def _outcome(self, success: bool, reason: str, poured: float, by: str, spilled: float,
                 final: bool = True, **extra) -> AmountOutcome:
        after = (poured - self.landed_at_stop if by == 'scale' and
                 not math.isnan(self.landed_at_stop) else math.nan)
        cut = self.loop.cut
        h = self.loop.controller.history
        return AmountOutcome(
            success, reason, canceled=bool(self.canceled_in),
            fault=self.fault.input if self.fault else '', poured=poured, poured_by=by,
            spilled=spilled, motion=self.motion_id, fill=self.fill, tare=self.tare,
            tolerance=self.tolerance,
            after_stop=after, stop_minimum=self.stop_minimum,
            upright_after=(self.upright_at - self.stop_time if not math.isnan(self.upright_at)
                           else math.nan),
            cut_time=cut.start if cut is not None else math.nan,
            duration=float(self.loop.spline.end), final=final, t0=self.t0,
            pour_window=self.loop.pour_window,
            readings=np.array(self.fed, dtype=float).reshape(-1, 2),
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

    def _wait_until_at_rest(self) -> Array | None:
        try:
            q, _ = self.seq.wait_at_rest(timeout=max(20.0, self.loop.spline.end + 5.0),
                                         keep=self.executed)
            return q
        except ExecutionError:
            return None

    def _back_home(self) -> None:
        """A stopped approach: the arm braked; the transport back to where it started."""
        q_now = self._wait_until_at_rest()
        if q_now is None or np.abs(q_now - self.q_home).max() < 1e-4:
            return
        try:
            back = self.seq.pourer.return_path(q_now, self.q_home, self.prepared.params)
            self.arm.send(back.joint_trajectory(), 0.0)
        except (PlanningError, TrajectoryRefused) as err:
            self.seq._progress(f'no way back from the approach: {err}')
            return
        self._wait_until_at_rest()

    def _recover_driver(self) -> None:
        """The driver died with the arm where it stood: nothing is sent until it is back; then
        the first motion is the way upright from there (module docstring)."""
        seq = self.seq
        self._early_report(self.clock.now(), math.nan)
        waited = self.clock.now()
        seq._feedback('stopping', fault=self.fault.text if self.fault else '')
        seq._progress('the arm driver is gone: waiting for it to return, then the bottle is '
                      'brought upright from where the arm stands')
        while self._driver_gone(self.clock.now()) or not self._joints_fresh():
            if self.clock.now() - waited > self.config.driver_wait:
                seq._progress('the arm driver did not return')
                return
            self.clock.sleep(0.1)
        q_now = self._wait_until_at_rest()
        if q_now is None:
            return
        loop = self.loop
        still = np.zeros(6)
        via = loop.via_state(math.inf if math.isnan(self.stop_time) else
                             self.stop_time - self.t0, forward=False)
        way = upright_cut((q_now, still, still), via, loop.retreat.q[0], loop.retreat,
                          loop.limits)
        if not loop.collision_free(way.q):
            seq._progress('the way upright from where the arm stands would collide: it is '
                          'left to the operator')
            return
        # a driver just back may not hear its first goal (its connections are still being
        # made): sent again until it says it runs it
        for _ in range(10):
            try:
                self.arm.check(way.joint_trajectory(), (q_now, still, still))
                self.arm.send(way.joint_trajectory(), 0.0)
            except TrajectoryRefused as err:
                seq._progress(f'the way upright was refused: {err}')
                return
            waited = self.clock.now()
            while self.arm.goal().state == 'pending' and self.clock.now() - waited < 1.0:
                self.clock.sleep(0.05)
            if self.arm.goal().state != 'pending':
                break
            seq._progress('the returned driver did not take the way upright yet; again')
        seq._progress('the driver is back: bringing the bottle upright from where the arm '
                      'stood')
        self.clock.sleep(0.2)
        self._wait_until_at_rest()

    def _joints_fresh(self) -> bool:
        reading = self.arm.latest()
        return reading is not None and self.clock.now() - reading.stamp < \
            self.watches['joint_states'].deadline

    def _measure(self) -> tuple[float, str, float, str]:
        """poured (kg) and by which sensor, spilled (kg; nan unknown), notes."""
        notes = []
        scale_value = wrist_fill = math.nan
        noise = math.nan
        if 'scale' not in self.failed_inputs:
            try:
                scale_value = self.seq.read_scale()[0] - self.tare
            except RequestRefused as err:
                notes.append(f'not weighed on the scale: {err}')
        if 'wrist' not in self.failed_inputs:
            try:
                wrist_fill, noise = self.seq.weigh_noise()
            except (RequestRefused, ValueError) as err:
                notes.append(f'the bottle not weighed: {err}')
        outflow = self.fill - wrist_fill
        if not math.isnan(scale_value):
            poured, by = scale_value, 'scale'
            if math.isnan(outflow):
                spilled = math.nan
            else:
                # two weighings of the bottle: the noise of their difference
                spread = 3.0 * math.sqrt(2.0) * noise
                spilled = max(outflow - poured, 0.0)
                if spilled <= max(spread, 1e-4):
                    spilled = 0.0
        elif not math.isnan(outflow):
            poured, by, spilled = outflow, 'wrist', math.nan
            notes.append(f'the glass could not be weighed: {outflow * 1000:.1f} g left the '
                         f'bottle, some of it may be on the table')
        else:
            poured, by, spilled = math.nan, '', math.nan
        return poured, by, spilled, '; '.join(notes)


def _sensor_name(by: str) -> str:
    return {'scale': 'the glass scale', 'wrist': 'the wrist sensor (what left the bottle)'}.get(
        by, 'no sensor')

