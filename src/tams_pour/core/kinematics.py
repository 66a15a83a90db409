"""UR5 forward and analytic inverse kinematics, vectorised over many poses (thesis 2.2, 6.4.3).

Frames
------
``base`` is ``ur5_base_link`` of the cell URDF. The DH base (``ur5_base``) is ``base`` turned by
pi about z and DH frame 6 is ``ur5_tool0`` (both fixed in :mod:`tams_pour.core.cell`), so a pose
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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .cell import DH, ArmLimits, Cell, cell_tree
from .geometry import Array, Index, Mask, check_transform, invert_transform
from .robot_model import Joint, Tree

__all__ = ['IKSolutions', 'UR5Kinematics', 'NO_SOLUTION_REASONS']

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


def _dh_matrices(theta: Array, i: int, dh_d: tuple, dh_a: tuple) -> Array:
    """Standard DH transforms A_i (..., 4, 4) = Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(ALPHA[i]), np.sin(ALPHA[i])
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = c, -s * ca, s * sa, dh_a[i] * c
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = s, c * ca, -c * sa, dh_a[i] * s
    A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, dh_d[i]
    A[..., 3, 3] = 1.0
    return A


def _inv(A: Array) -> Array:
    return invert_transform(A)


def _mul(*mats: Array) -> Array:
    out = mats[0]
    for m in mats[1:]:
        out = np.matmul(out, m)
    return out


def ik_dh(T06: Array, dh: DH, q6_free: Array) -> tuple[Array, Mask, Index]:
    """All 8 branches of the analytic IK of DH frame-6 poses.

    Parameters
    ----------
    T06 : array, shape (n, 4, 4)
        DH base to DH frame 6.
    dh : DH
    q6_free : array, shape (n,), rad
        q6 used where the wrist is singular.

    Returns
    -------
    q : array, shape (n, 8, 6), rad, unnormalised
    valid : array, shape (n, 8), bool
    reason : array, shape (n,), int (1 or 2 where no branch is valid)
    """
    d = (dh.d1, 0.0, 0.0, dh.d4, dh.d5, dh.d6)
    a = (0.0, dh.a2, dh.a3, 0.0, 0.0, 0.0)
    n = T06.shape[0]
    R, p = T06[:, :3, :3], T06[:, :3, 3]
    p05 = p - dh.d6 * R[:, :, 2]
    r = np.hypot(p05[:, 0], p05[:, 1])
    ok_shoulder = r >= abs(dh.d4) * (1 - 1e-12)
    phi = np.arccos(np.clip(dh.d4 / np.where(r > 0, r, 1.0), -1.0, 1.0))
    psi = np.arctan2(p05[:, 1], p05[:, 0])
    q1 = psi[:, None] + np.array([1.0, -1.0]) * phi[:, None] + np.pi / 2        # (n, 2)
    s1, c1 = np.sin(q1), np.cos(q1)
    arg5 = (p[:, 0, None] * s1 - p[:, 1, None] * c1 - dh.d4) / dh.d6
    q5_abs = np.arccos(np.clip(arg5, -1.0, 1.0))
    q5 = q5_abs[:, :, None] * np.array([1.0, -1.0])                              # (n, 2, 2)
    s5 = np.sin(q5)
    sign5 = np.where(s5 < 0, -1.0, 1.0)
    y6 = (-R[:, None, None, 0, 1] * s1[..., None] + R[:, None, None, 1, 1] * c1[..., None])
    x6 = (R[:, None, None, 0, 0] * s1[..., None] - R[:, None, None, 1, 0] * c1[..., None])
    singular = np.abs(s5) < 1e-10
    q6 = np.where(singular, q6_free[:, None, None], np.arctan2(sign5 * y6, sign5 * x6))
    q1b = np.broadcast_to(q1[:, :, None], q5.shape)
    T14 = _mul(_inv(_dh_matrices(q1b, 0, d, a)), T06[:, None, None],
               _inv(_dh_matrices(q6, 5, d, a)), _inv(_dh_matrices(q5, 4, d, a)))
    p13 = np.einsum('...ij,j->...i', T14, np.array([0.0, -dh.d4, 0.0, 1.0]))[..., :3]
    L2 = p13[..., 0] ** 2 + p13[..., 1] ** 2
    c3 = (L2 - dh.a2 ** 2 - dh.a3 ** 2) / (2 * dh.a2 * dh.a3)
    ok_reach = np.abs(c3) <= 1 + 1e-12
    q3 = np.arccos(np.clip(c3, -1.0, 1.0))[..., None] * np.array([1.0, -1.0])   # (n, 2, 2, 2)
    L = np.sqrt(L2)[..., None]
    q2 = (-np.arctan2(p13[..., 1], -p13[..., 0])[..., None]
          + np.arcsin(np.clip(dh.a3 * np.sin(q3) / np.where(L > 0, L, 1.0), -1.0, 1.0)))
    # joints 2-4 are parallel (alpha = 0 before joint 4): T14's rotation is
    # Rz(q2 + q3 + q4) Rx(alpha4), so q4 follows without the chain T34 = A3^-1 A2^-1 T14
    q4 = np.arctan2(T14[..., 1, 0], T14[..., 0, 0])[..., None] - q2 - q3
    shape = q3.shape
    q = np.stack([np.broadcast_to(q1[:, :, None, None], shape), q2, q3, q4,
                  np.broadcast_to(q5[..., None], shape), np.broadcast_to(q6[..., None], shape)],
                 axis=-1).reshape(n, 8, 6)
    valid = (ok_shoulder[:, None, None, None] & ok_reach[..., None]
             & np.ones(shape, dtype=bool)).reshape(n, 8)
    reason = np.where(~ok_shoulder, 1, np.where(~valid.any(axis=1), 2, 0))
    return q, valid, reason


