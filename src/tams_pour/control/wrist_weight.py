"""The held payload's mass from the wrist sensor on a moving arm (thesis table 4.1: the FT
sensor as a source of the weight), for the cross-check and for a pour closed on the wrist.

The sensor reads F = m R^T (g - a) + b in its frame (R its orientation in the world, b the
bias its zero left; :mod:`.payload`): on the pouring motions the bottle's centre accelerates
by up to a few tenths of m/s², which read as grams of liquid leaving or coming back (0.2 m/s²
on 0.8 kg: 16 g). :class:`WristWeigher` takes that off: it keeps the executed joint states
(the driver's, as recorded), and for a reading stamped t it takes q and q̇ interpolated at t
and q̈ as the change of q̇ over ±:data:`ACCELERATION_WINDOW` (a difference of neighbouring
states would pass the driver's velocity noise on at 500 Hz), the centre's acceleration a from
them, and the mass as |F - b| / |g - a|. A reading is weighed once the joint states cover
t + the window; one they do not cover within :data:`UNCOVERED_AFTER` (the joint states
stopped) is weighed as at rest and said to be.

The bias
--------
The FT150 zeroed on 16 readings of 0.08 N keeps about 0.02 N on each axis. At rest it is part
of the weighed fill and drops out of a difference; but it stays in the sensor's frame while
gravity turns in it, and at a tilt of 100 degrees it reads as 3-5 g of liquid (against the
scale's tenth of a gram). While the bottle turns with nothing leaving it (the approach, up to
:data:`~tams_pour.control.amount.UPRIGHT_MARGIN` below the onset), m is constant and every
reading is linear in (m, b): :meth:`WristWeigher.learn` fits them by least squares over those
readings and the rest weighing's mean (hand-written: four unknowns, normal equations
accumulated per reading), and the bias is taken once its standard error (from the fit's own
residuals) is below :data:`BIAS_TAKEN` on every axis. The fitted m is also the better weighing
of the fill: at rest, the bias along gravity is inseparable from the weight (3.5 g at
0.035 N); turned, it is not (:mod:`.feed` gives it to the controller before the flow). In ten
zeros drawn with 0.02 N an axis, nothing leaving while the sensor turned 92 degrees read as
0.4 g rms left (at most 0.8 g) with the fit, 3.1 g (at most 8.4 g) without
(``test/control/test_wrist_weight.py``). An error of the sensor's mounting of 1 mrad puts 0.009 N of
the weight across gravity, which such a fit takes partly for bias; the simulated cell has
none.

What it leaves: the liquid moving inside the bottle (its centre shifting, sloshing) and the
jet's reaction. Units: s, kg, N, m/s².
"""
from __future__ import annotations

import collections
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import Array
from .payload import GRAVITY_VECTOR, centre_acceleration

__all__ = ['ACCELERATION_WINDOW', 'UNCOVERED_AFTER', 'BIAS_TAKEN', 'RestWeighing', 'Weighed',
           'WristWeigher']

#: s either side of a reading over which the joint velocities' change gives q̈
ACCELERATION_WINDOW = 0.02
#: s a reading waits for joint states that cover it before it is weighed as at rest
UNCOVERED_AFTER = 0.25
#: s of joint states kept (a reading waits at most UNCOVERED_AFTER)
KEPT = 2.0
#: N, the largest standard error on an axis at which the fitted bias is taken
BIAS_TAKEN = 0.01
#: the normal equations' largest condition number solved (a turn of a few degrees)
MOST_CONDITION = 1e6
#: N, the least noise a reading is taken to have (the FT150's rounding to 0.2 N alone)
LEAST_NOISE = 0.2 / math.sqrt(12.0)


@dataclass(frozen=True)
class RestWeighing:
    """The bottle weighed at rest before a pour: the fill (kg), the wrist's mean force (3,) N
    over ``count`` readings ``period`` s apart, one reading's noise (kg: the spread of the
    forces' norms)."""

    fill: float
    force: Array
    count: int
    period: float
    noise: float

    @property
    def weight(self) -> float:
        """N, the norm of the mean force."""
        return float(np.linalg.norm(self.force))

    @property
    def error(self) -> float:
        """kg, the standard error of the weighing."""
        return self.noise / math.sqrt(max(self.count, 1))


