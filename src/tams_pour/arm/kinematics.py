"""UR5 forward and analytic inverse kinematics, compiled, for many poses (thesis 2.2, 6.4.3).

Frames
------
``base`` is ``ur5_base_link`` of the cell URDF. The DH base (``ur5_base``) is ``base`` turned by
pi about z and DH frame 6 is ``ur5_tool0`` (both fixed in :mod:`tams_pour.cell.config`), so a pose
of any link rigidly attached to ``ur5_wrist_3_link`` (``ur5_tool0``, ``ur5_ee_link``,
``ft150_link``, ``s_model_tool0`` ...) maps to a DH frame-6 pose by two constant transforms.

Inverse kinematics
------------------
The closed form of Hawkins (2013), all up to 8 solutions normalised to the limits and ordered
by their distance to a seed, is :mod:`tams_pour.arm.ik`.

Compiled
--------
The FK (:func:`frames_at` on a :class:`ChainProgram`), like the IK, is a numba function, pose
by pose: numpy's batched 4 x 4 products and per-branch temporaries cost more than the
arithmetic. They replaced a numpy version with the
same solutions (to 1e-11 rad away from singularities); bench/ik.py checks them against
``ur-analytic-ik``, the tests against FK round trips. IK calls of :data:`PARALLEL_POSES` or
more poses are spread over the cores.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from ..cell.config import DH, ArmLimits, Cell
from ..cell.tree import cell_tree
from ..geometry.robot_model import Joint, Tree
from ..geometry.transforms import Array, Index, check_transform, invert_transform
from .ik import IKSolutions, solve

__all__ = ['UR5Kinematics', 'ChainProgram', 'frames_at']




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
        The cell tree (:func:`tams_pour.cell.tree.cell_tree`).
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
        q, count, reason = solve(np.ascontiguousarray(poses, dtype=float), self._dh2base,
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
