"""The cell's weight sensors as a real lab's drivers deliver them (thesis table 4.1, 8.3.1).

- :class:`KitchenScale`: the USB scale under the glass. Its load cell follows the load with a
  first-order lag (time constant ``lag``, seconds) as kitchen scales filter their reading; it
  reports at ``rate`` Hz in steps of ``resolution`` kg with Gaussian noise.
- :class:`ForceTorqueSensor`: the Robotiq FT150 on the wrist. It measures the static weight of
  the payload below it (bottle and liquid) in its own frame, plus a bias and noise, in steps of
  ``resolution`` N and N m. The gripper's own weight is calibrated out at rest, as the FT150's
  driver does after zeroing with the empty gripper; what remains is the payload. Forces of
  acceleration are left out (the fill is measured at rest).

Both are deterministic for a given ``seed``. Masses in kg, forces in N, torques in N m, times
in seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Array
from .liquid import GRAVITY

__all__ = ['ScaleParameters', 'KitchenScale', 'ForceTorqueParameters', 'ForceTorqueSensor',
           'payload_wrench', 'quantise', 'settled', 'SETTLED_SPREAD']

#: kg: a scale is at rest when its readings over half a second vary by less than this (a glass
#: just emptied or put down moves the reading for a second or two; a tare taken then would
#: read as a flow that is not there)
SETTLED_SPREAD = 3e-4


def settled(readings) -> bool:
    """Whether scale ``readings`` (kg, half a second of them, at least 3) show it at rest."""
    values = np.asarray(readings, dtype=float)
    return len(values) >= 3 and float(values.max() - values.min()) < SETTLED_SPREAD


def quantise(value, step: float):
    """``value`` rounded to multiples of ``step`` (0: unchanged)."""
    return np.round(np.asarray(value, dtype=float) / step) * step if step > 0 else value


@dataclass(frozen=True)
class ScaleParameters:
    lag: float = 0.25               # s, time constant of the reading
    rate: float = 10.0              # Hz
    resolution: float = 1e-4        # kg (0.1 g)
    noise: float = 3e-5             # kg, standard deviation before rounding

    def __post_init__(self) -> None:
        if not (self.lag >= 0 and self.rate > 0 and self.resolution >= 0 and self.noise >= 0):
            raise ValueError(f'scale parameters: need lag >= 0, rate > 0, resolution >= 0, '
                             f'noise >= 0, got {self}')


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
        lag = self.parameters.lag
        if dt <= 0:
            return
        alpha = 1.0 if lag <= 0 else 1.0 - math.exp(-dt / lag)
        self.filtered += alpha * (float(load) - self.filtered)

    def reading(self) -> float:
        """What the scale reports now (kg)."""
        p = self.parameters
        return float(quantise(self.filtered + self._rng.normal(0.0, p.noise), p.resolution))


@dataclass(frozen=True)
class ForceTorqueParameters:
    rate: float = 100.0             # Hz
    resolution: float = 0.2         # N (the FT150's force resolution)
    torque_resolution: float = 0.01  # N m
    noise: float = 0.08             # N, standard deviation
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)    # N, left after zeroing

    def __post_init__(self) -> None:
        if not (self.rate > 0 and self.resolution >= 0 and self.noise >= 0
                and len(self.bias) == 3):
            raise ValueError(f'force-torque parameters: need rate > 0, resolution >= 0, '
                             f'noise >= 0 and a bias of 3 values, got {self}')


def payload_wrench(world2sensor: Array, mass: float, sensor2centre: Array) -> tuple[Array, Array]:
    """Static force (3,) N and torque (3,) N m of a payload of ``mass`` kg with its centre of
    mass at ``sensor2centre`` (3,) m, both in the sensor frame posed at ``world2sensor``
    (4, 4); gravity is -z of the world."""
    weight = np.array([0.0, 0.0, -mass * GRAVITY])
    force = world2sensor[:3, :3].T @ weight
    return force, np.cross(np.asarray(sensor2centre, dtype=float), force)


class ForceTorqueSensor:
    """The wrist sensor's reading of its payload (see the module docstring)."""

    def __init__(self, parameters: ForceTorqueParameters, seed: int = 0) -> None:
        self.parameters = parameters
        self._rng = np.random.default_rng(seed)

    def reading(self, world2sensor: Array, mass: float,
                sensor2centre: Array) -> tuple[Array, Array]:
        """(force (3,) N, torque (3,) N m) as published."""
        p = self.parameters
        force, torque = payload_wrench(world2sensor, mass, sensor2centre)
        force = force + np.asarray(p.bias) + self._rng.normal(0.0, p.noise, 3)
        torque = torque + self._rng.normal(0.0, p.noise * 0.05, 3)
        return quantise(force, p.resolution), quantise(torque, p.torque_resolution)
