"""UR5 analytic inverse kinematics, compiled, for many poses (thesis 2.2, 6.4.3).

The closed form of Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
arms" (2013), as in ur_kinematics' ``ur_kin.cpp``: the wrist centre ``p05 = p06 - d6 z6``
gives two shoulder angles q1 (no solution when it lies inside the cylinder of radius d4 about
the base axis), each two wrist angles q5, q6 follows from the orientation, and the planar
shoulder-elbow pair gives two elbow angles (no solution when the wrist is beyond reach):
up to 2 x 2 x 2 = 8 solutions. At the wrist singularity (sin q5 = 0) q6 is free and taken from
the seed; duplicate branches at singularities are removed.

Angles are normalised to the URDF limits: joints with +-2 pi limits get the representation
closest to the seed, the elbow (+-pi) lies in [-pi, pi]. Solutions are ordered by their
distance to the seed.

:func:`_branches` and :func:`_arrange` are numba functions, pose by pose (numpy's batched 4 x 4
products and per-branch temporaries cost more than the arithmetic); calls of
:data:`PARALLEL_POSES` or more poses are spread over the cores. Poses here are DH frame-6 poses
in the DH base; :class:`~tams_pour.arm.kinematics.UR5Kinematics` maps link poses to them.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ..cell.config import ArmLimits
from ..geometry.transforms import Array, Index, Mask

__all__ = ['IKSolutions', 'NO_SOLUTION_REASONS', 'solve', 'arrange_branches', 'PARALLEL_POSES',
           'TWO_PI']

# the IK may be called from several threads at once (the trajectory server's callbacks): of
# numba's threading layers only OpenMP and TBB are safe for that, its own workqueue is not
if 'NUMBA_THREADING_LAYER' not in os.environ:
    numba.config.THREADING_LAYER = 'threadsafe'


TWO_PI = 2 * np.pi
ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)


#: Why a pose has no IK solution, by reason code of :attr:`IKSolutions.reason`.
NO_SOLUTION_REASONS = {
    0: '',
    1: 'the wrist centre lies inside the cylinder of radius d4 about the base axis '
       '(the shoulder offset makes it unreachable)',
    2: 'the wrist centre is out of reach of the upper arm and forearm',
    3: 'every solution violates the joint limits',
}


@dataclass(frozen=True)
class IKSolutions:
    """All IK solutions of n poses.

    Attributes
    ----------
    q : array, shape (n, 8, 6), rad
        Solutions, nearest to the seed first, NaN-padded after ``count``.
    count : array, shape (n,), int
        Number of distinct solutions per pose (0 to 8).
    reason : array, shape (n,), int
        0 where solutions exist, else a key of :data:`NO_SOLUTION_REASONS`.
    """

    q: Array
    count: np.ndarray
    reason: np.ndarray

    def why(self, i: int = 0) -> str:
        """Explanation of why pose ``i`` has no solution ('' when it has)."""
        return NO_SOLUTION_REASONS[int(self.reason[i])]

    def solutions(self, i: int = 0) -> Array:
        """Solutions of pose ``i``, shape (count, 6)."""
        return self.q[i, :int(self.count[i])]


#: cos and sin of the DH twists alpha_i
_COS_ALPHA = tuple(float(np.cos(x)) for x in ALPHA)


_SIN_ALPHA = tuple(float(np.sin(x)) for x in ALPHA)


@njit(cache=True)
def _dh_inverse(c: float, s: float, i: int, d: Array, a: Array, out: Array) -> None:
    """The inverse (4, 4) of the DH transform A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha) with
    c, s = cos, sin theta, into ``out``: R^T and -R^T t."""
    ca, sa = _COS_ALPHA[i], _SIN_ALPHA[i]
    # rows of R^T are the columns of R = [[c, -s ca, s sa], [s, c ca, -c sa], [0, sa, ca]]
    out[0, 0], out[0, 1], out[0, 2] = c, s, 0.0
    out[1, 0], out[1, 1], out[1, 2] = -s * ca, c * ca, sa
    out[2, 0], out[2, 1], out[2, 2] = s * sa, -c * sa, ca
    tx, ty, tz = a[i] * c, a[i] * s, d[i]
    for r in range(3):
        out[r, 3] = -(out[r, 0] * tx + out[r, 1] * ty + out[r, 2] * tz)
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _matmul4(A: Array, B: Array, out: Array) -> None:
    """out = A B for (4, 4) matrices."""
    for r in range(4):
        for c in range(4):
            out[r, c] = (A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]
                         + A[r, 3] * B[3, c])


@njit(cache=True)
def _clip1(x: float) -> float:
    return min(max(x, -1.0), 1.0)


@njit(cache=True)
def _branches(work: Array, d: Array, a: Array, q6_free: float, q: Array, valid: Mask) -> int:
    """All 8 branches (unnormalised) of the analytic IK of one DH frame-6 pose, ``work[4]``
    (4, 4), into ``q`` (8, 6) rad and ``valid`` (8,); branch 4 k + 2 w + e for the shoulder
    k, wrist w and elbow e choices (first +, then -); ``work[:4]`` is scratch space. Returns
    1 (shoulder) or 2 (reach) when no branch is valid, else 0.

    The sines and cosines of q5, q6 and q3 come from the arccos and atan2 arguments that give
    those angles (cos(arccos x) = x, ...), not from further trigonometric calls."""
    d4, d6, a2, a3 = d[3], d[5], a[1], a[2]
    inv1, inv56, m1, T14, T06 = work[0], work[1], work[2], work[3], work[4]
    p05x = T06[0, 3] - d6 * T06[0, 2]
    p05y = T06[1, 3] - d6 * T06[1, 2]
    r = np.hypot(p05x, p05y)
    ok_shoulder = r >= abs(d4) * (1 - 1e-12)
    phi = np.arccos(_clip1(d4 / (r if r > 0 else 1.0)))
    psi = np.arctan2(p05y, p05x)
    any_valid = False
    for k in range(2):
        sk = 1.0 - 2.0 * k
        q1 = psi + sk * phi + np.pi / 2
        # sin and cos of q1 itself: the wrist test below (1 - |cos q5| ~ 1e-16 at a wrist
        # singularity) needs them to the last bit
        s1, c1 = np.sin(q1), np.cos(q1)
        c5_abs = _clip1((T06[0, 3] * s1 - T06[1, 3] * c1 - d4) / d6)
        s5_abs = np.sqrt(1.0 - c5_abs * c5_abs)
        q5_abs = np.arccos(c5_abs)
        _dh_inverse(c1, s1, 0, d, a, inv1)
        _matmul4(inv1, T06, m1)
        y6 = -T06[0, 1] * s1 + T06[1, 1] * c1
        x6 = T06[0, 0] * s1 - T06[1, 0] * c1
        h6 = np.hypot(x6, y6)
        for w in range(2):
            sw = 1.0 - 2.0 * w
            q5, s5, c5 = q5_abs * sw, s5_abs * sw, c5_abs
            if abs(s5) < 1e-10:                     # wrist singular: q6 is free
                q6, s6, c6 = q6_free, np.sin(q6_free), np.cos(q6_free)
            else:
                sign5 = -1.0 if s5 < 0 else 1.0
                q6 = np.arctan2(sign5 * y6, sign5 * x6)
                c6, s6 = (sign5 * x6 / h6, sign5 * y6 / h6) if h6 > 0 else (1.0, 0.0)
            # T14 = A1^-1 T06 A6^-1 A5^-1, rows 0 and 1 (all the planar solution needs)
            _dh_inverse(c6, s6, 5, d, a, inv56)
            for row in range(2):
                for col in range(4):
                    T14[row, col] = (m1[row, 0] * inv56[0, col] + m1[row, 1] * inv56[1, col]
                                     + m1[row, 2] * inv56[2, col] + m1[row, 3] * inv56[3, col])
            _dh_inverse(c5, s5, 4, d, a, inv56)
            for row in range(2):
                x0, x1, x2, x3 = T14[row, 0], T14[row, 1], T14[row, 2], T14[row, 3]
                for col in range(4):
                    T14[2 + row, col] = (x0 * inv56[0, col] + x1 * inv56[1, col]
                                         + x2 * inv56[2, col] + x3 * inv56[3, col])
            t00, t01, t03 = T14[2, 0], T14[2, 1], T14[2, 3]
            t10, t11, t13 = T14[3, 0], T14[3, 1], T14[3, 3]
            # p13 = T14 (0, -d4, 0, 1): the shoulder-elbow plane
            p13x = -d4 * t01 + t03
            p13y = -d4 * t11 + t13
            L2 = p13x * p13x + p13y * p13y
            c3 = (L2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            ok = ok_shoulder and abs(c3) <= 1 + 1e-12
            c3 = _clip1(c3)
            q3_abs = np.arccos(c3)
            s3_abs = np.sqrt(1.0 - c3 * c3)
            L = np.sqrt(L2)
            beta = np.arctan2(p13y, -p13x)
            # joints 2-4 are parallel (alpha = 0 before joint 4): T14's rotation is
            # Rz(q2 + q3 + q4) Rx(alpha4), so q4 follows without the chain T34
            q234 = np.arctan2(t10, t00)
            for e in range(2):
                se = 1.0 - 2.0 * e
                q3 = q3_abs * se
                q2 = -beta + np.arcsin(_clip1(a3 * s3_abs * se / (L if L > 0 else 1.0)))
                b = 4 * k + 2 * w + e
                q[b, 0], q[b, 1], q[b, 2], q[b, 3], q[b, 4], q[b, 5] = (
                    q1, q2, q3, q234 - q2 - q3, q5, q6)
                valid[b] = ok
                any_valid = any_valid or ok
    if not ok_shoulder:
        return 1
    return 0 if any_valid else 2


@njit(cache=True)
def _arrange(q: Array, valid: Mask, seed: Array, lower: Array, upper: Array, out: Array,
             i: int, keys: Array, index: Index) -> int:
    """Normalise the branches ``q`` (8, 6) to the limits near ``seed`` (6,) (wrap to
    (-pi, pi], then +-2 pi towards the seed where the limits allow), drop those outside the
    limits and the duplicates of singular poses, and write the rest into ``out[i]`` (8, 6)
    nearest to the seed first, NaN after them; returns their number. ``q`` and ``valid``
    (8,) are overwritten, ``keys`` (8,) and ``index`` (8,) int are scratch space."""
    for b in range(8):
        if not valid[b]:
            continue
        for j in range(6):
            x = q[b, j]
            x -= TWO_PI * np.floor((x + np.pi) / TWO_PI)
            if x == -np.pi:
                x = np.pi
            lo, hi, target = lower[j], upper[j], seed[j]
            up, down = x + TWO_PI, x - TWO_PI
            if abs(up - target) < abs(x - target) and lo <= up <= hi:
                x = up
            if abs(down - target) < abs(x - target) and lo <= down <= hi:
                x = down
            q[b, j] = x
            if x < lo - 1e-12 or x > hi + 1e-12:
                valid[b] = False
    # duplicates: branch = 4 shoulder + 2 wrist + elbow; at a singularity the two choices of
    # one sign coincide, so only the 12 pairs differing in one bit can be equal (a branch
    # that is itself a duplicate does not make later ones duplicates)
    dup = 0                                          # bit b: branch b is a duplicate
    for bit in (1, 2, 4):
        for j in range(8):
            k = j ^ bit
            if k > j or not (valid[k] and valid[j]) or dup & (1 << k):
                continue
            same = True
            for c in range(6):
                diff = abs(q[j, c] - q[k, c])
                if min(diff, TWO_PI - diff) >= 1e-7:
                    same = False
                    break
            if same:
                dup |= 1 << j
    # the kept branches by their distance to the seed, ties in branch order (insertion sort)
    count = 0
    for b in range(8):
        if dup & (1 << b) or not valid[b]:
            continue
        total = 0.0
        for j in range(6):
            total += (q[b, j] - seed[j]) ** 2
        key = np.sqrt(total)
        m = count
        while m > 0 and keys[m - 1] > key:
            keys[m] = keys[m - 1]
            index[m] = index[m - 1]
            m -= 1
        keys[m] = key
        index[m] = b
        count += 1
    for m in range(8):
        for j in range(6):
            out[i, m, j] = q[index[m], j] if m < count else np.nan
    return count


@njit(cache=True)
def _solve_range(poses: Array, pre: Array, post: Array, seeds: Array, d: Array, a: Array,
                 lower: Array, upper: Array, out: Array, count: Index, reason: Index,
                 begin: int, end: int) -> None:
    """IK of the DH frame-6 poses T06 = pre @ poses[i] @ post (4, 4), i from begin to end - 1,
    into ``out`` (n, 8, 6), ``count`` (n,) and ``reason`` (n,)."""
    q = np.empty((8, 6))
    valid = np.empty(8, dtype=np.bool_)
    work = np.empty((5, 4, 4))
    keys = np.empty(8)
    index = np.zeros(8, dtype=np.int64)
    for i in range(begin, end):
        _matmul4(pre, poses[i], work[3])
        _matmul4(work[3], post, work[4])
        reason[i] = _branches(work, d, a, seeds[i, 5], q, valid)
        count[i] = _arrange(q, valid, seeds[i], lower, upper, out, i, keys, index)
        if reason[i] == 0 and count[i] == 0:
            reason[i] = 3


@njit(cache=True, parallel=True)
def _solve_parallel(poses: Array, pre: Array, post: Array, seeds: Array, d: Array, a: Array,
                    lower: Array, upper: Array, out: Array, count: Index, reason: Index,
                    chunks: int) -> None:
    """:func:`_solve_range` of all poses, in ``chunks`` ranges on the cores (each pose is
    independent: the result is the same as in one range)."""
    n = poses.shape[0]
    for c in prange(chunks):
        _solve_range(poses, pre, post, seeds, d, a, lower, upper, out, count, reason,
                     c * n // chunks, (c + 1) * n // chunks)


#: poses from which an IK call is spread over the cores (below, starting threads costs more)
PARALLEL_POSES = 4096


def solve(poses: Array, pre: Array, post: Array, seeds: Array, d: Array, a: Array,
           lower: Array, upper: Array) -> tuple[Array, Index, Index]:
    """IK of the DH frame-6 poses pre @ poses @ post (n, 4, 4): solutions (n, 8, 6), counts
    (n,), reason codes (n,)."""
    n = poses.shape[0]
    out = np.empty((n, 8, 6))
    count = np.zeros(n, dtype=np.int64)
    reason = np.zeros(n, dtype=np.int64)
    args = (poses, pre, post, seeds, d, a, lower, upper, out, count, reason)
    if n >= PARALLEL_POSES:
        _solve_parallel(*args, 4 * numba.get_num_threads())
    else:
        _solve_range(*args, 0, n)
    return out, count, reason


@njit(cache=True)
def _arrange_all(q: Array, valid: Mask, reason: Index, seeds: Array, lower: Array,
                 upper: Array) -> tuple[Array, Index, Index]:
    """:func:`_arrange` of branches q (n, 8, 6) found by another solver."""
    n = q.shape[0]
    out = np.empty((n, 8, 6))
    count = np.zeros(n, dtype=np.int64)
    reason = reason.copy()
    keys = np.empty(8)
    index = np.zeros(8, dtype=np.int64)
    for i in range(n):
        count[i] = _arrange(q[i].copy(), valid[i].copy(), seeds[i], lower, upper, out, i,
                            keys, index)
        if reason[i] == 0 and count[i] == 0:
            reason[i] = 3
    return out, count, reason


def arrange_branches(q: Array, valid: Mask, reason: Index, seeds: Array,
                     limits: ArmLimits) -> IKSolutions:
    """The IK solutions, normalised, deduplicated and sorted as :meth:`UR5Kinematics.ik`
    does, of branches q (n, 8, 6) rad with ``valid`` (n, 8) and reason codes (n,) from
    another solver (the benchmarks' per-pose baseline), for seeds (n, 6) rad."""
    out, count, why = _arrange_all(np.ascontiguousarray(q, dtype=float),
                                   np.ascontiguousarray(valid, dtype=bool),
                                   np.asarray(reason, dtype=np.int64),
                                   np.ascontiguousarray(seeds, dtype=float),
                                   np.asarray(limits.lower, dtype=float),
                                   np.asarray(limits.upper, dtype=float))
    return IKSolutions(out, count, why)
