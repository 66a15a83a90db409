"""The helper of thesis 6.5: a motion value type, tilt, filters, velocities and CSV files.

A :class:`Motion` is a sequence of bottle-mouth poses in one frame (normally the glass frame)
with times re-based to its start, plus the metadata of the extraction.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.transforms import Array, Mask, check_quaternion, tilt_angle, transform_from_pq
from .recording import Failure

__all__ = ['Motion', 'MotionMeta', 'central_velocities', 'CSV_COLUMNS', 'csv_name',
           'unique_names']

CSV_COLUMNS = ('time', 'x', 'y', 'z', 'qx', 'qy', 'qz', 'qw', 'tilt_deg', 'vx', 'vy', 'vz',
               'speed')


@dataclass(frozen=True)
class MotionMeta:
    """What the extraction knows about a motion (amounts in kg, times in s of bag time)."""

    id: int = -1
    configuration: int = 0
    initial_mass: float = 0.0
    poured_mass: float = 0.0
    valid: bool = True
    failure: Failure | None = None
    source_bag: str = ''
    bag_index: int = -1
    start_time: float = 0.0
    end_time: float = 0.0
    spout: bool = False
    high: bool = False
    slow: bool = False
    x_limit: float = 0.0        # m, the extraction's x-limit (out of range beyond); 0: unknown


def central_velocities(t: Array, x: Array) -> Array:
    """Velocities (n, d) by central differences, first and last zero (thesis 6.4.5):
    v_i = (x_{i+1} - x_{i-1}) / (t_{i+1} - t_{i-1})."""
    x = np.asarray(x, dtype=float)
    v = np.zeros_like(x)
    if len(t) > 2:
        v[1:-1] = (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None]
    return v


@dataclass(frozen=True)
class Motion:
    """Bottle-mouth poses over time.

    Attributes
    ----------
    time : array, shape (n,), s from the motion start
    position : array, shape (n, 3), m
    quaternion : array, shape (n, 4), unit (x, y, z, w); the bottle axis is local +z
    frame : str
    meta : MotionMeta
    """

    time: Array
    position: Array
    quaternion: Array
    frame: str = 'glass'
    meta: MotionMeta = field(default_factory=MotionMeta)

    def __post_init__(self) -> None:
        n = len(self.time)
        if self.position.shape != (n, 3) or self.quaternion.shape != (n, 4):
            raise ValueError(f'motion: expected positions ({n}, 3) and quaternions ({n}, 4), '
                             f'got {self.position.shape} and {self.quaternion.shape}')
        if not (np.all(np.isfinite(self.time)) and np.all(np.isfinite(self.position))):
            raise ValueError('motion: contains NaN or infinite values')
        check_quaternion(self.quaternion, 'motion quaternions', tolerance=1e-3)
        if n > 1 and np.any(np.diff(self.time) < 0):
            raise ValueError('motion: times must not decrease')

    @classmethod
    def from_arrays(cls, time: ArrayLike, position: ArrayLike, quaternion: ArrayLike,
                    frame: str = 'glass', meta: MotionMeta | None = None) -> Motion:
        q = np.array(quaternion, dtype=float)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return cls(np.array(time, dtype=float), np.array(position, dtype=float), q, frame,
                   meta or MotionMeta())

    def __len__(self) -> int:
        return len(self.time)

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0]) if len(self.time) else 0.0

    def transforms(self) -> Array:
        """frame2mouth (n, 4, 4)."""
        return transform_from_pq(self.position, self.quaternion)

    def tilt(self) -> Array:
        """Tilt (n,) rad of the bottle axis from the vertical (thesis 6.5)."""
        return tilt_angle(self.quaternion)

    def out_of_range(self) -> Mask:
        """Mask (n,) of poses beyond the x-limit the extraction judged the motion with (thesis
        6.1.1; all False when it is unknown)."""
        if self.meta.x_limit <= 0:
            return np.zeros(len(self), dtype=bool)
        return self.position[:, 0] > self.meta.x_limit

    def velocities(self) -> Array:
        """Mouth velocities (n, 3) m/s, central differences with zero ends (6.4.5)."""
        return central_velocities(self.time, self.position)

    def distance_to_origin(self) -> Array:
        """Distance (n,) m of the mouth from the frame origin (the glass, thesis 6.5)."""
        return np.linalg.norm(self.position, axis=1)

    def select(self, mask: ArrayLike) -> Motion:
        mask = np.asarray(mask)
        return replace(self, time=self.time[mask], position=self.position[mask],
                       quaternion=self.quaternion[mask])

    # -- filters (thesis 6.5) --------------------------------------------------------------------

    def tilt_filter(self, min_tilt: float) -> Motion:
        """Keep poses tilted more than ``min_tilt`` rad."""
        return self.select(self.tilt() > min_tilt)

    def distance_filter(self, max_distance: float) -> Motion:
        """Keep poses at most ``max_distance`` m from the glass."""
        return self.select(self.distance_to_origin() <= max_distance)

    def point_skip(self, skip: int) -> Motion:
        """Keep every ``skip``-th pose (1 keeps all); the last pose is kept too."""
        if not isinstance(skip, (int, np.integer)) or skip < 1:
            raise ValueError(f'point skip must be an integer >= 1, got {skip!r}')
        index = np.arange(0, len(self), skip)
        if len(self) and index[-1] != len(self) - 1:
            index = np.append(index, len(self) - 1)
        return self.select(index)

    def rebased(self) -> Motion:
        """Times starting at zero."""
        return replace(self, time=self.time - (self.time[0] if len(self) else 0.0))

    # -- CSV ---------------------------------------------------------------------------------------

    def to_csv(self) -> str:
        """CSV text: time, pose, tilt (deg), velocity and speed (m/s) per row."""
        v = self.velocities()
        out = io.StringIO()
        writer = csv.writer(out, lineterminator='\n')
        writer.writerow(CSV_COLUMNS)
        tilt = np.degrees(self.tilt())
        for k in range(len(self)):
            writer.writerow([f'{self.time[k]:.6f}', *(f'{x:.6f}' for x in self.position[k]),
                             *(f'{x:.8f}' for x in self.quaternion[k]), f'{tilt[k]:.4f}',
                             *(f'{x:.6f}' for x in v[k]), f'{np.linalg.norm(v[k]):.6f}'])
        return out.getvalue()

    @classmethod
    def from_csv(cls, text: str, frame: str = 'glass') -> Motion:
        rows = list(csv.DictReader(io.StringIO(text)))
        if not rows:
            raise ValueError('CSV has no poses')
        missing = [c for c in CSV_COLUMNS[:8] if c not in rows[0]]
        if missing:
            raise ValueError(f'CSV lacks the columns {missing}')
        a = np.array([[float(r[c]) for c in CSV_COLUMNS[:8]] for r in rows])
        return cls.from_arrays(a[:, 0], a[:, 1:4], a[:, 4:8], frame)


def csv_name(meta: MotionMeta) -> str:
    """``init_<g>_pour_<g>_config_<n>.csv`` (thesis 6.1.3), amounts rounded to grams; a failed
    motion adds its failure: ``..._config_<n>_out_of_range.csv``."""
    failure = f'_{meta.failure}' if meta.failure and not meta.valid else ''
    return (f'init_{int(round(meta.initial_mass * 1000))}_pour_'
            f'{int(round(meta.poured_mass * 1000))}_config_{meta.configuration}{failure}.csv')


def unique_names(names: list[str]) -> list[str]:
    """Add ``_2``, ``_3`` ... before the extension where names repeat."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            stem, dot, ext = name.rpartition('.')
            name = f'{stem}_{seen[name]}{dot}{ext}'
        out.append(name)
    return out
