"""Closing the loop on the weight: when to end a pour so the glass gets the amount asked for.

The thesis' prototype replays a motion open loop (6.7); its concept asks for the amount
(4.1 item 2, 4.2 item 4) and its outlook for the scale under the glass (8.3.1). This module is
the controller's arithmetic, on the caller's clock; it never commands the arm itself.

Model and observer
------------------
The controller runs a *shadow* of the liquid (:class:`~tams_pour.liquid.stream.Stream`
with the controller's own, tuned parameters) along the mouth poses the arm is commanded to. The
shadow says how much lands in the glass in each step, Δl; its bottle holds the measured fill
less what the filter says has landed and is in flight. The true plant differs (its
discharge, glugging, lag), which a factor ``k`` on the flow absorbs. A Kalman filter estimates

    x = [m, y, k, b]:   m+ = m + k Δl,   y+ = y + α (m+ - y),   k+ = k,   b+ = b,

m the liquid landed in the glass (kg above the tare), y the scale's first-order-lagged reading
(α = 1 - exp(-dt / τ), τ the scale's lag), b the error of the tare, from the scale readings
z = y + b + noise. The filter is linearised about its estimate (the k Δl term); k starts at 1
with the spread ``flow_spread``, and is kept within [``k_min``, ``k_max``]. Without b, the
tare's error (a tenth of a gram: the scale's rounding) would read as a flow 20 % off while
the first gram lands, and swing the prediction by grams. A reading's noise is the scale's plus
its rise rate times ``reading_jitter``: how well its time is known.

The fill
--------
The fill is the wrist sensor at rest less the empty bottle, and an untuned bottle's empty mass
is known to 30 % (38 g). A fill weighed too full makes the model expect the flow a degree
before it comes; read as a weak flow, that sends k to its floor while nothing lands, and the
filter then lags the real flow (a first motion went 41 % over its aim). Where the fill is
that uncertain (``fill_spread``, the learned empty mass's spread, at least
:data:`FILL_WEIGHED_FROM`), the controller runs a shadow and a filter for each of
:data:`FILL_HYPOTHESES` (fills -2 to +2 spreads from the weighed one), weighs them by how
likely each made the readings (their innovations' Gaussian likelihood, from the prior on the
fill), and decides with the likeliest. The fill enters the model through the onset and the
head over the lip, far from linearly, so it is no state of the one filter (which would
linearise it exactly where the flow starts); a bank keeps each filter linear in what it
estimates and lets the readings choose where the flow really began. An earlier bank chose
one candidate from the first readings at the onset and kept it (docs/amount.md); this one
weighs every candidate through the whole pour, each with its own flow factor, so a candidate
that fits the onset only by a flow factor at its floor loses weight as the flow grows. A
switch of the likeliest fill is not taken as the pour's growth (no cut is extrapolated
across it).

Prediction and decision
-----------------------
At each cycle the controller predicts the final amount if the pour were ended now:

    final = m + k (in flight + what lands while the arm goes on for the latency and then
                   brings the bottle upright along the given return),

the last integrated with the shadow along the return's mouth poses. ``offset`` is a tuned bias
(``tune_pouring``). The prediction grows by about Δ a cycle (what the last cycle added); once
``final + Δ`` reaches the target, the cut is timed ``(target - final) / Δ`` of the last
cycle's duration later (``reach``): cuts are not bound to the cycle's grid, so the decision
does not overshoot by up to a cycle's flow.

Units: kg, seconds, poses (4, 4) in the world frame.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import yaml

from ..cell.config import Bottle, Liquid
from ..errors import ConfigError
from ..files import write_text_atomic
from ..geometry.transforms import Array
from ..liquid.model import JET_SPEEDS, GlassGeometry, LiquidParameters, PourState
from ..liquid.stream import Stream
from .observer import GlassObserver

__all__ = ['ControlParameters', 'Prediction', 'Controller',
           'load_control_parameters', 'save_control_parameters']


@dataclass(frozen=True)
class ControlParameters:
    """What the controller believes and how it decides (fitted by ``tune_pouring``)."""

    liquid: LiquidParameters = field(default_factory=LiquidParameters)
    scale_lag: float = 0.25                 # s
    lag_spread: float = 0.0                 # s, how uncertain it is (the learning's)
    scale_noise: float = 6e-5               # kg, reading noise with the rounding
    # s, how well a reading's time is known (through ROS: its arrival, a few ms after the
    # scale took it); while the reading rises, that is weight: (rise rate * this) adds to the
    # noise, or the first readings of a pour swing the flow factor by 10 %
    reading_jitter: float = 0.005
    tare_spread: float = 5e-5               # kg, error of the tare (its mean reading)
    # kg, how uncertain the weighed fill is (the empty bottle's spread, which the learning
    # sets); 0: it is taken as weighed (:data:`FILL_HYPOTHESES`)
    fill_spread: float = 0.0
    flow_spread: float = 0.3                # prior spread of the flow factor k
    flow_drift: float = 0.05                # 1/sqrt(s), random walk of k while liquid lands
    k_min: float = 0.3
    k_max: float = 3.0
    latency: float = 0.3                    # s from a decision to the arm's new motion
    cycle: float = 0.02                     # s between decisions
    prediction_step: float = 0.01           # s, of the shadow along the return
    offset: float = 0.0                     # kg added to the prediction (tuned)
    # kg: the empty bottle as tune_pouring found it from where the flow starts (None: the
    # bottle table's); the fill is the wrist sensor at rest less it
    bottle_empty_mass: float | None = None
    # 'bottle/liquid' these values were fitted for (tune_pouring writes it; '' for none): for
    # another bottle or liquid they are a start, not a tuning (tams_pour.control.learning)
    tuned_for: str = ''

    def empty_mass(self, bottle: Bottle) -> float:
        """The empty mass (kg) the fill is weighed against."""
        return bottle.empty_mass if self.bottle_empty_mass is None else self.bottle_empty_mass

    def __post_init__(self) -> None:
        if not (self.scale_lag >= 0 and self.scale_noise > 0 and self.flow_spread > 0
                and self.tare_spread > 0 and self.reading_jitter >= 0
                and self.fill_spread >= 0 and self.lag_spread >= 0
                and 0 < self.k_min < 1 < self.k_max and self.latency >= 0
                and self.cycle > 0 and self.prediction_step > 0
                and math.isfinite(self.offset)
                and (self.bottle_empty_mass is None or self.bottle_empty_mass > 0)):
            raise ValueError(f'control parameters out of range: {self}')


#: the fills the controller weighs, in spreads (``fill_spread``) from the weighed one
FILL_HYPOTHESES = np.linspace(-2.0, 2.0, 9)
#: kg: the least fill spread the fills are weighed for. 10 g move the onset by about a
#: quarter of a degree (a step of the model's onset table); where the learning knows the empty
#: bottle better, the readings would choose among fills by the model's other errors (in
#: process it cost later pours up to 8 g), and the fill is taken as weighed
FILL_WEIGHED_FROM = 0.01

_FROM_TABLE = ('density', 'viscosity_factor')       # the liquid table's, not the controller's


def load_control_parameters(path: str, liquid: Liquid | None = None) -> ControlParameters:
    """The controller's parameters from a YAML file (``tune_pouring`` writes it): the keys of
    :class:`ControlParameters`, ``liquid`` a mapping of :class:`LiquidParameters`' model
    coefficients; what is missing keeps its default. The density and viscosity factor are
    ``liquid``'s (the liquid table's; None: water). Raises ConfigError naming the file and the
    key."""
    try:
        with open(path) as f:
            raw = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f'{path}: cannot read the control parameters: {err}') from err
    try:
        values = dict(raw)
        coefficients = dict(values.pop('liquid', None) or {})
        for key in _FROM_TABLE:
            if key in coefficients:
                raise ConfigError(f'{path}: liquid.{key}: the liquid\'s {key} comes from the '
                                  'liquid table (config/liquids.yaml), not from here')
        model = LiquidParameters(**coefficients)
        return ControlParameters(liquid=model.of(liquid) if liquid else model, **values)
    except (TypeError, ValueError) as err:
        raise ConfigError(f'{path}: {err}') from err


def save_control_parameters(path: str, parameters: ControlParameters, comment: str) -> None:
    """Write ``parameters`` as YAML (atomically; without the liquid table's values), ``comment``
    lines on top."""
    values = dataclasses.asdict(parameters)
    for key in _FROM_TABLE:
        values['liquid'].pop(key)
    values = _plain(values)
    text = ''.join(f'# {line}\n' for line in comment.splitlines())
    write_text_atomic(path, text + yaml.safe_dump(values, sort_keys=False))


def _plain(value):
    """``value`` with numpy scalars as Python numbers (YAML's safe dumper knows only those)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value.item() if isinstance(value, np.generic) else value


class _Hypothesis:
    """One fill the bottle may hold (``offset`` kg from the weighed one): its shadow, its
    observer, the recent estimates of its lagged reading and its log-weight."""

    def __init__(self, shadow: Stream, observer: GlassObserver, weighed: float, offset: float,
                 log_weight: float, by_wrist: bool = False) -> None:
        self.shadow, self.observer = shadow, observer
        self.offset, self.log_weight = offset, log_weight
        self.by_wrist = by_wrist
        # (time s, the lagged reading's estimate kg) of the last steps: a reading that arrives
        # after the state has passed its time is moved to the present by the model's change
        self.lagged: collections.deque[tuple[float, float]] = collections.deque(maxlen=64)
        self.fill = 0.0
        self.hold(weighed)

    def hold(self, weighed: float) -> None:
        """The bottle weighed ``weighed`` kg: this fill is that and its offset, within what
        the bottle can hold; the shadow holds it."""
        self.fill = float(np.clip(weighed + self.offset, 0.0, self.shadow.capacity))
        self.shadow.set_fill(self.fill)

    def step(self, t: float, dt: float, pose: Array) -> None:
        """On to ``t`` s, ``dt`` s later, with the mouth at ``pose`` (4, 4)."""
        # the shadow's bottle holds what the scale says has left it (landed, and in flight by
        # the flow factor), not the shadow's own outflow nor k times it: near the onset a
        # small error in the flow grows k, k times the outflow empties the shadow, its flow
        # stops, and k grows on (a runaway to k_max seen on slow pours)
        observer, shadow = self.observer, self.shadow
        left = max(observer.landed, 0.0) + observer.k * shadow.in_flight
        shadow.state.bottle = max(self.fill - left, 0.0)
        before_landed = shadow.landed
        shadow.advance(t, pose)
        observer.predict(shadow.landed - before_landed, dt)
        self.lagged.append((t, self.measured()))

    def unlanded(self) -> float:
        """kg the readings see beyond the landed estimate, per unit of k: by the wrist, the
        shadow's liquid in flight and spilled (it weighs what left the bottle); by the scale,
        none."""
        return self.shadow.in_flight + self.shadow.spilled if self.by_wrist else 0.0

    def measured(self) -> float:
        """kg the readings should show now (less the tare's error), by this estimate."""
        return float(self.observer.x[1] + self.observer.x[2] * self.unlanded())

    def lagged_change(self, since: float) -> float:
        """The model's change (kg) of what the readings show from ``since`` s to the
        present."""
        if not self.lagged:
            return 0.0
        times = [t for t, _ in self.lagged]
        values = [y for _, y in self.lagged]
        return float(self.measured() - np.interp(since, times, values))


@dataclass(frozen=True)
class Prediction:
    """One cycle's view, kg: landed (estimated), in flight and still to come, the final."""

    time: float
    landed: float
    in_flight: float
    to_come: float
    final: float
    k: float
    rate: float                      # kg/s landing, the shadow's times k
    reach: float | None              # s from now, when a cut reaches the target (0:
                                     # already; None: not before the next cycle)
    spill: float = 0.0               # what the return would spill, by the model with the
                                     # stream leaving the lip as fast or 30 % off
    fill_offset: float = 0.0         # kg, the likeliest fill less the weighed one

    @property
    def stop(self) -> bool:
        return self.reach is not None


class Controller:
    """Decides when a pour ends (module docstring).

    Parameters
    ----------
    bottle : Bottle
        The database's bottle; its empty mass is the controller's, not the plant's.
    glass : GlassGeometry
        The glass in the world frame (as localised).
    parameters : ControlParameters
    fill : float, kg
        The measured liquid in the bottle at the start.
    target : float, kg
        The amount asked for.
    spout : bool
    by_wrist : bool
        The readings are the wrist's (kg that left the bottle, :mod:`.wrist_weight`), not
        the scale's; ``parameters`` then describe the wrist (:func:`wrist_parameters`).
    """

    def __init__(self, bottle: Bottle, glass: GlassGeometry, parameters: ControlParameters,
                 fill: float, target: float, spout: bool = False,
                 by_wrist: bool = False) -> None:
        self.p = parameters
        self.target = float(target)
        self.fill = float(fill)
        first = Stream(bottle, glass, parameters.liquid, 0.0, spout)
        spread = parameters.fill_spread
        weighed = spread >= FILL_WEIGHED_FROM
        offsets = FILL_HYPOTHESES * spread if weighed else np.zeros(1)
        self._hypotheses: list[_Hypothesis] = []
        for offset in offsets:
            shadow = first if not self._hypotheses else Stream(
                bottle, glass, parameters.liquid, 0.0, spout, model=first.model)
            prior = -0.5 * (offset / spread) ** 2 if weighed else 0.0
            self._hypotheses.append(_Hypothesis(shadow, GlassObserver(parameters), self.fill,
                                                float(offset), prior, by_wrist))
        self._mode = len(offsets) // 2           # the weighed fill itself
        self.tare: float | None = None
        self._time: float | None = None
        self._pose = np.eye(4)
        self.history: list[Prediction] = []

    @property
    def shadow(self) -> Stream:
        """The liquid as the likeliest fill (:data:`FILL_HYPOTHESES`) has it."""
        return self._hypotheses[self._mode].shadow

    @property
    def shadows(self) -> list[Stream]:
        """The liquid as each fill weighed (:data:`FILL_HYPOTHESES`) has it."""
        return [hypothesis.shadow for hypothesis in self._hypotheses]

    @property
    def likeliest(self) -> int:
        """Which of :attr:`shadows` the readings make the likeliest."""
        return self._mode

    @property
    def observer(self) -> GlassObserver:
        """The likeliest fill's estimate of the glass."""
        return self._hypotheses[self._mode].observer

    @property
    def fill_offset(self) -> float:
        """How much more (kg) the likeliest fill holds than the weighed one."""
        return self._hypotheses[self._mode].offset

    # -- measurements -------------------------------------------------------------------------

    def reweigh(self, fill: float) -> None:
        """The bottle weighed again before any liquid left it (kg; the wrist's fit over the
        approach, :mod:`.wrist_weight`): each fill weighed moves with it. Raises ValueError
        once the model has poured."""
        if any(h.shadow.landed + h.shadow.in_flight + h.shadow.spilled > 0
               for h in self._hypotheses):
            raise ValueError('the fill is reweighed only before the flow')
        self.fill = float(fill)
        for hypothesis in self._hypotheses:
            hypothesis.hold(self.fill)

    def set_tare(self, reading: float) -> None:
        """The scale's reading (kg) with the glass before the pour."""
        self.tare = float(reading)

    def advance(self, t: float, world2mouth: Array, reading: float | None,
                reading_time: float | None = None) -> None:
        """Up to time ``t`` s with the mouth at ``world2mouth`` (4, 4) since the last call (the
        caller passes the pose of the interval, e.g. at its middle); a scale reading (kg, as
        published) if one arrived, taken at ``reading_time`` s (default ``t``): it corrects the
        estimate at its own time (a reading compared with a later state would make a rising
        flow look weaker than it is). A reading taken before the state's present (it arrived
        late, or after the cycle its time falls in) is compared with the present by the
        model's change of the lagged reading since it was taken (extrapolating the measurement
        over its delay, a few tens of ms against the scale's 0.25 s lag)."""
        self._pose = world2mouth
        if self._time is None:
            self._time = t
            for hypothesis in self._hypotheses:
                hypothesis.shadow.time = t
        if reading is not None and reading_time is not None and reading_time <= self._time:
            self._correct(reading, since=reading_time)
            reading = None
        if reading is not None and reading_time is not None and self._time < reading_time < t:
            self._step(reading_time)
            self._correct(reading)
            reading = None
        self._step(t)
        if reading is not None:
            self._correct(reading)

    def _step(self, t: float) -> None:
        assert self._time is not None
        dt = t - self._time
        if dt <= 0:
            return
        for hypothesis in self._hypotheses:
            hypothesis.step(t, dt, self._pose)
        self._time = t

    def _correct(self, reading: float, since: float | None = None) -> None:
        """Each fill's estimate corrected by a scale ``reading`` (kg, as published) taken at
        ``since`` s (None: now), and weighed by how likely it made the reading."""
        if self.tare is None:
            raise ValueError('a scale reading before the tare: call set_tare first')
        for hypothesis in self._hypotheses:
            late = 0.0 if since is None else hypothesis.lagged_change(since)
            hypothesis.log_weight += hypothesis.observer.correct(reading - self.tare + late,
                                                                 hypothesis.unlanded())
        weights = [h.log_weight for h in self._hypotheses]
        best = max(weights)
        for hypothesis in self._hypotheses:        # kept near 0: only their ratios count
            hypothesis.log_weight -= best
        self._mode = int(np.argmax(weights))

    def onset(self) -> float:
        """The tilt (rad) at which what the bottle holds now starts to flow, by the model."""
        model = self.shadow.model
        return model.onset_tilt(self.shadow.state.bottle / model.liquid.density)

    # -- prediction ---------------------------------------------------------------------------

    def predict(self, ahead: Callable[[Array], Array], ahead_duration: float,
                returning: Array, return_dt: float | Array, keep: bool = True) -> Prediction:
        """The final amount if the pour ended now.

        Parameters
        ----------
        ahead : callable, s (m,) -> (m, 4, 4)
            The mouth poses the current motion reaches ``s`` s from now (0 <= s <= latency).
        ahead_duration : float, s
            How long the current motion goes on before the return starts (the latency).
        returning : array, shape (n, 4, 4)
            Mouth poses of the return, ``return_dt`` s apart (or each its own, (n,) s), from
            where it starts.
        keep : bool
            Add it to :attr:`history` (the next prediction's step is taken from the last
            kept; a caller weighing several returns keeps the one it takes).
        """
        p, k = self.p, self.observer.k
        trial = PourState(self.shadow.model, self.shadow.glass, self.shadow.state.bottle,
                          self.shadow.state.in_glass, JET_SPEEDS)
        before = trial.in_glass
        h = p.prediction_step
        times = np.arange(0.0, ahead_duration, h)
        poses = np.concatenate([ahead(times), returning]) if len(times) else returning
        each = np.broadcast_to(np.asarray(return_dt, dtype=float), (len(returning),))
        durations = np.concatenate([np.minimum(h, ahead_duration - times), each])
        substeps = np.concatenate([np.full(len(times), h), each])
        # on the return, the steps end once it is upright enough for what is left
        trial.steps(poses, durations, substeps, upright_from=len(times))
        to_come = k * (trial.in_glass - before)
        # the stream 30 % slower and faster too (the scale tells the flow, not the jet's
        # speed), by where it lands only: three whole trials would not fit a cycle
        spill = k * max(trial.spilled, *trial.jet_spilled)
        in_flight = k * self.shadow.in_flight
        rate = k * self.shadow.rate
        final = self.observer.landed + in_flight + to_come + p.offset
        # a cut one cycle later would add about what the last cycle added, over the time the
        # last cycle took (through ROS cycles run late: a step timed as a nominal cycle would
        # start the cut early by the difference)
        now = float(self._time or 0.0)
        last = self.history[-1] if self.history else None
        # (another fill became the likeliest since: the step is that change, not the pour's)
        step = final - last.final if last and last.fill_offset == self.fill_offset else 0.0
        interval = now - last.time if last else 0.0
        if final >= self.target:
            reach: float | None = 0.0
        elif step > 0 and interval > 0 and final + step >= self.target:
            reach = (self.target - final) / step * interval
        else:
            reach = None
        prediction = Prediction(now, self.observer.landed, in_flight,
                                to_come, final, k, rate, reach, spill, self.fill_offset)
        if keep:
            self.history.append(prediction)
        return prediction


