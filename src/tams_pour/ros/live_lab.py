"""Plays a session of the simulated lab live (:mod:`tams_pour.sim.live_lab`): the rigid
body as a mocap driver publishes it, the scale as bytes on a pseudo-terminal.

Each body pose goes out as ``geometry_msgs/PoseStamped`` in the world frame at its time
(stamped with it, as a driver stamps the capture), each scale reading as a line of the
chosen preset on the terminal behind ``pty_link`` (:class:`~tams_pour.sim.pty_scale.PtyScale`).
"""
from __future__ import annotations

import time
from collections.abc import Callable

import rospy
from geometry_msgs.msg import PoseStamped

from ..lab.scale_protocol import format_line
from ..sim.live_lab import LiveSession
from ..sim.pty_scale import PtyScale
from .conversions import pose_from_transform

__all__ = ['LivePlayer']


class LivePlayer:
    def __init__(self, body_topic: str, world_frame: str, pty_link: str,
                 preset: str = 'and') -> None:
        self.pub = rospy.Publisher(body_topic, PoseStamped, queue_size=100)
        self.world_frame = world_frame
        self.scale = PtyScale(pty_link)
        self.preset = preset
        format_line(preset, 0.0)                    # an unknown preset fails here, not later

    def play(self, session: LiveSession, progress: Callable[[str], None] | None = None,
             start_delay: float = 0.5) -> float:
        """Play ``session`` in real time; returns the ROS time (s) of its time 0."""
        t0 = rospy.get_time() + start_delay
        poses, readings = 0, 0
        n_poses, n_readings = len(session.pose_time), len(session.weight_time)
        said = time.monotonic()
        message = PoseStamped()
        message.header.frame_id = self.world_frame
        while (poses < n_poses or readings < n_readings) and not rospy.is_shutdown():
            now = rospy.get_time() - t0
            while poses < n_poses and session.pose_time[poses] <= now:
                message.pose = pose_from_transform(session.world2body[poses])
                message.header.stamp = rospy.Time.from_sec(t0 + session.pose_time[poses])
                self.pub.publish(message)
                poses += 1
            while readings < n_readings and session.weight_time[readings] <= now:
                self.scale.send(format_line(self.preset, float(session.weight[readings]),
                                            bool(session.stable[readings])))
                readings += 1
            self.scale.read_commands()              # a polling driver's commands: unused
            if progress and time.monotonic() - said > 5.0:
                said = time.monotonic()
                progress(f'{now:.0f} of {session.duration:.0f} s played')
            time.sleep(0.002)
        return t0

    def close(self) -> None:
        self.scale.close()
