"""What the rostest suites record: every /joint_states message of the arm (stamps, positions,
velocities), and every message of a topic with its arrival."""
import threading
import time

import numpy as np
import rospy
from sensor_msgs.msg import JointState


class JointStates:
    def __init__(self, names):
        self.names = list(names)
        self.rows = []
        self.lock = threading.Lock()
        rospy.Subscriber('/joint_states', JointState, self.on_msg, queue_size=2000)

    def on_msg(self, msg):
        if msg.name[:1] != self.names[:1]:
            return
        with self.lock:
            self.rows.append((msg.header.stamp.to_sec(), np.array(msg.position),
                              np.array(msg.velocity)))

    def latest(self):
        with self.lock:
            return self.rows[-1][1]

    def between(self, t0, t1=float('inf')):
        """(stamps (k,), positions, velocities (k, 6)) with t0 <= stamp <= t1."""
        with self.lock:
            rows = [r for r in self.rows if t0 <= r[0] <= t1]
        return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]))


class Messages:
    """Every message of a topic with its arrival (ROS time, s), for the rostest suites."""

    def __init__(self, topic, kind, queue_size=500):
        self.rows, self.lock = [], threading.Lock()
        rospy.Subscriber(topic, kind, self.add, queue_size=queue_size)

    def add(self, msg):
        with self.lock:
            self.rows.append((rospy.get_time(), msg))

    def last(self):
        with self.lock:
            return self.rows[-1][1]

    def since(self, t):
        with self.lock:
            return [m for s, m in self.rows if s >= t]

    def wait(self, test, timeout, since=0.0):
        """The messages since ``since`` that pass ``test``, waiting up to ``timeout`` s for
        one ([] if none came)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = [m for m in self.since(since) if test(m)]
            if found:
                return found
            time.sleep(0.02)
        return []
