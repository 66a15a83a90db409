"""Learning from every pour: each pour's record updates what the cell believes of its bottle
and liquid, with the uncertainty, so the next pour starts from what this one taught.

``tune_pouring`` (:mod:`~tams_pour.control.tuning`) fits four deliberate pours; a bartender
changes bottles and liquids all evening and calibrates none of them. So after every pour that
ran cleanly, its record (the executed joint states as mouth poses, the glass scale's readings,
the weighed fill) updates an :class:`Estimate` of four values: the liquid's
``discharge_coefficient`` and ``glug_coefficient``, the scale's lag and the empty bottle's
mass (through the fill offset, :mod:`~tams_pour.control.tuning`'s module docstring).

**The estimator** is a maximum a posteriori fit, one pour at a time: the scale replayed
through the model (:func:`~tams_pour.control.tuning.replay_scale`) against the readings, the
pour's residual weighed as :data:`MODEL_RMS` (what the model leaves of a pour, its correlated
readings counting as :data:`INDEPENDENT`), plus the previous estimate as a Gaussian prior;
the posterior's spread is the inverse of the Gauss-Newton information at the optimum (``J^T
J`` of ``scipy.optimize.least_squares``' Jacobian of the whitened residuals). A Kalman update
would linearise a replay that is far from linear in the fill offset (the onset moves with it,
and the fit has mirror minima): the fit starts, as ``tune_pouring``'s, at no offset and at
either side. Between pours each spread grows by :data:`DRIFT` of its value (a bottle is
refilled, a liquid warms), so the estimate never freezes.

The uncertainty reaches the controller: its flow factor's prior spread is the larger relative
spread of the two coefficients (not below
:data:`~tams_pour.control.tuning.MIN_FLOW_SPREAD`), so an untuned liquid's flow factor
follows the scale at once and a learned one holds.

**The database** (:class:`LearnedDatabase`) is a YAML file of one entry per bottle and
liquid, written atomically after each update, with the previous values kept (newest first, at
most :data:`KEEP`). An entry the file lacks starts from the controller's values: as certain as
its file says where ``tune_pouring`` fitted them for this bottle and liquid, 30 % uncertain
otherwise (:func:`prior_estimate`). Masses in kg, times in s.
"""
from __future__ import annotations

import dataclasses
import datetime
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import yaml
from scipy.optimize import least_squares

from ..cell.config import Bottle
from ..errors import ConfigError
from ..files import write_text_atomic
from ..geometry.transforms import Array
from ..liquid.model import GlassGeometry
from .amount import AmountOutcome
from .controller import ControlParameters
from .tuning import MIN_FLOW_SPREAD, Record, TuningResult, replay_scale

if TYPE_CHECKING:
    from .preparation import AmountRequest
    from .sequence import AmountSequence

__all__ = ['LEARNED', 'Estimate', 'LearnedDatabase', 'Learning', 'prior_estimate',
           'learned_control', 'update_estimate', 'record_of', 'tuned_estimate', 'entry_key',
           'UNTUNED_SPREAD']

#: the learned values, in an estimate's order
LEARNED = ('discharge_coefficient', 'glug_coefficient', 'scale_lag', 'bottle_empty_mass')
#: relative spread of a value no pour and no fit has taught (the controller's default prior)
UNTUNED_SPREAD = ControlParameters().flow_spread
#: relative growth of each spread from one pour to the next
DRIFT = 0.02
#: kg: the rms a pour's scale residual is weighed as (the model's error, not the scale's noise)
MODEL_RMS = 3e-4
#: independent residuals a pour counts as (its readings come at 50 Hz, but the model's error
#: in them is correlated over the scale's lag and the flow's phases: a few seconds of flow).
#: At 40 a fast plant's discharge was 3.4 of its spreads off after two pours, one motion was
#: trusted and went 9 g over; at 15 the spreads cover it (docs/results.md, 2026-12-24 third)
INDEPENDENT = 15
#: previous versions of an entry kept in the database
KEEP = 10
_STARTS = (0.0, -0.05, 0.05)    # kg, fill offsets the fit starts at
_LOWER = np.array([0.3, 0.2, 0.1, -0.2])      # of the mean (the offset: kg); a lag > 0
_UPPER = np.array([3.0, 4.0, 4.0, 0.2])


