"""Calibrating the recording lab (thesis 5.2, 5.4): the glass, the bottle mouth, a still pose.

- **Glass** (5.2, fig. 5.2): the person holds the bottle mouth at the inside bottom centre of
  the glass; the glass frame is the mean mouth position over a still second, z up (world's),
  x along the mouth's heading projected on the horizontal (:func:`glass_from_mouth`).
- **Mouth offset** (5.1: "measured manually" in the thesis): the mouth's place on the
  motion-capture rigid body from a *pivot* motion. The mouth is held at one point while the
  bottle is turned about it; every pose (R_i, p_i) of the body then maps the unknown offset t
  to the same unknown point c, R_i t + p_i = c, a linear least-squares problem in (t, c)
  (:func:`pivot_calibration`). The offset's rotation makes the mouth frame level when the
  bottle stands upright (:func:`upright_rotation`).

The pivot solve is four lines of numpy (``lstsq``); the libraries that have one (e.g.
scikit-surgery's) pull in a GUI stack the package does not otherwise need.

Units: metres, radians; poses (4, 4) homogeneous in the world frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from ..errors import RequestRefused
from ..geometry.transforms import (
    Array,
    matrix_from_quaternion,
    quaternion_from_matrix,
    transform_from,
    transform_from_pq,
)

__all__ = ['still_window', 'mean_pose', 'glass_from_mouth', 'PivotResult',
           'pivot_calibration', 'upright_rotation', 'transform_yaml', 'read_transform_yaml',
           'MIN_PIVOT_TURN']

#: rad: the bottle must be turned this far about the pivot (the spread of the body's axes),
#: or the offset along the turning axis is not determined
MIN_PIVOT_TURN = np.radians(20.0)


def still_window(times: Array, positions: Array, duration: float = 1.0,
                 tolerance: float = 0.001) -> slice | None:
    """The last window of at least ``duration`` s in which every position (n, 3) m stays
    within ``tolerance`` m of the window's mean; None if there is none. ``times`` (n,) s
    ascending."""
    times, positions = np.asarray(times, float), np.asarray(positions, float)
    end = len(times)
    while end > 0:
        start = int(np.searchsorted(times, times[end - 1] - duration))
        if times[end - 1] - times[start] >= duration * 0.95 and end - start >= 3:
            window = positions[start:end]
            if np.all(np.linalg.norm(window - window.mean(axis=0), axis=1) <= tolerance):
                return slice(start, end)
        end -= 1
    return None


def mean_pose(poses: Array) -> Array:
    """The mean of poses (n, 4, 4): mean position, and the rotation nearest to the mean of
    the rotation matrices (its polar factor)."""
    poses = np.asarray(poses, float)
    u, _, vt = np.linalg.svd(poses[:, :3, :3].mean(axis=0))
    rotation = u @ vt
    if np.linalg.det(rotation) < 0:
        u[:, -1] *= -1
        rotation = u @ vt
    return transform_from(rotation, poses[:, :3, 3].mean(axis=0))


def glass_from_mouth(world2mouth: Array) -> Array:
    """The glass frame (4, 4) from the mouth held at the glass's inside bottom centre: there,
    z up, x the mouth's x projected on the horizontal (the bottle held upright points its
    heading along the glass's x; a mouth x nearly vertical gives the world's x)."""
    x = np.array(world2mouth[:3, 0], float)
    x[2] = 0.0
    if np.linalg.norm(x) < 0.2:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    return transform_from(np.column_stack([x, np.cross(z, x), z]), world2mouth[:3, 3])


@dataclass(frozen=True)
class PivotResult:
    """``offset`` (3,) m, the pivot in the body frame; ``point`` (3,) m, the pivot in the
    world; ``residuals`` (n,) m, each pose's distance of its offset from the point; ``turn``
    rad, how far the body was turned (the largest angle between its axis and the mean)."""

    offset: Array
    point: Array
    residuals: Array
    turn: float

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.residuals ** 2)))


def pivot_calibration(world2body: Array, min_turn: float = MIN_PIVOT_TURN) -> PivotResult:
    """Least-squares pivot calibration from poses (n, 4, 4) of the rigid body turned about a
    fixed point. Raises RequestRefused (naming the reason) for fewer than 10 poses, NaN, or a
    turn below ``min_turn`` rad."""
    poses = np.asarray(world2body, float)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(poses) < 10:
        raise RequestRefused(f'pivot calibration: needs 10 poses or more, got {len(poses)}')
    if not np.all(np.isfinite(poses)):
        raise RequestRefused('pivot calibration: the poses contain NaN (tracking lost)')
    rotations, positions = poses[:, :3, :3], poses[:, :3, 3]
    # the largest angle of each body axis from its mean: every axis, as a turn about the
    # body's own z does not show in its z
    turn = 0.0
    for column in range(3):
        axes = rotations[:, :, column]
        mean = axes.mean(axis=0)
        mean /= max(np.linalg.norm(mean), 1e-12)
        turn = max(turn, float(np.max(np.arccos(np.clip(axes @ mean, -1.0, 1.0)))))
    if turn < min_turn:
        raise RequestRefused(f'pivot calibration: the bottle was turned by '
                             f'{np.degrees(turn):.1f} deg, at least {np.degrees(min_turn):.0f} '
                             'deg are needed (tilt it further about the held point)')
    n = len(poses)
    A = np.zeros((3 * n, 6))
    A[:, :3] = rotations.reshape(3 * n, 3)
    A[:, 3:] = -np.tile(np.eye(3), (n, 1))
    solution, *_ = np.linalg.lstsq(A, -positions.reshape(3 * n), rcond=None)
    offset, point = solution[:3], solution[3:]
    residuals = np.linalg.norm(rotations @ offset + positions - point, axis=1)
    return PivotResult(offset, point, residuals, turn)


def upright_rotation(world2body: Array) -> Array:
    """body2mouth's rotation (3, 3) that levels the mouth frame when the body is posed at
    ``world2body`` (4, 4) with the bottle upright: the mouth's z is the world's z, its x the
    body's x projected on the horizontal (so the mouth's heading follows the body's)."""
    world2level = glass_from_mouth(world2body)
    return world2body[:3, :3].T @ world2level[:3, :3]


def read_transform_yaml(path: str, parent: str = 'world',
                        child: str = '') -> tuple[str, str, Array]:
    """(frame_id, child_frame_id, transform (4, 4)) of a YAML written by
    :func:`transform_yaml` (the frames default to ``parent`` and ``child`` when absent).
    Raises OSError, yaml.YAMLError, KeyError, TypeError or ValueError (callers name the file's
    role); the transform may hold NaN."""
    with open(path) as f:
        data = yaml.safe_load(f)
    transform = transform_from_pq(data['translation'], data['rotation'])
    return (str(data.get('frame_id', parent)), str(data.get('child_frame_id', child)),
            transform)


def transform_yaml(parent: str, child: str, transform: Array, comment: str = '') -> str:
    """``transform`` (4, 4) as the YAML of docs/recording_format.md (translation m,
    rotation x, y, z, w)."""
    q = quaternion_from_matrix(transform[:3, :3])
    lines = [f'# {line}' for line in comment.splitlines()]
    lines += [f'frame_id: {parent}', f'child_frame_id: {child}',
              'translation: [' + ', '.join(f'{v:.5f}' for v in transform[:3, 3]) + ']',
              'rotation: [' + ', '.join(f'{v:.6f}' for v in q) + ']']
    assert np.allclose(matrix_from_quaternion(q), transform[:3, :3], atol=1e-5)
    return '\n'.join(lines) + '\n'
