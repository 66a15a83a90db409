"""One pour of a requested amount on a planned trajectory: the cycle that ends it on time.

The planned trajectory (approach, pour, return, :class:`~tams_pour.planning.pourer.Plan`) is
sent whole. While the pour part runs, every cycle (:meth:`Loop.cycle`) feeds the
controller (:mod:`tams_pour.control.controller`) the commanded mouth pose and the newest scale
reading, builds the *cut*: from the state the arm will have one latency from now, jerk-limited
joint moves (Ruckig, phase-synchronised) back to the last planned state that was tilted
:data:`UNTILT` below the onset of the liquid left (the short way upright: the arm just came
from there), on to the pour path's last state, then the planned return, and asks the
controller what the glass would get if that cut were sent now. Where the model says that way
spills (a joint move back bends the mouth's path, and a slowing stream can then fall short of
the glass), the cut goes *forward* instead, to the next planned state :data:`UNTILT` below the
onset: the person's own way out of the pour, which the adaptation checked for spills; the one
that spills less is taken. When the prediction reaches
the target, the cut is returned for the caller to send; it replaces the running
FollowJointTrajectory goal from the current state, as joint_trajectory_controller replaces a
goal (continuous in position, velocity and acceleration).

**The goal the arm holds is always a lease** (:meth:`Loop.lease`): the plan for the next
``horizon`` s (by default 0.4 s: :class:`~tams_pour.control.amount.SequenceConfig`), then
the way upright a cut from there takes. The sequence renews it while every input is healthy; a
server that dies, freezes or loses its network leaves the arm a goal that ends with the bottle
upright within the horizon, never the whole trajectory (which is sized for about three times
the request). The controller's own cut always starts before the held lease's way upright (the
horizon is longer than the latency and a renewal period), so a healthy pour ends exactly as
without leases. :meth:`Loop.stop` is the cut of a cancel or a fault: it starts as soon as
it can reach the arm, not one latency later.

A cut that would collide is not sent, and the loop tries again next cycle; a pour that ends
before the target is reached is reported as short. Before the arm moves,
:meth:`Loop.ending_spill` runs the same cuts dry on the plan with the model as the plant:
where every way upright spills near the amount, another motion is chosen
(:func:`~tams_pour.control.preparation.ending_spill`). The same cut brings the bottle upright when
a pour is cancelled.

**Speed scaling.** The arm may run its trajectory slower than planned (a UR's slider or
safeguard slow-down: :mod:`~tams_pour.control.plan_clock`). The controller, its model and the
scale keep the clock's time ``t``; the plan's times (the commanded pose, the pour part, a
cut's, a lease's or a stop's start) are :attr:`Loop.clock`'s, ``plan(t)``. A cut is timed one
latency of the clock ahead, its way upright predicted at the factor the clock anticipates (the
present one, or on its ramp while it moves: the liquid runs out over the clock's time while the
bottle moves over the plan's); while the arm is paused no cut is timed. Times in seconds from
the start of the sent trajectory; joint states in rad.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..arm.trajectory import Spline, spline_through
from ..cell.config import ArmLimits
from ..geometry.transforms import Array, pose_tilt
from ..planning.plan import Plan
from ..planning.timing import TimedPath, concatenate
from ..planning.transport_timing import move_to
from .controller import Controller, Prediction
from .plan_clock import PlanClock

__all__ = ['Cut', 'Lease', 'Loop', 'upright_cut', 'UNTILT']

#: s: the least interval between a lease's own points and the plan's it keeps
GAP = 0.002
#: the cut goes back to a tilt this far below the onset of the liquid left (rad)
UNTILT = np.radians(12.0)
#: kg: a cut the model expects to spill more than this is weighed against the forward one
SPILL_TOLERANCE = 2e-5
ARM_STEP = 0.008                 # s, the arm controller's cycle (125 Hz)


@dataclass(frozen=True)
class Cut:
    """A replacement of the running trajectory: ``trajectory`` starts at ``start`` s (the
    sent trajectory's clock) in the state the arm then has."""

    start: float
    trajectory: TimedPath
    prediction: Prediction | None


@dataclass(frozen=True)
class Lease:
    """A goal that keeps the arm on the plan from ``start`` to ``end`` s and then brings the
    bottle upright (``end`` inf: the rest of the plan, which ends upright by itself);
    ``trajectory`` starts at ``start`` in the plan's state there."""

    start: float
    end: float
    trajectory: TimedPath


class _Switched:
    """The commanded motion: ``before`` until ``at`` s, ``after`` from there (the arm's goal
    replaced at ``at``, as joint_trajectory_controller replaces one)."""

    def __init__(self, before, after: Spline, at: float) -> None:
        self.before, self.after, self.at = before, after, at

    @property
    def start(self) -> float:
        return self.before.start

    @property
    def end(self) -> float:
        return self.after.end

    def sample(self, t) -> tuple[Array, Array, Array]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        late = t >= self.at
        if late.all():
            return self.after.sample(t)
        if not late.any():
            return self.before.sample(t)
        out = [np.empty((len(t), 6)) for _ in range(3)]
        for mask, motion in ((~late, self.before), (late, self.after)):
            for k, x in enumerate(motion.sample(t[mask])):
                out[k][mask] = x
        return out[0], out[1], out[2]


def upright_cut(state: tuple[Array, Array, Array], q_back: Array, q_end: Array,
                retreat: TimedPath, limits: ArmLimits) -> TimedPath:
    """From ``state`` (q, qd, qdd (6,)) back to ``q_back`` (6,), on to ``q_end`` (6,), at rest
    at each, then ``retreat`` (which starts at ``q_end``)."""
    move = move_to([q_back, q_end], limits, state)
    return concatenate([move, retreat])


class Loop:
    """The closed loop of one pour (module docstring).

    Parameters
    ----------
    trajectory : TimedPath
        The whole planned trajectory as sent (times from 0).
    pour_window : (float, float), s
        Start and end of its pour part.
    retreat : TimedPath
        The planned return, from the pour path's last state ``retreat.q[0]``.
    controller : Controller
    world2mouth : callable, q (n, 6) -> (n, 4, 4)
        Mouth poses of joint states, in the controller's world frame.
    limits : ArmLimits
        The planning limits (a share of the arm's).
    collision_free : callable, q (n, 6) -> bool
    """

    def __init__(self, trajectory: TimedPath, pour_window: tuple[float, float],
                 retreat: TimedPath, controller: Controller,
                 world2mouth: Callable[[Array], Array], limits: ArmLimits,
                 collision_free: Callable[[Array], bool], return_step: float = 0.02) -> None:
        self.controller = controller
        self.pour_window = pour_window
        self.retreat = retreat
        self.world2mouth = world2mouth
        self.limits = limits
        self.collision_free = collision_free
        self.return_step = return_step
        self._plan = _spline(trajectory)
        self._trajectory = trajectory
        self.spline: Spline | _Switched = self._plan       # what the arm is commanded
        #: s: where the held goal leaves the plan for its way upright (inf: it does not)
        self.held_until = math.inf
        self._before: list[tuple[Spline | _Switched, float, Cut | None]] = []
        # the planned states and their tilts, every 40 ms, for the way back
        every = max(1, int(round(0.04 / max(trajectory.t[1] - trajectory.t[0], 1e-9))))
        self._plan_t, self._plan_q = trajectory.t[::every], trajectory.q[::every]
        self._plan_tilt = pose_tilt(world2mouth(self._plan_q))
        self.cut: Cut | None = None
        self._fed: float | None = None          # the time the controller was fed up to
        self.refused = 0                     # cuts not sent because they would collide
        self.clock = PlanClock()             # the plan's time at the controller's
        self._rate = 0.0                     # the clock's anticipated rate at the last cycle

    def plan(self, t):
        """The plan's time (s) at the controller's ``t`` (s, or an array of them)."""
        return self.clock.at(t)

    @classmethod
    def for_plan(cls, plan: Plan, controller: Controller,
                 world2mouth: Callable[[Array], Array], limits: ArmLimits,
                 collision_free: Callable[[Array], bool]) -> Loop:
        """The loop of ``plan``'s pour: its trajectory, its pour part and its return."""
        return cls(plan.trajectory, (plan.pour_start, plan.pour_start + plan.pour.duration),
                   plan.retreat, controller, world2mouth, limits, collision_free)

    def commanded(self, t: float) -> tuple[Array, Array, Array]:
        q, qd, qdd = self.spline.sample([t])
        return q[0], qd[0], qdd[0]

    def joints_at(self, t: float) -> Array:
        """The joints (6,) rad commanded at ``t`` s of the controller's clock (from the
        plan's zero, mapped onto the plan's time by :meth:`plan`)."""
        return self.commanded(self.plan(t))[0]

    def stamp(self, start: float, t: float, transit: Callable[[], float]) -> tuple[float, float]:
        """(stamp less the plan's zero on the clock, clock s until then) of a goal for the
        plan's ``start`` s sent at the controller's ``t``: a scaled controller takes a stamp
        ``stamp - now`` ahead on its trajectory time at the goal's arrival, so the stamp is
        that far ahead of the plan now, and a slowed arm's goal ``(1 - f)`` of its
        ``transit()`` s later. At full speed the stamp is the plan's time itself."""
        behind = t - self.plan(t)
        slowed = 1.0 - self.clock.factor
        offset = start + behind + (slowed * transit() if slowed else 0.0)
        return offset, self.clock.seconds(start - self.plan(t))

    def _mouth_at(self, t: float) -> Array:
        """The commanded mouth at the controller's ``t``."""
        return self.world2mouth(self.spline.sample([self.plan(t)])[0])[0]

    def advance(self, t: float, reading: float | None, reading_time: float | None) -> None:
        """Feed the controller up to ``t`` s without deciding (a pour that is ending)."""
        self._advance(t, reading, reading_time)

    def _advance(self, t: float, reading: float | None, reading_time: float | None) -> None:
        """Feed the controller the commanded motion since the last cycle in steps of at most
        the arm's 8 ms, each with its middle pose (a pose held over a whole cycle would make
        the shadow's flow lead or lag a rising flow, and the flow factor with it). The reading
        goes with the step its time falls in: the controller compares it with the state of
        that moment, not of the cycle's end (through ROS a reading arrives anywhere in a
        cycle; compared 10-30 ms late against a rising flow it would read as a weaker flow)."""
        last = self._fed
        self._fed = t
        if last is None or t <= last:
            self.controller.advance(t, self._mouth_at(t), reading, reading_time)
            return
        n = max(1, int(np.ceil((t - last) / ARM_STEP - 1e-9)))
        ends = np.linspace(last, t, n + 1)[1:]
        mids = ends - (t - last) / n / 2
        poses = self.world2mouth(self.spline.sample(self.plan(mids))[0])
        at = n - 1 if reading_time is None else min(int(np.searchsorted(ends, reading_time)),
                                                     n - 1)
        for k, (end, pose) in enumerate(zip(ends, poses)):
            if k == at:
                self.controller.advance(float(end), pose, reading, reading_time)
            else:
                self.controller.advance(float(end), pose, None)

    def cut_from(self, t: float, forward: bool = False) -> TimedPath:
        """The cut that starts at ``t`` s: back to where the planned pour was last
        :data:`UNTILT` below the onset of what the bottle holds now (the short way upright:
        the arm came from there), or ``forward`` to where it next is, then to the pour path's
        end."""
        return upright_cut(self.commanded(t), self.via_state(t, forward), self.retreat.q[0],
                           self.retreat, self.limits)

    def via_state(self, t: float, forward: bool) -> Array:
        """The planned state (6,) a cut from ``t`` s goes through: the last before ``t``
        :data:`UNTILT` below the onset of what the bottle holds, or the next after it."""
        below = self._plan_tilt <= self.controller.onset() - UNTILT
        if forward:
            index = np.flatnonzero((self._plan_t > t) & below)
            return self._plan_q[index[0]] if len(index) else self.retreat.q[0]
        index = np.flatnonzero((self._plan_t <= t) & below)
        return self._plan_q[index[-1]] if len(index) else self._plan_q[0]

    def _predicted(self, t: float, begin: float,
                   forward: bool) -> tuple[TimedPath, Prediction]:
        """The cut from ``begin`` s of the plan and what the controller predicts for it at
        the controller's ``t`` s (the motion and the cut's way at the anticipated speed)."""
        cut = self.cut_from(begin, forward)
        step = max(1, int(round(self.return_step / max(cut.t[1] - cut.t[0], 1e-9))))
        poses = self.world2mouth(cut.q[::step])
        now, clock = self.plan(t), self.clock
        durations: float | Array
        if clock.rate == 0:
            durations = clock.seconds(float(cut.t[step] - cut.t[0]))
        else:          # each step of the way as long as the anticipated factor makes it
            ends = (begin - now) + np.append(cut.t[::step], cut.t[0] + (
                len(poses) * (cut.t[step] - cut.t[0]))) - cut.t[0]
            durations = np.diff(clock.clock_after(ends))
        prediction = self.controller.predict(
            lambda s: self.world2mouth(self.spline.sample(now + clock.plan_after(s))[0]),
            clock.clock_after(begin - now), poses, durations, keep=False)
        return cut, prediction

    def best_cut(self, t: float, begin: float) -> tuple[TimedPath, Prediction, bool]:
        """The cut from ``begin`` s of the plan and the controller's prediction for it at the
        controller's ``t`` s: back, or
        forward where the way back spills more than :data:`SPILL_TOLERANCE` by the model and
        the way forward less; (cut, prediction, forward)."""
        cut, prediction = self._predicted(t, begin, False)
        if prediction.spill > SPILL_TOLERANCE:
            other_cut, other = self._predicted(t, begin, True)
            if other.spill < prediction.spill:
                return other_cut, other, True
        return cut, prediction, False

    def ending_spill(self, low: float, high: float, every: float = 0.04,
                     abort: Callable[[str], None] | None = None) -> tuple[float, float]:
        """A dry run of the plan with the controller's model as the plant (no readings, before
        the pour): the most a cut is expected to spill (kg) among the cuts, ``every`` s apart
        through the pour part, that would end the pour with ``low`` to ``high`` kg in the glass
        by the model (and the first cut beyond, where the range falls between two), and that
        amount (kg). (0, nan) where the pour never reaches ``low``. ``abort(doing)`` is called
        every step (it raises to stop the run)."""
        start, end = self.pour_window
        latency = self.controller.p.latency
        worst, at = 0.0, math.nan
        for t in np.arange(start, end - latency, every):
            if abort is not None:
                abort('the dry run of the pour\'s ending')
            self._advance(float(t), None, None)
            _, prediction, _ = self.best_cut(float(t), float(t) + latency)
            if prediction.final < low:
                continue
            if math.isnan(at) or prediction.spill > worst:
                worst, at = prediction.spill, prediction.final
            if prediction.final > high:
                break
        return worst, at

    def cycle(self, t: float, reading: float | None,
              reading_time: float | None = None) -> Cut | None:
        """One control cycle at the controller's ``t`` s with a new scale reading (kg, taken
        at ``reading_time`` s) or None; returns the cut to send when the pour should end now
        (:meth:`commit` it once it is sent)."""
        self._advance(t, reading, reading_time)
        start, end = self.pour_window
        if self.cut is not None or not start <= self.plan(t) < end or self.clock.paused:
            return None
        begin = self.plan(t) + self.clock.plan_after(self.controller.p.latency)
        if begin >= end:
            return None                      # the plan brings the bottle back by itself
        cut, prediction, forward = self.best_cut(t, begin)
        self.controller.history.append(prediction)
        rate, self._rate = self._rate, self.clock.rate
        if prediction.reach is None:
            return None
        if prediction.reach > 0 and rate != self.clock.rate:
            # the anticipated speed changed since the last cycle (a ramp began or ended): the
            # step between the two predictions is that change, not the pour's growth, and an
            # extrapolation of it would cut early
            return None
        if prediction.reach > 0:                 # the target falls between two cycles
            begin += self.clock.span(prediction.reach)
            if begin >= end:
                return None
            cut = self.cut_from(begin, forward)
        if begin >= self.held_until:
            return None                      # the held lease's way upright comes first
        if not self.collision_free(cut.q):
            self.refused += 1
            return None
        return Cut(begin, cut, prediction)

    def commit(self, cut: Cut) -> None:
        """The cut was sent: it is the commanded motion from now on (a cut that could not be
        sent in time is not committed, and the next cycle decides again)."""
        self._push()
        self.cut = cut
        self.spline = _Switched(self.spline, _spline(cut.trajectory, cut.start), cut.start)
        self.held_until = math.inf

    def withdraw(self) -> Cut | Lease | None:
        """The arm refused the goal committed last (it came after its start): the motion it
        was to replace goes on, and the next cycle decides again. Returns the withdrawn cut
        (None: it was a lease)."""
        if not self._before:
            raise ValueError('no goal to withdraw')
        cut = self.cut
        self.spline, self.held_until, self.cut = self._before.pop()
        return cut if cut is not self.cut else None

    def _push(self) -> None:
        self._before.append((self.spline, self.held_until, self.cut))
        del self._before[:-4]                 # only the last goals can still be refused

    # -- leases and stops -------------------------------------------------------------------

    def lease(self, start: float, horizon: float) -> Lease:
        """The goal to send for ``start`` s: the plan for ``horizon`` s from there (not before
        the pour part's start plus ``horizon``: the approach needs no renewal), then the way
        upright a cut from there takes (and the return); the rest of the plan where that
        reaches its end."""
        plan = self._trajectory
        end = max(start, self.pour_window[0]) + horizon
        # no plan point within 2 ms of the lease's own first and last: through ROS the times
        # are offsets from a stamp near 1.8e9 s (0.2 us steps), and a segment of a few us
        # interpolated from such times swings the acceleration past the limit
        inside = (plan.t > start + GAP) & (plan.t < end - GAP)
        q0, qd0, qdd0 = self._plan.sample([start])
        if end >= self.pour_window[1] - GAP:
            inside = plan.t > start + GAP
            part = TimedPath(np.concatenate([[start], plan.t[inside]]),
                             np.vstack([q0, plan.q[inside]]), np.vstack([qd0, plan.qd[inside]]),
                             np.vstack([qdd0, plan.qdd[inside]]), np.zeros(0))
            return Lease(start, math.inf, part)
        q1, qd1, qdd1 = self._plan.sample([end])
        part = TimedPath(np.concatenate([[start], plan.t[inside], [end]]),
                         np.vstack([q0, plan.q[inside], q1]),
                         np.vstack([qd0, plan.qd[inside], qd1]),
                         np.vstack([qdd0, plan.qdd[inside], qdd1]), np.zeros(0))
        way = upright_cut((q1[0], qd1[0], qdd1[0]), self.via_state(end, forward=False),
                          self.retreat.q[0], self.retreat, self.limits)
        return Lease(start, end, concatenate([part, way]))

    def commit_lease(self, lease: Lease) -> None:
        """The lease was sent: the arm follows the plan until ``lease.end``, then its way
        upright (unless the next lease or a cut replaces it before)."""
        self._push()
        self.spline = (self._plan if math.isinf(lease.end) else
                       _Switched(self._plan, _spline(lease.trajectory, lease.start),
                                 lease.end))
        self.held_until = lease.end

    def stop(self, begin: float) -> Cut | None:
        """The cut of a cancel or a fault, starting at ``begin`` s (as soon as it can reach
        the arm); None where the held goal brings the bottle upright first (its way upright
        has begun, or the plan's own return) or before the pour part (the caller brakes)."""
        start, end = self.pour_window
        if self.cut is not None or begin >= self.held_until or not start <= begin < end:
            return None
        return Cut(begin, self.cut_from(begin), None)

    def cancel(self, t: float) -> Cut | None:
        """The cut for a cancel at ``t`` s in the pour part, one latency on (None outside it:
        the caller stops the arm or lets the return finish); :meth:`commit` it once it is
        sent. (:meth:`stop` starts at once.)"""
        return self.stop(t + self.controller.p.latency)

    def fastest_stop(self, t: float, limits: ArmLimits) -> float:
        """What the model says still lands (kg, in flight and to come, times the flow factor)
        when the bottle goes upright from the commanded state at the controller's ``t`` s as
        fast as ``limits`` (the arm's own, not the planning share) allow at the present
        speed, with no latency: the physical minimum a stop at ``t`` can pour on."""
        p = self.plan(t)
        way = move_to([self.via_state(p, forward=False)], limits, self.commanded(p))
        step = max(1, int(round(self.return_step / max(way.t[1] - way.t[0], 1e-9))))
        poses = self.world2mouth(way.q[::step])
        prediction = self.controller.predict(lambda s: self.world2mouth(
            self.spline.sample(p + s)[0]), 0.0, poses,
            self.clock.seconds(float(way.t[step] - way.t[0])), keep=False)
        return prediction.in_flight + prediction.to_come


def _spline(trajectory: TimedPath, start: float | None = None) -> Spline:
    """The motion an arm executes for ``trajectory`` started at ``start`` s (default: its
    first time) in its own first state."""
    t0 = float(trajectory.t[0]) if start is None else start
    return spline_through(trajectory.joint_trajectory(), t0,
                          (trajectory.q[0], trajectory.qd[0], trajectory.qdd[0]))