class UR5Kinematics:
    """FK of any link of the UR5 chain and IK of links fixed to the last wrist.

    Parameters
    ----------
    tree : Tree
        The cell tree (:func:`tams_pour.core.cell.cell_tree`).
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

    def fk(self, q: ArrayLike, link: str = 's_model_tool0') -> Array:
        """base2link, shape (..., 4, 4), of joint positions ``q`` (..., 6) in rad."""
        q = self.check_q(q)
        T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
        index = {name: i for i, name in enumerate(self.joint_names)}
        for joint in self._chain(link):
            if joint.kind == 'fixed':
                T = T @ joint.transform()
            else:
                if joint.name not in index:
                    raise ValueError(f'{link} depends on {joint.name}, which is not an arm joint')
                T = T @ joint.transform(q[..., index[joint.name]])
        return T

    def fk_all(self, q: ArrayLike, links) -> dict[str, Array]:
        """base2link (..., 4, 4) of several links in one pass down the tree."""
        q = self.check_q(q)
        index = {name: i for i, name in enumerate(self.joint_names)}
        done: dict[str, Array] = {self.base: np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))}
        for link in links:
            for joint in self._chain(link):
                if joint.child in done:
                    continue
                parent = done[joint.parent]
                if joint.kind == 'fixed' or joint.name not in index:
                    # joints that are not arm joints (the fingers) at their zero position
                    done[joint.child] = parent @ joint.transform(0.0)
                else:
                    done[joint.child] = parent @ joint.transform(q[..., index[joint.name]])
        return {link: done[link] for link in links}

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
        T06 = self._dh2base @ poses @ invert_transform(self.flange2link(link))
        q, valid, reason = ik_dh(T06, self.dh, seed_arr[:, 5])
        q = self._normalise(q, seed_arr)
        valid &= np.all((q >= self.limits.lower - 1e-12) & (q <= self.limits.upper + 1e-12),
                        axis=-1)
        valid &= ~self._duplicates(q, valid)
        reason = np.where((reason == 0) & ~valid.any(axis=1), 3, reason)
        dist = np.where(valid, np.linalg.norm(q - seed_arr[:, None, :], axis=-1), np.inf)
        order = np.argsort(dist, axis=1, kind='stable')
        q = np.take_along_axis(q, order[:, :, None], axis=1)
        valid = np.take_along_axis(valid, order, axis=1)
        q[~valid] = np.nan
        return IKSolutions(q, valid.sum(axis=1), reason)

    def ik_nearest(self, base2link: ArrayLike, seed: ArrayLike,
                   link: str = 's_model_tool0') -> Array | None:
        """The solution (6,) nearest to ``seed`` for one pose, or None."""
        sol = self.ik(base2link, link, seed)
        return sol.q[0, 0].copy() if sol.count[0] else None

    def _normalise(self, q: Array, seed: Array) -> Array:
        """Wrap to (-pi, pi], then shift +-2 pi towards the seed where the limits allow."""
        q = np.mod(q + np.pi, TWO_PI) - np.pi
        q = np.where(q == -np.pi, np.pi, q)
        s = seed[:, None, :]
        for shift in (TWO_PI, -TWO_PI):
            moved = q + shift
            better = ((np.abs(moved - s) < np.abs(q - s)) & (moved >= self.limits.lower)
                      & (moved <= self.limits.upper))
            q = np.where(better, moved, q)
        return q

    @staticmethod
    def _duplicates(q: Array, valid: Mask, tolerance: float = 1e-7) -> Mask:
        """Mask (n, 8) of valid solutions equal to an earlier valid one (singular poses).

        Branch k = 4 shoulder + 2 wrist + elbow; at a singularity the two choices of one sign
        coincide, so only the 12 pairs differing in one bit can be equal.
        """
        dup = np.zeros(valid.shape, dtype=bool)
        for bit in (1, 2, 4):
            for j in range(8):
                i = j ^ bit
                if i > j:
                    continue
                diff = np.abs(q[:, j] - q[:, i])
                same = np.all(np.minimum(diff, TWO_PI - diff) < tolerance, axis=1)
                dup[:, j] |= same & valid[:, i] & valid[:, j] & ~dup[:, i]
        return dup
