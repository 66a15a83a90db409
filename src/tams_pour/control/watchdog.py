"""Watchdogs of a pour: every input has a deadline of its own, and the two weights must agree.

A status that is evaluated only when data arrives cannot report that the data stopped, so each
check here runs on the sequence's own clock, every control cycle
(:class:`~tams_pour.control.sequence.AmountSequence`), whether or not anything arrived:

- **Deadlines** (:class:`InputWatch`). An input's deadline is ``periods`` of its own period,
  measured from its readings before the pour (the scale at 10 Hz: 0.4 s; the wrist at 100 Hz
  and the joint states at 125 Hz: the floor of :class:`WatchParameters`, 0.25 s: through ROS
  on a loaded host both came 0.15-0.18 s apart at times, and while one is late the scale
  guards the pour, the driver's status the arm), and the arm driver's action status
  (5 Hz) has ``driver_timeout``. A missed deadline is a fault.
- **Frozen readings** (:class:`FrozenScale`). A scale that repeats one value while the model
  says at least ``frozen_change`` must have landed (with the smallest flow factor the
  controller admits) is not weighing: it counts as missing.
- **Outflow against inflow** (:class:`FlowCrossCheck`). What the wrist sensor says left the
  bottle, less what the model says of it had not landed yet (the wrist's view is its
  window's centre, older than the cycle) and through the scale's lag, is compared with
  what the glass scale says arrived. A difference beyond ``disagreement`` plus
  ``disagreement_share`` of the larger, or a scale showing ``low_share`` less than it should
  once ``low_from`` should show (a scale reading a fraction of the flow shows so
  early, while the share of the larger is still small), on two readings running (or on one:
  half as much again beyond the allowance, or that low by ``disagreement``), is a fault
  (flow leaving the bottle and none arriving: a frozen or miscalibrated scale, a stream
  missing the glass, a wrist sensor that stopped); the sensor reading less is named, unless
  the model holds it and not the other. The allowance grows with the sensor's turn since the
  bottle was weighed at rest (``wrist_bias``, :meth:`FlowCrossCheck.advance`). Its noise:
  the FT150's 0.08 N over ``wrist_window`` (10 readings) averages to about 2.6 g, the lag
  and fall time modelled to about 10 % of a 40 g/s flow's 0.4 s; 22 healthy pours on the
  in-process cell stayed within 5.9 g, and 19 % low once 8 g should show; through ROS the
  wrist's view reached 6.2 g at the onset before the scale showed anything
  (docs/results.md).
- **Tracking** (:class:`TrackingCheck`). The arm's joint states against the motion the
  sequence believes it commanded at their stamps: a goal that arrived late or not at all, or
  a driver that does something else, shows as a difference beyond ``tracking`` rad.

Each check returns None or a :class:`Fault` naming the input, what was seen and the numbers.
The wrist check assumes the wrench is gravity-compensated for the gripper (the FT150 driver's
zeroing at rest takes it out for one orientation only; see the real-cell notes). Masses kg,
forces N, times s.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from ..cell.sensors import lag_step
from ..geometry.transforms import Array
from ..liquid.model import GRAVITY

__all__ = ['WatchParameters', 'Fault', 'InputWatch', 'FrozenScale', 'FlowCrossCheck',
           'TrackingCheck', 'period_of', 'INPUTS', 'MODEL_TIMING']

#: the inputs a fault can name (the result's ``fault`` field)
INPUTS = ('scale', 'wrist', 'joint_states', 'driver', 'goals', 'server', 'cancel')


@dataclass(frozen=True)
class WatchParameters:
    """Deadlines and tolerances of the watchdogs (module docstring)."""

    periods: float = 4.0                 # a deadline is this many periods of the input
    scale_floor: float = 0.3             # s, the least deadline of each input
    wrist_floor: float = 0.25            # a loaded host delays the wrist's 100 Hz and the
    joints_floor: float = 0.25           # joint states' 125 Hz by 0.15-0.18 s at times
    driver_timeout: float = 1.0          # s without an action status (5 Hz)
    frozen_change: float = 0.002         # kg the model must expect for a still scale to be
    #                                      frozen (times k_min)
    disagreement: float = 0.006          # kg
    disagreement_share: float = 0.15
    low_share: float = 0.35              # a scale showing this share less than the wrist
    low_from: float = 0.012              # kg says, once this much should show, reads low
    wrist_window: float = 0.1            # s of wrist readings averaged
    wrist_bias: float = 0.04             # N of the wrist's error that turns with the sensor
    tracking: float = 0.05               # rad between joint states and the commanded motion

    def __post_init__(self) -> None:
        if not (self.periods >= 2 and self.scale_floor > 0 and self.wrist_floor > 0
                and self.joints_floor > 0 and self.driver_timeout > 0
                and self.frozen_change > 0 and self.disagreement > 0
                and 0 <= self.disagreement_share < 1 and 0 < self.low_share < 1
                and self.low_from > 0 and self.wrist_window > 0
                and self.wrist_bias >= 0 and self.tracking > 0):
            raise ValueError(f'watch parameters out of range: {self}')


@dataclass(frozen=True)
class Fault:
    """A failed input (one of :data:`INPUTS`), what was seen (a sentence), and when (s)."""

    input: str
    text: str
    time: float


def period_of(stamps, what: str) -> float:
    """The period (s) of readings stamped ``stamps`` (k,) s: their median interval; raises
    ValueError naming ``what`` when fewer than three readings came."""
    stamps = np.asarray(stamps, dtype=float)
    if len(stamps) < 3:
        raise ValueError(f'{what}: {len(stamps)} readings are too few to tell the rate')
    return float(np.median(np.diff(stamps)))


class InputWatch:
    """The deadline of one input: a fault when its newest reading is older than ``deadline``
    s (``what`` names it in the text: a topic, say)."""

    def __init__(self, name: str, what: str, deadline: float) -> None:
        self.name, self.what, self.deadline = name, what, deadline

    @classmethod
    def of_rate(cls, name: str, what: str, period: float, periods: float,
                floor: float) -> InputWatch:
        return cls(name, what, max(periods * period, floor))

    def check(self, now: float, newest: float, excused: float = 0.0) -> Fault | None:
        """``newest`` the stamp (s) of the newest reading (-inf: none); ``excused`` s of its
        age that do not count (the receiver itself stalled meanwhile)."""
        age = now - newest
        if age - excused <= self.deadline:
            return None
        seen = 'no reading at all' if math.isinf(age) else f'no reading for {age:.2f} s'
        if excused > 0 and not math.isinf(age):
            seen += f' ({excused:.2f} s of it this server stalled)'
        return Fault(self.name, f'{self.what}: {seen} (deadline {self.deadline:.2f} s)', now)


class FrozenScale:
    """A scale whose readings repeat one value while liquid lands (module docstring): judged
    between readings (a 10 Hz scale holds its value between them, and silence is the
    deadline's)."""

    def __init__(self, what: str, change: float, k_min: float) -> None:
        self.what, self.change, self.k_min = what, change, k_min
        self._value: float | None = None
        self._since = self._last = -math.inf

    def reading(self, stamp: float, value: float) -> None:
        if self._value is None or value != self._value:
            self._value, self._since = value, stamp
        self._last = stamp

    def repeated(self) -> str:
        """How long the scale has repeated its value, as a clause for another check's fault
        ('' unless for 0.2 s or more: a scale frozen at the onset is often first seen
        disagreeing with the wrist)."""
        held = self._last - self._since
        if self._value is None or not held >= 0.2:
            return ''
        return f'; it has shown {self._value * 1000:.1f} g for {held:.2f} s: frozen?'

    def check(self, now: float, model_landed) -> Fault | None:
        """``model_landed(t)``: the model's landed mass (kg, flow factor 1) at ``t`` s, as
        the scale would show it."""
        if self._value is None or self._last <= self._since:
            return None
        expected = self.k_min * (model_landed(self._last) - model_landed(self._since))
        if expected < self.change:
            return None
        return Fault('scale', f'{self.what}: frozen at {self._value * 1000:.1f} g for '
                     f'{self._last - self._since:.2f} s while at least {expected * 1000:.1f} g '
                     f'should have landed', now)


class FlowCrossCheck:
    """What left the bottle (wrist) against what arrived in the glass (scale).

    Parameters
    ----------
    tare : float, kg
        The scale's reading before the pour.
    scale_lag : float, s
        The scale's time constant (the controller's).
    parameters : WatchParameters
    lag_spread : float, s
        How uncertain ``scale_lag`` is (the learning's spread; 0: known). The scale may be
        :data:`LAG_SPREADS` of them slower or faster: what should show is then a range, and
        a reading is compared with its nearer end (an untuned scale 30 % slower than
        believed shows 7 g less at 90 g/s, and a healthy pour was ended by the low rule).
    """

    def __init__(self, tare: float, scale_lag: float, parameters: WatchParameters,
                 lag_spread: float = 0.0) -> None:
        self.tare = tare
        self.lags = (scale_lag + LAG_SPREADS * lag_spread,
                     max(scale_lag - LAG_SPREADS * lag_spread, 0.0))     # (slowest, fastest)
        self.p = parameters
        self._left: collections.deque[tuple[float, float]] = collections.deque()
        # kg, the outflow through the slowest and the fastest lag the scale may have
        self._expected = (0.0, 0.0)
        self._time: float | None = None
        self._outflow = 0.0
        self._turned = 0.0              # kg the wrist's bias may read at the sensor's turn
        self._strikes = 0
        self.difference = 0.0           # kg, the last comparison (expected - scale)
        # how close the pour came to the rules: the largest |difference| (kg) and the least
        # share the scale showed of what should show once ``low_from`` should
        self.widest = 0.0
        self.lowest_share = math.inf
        self.most_turned = 0.0          # kg, the largest allowance for the wrist's bias

    @property
    def outflow(self) -> float:
        """kg left the bottle, by the wrist (its window's mean)."""
        return self._outflow

    @property
    def view_time(self) -> float | None:
        """s, the time :attr:`outflow` describes: the mean stamp of the wrist's window (a
        window's mean trails its newest reading by half the window), None before any."""
        if not self._left:
            return None
        return float(np.mean([s for s, _ in self._left]))

    def wrist(self, stamp: float, left: float) -> None:
        """A wrist reading as the kg that had left the bottle when it was stamped
        ``stamp`` s (the rest weighing less the mass it reads, :mod:`.feed`)."""
        self._left.append((stamp, float(left)))
        while self._left and self._left[0][0] < stamp - self.p.wrist_window:
            self._left.popleft()
        self._outflow = float(np.mean([x for _, x in self._left]))

    def advance(self, t: float, not_landed: float, turn: float = 0.0) -> None:
        """To ``t`` s; ``not_landed`` kg is what the model says had left the bottle by
        :attr:`view_time` but not landed by ``t`` (its liquid in flight then, less what landed
        since: the wrist's view is older than ``t``, by half its window and the readings'
        transport, and on a rising flow that age alone read 4 g low through ROS).

        ``turn`` rad is the angle gravity has turned through in the sensor's frame since the
        bottle was weighed at rest, at :attr:`view_time`. A bias of the force stays in the
        sensor's frame while the weight turns in it, so the norm the outflow is read from
        moves by up to ``|bias| 2 sin(turn / 2)``: the FT150 zeroed on 16 readings of 0.08 N
        keeps about 0.02 N on each axis, and through ROS that made 7.4 g "should show" on the
        scale before any flow (docs/results.md, 2026-12-24). The comparison allows
        ``wrist_bias`` of it. The bias is not estimated from the readings' components across
        gravity instead: each mrad by which the sensor's mounting, or the wrist's stamp
        against the joint states' (1 ms at 1 rad/s), is off puts 0.009 N of the payload's
        9 N there."""
        self._turned = self.p.wrist_bias * 2.0 * math.sin(min(abs(turn), math.pi) / 2) / GRAVITY
        self.most_turned = max(self.most_turned, self._turned)
        arrived = max(self._outflow - not_landed, 0.0)
        if self._time is not None and t > self._time:
            dt, (slow, fast) = t - self._time, self._expected
            self._expected = (lag_step(slow, arrived, dt, self.lags[0]),
                              lag_step(fast, arrived, dt, self.lags[1]))
        self._time = t

    def scale(self, stamp: float, reading: float, model: tuple[float, float]) -> Fault | None:
        """Compare at a scale reading (kg as published). ``model`` is the least and the most
        kg the liquid model (flow factor 1) says the scale shows, over its timing's
        uncertainty (:data:`MODEL_TIMING`). Of two sensors that disagree, the one reading less
        is named (a frozen, stalled or miscalibrated sensor and a stream beside the glass all
        read low), unless the model holds it and not the other (:func:`_odd_one`)."""
        seen = reading - self.tare
        least, most = self._expected
        # below what the slowest scale shows, or above the fastest's (0 within)
        self.difference = least - seen if seen < least else min(most - seen, 0.0)
        self.widest = max(self.widest, abs(self.difference))
        if least >= self.p.low_from:
            self.lowest_share = min(self.lowest_share, seen / least)
        allowed = (self.p.disagreement + self._turned
                   + self.p.disagreement_share * max(least, seen))
        # low: only once the wrist's view is well above its noise (through ROS it read
        # 6.2 g at the onset of a healthy pour before the scale showed anything) and above
        # what its bias may read turned (6 g at 100 deg; not taken off: a scale reading half
        # was then named 9.7 g over 80 g instead of 5 g)
        low = least >= self.p.low_from and seen < (1.0 - self.p.low_share) * least
        if abs(self.difference) <= allowed and not low:
            self._strikes = 0
            return None
        self._strikes += 1
        if (self._strikes < 2 and abs(self.difference) <= 1.5 * allowed
                and not (low and self.difference > self.p.disagreement)):
            return None                   # one reading beyond: again at the next
        expected = (least if seen < least else most)
        odd = _odd_one(seen, expected, model, self.p.disagreement)
        bound = (f'at most {allowed * 1000:.1f} g apart' if abs(self.difference) > allowed
                 else f'it may show at most {self.p.low_share:.0%} less')
        should = (f'{least * 1000:.1f} g' if most - least < 5e-5 else
                  f'{least * 1000:.1f}-{most * 1000:.1f} g, the scale\'s lag '
                  f'{self.lags[1]:.3f}-{self.lags[0]:.3f} s')
        return Fault(odd, f'the wrist sensor and the glass scale disagree: '
                     f'{self._outflow * 1000:.1f} g left the bottle (about '
                     f'{should} should show on the scale), the scale '
                     f'shows {seen * 1000:.1f} g ({bound}; the model says '
                     f'{model[0] * 1000:.1f}-{model[1] * 1000:.1f} g: the {odd} is taken to '
                     f'be wrong)', stamp)

    def margins(self) -> str:
        """How close the readings came to the rules (a sentence, for the log: what a lab
        tunes ``disagreement`` and ``low_share`` by)."""
        share = ('never' if math.isinf(self.lowest_share) else
                 f'at least {self.lowest_share:.0%} of it')
        return (f'the wrist and the scale were at most {self.widest * 1000:.1f} g apart '
                f'(the rule {self.p.disagreement * 1000:.0f} g plus '
                f'{self.p.disagreement_share:.0%}, and up to {self.most_turned * 1000:.1f} g '
                f'for the wrist\'s bias as it turned); once {self.p.low_from * 1000:.0f} g '
                f'should show, the scale showed {share} (the rule: '
                f'{1 - self.p.low_share:.0%})')


def _odd_one(seen: float, expected: float, model: tuple[float, float],
             slack: float) -> str:
    """The sensor to name when the scale's ``seen`` kg and the wrist's ``expected`` kg
    disagree: the one reading less, unless the ``model``'s span (kg, least and most, widened
    by ``slack`` kg) holds it and not the other. At an onset the model alone is no judge: 55
    ms of its timing are 5 g of a 100 g/s flow, and on the in-process cell it said 6.1 g where
    a half-reading scale showed 5.8 g of 11.6 g."""
    low, high = ('scale', 'wrist') if seen < expected else ('wrist', 'scale')
    low_kg, high_kg = sorted((seen, expected))
    least, most = model[0] - slack, model[1] + slack
    if least <= low_kg <= most and not least <= high_kg <= most:
        return high
    return low


#: s either side of the model's time over which its view of the scale is taken (its span)
MODEL_TIMING = 0.15
#: the scale may lag this many of its lag's spreads more or less than believed
LAG_SPREADS = 2.0


class TrackingCheck:
    """The arm's joint states against the commanded motion (module docstring)."""

    def __init__(self, tolerance: float, joint_names) -> None:
        self.tolerance = tolerance
        self.joint_names = list(joint_names)
        self._strikes = 0

    def check(self, stamp: float, q: Array, commanded: Array) -> Fault | None:
        gap = np.abs(np.asarray(q) - np.asarray(commanded))
        if gap.max() <= self.tolerance:
            self._strikes = 0
            return None
        self._strikes += 1
        if self._strikes < 3:
            return None
        j = int(np.argmax(gap))
        return Fault('goals', f'the arm is not where it was commanded: {self.joint_names[j]} '
                     f'{math.degrees(gap[j]):.1f} deg off at {stamp:.2f} s (at most '
                     f'{math.degrees(self.tolerance):.1f} deg): its goals reach it late or '
                     f'not at all', stamp)
