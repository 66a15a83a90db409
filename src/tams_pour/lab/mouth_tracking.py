"""The bottle mouth from the motion-capture rigid body, and whether the body is tracked.

The motion-capture driver publishes the pose of the rigid body (the markers' case on the
bottle); the recording contract (docs/recording_format.md) wants the bottle *mouth*, the
centre of its top opening with the bottle axis as local +z. The two differ by a fixed offset,
``body2mouth``, measured once (``rosrun tams_pour calibrate mouth``, :mod:`.calibration`) and
kept in a YAML file (:func:`load_mouth_offset`).

A tracking loss is reported, never bridged: a driver that loses the body either stops
publishing or publishes NaN (mocap_optitrack and vrpn_client_ros do one or the other), and
:class:`TrackingMonitor` turns both into a state with its reason. Times in seconds, poses
(4, 4) in metres.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np
import yaml

from ..errors import ConfigError
from ..files import write_text_atomic
from ..geometry.transforms import Array, check_transform
from .calibration import read_transform_yaml, transform_yaml

__all__ = ['load_mouth_offset', 'save_mouth_offset', 'TrackingMonitor', 'TrackingState']


def load_mouth_offset(path: str) -> Array:
    """body2mouth (4, 4) from a YAML file (``translation`` [x, y, z] m, ``rotation``
    [x, y, z, w]); raises ConfigError naming the file and the reason."""
    try:
        _, _, offset = read_transform_yaml(path)
        return check_transform(offset, f'{path}: the mouth offset')
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as err:
        raise ConfigError(f'{path}: not a mouth offset (needs translation [x, y, z] and '
                          f'rotation [x, y, z, w]): {err}') from err


def save_mouth_offset(path: str, body2mouth: Array, body: str, comment: str) -> None:
    """Write body2mouth (4, 4) atomically, in the format :func:`load_mouth_offset` reads."""
    write_text_atomic(path, transform_yaml(body, 'bottle_mouth', body2mouth, comment))


@dataclass(frozen=True)
class TrackingState:
    """``tracked``; ``reason`` why not ('' when tracked); ``rate`` Hz of the poses' stamps over
    the last second; ``gap`` s, by the stamps, of the last loss if it ended within the last
    second (nan otherwise)."""

    tracked: bool
    reason: str
    rate: float
    gap: float = math.nan

    def line(self) -> str:
        if not self.tracked:
            return f'LOST: {self.reason}'
        back = '' if math.isnan(self.gap) else f' (back after a gap of {self.gap:.2f} s)'
        return f'tracked, {self.rate:.0f} Hz{back}'


class TrackingMonitor:
    """Whether the rigid body is tracked: a pose within ``timeout`` s, finite.

    Arrival times (``now``) decide whether the body is tracked: that is what the recorder sees.
    The poses' own stamps give the rate and a gap's length: after a backlog, arrivals bunch
    and would read as a rate the body never had. :meth:`deadline` is when the state turns lost
    if nothing arrives, for a caller's watchdog (a status evaluated only when poses arrive
    cannot say that they stopped).
    """

    def __init__(self, timeout: float = 0.1) -> None:
        if not timeout > 0:
            raise ValueError(f'tracking timeout: must be > 0 s, got {timeout}')
        self.timeout = timeout
        self._last: float | None = None          # arrival of the last finite pose
        self._last_stamp = math.nan
        self._nan = False
        self._stamps: collections.deque[float] = collections.deque()
        self._gap = (math.nan, -math.inf)        # (length s, when it ended: arrival s)

    def pose(self, now: float, world2body: Array, stamp: float | None = None) -> bool:
        """A pose stamped ``stamp`` (default ``now``) arrived at ``now``; returns whether it is
        usable (finite)."""
        stamp = now if stamp is None else stamp
        finite = bool(np.all(np.isfinite(world2body)))
        lost = self._nan or (self._last is not None and now - self._last > self.timeout)
        self._nan = not finite
        if not finite:
            return False
        if lost and not math.isnan(self._last_stamp):
            self._gap = (stamp - self._last_stamp, now)
        self._last, self._last_stamp = now, stamp
        if self._stamps and stamp < self._stamps[-1]:
            self._stamps.clear()                 # the driver's clock went back: start again
        self._stamps.append(stamp)
        while self._stamps[0] < stamp - 1.0:
            self._stamps.popleft()
        return True

    def deadline(self) -> float:
        """The arrival time (s) past which, with no pose, the body counts as lost (inf before
        the first pose)."""
        return math.inf if self._last is None else self._last + self.timeout

    def state(self, now: float) -> TrackingState:
        stamps = self._stamps
        span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
        rate = (len(stamps) - 1) / span if span > 0 else float(len(stamps))
        if self._nan:
            return TrackingState(False, 'the driver sends NaN (the body is not seen)', rate)
        if self._last is None:
            return TrackingState(False, 'no pose yet', 0.0)
        age = now - self._last
        if age > self.timeout:
            return TrackingState(False, f'no pose for {age:.2f} s', rate)
        length, ended = self._gap
        return TrackingState(True, '', rate, length if now - ended <= 1.0 else math.nan)
