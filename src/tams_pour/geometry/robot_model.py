"""Kinematic trees: links with simple shapes, joints with origins, axes and limits.

The same :class:`Tree` is written out as URDF (:mod:`tams_pour.geometry.urdf`) and used for
forward kinematics (:mod:`tams_pour.arm.kinematics`), so the robot rviz shows and the robot
the planner computes with cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .transforms import (
    Array,
    invert_transform,
    rotation_about_axis,
    transform_from,
    transform_from_xyz_rpy,
)

__all__ = ['Origin', 'Shape', 'Link', 'JointLimit', 'Joint', 'Tree']


@dataclass(frozen=True)
class Origin:
    """A child frame in its parent: translation ``xyz`` (m) and roll-pitch-yaw ``rpy`` (rad)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def from_dict(cls, d: dict | None) -> Origin:
        d = d or {}
        return cls(tuple(float(v) for v in d.get('xyz', (0, 0, 0))),   # type: ignore[arg-type]
                   tuple(float(v) for v in d.get('rpy', (0, 0, 0))))   # type: ignore[arg-type]

    def matrix(self) -> Array:
        """parent2child, shape (4, 4)."""
        return transform_from_xyz_rpy(self.xyz, self.rpy)


@dataclass(frozen=True)
class Shape:
    """A primitive: ``box`` size (x, y, z), ``cylinder`` (radius, length along z), ``sphere``
    (radius,), placed at ``origin`` in the link frame; ``rgba`` colour in [0, 1]."""

    kind: str
    size: tuple[float, ...]
    origin: Origin = Origin()
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    material: str = 'grey'

    def __post_init__(self) -> None:
        expected = {'box': 3, 'cylinder': 2, 'sphere': 1}
        if self.kind not in expected:
            raise ValueError(f'shape kind must be one of {sorted(expected)}, got {self.kind!r}')
        if len(self.size) != expected[self.kind] or min(self.size) <= 0:
            raise ValueError(f'{self.kind} needs {expected[self.kind]} positive sizes, '
                             f'got {self.size}')


@dataclass(frozen=True)
class Link:
    name: str
    visuals: tuple[Shape, ...] = ()
    collision: bool = True          # use the visual shapes as collision shapes


@dataclass(frozen=True)
class JointLimit:
    lower: float        # rad
    upper: float        # rad
    velocity: float     # rad/s
    effort: float       # N m


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str                       # 'fixed' or 'revolute'
    parent: str
    child: str
    origin: Origin = Origin()
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limit: JointLimit | None = None

    def __post_init__(self) -> None:
        if self.kind not in ('fixed', 'revolute'):
            raise ValueError(f'joint {self.name}: kind must be fixed or revolute, got {self.kind}')
        if self.kind == 'revolute' and self.limit is None:
            raise ValueError(f'joint {self.name}: a revolute joint needs limits')

    def transform(self, q: Array | float = 0.0) -> Array:
        """parent2child (..., 4, 4) at joint positions ``q`` (...,) rad."""
        origin = self.origin.matrix()
        if self.kind == 'fixed':
            return origin
        motion = transform_from(rotation_about_axis(self.axis, q), np.zeros(3))
        return np.einsum('ij,...jk->...ik', origin, motion)


@dataclass(frozen=True)
class Tree:
    """A robot: links and the joints between them, a single root."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    _parent_joint: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [link.name for link in self.links]
        if len(set(names)) != len(names):
            raise ValueError(f'{self.name}: duplicate link names')
        for joint in self.joints:
            for end in (joint.parent, joint.child):
                if end not in names:
                    raise ValueError(f'{self.name}: joint {joint.name} names unknown link {end}')
            if joint.child in self._parent_joint:
                raise ValueError(f'{self.name}: link {joint.child} has two parents')
            self._parent_joint[joint.child] = joint
        roots = [n for n in names if n not in self._parent_joint]
        if len(roots) != 1:
            raise ValueError(f'{self.name}: expected a single root link, got {roots}')

    @property
    def root(self) -> str:
        return next(link.name for link in self.links if link.name not in self._parent_joint)

    def link(self, name: str) -> Link:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f'{self.name} has no link {name!r}')

    def joint(self, name: str) -> Joint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f'{self.name} has no joint {name!r}')

    def chain(self, base: str, tip: str) -> list[Joint]:
        """Joints from ``base`` down to ``tip`` (tip must be a descendant of base)."""
        self.link(base)
        self.link(tip)
        joints: list[Joint] = []
        name = tip
        while name != base:
            joint = self._parent_joint.get(name)
            if joint is None:
                raise ValueError(f'{self.name}: {tip} is not below {base}')
            joints.append(joint)
            name = joint.parent
        return joints[::-1]

    def fixed_transform(self, base: str, tip: str) -> Array:
        """base2tip (4, 4) between two frames joined through fixed joints only (they need not
        be above one another: the path goes up to their common ancestor and down again)."""
        to_base, to_tip = self.chain(self.root, base), self.chain(self.root, tip)
        shared = 0
        while (shared < min(len(to_base), len(to_tip))
               and to_base[shared].name == to_tip[shared].name):
            shared += 1

        def down(joints: list[Joint]) -> Array:
            T = np.eye(4)
            for joint in joints:
                if joint.kind != 'fixed':
                    raise ValueError(f'{base} -> {tip} passes the moving joint {joint.name}')
                T = T @ joint.transform()
            return T

        return invert_transform(down(to_base[shared:])) @ down(to_tip[shared:])
