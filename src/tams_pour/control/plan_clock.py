"""The plan's time against the controller's when the arm runs speed-scaled.

A UR's scaled trajectory controller advances the trajectory by ``f dt`` per control step
(``f`` on ``/speed_scaling_factor``: the pendant's slider times a safeguard slow-down; 0
paused). The liquid flows on the clock, the bottle moves on the trajectory's time: the
controller (its model, the scale's readings) keeps the clock's time, and every plan time (the
commanded pose, a cut's or a lease's start) goes through :class:`PlanClock`. It is the
integral of the factor the arm reported, one value per control cycle (a cycle's change of the
factor moves the plan by less than a millisecond at the UR's ramp). Never changed, it is the
identity, so a pour at full speed computes what it computed before speed scaling existed.

**A factor on the move.** A cut's way upright takes seconds of the clock at a low factor, and
the factor a safeguard slow-down or a slider drags goes on moving while it runs: predicted at
the present factor, a cut during a slow-down pours on for longer than predicted. While the
factor changes, :meth:`PlanClock.plan_after` and :meth:`PlanClock.clock_after` anticipate it
on at its present rate (the last cycle's change), falling to :attr:`PlanClock.slowest` (the
slow-down the cell's safety system applies: a lab's setting) or rising to full speed, then
holding. Times in seconds.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ['PlanClock', 'PAUSED', 'wait_while_paused']

#: below this factor the arm counts as paused (no cut is timed on it)
PAUSED = 0.02
#: 1/s: a factor changing slower than this counts as holding (a real one jitters)
STILL = 0.05


class PlanClock:
    """Plan time ``at(t)`` at controller time ``t``, with the factor set last."""

    def __init__(self, slowest: float = 0.3) -> None:
        self._t = 0.0
        self._p = 0.0
        self.factor = 1.0
        self._changing = False           # the factor changed at the last call (a ramp runs)
        self._called = 0.0               # the last call's time
        #: 1/s: the factor's change over the last cycle (0: it holds)
        self.rate = 0.0
        #: the lowest factor a falling one is anticipated to reach
        self.slowest = slowest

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
        rate = ((factor - self.factor) / (t - self._called) if t > self._called
                else self.rate if factor != self.factor else 0.0)
        self.rate = rate if abs(rate) >= STILL else 0.0
        self._called = max(self._called, t)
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

    def _ramp(self) -> tuple[float, float]:
        """(the factor the present rate is anticipated to reach, clock s until then)."""
        bound = (min(self.slowest, self.factor) if self.rate < 0 else 1.0)
        return bound, (bound - self.factor) / self.rate

    def plan_after(self, seconds):
        """The plan time (s, or an array) ``seconds`` of the clock cover from now, the factor
        anticipated on its present ramp (module docstring)."""
        if self.rate == 0:
            return self.span(seconds)
        s = np.asarray(seconds, dtype=float)
        bound, until = self._ramp()
        within = np.minimum(s, until)
        return (self.factor * within + 0.5 * self.rate * within ** 2
                + bound * np.maximum(s - until, 0.0))

    def clock_after(self, plan_span):
        """The clock time (s, or an array) a plan span from now takes, the factor anticipated
        on its present ramp (inf where it never comes: paused)."""
        if self.rate == 0:                  # seconds(), for a span or an array of them
            x = np.asarray(plan_span, dtype=float)
            ahead = x / self.factor if self.factor >= PAUSED else np.full_like(x, math.inf)
            held = np.where(x <= 0, 0.0, ahead)
            return float(held) if held.ndim == 0 else held
        x = np.maximum(np.asarray(plan_span, dtype=float), 0.0)
        bound, until = self._ramp()
        ramped = self.factor * until + 0.5 * self.rate * until ** 2
        root = np.sqrt(np.maximum(self.factor ** 2 + 2.0 * self.rate * np.minimum(x, ramped),
                                  0.0))
        on_ramp = (root - self.factor) / self.rate
        after = (until + (x - ramped) / bound) if bound >= PAUSED else np.inf
        return np.where(x <= ramped, on_ramp, after)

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
