"""The UR5: forward and inverse kinematics, collision checking, joint trajectories."""

from .collision import CollisionModel
from .ik import IKSolutions
from .kinematics import UR5Kinematics
from .trajectory import JointTrajectory, LimitViolation, Spline, check_limits

__all__ = ['UR5Kinematics', 'IKSolutions', 'CollisionModel', 'JointTrajectory', 'Spline',
           'LimitViolation', 'check_limits']
