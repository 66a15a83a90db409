"""The watchdogs of one amount pour, on the sequence's own clock (:mod:`.watchdog` has the rules).

:class:`PourGuard` holds every input's deadline, the frozen-scale check, the wrist against the
scale and the arm's tracking, with what they compare against: the newest stamp of each input,
and the liquid model's history (what it says had landed and had left the bottle, per control
cycle). The execution (:mod:`.execution`) feeds it what arrived each cycle and asks it for a
fault; it never stops anything itself. Masses kg, times s of the sequence's clock.
"""
from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import Array
from ..liquid.stream import Stream
from ..planning.pourer import Pourer
from .devices import JointReading
from .watchdog import (
    MODEL_TIMING,
    Fault,
    FlowCrossCheck,
    FrozenScale,
    InputWatch,
    TrackingCheck,
    WatchParameters,
)

__all__ = ['Topics', 'PourGuard', 'SENSORS', 'turn_of_gravity']

#: s of this process's stalls kept (older ones are past every input's deadline)
STALLS_KEPT = 10.0

#: the inputs with a reading stamp of their own (the driver's is its heartbeat)
SENSORS = ('scale', 'wrist', 'joint_states')


@dataclass(frozen=True)
class Topics:
    """How the inputs are named in the texts of faults (topics through ROS)."""

    scale: str = 'the glass scale'
    wrist: str = 'the wrist sensor'
    joint_states: str = 'the joint states'
    driver: str = 'the arm driver'


