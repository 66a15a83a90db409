"""Self-tuning of the adaptive pour from its own pours (thesis 8.3.1).

The controller and the adaptation believe a liquid model (:mod:`tams_pour.liquid.model`) and a
scale; a real cell's liquid, bottle and scale differ. After a few pours, each recorded as the
arm's joint states and the glass scale's readings, :func:`fit_pours` finds the values that make
the model reproduce what the scale saw:

- the liquid's ``discharge_coefficient`` (the flow over the lip: with the liquid table's
  viscosity factor, their product is what the scale sees) and ``glug_coefficient`` (the flow
  while air bubbles in),
- the scale's lag (s),
- the empty bottle's mass, through the *fill offset*: the fill is weighed as the wrist sensor
  less the believed empty mass, so a wrong empty mass shifts the fill, and with it the tilt at
  which the flow starts (the adaptation's tilt shift, 4.2) and how fast it runs.

Each candidate is scored by replaying the recorded mouth poses through a noise-free
:class:`~tams_pour.liquid.stream.Stream` from the weighed fill plus the offset and
comparing what landed, through the scale's lag (:func:`~tams_pour.cell.sensors.lag_step`),
with the readings (``scipy.optimize.least_squares``, trust region,
within bounds, started at three fill offsets: the offset has a mirror minimum). What the
fit leaves, the spread of the per-pour flow factors, becomes the controller's prior
``flow_spread``. Nothing here reads the plant's true parameters: only what
the sensors said.

Masses in kg, times in seconds, poses (4, 4) in the world frame.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..cell.config import Bottle
from ..cell.sensors import lag_step
from ..geometry.transforms import Array
from ..liquid.model import GlassGeometry, LiquidParameters
from ..liquid.stream import Stream
from .controller import ControlParameters

__all__ = ['Record', 'TuningResult', 'replay_scale', 'fit_pours', 'tuned_parameters',
           'MIN_FLOW_SPREAD']

#: the flow factor's prior spread after a fit is never below this (model error left)
MIN_FLOW_SPREAD = 0.05
#: (name, lower, upper) of the fitted values, as factors on the believed ones, and the offset
_BOUNDS = (('discharge_coefficient', 0.4, 2.5), ('glug_coefficient', 0.3, 3.0),
           ('scale_lag', 0.2, 5.0))
_FILL_OFFSET = 0.15             # kg, the bound of the fill offset either way
_OFFSET_UNIT = 0.1              # kg per unit of the fill offset's search variable
_OFFSET_STARTS = (0.0, -0.05, 0.05)   # kg, where the fill offset's search starts


@dataclass(frozen=True)
class Record:
    """One pour as the cell's sensors saw it.

    Attributes
    ----------
    times : array, shape (n,), s
        Stamps of the arm's joint states, increasing.
    mouths : array, shape (n, 4, 4)
        The held bottle's mouth in the world frame at those stamps.
    reading_times : array, shape (m,), s
        Arrival times of the glass scale's readings.
    readings : array, shape (m,), kg
        The readings less the tare before the pour.
    fill : float, kg
        The fill as weighed at rest (the wrist sensor less the believed empty bottle).
    spout : bool
        The bottle wore its pour spout.
    """

    times: Array
    mouths: Array
    reading_times: Array
    readings: Array
    fill: float
    spout: bool = False

    def __post_init__(self) -> None:
        n, m = len(self.times), len(self.reading_times)
        if n < 2 or self.mouths.shape != (n, 4, 4) or self.readings.shape != (m,) or m < 3:
            raise ValueError(f'a pour record needs >= 2 poses (n, 4, 4) and >= 3 readings, got '
                             f'{self.mouths.shape} poses at {n} times and {m} readings')
        if not (np.all(np.diff(self.times) > 0) and np.all(np.isfinite(self.mouths))
                and np.all(np.isfinite(self.readings)) and math.isfinite(self.fill)):
            raise ValueError('a pour record needs increasing times and finite poses, readings '
                             'and fill')


@dataclass(frozen=True)
class TuningResult:
    """The fitted values and how well they explain the pours."""

    liquid: LiquidParameters
    scale_lag: float                  # s
    fill_offset: float                # kg: the true fill is the weighed one plus this
    flow_factors: tuple[float, ...]   # per pour, the flow factor left after the fit
    rms_before: float                 # kg, scale residual with the believed values
    rms_after: float                  # kg, with the fitted ones
    evaluations: int
    #: standard deviations of the discharge and glugging coefficients, the lag (s) and the
    #: fill offset (kg), from the fit's Jacobian and its residual
    spread: tuple[float, ...] = ()


def replay_scale(record: Record, bottle: Bottle, glass: GlassGeometry,
                 liquid: LiquidParameters, scale_lag: float, fill_offset: float = 0.0,
                 flow: float = 1.0) -> Array:
    """What a noise-free scale would have read (kg above the tare, shape (m,)) at
    ``record.reading_times`` if the liquid were ``liquid`` (its outflow times ``flow``), the
    scale lagged by ``scale_lag`` s and the bottle held ``record.fill + fill_offset`` kg."""
    if flow != 1.0:
        liquid = dataclasses.replace(liquid, discharge_coefficient=liquid.discharge_coefficient
                                     * flow, glug_coefficient=liquid.glug_coefficient * flow)
    lag = max(scale_lag, 0.0)
    stream = Stream(bottle, glass, liquid, 0.0, record.spout)
    stream.set_fill(float(np.clip(record.fill + fill_offset, 0.0, stream.capacity)))
    stream.time = float(record.times[0])
    filtered = np.empty(len(record.times))
    filtered[0] = 0.0                          # the glass's own mass is tared away
    for i in range(1, len(record.times)):
        dt = float(record.times[i]) - stream.time
        stream.advance(float(record.times[i]), record.mouths[i - 1])
        filtered[i] = lag_step(filtered[i - 1], stream.landed, dt, lag)
    return np.interp(record.reading_times, record.times, filtered)


def fit_pours(records: Sequence[Record], bottle: Bottle, glass: GlassGeometry,
              believed: ControlParameters,
              progress: Callable[[str], None] | None = None) -> TuningResult:
    """The liquid coefficients, the scale's lag and the fill offset that make the model
    reproduce ``records`` (module docstring); ``believed`` is where the search starts."""
    if not records:
        raise ValueError('tuning needs at least one recorded pour')
    base = believed.liquid
    names = [name for name, _, _ in _BOUNDS]
    start = np.array([base.discharge_coefficient, base.glug_coefficient,
                      max(believed.scale_lag, 0.02)])
    lower = np.array([lo for _, lo, _ in _BOUNDS] + [-_FILL_OFFSET / _OFFSET_UNIT])
    upper = np.array([hi for _, _, hi in _BOUNDS] + [_FILL_OFFSET / _OFFSET_UNIT])
    count = [0]

    def unpack(x: Array) -> tuple[LiquidParameters, float, float]:
        liquid = dataclasses.replace(base, **{names[0]: start[0] * x[0],
                                              names[1]: start[1] * x[1]})
        return liquid, float(start[2] * x[2]), float(x[3] * _OFFSET_UNIT)

    def errors(x: Array) -> list[Array]:
        """The replayed scale less the readings, per pour (kg)."""
        count[0] += 1
        liquid, lag, offset = unpack(x)
        return [replay_scale(r, bottle, glass, liquid, lag, offset) - r.readings
                for r in records]

    def residuals(x: Array) -> Array:
        parts = errors(x)
        if progress is not None and count[0] % 10 == 0:
            progress(f'fit: {count[0]} model replays, scale residual {_rms(parts) * 1000:.2f} '
                     'g rms')
        return np.concatenate([e / math.sqrt(len(e)) for e in parts])   # each pour alike

    x0 = np.array([1.0, 1.0, 1.0, 0.0])
    before = _rms(errors(x0))
    # the fill offset has mirror minima: a fill tens of grams off shifts the onset, and the
    # discharge and the lag nearly hide it (a ±30 % plant's +38 g, 88 g empty against the
    # 128 g believed, was fitted as -37 g at 0.77 g rms from no offset, and as -24 g at
    # 0.59 g rms, where +38 g leaves 0.08 g); so the search starts at no offset and at either
    # side, and the best fit is kept
    solution = None
    for offset_start in _OFFSET_STARTS:
        x_start = np.array([1.0, 1.0, 1.0, offset_start / _OFFSET_UNIT])
        candidate = least_squares(residuals, x_start, bounds=(lower, upper), diff_step=1e-2,
                                  x_scale=np.array([0.3, 0.3, 0.3, 0.1]), max_nfev=60)
        if progress is not None:
            progress(f'fit from a fill offset of {offset_start * 1000:+.0f} g: '
                     f'{candidate.x[3] * _OFFSET_UNIT * 1000:+.1f} g, scale residual '
                     f'{_rms(errors(candidate.x)) * 1000:.2f} g rms')
        if solution is None or candidate.cost < solution.cost:
            solution = candidate
    assert solution is not None
    liquid, lag, offset = unpack(solution.x)
    after = _rms(errors(solution.x))
    factors = tuple(_flow_factor(r, bottle, glass, liquid, lag, offset) for r in records)
    units = np.array([start[0], start[1], start[2], _OFFSET_UNIT])
    return TuningResult(liquid, lag, offset, factors, before, after, count[0],
                        tuple(float(x) for x in _spread(solution) * units))


def _spread(solution) -> Array:
    """The standard deviations of a least-squares solution's variables: the residual's
    variance times the inverse of ``J^T J``."""
    m, n = solution.jac.shape
    variance = 2.0 * solution.cost / max(m - n, 1)
    covariance = variance * np.linalg.pinv(solution.jac.T @ solution.jac)
    return np.sqrt(np.clip(np.diag(covariance), 0.0, None))


def _rms(parts: list[Array]) -> float:
    return math.sqrt(float(np.mean(np.concatenate(parts) ** 2)))


def _flow_factor(record: Record, bottle: Bottle, glass: GlassGeometry,
                 liquid: LiquidParameters, lag: float, offset: float) -> float:
    """The factor on the outflow that fits this one pour best (the rest held)."""
    solution = least_squares(
        lambda f: replay_scale(record, bottle, glass, liquid, lag, offset, float(f[0]))
        - record.readings, [1.0], bounds=([0.3], [3.0]), diff_step=1e-2, max_nfev=15)
    return float(solution.x[0])


def tuned_parameters(believed: ControlParameters, result: TuningResult,
                     empty_mass: float) -> ControlParameters:
    """``believed`` with the fit applied; ``empty_mass`` (kg) is the empty bottle the fills
    were weighed against (the fill offset corrects it)."""
    spread = float(np.std(np.log(result.flow_factors))) if len(result.flow_factors) > 1 \
        else believed.flow_spread
    return dataclasses.replace(
        believed, liquid=result.liquid, scale_lag=result.scale_lag,
        bottle_empty_mass=empty_mass - result.fill_offset,
        flow_spread=max(spread, MIN_FLOW_SPREAD))
