"""Typed records of the recordings chain: one recording as arrays, true and extracted motions.

The format on disk is in ``docs/recording_format.md``; :mod:`tams_pour.ros.bag_io` converts
between bags and :class:`Recording`.
"""
from __future__ import annotations

import enum
import os
from dataclasses import asdict, dataclass, field

from ..geometry.transforms import Array

__all__ = ['Recording', 'Failure', 'MotionSummary', 'CONFIGURATIONS', 'Configuration',
           'configuration_from_path', 'configuration_from_flags', 'next_bag_path']


@dataclass(frozen=True)
class Recording:
    """One bag as arrays.

    Attributes
    ----------
    pose_time : array, shape (n,), s (bag time)
    pose : array, shape (n, 7)
        Bottle mouth in the world frame: x, y, z (m), qx, qy, qz, qw.
    weight_time : array, shape (m,), s
    weight : array, shape (m,), kg
    world2glass : array, shape (4, 4)
    world2table : array, shape (4, 4), or None when the glass came from a calibration
    frames : (world, table, glass) frame names
    """

    pose_time: Array
    pose: Array
    weight_time: Array
    weight: Array
    world2glass: Array
    world2table: Array | None = None
    frames: tuple[str, str, str] = ('world', 'table_top', 'glass')

    def __post_init__(self) -> None:
        if self.pose.shape != (len(self.pose_time), 7):
            raise ValueError(f'pose: expected shape ({len(self.pose_time)}, 7), '
                             f'got {self.pose.shape}')
        if self.weight.shape != self.weight_time.shape:
            raise ValueError('weight and weight_time differ in length')


class Failure(str, enum.Enum):
    """Why an extracted motion is invalid, in the priority order of thesis 7.1.1."""

    OUT_OF_RANGE = 'out_of_range'
    NOT_TILTED = 'not_tilted'
    NEGATIVE_AMOUNT = 'negative_amount'
    REPEATED = 'repeated'
    UNKNOWN = 'unknown'             # invalid, but the source does not say why (thesis bags)

    def __str__(self) -> str:       # in messages, names and JSON: the value
        return self.value


FAILURE_LETTERS = {Failure.OUT_OF_RANGE: 'X', Failure.NOT_TILTED: 'T',
                   Failure.NEGATIVE_AMOUNT: 'P', Failure.REPEATED: 'R'}


@dataclass(frozen=True)
class MotionSummary:
    """One motion as in the summary JSON and the ground truth (amounts in grams, times in s)."""

    bag: str
    index: int
    start: float
    end: float
    initial_amount: float
    poured_amount: float
    configuration: int
    valid: bool
    failure: Failure | None
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        d = asdict(self)
        extra = d.pop('extra')
        d.update(extra)
        return d

    @classmethod
    def from_json(cls, d: dict) -> MotionSummary:
        known = {k: d[k] for k in ('bag', 'index', 'start', 'end', 'initial_amount',
                                   'poured_amount', 'configuration', 'valid', 'failure')}
        extra = {k: v for k, v in d.items() if k not in known}
        known['failure'] = Failure(known['failure']) if known['failure'] else None
        return cls(**known, extra=extra)


@dataclass(frozen=True)
class Configuration:
    """A recording configuration of thesis table 5.1."""

    number: int
    marker: int
    spout: bool = False
    slow: bool = False
    high: bool = False


CONFIGURATIONS = {c.number: c for c in (
    Configuration(1, 1), Configuration(2, 2), Configuration(3, 3),
    Configuration(4, 2, slow=True), Configuration(5, 3, slow=True),
    Configuration(6, 3, high=True), Configuration(7, 1, spout=True),
    Configuration(8, 2, spout=True), Configuration(9, 2, spout=True, high=True))}


def configuration_from_flags(spout: bool, high: bool, slow: bool) -> int:
    """The configuration of table 5.1 with these flags if only one has them (6 high, 9 spout
    and high), else 0 (unknown: e.g. the regular 1-3 differ only in the pour marker)."""
    matches = [c.number for c in CONFIGURATIONS.values()
               if (c.spout, c.high, c.slow) == (bool(spout), bool(high), bool(slow))]
    return matches[0] if len(matches) == 1 else 0


def configuration_from_path(path: str) -> int:
    """Configuration number from a bag path ``<configuration>/<person>/<n>.bag`` (0 if none)."""
    parts = path.replace('\\', '/').split('/')
    for part in reversed(parts[:-2] if len(parts) >= 3 else parts[:-1]):
        if part.isdigit() and int(part) in CONFIGURATIONS:
            return int(part)
    return 0


def next_bag_path(root: str, configuration: int, person: str) -> str:
    """Where the next recording of ``person`` in ``configuration`` goes (thesis listing 5.1):
    ``<root>/<configuration>/<person>/<n>.bag``, ``n`` one more than the highest number there
    (1 for the first: a recording is made until its bottles are emptied, so the count of
    emptied bottles goes up with each one). Raises ValueError for a configuration outside
    table 5.1 or a person's name that is not a plain folder name."""
    if configuration not in CONFIGURATIONS:
        raise ValueError(f'configuration {configuration} is not in thesis table 5.1 '
                         f'(1-{max(CONFIGURATIONS)})')
    if not person or not all(c.isalnum() or c in '_-' for c in person):
        raise ValueError(f'person {person!r}: a name of letters, digits, _ and - (it is a '
                         'folder of the recordings)')
    folder = os.path.join(root, str(configuration), person)
    names = os.listdir(folder) if os.path.isdir(folder) else []
    # rosbag writes <n>.bag.active until it closes: a recording cut off keeps its number
    stems = [name.split('.', 1)[0] for name in names
             if name.endswith('.bag') or name.endswith('.bag.active')]
    numbers = [int(stem) for stem in stems if stem.isdigit()]
    return os.path.join(folder, f'{max(numbers, default=0) + 1}.bag')