@dataclass(frozen=True)
class Weighed:
    """One wrist reading to weigh: its stamp (s), force (3,) N, what the payload's kilogram
    pulls with in the sensor frame (3,) N/kg (R^T (g - a)), and whether the joint states
    covered it (else it was taken as at rest)."""

    stamp: float
    force: Array
    pull: Array
    compensated: bool


class WristWeigher:
    """Wrist readings to payload masses, compensated by the executed joint states (module
    docstring).

    Parameters
    ----------
    centres : callable, q (k, 6) rad -> (k, 3) m
        The payload's centre of mass in the world frame at joint positions.
    sensor_rotations : callable, q (k, 6) rad -> (k, 3, 3)
        The orientation of the frame the forces are in, in the world frame.
    """

    def __init__(self, centres: Callable[[Array], Array],
                 sensor_rotations: Callable[[Array], Array]) -> None:
        self.centres, self.sensor_rotations = centres, sensor_rotations
        self._t = np.zeros(0)
        self._q = np.zeros((0, 6))
        self._qd = np.zeros((0, 6))
        self._waiting: collections.deque[tuple[float, Array]] = collections.deque()
        self.uncovered = 0                  # readings weighed as at rest
        # the normal equations of F = m pull + b over the readings learnt from
        self._normal = np.zeros((4, 4))
        self._moment = np.zeros(4)
        self._square = 0.0
        self._rows = 0
        self.bias = np.zeros(3)             # N, the zero's bias once taken
        self.full_mass: float | None = None    # kg, the payload the fit found
        self.bias_error = math.inf          # N, the last fit's largest standard error on an axis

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
            q = self._interpolated(self._q, [stamp]) if len(self._t) else None
            a = self._acceleration(stamp, q[0]) if covered and q is not None else np.zeros(3)
            self.uncovered += not covered
            rotation = self.sensor_rotations(q)[0] if q is not None else np.eye(3)
            out.append(Weighed(stamp, force, rotation.T @ (GRAVITY_VECTOR - a), covered))
        return out

    def learn(self, readings: list[Weighed], count: int = 1) -> None:
        """Readings of the payload at its full mass (nothing has left it), each the mean of
        ``count`` (the rest weighing's: its weight in the fit), into the fit of the mass and
        the bias (module docstring). Readings weighed as at rest without joint states that
        cover them are left out: their pull is a guess."""
        for r in readings:
            if not r.compensated:
                continue
            rows = np.hstack([r.pull[:, None], np.eye(3)])          # (3, 4)
            self._normal += count * rows.T @ rows
            self._moment += count * rows.T @ r.force
            self._square += count * float(r.force @ r.force)
            self._rows += 3 * count
        # before the bottle has turned, the bias along gravity and the mass are one unknown
        if self._rows < 3 * 20 or np.linalg.cond(self._normal) > MOST_CONDITION:
            return
        inverse = np.linalg.inv(self._normal)
        solution = inverse @ self._moment
        residual = self._square - float(solution @ self._moment)     # |F - A x|²
        variance = max(residual / (self._rows - 4), LEAST_NOISE ** 2)
        self.bias_error = float(np.sqrt(variance * np.diag(inverse)[1:]).max())
        if self.bias_error <= BIAS_TAKEN:
            self.full_mass, self.bias = float(solution[0]), solution[1:]

    def mass(self, reading: Weighed) -> float:
        """kg of the payload at ``reading``, less the bias once taken: |F - b| / |g - a|."""
        return float(np.linalg.norm(reading.force - self.bias) / np.linalg.norm(reading.pull))

    def _acceleration(self, stamp: float, q: Array) -> Array:
        """The centre's acceleration (3,) m/s² at ``stamp`` s, world frame, the joints there
        at ``q`` (6,) rad (joint states around it needed)."""
        h = ACCELERATION_WINDOW
        before, now, after = self._interpolated(self._qd, [stamp - h, stamp, stamp + h])
        return centre_acceleration(self.centres, q, now, (after - before) / (2.0 * h))

    def _interpolated(self, values: Array, at) -> Array:
        return np.column_stack([np.interp(at, self._t, values[:, j]) for j in range(6)])

