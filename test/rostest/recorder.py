"""What the rostest suites record: every /joint_states message of the arm (stamps, positions,
velocities), and every message of a topic with its arrival.

Both are kept in time order and searched by bisection: a suite polls them every few
milliseconds for minutes, and a scan of every row so far would take the test process's
interpreter from the relays and callbacks it also runs (late goals, joint states recorded
late)."""
import bisect
import threading
import time

import numpy as np
import rospy
from sensor_msgs.msg import JointState


class JointStates:
    def __init__(self, names):
        self.names = list(names)
        self.rows = []
        self._stamps = []
        self.lock = threading.Lock()
        rospy.Subscriber('/joint_states', JointState, self.on_msg, queue_size=2000)

    def on_msg(self, msg):
        if msg.name[:1] != self.names[:1]:
            return
        stamp = msg.header.stamp.to_sec()
        row = (stamp, np.array(msg.position), np.array(msg.velocity))
        with self.lock:
            k = len(self._stamps)
            if k and stamp < self._stamps[-1]:          # out of order (a restarted driver)
                k = bisect.bisect_right(self._stamps, stamp)
            self._stamps.insert(k, stamp)
            self.rows.insert(k, row)

    def latest(self):
        with self.lock:
            return self.rows[-1][1]

    def wait_past(self, t, timeout=20.0):
        """Wait for a state stamped after ``t`` (ROS time, s): what the arm did up to ``t``
        is then all recorded, however late the host delivers it."""
        deadline = time.monotonic() + timeout
        while True:
            with self.lock:
                if self._stamps and self._stamps[-1] > t:
                    return
            assert time.monotonic() < deadline, f'no joint state stamped after {t:.3f} s'
            time.sleep(0.01)

    def between(self, t0, t1=float('inf')):
        """(stamps (k,), positions, velocities (k, 6)) with t0 <= stamp <= t1."""
        with self.lock:
            rows = self.rows[bisect.bisect_left(self._stamps, t0):
                             bisect.bisect_right(self._stamps, t1)]
        return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]))


class Messages:
    """Every message of a topic with its arrival (ROS time, s), for the rostest suites."""

    def __init__(self, topic, kind, queue_size=500):
        self.rows, self._times, self.lock = [], [], threading.Lock()
        self.subscriber = rospy.Subscriber(topic, kind, self.add, queue_size=queue_size)

    def connected(self) -> bool:
        """Some publisher of the topic is connected (what it publishes now arrives)."""
        return self.subscriber.get_num_connections() > 0

    def add(self, msg):
        with self.lock:
            now = rospy.get_time()
            self._times.append(max(now, self._times[-1]) if self._times else now)
            self.rows.append((self._times[-1], msg))

    def last(self):
        with self.lock:
            return self.rows[-1][1]

    def since(self, t):
        with self.lock:
            return [m for _, m in self.rows[bisect.bisect_left(self._times, t):]]

    def arrived(self, t0, t1):
        """The messages that arrived within (t0, t1) s."""
        with self.lock:
            return [m for _, m in self.rows[bisect.bisect_right(self._times, t0):
                                            bisect.bisect_left(self._times, t1)]]

    def wait(self, test, timeout, since=0.0):
        """The messages since ``since`` that pass ``test``, waiting up to ``timeout`` s for
        one ([] if none came)."""
        deadline = time.monotonic() + timeout
        seen = 0                                 # messages already tested
        while time.monotonic() < deadline:
            rows = self.since(since)
            found = [m for m in rows[seen:] if test(m)]
            if found:
                return found
            seen = len(rows)
            time.sleep(0.02)
        return []
