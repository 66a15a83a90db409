"""Rigid transforms, quaternions and angles (thesis 2.1, 2.3.2, 6.4.2, 6.5).

Notation
--------
``A2B`` : array, shape (4, 4)
    Homogeneous transform that maps points in frame B to frame A (the pose of B in A),
    so ``A2C = A2B @ B2C``.
Quaternions are ``(x, y, z, w)`` as in geometry_msgs, unit norm.
Roll-pitch-yaw ``(r, p, y)`` are the static-axis x-y-z angles of tf (``R = Rz(y) Ry(p) Rx(r)``).
Every function accepts a single item or a stack along the leading axes and returns the same
leading shape; inputs are never modified.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]          # boolean masks (n,)
Index = NDArray[np.intp]          # integer indices (n,)

__all__ = [
    'Array', 'Mask', 'Index',
    'check_transform', 'check_quaternion', 'transform_from', 'transform_from_xyz_rpy',
    'transform_from_pq', 'pq_from_transform', 'invert_transform', 'matrix_from_quaternion',
    'quaternion_from_matrix', 'quaternion_from_rpy', 'rpy_from_quaternion', 'rpy_from_matrix',
    'matrix_from_rpy', 'rotation_about_axis', 'rotation_z', 'rotate_about_z', 'tilt_angle',
    'pose_tilt',
    'quaternion_multiply', 'quaternion_conjugate', 'align_quaternion_signs',
    'matrix_from_rotation_vector', 'rotation_vector_from_matrix',
]

_EPS = 1e-12


def check_transform(A2B: ArrayLike, name: str = 'transform') -> Array:
    """Return ``A2B`` as float array of shape (..., 4, 4) or raise ValueError."""
    A2B = np.asarray(A2B, dtype=float)
    if A2B.shape[-2:] != (4, 4):
        raise ValueError(f'{name}: expected shape (..., 4, 4), got {A2B.shape}')
    if not np.all(np.isfinite(A2B)):
        raise ValueError(f'{name}: contains NaN or infinite values')
    return A2B


def check_quaternion(q: ArrayLike, name: str = 'quaternion', tolerance: float = 1e-6) -> Array:
    """Return ``q`` as float array (..., 4) of unit quaternions or raise ValueError.

    Quaternions whose norm differs from 1 by less than ``tolerance`` are renormalised.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f'{name}: expected shape (..., 4), got {q.shape}')
    if not np.all(np.isfinite(q)):
        raise ValueError(f'{name}: contains NaN or infinite values')
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(np.abs(norm - 1.0) > tolerance):
        worst = float(np.max(np.abs(norm - 1.0)))
        raise ValueError(f'{name}: expected unit quaternions (x, y, z, w), norm off by {worst:.3g}')
    return q / norm


def transform_from(R: ArrayLike, p: ArrayLike) -> Array:
    """Transform from rotation matrices (..., 3, 3) and translations (..., 3) in metres."""
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    A2B = np.zeros(shape + (4, 4))
    A2B[..., :3, :3] = R
    A2B[..., :3, 3] = p
    A2B[..., 3, 3] = 1.0
    return A2B


def transform_from_xyz_rpy(xyz: ArrayLike, rpy: ArrayLike) -> Array:
    """Transform from a URDF-style origin: translation (3,) m and roll-pitch-yaw (3,) rad."""
    return transform_from(matrix_from_rpy(rpy), xyz)


def transform_from_pq(p: ArrayLike, q: ArrayLike) -> Array:
    """Transform from positions (..., 3) in metres and unit quaternions (..., 4) (x, y, z, w)."""
    return transform_from(matrix_from_quaternion(q), p)


def pq_from_transform(A2B: ArrayLike) -> tuple[Array, Array]:
    """Positions (..., 3) and quaternions (..., 4) with w >= 0 of transforms (..., 4, 4)."""
    A2B = np.asarray(A2B, dtype=float)
    return A2B[..., :3, 3].copy(), quaternion_from_matrix(A2B[..., :3, :3])


