"""The liquid: the model of a pouring bottle, its compiled kernels, the liquid on its way."""

from .model import GRAVITY, BottleModel, GlassGeometry, LiquidParameters, simulate_pour
from .stream import Stream

__all__ = ['BottleModel', 'LiquidParameters', 'GlassGeometry', 'simulate_pour', 'GRAVITY', 'Stream']
