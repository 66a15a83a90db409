"""The plan's time against the controller's when the arm runs speed-scaled.

A UR's scaled trajectory controller advances the trajectory by ``f dt`` per control step
(``f`` on ``/speed_scaling_factor``: the pendant's slider times a safeguard slow-down; 0
paused). The liquid flows on the clock, the bottle moves on the trajectory's time: the
controller (its model, the scale's readings) keeps the clock's time, and every plan time (the
commanded pose, a cut's or a lease's start) goes through :class:`PlanClock`. It is the
integral of the factor the arm reported, one value per control cycle (a cycle's change of the
factor moves the plan by less than a millisecond at the UR's ramp). Never changed, it is the
identity, so a pour at full speed computes what it computed before speed scaling existed.
Times in seconds.
"""
from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ['PlanClock', 'PAUSED', 'wait_while_paused']

#: below this factor the arm counts as paused (no cut is timed on it)
PAUSED = 0.02


class PlanClock:
    """Plan time ``at(t)`` at controller time ``t``, with the factor set last."""

    def __init__(self) -> None:
        self._t = 0.0
        self._p = 0.0
        self.factor = 1.0
        self._changing = False           # the factor changed at the last call (a ramp runs)

    def at(self, t: float) -> float:
        """The plan time at ``t`` (at or after the last change; before it, extrapolated)."""
        return self._p + self.factor * (t - self._t)

    def set(self, t: float, factor: float) -> None:
        """The factor at ``t`` (0..1): since the last change the plan advanced at the mean
        of the two (the UR ramps its factor: a step from one cycle's value to the next would
        fall behind by half a cycle's change per cycle, some milliseconds over a ramp, and a
        goal stamped on that clock would join the arm's motion off by as much); from ``t`` on
        at ``factor``."""
        factor = min(max(float(factor), 0.0), 1.0)
        if factor == self.factor:
            if t > self._t and self._changing:
                self._p, self._t, self._changing = self.at(t), t, False
            return
        mean = 0.5 * (self.factor + factor) if self._changing else self.factor
        self._p, self._t = self._p + mean * (t - self._t), t
        self.factor, self._changing = factor, True

    def span(self, seconds):
        """The plan time ``seconds`` (s, or an array) of the clock cover at the present
        factor."""
        return self.factor * seconds

    def seconds(self, plan_span: float) -> float:
        """The clock time (s) a plan span takes at the present factor (inf while paused)."""
        if plan_span <= 0:
            return 0.0
        return plan_span / self.factor if self.factor >= PAUSED else math.inf

    @property
    def paused(self) -> bool:
        return self.factor < PAUSED


def wait_while_paused(speed_scaling: Callable[[], float], now: Callable[[], float],
                      sleep: Callable[[float], None], timeout: float,
                      cancelled: Callable[[], bool]) -> str:
    """Wait up to ``timeout`` s while the arm is paused (speed scaling 0: its program paused,
    its slider at 0); '' once it runs (or the caller cancels), else why not and what to do."""
    waited = now()
    while speed_scaling() < PAUSED and not cancelled():
        if now() - waited >= timeout:
            return (f'the arm is paused (its speed scaling has been '
                    f'{speed_scaling() * 100:.0f} % for {now() - waited:.1f} s): press play on '
                    f'the pendant or raise the speed slider '
                    f'(ur_hardware_interface/set_speed_slider)')
        sleep(0.1)
    return ''
