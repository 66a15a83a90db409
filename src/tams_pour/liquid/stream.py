"""The liquid on its way: the bottle's contents, the stream in flight and the glass, on the
caller's clock (thesis 4.2).

:class:`Stream` integrates the liquid model (:mod:`tams_pour.liquid.model`) along bottle-mouth
poses; liquid leaving the lip lands in the glass after the stream's fall time (it is "in
flight" until then). It is deterministic: the controller runs one as its shadow of the pour
with the values it believes in, and the simulated cell's plant
(:class:`tams_pour.sim.plant.LiquidPlant`) is one with its own values and sensors.

Masses in kg, times in seconds, poses (4, 4) in the world frame.
"""
from __future__ import annotations

import collections
import math
from collections.abc import Callable

import numpy as np

from ..cell.config import Bottle
from ..geometry.transforms import Array
from .model import GRAVITY, BottleModel, GlassGeometry, LiquidParameters, PourState

__all__ = ['Stream']


class Stream:
    """The liquid of one bottle over one glass.

    Parameters
    ----------
    bottle : Bottle
        From the database; its geometry is the stream's.
    glass : GlassGeometry
        The glass in the world frame.
    liquid : LiquidParameters
    fill : float, kg
        Liquid in the bottle at the start.
    spout : bool
        The bottle wears its pour spout.
    model : BottleModel, optional
        Built for ``bottle``, ``spout`` and ``liquid`` already (another stream's).
    """

    def __init__(self, bottle: Bottle, glass: GlassGeometry, liquid: LiquidParameters,
                 fill: float, spout: bool = False, model: BottleModel | None = None) -> None:
        self.bottle = bottle
        self.liquid = liquid
        # a model is built in milliseconds (its tables); streams of one bottle share it
        self.model = model if model is not None else BottleModel(bottle, spout=spout,
                                                                 liquid=liquid)
        self.glass = glass
        self.state = PourState(self.model, glass, 0.0)
        self.set_fill(fill)
        self._flight: collections.deque[tuple[float, float]] = collections.deque()
        self.landed = 0.0                     # kg in the glass (what the scale carries)
        self.time = 0.0
        self.rate = 0.0                       # kg/s leaving the bottle
        self.glugging = False

    # -- set-up (tests and tuning) -----------------------------------------------------------

    @property
    def capacity(self) -> float:
        """Liquid the bottle holds, kg."""
        return self.model.capacity * self.model.liquid.density

    def set_fill(self, fill: float) -> None:
        """Put ``fill`` kg of liquid in the bottle."""
        if not (math.isfinite(fill) and 0.0 <= fill <= self.capacity * 1.0001):
            raise ValueError(f'bottle fill {fill * 1000:.1f} g: must lie in 0..'
                             f'{self.capacity * 1000:.0f} g (the bottle\'s capacity)')
        self.state.bottle = float(fill)

    def set_spout(self, spout: bool) -> None:
        """Put the pour spout on the bottle or take it off (the liquid stays)."""
        self.model = BottleModel(self.bottle, spout=spout, liquid=self.liquid)
        self.state.model = self.model

    def empty_glass(self) -> None:
        """Empty the glass and forget what was spilled or in flight."""
        self.state.in_glass = 0.0
        self.state.spilled = 0.0
        self.landed = 0.0
        self._flight.clear()

    # -- masses -------------------------------------------------------------------------------

    @property
    def fill(self) -> float:
        """Liquid in the bottle, kg."""
        return self.state.bottle

    @property
    def in_flight(self) -> float:
        return float(sum(m for _, m in self._flight))

    @property
    def spilled(self) -> float:
        return self.state.spilled

    # -- time ---------------------------------------------------------------------------------

    def advance(self, t: float, world2mouth: Array | None) -> None:
        """Move on to time ``t`` (s) with the mouth at ``world2mouth`` (4, 4) over the step, or
        no outflow (None: the bottle stands upright on its place)."""
        dt = t - self.time
        if dt <= 0:
            return
        self.time = t
        before = self.state.in_glass
        if world2mouth is not None:
            self.rate, self.glugging = self.state.step(world2mouth, dt)
            into = self.state.in_glass - before
            if into > 0:
                self._flight.append((t + self._fall_time(world2mouth), into))
        else:
            self.rate, self.glugging = 0.0, False
        while self._flight and self._flight[0][0] <= t:
            self.landed += self._flight.popleft()[1]

    def advance_along(self, t: float, mouths_at: Callable[[Array], Array | None],
                      step: float = 0.008) -> None:
        """Move on to time ``t`` (s) in steps of at most ``step`` s (the arm's 8 ms), each with
        the mouth pose ``mouths_at(mids)`` gives for the steps' middle times (mids (n,) s ->
        (n, 4, 4), or None: upright on its place). A caller that comes late integrates the
        poses the bottle really had, not the last one over the whole gap."""
        start = self.time
        if t <= start:
            return
        n = max(1, int(math.ceil((t - start) / step - 1e-9)))
        ends = np.linspace(start, t, n + 1)[1:]
        mouths = mouths_at(ends - (t - start) / n / 2)
        for k, end in enumerate(ends):
            self.advance(float(end), None if mouths is None else mouths[k])

    def _fall_time(self, world2mouth: Array) -> float:
        """Seconds for the liquid to fall from the lip to the level in the glass."""
        glass2world = self.glass.glass2world          # the inverse, once per glass
        lip = glass2world[:3, :3] @ world2mouth[:3, 3] + glass2world[:3, 3]
        level = self.state.in_glass / self.model.liquid.density / (
            math.pi * self.glass.inner_radius ** 2)
        height = max(float(lip[2]) - level, 0.0)
        return math.sqrt(2.0 * height / GRAVITY)