@dataclass(frozen=True)
class Estimate:
    """What the pours taught: ``mean`` and ``std`` (4,) in :data:`LEARNED`'s order and
    units, from ``pours`` pours, ``updated`` (ISO time) ``by`` (what updated it last)."""

    mean: tuple[float, ...]
    std: tuple[float, ...]
    pours: int = 0
    updated: str = ''
    by: str = 'the controller\'s values'

    def __post_init__(self) -> None:
        if (len(self.mean) != len(LEARNED) or len(self.std) != len(LEARNED)
                or not all(math.isfinite(v) and v > 0 for v in self.mean + self.std)):
            raise ValueError(f'an estimate needs {len(LEARNED)} positive means and spreads '
                             f'({", ".join(LEARNED)}), got {self.mean} +- {self.std}')

    def value(self, name: str) -> float:
        return self.mean[LEARNED.index(name)]

    def spread(self, name: str) -> float:
        return self.std[LEARNED.index(name)]


def prior_estimate(control: ControlParameters, bottle: Bottle, liquid: str,
                   spread: float | None = None) -> Estimate:
    """The controller's values for ``bottle`` with ``liquid``, each ``spread`` of itself
    uncertain (None: as certain as the controller's file says its flow is, ``flow_spread``,
    where it was tuned for this bottle and liquid, :data:`UNTUNED_SPREAD` otherwise)."""
    if spread is None:
        tuned = control.tuned_for == entry_key(bottle.name, liquid)
        spread = control.flow_spread if tuned else UNTUNED_SPREAD
    mean = (control.liquid.discharge_coefficient, control.liquid.glug_coefficient,
            max(control.scale_lag, 0.02), control.empty_mass(bottle))
    return Estimate(tuple(float(v) for v in mean), tuple(float(spread * v) for v in mean))


def entry_key(bottle: str, liquid: str) -> str:
    """How a bottle with a liquid is named (``ControlParameters.tuned_for``)."""
    return f'{bottle}/{liquid}'


def tuned_estimate(tuned: ControlParameters, result: TuningResult, bottle: Bottle,
                   pours: int) -> Estimate:
    """What ``tune_pouring``'s fit of ``pours`` pours says (``tuned``: its values applied):
    the fit's spreads, each not below 1 % of its value (a fit's formal spread leaves out
    the model's own error)."""
    mean = (tuned.liquid.discharge_coefficient, tuned.liquid.glug_coefficient,
            max(tuned.scale_lag, 0.02), tuned.empty_mass(bottle))
    spread = result.spread or tuple(0.0 for _ in mean)
    std = tuple(float(max(s, 0.01 * m)) for s, m in zip(spread, mean))
    return Estimate(tuple(float(m) for m in mean), std, pours, _now(),
                    f'tune_pouring ({pours} pours)')


def learned_control(control: ControlParameters, estimate: Estimate) -> ControlParameters:
    """``control`` with the estimate's values, its flow factor's prior spread the coefficients'
    relative spread (module docstring)."""
    liquid = dataclasses.replace(control.liquid,
                                 discharge_coefficient=estimate.value('discharge_coefficient'),
                                 glug_coefficient=estimate.value('glug_coefficient'))
    # the flow factor stands for both coefficients: a pour in the glugging regime needs the
    # glugging's spread even where the discharge is well known
    relative = max(estimate.spread(name) / estimate.value(name)
                   for name in ('discharge_coefficient', 'glug_coefficient'))
    return dataclasses.replace(control, liquid=liquid, scale_lag=estimate.value('scale_lag'),
                               bottle_empty_mass=estimate.value('bottle_empty_mass'),
                               flow_spread=max(MIN_FLOW_SPREAD, float(relative)),
                               # the fill is weighed against the empty bottle: as uncertain
                               fill_spread=estimate.spread('bottle_empty_mass'),
                               lag_spread=estimate.spread('scale_lag'))


