"""The analyzer of thesis 6.2: select extracted motions by id or by their properties.

A :class:`Selection` holds the fields of the ShowTrajectory goal (listing 6.5): either ids
(``filter`` false) or property filters (``filter`` true): configurations, poured and initial
amount ranges (grams; 0 = no bound). ``min_angle`` (rad; the goal's degrees are converted by
the server), ``max_distance`` (m) and ``skip``
then thin out the poses of every selected motion with the helper's filters (6.5); a motion left
without poses is dropped.

:func:`elevation_difference` measures the pattern of thesis 7.2 (2): the mouth is lower on the
way to the glass than on the way back.
"""
from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .motion import Motion

__all__ = ['Selection', 'select', 'motion_rows', 'task_state', 'elevation_difference',
           'lowest_points', 'choose_motion', 'rank_by_amounts']


@dataclass(frozen=True)
class Selection:
    trajectory_ids: tuple[int, ...] = ()
    configuration_filters: tuple[int, ...] = ()
    filter: bool = False
    pour_amount_max: int = 0
    initial_amount_max: int = 0
    pour_amount_min: int = 0
    initial_amount_min: int = 0
    min_angle: float = 0.0              # rad
    skip: int = 1
    max_distance: float = 0.0
    valid_only: bool = False

    def __post_init__(self) -> None:
        if self.skip < 0:
            raise ValueError(f'skip must be >= 1 (0 means 1), got {self.skip}')
        if self.max_distance < 0 or self.min_angle < 0:
            raise ValueError('max_distance and min_angle must not be negative')
        for low, high, name in ((self.pour_amount_min, self.pour_amount_max, 'pour amount'),
                                (self.initial_amount_min, self.initial_amount_max,
                                 'initial amount')):
            if high and low > high:
                raise ValueError(f'{name}: minimum {low} g above maximum {high} g')


def _matches(m: Motion, s: Selection) -> bool:
    meta = m.meta
    # whole grams, as Trajectory.pouredAmount / initialAmount and the bounds of listing 6.5
    poured, initial = round(meta.poured_mass * 1000), round(meta.initial_mass * 1000)
    if s.configuration_filters and meta.configuration not in s.configuration_filters:
        return False
    if s.valid_only and not meta.valid:
        return False
    if s.pour_amount_max and poured > s.pour_amount_max:
        return False
    if s.pour_amount_min and poured < s.pour_amount_min:
        return False
    if s.initial_amount_max and initial > s.initial_amount_max:
        return False
    if s.initial_amount_min and initial < s.initial_amount_min:
        return False
    return True


def select(motions: Sequence[Motion], s: Selection,
           progress: Callable[[int, int], None] | None = None) -> list[Motion]:
    """The selected motions, their poses filtered; ``progress(done, total)`` while working."""
    if s.filter:
        chosen = [m for m in motions if _matches(m, s)]
    else:
        by_id = {m.meta.id: m for m in motions}
        unknown = [i for i in s.trajectory_ids if i not in by_id]
        if unknown:
            raise ValueError(f'unknown trajectory ids {unknown} (the set has ids '
                             f'{min(by_id) if by_id else "-"}..{max(by_id) if by_id else "-"})')
        chosen = [by_id[i] for i in s.trajectory_ids]
    out = []
    for k, m in enumerate(chosen):
        if s.min_angle:
            m = m.tilt_filter(s.min_angle)
        if s.max_distance:
            m = m.distance_filter(s.max_distance)
        if len(m) and s.skip > 1:
            m = m.point_skip(s.skip)
        if len(m):
            out.append(m)
        if progress:
            progress(k + 1, len(chosen))
    return out


def motion_rows(motions: Sequence[Motion]) -> list[dict]:
    """The selectable list of the web page: id, configuration, amounts (g), validity, s."""
    return [{'id': m.meta.id, 'configuration': m.meta.configuration,
             'initial': round(m.meta.initial_mass * 1000, 1),
             'poured': round(m.meta.poured_mass * 1000, 1), 'valid': m.meta.valid,
             'failure': m.meta.failure, 'duration': round(m.duration, 3), 'poses': len(m)}
            for m in motions]


def task_state(stage: str, done: int, total: int, motions: Sequence[Motion] = ()) -> str:
    """The ShowTrajectory feedback: JSON with the stage, progress and the matching motions."""
    return json.dumps({'stage': stage, 'done': done, 'total': total,
                       'motions': motion_rows(motions)})


@dataclass(frozen=True)
class ElevationPattern:
    going: float          # m, median mouth height on the way to the glass
    returning: float      # m, ... on the way back
    motions: int

    @property
    def difference(self) -> float:
        """returning - going (m): positive when the way back is higher."""
        return self.returning - self.going


def elevation_difference(motions: Sequence[Motion], band: tuple[float, float] = (0.06, 0.15),
                         min_tilt: float = np.radians(60)) -> ElevationPattern:
    """Mouth height going to and coming from the glass, taken where the mouth is ``band`` (m)
    from the glass axis; before and after the most tilted pose of each motion."""
    going, coming = [], []
    for m in motions:
        tilt = m.tilt()
        if len(m) < 3 or tilt.max() < min_tilt:
            continue
        r = np.hypot(m.position[:, 0], m.position[:, 1])
        peak = int(np.argmax(tilt))
        inside = (r >= band[0]) & (r <= band[1])
        index = np.arange(len(m))
        a, b = inside & (index < peak), inside & (index > peak)
        if a.any() and b.any():
            going.append(float(np.median(m.position[a, 2])))
            coming.append(float(np.median(m.position[b, 2])))
    if not going:
        return ElevationPattern(float('nan'), float('nan'), 0)
    return ElevationPattern(float(np.mean(going)), float(np.mean(coming)), len(going))


def lowest_points(motions: Sequence[Motion], min_tilt: float = np.radians(60)) -> np.ndarray:
    """The lowest mouth position (k, 3) of each motion while tilted more than ``min_tilt``."""
    points = []
    for m in motions:
        tilted = m.tilt() > min_tilt
        if tilted.any():
            p = m.position[tilted]
            points.append(p[np.argmin(p[:, 2])])
    return np.array(points).reshape(-1, 3)


def choose_motion(motions: Iterable[Motion], poured: float, initial: float) -> Motion:
    """The valid motion whose poured and initial amounts (grams) best fit the request (the
    thesis' PourHumanly, 6.7); see :func:`rank_by_amounts`."""
    return rank_by_amounts(motions, poured, initial)[0]


def rank_by_amounts(motions: Iterable[Motion], poured: float, initial: float) -> list[Motion]:
    """The valid motions, best fit first for pouring ``poured`` grams from ``initial`` grams:
    amounts count relative to their spread in the data (poured weighs four times initial)."""
    valid = [m for m in motions if m.meta.valid]
    if not valid:
        raise ValueError('there is no valid motion to choose from')
    p = np.array([m.meta.poured_mass * 1000 for m in valid])
    i = np.array([m.meta.initial_mass * 1000 for m in valid])
    cost = (4 * ((p - poured) / max(p.std(), 1.0)) ** 2 + ((i - initial) / max(i.std(), 1.0)) ** 2)
    return [valid[k] for k in np.argsort(cost, kind='stable')]
