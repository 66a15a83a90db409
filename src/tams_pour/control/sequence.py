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
5. **control and execute** (:class:`~tams_pour.control.execution.Execution`, its watchdogs'
   state in :class:`~tams_pour.control.guard.PourGuard`): every ``control.cycle`` s the loop
   (:class:`~tams_pour.control.loop.Loop`) on the newest scale reading, the watchdogs of
   :mod:`tams_pour.control.watchdog`, and the lease: the goal the arm holds is the plan for the
   next :attr:`SequenceConfig.horizon` s and then the way upright, renewed every
   :attr:`SequenceConfig.renewal` s while every input is healthy. A dead, frozen or
   unreachable server therefore leaves the arm a goal that ends with the bottle upright;
6. **classify** (:func:`~tams_pour.control.amount.classify`): ``success`` only within
   :meth:`SequenceConfig.tolerance_of` of the request, without a fault, within the limits;
   ``poured`` by the scale, or by the wrist sensor when the scale failed; ``spilled`` 0 within
   the wrist's noise.

**Faults and cancels.** A missed deadline, a frozen scale, the two weights disagreeing, the arm
off its commanded motion, a goal the driver aborts or loses, or this process stalling past the
lease: the pour ends at once (:meth:`~tams_pour.control.loop.Loop.stop`, the cut that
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

import numpy as np

from ..cell.sensors import ScaleParameters, settled
from ..errors import Canceled, ExecutionError, PlanningError, RequestRefused
from ..geometry.transforms import Array
from ..liquid.model import GRAVITY, BottleModel, GlassGeometry
from ..motion.motion import Motion
from ..planning.parameters import PourParameters
from ..planning.plan import Plan
from ..planning.pourer import Pourer
from .amount import AmountOutcome, Feedback, SequenceConfig
from .controller import Controller, ControlParameters
from .devices import Arm, Clock, Scale, Wrist
from .evaluation import mouth_path
from .execution import Execution
from .feed import wrist_parameters
from .guard import Topics
from .loop import Loop
from .plan_clock import wait_while_paused
from .preparation import (
    WEIGH_TIME,
    AmountRequest,
    check_form,
    check_request,
    fill_from_wrench,
    prepare_pour,
)
from .watchdog import period_of
from .wrist_weight import RestWeighing

__all__ = ['AmountSequence', 'check_arm_may_pour']


class _Stopped(Exception):
    """The pour cannot go on (its outcome says why)."""

    def __init__(self, outcome: AmountOutcome) -> None:
        super().__init__(outcome.reason)
        self.outcome = outcome


def check_arm_may_pour(arm: Arm) -> None:
    """Refuse (:class:`RequestRefused`, with what to do) while the arm may not move."""
    stopped = arm.stopped()
    if stopped:
        raise RequestRefused(f'the arm may not move: {stopped}')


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
                 planned: Callable[[Plan], None] | None = None) -> None:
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
        #: the glass as the last pour's controller had it (None: no pour ran)
        self.glass_in_world: GlassGeometry | None = None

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

    def weigh(self) -> RestWeighing:
        """The bottle at rest on the wrist: the fill, the mean force, the readings' period
        and noise."""
        fill, forces, rows = self._weighed(WEIGH_TIME)
        return RestWeighing(fill, forces.mean(axis=0), len(forces),
                            period_of([s for s, _ in rows], self.topics.wrist),
                            float(np.std(np.linalg.norm(forces, axis=1)) / GRAVITY))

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

    def _glass_scale(self, request: AmountRequest) -> tuple[float, float]:
        """The scale's tare (kg) and period (s) before the pour. A pour closed on the wrist
        goes on without a scale (a glass standing on none): nan and its nominal period."""
        try:
            return self.read_scale()
        except RequestRefused as err:
            if request.sensor != 'wrist':
                raise
            self._progress(f'no glass scale ({err}): the wrist alone weighs this pour')
            return math.nan, 1.0 / ScaleParameters().rate   # unwatched: for counting only

    # -- the sequence -----------------------------------------------------------------------

    def _wait_while_paused(self) -> None:
        """A paused arm is waited for ``paused_wait`` s, then the request refused."""
        why = wait_while_paused(self.arm.speed_scaling, self.clock.now, self.clock.sleep,
                                self.config.paused_wait, self.cancelled)
        if why:
            raise RequestRefused(why)

    def run(self, request: AmountRequest, base2glass: Array | None = None) -> AmountOutcome:
        """Pour ``request`` into the glass at ``base2glass`` (4, 4; None: the pourer's)."""
        self._feedback('choose')
        cell = self.cell
        motions = {m.meta.id: m for m in self.motions}
        try:
            check_form(request, motions)            # at once: nothing to weigh for these
            check_arm_may_pour(self.arm)
            self._wait_while_paused()
            q_home, joint_period = self.wait_at_rest()
            if base2glass is not None:
                self.pourer.set_glass(base2glass)
            rest = self.weigh()
            fill = rest.fill
            tare, scale_period = self._glass_scale(request)
            in_glass = max(tare - cell.glass.empty_mass, 0.0) if math.isfinite(tare) else 0.0
            model = BottleModel(cell.bottle, spout=request.kind == 'spout',
                                liquid=self.control.liquid)
            room = cell.glass.capacity * model.liquid.density - in_glass
            check_request(request, fill, room, motions)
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
        self.glass_in_world = GlassGeometry.of(self.world2base @ base2glass, cell.glass)
        by_wrist = request.sensor == 'wrist'
        control = (wrist_parameters(self.control, rest.noise, rest.error,
                                    self.control.cycle / rest.period)
                   if by_wrist else self.control)
        controller = Controller(cell.bottle, self.glass_in_world, control, fill,
                                request.amount, request.kind == 'spout', by_wrist)
        controller.set_tare(0.0 if by_wrist else tare)   # the wrist's: kg that left the bottle
        limits = prepared.params.limits(cell.limits)
        loop = Loop.for_plan(prepared.plan, controller, self.mouths, limits,
                             lambda q: self.pourer.collision.first_collisions([q])[0] < 0)
        loop.clock.slowest = self.config.slowest
        run = Execution(self, request, loop, q_home, prepared, tare, tolerance, rest,
                        scale_period, joint_period)
        try:
            self._wait_while_paused()            # again: it may have paused while planning
        except RequestRefused as err:
            return self._done(AmountOutcome(False, f'not executed: {err}', motion=run.motion_id,
                                            fill=fill, tolerance=tolerance))
        return self._done(run.execute())

    def _done(self, outcome: AmountOutcome) -> AmountOutcome:
        self._report(outcome)
        return outcome
