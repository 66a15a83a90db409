"""Colour codes of the motion views (thesis 6.1.3, 6.3, figures 6.2, 7.1, 7.5, 7.7).

Every map returns RGBA (n, 4) in [0, 1] for the n poses of a motion.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.transforms import Array

if TYPE_CHECKING:
    from .motion import Motion

__all__ = ['heat', 'tilt_colors', 'direction_colors', 'amount_colors', 'failed_colors',
           'COLOR_MAPS', 'BLACK', 'RED', 'motion_colors', 'time_colors']

BLACK = np.array([0.0, 0.0, 0.0, 1.0])
RED = np.array([1.0, 0.0, 0.0, 1.0])
BLUE = np.array([0.1, 0.3, 1.0, 1.0])
PINK = np.array([1.0, 0.35, 0.8, 1.0])
YELLOW = np.array([1.0, 0.9, 0.1, 1.0])


def _blend(a: Array, b: Array, s: ArrayLike) -> Array:
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)[:, None]
    return (1 - s) * a + s * b


def heat(s: ArrayLike) -> Array:
    """Red -> green -> blue over s in [0, 1] (time colouring, fig. 7.1)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    r = np.clip(1 - 2 * s, 0, 1)
    g = 1 - np.abs(2 * s - 1)
    b = np.clip(2 * s - 1, 0, 1)
    return np.stack([r, g, b, np.ones_like(s)], axis=1)


def time_colors(t: ArrayLike) -> Array:
    t = np.asarray(t, dtype=float)
    span = max(float(t[-1] - t[0]), 1e-9) if len(t) else 1.0
    return heat((t - (t[0] if len(t) else 0)) / span)


def tilt_colors(tilt: ArrayLike, max_tilt: float = np.pi * 0.75) -> Array:
    """Blue (upright) -> pink (tilted to ``max_tilt`` rad or more) (fig. 6.2 middle)."""
    return _blend(BLUE, PINK, np.asarray(tilt, dtype=float) / max_tilt)


def direction_colors(position: ArrayLike) -> Array:
    """Blue while the mouth moves towards the glass axis, red while it moves away (fig. 7.5)."""
    p = np.asarray(position, dtype=float)
    r = np.hypot(p[:, 0], p[:, 1])
    dr = np.gradient(r) if len(r) > 1 else np.zeros_like(r)
    return np.where((dr <= 0)[:, None], BLUE, RED)


def amount_colors(n: int, amount: float, low: float, high: float) -> Array:
    """One colour for a whole motion: yellow (``low``) -> red (``high``) (fig. 7.7)."""
    s = (amount - low) / max(high - low, 1e-9)
    return np.tile(_blend(YELLOW, RED, [s])[0], (n, 1))


def failed_colors(out_of_range: ArrayLike) -> Array:
    """Black, red where the pose is out of the pouring area (6.1.3)."""
    out = np.asarray(out_of_range, dtype=bool)
    return np.where(out[:, None], RED, BLACK)


COLOR_MAPS = ('time', 'tilt', 'direction', 'initial', 'poured')


def amount_range(motions: Sequence[Motion], color_map: str) -> tuple[float, float]:
    """(low, high) kg of the initial or poured amounts of the valid motions among ``motions``,
    so that the amount colours spread over the selection (at least 10 g wide)."""
    valid = [m for m in motions if m.meta.valid]
    if color_map not in ('initial', 'poured') or not valid:
        return 0.0, 0.7
    amounts = [m.meta.initial_mass if color_map == 'initial' else m.meta.poured_mass
               for m in valid]
    low, high = float(min(amounts)), float(max(amounts))
    if high - low < 0.01:
        middle = 0.5 * (low + high)
        low, high = middle - 0.005, middle + 0.005
    return low, high


def motion_colors(motion: Motion, color_map: str = 'time',
                  out_of_range: np.ndarray | None = None,
                  amount_range: tuple[float, float] = (0.0, 0.7)) -> np.ndarray:
    """RGBA (n, 4) of a motion's poses: failed motions black with their out-of-area poses
    red (from ``out_of_range`` or the motion's own x-limit), valid ones by ``color_map`` (time,
    tilt, direction, initial, poured; amounts over ``amount_range`` kg, see
    :func:`amount_range`)."""
    n = len(motion)
    if not motion.meta.valid:
        return failed_colors(out_of_range if out_of_range is not None
                             else motion.out_of_range())
    if color_map == 'time':
        return time_colors(motion.time)
    if color_map == 'tilt':
        return tilt_colors(motion.tilt())
    if color_map == 'direction':
        return direction_colors(motion.position)
    if color_map in ('initial', 'poured'):
        amount = motion.meta.initial_mass if color_map == 'initial' else motion.meta.poured_mass
        return amount_colors(n, amount, *amount_range)
    raise ValueError(f'unknown colour map {color_map!r} (one of {COLOR_MAPS})')
