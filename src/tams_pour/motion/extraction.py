"""The extractor of thesis 6.1: cut a recording into pouring motions by the scale weight.

Segmentation (6.1.1, fig. 6.1)
------------------------------
Each weight is compared with the previous one: a difference of at most ``max_weight_diff``
counts as unchanged. After ``min_weight_repetition`` unchanged comparisons in a row the weight
is stable and its value is pushed onto the list of stable weights (once per run of unchanged
weights). When the last three pushed values are non-zero, zero, non-zero, a motion has ended:
the bottle was lifted and put back. "Zero" means less than half the empty bottle's weight.
Poured amount = oldest stable - current stable; initial amount = oldest stable - bottle weight
(the thesis' definitions); both stable values are medians of five readings near the end of
the older run and near the start of the newer one, skipping the two readings at the very edge
(the bottle settling after being put down, the hand taking its weight before lifting).

The motion's poses are those between the last reading of the older stable run (the bottle is
still on the scale) and the first reading of the newer one, transformed world -> glass, with
times re-based to the motion start. (The thesis kept everything since the previous motion,
idle time on the scale included; fig. 7.1 shows why trimming helps.)

Failure checks (6.1.2), counted in the priority order of 7.1.1
--------------------------------------------------------------
1. out of range: a mouth position beyond ``x_limit`` on the glass frame's x axis;
2. not tilted: no pose tilted more than ``min_tilt``;
3. negative amount: poured amount not above zero;
4. repeated: the mouth crossed the line y = ``y_toggle`` (glass frame) more than twice
   (forth, back, forth: algorithm 1); a point is compared only once it lies at least
   ``repeat_min_step`` from the last compared one, so jitter at the line is not counted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.transforms import (
    Array,
    invert_transform,
    matrix_from_quaternion,
    quaternion_from_matrix,
    tilt_angle,
)
from .motion import Motion, MotionMeta
from .recording import CONFIGURATIONS, FAILURE_LETTERS, Failure, MotionSummary, Recording

__all__ = ['ExtractionParams', 'StableWeight', 'stable_weights', 'ExtractedMotion',
           'extract_recording', 'summary_of', 'ExtractionStats', 'statistics', 'repeat_crossings',
           'classify', 'match_labels', 'LabelAgreement']


@dataclass(frozen=True)
class ExtractionParams:
    """The parameters of thesis 6.1 (units: m, rad, kg); defaults from table 7.1's best row."""

    bottle_weight: float = 0.126
    x_limit: float = 0.20
    y_toggle: float = 0.18
    min_tilt: float = math.radians(50.0)
    max_weight_diff: float = 0.045
    min_weight_repetition: int = 2
    repeat_min_step: float = 0.005

    def __post_init__(self) -> None:
        if self.min_weight_repetition < 1:
            raise ValueError('min_weight_repetition must be >= 1, got '
                             f'{self.min_weight_repetition}')
        if self.max_weight_diff <= 0 or self.bottle_weight <= 0:
            raise ValueError('max_weight_diff and bottle_weight must be positive')

    def table_row(self) -> str:
        """The parameter column of table 7.1: X (cm), T (deg), W (g), R."""
        return (f'{self.x_limit * 100:.0f}, {math.degrees(self.min_tilt):.0f}, '
                f'{self.max_weight_diff * 1000:03.0f}, {self.min_weight_repetition}')


@dataclass(frozen=True)
class StableWeight:
    """A run of unchanged readings that became stable: indices first..last of the readings."""

    first: int
    last: int
    value_start: float      # kg, median of the first readings
    value_end: float        # kg, median of the last readings


