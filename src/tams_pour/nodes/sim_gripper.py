"""Simulated Robotiq 3-finger gripper and the bottle it holds.

Offers a ``tams_pour/GripperControl`` service (``close: true`` closes, ``false`` opens; the
answer comes when the fingers have stopped), publishes the finger joints on /joint_states and
the ``bottle`` frame on tf: below ``s_model_tool0`` while held, on the table otherwise. With
``~rack`` the bottles are the rack's instead, standing in their slots (frames
``bottle_<slot>``, drawn as markers on ``/sim_cell/bottles``), the hand empty; which one is
held is on ``/sim_cell/held_bottle`` (``std_msgs/String``, latched, '' for none).

It also speaks the real gripper's register protocol, as ros-industrial's
``robotiq_3f_gripper_control`` driver offers it (:mod:`tams_pour.cell.robotiq_3f`): the output
registers on ``Robotiq3FGripperRobotOutput``, the input registers published on
``Robotiq3FGripperRobotInput`` at the node's rate. It starts inactive (``gIMC`` 0): ``rACT``
activates it in ``~activation_time`` s (0.5); an action before that is the fault 0x07;
``rGTO`` with ``rPRA`` of 128 or more closes, below opens, the same motion as the service.
So ``robotiq_3f_adapter`` is tested against a device speaking the real protocol.

Parameters (private)
--------------------
service : str, default ``/gripper/control``
rate : float, Hz, default 50
start_grasped : bool, default true (the cell starts with the bottle in the gripper)
rack : bool, default false (the rack's bottles; the hand starts empty)
cell_config, bottles_config : str
"""
from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from robotiq_3f_gripper_articulated_msgs.msg import (
    Robotiq3FGripperRobotInput,
    Robotiq3FGripperRobotOutput,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from tams_pour.srv import GripperControl, GripperControlResponse

from ..cell.config import Cell
from ..cell.gripper import FingerGeometry
from ..cell.rack import load_rack
from ..cell.tree import cell_tree
from ..geometry.transforms import transform_from
from ..ros.conversions import stamped_transform, transform_from_transform_msg
from ..ros.hardware_priority import run_as_hardware
from ..ros.params import load_cell_from_params, param
from ..sim.gripper import SimulatedGripper


def _bottle_home(cell: Cell, table2scale: np.ndarray) -> np.ndarray:
    """table2bottle of the bottle standing on its home (the scale plate)."""
    return table2scale @ transform_from(np.eye(3), [0.0, 0.0, cell.bottle.height])


class SimGripperNode:
    def __init__(self) -> None:
        cell = load_cell_from_params()
        self.cell = cell
        self.table = cell.frame('table')
        self.tool = cell.tool_frame
        self.bottle_frame = cell.bottle_mount.frame
        self.fingers = list(cell.gripper.finger.joints)
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)
        if param('rack', False):
            bottles = {slot.bottle_frame: (slot.bottle, slot.table2mouth())
                       for slot in load_rack(cell).slots}
            held = None
        else:
            home_frame = cell.bottle_mount.home_frame
            table2home = cell_tree(cell).fixed_transform(self.table, cell.frame(home_frame))
            bottles = {self.bottle_frame: (cell.bottle, _bottle_home(cell, table2home))}
            held = self.bottle_frame if param('start_grasped', True) else None
        self.sim = SimulatedGripper(FingerGeometry.from_cell(cell), bottles, self.table,
                                    self.tool, held, cell.bottle_mount.grasp_tolerance)
        self.held_pub = rospy.Publisher('/sim_cell/held_bottle', String, queue_size=1,
                                        latch=True)
        self._told: str | None = None
        self.marker_pub = (rospy.Publisher('/sim_cell/bottles', MarkerArray, queue_size=1,
                                           latch=True) if param('rack', False) else None)
        if self.marker_pub is not None:
            self.marker_pub.publish(_bottle_markers(self.sim.bottles))
        self._lock = threading.Lock()
        self.joint_pub = rospy.Publisher('joint_states', JointState, queue_size=10)
        self.tf_pub = tf2_ros.TransformBroadcaster()
        self.service = rospy.Service(param('service', '/gripper/control'), GripperControl,
                                     self.on_control)
        self._registers = _Registers(param('activation_time', 0.5))
        self.input_pub = rospy.Publisher('Robotiq3FGripperRobotInput',
                                         Robotiq3FGripperRobotInput, queue_size=10)
        rospy.Subscriber('Robotiq3FGripperRobotOutput', Robotiq3FGripperRobotOutput,
                         self.on_registers, queue_size=10)
        self.timer = rospy.Timer(rospy.Duration(1.0 / param('rate', 50.0)), self.on_tick)
        rospy.loginfo('sim_gripper: ready, bottle %s', 'held' if self.sim.held else 'on its place')

    def _table2tool(self) -> np.ndarray:
        t = self.buffer.lookup_transform(self.table, self.tool, rospy.Time(0), rospy.Duration(2.0))
        return transform_from_transform_msg(t.transform)

    def on_control(self, request) -> GripperControlResponse:
        try:
            table2tool = self._table2tool()
        except tf2_ros.TransformException as err:
            rospy.logerr('sim_gripper: no pose of %s: %s', self.tool, err)
            return GripperControlResponse(success=False)
        now = rospy.get_time()
        with self._lock:
            if request.close:
                held = self.sim.close(now, table2tool)
                rospy.loginfo('sim_gripper: closing%s', ' on the bottle' if held else
                              ' (no bottle within reach)')
            else:
                released = self.sim.open(now, table2tool)
                if released is not None:
                    rospy.loginfo('sim_gripper: opening, %s put down at %s', released[0],
                                  released[1][:3, 3].round(3).tolist())
            end = self.sim.motion_end()
        while rospy.get_time() < end and not rospy.is_shutdown():
            rospy.sleep(0.01)
        return GripperControlResponse(success=True)

    def on_registers(self, msg) -> None:
        """An output register write: activation, or a go-to that moves the fingers."""
        now = rospy.get_time()
        with self._lock:
            move = self._registers.write(now, msg)
        if move is None:
            return
        try:
            table2tool = self._table2tool()
        except tf2_ros.TransformException as err:
            rospy.logerr('sim_gripper: no pose of %s: %s', self.tool, err)
            return
        with self._lock:
            if move:
                self.sim.close(now, table2tool)
            else:
                self.sim.open(now, table2tool)
            self._registers.moving_until = self.sim.motion_end()

    def on_tick(self, event) -> None:
        stamp = rospy.Time.now()
        with self._lock:
            angle = self.sim.finger_angle(stamp.to_sec())
            frames = [(self.sim.parent(name), name, self.sim.pose(name))
                      for name in self.sim.bottles]
            held = self.sim.held or ''
            registers = self._registers.read(stamp.to_sec(), bool(held), angle,
                                             self.sim.fingers)
        if held != self._told:
            self.held_pub.publish(String(data=held))
            self._told = held
        self.input_pub.publish(registers)
        msg = JointState(name=self.fingers, position=[angle] * len(self.fingers),
                         velocity=[0.0] * len(self.fingers))
        msg.header.stamp = stamp
        self.joint_pub.publish(msg)
        self.tf_pub.sendTransform([stamped_transform(parent, name, pose, stamp)
                                   for parent, name, pose in frames])


