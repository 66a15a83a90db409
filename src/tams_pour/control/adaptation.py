"""Choosing and adapting a recorded motion for a requested amount and fill (thesis 4.2).

The thesis lists what a pour must adapt to (table 4.1). Two of its parameters change the
motion itself, and this module does both before the motion is planned:

- **Amount of liquid inside the bottle** (4.2 item 5): "the angle at which liquid starts
  pouring out of the bottle depends on it". The recorded person tilted to make *their* fill
  flow; with another fill the flow starts at another tilt. The tilt profile is shifted by
  Δ = onset(fill) - onset(recorded fill), the onsets from the bottle model
  (:meth:`~tams_pour.liquid.model.BottleModel.onset_tilt`). The shift fades in over the lower
  half of the recorded onset, so upright stays upright; each pose turns about its horizontal
  tilt axis through the mouth, which stays where the person held it.
- **Amount to be poured** (4.2 item 4): the pour ends when the weight says so
  (:mod:`tams_pour.control.controller`) by bringing the bottle upright, so the motion must pour
  *at least* the amount, and must come to the onset slowly enough that the arm can stop the
  tilt in time (from 20 deg below the onset on, at most 0.35 rad/s, as careful people pour). Where
  the model says it would pour less than ``margin`` times the amount, the time in which the
  bottle flows is stretched (the person's hold, slowed), and where that is not enough the
  bottle tilts further (5 deg steps: a recorded tilt just past the onset leaves little head
  over the lip, so the flow is slow however long it lasts), the least change that would pour
  enough without the model seeing a spill. Where the motion spills as shifted (a full bottle's
  stream leaves the lip fast and can overshoot the glass), the bottle tilts 4, 8 or 12 deg less.
  Shortening needs no change of the motion: the controller ends the pour early.

The spill is checked with the stream leaving the lip
:data:`~tams_pour.liquid.model.JET_SPREAD` slower and faster for the same flow
(:func:`~tams_pour.liquid.model.jet_variants`): the scale tells the tuner the flow, not the
jet's speed, which sets where the stream lands.

Types (thesis p. 45, table 5.1): ``normal``, ``high``, ``slow``, ``spout``.
Angles in rad, masses in kg, times in seconds.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import RequestRefused
from ..geometry.transforms import Array, matrix_from_rotation_vector, quaternion_from_matrix
from ..liquid.model import BottleModel, GlassGeometry, jet_variants, simulate_pour
from ..motion.motion import Motion, MotionMeta

__all__ = ['POUR_TYPES', 'pour_type', 'rank_motions', 'Adaptation', 'adapt_motion',
           'choose_and_adapt', 'needed', 'shift_tilt', 'stretch_flow']

POUR_TYPES = ('normal', 'high', 'slow', 'spout')
_STRETCHES = (1.0, 1.5, 2.0, 3.0, 4.0)
#: the stretched part begins this far below the onset, and tilts no faster than MAX_TILT_RATE:
#: a pour is ended by bringing the bottle upright, and an arm that tilts fast overshoots the
#: tilt (and the amount) while it brakes
APPROACH = np.radians(20.0)
MAX_TILT_RATE = 0.35                     # rad/s
#: beyond the shift, the least change first; the lower ones for a stream that overshoots
_EXTRA_TILTS = tuple(np.radians([0.0, -4.0, 5.0, -8.0, 10.0, -12.0, 15.0, 20.0, 25.0, 30.0]))


def pour_type(meta: MotionMeta) -> str:
    """The pouring type of a recorded motion (a spout wins over height and speed)."""
    if meta.spout:
        return 'spout'
    if meta.high:
        return 'high'
    if meta.slow:
        return 'slow'
    return 'normal'


def rank_motions(motions: Iterable[Motion], kind: str, amount: float,
                 fill: float) -> list[Motion]:
    """Valid motions of type ``kind``, best first for pouring ``amount`` kg from ``fill`` kg.

    The cost weighs a recorded fill unlike this one (the tilt shift then has to do more) and a
    recorded amount below the request (the hold has to be stretched) against their spreads in
    the data; more poured than asked costs a quarter as much (the controller cuts it short).
    """
    if kind not in POUR_TYPES:
        raise RequestRefused(f'unknown pouring type {kind!r} (one of '
                             f'{", ".join(POUR_TYPES)})')
    valid = [m for m in motions if m.meta.valid and pour_type(m.meta) == kind]
    if not valid:
        raise RequestRefused(f'there is no valid motion of type {kind!r}')
    poured = np.array([m.meta.poured_mass for m in valid])
    initial = np.array([m.meta.initial_mass for m in valid])
    p_spread = max(float(poured.std()), 0.01)
    i_spread = max(float(initial.std()), 0.02)
    short = np.maximum(amount - poured, 0.0) / p_spread
    extra = np.maximum(poured - amount, 0.0) / p_spread
    cost = 4 * short ** 2 + extra ** 2 + ((initial - fill) / i_spread) ** 2
    return [valid[i] for i in np.argsort(cost, kind='stable')]


@dataclass(frozen=True)
class Adaptation:
    """What was done to a motion: the tilt shift (rad), the stretch of its flowing part, the
    open-loop amount the controller's model expects of it (kg) and the onsets (rad)."""

    motion: Motion
    tilt_shift: float
    stretch: float
    expected: float
    onset_recorded: float
    onset: float