def invert_transform(A2B: ArrayLike) -> Array:
    """Inverse ``B2A`` of rigid transforms (..., 4, 4), using R^T instead of a general inverse."""
    A2B = np.asarray(A2B, dtype=float)
    R_T = np.swapaxes(A2B[..., :3, :3], -1, -2)
    return transform_from(R_T, -np.einsum('...ij,...j->...i', R_T, A2B[..., :3, 3]))


def matrix_from_quaternion(q: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) (x, y, z, w); normalises."""
    unit = np.asarray(q, dtype=float)
    unit = unit / np.linalg.norm(unit, axis=-1, keepdims=True)
    x, y, z, w = unit[..., 0], unit[..., 1], unit[..., 2], unit[..., 3]
    R = np.empty(unit.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_from_matrix(R: ArrayLike) -> Array:
    """Unit quaternions (..., 4) (x, y, z, w), w >= 0, of rotation matrices (..., 3, 3).

    Shepperd's method: the largest of the four squared components is computed from the
    diagonal and the others from off-diagonal sums, which is exact to rounding everywhere.
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    trace = np.trace(R, axis1=1, axis2=2)
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2], trace], axis=1)
    choice = np.argmax(diag, axis=1)
    q = np.empty((R.shape[0], 4))
    for k in range(4):
        m = choice == k
        if not np.any(m):
            continue
        Rm = R[m]
        if k == 3:
            s = 2.0 * np.sqrt(1.0 + trace[m])
            q[m] = np.stack([(Rm[:, 2, 1] - Rm[:, 1, 2]) / s, (Rm[:, 0, 2] - Rm[:, 2, 0]) / s,
                             (Rm[:, 1, 0] - Rm[:, 0, 1]) / s, 0.25 * s], axis=1)
            continue
        i, j, n = k, (k + 1) % 3, (k + 2) % 3
        s = 2.0 * np.sqrt(1.0 + Rm[:, i, i] - Rm[:, j, j] - Rm[:, n, n])
        qk = np.empty((Rm.shape[0], 4))
        qk[:, i] = 0.25 * s
        qk[:, j] = (Rm[:, j, i] + Rm[:, i, j]) / s
        qk[:, n] = (Rm[:, n, i] + Rm[:, i, n]) / s
        qk[:, 3] = (Rm[:, n, j] - Rm[:, j, n]) / s
        q[m] = qk
    q *= np.where(q[:, 3:4] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(shape + (4,))


def matrix_from_rpy(rpy: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) ``Rz(yaw) Ry(pitch) Rx(roll)`` of angles (..., 3) in rad."""
    rpy = np.asarray(rpy, dtype=float)
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def quaternion_from_rpy(rpy: ArrayLike) -> Array:
    """Quaternions (..., 4) of roll-pitch-yaw angles (..., 3), the formula of thesis 2.3.2."""
    rpy = np.asarray(rpy, dtype=float) / 2.0
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def rpy_from_matrix(R: ArrayLike, singular_tolerance: float = 1e-9) -> Array:
    """Roll-pitch-yaw (..., 3) in rad of rotation matrices (..., 3, 3).

    Roll and yaw lie in (-pi, pi], pitch in [-pi/2, pi/2]. At the singularity
    (pitch = +-pi/2, gimbal lock) only yaw - roll (or yaw + roll) is defined: roll is set to 0
    and the whole rotation about the vertical goes into yaw, so the angles still reproduce R.
    """
    R = np.asarray(R, dtype=float)
    sin_pitch = np.clip(-R[..., 2, 0], -1.0, 1.0)
    pitch = np.arcsin(sin_pitch)
    singular = np.abs(np.abs(sin_pitch) - 1.0) < singular_tolerance
    roll = np.where(singular, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(singular, np.arctan2(-R[..., 0, 1], R[..., 1, 1]),
                   np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    pitch = np.where(singular, np.sign(sin_pitch) * np.pi / 2, pitch)
    return np.stack([roll, pitch, yaw], axis=-1)


def rpy_from_quaternion(q: ArrayLike) -> Array:
    """Roll-pitch-yaw (..., 3) of quaternions (..., 4), thesis 2.3.2 with its singularities.

    The thesis prints the pitch as arcsin(2(wy + zx)); the sign of ``zx`` there is a misprint
    (its own quaternion-from-rpy formula inverts to arcsin(2(wy - zx))). Near +-90 deg pitch the
    arctan formulas lose all precision, so the angles are taken from the rotation matrix, which
    handles the gimbal lock explicitly (see :func:`rpy_from_matrix`).
    """
    return rpy_from_matrix(matrix_from_quaternion(q))


def rotation_about_axis(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) about a unit ``axis`` (3,) by ``angle`` (...,) rad."""
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a)[..., None, None], np.sin(a)[..., None, None]
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def matrix_from_rotation_vector(v: ArrayLike) -> Array:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (axis times angle, rad)."""
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1)
    safe = np.where(angle > 1e-12, angle, 1.0)
    k = v / safe[..., None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    s = np.where(angle > 1e-12, np.sin(angle), 0.0)[..., None, None]
    c = np.where(angle > 1e-12, 1 - np.cos(angle), 0.0)[..., None, None]
    return np.eye(3) + s * K + c * (K @ K)


def rotation_vector_from_matrix(R: ArrayLike) -> Array:
    """Rotation vectors (..., 3), angle in [0, pi], of rotation matrices (..., 3, 3)."""
    q = quaternion_from_matrix(R)                          # w >= 0: angle <= pi
    sin_half = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2 * np.arctan2(sin_half, q[..., 3])
    scale = np.where(sin_half > 1e-12, angle / np.where(sin_half > 1e-12, sin_half, 1.0), 2.0)
    return q[..., :3] * scale[..., None]


def rotation_z(angle: ArrayLike) -> Array:
    """Homogeneous rotations (..., 4, 4) about z by ``angle`` rad (thesis fig. 2.3)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    T = np.zeros(angle.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    T[..., 2, 2] = T[..., 3, 3] = 1.0
    return T


def rotate_about_z(glass2pose: ArrayLike, angle: float) -> Array:
    """Rotate poses (..., 4, 4) given in the glass frame about the glass z axis (thesis 6.4.2).

    Positions and orientations turn together, so the motion keeps its shape.
    """
    return np.einsum('ij,...jk->...ik', rotation_z(angle), np.asarray(glass2pose, dtype=float))


def tilt_angle(q: ArrayLike) -> Array:
    """Tilt (...,) in rad of bottles with orientation ``q`` (..., 4): the angle between the
    bottle axis (local +z) and the vertical, ``arccos(v . k)`` of thesis 6.5."""
    unit = np.asarray(q, dtype=float)
    unit = unit / np.linalg.norm(unit, axis=-1, keepdims=True)
    axis_z = 1 - 2 * (unit[..., 0] ** 2 + unit[..., 1] ** 2)      # R[2, 2]
    return np.arccos(np.clip(axis_z, -1.0, 1.0))


def pose_tilt(poses: ArrayLike) -> Array:
    """Tilt (...,) in rad of poses (..., 4, 4): the angle between their local +z and the
    vertical of their frame (:func:`tilt_angle` of a transform)."""
    return np.arccos(np.clip(np.asarray(poses, dtype=float)[..., 2, 2], -1.0, 1.0))


def quaternion_multiply(q1: ArrayLike, q2: ArrayLike) -> Array:
    """Hamilton products ``q1 * q2`` (..., 4), i.e. rotation q2 first, then q1."""
    q1 = np.asarray(q1, dtype=float)
    q2 = np.asarray(q2, dtype=float)
    x1, y1, z1, w1 = np.moveaxis(q1, -1, 0)
    x2, y2, z2, w2 = np.moveaxis(q2, -1, 0)
    return np.stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                     w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2], axis=-1)


def quaternion_conjugate(q: ArrayLike) -> Array:
    """Conjugates (inverse rotations) of unit quaternions (..., 4)."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1.0
    return q


def align_quaternion_signs(q: ArrayLike) -> Array:
    """Flip signs along a sequence (n, 4) so neighbours have a positive dot product.

    q and -q are the same rotation; a sequence without sign jumps is continuous in R^4,
    which smoothing and interpolation need.
    """
    q = np.array(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f'expected a sequence of quaternions of shape (n, 4), got {q.shape}')
    dots = np.einsum('ij,ij->i', q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    return q * flips[:, None]
