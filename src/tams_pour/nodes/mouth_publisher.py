"""The bottle mouth on ``/bottle/pose``, from the motion-capture rigid body (thesis 5.1).

Subscribes the rigid body's pose as the common ROS 1 mocap drivers publish it,
``geometry_msgs/PoseStamped`` (mocap_optitrack ``/<body>/pose``, vrpn_client_ros
``/vrpn_client_node/<body>/pose``), or reads it from tf (``~body_frame`` set); applies the
measured body->mouth offset (``~offset``, the YAML ``calibrate mouth`` writes) and publishes
the mouth in ``~world_frame`` on ``~output`` with the body pose's stamp, one message per input
message: the recording contract's ``/bottle/pose`` (docs/recording_format.md).

A lost body is reported, never interpolated: a driver's NaN pose is not published, and
``~status`` (``std_msgs/String``, 2 Hz and at every change) says ``tracked, 240 Hz`` or
``LOST: <reason>`` (no pose for longer than ``~timeout``, the driver sends NaN); a loss is
also logged once as a warning. The loss is seen by a watchdog on the node's own clock (every
quarter of ``~timeout``, at most 50 ms), so a gap of any length past the timeout is reported,
and the return says how long the gap was by the poses' stamps (``tracked, 240 Hz (back
after a gap of 0.31 s)``); the rate is the stamps' too.

Parameters (private): input (``/mocap/bottle/pose``), body_frame ('' = use input; else the
tf frame of the body, polled at ``~tf_rate`` Hz), tf_rate (240), offset (YAML path; required),
world_frame (``world``: the input's frame must be it, or tf must know the way), output
(``/bottle/pose``), status (``/bottle/tracking``), timeout (s, 0.1).
"""
from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from ..errors import ConfigError
from ..geometry.transforms import transform_from_pq
from ..lab.mouth_tracking import TrackingMonitor, load_mouth_offset
from ..ros.conversions import pose_from_transform, transform_from_transform_msg
from ..ros.params import param


class MouthPublisher:
    def __init__(self) -> None:
        offset_path = param('offset', '')
        if not offset_path:
            raise ConfigError('~offset: the body->mouth offset YAML is not set (rosrun '
                              'tams_pour calibrate mouth writes it)')
        self.body2mouth = load_mouth_offset(offset_path)
        self.world_frame = param('world_frame', 'world')
        self.monitor = TrackingMonitor(param('timeout', 0.1))
        self._lock = threading.RLock()       # the callbacks' and the watchdog's threads
        self.pub = rospy.Publisher(param('output', '/bottle/pose'), PoseStamped, queue_size=50)
        self.status_pub = rospy.Publisher(param('status', '/bottle/tracking'), String,
                                          queue_size=5, latch=True)
        self._said = ''
        self._frame_warned = ''
        self.body_frame = param('body_frame', '')
        self.buffer = None
        if self.body_frame:
            self.buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self.buffer)
            self._last_stamp = rospy.Time(0)
            rospy.Timer(rospy.Duration(1.0 / param('tf_rate', 240.0)), self._poll_tf)
            source = f'tf frame {self.body_frame}'
        else:
            topic = param('input', '/mocap/bottle/pose')
            rospy.Subscriber(topic, PoseStamped, self._on_pose, queue_size=50)
            source = topic
        rospy.Timer(rospy.Duration(0.5), lambda _: self._report(force=True))
        watch = min(self.monitor.timeout / 4, 0.05)
        rospy.Timer(rospy.Duration(watch), lambda _: self._report())
        rospy.loginfo('mouth_publisher: %s -> mouth -> %s in %s', source, self.pub.resolved_name,
                      self.world_frame)

    def _on_pose(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id.lstrip('/')
        if frame and frame != self.world_frame:
            if frame != self._frame_warned:
                self._frame_warned = frame
                rospy.logerr('mouth_publisher: the body pose is in frame %r, not %r: not '
                             'published (set ~world_frame, or the driver\'s frame)', frame,
                             self.world_frame)
            return
        p, q = msg.pose.position, msg.pose.orientation
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
        if not np.all(np.isfinite(values)) or not np.linalg.norm(values[3:]) > 0.5:
            with self._lock:
                self.monitor.pose(rospy.get_time(), np.full((4, 4), np.nan))
            self._report()
            return
        self._publish(msg.header.stamp, transform_from_pq(values[:3], values[3:]))

    def _poll_tf(self, _event) -> None:
        assert self.buffer is not None, 'polled tf without a tf buffer'
        try:
            t = self.buffer.lookup_transform(self.world_frame, self.body_frame, rospy.Time(0))
        except tf2_ros.TransformException:
            self._report()
            return
        if t.header.stamp <= self._last_stamp:
            self._report()
            return                            # no new pose: the age shows in the status
        self._last_stamp = t.header.stamp
        self._publish(t.header.stamp, transform_from_transform_msg(t.transform))

    def _publish(self, stamp, world2body) -> None:
        with self._lock:
            usable = self.monitor.pose(rospy.get_time(), world2body, stamp.to_sec())
        if not usable:
            self._report()
            return
        out = PoseStamped(pose=pose_from_transform(world2body @ self.body2mouth))
        out.header.stamp, out.header.frame_id = stamp, self.world_frame
        self.pub.publish(out)
        self._report()

    def _report(self, force: bool = False) -> None:
        with self._lock:
            self._report_locked(force)

    def _report_locked(self, force: bool) -> None:
        state = self.monitor.state(rospy.get_time())
        line = state.line()
        changed = (state.tracked != self._said.startswith('tracked') or not self._said
                   or ('gap' in line) != ('gap' in self._said))
        if changed and not state.tracked and self._said:
            rospy.logwarn('mouth_publisher: tracking %s', state.line())
        if changed or force:
            self._said = line
            self.status_pub.publish(String(data=line))


def main() -> None:
    rospy.init_node('mouth_publisher')
    try:
        MouthPublisher()
    except (ConfigError, ValueError) as err:
        rospy.logfatal('mouth_publisher: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
