"""UR5 forward and analytic inverse kinematics, compiled, for many poses (thesis 2.2, 6.4.3).

Frames
------
``base`` is ``ur5_base_link`` of the cell URDF. The DH base (``ur5_base``) is ``base`` turned by
pi about z and DH frame 6 is ``ur5_tool0`` (both fixed in :mod:`tams_pour.cell.config`), so a pose
of any link rigidly attached to ``ur5_wrist_3_link`` (``ur5_tool0``, ``ur5_ee_link``,
``ft150_link``, ``s_model_tool0`` ...) maps to a DH frame-6 pose by two constant transforms.

Inverse kinematics
------------------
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

Compiled
--------
The IK (:func:`_branches`, :func:`_arrange`) and the FK (:func:`frames_at` on a
:class:`ChainProgram`) are numba functions, pose by pose: numpy's batched 4 x 4 products and
per-branch temporaries cost more than the arithmetic. They replaced a numpy version with the
same solutions (to 1e-11 rad away from singularities); bench/ik.py checks them against
``ur-analytic-ik``, the tests against FK round trips. IK calls of :data:`PARALLEL_POSES` or
more poses are spread over the cores.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike

from ..cell.config import DH, ArmLimits, Cell, cell_tree
from ..geometry.robot_model import Joint, Tree
from ..geometry.transforms import Array, Index, Mask, check_transform, invert_transform

__all__ = ['IKSolutions', 'UR5Kinematics', 'NO_SOLUTION_REASONS', 'arrange_branches',
           'ChainProgram', 'frames_at']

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
# the IK may be called from several threads at once (the trajectory server's callbacks): of
# numba's threading layers only OpenMP and TBB are safe for that, its own workqueue is not
if 'NUMBA_THREADING_LAYER' not in os.environ:
    numba.config.THREADING_LAYER = 'threadsafe'


def _solve(poses: Array, pre: Array, post: Array, seeds: Array, d: Array, a: Array,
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


@dataclass(frozen=True)
class ChainProgram:
    """The joints down to some links of the tree as arrays for :func:`frames_at`: step f
    computes frame slot f + 1 from slot ``parent[f]`` (slot 0: the root), by its fixed
    ``origin`` (f, 4, 4) and, where ``joint[f]`` >= 0, the rotation about ``axis`` (f, 3)
    by that arm joint; ``slots`` gives each link's slot."""

    parent: Index
    origin: Array
    axis: Array
    joint: Index
    slots: dict


@njit(cache=True)
def frames_at(q: Array, root: Array, parent: Index, origin: Array, axis: Array,
              joint: Index, frames: Array) -> None:
    """The frames of a :class:`ChainProgram` at joint state q (6,) rad into ``frames``
    (f + 1, 3, 4), the top rows of rigid transforms, slot 0 = ``root`` (4, 4). Indexed
    element by element: array views cost more than the arithmetic here."""
    for r in range(3):
        for col in range(4):
            frames[0, r, col] = root[r, col]
    local = np.empty((3, 4))
    for f in range(parent.shape[0]):
        if joint[f] >= 0:
            # origin @ R(axis, q), R = I + s K + (1 - c) K^2 (Rodrigues)
            ux, uy, uz = axis[f, 0], axis[f, 1], axis[f, 2]
            angle = q[joint[f]]
            s, c = np.sin(angle), np.cos(angle)
            v = 1.0 - c
            r00, r01, r02 = c + ux * ux * v, ux * uy * v - uz * s, ux * uz * v + uy * s
            r10, r11, r12 = uy * ux * v + uz * s, c + uy * uy * v, uy * uz * v - ux * s
            r20, r21, r22 = uz * ux * v - uy * s, uz * uy * v + ux * s, c + uz * uz * v
            for r in range(3):
                o0, o1, o2 = origin[f, r, 0], origin[f, r, 1], origin[f, r, 2]
                local[r, 0] = o0 * r00 + o1 * r10 + o2 * r20
                local[r, 1] = o0 * r01 + o1 * r11 + o2 * r21
                local[r, 2] = o0 * r02 + o1 * r12 + o2 * r22
                local[r, 3] = origin[f, r, 3]
        else:
            for r in range(3):
                for col in range(4):
                    local[r, col] = origin[f, r, col]
        up = parent[f]
        for r in range(3):
            p0, p1, p2 = frames[up, r, 0], frames[up, r, 1], frames[up, r, 2]
            for col in range(3):
                frames[f + 1, r, col] = p0 * local[0, col] + p1 * local[1, col] + p2 * local[2, col]
            frames[f + 1, r, 3] = (p0 * local[0, 3] + p1 * local[1, 3] + p2 * local[2, 3]
                                   + frames[up, r, 3])


