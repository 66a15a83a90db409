"""The liquid of the simulated cell: the bottle's contents, the stream, the glass and its scale.

This is the *plant* the adaptive pour acts on (thesis 4.2, 8.3.1): the liquid's
:class:`~tams_pour.liquid.stream.Stream` along the bottle-mouth poses the arm actually takes,
with its own :class:`PlantParameters`, which may differ from the values the controller
believes in (the robustness test draws them away on purpose); the glass scale and the wrist
force-torque sensor report what a real lab's drivers would (:mod:`tams_pour.sim.sensors`).

Masses in kg, times in seconds, poses (4, 4) in the world frame.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..cell.config import Bottle, Cell
from ..cell.sensors import ForceTorqueParameters, ScaleParameters
from ..geometry.transforms import Array
from ..liquid.model import BottleModel, GlassGeometry, LiquidParameters, PourState
from ..liquid.stream import Stream
from .sensors import ForceTorqueSensor, KitchenScale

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


class LiquidPlant(Stream):
    """The cell's liquid on the caller's clock: a :class:`~tams_pour.liquid.stream.Stream`
    with the plant's own values, the glass on its scale and the bottle on the wrist sensor.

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
        super().__init__(bottle, glass, parameters.liquid, fill, spout)
        self.parameters = parameters
        self.empty_mass = (parameters.bottle_empty_mass if parameters.bottle_empty_mass
                           is not None else bottle.empty_mass)
        self.scale = KitchenScale(parameters.scale, self.glass_load, parameters.seed)
        self.force_torque = ForceTorqueSensor(parameters.force_torque, parameters.seed + 1)

    def take_bottle(self, bottle: Bottle, liquid: LiquidParameters, fill: float,
                    empty_mass: float, spout: bool = False) -> None:
        """Pour from another bottle from now on (a bartender's next bottle): its geometry,
        liquid, spout and ``fill`` kg; the glass with what landed and spilled, its scale and the
        wrist sensor stay. Refused (ValueError) while liquid is still in flight."""
        if self.in_flight > 0:
            raise ValueError(f'{self.in_flight * 1000:.1f} g still in flight: the bottle '
                             f'cannot change')
        in_glass, spilled = self.state.in_glass, self.state.spilled
        self.bottle, self.liquid = bottle, liquid
        self.model = BottleModel(bottle, spout=spout, liquid=liquid)
        self.state = PourState(self.model, self.glass, 0.0, in_glass)
        self.state.spilled = spilled
        self.set_fill(fill)
        self.empty_mass = empty_mass

    @property
    def glass_load(self) -> float:
        """What stands on the scale: the glass and the liquid landed in it, kg."""
        return self.parameters.glass_empty_mass + self.landed

    @property
    def payload(self) -> float:
        """The held bottle with its liquid, kg."""
        return self.empty_mass + self.state.bottle

    def advance(self, t: float, world2mouth: Array | None) -> None:
        """The stream's step (:meth:`Stream.advance`), and the scale's load cell after it."""
        dt = t - self.time
        if dt <= 0:
            return
        super().advance(t, world2mouth)
        self.scale.advance(self.glass_load, dt)

    def wrench(self, world2sensor: Array, sensor2centre: Array, held: bool,
               acceleration: Array | None = None) -> tuple[Array, Array]:
        """The wrist sensor's reading (force (3,) N, torque (3,) N m), the bottle's centre
        accelerating by ``acceleration`` (3,) m/s² in the world frame (None: at rest)."""
        return self.force_torque.reading(world2sensor, self.payload if held else 0.0,
                                         sensor2centre, acceleration)
