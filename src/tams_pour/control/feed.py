"""What the sensors gave in one control cycle of an amount pour: into the watchdogs, and the
reading the controller closes on (the scale's, or the wrist's).

Each cycle takes the wrist readings and the joint states that arrived: the joint states go
to the execution's record (the executed motion) and to the
:class:`~tams_pour.control.wrist_weight.WristWeigher`, which weighs the wrist readings once
the joint states cover them; the weighed ones go to the cross-check. Then the scale's
readings, into the frozen check and the cross-check. The controller's reading is the newest
scale reading at the time it was taken (:class:`~tams_pour.control.taken.TakenTimes`), or,
closed on the wrist, the mean of the cycle's weighed readings as kg that left the bottle
(rest weighing less the mass now) at their mean stamp: a glass that stands on no scale, as in
the bartender's other glasses (thesis table 4.1 gives the FT sensor as the other source of
the weight).

Until the bottle comes within :data:`~tams_pour.control.amount.UPRIGHT_MARGIN` of its onset,
nothing can have left it, and the wrist's readings fit the zero's bias and the full bottle
(:meth:`~tams_pour.control.wrist_weight.WristWeigher.learn`); from then on every reading is
weighed with the bias off, for the cross-check as for the controller, and the controller's
fill is the fitted one (:attr:`SensorFeed.reweighed`): on the simulated cell, zeroed like the
lab's, the rest weighing was up to 5 g off by the bias, and a scale-closed pour 3.6 g over for
it. Masses kg, times s.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..geometry.transforms import Array, transform_from
from ..liquid.model import GRAVITY
from ..liquid.stream import Stream
from .amount import Host
from .controller import ControlParameters
from .guard import PourGuard
from .payload import GRAVITY_VECTOR
from .taken import TakenTimes
from .watchdog import Fault
from .wrist_weight import RestWeighing, Weighed, WristWeigher

__all__ = ['SensorFeed', 'bottle_centres', 'wrist_parameters']


def bottle_centres(seq: Host, q: Array) -> Array:
    """The held bottle's centre (k, 3) m in the world frame at joint positions ``q`` (k, 6):
    half its height below the mouth, on its axis."""
    mouth2centre = transform_from(np.eye(3), [0.0, 0.0, -seq.cell.bottle.height / 2])
    return (seq.mouths(q) @ mouth2centre)[:, :3, 3]


def sensor_rotations(seq: Host, q: Array) -> Array:
    """The wrist sensor's frame (the FT150's, its forces are in) in the world frame (k, 3, 3)
    at joint positions ``q`` (k, 6)."""
    base2sensor = seq.pourer.kin.fk(np.atleast_2d(q), seq.cell.frame('ft150'))
    return seq.world2base[:3, :3] @ base2sensor[:, :3, :3]


def wrist_parameters(control: ControlParameters, reading_noise: float, rest_error: float,
                     per_cycle: float) -> ControlParameters:
    """The controller's parameters for readings by the wrist: no lag (the sensor weighs the
    bottle itself, no load cell's filter between), the noise of a cycle's mean of
    ``per_cycle`` readings each ``reading_noise`` kg, the tare's error the rest weighing's
    (``rest_error`` kg; at least a tenth of a gram)."""
    return dataclasses.replace(control, scale_lag=0.0, lag_spread=0.0,
                               scale_noise=reading_noise / math.sqrt(max(per_cycle, 1.0)),
                               tare_spread=max(rest_error, 1e-4))


#: kg, the most the fit over the approach may move the weighed fill (a bias of 0.02 N an axis
#: moves it by up to 3.5 g)
MOST_REWEIGHED = 0.01


class SensorFeed:
    """One pour's sensor readings, cycle by cycle (module docstring).

    Parameters
    ----------
    seq : Host
    guard : PourGuard
    by_wrist : bool
        The controller closes on the wrist (else on the scale).
    scale_period : float, s
    tare : float, kg
        The scale before the pour.
    rest : RestWeighing
        The bottle weighed at rest before the pour, the arm at ``q_home`` (6,) rad.
    executed : list
        The execution's record of executed joint states: (t (n,), q (n, 6), qd (n, 6)) rows
        are appended.
    """

    def __init__(self, seq: Host, guard: PourGuard, by_wrist: bool, scale_period: float,
                 tare: float, rest: RestWeighing, q_home: Array, executed: list) -> None:
        self.seq, self.guard, self.by_wrist = seq, guard, by_wrist
        self.scale_taken = TakenTimes(scale_period)
        self.tare = tare
        self.rest_mass = rest.weight / GRAVITY
        self.weigher = WristWeigher(lambda q: bottle_centres(seq, q),
                                    lambda q: sensor_rotations(seq, q))
        # the rest weighing is the first of the full bottle's readings the bias is fitted to
        pull = sensor_rotations(seq, q_home)[0].T @ GRAVITY_VECTOR
        self.weigher.learn([Weighed(math.nan, rest.force, pull, True)], rest.count)
        self._full = True              # nothing has left the bottle yet (:meth:`take`)
        # kg the fit over the approach found the full bottle heavier than the rest weighing
        # (None: not fitted)
        self.reweighed: float | None = None
        self.executed = executed
        # (s of the plan, kg above the tare) of the scale's newest reading each cycle, whatever
        # the pour closes on (the learning replays the pour against them)
        self.fed: list[tuple[float, float]] = []

    def _left(self, reading: Weighed) -> float:
        """kg that had left the bottle at ``reading``: the full bottle less its mass, both
        with the fitted bias off (until it is fitted: the rest weighing less the mass)."""
        w = self.weigher
        full = self.rest_mass if w.full_mass is None else w.full_mass
        return full - w.mass(reading)

    def _approach_ended(self) -> None:
        """The fit over the approach is final: say it, and keep its full bottle (a larger
        change than :data:`MOST_REWEIGHED` is taken as the fit's failure, not the fill's)."""
        w = self.weigher
        if w.full_mass is None:
            self.seq._progress(f'the wrist\'s zero bias could not be fitted over the approach '
                               f'(its error {w.bias_error:.3f} N): weighed with it in')
            return
        change = w.full_mass - self.rest_mass
        self.seq._progress(f'the wrist\'s zero bias fitted over the approach: '
                           f'{np.round(w.bias, 3).tolist()} N (standard error '
                           f'{w.bias_error:.3f} N), the full bottle {change * 1000:+.1f} g from '
                           f'the rest weighing' + ('' if abs(change) <= MOST_REWEIGHED else
                                                   ': too far, the rest weighing is kept'))
        if abs(change) <= MOST_REWEIGHED:
            self.reweighed = change

    def take(self, now: float, t0: float, shadow: Stream, compare: bool, full: bool
             ) -> tuple[list[Fault], float | None, float]:
        """What arrived since the last cycle, into the watchdogs (``shadow`` the controller's
        liquid as it stood at the last cycle; the scale compared with the wrist if
        ``compare``, and only on a pour closed on the scale). While ``full`` (nothing can have
        left the bottle yet; once False, never again) the wrist's readings teach the weigher
        the bias; the cross-check and the wrist's reading then have it off. Returns the
        scale's faults, the controller's reading (kg as it closes on it, or None) and its time
        (s of the plan, ``t0`` its start on the clock)."""
        seq, guard = self.seq, self.guard
        for stamp, force in seq.wrist.readings_after(guard.newest['wrist']):
            guard.wrist(stamp)
            self.weigher.reading(stamp, force)
        t, q, qd = seq.arm.recorded()
        if len(t):
            self.executed.append((t, q, qd))
            self.weigher.joints(t, q, qd)
        joints = seq.arm.latest()
        if joints is not None:
            guard.joints(joints.stamp)
        weighed = self.weigher.weighed()
        if self._full:
            self.weigher.learn(weighed)
            if not full:
                self._approach_ended()
        self._full = self._full and full
        lefts = [self._left(reading) for reading in weighed]
        for reading, left in zip(weighed, lefts):
            guard.weighed(reading.stamp, left)
        guard.advance(now, now - t0, shadow)
        faults = []
        rows = seq.scale.readings_after(guard.newest['scale'])
        taken = t0
        for stamp, value in rows:
            taken = self.scale_taken.taken(stamp)
            fault = guard.scale(stamp, value, compare and not self.by_wrist)
            if fault is not None:
                faults.append(fault)
        if rows:
            self.fed.append((taken - t0, rows[-1][1] - self.tare))
        if self.by_wrist:
            if not weighed:
                return faults, None, math.nan
            return (faults, float(np.mean(lefts)),
                    float(np.mean([w.stamp for w in weighed])) - t0)
        if not rows:
            return faults, None, math.nan
        return faults, rows[-1][1], taken - t0
