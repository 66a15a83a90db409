"""Rigid transforms, the robot model tree and URDF: what every other part stands on."""

from .robot_model import Joint, Link, Tree
from .transforms import (
           Array,
           invert_transform,
           matrix_from_quaternion,
           pq_from_transform,
           quaternion_from_matrix,
           rotation_z,
           transform_from,
           transform_from_pq,
)
from .urdf import urdf_from_tree

__all__ = ['Array', 'transform_from', 'transform_from_pq', 'pq_from_transform', 'invert_transform',
           'matrix_from_quaternion', 'quaternion_from_matrix', 'rotation_z', 'Tree', 'Link',
           'Joint', 'urdf_from_tree']
