"""Motion (core) <-> tams_pour/Trajectory, PoseStampedArray and Pose lists."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rospy
from geometry_msgs.msg import Pose, PoseStamped

from tams_pour.msg import PoseStampedArray, Trajectory

from ..motion.motion import Motion, MotionMeta
from ..motion.recording import CONFIGURATIONS, Failure, configuration_from_flags
from .bag_io import BagError, read_messages

__all__ = ['trajectory_from_motion', 'motion_from_trajectory', 'poses_from_motion',
           'motion_from_poses', 'pose_array_from_motion', 'load_motions']


def pose_array_from_motion(motion: Motion) -> PoseStampedArray:
    """Stamped poses with times from the motion start (rospy.Time of those seconds)."""
    array = PoseStampedArray()
    array.header.frame_id = motion.frame
    for t, p, q in zip(motion.time, motion.position, motion.quaternion):
        ps = PoseStamped()
        ps.header.frame_id = motion.frame
        ps.header.stamp = rospy.Time.from_sec(float(t))
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
        ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, \
            ps.pose.orientation.w = q
        array.data.append(ps)
    return array


def trajectory_from_motion(motion: Motion) -> Trajectory:
    m = motion.meta
    cfg = CONFIGURATIONS.get(m.configuration)
    msg = Trajectory()
    msg.stampedPoses = pose_array_from_motion(motion)
    msg.bottleSpout = bool(cfg and cfg.spout)
    msg.high = bool(cfg and cfg.high)
    msg.slow = bool(cfg and cfg.slow)
    msg.person = True                      # recorded from a person (not a robot replay)
    msg.valid = bool(m.valid)
    msg.initialAmount = int(round(m.initial_mass * 1000))
    msg.pouredAmount = int(round(m.poured_mass * 1000))
    msg.id = m.id
    msg.configuration = m.configuration
    msg.failure = str(m.failure) if m.failure else ''       # Failure's str is its value
    msg.sourceBag = m.source_bag
    msg.bagIndex = m.bag_index
    msg.startTime = rospy.Time.from_sec(m.start_time)
    msg.endTime = rospy.Time.from_sec(m.end_time)
    msg.initialMass = m.initial_mass
    msg.pouredMass = m.poured_mass
    msg.xLimit = m.x_limit
    return msg


def motion_from_trajectory(msg: Trajectory, index: int = -1) -> Motion:
    """The motion of a Trajectory message, of this package's definition or of the thesis'
    listing 2.7 (eight fields: rosbag reads a bag with the definition it was written with).
    For the latter the id is ``index`` (its place in the bag), the configuration comes from the
    flags where they name one (table 5.1), amounts from the whole grams, times from the first
    pose's stamp."""
    if not hasattr(msg, 'configuration'):
        return _motion_from_thesis_trajectory(msg, index)
    data = msg.stampedPoses.data
    if not data:
        raise ValueError(f'trajectory {msg.id}: no poses')
    t, pos, quat = _pose_arrays(data)
    meta = MotionMeta(id=msg.id, configuration=msg.configuration,
                      initial_mass=msg.initialMass or msg.initialAmount / 1000.0,
                      poured_mass=msg.pouredMass or msg.pouredAmount / 1000.0, valid=msg.valid,
                      failure=Failure(msg.failure) if msg.failure else None,
                      source_bag=msg.sourceBag,
                      bag_index=msg.bagIndex, start_time=msg.startTime.to_sec(),
                      end_time=msg.endTime.to_sec(), spout=msg.bottleSpout, high=msg.high,
                      slow=msg.slow, x_limit=getattr(msg, 'xLimit', 0.0))  # older bags: none
    return Motion.from_arrays(t, pos, quat, msg.stampedPoses.header.frame_id or 'glass', meta)


def _pose_arrays(data) -> tuple:
    t = np.array([p.header.stamp.to_sec() for p in data])
    pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in data])
    quat = np.array([[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                      p.pose.orientation.w] for p in data])
    return t, pos, quat


def _motion_from_thesis_trajectory(msg, index: int) -> Motion:
    data = msg.stampedPoses.data
    if not data:
        raise ValueError(f'trajectory {index} (thesis format): no poses')
    t, pos, quat = _pose_arrays(data)
    meta = MotionMeta(id=index, configuration=configuration_from_flags(
                          msg.bottleSpout, msg.high, msg.slow),
                      initial_mass=msg.initialAmount / 1000.0,
                      poured_mass=msg.pouredAmount / 1000.0, valid=msg.valid,
                      failure=None if msg.valid else Failure.UNKNOWN, start_time=float(t[0]),
                      end_time=float(t[-1]), spout=msg.bottleSpout, high=msg.high,
                      slow=msg.slow)
    return Motion.from_arrays(t - t[0], pos, quat, msg.stampedPoses.header.frame_id or 'glass',
                              meta)


def poses_from_motion(motion: Motion) -> list[Pose]:
    return [ps.pose for ps in pose_array_from_motion(motion).data]


def motion_from_poses(poses: Sequence[Pose], times=None, frame: str = 'glass') -> Motion:
    """A motion from bare poses; times default to 0, 1, 2 ... (sample index)."""
    if not poses:
        raise ValueError('no poses given')
    pos = np.array([[p.position.x, p.position.y, p.position.z] for p in poses])
    quat = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
                     for p in poses])
    if not np.all(np.isfinite(pos)) or not np.all(np.isfinite(quat)):
        raise ValueError('poses contain NaN or infinite values')
    norms = np.linalg.norm(quat, axis=1)
    if np.any(norms < 1e-9):
        raise ValueError('a pose has a zero quaternion')
    t = np.arange(len(poses), dtype=float) if times is None else np.asarray(times, dtype=float)
    return Motion.from_arrays(t, pos, quat, frame)


def load_motions(path: str, report=None) -> list:
    """The motions of a Trajectory bag; a message that is not a valid motion (NaN, no poses)
    is reported and left out, the rest load."""
    motions, skipped = [], []
    for k, msg in enumerate(read_messages(path, '/trajectories')):
        try:
            motions.append(motion_from_trajectory(msg, k))
        except ValueError as err:
            skipped.append(f'message {k} (id {getattr(msg, "id", k)}): {err}')
    if skipped and report:
        report(f'{path}: {len(skipped)} motions left out: {"; ".join(skipped[:5])}')
    if not motions:
        raise BagError(f'{path}: no usable tams_pour/Trajectory messages on /trajectories')
    return motions
