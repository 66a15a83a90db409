"""The cell's weight sensors as a real lab's drivers deliver them (thesis table 4.1, 8.3.1).

- :class:`KitchenScale`: the USB scale under the glass. Its load cell follows the load with a
  first-order lag (time constant ``lag``, seconds) as kitchen scales filter their reading; it
  reports at ``rate`` Hz in steps of ``resolution`` kg with Gaussian noise.
- :class:`ForceTorqueSensor`: the Robotiq FT150 on the wrist. It measures the static weight of
  the payload below it (bottle and liquid) in its own frame, plus a bias and noise, in steps of
  ``resolution`` N and N m. The gripper's own weight is calibrated out at rest, as the FT150's
  driver does after zeroing with the empty gripper; what remains is the payload and the bias
  (the drift since that zero). :meth:`ForceTorqueSensor.zero` is the driver's ``SET_ZERO``:
  the load then becomes the zero of the readings after (with the gripper empty, the bias goes; with
  the bottle held, its weight too). On a motion the payload's centre accelerates, and the
  sensor reads m (g - a) (:mod:`tams_pour.control.payload`); the caller passes a.

Both are deterministic for a given ``seed``. Masses in kg, forces in N, torques in N m, times
in seconds.
"""
from __future__ import annotations

import numpy as np

from ..cell.sensors import ForceTorqueParameters, ScaleParameters, lag_step, quantise
from ..control.payload import payload_force
from ..geometry.transforms import Array

__all__ = ['KitchenScale', 'ForceTorqueSensor', 'payload_wrench', 'ZERO_SAMPLES']

#: readings a zero is the mean of (its noise)
ZERO_SAMPLES = 16

class KitchenScale:
    """Reading of a load under a first-order lag, sampled at ``rate``.

    Parameters
    ----------
    parameters : ScaleParameters
    load : float, kg
        The load at the start (the reading starts settled on it).
    seed : int
    """

    def __init__(self, parameters: ScaleParameters, load: float, seed: int = 0) -> None:
        self.parameters = parameters
        self.filtered = float(load)
        self._rng = np.random.default_rng(seed)

    def advance(self, load: float, dt: float) -> None:
        """The load cell follows ``load`` (kg, constant over ``dt`` s)."""
        self.filtered = lag_step(self.filtered, float(load), dt, self.parameters.lag)

    def reading(self, filtered: float | None = None) -> float:
        """What the scale reports now (kg), or for the load cell at ``filtered`` kg (its value
        at the instant the scale took the reading, between two of the caller's steps)."""
        p = self.parameters
        value = self.filtered if filtered is None else filtered
        return float(quantise(value + self._rng.normal(0.0, p.noise), p.resolution))


def payload_wrench(world2sensor: Array, mass: float, sensor2centre: Array,
                   acceleration: Array | None = None) -> tuple[Array, Array]:
    """Force (3,) N and torque (3,) N m of a payload of ``mass`` kg with its centre of mass at
    ``sensor2centre`` (3,) m, both in the sensor frame posed at ``world2sensor`` (4, 4), its
    centre accelerating by ``acceleration`` (3,) m/s² in the world frame (None: at rest);
    gravity is -z of the world (:func:`~tams_pour.control.payload.payload_force`)."""
    world_force = payload_force(mass, np.zeros(3) if acceleration is None else acceleration)
    force = world2sensor[:3, :3].T @ world_force
    return force, np.cross(np.asarray(sensor2centre, dtype=float), force)


class ForceTorqueSensor:
    """The wrist sensor's reading of its payload (see the module docstring)."""

    def __init__(self, parameters: ForceTorqueParameters, seed: int = 0) -> None:
        self.parameters = parameters
        self._rng = np.random.default_rng(seed)
        self._zero = (np.zeros(3), np.zeros(3))        # subtracted from the raw readings
        self._raw: tuple[Array, Array] | None = None   # the last load read, bias in, no noise

    def reading(self, world2sensor: Array, mass: float, sensor2centre: Array,
                acceleration: Array | None = None) -> tuple[Array, Array]:
        """(force (3,) N, torque (3,) N m) as published, the payload's centre accelerating by
        ``acceleration`` (3,) m/s² in the world frame (None: at rest)."""
        p = self.parameters
        force, torque = payload_wrench(world2sensor, mass, sensor2centre, acceleration)
        force = force + np.asarray(p.bias)
        self._raw = (force, torque)
        force = force + self._rng.normal(0.0, p.noise, 3)
        torque = torque + self._rng.normal(0.0, p.noise * 0.05, 3)
        return (quantise(force - self._zero[0], p.resolution),
                quantise(torque - self._zero[1], p.torque_resolution))

    def zero(self) -> None:
        """``SET_ZERO``: the load of the last reading is the zero of the readings after, with
        the noise of a mean of :data:`ZERO_SAMPLES` readings (the sensor zeroes on several;
        how many the FT150 takes is not documented: this package's choice). Raises ValueError
        before the first reading."""
        if self._raw is None:
            raise ValueError('the force-torque sensor has taken no reading to zero on yet')
        spread = self.parameters.noise / np.sqrt(ZERO_SAMPLES)
        self._zero = (self._raw[0] + self._rng.normal(0.0, spread, 3),
                      self._raw[1] + self._rng.normal(0.0, spread * 0.05, 3))
