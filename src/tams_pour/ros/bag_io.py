"""Recordings and extracted motions in rosbag files (format: docs/recording_format.md).

Reading parses the serialized pose and weight messages directly (``raw=True``) instead of
building a Python message object per sample: a recording has ~240 poses per second.
Writing goes to a temporary file that is renamed when complete, so no half bag is left behind.
"""
from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Sequence

import numpy as np
import rosbag
import rospy
import yaml
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Float32, Float64
from tf2_msgs.msg import TFMessage

from ..errors import ExtractionError
from ..files import atomic_path
from ..geometry.transforms import Array, invert_transform
from ..lab.calibration import read_transform_yaml
from ..motion.recording import Recording
from .conversions import stamped_transform, transform_from_transform_msg

__all__ = ['BagError', 'write_recording', 'read_recording', 'read_glass_calibration',
           'glass_calibration',
           'write_messages', 'read_messages']

_POSE_MD5 = PoseStamped._md5sum
_WEIGHT_TYPES = {Float64._md5sum: ('<d', 8), Float32._md5sum: ('<f', 4)}


class BagError(ExtractionError):
    """A bag that cannot be used, with the path and the reason in the message."""


def _open(path: str) -> rosbag.Bag:
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file')
    try:
        return rosbag.Bag(path, 'r')
    except rosbag.ROSBagUnindexedException as err:
        raise BagError(f'{path}: the bag is not indexed (truncated or not closed while '
                       f'recording?); "rosbag reindex" may repair it') from err
    except (rosbag.ROSBagException, rosbag.ROSBagFormatException, OSError, ValueError,
            struct.error) as err:
        raise BagError(f'{path}: not a readable bag ({err})') from err


def write_recording(path: str, rec: Recording, pose_topic: str = '/bottle/pose',
                    weight_topic: str = '/scale/weight') -> None:
    """Write a recording as a bag: poses, weights (Float64, kg) and the static transforms."""
    world, table, glass = rec.frames
    with atomic_path(path) as tmp:
        with rosbag.Bag(tmp, 'w') as bag:
            t0 = rospy.Time.from_sec(float(min(rec.pose_time[0], rec.weight_time[0])))
            static = TFMessage()
            if rec.world2table is not None:
                static.transforms.append(stamped_transform(world, table, rec.world2table, t0))
                table2glass = invert_transform(rec.world2table) @ rec.world2glass
                static.transforms.append(stamped_transform(table, glass, table2glass, t0))
            else:
                static.transforms.append(stamped_transform(world, glass, rec.world2glass, t0))
            bag.write('/tf_static', static, t0)
            events = sorted([(t, 0, i) for i, t in enumerate(rec.pose_time)]
                            + [(t, 1, i) for i, t in enumerate(rec.weight_time)])
            msg = PoseStamped()
            msg.header.frame_id = world
            weight = Float64()
            for t, kind, i in events:
                stamp = rospy.Time.from_sec(float(t))
                if kind == 0:
                    p = rec.pose[i]
                    msg.header.seq = i
                    msg.header.stamp = stamp
                    pose = msg.pose
                    pose.position.x, pose.position.y, pose.position.z = p[:3]
                    pose.orientation.x, pose.orientation.y, pose.orientation.z, \
                        pose.orientation.w = p[3:]
                    bag.write(pose_topic, msg, stamp)
                else:
                    weight.data = float(rec.weight[i])
                    bag.write(weight_topic, weight, stamp)


def read_glass_calibration(path: str) -> Array:
    """world2glass (4, 4) from a YAML calibration file (docs/recording_format.md)."""
    return glass_calibration(path)[2]


def glass_calibration(path: str) -> tuple[str, str, Array]:
    """(frame_id, child_frame_id, parent2glass (4, 4)) of a glass calibration file (the
    frames world and glass when absent); raises BagError naming the file and the reason."""
    try:
        calibration = read_transform_yaml(path, 'world', 'glass')
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as err:
        raise BagError(f'{path}: not a glass calibration (needs translation [x, y, z] and '
                       f'rotation [x, y, z, w]): {err}') from err
    if not np.all(np.isfinite(calibration[2])):
        raise BagError(f'{path}: the calibration contains NaN')
    return calibration


def _static_transforms(bag: rosbag.Bag) -> dict[tuple[str, str], Array]:
    found = {}
    for topic in ('/tf_static', '/tf'):
        for _, msg, _ in bag.read_messages(topics=[topic]):
            for t in msg.transforms:
                found[(t.header.frame_id.lstrip('/'), t.child_frame_id.lstrip('/'))] = \
                    transform_from_transform_msg(t.transform)
        if found:
            break
    return found


def _chain(transforms: dict, parent: str, child: str) -> Array | None:
    """parent2child through the transforms, searched breadth first (either direction)."""
    edges: dict[str, list[tuple[str, Array]]] = {}
    for (a, b), T in transforms.items():
        edges.setdefault(a, []).append((b, T))
        edges.setdefault(b, []).append((a, invert_transform(T)))
    frontier = [(parent, np.eye(4))]
    seen = {parent}
    while frontier:
        frame, T = frontier.pop(0)
        if frame == child:
            return T
        for nxt, step in edges.get(frame, []):
            if nxt not in seen:
                seen.add(nxt)
                frontier.append((nxt, T @ step))
    return None