def _tilt_axes(z: Array) -> Array:
    """Horizontal tilt axes (n, 3) (z_world x axis, normalised) of bottle axes z (n, 3)."""
    h = np.stack([-z[:, 1], z[:, 0], np.zeros(len(z))], axis=1)
    norm = np.linalg.norm(h, axis=1, keepdims=True)
    return np.where(norm > 1e-9, h / np.maximum(norm, 1e-12), np.array([1.0, 0.0, 0.0]))


def shift_tilt(motion: Motion, shift: float, onset_recorded: float) -> Motion:
    """``motion`` with each tilt increased by ``shift`` rad, faded in from half the recorded
    onset to the onset (smoothstep), the mouth positions unchanged; tilts stay within
    0..175 deg."""
    T = motion.transforms()
    z = T[:, :3, 2]
    tilt = np.arccos(np.clip(z[:, 2], -1.0, 1.0))
    low, high = 0.5 * onset_recorded, max(onset_recorded, 1e-6)
    u = np.clip((tilt - low) / max(high - low, 1e-6), 0.0, 1.0)
    weight = u * u * (3 - 2 * u)
    turn = np.clip(tilt + shift * weight, 0.0, np.radians(175.0)) - tilt
    R = matrix_from_rotation_vector(_tilt_axes(z) * turn[:, None]) @ T[:, :3, :3]
    return replace(motion, quaternion=quaternion_from_matrix(R))


def stretch_flow(motion: Motion, flowing: Array, factor: float) -> Motion:
    """``motion`` with the time between its first and last flowing pose (mask (n,))
    multiplied by ``factor``; the poses stay, later times move on."""
    if factor == 1.0 or not np.any(flowing):
        return motion
    index = np.flatnonzero(flowing)
    t0, t1 = motion.time[index[0]], motion.time[index[-1]]
    t = motion.time
    warped = np.where(t <= t0, t, np.where(t <= t1, t0 + factor * (t - t0),
                                           t + (factor - 1) * (t1 - t0)))
    return replace(motion, time=warped)


def _slowing(t: Array, tilt: Array, window: Array) -> float:
    """The stretch (>= 1) that brings the tilt rate inside ``window`` down to
    :data:`MAX_TILT_RATE`."""
    if window.sum() < 2:
        return 1.0
    rate = np.abs(np.gradient(tilt, t))[window]
    return max(1.0, float(np.percentile(rate, 98)) / MAX_TILT_RATE)


def needed(amount: float, fill: float, margin: float) -> float:
    """What a motion must pour in the model (kg) for ``amount`` from ``fill``: ``margin``
    times the amount, or the amount and 80 % of the rest where that is less (a request near
    all there is cannot get the full margin)."""
    return min(margin * amount, amount + 0.8 * max(fill - amount, 0.0))