def update_estimate(estimate: Estimate, record: Record, bottle: Bottle, glass: GlassGeometry,
                    control: ControlParameters, by: str) -> Estimate:
    """The estimate after one pour (module docstring). ``control`` is what the pour ran with
    (the liquid model's other values; ``record.fill`` was weighed against its empty mass)."""
    prior_std = np.hypot(np.array(estimate.std), DRIFT * np.array(estimate.mean))
    mean = np.array(estimate.mean)
    weighed_against = control.empty_mass(bottle)
    # the offset's prior: the fill as the estimate's empty bottle would have weighed it
    prior = np.array([mean[0], mean[1], mean[2], weighed_against - mean[3]])
    sigma = prior_std.copy()
    n = len(record.readings)

    def residuals(x: Array) -> Array:
        liquid = dataclasses.replace(control.liquid, discharge_coefficient=x[0],
                                     glug_coefficient=x[1])
        scale = replay_scale(record, bottle, glass, liquid, x[2], x[3]) - record.readings
        return np.concatenate([scale / (math.sqrt(n / INDEPENDENT) * MODEL_RMS),
                               (x - prior) / sigma])

    lower = np.append(_LOWER[:3] * mean[:3], _LOWER[3])
    upper = np.append(_UPPER[:3] * mean[:3], _UPPER[3])
    best = None
    for start in _STARTS:
        x0 = np.clip(prior + np.array([0.0, 0.0, 0.0, start]), lower + 1e-9, upper - 1e-9)
        fit = least_squares(residuals, x0, bounds=(lower, upper), x_scale=sigma,
                            diff_step=1e-2, max_nfev=40)
        if best is None or fit.cost < best.cost:
            best = fit
    assert best is not None
    information = best.jac.T @ best.jac
    covariance = np.linalg.pinv(information)
    std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    std = np.minimum(np.maximum(std, 1e-3 * np.abs(prior) + 1e-9), prior_std)
    x = best.x
    new_mean = (float(x[0]), float(x[1]), float(x[2]), float(weighed_against - x[3]))
    return Estimate(new_mean, tuple(float(s) for s in std), estimate.pours + 1, _now(), by)


def record_of(outcome: AmountOutcome, mouths: Callable[[Array], Array],
              spout: bool) -> Record | None:
    """The record a pour's outcome gives (None: it cannot teach: a fault or a cancel ended
    it, or the glass scale did not weigh it)."""
    if (outcome.fault or outcome.canceled or outcome.poured_by != 'scale'
            or not outcome.executed or len(outcome.readings) < 3 or not outcome.final):
        return None
    t, q, _ = outcome.executed
    t = np.asarray(t, dtype=float)
    keep = np.concatenate([[True], np.diff(t) > 0])
    readings = np.asarray(outcome.readings, dtype=float)
    if keep.sum() < 2:
        return None
    return Record(t[keep], mouths(np.asarray(q)[keep]), readings[:, 0], readings[:, 1],
                  float(outcome.model_fill if math.isfinite(outcome.model_fill)
                        else outcome.fill), spout)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%dT%H:%M:%SZ')


