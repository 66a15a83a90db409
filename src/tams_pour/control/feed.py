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
the weight). Masses kg, times s.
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
from .taken import TakenTimes
from .watchdog import Fault
from .wrist_weight import WristWeigher

__all__ = ['SensorFeed', 'bottle_centres', 'wrist_parameters']


def bottle_centres(seq: Host, q: Array) -> Array:
    """The held bottle's centre (k, 3) m in the world frame at joint positions ``q`` (k, 6):
    half its height below the mouth, on its axis."""
    mouth2centre = transform_from(np.eye(3), [0.0, 0.0, -seq.cell.bottle.height / 2])
    return (seq.mouths(q) @ mouth2centre)[:, :3, 3]


def wrist_parameters(control: ControlParameters, reading_noise: float, rest_error: float,
                     per_cycle: float) -> ControlParameters:
    """The controller's parameters for readings by the wrist: no lag (the sensor weighs the
    bottle itself, no load cell's filter between), the noise of a cycle's mean of
    ``per_cycle`` readings each ``reading_noise`` kg, the tare's error the rest weighing's
    (``rest_error`` kg; at least a tenth of a gram)."""
    return dataclasses.replace(control, scale_lag=0.0, lag_spread=0.0,
                               scale_noise=reading_noise / math.sqrt(max(per_cycle, 1.0)),
                               tare_spread=max(rest_error, 1e-4))


class SensorFeed:
    """One pour's sensor readings, cycle by cycle (module docstring).

    Parameters
    ----------
    seq : Host
    guard : PourGuard
    by_wrist : bool
        The controller closes on the wrist (else on the scale).
    scale_period : float, s
    rest_force : float, N
        The wrist's force with the bottle at rest before the pour.
    executed : list
        The execution's record of executed joint states: (t (n,), q (n, 6), qd (n, 6)) rows
        are appended.
    """

    def __init__(self, seq: Host, guard: PourGuard, by_wrist: bool, scale_period: float,
                 tare: float, rest_force: float, executed: list) -> None:
        self.seq, self.guard, self.by_wrist = seq, guard, by_wrist
        self.scale_taken = TakenTimes(scale_period)
        self.tare = tare
        self.rest_mass = rest_force / GRAVITY
        self.weigher = WristWeigher(lambda q: bottle_centres(seq, q))
        self.executed = executed
        self.fed: list[tuple[float, float]] = []    # (s of the plan, kg) the controller got

    def take(self, now: float, t0: float, shadow: Stream, compare: bool
             ) -> tuple[list[Fault], float | None, float]:
        """What arrived since the last cycle, into the watchdogs (``shadow`` the controller's
        liquid as it stood at the last cycle; the scale compared with the wrist if
        ``compare``, and only on a pour closed on the scale). Returns the scale's faults, the
        controller's reading (kg as it closes on it, or None) and its time (s of the plan,
        ``t0`` its start on the clock)."""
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
        for reading in weighed:
            guard.weighed(reading.stamp, reading.weight)
        guard.advance(now, now - t0, shadow)
        faults = []
        rows = seq.scale.readings_after(guard.newest['scale'])
        taken = t0
        for stamp, value in rows:
            taken = self.scale_taken.taken(stamp)
            fault = guard.scale(stamp, value, compare and not self.by_wrist)
            if fault is not None:
                faults.append(fault)
        if self.by_wrist:
            if not weighed:
                return faults, None, math.nan
            left = self.rest_mass - float(np.mean([w.mass for w in weighed]))
            at = float(np.mean([w.stamp for w in weighed])) - t0
            self.fed.append((at, left))
            return faults, left, at
        if not rows:
            return faults, None, math.nan
        value = rows[-1][1]
        self.fed.append((taken - t0, value - self.tare))
        return faults, value, taken - t0