def _bottle_markers(bottles: dict) -> MarkerArray:
    """A cylinder per bottle (name -> Bottle), locked to its frame (the mouth): the body."""
    out = MarkerArray()
    for k, (name, bottle) in enumerate(sorted(bottles.items())):
        m = Marker(type=Marker.CYLINDER, action=Marker.ADD, ns='sim_bottles', id=k,
                   frame_locked=True)
        m.header.frame_id = name
        m.pose.position.z = -bottle.height / 2
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2 * bottle.body_radius
        m.scale.z = bottle.height
        m.color.r, m.color.g, m.color.b, m.color.a = bottle.rgba
        out.markers.append(m)
    return out


class _Registers:
    """The register side of the simulated gripper (module docstring)."""

    def __init__(self, activation_time: float) -> None:
        self.activation_time = activation_time
        self.active_at = math.inf          # when rACT made it active
        self.requested = 0                 # rPRA taken by the last go-to
        self.go = 0
        self.fault = 0
        self.moving_until = -math.inf

    def write(self, now: float, msg) -> bool | None:
        """Take the registers; True/False: close/open the fingers now (None: no motion)."""
        if not msg.rACT:
            self.active_at, self.go, self.fault = math.inf, 0, 0
            return None
        if math.isinf(self.active_at):
            self.active_at = now + self.activation_time
            return None
        if not msg.rGTO:
            self.go = 0
            return None
        if now < self.active_at:
            self.fault = 0x05              # action delayed: the activation must complete
            return None
        self.fault, self.go = 0, 1
        if msg.rPRA == self.requested and now >= self.moving_until:
            return None                   # already there
        self.requested = int(msg.rPRA)
        return self.requested >= 128

    def read(self, now: float, held: bool, angle: float, fingers) -> Robotiq3FGripperRobotInput:
        active = now >= self.active_at
        moving = now < self.moving_until
        if moving:
            sta, finger = 0, 0
        elif held and self.requested >= 128:
            sta, finger = 2, 2             # all fingers stopped on the bottle while closing
        else:
            sta, finger = 3, 3
        span = fingers.closed - fingers.open
        position = int(round(255 * min(max((angle - fingers.open) / span, 0.0), 1.0))) \
            if span else 0
        return Robotiq3FGripperRobotInput(
            gACT=int(not math.isinf(self.active_at)), gMOD=0, gGTO=self.go,
            gIMC=3 if active else (1 if not math.isinf(self.active_at) else 0),
            gSTA=sta if active else 0, gDTA=finger, gDTB=finger, gDTC=finger, gDTS=3,
            gFLT=self.fault, gPRA=self.requested, gPOA=position, gPRB=self.requested,
            gPOB=position, gPRC=self.requested, gPOC=position)


def main() -> None:
    run_as_hardware('sim_gripper')
    rospy.init_node('sim_gripper')
    try:
        SimGripperNode()
    except ValueError as err:
        rospy.logfatal('sim_gripper: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
