"""When a sensor that reports at a fixed rate took its readings, from when they arrived.

The glass scale's readings carry no stamp (std_msgs/Float64, as the lab's scale driver
publishes them): the server stamps each on arrival. A reading arrives some milliseconds after
it was taken, never before, and how late varies: through ROS on the 2-core host the wrist
sensor's stamped readings reached the server 2-4 ms late at the median, 16-19 ms at the 99th
percentile and up to 50 ms (docs/results.md, 2026-12-24), the time a Python callback waits
for the interpreter while the control cycle runs. Compared with a rising flow, a reading 20 ms
late reads as a flow some per cent weaker, the flow factor falls, and the cut comes late: the
nominal table's overshoots of 3-5 g through ROS, where the in-process cell (exact stamps)
stayed within 2.2 g.

A sensor with its own clock gives the times back: the k-th reading was taken at ``a + k T``
(its period T), so its arrival less ``k T`` is ``a`` plus its delay, and the lowest of those
is the least delay. :class:`TakenTimes` keeps the lower convex hull of (k, arrival) over the
readings seen (the line under all of them that is closest to them on average, as one-way
network delays are separated from clock skew: Moon, Skelly and Towsley 1999), so T comes from
the data, not from the nominal rate, and a reading's time is the line's at its count. A
reading more than half a period above the line keeps its arrival less half a period (the
sensor is not keeping its rate; the count would be wrong beyond that). A gap (a silent scale)
counts the periods it spans. Hand-written: estimating one stream's
sample times from its arrivals is a few lines of geometry that no maintained library offers
on its own. Times in seconds.
"""
from __future__ import annotations

import math

__all__ = ['TakenTimes']


class TakenTimes:
    """The times a periodic sensor took its readings (module docstring).

    Parameters
    ----------
    period : float, s
        The nominal period (the median interval at rest), for counting until the hull has
        its own.
    keep : int
        Readings the hull is built on (the newest).
    """

    def __init__(self, period: float, keep: int = 600) -> None:
        if not (period > 0 and keep >= 3):
            raise ValueError(f'taken times: need period > 0 and keep >= 3, got {period}, '
                             f'{keep}')
        self.period, self.keep = period, keep
        self._points: list[tuple[int, float]] = []     # (count, arrival s)

    def taken(self, arrival: float) -> float:
        """The time (s) the reading that arrived at ``arrival`` s was taken (call in order)."""
        points = self._points
        if points:
            last_k, last_t = points[-1]
            if arrival <= last_t:
                return arrival
            k = last_k + max(1, round((arrival - last_t) / self._slope()))
        else:
            k = 0
        points.append((k, arrival))
        del points[:-self.keep]
        if len(points) < 3:
            return arrival
        a, b = self._line()
        return max(a + b * k, arrival - 0.5 * b)

    def _slope(self) -> float:
        if len(self._points) < 3:
            return self.period
        return self._line()[1]

    def _line(self) -> tuple[float, float]:
        """(a, b): the lower hull's edge over the mean count (arrival = a + b k)."""
        hull: list[tuple[int, float]] = []
        for p in self._points:
            while len(hull) >= 2 and _cross(hull[-2], hull[-1], p) <= 0:
                hull.pop()
            hull.append(p)
        mean_k = sum(k for k, _ in self._points) / len(self._points)
        for (k0, t0), (k1, t1) in zip(hull, hull[1:]):
            if k1 >= mean_k:
                b = (t1 - t0) / (k1 - k0)
                if not (0.5 * self.period < b < 2 * self.period) or not math.isfinite(b):
                    b = self.period
                return t0 - b * k0, b
        k0, t0 = hull[-1]
        return t0 - self.period * k0, self.period


def _cross(o: tuple[int, float], a: tuple[int, float], b: tuple[int, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
