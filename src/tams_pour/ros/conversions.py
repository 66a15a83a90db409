"""Messages <-> numpy arrays (poses, transforms, joint trajectories, joint states)."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, Quaternion, Transform, TransformStamped
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from trajectory_msgs.msg import JointTrajectoryPoint

from ..arm.trajectory import JointTrajectory
from ..geometry.transforms import Array, pq_from_transform, transform_from_pq

__all__ = ['transform_from_pose', 'pose_from_transform', 'transform_from_transform_msg',
           'transform_msg_from_transform', 'stamped_transform', 'joint_trajectory_from_msg',
           'msg_from_joint_trajectory', 'point_array']


def transform_from_pose(pose: Pose, name: str = 'pose') -> Array:
    """parent2pose (4, 4) of a geometry_msgs/Pose; raises ValueError on NaN or a zero quaternion."""
    p = [pose.position.x, pose.position.y, pose.position.z]
    q = [pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]
    if not np.all(np.isfinite(p + q)):
        raise ValueError(f'{name}: contains NaN or infinite values')
    if np.linalg.norm(q) < 1e-9:
        raise ValueError(f'{name}: orientation quaternion is zero')
    return transform_from_pq(p, q)


def pose_from_transform(A2B: Array) -> Pose:
    p, q = pq_from_transform(A2B)
    return Pose(Point(*p), Quaternion(*q))


def transform_from_transform_msg(t: Transform) -> Array:
    return transform_from_pq([t.translation.x, t.translation.y, t.translation.z],
                             [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])


def transform_msg_from_transform(A2B: Array) -> Transform:
    p, q = pq_from_transform(A2B)
    t = Transform()
    t.translation.x, t.translation.y, t.translation.z = p
    t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = q
    return t


def stamped_transform(parent: str, child: str, A2B: Array,
                      stamp: rospy.Time | None = None) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id = parent
    msg.header.stamp = stamp if stamp is not None else rospy.Time.now()
    msg.child_frame_id = child
    msg.transform = transform_msg_from_transform(A2B)
    return msg


def point_array(points: Sequence[JointTrajectoryPoint], field: str, n_joints: int,
                required: bool) -> Array | None:
    """Stack one field of the points into (n, n_joints); None when every point leaves it empty."""
    rows = [list(getattr(p, field)) for p in points]
    if not required and all(len(r) == 0 for r in rows):
        return None
    for k, r in enumerate(rows):
        if len(r) != n_joints:
            raise ValueError(f'point {k}: {field} has {len(r)} values for {n_joints} joints')
    return np.array(rows, dtype=float).reshape(len(rows), n_joints)


def joint_trajectory_from_msg(msg: JointTrajectoryMsg) -> tuple[list[str], JointTrajectory]:
    """Joint names and the core trajectory (columns in the message's joint order)."""
    names = list(msg.joint_names)
    if not msg.points:
        raise ValueError('the trajectory has no points')
    n = len(names)
    time = np.array([p.time_from_start.to_sec() for p in msg.points])
    q = point_array(msg.points, 'positions', n, True)
    qd = point_array(msg.points, 'velocities', n, False)
    qdd = point_array(msg.points, 'accelerations', n, False)
    if n != 6:
        raise ValueError(f'expected 6 joint names, got {n}: {names}')
    return names, JointTrajectory(time, q, qd, qdd)  # type: ignore[arg-type]


def msg_from_joint_trajectory(names: Sequence[str], traj: JointTrajectory,
                              stamp: rospy.Time | None = None) -> JointTrajectoryMsg:
    msg = JointTrajectoryMsg()
    msg.header.stamp = stamp if stamp is not None else rospy.Time(0)
    msg.joint_names = list(names)
    for k, t in enumerate(traj.time):
        point = JointTrajectoryPoint()
        point.positions = traj.q[k].tolist()
        if traj.qd is not None:
            point.velocities = traj.qd[k].tolist()
        if traj.qdd is not None:
            point.accelerations = traj.qdd[k].tolist()
        point.time_from_start = rospy.Duration.from_sec(float(t))
        msg.points.append(point)
    return msg