def stable_weights(weight: Array, params: ExtractionParams) -> list[StableWeight]:
    """Stable weights in order, one per run of at least ``min_weight_repetition`` unchanged
    comparisons (thesis 6.1.1)."""
    w = np.asarray(weight, dtype=float)
    if len(w) < 2:
        return []
    unchanged = np.abs(np.diff(w)) <= params.max_weight_diff + 1e-12
    out = []
    k = 0
    n = len(unchanged)
    while k < n:
        if not unchanged[k]:
            k += 1
            continue
        j = k
        while j < n and unchanged[j]:
            j += 1
        # comparisons k..j-1 unchanged: readings k..j are one run
        if j - k >= params.min_weight_repetition:
            run = w[k:j + 1]
            # skip the settling after putting down and the hand taking over before lifting
            head = run[2:7] if len(run) >= 7 else run[:len(run) // 2 + 1]
            tail = run[-7:-2] if len(run) >= 7 else run[len(run) // 2:]
            out.append(StableWeight(k, j, float(np.median(head)), float(np.median(tail))))
        k = j
    return out


def classify(max_x: float, max_tilt: float, poured: float, crossings: int,
             params: ExtractionParams) -> Failure | None:
    """The first failed check in the priority order of thesis 7.1.1, or None (valid)."""
    if max_x > params.x_limit:
        return Failure.OUT_OF_RANGE
    if max_tilt <= params.min_tilt:
        return Failure.NOT_TILTED
    if poured <= 0:
        return Failure.NEGATIVE_AMOUNT
    if crossings > 2:
        return Failure.REPEATED
    return None


def repeat_crossings(y: Array, points: Array, toggle: float, min_step: float) -> int:
    """How often the compared points cross y = toggle (algorithm 1 with the jitter guard)."""
    count = 0
    last_point = points[0]
    last_y = y[0]
    for k in range(1, len(y)):
        if np.linalg.norm(points[k] - last_point) < min_step:
            continue
        if (last_y < toggle < y[k]) or (last_y > toggle > y[k]):
            count += 1
        last_point, last_y = points[k], y[k]
    return count


@dataclass(frozen=True)
class ExtractedMotion:
    """A motion cut from a recording, in the glass frame."""

    motion: Motion
    failure: Failure | None
    out_of_range: Array                 # (n,) bool: poses beyond the x-limit
    crossings: int
    max_tilt: float                     # rad
    max_x: float                        # m, farthest mouth position along the glass x axis

    @property
    def valid(self) -> bool:
        return self.failure is None

    def summary(self) -> MotionSummary:
        return summary_of(self.motion, self.failure)


def summary_of(motion: Motion, failure: Failure | None = None) -> MotionSummary:
    """The summary JSON entry of a motion (amounts in grams, times in s of bag time)."""
    m = motion.meta
    if failure is None and m.failure:
        failure = m.failure
    return MotionSummary(m.source_bag, m.bag_index, round(m.start_time, 4),
                         round(m.end_time, 4), round(m.initial_mass * 1000, 2),
                         round(m.poured_mass * 1000, 2), m.configuration, failure is None,
                         failure,
                         {'max_tilt_deg': round(float(np.degrees(motion.tilt().max())), 1),
                          'poses': len(motion)})


def extract_recording(rec: Recording, params: ExtractionParams = ExtractionParams(),
                      bag: str = '', configuration: int = 0,
                      first_id: int = 0) -> list[ExtractedMotion]:
    """All motions of one recording (see the module docstring)."""
    stables = stable_weights(rec.weight, params)
    zero = 0.5 * params.bottle_weight
    glass2world = invert_transform(rec.world2glass)
    R, p = glass2world[:3, :3], glass2world[:3, 3]
    cfg = CONFIGURATIONS.get(configuration)
    motions: list[ExtractedMotion] = []
    for older, lifted, newer in zip(stables, stables[1:], stables[2:]):
        if not (abs(older.value_end) >= zero and abs(lifted.value_end) < zero
                and abs(newer.value_start) >= zero):
            continue
        start = float(rec.weight_time[older.last])
        end = float(rec.weight_time[newer.first])
        i0, i1 = np.searchsorted(rec.pose_time, [start, end], side='left')
        if i1 - i0 < 2:
            continue                    # no poses recorded while the bottle was off the scale
        world = rec.pose[i0:i1]
        position = world[:, :3] @ R.T + p
        quaternion = quaternion_from_matrix(R @ matrix_from_quaternion(world[:, 3:]))
        poured = older.value_end - newer.value_start
        initial = older.value_end - params.bottle_weight
        times = rec.pose_time[i0:i1] - rec.pose_time[i0]
        out = position[:, 0] > params.x_limit
        tilt = float(tilt_angle(quaternion).max())
        crossings = repeat_crossings(position[:, 1], position, params.y_toggle,
                                     params.repeat_min_step)
        failure = classify(float(position[:, 0].max()), tilt, poured, crossings, params)
        meta = MotionMeta(first_id + len(motions), configuration, initial, poured,
                          valid=failure is None, failure=failure,
                          source_bag=bag, bag_index=len(motions), start_time=start,
                          end_time=end, spout=bool(cfg and cfg.spout),
                          high=bool(cfg and cfg.high), slow=bool(cfg and cfg.slow),
                          x_limit=params.x_limit)
        motion = Motion(times, position, quaternion, rec.frames[2], meta)
        motions.append(ExtractedMotion(motion, failure, out, crossings, tilt,
                                       float(position[:, 0].max())))
    return motions


@dataclass(frozen=True)
class ExtractionStats:
    """A line of thesis table 7.1."""

    params: ExtractionParams
    extracted: int
    valid: int
    reasons: dict = field(default_factory=dict)      # letter -> count

    @property
    def failed(self) -> int:
        return self.extracted - self.valid

    def line(self) -> str:
        r = ', '.join(str(self.reasons.get(k, 0)) for k in 'XTPR')
        return (f'Parameters (X, T, W, R) = ({self.params.table_row()}): extracted '
                f'{self.extracted}, valid {self.valid}, failed {self.failed}, '
                f'reasons (X, T, P, R) = ({r})')


def statistics(motions: list[ExtractedMotion], params: ExtractionParams) -> ExtractionStats:
    reasons = {letter: 0 for letter in 'XTPR'}
    for m in motions:
        if m.failure is not None:
            reasons[FAILURE_LETTERS[m.failure]] += 1
    return ExtractionStats(params, len(motions), sum(m.valid for m in motions), reasons)


@dataclass(frozen=True)
class LabelAgreement:
    """How extracted motions agree with true ones (ground truth of the simulated lab)."""

    truths: int
    extracted: int
    matched: int            # true motions found once, at the right time
    correct: int            # ... with the right validity, failure and, if valid, amounts
    invented: int           # extracted motions matching no true motion

    @property
    def share(self) -> float:
        return self.correct / self.truths if self.truths else 0.0


def match_labels(extracted: list[MotionSummary], truths: list[MotionSummary],
                 time_tolerance: float = 1.0, amount_tolerance: float = 2.0) -> LabelAgreement:
    """Match by bag and start/end within ``time_tolerance`` s; amounts in grams."""
    by_bag: dict[str, list[MotionSummary]] = {}
    for e in extracted:
        by_bag.setdefault(e.bag, []).append(e)
    used: set[int] = set()
    matched = correct = 0
    for t in truths:
        hits = [e for e in by_bag.get(t.bag, []) if abs(e.start - t.start) <= time_tolerance
                and abs(e.end - t.end) <= time_tolerance]
        if len(hits) != 1:
            continue
        e = hits[0]
        used.add(id(e))
        matched += 1
        amounts = (abs(e.poured_amount - t.poured_amount) <= amount_tolerance
                   and abs(e.initial_amount - t.initial_amount) <= amount_tolerance)
        if e.valid == t.valid and e.failure == t.failure and (amounts or not t.valid):
            correct += 1
    return LabelAgreement(len(truths), len(extracted), matched, correct,
                          sum(id(e) not in used for e in extracted))