class LearnedDatabase:
    """The learned values of every bottle and liquid, in the YAML file ``path`` (module
    docstring); a file that does not exist yet is an empty database."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._raw = self._read()

    def _read(self) -> dict:
        if not os.path.exists(self.path):
            return {}
        try:
            with open(self.path) as f:
                raw = yaml.safe_load(f) or {}
        except (OSError, yaml.YAMLError) as err:
            raise ConfigError(f'{self.path}: cannot read the learned values: {err}') from err
        if not isinstance(raw, dict):
            raise ConfigError(f'{self.path}: the learned values must be a mapping of bottles')
        return raw

    def estimate(self, bottle: str, liquid: str) -> Estimate | None:
        """The entry of ``bottle`` with ``liquid`` (None: none yet)."""
        entry = (self._raw.get(bottle) or {}).get(liquid)
        if entry is None:
            return None
        try:
            return _estimate(entry)
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f'{self.path}: {bottle}.{liquid}: a bad entry ({err})') from err

    def previous(self, bottle: str, liquid: str) -> list[Estimate]:
        """The entry's earlier versions, newest first."""
        entry = (self._raw.get(bottle) or {}).get(liquid) or {}
        return [_estimate(e) for e in entry.get('previous', [])]

    def store(self, bottle: str, liquid: str, estimate: Estimate) -> None:
        """Write ``estimate`` as the entry (atomically), the old one first among its
        previous."""
        entries = self._raw.setdefault(bottle, {})
        old = entries.get(liquid)
        previous = []
        if old is not None:
            previous = [{k: v for k, v in old.items() if k != 'previous'}] + list(
                old.get('previous', []))
        entries[liquid] = dict(_entry(estimate), previous=previous[:KEEP])
        text = ('# What the pours taught of each bottle and liquid (tams_pour.control.learning)'
                ':\n# [value, standard deviation] in kg and s; written after every pour and by'
                ' tune_pouring.\n')
        write_text_atomic(self.path, text + yaml.safe_dump(self._raw, sort_keys=True))


def _entry(estimate: Estimate) -> dict:
    """The YAML of an estimate (plain numbers: numpy's scalars are not YAML's)."""
    return dict({name: [float(m), float(s)]
                 for name, m, s in zip(LEARNED, estimate.mean, estimate.std)},
                pours=int(estimate.pours), updated=str(estimate.updated), by=str(estimate.by))


def _estimate(entry: dict) -> Estimate:
    pairs = [entry[name] for name in LEARNED]
    return Estimate(tuple(float(p[0]) for p in pairs), tuple(float(p[1]) for p in pairs),
                    int(entry.get('pours', 0)), str(entry.get('updated', '')),
                    str(entry.get('by', '')))


class Learning:
    """The learning of one cell: its bottle and liquid's entry in ``database``, the
    controller's values ``base`` where the entry is missing."""

    def __init__(self, database: LearnedDatabase, bottle: Bottle, liquid: str,
                 base: ControlParameters) -> None:
        self.database, self.bottle, self.liquid, self.base = database, bottle, liquid, base

    @property
    def estimate(self) -> Estimate:
        found = self.database.estimate(self.bottle.name, self.liquid)
        return (found if found is not None else
                prior_estimate(self.base, self.bottle, self.liquid))

    def control(self) -> ControlParameters:
        """The controller's values for the next pour."""
        return learned_control(self.base, self.estimate)

    def after_pour(self, sequence: AmountSequence, request: AmountRequest,
                   outcome: AmountOutcome) -> str:
        """Update the entry from the pour ``sequence`` just ran (with its control, its glass);
        returns what it learned, or why not, as a line for the log."""
        by = f'a pour of {request.amount * 1000:.1f} g ({request.kind})'
        if sequence.glass_in_world is None:
            return f'learned nothing from {by}: it was refused before it was planned'
        return self.learn(outcome, sequence.glass_in_world, sequence.mouths,
                          request.kind == 'spout', sequence.control, by)

    def learn(self, outcome: AmountOutcome, glass: GlassGeometry,
              mouths: Callable[[Array], Array], spout: bool, control: ControlParameters,
              by: str) -> str:
        """Update the entry from a pour (run with ``control``, the glass ``glass``); returns
        what it learned, or why not, as a line for the log."""
        record = record_of(outcome, mouths, spout)
        if record is None:
            return 'learned nothing from this pour (a fault or cancel ended it, or the glass ' \
                   'scale did not weigh it)'
        before = self.estimate
        after = update_estimate(before, record, self.bottle, glass, control, by)
        self.database.store(self.bottle.name, self.liquid, after)
        return (f'learned from {by} ({after.pours} pours of {self.bottle.name} with '
                f'{self.liquid}): ' + ', '.join(
                    f'{name} {b:.4g} -> {a:.4g} +- {s:.2g}' for name, b, a, s in zip(
                        LEARNED, before.mean, after.mean, after.std)))