def read_recording(path: str, pose_topic: str = '/bottle/pose',
                   weight_topic: str = '/scale/weight', weight_unit: str = 'kg',
                   glass_calibration: str | None = None, world_frame: str = 'world',
                   table_frame: str = 'table_top', glass_frame: str = 'glass',
                   allow_nan: bool = False) -> Recording:
    """Read a recording; raises :class:`BagError` naming the bag and what is wrong."""
    if weight_unit not in ('kg', 'g'):
        raise BagError(f'weight unit must be kg or g, got {weight_unit!r}')
    bag = _open(path)
    try:
        info = bag.get_type_and_topic_info().topics
        for topic in (pose_topic, weight_topic):
            if topic not in info or info[topic].message_count == 0:
                raise BagError(f'{path}: no messages on {topic} (topics: '
                               f'{", ".join(sorted(info)) or "none"})')
        if info[pose_topic].msg_type != 'geometry_msgs/PoseStamped':
            raise BagError(f'{path}: {pose_topic} carries {info[pose_topic].msg_type}, '
                           f'expected geometry_msgs/PoseStamped')
        if info[weight_topic].msg_type not in ('std_msgs/Float64', 'std_msgs/Float32'):
            raise BagError(f'{path}: {weight_topic} carries {info[weight_topic].msg_type}, '
                           f'expected std_msgs/Float64 or Float32')
        n = info[pose_topic].message_count
        stamps = np.empty(n)
        poses = np.empty((n, 7))
        k = 0
        for _, raw, _ in bag.read_messages(topics=[pose_topic], raw=True):
            data = raw[1]
            secs, nsecs, length = struct.unpack_from('<3I', data, 4)
            stamps[k] = secs + 1e-9 * nsecs
            poses[k] = np.frombuffer(data, '<f8', 7, 16 + length)
            k += 1
        m = info[weight_topic].message_count
        weight_time = np.empty(m)
        weight = np.empty(m)
        k = 0
        for _, raw, t in bag.read_messages(topics=[weight_topic], raw=True):
            fmt, _ = _WEIGHT_TYPES[raw[2]]
            weight[k] = struct.unpack_from(fmt, raw[1], 0)[0]
            weight_time[k] = t.to_sec()
            k += 1
        world2glass: Array | None
        world2table: Array | None
        if glass_calibration:
            world2glass = read_glass_calibration(glass_calibration)
            world2table = None
        else:
            transforms = _static_transforms(bag)
            world2glass = _chain(transforms, world_frame, glass_frame)
            world2table = _chain(transforms, world_frame, table_frame)
            if world2glass is None:
                raise BagError(f'{path}: no transform {world_frame} -> {glass_frame} on '
                               f'/tf_static (give --glass-calibration instead)')
    except (rosbag.ROSBagException, struct.error, ValueError) as err:
        if isinstance(err, BagError):
            raise
        raise BagError(f'{path}: cannot read ({err})') from err
    finally:
        bag.close()
    bad = ~np.all(np.isfinite(poses), axis=1)
    if np.any(bad):
        if not allow_nan:
            first = float(stamps[np.argmax(bad)])
            raise BagError(f'{path}: {int(bad.sum())} of {n} poses on {pose_topic} contain NaN '
                           f'(first at t = {first:.3f} s); allow dropping them to go on')
        stamps, poses = stamps[~bad], poses[~bad]
    norms = np.linalg.norm(poses[:, 3:], axis=1)
    if np.any(np.abs(norms - 1) > 1e-3):
        raise BagError(f'{path}: {int(np.sum(np.abs(norms - 1) > 1e-3))} poses have no unit '
                       f'quaternion')
    poses[:, 3:] /= norms[:, None]
    order = np.argsort(stamps, kind='stable')
    if weight_unit == 'g':
        weight = weight / 1000.0
    if not np.all(np.isfinite(weight)):
        raise BagError(f'{path}: weights on {weight_topic} contain NaN')
    return Recording(stamps[order], poses[order], weight_time, weight, world2glass,
                     world2table, (world_frame, table_frame, glass_frame))


def write_messages(path: str, topic: str, messages: Iterable, stamps: Sequence[rospy.Time]) -> None:
    """Write messages to a new bag atomically."""
    with atomic_path(path) as tmp:
        with rosbag.Bag(tmp, 'w') as bag:
            for msg, stamp in zip(messages, stamps):
                bag.write(topic, msg, stamp)


def read_messages(path: str, topic: str | None = None) -> list:
    """All messages (of ``topic``, or of every topic) of a bag."""
    bag = _open(path)
    try:
        return [msg for _, msg, _ in bag.read_messages(topics=[topic] if topic else None)]
    except rosbag.ROSBagException as err:
        raise BagError(f'{path}: cannot read ({err})') from err
    finally:
        bag.close()