@njit(cache=True)
def _fk_many(q: Array, root: Array, parent: Index, origin: Array, axis: Array,
             joint: Index, slots: Index) -> Array:
    """Transforms (m, l, 4, 4) of the frames ``slots`` (l,) at joint states q (m, 6)."""
    m, n = q.shape[0], slots.shape[0]
    out = np.zeros((m, n, 4, 4))
    frames = np.empty((parent.shape[0] + 1, 3, 4))
    for i in range(m):
        frames_at(q[i], root, parent, origin, axis, joint, frames)
        for k in range(n):
            for r in range(3):
                for col in range(4):
                    out[i, k, r, col] = frames[slots[k], r, col]
            out[i, k, 3, 3] = 1.0
    return out


class UR5Kinematics:
    """FK of any link of the UR5 chain and IK of links fixed to the last wrist.

    Parameters
    ----------
    tree : Tree
        The cell tree (:func:`tams_pour.cell.config.cell_tree`).
    joint_names : sequence of 6 str
    dh : DH
    limits : ArmLimits
    base : str
        Frame all poses are expressed in (``ur5_base_link``).
    dh_base, dh_flange : str
        Frames of the DH base and of DH frame 6 in ``tree``.
    """

    def __init__(self, tree: Tree, joint_names, dh: DH, limits: ArmLimits, base: str,
                 dh_base: str, dh_flange: str) -> None:
        self.tree = tree
        self.joint_names = tuple(joint_names)
        self.dh = dh
        self.limits = limits
        self.base = base
        self._wrist = tree.joint(self.joint_names[-1]).child
        self._base2dh = tree.fixed_transform(base, dh_base)
        self._dh2base = invert_transform(self._base2dh)
        self._wrist2flange = tree.fixed_transform(self._wrist, dh_flange)
        self._chains: dict[str, list[Joint]] = {}
        self._programs: dict[tuple, ChainProgram] = {}
        self._tips: dict[str, Array] = {}

    @classmethod
    def from_cell(cls, cell: Cell, tree: Tree | None = None) -> UR5Kinematics:
        return cls(tree or cell_tree(cell), cell.joint_names, cell.dh, cell.limits,
                   cell.base_frame, cell.prefix + 'base', cell.prefix + 'tool0')

    # -- forward kinematics ------------------------------------------------------------------

    def _chain(self, link: str) -> list[Joint]:
        if link not in self._chains:
            self._chains[link] = self.tree.chain(self.base, link)
        return self._chains[link]

    def check_q(self, q: ArrayLike, name: str = 'joint positions') -> Array:
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (6,):
            raise ValueError(f'{name}: expected shape (..., 6), got {q.shape}')
        if not np.all(np.isfinite(q)):
            raise ValueError(f'{name}: contains NaN or infinite values')
        return q

    def program(self, links, fingers_at_zero: bool = True) -> ChainProgram:
        """The :class:`ChainProgram` of the frames of ``links``: joints that are not arm
        joints (the fingers) at their zero position, or (``fingers_at_zero`` False) a
        ValueError naming the link that depends on one."""
        key = (tuple(links), fingers_at_zero)
        if key in self._programs:
            return self._programs[key]
        index = {name: i for i, name in enumerate(self.joint_names)}
        slots = {self.base: 0}
        parent, origin, axis, joint = [], [], [], []
        for link in links:
            for step in self._chain(link):
                if step.child in slots:
                    continue
                turns = step.kind != 'fixed' and step.name in index
                if step.kind != 'fixed' and not turns and not fingers_at_zero:
                    raise ValueError(f'{link} depends on {step.name}, which is not an arm joint')
                parent.append(slots[step.parent])
                origin.append(step.origin.matrix() if turns else step.transform(0.0))
                direction = np.asarray(step.axis, dtype=float)
                axis.append(direction / np.linalg.norm(direction))
                joint.append(index[step.name] if turns else -1)
                slots[step.child] = len(slots)
        program = ChainProgram(np.array(parent, dtype=np.int64), np.array(origin).reshape(-1, 4, 4),
                               np.array(axis).reshape(-1, 3), np.array(joint, dtype=np.int64),
                               slots)
        self._programs[key] = program
        return program

    def _frames(self, q: Array, links, fingers_at_zero: bool) -> Array:
        """base2link (..., l, 4, 4) of ``links`` at joint positions q (..., 6) (compiled)."""
        program = self.program(links, fingers_at_zero)
        flat = np.ascontiguousarray(q.reshape(-1, 6), dtype=float)
        out = _fk_many(flat, np.eye(4), program.parent, program.origin, program.axis,
                       program.joint, np.array([program.slots[k] for k in links], dtype=np.int64))
        return out.reshape(q.shape[:-1] + (len(links), 4, 4))

    def fk(self, q: ArrayLike, link: str = 's_model_tool0') -> Array:
        """base2link, shape (..., 4, 4), of joint positions ``q`` (..., 6) in rad."""
        return self._frames(self.check_q(q), (link,), fingers_at_zero=False)[..., 0, :, :]

    def fk_all(self, q: ArrayLike, links) -> dict[str, Array]:
        """base2link (..., 4, 4) of several links in one pass down the tree (joints that are
        not arm joints, the fingers, at their zero position)."""
        links = tuple(links)
        frames = self._frames(self.check_q(q), links, fingers_at_zero=True)
        return {link: frames[..., k, :, :] for k, link in enumerate(links)}

    def flange2link(self, link: str) -> Array:
        """DH frame 6 to ``link`` (4, 4); ``link`` must be rigidly attached to the last wrist."""
        if link not in self._tips:
            try:
                wrist2link = self.tree.fixed_transform(self._wrist, link)
            except ValueError as err:
                raise ValueError(f'IK is defined for links fixed to {self._wrist}; {link} is not '
                                 f'({err})') from err
            self._tips[link] = invert_transform(self._wrist2flange) @ wrist2link
        return self._tips[link]

    # -- inverse kinematics ------------------------------------------------------------------

    def ik(self, base2link: ArrayLike, link: str = 's_model_tool0',
           seed: ArrayLike | None = None) -> IKSolutions:
        """All IK solutions of poses (n, 4, 4) or (4, 4) of ``link`` in the base frame.

        ``seed`` (6,) or (n, 6), rad, chooses the angle representation (within the limits) and
        the order of the solutions (nearest first); default zeros.
        """
        poses = check_transform(base2link, 'target pose')
        poses = poses.reshape(-1, 4, 4)
        n = poses.shape[0]
        seed_arr = np.zeros((n, 6)) if seed is None else np.broadcast_to(
            self.check_q(seed, 'seed'), (n, 6))
        dh = self.dh
        # T06 = dh2base @ pose @ link2flange, formed in the kernel
        q, count, reason = _solve(np.ascontiguousarray(poses, dtype=float), self._dh2base,
                                  invert_transform(self.flange2link(link)),
                                  np.ascontiguousarray(seed_arr),
                                  np.array([dh.d1, 0.0, 0.0, dh.d4, dh.d5, dh.d6]),
                                  np.array([0.0, dh.a2, dh.a3, 0.0, 0.0, 0.0]),
                                  np.asarray(self.limits.lower, dtype=float),
                                  np.asarray(self.limits.upper, dtype=float))
        return IKSolutions(q, count, reason)

    def ik_nearest(self, base2link: ArrayLike, seed: ArrayLike,
                   link: str = 's_model_tool0') -> Array | None:
        """The solution (6,) nearest to ``seed`` for one pose, or None."""
        sol = self.ik(base2link, link, seed)
        return sol.q[0, 0].copy() if sol.count[0] else None
