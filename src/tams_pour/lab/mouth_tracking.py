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
    """``tracked``; ``reason`` why not ('' when tracked); ``rate`` Hz of the last second."""

    tracked: bool
    reason: str
    rate: float

    def line(self) -> str:
        return (f'tracked, {self.rate:.0f} Hz' if self.tracked
                else f'LOST: {self.reason}')


class TrackingMonitor:
    """Whether the rigid body is tracked: a pose within ``timeout`` s, finite."""

    def __init__(self, timeout: float = 0.1) -> None:
        if not timeout > 0:
            raise ValueError(f'tracking timeout: must be > 0 s, got {timeout}')
        self.timeout = timeout
        self._last: float | None = None
        self._nan = False
        self._stamps: list[float] = []

    def pose(self, now: float, world2body: Array) -> bool:
        """A pose arrived at ``now``; returns whether it is usable (finite)."""
        finite = bool(np.all(np.isfinite(world2body)))
        self._nan = not finite
        if finite:
            self._last = now
            self._stamps.append(now)
            while self._stamps and self._stamps[0] < now - 1.0:
                self._stamps.pop(0)
        return finite

    def state(self, now: float) -> TrackingState:
        recent = [s for s in self._stamps if s >= now - 1.0]
        rate = float(len(recent))
        if self._nan:
            return TrackingState(False, 'the driver sends NaN (the body is not seen)', rate)
        if self._last is None:
            return TrackingState(False, 'no pose yet', 0.0)
        age = now - self._last
        if age > self.timeout:
            return TrackingState(False, f'no pose for {age:.2f} s', rate)
        return TrackingState(True, '', rate)
