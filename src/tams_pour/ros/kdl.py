"""KDL trees from URDF text (Debian 12 has PyKDL and urdf_parser_py from PyPI, but no
kdl_parser_py): the few lines of kdl_parser that the package needs."""
from __future__ import annotations

import numpy as np
import PyKDL as kdl
from urdf_parser_py import urdf as urdf_parser

from ..geometry.transforms import Array

__all__ = ['tree_from_urdf', 'chain_from_urdf', 'fk_kdl']


def _frame(origin) -> kdl.Frame:
    xyz = origin.xyz if origin is not None and origin.xyz is not None else [0.0, 0.0, 0.0]
    rpy = origin.rpy if origin is not None and origin.rpy is not None else [0.0, 0.0, 0.0]
    return kdl.Frame(kdl.Rotation.RPY(*rpy), kdl.Vector(*xyz))


def _joint(joint) -> kdl.Joint:
    origin = _frame(joint.origin)
    if joint.type == 'fixed':
        return kdl.Joint(joint.name)
    axis = kdl.Vector(*(joint.axis or [1.0, 0.0, 0.0]))
    if joint.type in ('revolute', 'continuous'):
        return kdl.Joint(joint.name, origin.p, origin.M * axis, kdl.Joint.RotAxis)
    if joint.type == 'prismatic':
        return kdl.Joint(joint.name, origin.p, origin.M * axis, kdl.Joint.TransAxis)
    raise ValueError(f'joint {joint.name}: type {joint.type} is not supported')


def tree_from_urdf(urdf_xml: str) -> kdl.Tree:
    """KDL tree of a URDF document (str); frames as kdl_parser builds them."""
    robot = urdf_parser.URDF.from_xml_string(urdf_xml)
    tree = kdl.Tree(robot.get_root())

    def add_children(parent: str) -> None:
        for joint_name, child in robot.child_map.get(parent, []):
            joint = robot.joint_map[joint_name]
            segment = kdl.Segment(child, _joint(joint), _frame(joint.origin))
            if not tree.addSegment(segment, parent):
                raise ValueError(f'KDL refused segment {child} below {parent}')
            add_children(child)

    add_children(robot.get_root())
    return tree


def chain_from_urdf(urdf_xml: str, base: str, tip: str) -> kdl.Chain:
    return tree_from_urdf(urdf_xml).getChain(base, tip)


def fk_kdl(chain: kdl.Chain, q: Array) -> Array:
    """base2tip (4, 4) of one joint configuration (n_joints,) with KDL's recursive solver."""
    solver = kdl.ChainFkSolverPos_recursive(chain)
    joints = kdl.JntArray(chain.getNrOfJoints())
    for i, v in enumerate(q):
        joints[i] = float(v)
    frame = kdl.Frame()
    if solver.JntToCart(joints, frame) < 0:
        raise RuntimeError('KDL forward kinematics failed')
    T = np.eye(4)
    for i in range(3):
        for j in range(3):
            T[i, j] = frame.M[i, j]
        T[i, 3] = frame.p[i]
    return T
