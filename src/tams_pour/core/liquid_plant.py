"""The liquid of the simulated cell: the bottle's contents, the stream, the glass and its scale.

This is the *plant* the adaptive pour acts on (thesis 4.2, 8.3.1). It integrates the liquid
model (:mod:`tams_pour.core.liquid`) along the bottle-mouth poses the arm actually takes, with
its own :class:`PlantParameters`, which may differ from the values the controller believes in
(the robustness test draws them away on purpose). Liquid leaving the lip lands in the glass
after the stream's fall time (it is "in flight" until then), and the glass scale and the wrist
force-torque sensor report what a real lab's drivers would (:mod:`tams_pour.core.sensors`).

Masses in kg, times in seconds, poses (4, 4) in the world frame.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .cell import Bottle, Cell
from .geometry import Array
from .liquid import GRAVITY, BottleModel, GlassGeometry, LiquidParameters, PourState
from .sensors import ForceTorqueParameters, ForceTorqueSensor, KitchenScale, ScaleParameters

__all__ = ['PlantParameters', 'LiquidPlant', 'DRAWN', 'drawn_parameters', 'scaled_parameters']


@dataclass(frozen=True)
class PlantParameters:
    """What the simulated cell's physics really is (settable independently of the controller).

    ``bottle_empty_mass`` of None takes the database's value.
    """

    liquid: LiquidParameters = field(default_factory=LiquidParameters)
    scale: ScaleParameters = field(default_factory=ScaleParameters)
    force_torque: ForceTorqueParameters = field(default_factory=ForceTorqueParameters)
    bottle_empty_mass: float | None = None      # kg
    glass_empty_mass: float = 0.21              # kg, the glass on the scale
    seed: int = 0

    @classmethod
    def nominal(cls, cell: Cell, seed: int = 0) -> PlantParameters:
        """The model's nominal physics for ``cell``'s liquid and glass of the database."""
        return cls(LiquidParameters().of(cell.liquid), glass_empty_mass=cell.glass.empty_mass,
                   seed=seed)


_LIQUID_DRAWN = ('discharge_coefficient', 'glug_coefficient', 'viscosity_factor')
#: the plant's values a robustness test moves away from the controller's
DRAWN = _LIQUID_DRAWN + ('bottle_empty_mass', 'scale_lag')


def scaled_parameters(base: PlantParameters, bottle: Bottle,
                      factors: dict[str, float]) -> PlantParameters:
    """``base`` with each of the :data:`DRAWN` values named in ``factors`` multiplied by its
    factor (the bottle's empty mass of None is ``bottle``'s)."""
    unknown = set(factors) - set(DRAWN)
    if unknown:
        raise ValueError(f'not a drawn plant value: {sorted(unknown)} (one of {DRAWN})')
    liquid = dataclasses.replace(base.liquid, **{k: getattr(base.liquid, k) * factors[k]
                                                 for k in _LIQUID_DRAWN if k in factors})
    empty = base.bottle_empty_mass if base.bottle_empty_mass is not None else bottle.empty_mass
    return dataclasses.replace(
        base, liquid=liquid, bottle_empty_mass=empty * factors.get('bottle_empty_mass', 1.0),
        scale=dataclasses.replace(base.scale,
                                  lag=base.scale.lag * factors.get('scale_lag', 1.0)))


def drawn_parameters(base: PlantParameters, bottle: Bottle, spread: float,
                     rng: np.random.Generator) -> PlantParameters:
    """A plant ``spread`` (e.g. 0.3) away from ``base``: every one of the discharge and glugging
    coefficients, the viscosity factor, the bottle's empty mass and the scale's lag multiplied
    by 1 +- ``spread`` (the sign drawn from ``rng``, in :data:`DRAWN`'s order)."""
    return scaled_parameters(base, bottle, {
        name: float(1.0 + spread * rng.choice((-1.0, 1.0))) for name in DRAWN})


class LiquidPlant:
    """The cell's liquid on the caller's clock.

    Parameters
    ----------
    bottle : Bottle
        From the database; its geometry is the plant's.
    glass : GlassGeometry
        The glass in the world frame.
    parameters : PlantParameters
    fill : float, kg
        Liquid in the bottle at the start.
    spout : bool
        The bottle wears its pour spout.
    """

    def __init__(self, bottle: Bottle, glass: GlassGeometry, parameters: PlantParameters,
                 fill: float, spout: bool = False) -> None:
        self.bottle = bottle
        self.parameters = parameters
        self.model = BottleModel(bottle, spout=spout, liquid=parameters.liquid)
        self.glass = glass
        self.empty_mass = (parameters.bottle_empty_mass if parameters.bottle_empty_mass
                           is not None else bottle.empty_mass)
        self.state = PourState(self.model, glass, 0.0)
        self.set_fill(fill)
        self._flight: collections.deque[tuple[float, float]] = collections.deque()
        self.landed = 0.0                     # kg in the glass (what the scale carries)
        self.time = 0.0
        self.rate = 0.0                       # kg/s leaving the bottle
        self.glugging = False
        self.scale = KitchenScale(parameters.scale, self.glass_load, parameters.seed)
        self.force_torque = ForceTorqueSensor(parameters.force_torque, parameters.seed + 1)

    # -- set-up (tests and tuning) ----------------------------------------------------------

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
        self.model = BottleModel(self.bottle, spout=spout, liquid=self.parameters.liquid)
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

    @property
    def glass_load(self) -> float:
        """What stands on the scale: the glass and the liquid landed in it, kg."""
        return self.parameters.glass_empty_mass + self.landed

    @property
    def payload(self) -> float:
        """The held bottle with its liquid, kg."""
        return self.empty_mass + self.state.bottle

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
        self.scale.advance(self.glass_load, dt)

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

    def wrench(self, world2sensor: Array, sensor2centre: Array,
               held: bool) -> tuple[Array, Array]:
        """The wrist sensor's reading (force (3,) N, torque (3,) N m)."""
        return self.force_torque.reading(world2sensor, self.payload if held else 0.0,
                                         sensor2centre)
