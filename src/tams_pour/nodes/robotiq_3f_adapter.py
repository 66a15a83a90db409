"""``tams_pour/GripperControl`` over the Robotiq 3-finger gripper's registers.

The package's server asks its gripper with ``GripperControl`` (``close`` true/false, answered
when the fingers have stopped). This node serves it at ``~service`` (``/gripper/control``) on
the real gripper's driver (ros-industrial ``robotiq_3f_gripper_control``): it writes the output
registers on ``~output`` (``Robotiq3FGripperRobotOutput``) and reads the input registers on
``~input`` (``Robotiq3FGripperRobotInput``) (:mod:`tams_pour.cell.robotiq_3f`). At start it
activates the gripper (a reset, then ``rACT``; up to ``~activation_timeout`` s, 15). A request
is answered when the fingers stopped after taking it (on an object, or at the position), false
after ``~timeout`` s (5) or on a fault, whose reason (the manual's, from ``gFLT``) is logged.
Parameters: ``~speed`` and ``~force`` (0..255; 255, 150).
"""
from __future__ import annotations

import threading
import time

import rospy
from robotiq_3f_gripper_articulated_msgs.msg import (
    Robotiq3FGripperRobotInput,
    Robotiq3FGripperRobotOutput,
)

from tams_pour.srv import GripperControl, GripperControlResponse

from ..cell.robotiq_3f import CLOSED, DELAYED, OPEN, GripperStatus, command, reset, status_of
from ..ros.params import param


class Robotiq3FAdapter:
    def __init__(self) -> None:
        self.speed, self.force = int(param('speed', 255)), int(param('force', 150))
        command(True, self.speed, self.force)          # refuses out-of-range registers now
        self.timeout = float(param('timeout', 5.0))
        self._status: GripperStatus | None = None
        self._changed = threading.Condition()
        self.pub = rospy.Publisher(param('output', 'Robotiq3FGripperRobotOutput'),
                                   Robotiq3FGripperRobotOutput, queue_size=1)
        rospy.Subscriber(param('input', 'Robotiq3FGripperRobotInput'),
                         Robotiq3FGripperRobotInput, self._on_input, queue_size=10)
        self._activate(float(param('activation_timeout', 15.0)))
        self.service = rospy.Service(param('service', '/gripper/control'), GripperControl,
                                     self.on_control)
        rospy.loginfo('robotiq_3f_adapter: the gripper is active; serving %s',
                      self.service.resolved_name)

    def _on_input(self, msg) -> None:
        with self._changed:
            self._status = status_of(msg)
            self._changed.notify_all()

    def _send(self, registers: dict[str, int]) -> None:
        self.pub.publish(Robotiq3FGripperRobotOutput(**registers))

    def _wait(self, done, timeout: float) -> GripperStatus | None:
        """The status once ``done(status)`` (None after ``timeout`` s)."""
        end = time.monotonic() + timeout
        with self._changed:
            while self._status is None or not done(self._status):
                left = end - time.monotonic()
                if left <= 0 or rospy.is_shutdown():
                    return None
                self._changed.wait(min(left, 0.1))
            return self._status

    def _activate(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        if self._wait(lambda s: True, timeout) is None:
            raise RuntimeError(f'no input registers within {timeout:g} s: is the gripper\'s '
                               f'driver running (Robotiq3FGripperRtuNode.py or TcpNode.py)?')
        if self._status is not None and self._status.activated:
            return
        # the driver must hear the writes: a message published before it subscribed is lost
        while self.pub.get_num_connections() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        self._send(reset())
        self._wait(lambda s: not s.activated, 2.0)
        status = None
        while time.monotonic() < end and (status is None or not status.activated):
            if status is None or not status.activating:
                self._send(command(False, self.speed, self.force))   # not heard: again
            status = self._wait(lambda s: s.activated or (bool(s.fault) and
                                                          s.fault not in DELAYED),
                                min(1.0, max(end - time.monotonic(), 0.0))) or self._status
            if status is not None and status.fault and status.fault not in DELAYED:
                break
        if status is None or not status.activated:
            raise RuntimeError('the gripper did not activate: ' + (
                status.fault if status is not None else f'no activation within {timeout:g} s'))

    def on_control(self, request) -> GripperControlResponse:
        target = CLOSED if request.close else OPEN
        self._send(command(request.close, self.speed, self.force))
        status = self._wait(lambda s: s.done(target) or bool(s.fault), self.timeout)
        if status is None:
            rospy.logerr('robotiq_3f_adapter: the fingers did not stop within %.1f s',
                         self.timeout)
            return GripperControlResponse(success=False)
        if status.fault:
            rospy.logerr('robotiq_3f_adapter: gripper fault: %s', status.fault)
            return GripperControlResponse(success=False)
        rospy.loginfo('robotiq_3f_adapter: %s%s', 'closed' if request.close else 'open',
                      ' on an object' if status.on_object else '')
        return GripperControlResponse(success=True)


def main() -> None:
    rospy.init_node('robotiq_3f_adapter')
    try:
        Robotiq3FAdapter()
    except (RuntimeError, ValueError) as err:
        rospy.logfatal('robotiq_3f_adapter: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