def turn_of_gravity(pourer: Pourer, world2base: Array, q_rest: Array) -> Callable[[Array], float]:
    """A function of the arm's joints ``q`` (6,) rad giving the angle (rad) gravity has turned
    through in the wrist sensor's frame since the arm stood at ``q_rest`` (6,): taken in the
    tool's frame, fixed to the sensor's (a fixed rotation keeps angles)."""
    def up(q: Array) -> Array:
        world2tool = world2base @ pourer.kin.fk(q, pourer.tool)
        return world2tool[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    rest = up(q_rest)

    def turn(q: Array) -> float:
        return float(np.arccos(np.clip(rest @ up(q), -1.0, 1.0)))
    return turn


class PourGuard:
    """The watchdogs of one pour (module docstring).

    Parameters
    ----------
    watch : WatchParameters
    topics : Topics
    periods : (3,) s, the scale's, the wrist's and the joint states' periods before the pour
    tare : kg, the scale before the pour
    scale_lag, k_min : the controller's scale lag (s) and least flow factor
    lag_spread : s, how uncertain the scale lag is (:class:`FlowCrossCheck`)
    joint_names : the arm's joints (for the tracking's reason)
    turned : callable (stamp s) -> rad
        The angle gravity has turned through in the wrist sensor's frame since the rest
        weighing, by the commanded motion at ``stamp`` (:func:`turn_of_gravity`).
    watched : the inputs whose deadlines end the pour (of :data:`SENSORS`); the frozen
        scale is checked only if the scale is one (a pour closed on the wrist does without)
    """

    def __init__(self, watch: WatchParameters, topics: Topics, periods: tuple[float, ...],
                 tare: float, scale_lag: float, k_min: float,
                 joint_names, turned: Callable[[float], float], lag_spread: float = 0.0,
                 watched: Sequence[str] = SENSORS) -> None:
        w = watch
        self.watched = tuple(watched)
        floors = (w.scale_floor, w.wrist_floor, w.joints_floor)
        self.watches = {name: InputWatch.of_rate(name, getattr(topics, name), period,
                                                 w.periods, floor)
                        for name, period, floor in zip(SENSORS, periods, floors)}
        self.watches['driver'] = InputWatch('driver', f'{topics.driver} (its action status)',
                                            w.driver_timeout)
        # a cycle this much later than the last is a stall of this process (the inputs'
        # backlog arrives at once); the stalls (start, end) of the last STALLS_KEPT s
        self.stall_gap = 0.5 * min(x.deadline for x in self.watches.values())
        self._stalls: collections.deque[tuple[float, float]] = collections.deque()
        self.scale_lag = scale_lag
        self.frozen = FrozenScale(topics.scale, w.frozen_change, k_min)
        self.cross = FlowCrossCheck(tare, scale_lag, w, lag_spread)
        self.tracking = TrackingCheck(w.tracking, joint_names)
        self.turned = turned
        self.newest = {name: -math.inf for name in SENSORS}
        # per fill the controller weighs (its hypotheses), (s, kg the model says landed) and
        # (s, kg it says left the bottle); the likeliest's are compared, whole: a history
        # spliced from two fills would show a jump no scale could follow
        self._landed: list[list[tuple[float, float]]] = []
        self._left: list[list[tuple[float, float]]] = []
        self._likeliest = 0
        # kg the model says the scale shows (k = 1), least and most over its timing
        self._seen = (0.0, 0.0)

    # -- this process ------------------------------------------------------------------------

    def cycle(self, now: float, gap: float) -> bool:
        """A control cycle at ``now``, ``gap`` s after the last: True if that was a stall of
        this process (``stall_gap``). A stall's time does not count against any input's
        deadline: its readings waited in the sockets meanwhile, and their backlog is read
        only after the cycle that noticed the stall (an input that stopped before or during
        it is late once it has been silent for its deadline of the time this process ran)."""
        if gap <= self.stall_gap:
            return False
        self._stalls.append((now - gap, now))
        while self._stalls[0][1] < now - STALLS_KEPT:
            self._stalls.popleft()
        return True

    def _stalled_since(self, stamp: float) -> float:
        """s this process stalled after ``stamp`` (clock s)."""
        return sum(max(0.0, end - max(start, stamp)) for start, end in self._stalls)

    def _late(self, name: str, now: float, newest: float) -> Fault | None:
        return self.watches[name].check(now, newest, self._stalled_since(newest))

    # -- what arrived -----------------------------------------------------------------------

    def wrist(self, stamp: float) -> None:
        """A wrist reading arrived (its deadline; it is compared once weighed)."""
        self.newest['wrist'] = max(self.newest['wrist'], stamp)

    def weighed(self, stamp: float, left: float) -> None:
        """A wrist reading weighed: kg that had left the bottle at ``stamp`` s
        (:class:`~tams_pour.control.feed.SensorFeed`)."""
        self.cross.wrist(stamp, left)

    def advance(self, now: float, t: float, shadow: Stream) -> None:
        """To this cycle (``now`` clock s, ``t`` s of the plan) with the model's ``shadow``
        as it stood at the last cycle."""
        view = self.cross.view_time
        self.cross.advance(t, self._not_landed(shadow),
                           0.0 if view is None else self.turned(view))
        at = now - self.scale_lag
        self._seen = (self.model_landed(at - MODEL_TIMING),
                      self.model_landed(min(at + MODEL_TIMING, now)))

    def scale(self, stamp: float, value: float, compare: bool) -> Fault | None:
        """A scale reading (kg as published); compared with the wrist if ``compare`` (a fault
        that names the scale while it repeats its value says so)."""
        self.newest['scale'] = stamp
        self.frozen.reading(stamp, value)
        if not compare:
            return None
        fault = self.cross.scale(stamp, value, self._seen)
        if fault is not None and fault.input == 'scale':
            fault = Fault('scale', fault.text + self.frozen.repeated(), fault.time)
        return fault

    def joints(self, stamp: float) -> None:
        self.newest['joint_states'] = stamp

    def record(self, now: float, shadows: Sequence[Stream], likeliest: int) -> None:
        """The model after this cycle: the shadow of each fill the controller weighs, and
        which of them is the likeliest now."""
        if not self._landed:
            self._landed = [[] for _ in shadows]
            self._left = [[] for _ in shadows]
        for landed, left, shadow in zip(self._landed, self._left, shadows):
            landed.append((now, shadow.landed))
            left.append((now, shadow.landed + shadow.in_flight))
        self._likeliest = likeliest

    # -- the model's history ----------------------------------------------------------------

    def _not_landed(self, shadow: Stream) -> float:
        """kg the model says had left the bottle by the wrist's view time and not landed by
        now (:meth:`FlowCrossCheck.advance`)."""
        view = self.cross.view_time
        if view is None or not self._left:
            return shadow.in_flight
        times, left = zip(*self._left[self._likeliest])
        return float(np.interp(view, times, left)) - shadow.landed

    def model_landed(self, at: float) -> float:
        """kg the model said had landed at clock ``at`` s (its last cycle before)."""
        if not self._landed:
            return 0.0
        rows = self._landed[self._likeliest]
        times = [r[0] for r in rows]
        k = int(np.searchsorted(times, at, side='right')) - 1
        return rows[max(k, 0)][1] if k >= 0 else 0.0

    def _model_shown(self, t: float) -> float:
        return self.model_landed(t - self.scale_lag)

    # -- the checks -------------------------------------------------------------------------

    def check(self, now: float, heartbeat: float, joints: JointReading | None,
              commanded: Callable[[float], Array]) -> Fault | None:
        """Every deadline, the frozen scale and the arm's tracking: the first fault or None.
        ``heartbeat``: the driver's newest status (clock s); ``joints`` the newest joint
        state (None before any of the pour); ``commanded(stamp)``: q (6,) the sequence
        believes it commanded then."""
        for name in self.watched:
            fault = self._late(name, now, self.newest[name])
            if fault is not None:
                return fault
        fault = self._late('driver', now, heartbeat)
        if fault is not None:
            return fault
        fault = self.frozen.check(now, self._model_shown) if 'scale' in self.watched else None
        if fault is not None:
            return fault
        if joints is not None:
            return self.tracking.check(joints.stamp, joints.q, commanded(joints.stamp))
        return None

    def failed(self, now: float, heartbeat: float) -> list[str]:
        """The inputs past their deadlines now (while stopping: they decide what can be
        measured)."""
        late = [name for name in SENSORS
                if self._late(name, now, self.newest[name]) is not None]
        return late + (['driver'] if self.driver_gone(now, heartbeat) else [])

    def driver_gone(self, now: float, heartbeat: float) -> bool:
        return self._late('driver', now, heartbeat) is not None

    def driver_fault(self, now: float, heartbeat: float) -> Fault | None:
        return self._late('driver', now, heartbeat)