def _poured(models: Sequence[BottleModel], motion: Motion, fill: float,
            glass: GlassGeometry, amount: float, step: float = 0.02) -> tuple[float, float]:
    """(poured by the first model, most spilled by any) kg along the motion's poses about
    ``step`` s apart; the spill counts until the glass holds ``amount`` (where the controller
    will end the pour)."""
    index = np.unique(np.searchsorted(motion.time, np.arange(motion.time[0], motion.time[-1],
                                                             step)))
    index = np.union1d(index, [len(motion) - 1])
    t, poses = motion.time[index], motion.transforms()[index]
    results = [simulate_pour(model, t, poses, fill, glass, substep=step) for model in models]
    return results[0].poured, max(result.spilled_before(amount) for result in results)


def adapt_motion(motion: Motion, model: BottleModel, fill: float, amount: float,
                 glass: GlassGeometry, margin: float = 1.5, max_spill: float = 1e-4,
                 jets: bool = True, abort: Callable[[str], None] | None = None) -> Adaptation:
    """Shift the tilt for ``fill`` kg, and stretch the flow and tilt further for ``amount``
    kg (module docstring).

    Parameters
    ----------
    motion : Motion
        Bottle-mouth poses in the glass frame.
    model : BottleModel
        The controller's model of the bottle (with or without the spout, as poured).
    fill, amount : float, kg
    glass : GlassGeometry
        The glass in the motion's frame (the glass frame: identity pose).
    margin : float
        The motion must pour this many times the amount (the controller ends it), or 80 % of
        what the bottle holds beyond the amount, where that is less.
    max_spill : float, kg
        A variant the model sees spilling more is not taken.
    jets : bool
        Check the spill with :func:`jet_variants` of the model too.
    abort : callable (doing: str) -> None, optional
        Called before each trial (a cancel raises there).
    """
    models = [model, *jet_variants(model)] if jets else [model]
    rho = model.liquid.density
    recorded = min(max(motion.meta.initial_mass, 1e-3), model.capacity * rho)
    fill = min(fill, model.capacity * rho)
    onset_recorded = model.onset_tilt(recorded / rho)
    onset = model.onset_tilt(fill / rho)
    shift = onset - onset_recorded
    need = needed(amount, fill, margin)
    best: Adaptation | None = None
    for extra in _EXTRA_TILTS:
        shifted = shift_tilt(motion, shift + extra, onset_recorded)
        tilt = shifted.tilt()
        flowing = tilt >= onset - APPROACH
        slowest = _slowing(shifted.time, tilt, flowing)
        for factor in sorted({max(f, slowest) for f in _STRETCHES}):
            if abort is not None:
                abort(f'adapting motion {motion.meta.id}')
            candidate = stretch_flow(shifted, flowing, factor)
            poured, spilled = _poured(models, candidate, fill, glass, amount)
            if spilled > max_spill:
                break                           # stretching further spills more
            if best is None or poured > best.expected:
                best = Adaptation(candidate, shift + extra, factor, poured, onset_recorded,
                                  onset)
            if poured >= need:
                return best
    if best is None:
        raise RequestRefused(f'motion {motion.meta.id}: spills in the model already as '
                             f'recorded with the tilt shifted by {np.degrees(shift):.1f} deg')
    return best


def choose_and_adapt(motions: Iterable[Motion], kind: str, amount: float, fill: float,
                     model: BottleModel, glass: GlassGeometry, tries: int = 6,
                     margin: float = 1.5,
                     abort: Callable[[str], None] | None = None) -> Iterator[Adaptation]:
    """Adaptations of the best ranked motions (:func:`rank_motions`, at most ``tries``) that
    do not spill in the model, lazily: those that pour ``margin`` times the amount in rank
    order, then the others, most expected first. Raises RequestRefused when there is none
    (with the reason of each)."""
    short: list[Adaptation] = []
    reasons: list[str] = []
    given = 0
    for motion in rank_motions(motions, kind, amount, fill)[:tries]:
        try:
            adapted = adapt_motion(motion, model, fill, amount, glass, margin, abort=abort)
        except RequestRefused as err:
            reasons.append(str(err))
            continue
        if adapted.expected >= needed(amount, fill, margin):
            given += 1
            yield adapted
        else:
            short.append(adapted)
    yield from sorted(short, key=lambda a: -a.expected)
    if not given and not short:
        raise RequestRefused(f'no motion of type {kind!r} adapts to {amount * 1000:.0f} g '
                             f'from {fill * 1000:.0f} g: ' + '; '.join(reasons))
