"""The controller's observer of the glass: a Kalman filter of the mass landed, the scale's
lagged reading, the flow factor and the tare's error, from the scale's readings or the
wrist's (the model, its linearisation and why each state is there:
:mod:`tams_pour.control.controller`). Masses kg, times s."""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ..cell.sensors import lag_share

__all__ = ['GlassObserver', 'ObserverParameters']


class ObserverParameters(Protocol):
    """What the observer reads of the controller's parameters
    (:class:`~tams_pour.control.controller.ControlParameters`)."""

    # (read-only: the parameters are a frozen record)
    @property
    def scale_lag(self) -> float: ...

    @property
    def scale_noise(self) -> float: ...

    @property
    def reading_jitter(self) -> float: ...

    @property
    def tare_spread(self) -> float: ...

    @property
    def flow_spread(self) -> float: ...

    @property
    def flow_drift(self) -> float: ...

    @property
    def k_min(self) -> float: ...

    @property
    def k_max(self) -> float: ...


class GlassObserver:
    """Kalman filter of [landed mass, lagged reading, flow factor, tare error]
    (:mod:`tams_pour.control.controller`'s docstring)."""

    def __init__(self, parameters: ObserverParameters) -> None:
        self.p = parameters
        self.x = np.array([0.0, 0.0, 1.0, 0.0])
        self.P = np.diag([1e-8, 1e-8, parameters.flow_spread ** 2, parameters.tare_spread ** 2])

    @property
    def landed(self) -> float:
        return float(self.x[0])

    @property
    def k(self) -> float:
        return float(self.x[2])

    def predict(self, landed_model: float, dt: float) -> None:
        """Over ``dt`` s in which the shadow landed ``landed_model`` kg."""
        if dt <= 0:
            return
        p = self.p
        alpha = lag_share(dt, p.scale_lag)
        m, y, k, b = self.x
        m_new = m + k * landed_model
        self.x = np.array([m_new, y + alpha * (m_new - y), k, b])
        F = np.array([[1.0, 0.0, landed_model, 0.0],
                      [alpha, 1.0 - alpha, alpha * landed_model, 0.0],
                      [0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0]])
        # k drifts only while liquid lands: before the flow the scale says nothing of k, and a
        # drift over the approach (seconds) would widen the tuned prior threefold by the
        # onset, where a tenth of a gram then swings k by 10 %
        drift = p.flow_drift ** 2 * dt if landed_model > 0 else 0.0
        Q = np.diag([(0.05 * landed_model) ** 2 + 1e-12, 1e-12, drift, 0.0])
        self.P = F @ self.P @ F.T + Q

    def correct(self, reading: float, unlanded: float = 0.0) -> float:
        """A reading (kg above the tare) of what landed and, by the wrist, ``unlanded`` kg
        more by the model (in flight and spilled, times k: the wrist weighs what left the
        bottle); returns its log-likelihood before it."""
        H = np.array([0.0, 1.0, unlanded, 1.0])
        p = self.p
        rise = (self.x[0] - self.x[1]) / p.scale_lag if p.scale_lag > 0 else 0.0   # kg/s
        S = float(H @ self.P @ H) + p.scale_noise ** 2 + (rise * p.reading_jitter) ** 2
        gain = self.P @ H / S
        innovation = reading - self.x[1] - self.x[3] - self.x[2] * unlanded
        self.x = self.x + gain * innovation
        self.P = self.P - np.outer(gain, H @ self.P)
        self.x[2] = float(np.clip(self.x[2], self.p.k_min, self.p.k_max))
        return -0.5 * (innovation ** 2 / S + math.log(2.0 * math.pi * S))
