"""The held payload's mass from the wrist sensor on a moving arm (thesis table 4.1: the FT
sensor as a source of the weight), for the cross-check and for a pour closed on the wrist.

The sensor reads m (g - a) (:mod:`.payload`): on the pouring motions the bottle's
centre accelerates by up to a few tenths of m/s², which read as grams of liquid leaving or
coming back (0.2 m/s² on 0.8 kg: 16 g). :class:`WristWeigher` takes that off: it keeps the
executed joint states (the driver's, as recorded), and for a reading stamped t it takes q and
q̇ interpolated at t and q̈ as the change of q̇ over ±:data:`ACCELERATION_WINDOW` (a
difference of neighbouring states would pass the driver's velocity noise on at 500 Hz), the
centre's acceleration a from them, and the mass as |F| / |g - a| (the norm: the sensor's
orientation drops out, and with it the mounting's error). A reading is weighed once the joint
states cover t + the window; one they do not cover within :data:`UNCOVERED_AFTER` (the joint
states stopped) is weighed as at rest and said to be.

What it leaves: the zero's bias turning with the sensor (up to ``wrist_bias`` 2 sin(turn/2),
:class:`~tams_pour.control.watchdog.FlowCrossCheck`), the liquid moving inside the bottle and
the jet's reaction. Units: s, kg, N, m/s².
"""
from __future__ import annotations

import collections
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import Array
from .payload import GRAVITY_VECTOR, centre_acceleration

__all__ = ['ACCELERATION_WINDOW', 'UNCOVERED_AFTER', 'Weighed', 'WristWeigher']

#: s either side of a reading over which the joint velocities' change gives q̈
ACCELERATION_WINDOW = 0.02
#: s a reading waits for joint states that cover it before it is weighed as at rest
UNCOVERED_AFTER = 0.25
#: s of joint states kept (a reading waits at most UNCOVERED_AFTER)
KEPT = 2.0


@dataclass(frozen=True)
class Weighed:
    """One wrist reading weighed: its stamp (s), the payload's mass (kg), the acceleration
    (m/s², world frame) taken off, and whether the joint states covered it."""

    stamp: float
    mass: float
    acceleration: Array
    compensated: bool

    @property
    def weight(self) -> float:
        """N, what the payload would weigh at rest."""
        return self.mass * float(np.linalg.norm(GRAVITY_VECTOR))


class WristWeigher:
    """Wrist readings to payload masses, compensated by the executed joint states.

    Parameters
    ----------
    centres : callable, q (k, 6) rad -> (k, 3) m
        The payload's centre of mass in the world frame at joint positions.
    """

    def __init__(self, centres: Callable[[Array], Array]) -> None:
        self.centres = centres
        self._t = np.zeros(0)
        self._q = np.zeros((0, 6))
        self._qd = np.zeros((0, 6))
        self._waiting: collections.deque[tuple[float, Array]] = collections.deque()
        self.uncovered = 0                  # readings weighed as at rest

    def joints(self, t: Array, q: Array, qd: Array) -> None:
        """Executed joint states: stamps (n,) s, positions (n, 6) rad, velocities (n, 6)
        rad/s, newer than those given before."""
        if len(t) == 0:
            return
        keep = self._t >= t[-1] - KEPT
        self._t = np.concatenate([self._t[keep], np.asarray(t, dtype=float)])
        self._q = np.vstack([self._q[keep], q])
        self._qd = np.vstack([self._qd[keep], qd])

    def reading(self, stamp: float, force: Array) -> None:
        """A wrist force (3,) N stamped ``stamp`` s; weighed by :meth:`weighed`."""
        self._waiting.append((float(stamp), np.asarray(force, dtype=float)))

    def weighed(self) -> list[Weighed]:
        """The readings weighed since the last call, oldest first: those the joint states
        cover, and those that waited longer than :data:`UNCOVERED_AFTER` for them."""
        out = []
        newest_joint = self._t[-1] if len(self._t) else -np.inf
        while self._waiting:
            stamp, force = self._waiting[0]
            # (before the first state kept, the arm is taken to have stood there)
            covered = stamp + ACCELERATION_WINDOW <= newest_joint
            if not covered and self._waiting[-1][0] - stamp < UNCOVERED_AFTER:
                break
            self._waiting.popleft()
            a = self.acceleration(stamp) if covered else np.zeros(3)
            self.uncovered += not covered
            out.append(Weighed(stamp, mass_of(force, a), a, covered))
        return out

    def acceleration(self, stamp: float) -> Array:
        """The centre's acceleration (3,) m/s² at ``stamp`` s, world frame (joint states
        around it needed)."""
        h = ACCELERATION_WINDOW
        q = self._interpolated(self._q, [stamp])[0]
        before, now, after = self._interpolated(self._qd, [stamp - h, stamp, stamp + h])
        return centre_acceleration(self.centres, q, now, (after - before) / (2.0 * h))

    def _interpolated(self, values: Array, at) -> Array:
        return np.column_stack([np.interp(at, self._t, values[:, j]) for j in range(6)])


def mass_of(force: Array, acceleration: Array) -> float:
    """kg of a payload reading ``force`` (3,) N while its centre accelerates by
    ``acceleration`` (3,) m/s²: |F| / |g - a|."""
    return float(np.linalg.norm(force) / np.linalg.norm(GRAVITY_VECTOR - acceleration))
