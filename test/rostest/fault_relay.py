#!/usr/bin/env python3
"""A relay between the simulated cell and the trajectory server that fails on command, for
test/rostest/test_fail_safe.py.

It runs in a process of its own: in the busy test process the relay held the joint states
and the wrist's readings 0.15-0.18 s at times, past the server's deadlines on them, and the
server rightly ended pours for a fault nobody had injected. It passes on, under ``/relay``:

- the glass scale (``scale``: pass | frozen | scaled by ``factor`` about the emptied glass |
  silent);
- with ``--sensors``, the wrist sensor and the joint states (``wrist``, ``joints``: pass |
  silent);
- the arm's action: goals and cancels to the arm delayed by ``delay`` s, its answers at once.

A change comes as JSON on ``/relay/set`` (``{"seq": 3, "scale": "frozen"}``; ``"reset":
true`` back to passing everything); the whole state, with the ``seq`` and the ROS time it
took effect (``applied``, s), goes out latched on ``/relay/state``, so that the test knows
when its fault began.
"""
import argparse
import heapq
import itertools
import json
import threading
import time

import rospy
from actionlib_msgs.msg import GoalID, GoalStatusArray
from control_msgs.msg import (
    FollowJointTrajectoryActionFeedback,
    FollowJointTrajectoryActionGoal,
    FollowJointTrajectoryActionResult,
)
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

ARM = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'
WRIST = '/robotiq_ft_wrench'
RELAY = '/relay'
PASSING = {'scale': 'pass', 'wrist': 'pass', 'joints': 'pass', 'delay': 0.0, 'factor': 0.5}
MODES = {'scale': ('pass', 'frozen', 'scaled', 'silent'), 'wrist': ('pass', 'silent'),
         'joints': ('pass', 'silent')}


class Relay:
    """The relay (module docstring); ``sensors``: relay the wrist and the joint states too."""

    def __init__(self, sensors: bool) -> None:
        self.state = dict(PASSING)
        self._frozen = self._tare = None
        self._queue, self._cv = [], threading.Condition()
        self._order = itertools.count()
        self.state_pub = rospy.Publisher(RELAY + '/state', String, queue_size=1, latch=True)
        self.scale_pub = rospy.Publisher(RELAY + '/glass_scale/weight', Float64, queue_size=20)
        rospy.Subscriber('/glass_scale/weight', Float64, self._on_scale, queue_size=20)
        for topic, kind, mode in ((WRIST, WrenchStamped, 'wrist'),
                                  ('/joint_states', JointState, 'joints'))[:2 if sensors else 0]:
            pub = rospy.Publisher(RELAY + topic, kind, queue_size=50)
            rospy.Subscriber(topic, kind, self._pass, (pub, mode), queue_size=50)
        for name, kind, delayed in (('goal', FollowJointTrajectoryActionGoal, True),
                                    ('cancel', GoalID, True),
                                    ('status', GoalStatusArray, False),
                                    ('feedback', FollowJointTrajectoryActionFeedback, False),
                                    ('result', FollowJointTrajectoryActionResult, False)):
            source, target = ((RELAY + ARM, ARM) if delayed else (ARM, RELAY + ARM))
            pub = rospy.Publisher(f'{target}/{name}', kind, queue_size=50)
            rospy.Subscriber(f'{source}/{name}', kind, self._forward, (pub, delayed),
                             queue_size=50)
        threading.Thread(target=self._sender, daemon=True).start()
        rospy.Subscriber(RELAY + '/set', String, self._on_set, queue_size=10)
        self._announce(0)

    def _on_set(self, msg: String) -> None:
        change = json.loads(msg.data)
        seq = change.pop('seq', 0)
        if change.pop('reset', False):
            self.state = dict(PASSING)
            self._frozen = self._tare = None
        for key, value in change.items():
            if key not in PASSING or (key in MODES and value not in MODES[key]):
                rospy.logerr(f'fault relay: refused {key}={value!r} (keys {sorted(PASSING)}, '
                             f'modes {MODES})')
                return
        self.state.update(change)
        self._announce(seq)

    def _announce(self, seq: int) -> None:
        self.state_pub.publish(String(data=json.dumps(
            dict(self.state, seq=seq, applied=rospy.get_time()))))

    def _pass(self, msg, args) -> None:
        pub, mode = args
        if self.state[mode] == 'pass':
            pub.publish(msg)

    def _on_scale(self, msg: Float64) -> None:
        value, mode = msg.data, self.state['scale']
        if mode == 'silent':
            return
        if mode == 'pass':
            # a scaled scale is scaled about the emptied glass before the pour (its least
            # reading since the reset), as the in-process cell's scale_scaled: a scale whose
            # gain changes at the fault
            self._frozen = value
            self._tare = value if self._tare is None else min(self._tare, value)
        elif mode == 'frozen':
            value = self._frozen
        elif mode == 'scaled':
            value = self._tare + (value - self._tare) * self.state['factor']
        self.scale_pub.publish(Float64(data=value))

    def _forward(self, msg, args) -> None:
        pub, delayed = args
        delay = self.state['delay']
        if not delayed or delay <= 0:
            pub.publish(msg)
            return
        with self._cv:
            heapq.heappush(self._queue, (time.monotonic() + delay, next(self._order), msg, pub))
            self._cv.notify()

    def _sender(self) -> None:
        while not rospy.is_shutdown():
            with self._cv:
                while not self._queue or self._queue[0][0] > time.monotonic():
                    wait = self._queue[0][0] - time.monotonic() if self._queue else 0.5
                    self._cv.wait(max(wait, 0.001))
                _, _, msg, pub = heapq.heappop(self._queue)
            pub.publish(msg)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--sensors', action='store_true',
                        help='relay the wrist sensor and the joint states too')
    args = parser.parse_args(rospy.myargv()[1:])
    rospy.init_node('fault_relay')
    Relay(args.sensors)
    rospy.spin()


if __name__ == '__main__':
    main()
