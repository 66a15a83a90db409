"""The trajectory time of a speed-scaled controller against the clock.

ur_robot_driver's ``scaled_pos_joint_traj_controller`` advances its trajectory by ``f dt`` per
control step, ``f`` the robot's speed scaling (the pendant's slider times the safety system's
slow-down, 0 while the program is paused; published on ``/speed_scaling_factor``). A goal's
stamp is taken on that trajectory time: it starts ``stamp - now`` of trajectory time after
the goal arrives. :class:`ScaledClock` keeps that map, ``tau(t)``, piecewise: each change of
the factor starts a segment in which ``f`` ramps linearly to its new value at ``ramp`` per
second (the controller box does not jump from one speed to another; the rate is this
package's choice, the UR's own is not documented) and then holds it. Never changed, it is the
identity. Times in seconds.
"""
from __future__ import annotations

import bisect
import math

__all__ = ['ScaledClock']


class ScaledClock:
    """``tau(t)``: the trajectory time of a scaled controller at clock time ``t``.

    Parameters
    ----------
    ramp : float, 1/s
        How fast the factor moves to a new value.
    keep : int
        Segments kept (a query before the oldest kept is answered by it).
    """

    def __init__(self, ramp: float = 1.0, keep: int = 200) -> None:
        if not ramp > 0:
            raise ValueError(f'speed scaling: the ramp must be > 0 per s, got {ramp}')
        self.ramp, self.keep = ramp, keep
        self._starts: list[float] = []
        self._segments: list[tuple[float, float, float, float]] = []   # (t0, tau0, f0, target)

    def set(self, t: float, factor: float) -> None:
        """From ``t`` on, move to ``factor`` (0..1); ``t`` not before the last change."""
        if not 0.0 <= factor <= 1.0:
            raise ValueError(f'speed scaling: the factor must be within [0, 1], got {factor}')
        if self._starts and t < self._starts[-1]:
            raise ValueError(f'speed scaling: a change at {t:.3f} s before the last one '
                             f'({self._starts[-1]:.3f} s)')
        self._segments.append((t, self.tau(t), self.factor(t), factor))
        self._starts.append(t)
        del self._segments[:-self.keep], self._starts[:-self.keep]

    def _segment(self, t: float):
        k = bisect.bisect_right(self._starts, t) - 1
        return self._segments[max(k, 0)] if self._segments else None

    def _ramp(self, f0: float, target: float) -> tuple[float, float]:
        """(duration s, signed rate 1/s) of the ramp from f0 to target."""
        return abs(target - f0) / self.ramp, math.copysign(self.ramp, target - f0)

    def factor(self, t: float) -> float:
        seg = self._segment(t)
        if seg is None or t < seg[0]:
            return 1.0 if seg is None else seg[2]
        t0, _, f0, target = seg
        duration, rate = self._ramp(f0, target)
        s = t - t0
        return f0 + rate * s if s < duration else target

    def rate(self, t: float) -> float:
        """d factor / dt at ``t`` (1/s)."""
        seg = self._segment(t)
        if seg is None or t < seg[0]:
            return 0.0
        duration, rate = self._ramp(seg[2], seg[3])
        return rate if t - seg[0] < duration else 0.0

    def tau(self, t: float) -> float:
        seg = self._segment(t)
        if seg is None:
            return t
        t0, tau0, f0, target = seg
        if t < t0:                       # before the oldest segment kept: its start factor
            return tau0 + f0 * (t - t0)
        duration, rate = self._ramp(f0, target)
        s = t - t0
        if s <= duration:
            return tau0 + f0 * s + 0.5 * rate * s * s
        return tau0 + f0 * duration + 0.5 * rate * duration ** 2 + target * (s - duration)

    def clock_at(self, tau: float, now: float) -> float:
        """When (clock s, not before ``now``) the trajectory time reaches ``tau``, if the
        factor set last holds (inf while it is 0)."""
        if tau <= self.tau(now):
            return now
        seg = self._segment(now)
        if seg is None:
            return tau
        t0, tau0, f0, target = seg
        duration, rate = self._ramp(f0, target)
        ramp_end = tau0 + f0 * duration + 0.5 * rate * duration ** 2
        if tau <= ramp_end and rate != 0:
            # tau0 + f0 s + rate s^2 / 2 = tau, the root within the ramp
            disc = max(f0 * f0 + 2 * rate * (tau - tau0), 0.0)
            return max(t0 + (-f0 + math.sqrt(disc)) / rate, now)
        if target <= 0:
            return math.inf
        return max(t0 + duration + (tau - ramp_end) / target, now)
