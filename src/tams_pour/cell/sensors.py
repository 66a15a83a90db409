"""The cell's weight sensors as configured: their rates, lags, resolutions and noise, the lag
their readings follow, and when a scale is at rest (thesis table 4.1, 8.3.1).

What the controller, the tuning and the watchdogs know of a sensor; the simulated sensors
(:mod:`tams_pour.sim.sensors`) and a real lab's drivers deliver readings with these. Masses
in kg, forces in N, times in seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['ScaleParameters', 'ForceTorqueParameters', 'lag_share', 'lag_step', 'quantise',
           'settled',
           'SETTLED_SPREAD']


def lag_share(dt: float, lag: float) -> float:
    """The share of the way to a new load a first-order lag of time constant ``lag`` s (0:
    none) goes in ``dt`` s (> 0): the scale's reading model, 1 - exp(-dt / lag)."""
    return 1.0 if lag <= 0 else 1.0 - math.exp(-dt / lag)


def lag_step(filtered: float, load: float, dt: float, lag: float) -> float:
    """The lagged reading ``filtered`` after following ``load`` (constant over ``dt`` s)."""
    if dt <= 0:
        return filtered
    return filtered + lag_share(dt, lag) * (load - filtered)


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
