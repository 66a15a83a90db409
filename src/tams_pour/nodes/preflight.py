"""``rosrun tams_pour preflight``: checks every interface the package needs on the cell it is
pointed at (the simulated or the real one), prints a checklist with the fix for each failure
and exits 1 on any.

For ``--window`` s it listens: the joint states, the arm driver's action status, the UR's
status (robot and safety mode, the program, the trajectory controller, the speed scaling), the
glass scale (its rate, that it answers and is stable), the wrist sensor (its rate, and that the
gripper holds the bottle by the weight it feels), the gripper's service, the tf frames the
pour needs, and the camera's localisation of the table's tag. Each topic's type is compared
with what the master lists, and each interface's md5 with what its publishers send in their
connection headers (a subscriber of another md5 hears nothing) and its services answer to a
probe (the gripper's, the FT driver's accessor, the controller manager's list): a driver built
against another definition is named, not only silent. The FT driver's accessor must answer
(``/tams_pour/zero_wrist`` zeroes through it). The judgements are
:mod:`tams_pour.cell.preflight`'s.
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

import numpy as np
import rosgraph
import rospy
import rosservice
import tf2_ros
from actionlib_msgs.msg import GoalStatusArray
from controller_manager_msgs.srv import ListControllers
from geometry_msgs.msg import WrenchStamped
from robotiq_ft_sensor.srv import sensor_accessor, sensor_accessorRequest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from tams_pour.srv import GripperControl

from ..cell.config import load_cell
from ..cell.preflight import (
    Check,
    definition_checks,
    holding_check,
    rate_check,
    report,
    stable_check,
)
from ..control.driver_state import why_stopped
from ..control.plan_clock import PAUSED
from ..ros.driver_status import DriverStatus
from ..ros.server_config import ServerConfig


class _Heard:
    """Every message's time (its stamp where it has one, else its arrival) and value, and the
    md5s and types the publishers send: subscribed as any type (one node has one connection
    per topic, and a typed one would not connect to a publisher of another md5), decoded
    where the md5 is this package's."""

    def __init__(self, topic: str, kind, value=lambda m: None) -> None:
        self.topic, self.kind = topic, kind
        self.times: list[float] = []
        self.values: list = []
        self.definitions: dict[str, str] = {}           # md5 -> type, as published
        self._lock = threading.Lock()
        self._value = value
        rospy.Subscriber(topic, rospy.AnyMsg, self._wire, queue_size=500)

    def _wire(self, raw) -> None:
        header = getattr(raw, '_connection_header', None) or {}
        md5 = header.get('md5sum', '?')
        self.definitions[md5] = header.get('type', '?')
        if md5 == self.kind._md5sum:
            self._add(self.kind().deserialize(raw._buff))

    def _add(self, msg) -> None:
        header = getattr(msg, 'header', None)
        stamp = header.stamp.to_sec() if header is not None and header.stamp.to_sec() > 0 \
            else rospy.get_time()
        with self._lock:
            self.times.append(stamp)
            self.values.append(self._value(msg))


def _type_check(topics: dict[str, str], heard: _Heard) -> Check | None:
    listed = topics.get(rospy.resolve_name(heard.topic))
    wanted = heard.kind._type
    if listed is None or listed == wanted:
        return None
    return Check(f'{heard.topic} type', False, f'{listed} (this package needs {wanted})',
                 'remap the topic to one of the right type, or install the matching driver')


def _service_definition(name: str) -> dict[str, str]:
    """{md5: type} the service ``name`` states to a probe ({} where none answers)."""
    try:
        header = rosservice.get_service_headers(name, rosservice.get_service_uri(name))
    except (rosservice.ROSServiceException, rosservice.ROSServiceIOException, TypeError):
        return {}
    return {header.get('md5sum', '?'): header.get('type', '?')}


def _accessor_check(name: str) -> Check:
    """The FT driver's accessor answers with the sensor's serial number."""
    fix = ('start the FT150 driver (rq_sensor) or set the trajectory server\'s ~ft_accessor '
           '(to \'\' where the sensor is zeroed otherwise)')
    try:
        rospy.wait_for_service(name, 1.0)
        answer = rospy.ServiceProxy(name, sensor_accessor)(
            command_id=sensor_accessorRequest.COMMAND_GET_SERIAL_NUMBER)
    except (rospy.ROSException, rospy.ServiceException) as err:
        return Check(f'{name} (the wrist sensor\'s zeroing)', False, str(err)[:80], fix)
    return Check(f'{name} (the wrist sensor\'s zeroing)', answer.success,
                 f'serial number {answer.res}' if answer.success else answer.res, fix)


def _definitions(listened: list[_Heard], services: dict[str, Any]) -> list[Check]:
    """Every topic's and service's md5 against this package's build."""
    wanted = {h.topic: (h.kind._type, h.kind._md5sum) for h in listened}
    seen = {h.topic: dict(h.definitions) for h in listened}
    for name, kind in services.items():
        wanted[name] = (kind._type, kind._md5sum)
        seen[name] = _service_definition(name)
    return definition_checks(wanted, seen)


def _arm_checks(driver: DriverStatus, driver_ns: str) -> list[Check]:
    """The UR's status: heard, letting the arm move, its speed scaling."""
    checks: list[Check] = []
    state = driver.state()
    said = driver.heard()
    if not {'robot_mode', 'safety_mode', 'program_running'} <= set(said):
        checks.append(Check('the UR status', False, f'heard only {sorted(said)}',
                            f'{driver_ns}/robot_mode, safety_mode and '
                            f'robot_program_running come from ur_robot_driver: start it'))
    stopped = why_stopped(state)
    checks.append(Check('the arm may move', not stopped, stopped or
                        'RUNNING, safety NORMAL, the program running, the controller running'))
    speed = driver.speed_scaling()
    checks.append(Check('speed scaling', speed >= PAUSED,
                        f'{speed * 100:.0f} %' + (' (pours run slower; the loop follows it)'
                                                  if PAUSED <= speed < 1 else ''),
                        'raise the speed slider (pendant or ur_hardware_interface/'
                        'set_speed_slider) and press play'))
    return checks


def _sensor_checks(args, scale: _Heard, wrench: _Heard, empty_mass: float) -> list[Check]:
    """The glass scale and the wrist sensor: rates, at rest, the bottle held."""
    checks: list[Check] = []
    checks.append(rate_check(args.scale, scale.times, 5.0, args.window,
                             'the glass scale\'s driver (scale_driver or sim_liquid)'))
    if scale.values:
        checks.append(stable_check('the glass scale at rest', scale.values, 0.0003))
    checks.append(rate_check(args.wrench, wrench.times, 50.0, args.window,
                             'the wrist sensor\'s driver (robotiq_ft_sensor or sim_liquid)'))
    if wrench.values:
        checks.append(holding_check('the bottle in the gripper', wrench.values,
                                    empty_mass))
    return checks


def _arguments() -> argparse.Namespace:
    d = ServerConfig(trajectories='')
    parser = argparse.ArgumentParser(prog='preflight', description=__doc__.split('\n\n')[0])
    parser.add_argument('--window', type=float, default=2.0, help='s to listen (2)')
    parser.add_argument('--action-ns', default=d.action_ns)
    parser.add_argument('--driver-ns', default='/ur_hardware_interface')
    parser.add_argument('--controller-manager', default='/controller_manager')
    parser.add_argument('--scale', default=d.scale_topic)
    parser.add_argument('--wrench', default=d.wrench_topic)
    parser.add_argument('--gripper', default=d.gripper_service)
    parser.add_argument('--ft-accessor', default=d.ft_accessor,
                        help="the FT driver's zeroing service ('' none)")
    parser.add_argument('--camera-status', default='/apriltag_localizer/status')
    return parser.parse_args(rospy.myargv()[1:])


def main() -> None:
    args = _arguments()
    if not rosgraph.is_master_online():
        print('[FAIL] ROS master: not running\n        fix: start the cell (roslaunch '
              'tams_pour sim.launch, or launch/real.launch) or set ROS_MASTER_URI')
        raise SystemExit(1)
    rospy.init_node('preflight', anonymous=True, disable_signals=True)
    cell = load_cell()
    joints = _Heard('/joint_states', JointState, lambda m: list(m.name))
    status = _Heard(args.action_ns + '/status', GoalStatusArray)
    scale = _Heard(args.scale, Float64, lambda m: m.data)
    wrench = _Heard(args.wrench, WrenchStamped, lambda m: float(np.linalg.norm(
        [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z])))
    camera = _Heard(args.camera_status, String, lambda m: json.loads(m.data).get('status'))
    driver = DriverStatus(args.driver_ns, controller=args.action_ns.strip('/').split('/')[0],
                          manager=args.controller_manager)
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    print(f'preflight: listening {args.window:.1f} s ...', flush=True)
    end = time.monotonic() + args.window
    while time.monotonic() < end and not rospy.is_shutdown():
        time.sleep(0.05)
    driver._ask_manager()
    topics = dict(rosgraph.Master('/preflight').getTopicTypes())
    checks: list[Check] = []
    for listened in (joints, status, scale, wrench):
        wrong = _type_check(topics, listened)
        if wrong is not None:
            checks.append(wrong)
    services = {args.gripper: GripperControl,
                f'{args.controller_manager.rstrip("/")}/list_controllers': ListControllers}
    if args.ft_accessor:
        services[args.ft_accessor] = sensor_accessor
    checks += _definitions([joints, status, scale, wrench], services)
    # the arm's and the gripper's drivers both publish /joint_states: every name heard counts
    named = sorted({n for names in joints.values for n in names})
    checks.append(rate_check('/joint_states', [t for t, names in zip(joints.times, joints.values)
                                               if cell.joint_names[0] in names], 100.0,
                             args.window, 'the arm driver (ur_robot_driver or sim_arm)'))
    missing = [j for j in cell.joint_names if named and j not in named]
    if missing:
        checks.append(Check('the arm\'s joints', False, f'{missing} not in /joint_states',
                            'the driver\'s joint names must be the cell description\'s'))
    checks.append(rate_check(f'{args.action_ns} status', status.times, 3.0, args.window,
                             'the trajectory controller (scaled_pos_joint_traj_controller)'))
    checks += _arm_checks(driver, args.driver_ns)
    checks += _sensor_checks(args, scale, wrench, cell.bottle.empty_mass)
    if args.ft_accessor:
        checks.append(_accessor_check(args.ft_accessor))
    try:
        rospy.wait_for_service(args.gripper, 1.0)
        checks.append(Check(f'{args.gripper}', True, 'answers'))
    except rospy.ROSException:
        checks.append(Check(f'{args.gripper}', False, 'no such service',
                            'start the gripper (sim_gripper, or robotiq_3f_adapter over the '
                            'gripper driver)'))
    for frame in (cell.base_frame, cell.tool_frame, 'table_top'):
        try:
            buffer.lookup_transform(cell.world_frame, frame, rospy.Time(0), rospy.Duration(0.5))
            checks.append(Check(f'tf {cell.world_frame} -> {frame}', True, 'known'))
        except tf2_ros.TransformException as err:
            checks.append(Check(f'tf {cell.world_frame} -> {frame}', False, str(err)[:80],
                                'start robot_state_publisher with the cell\'s description'))
    located = [s for s in camera.values if s == 'located']
    checks.append(Check('the camera locates the table\'s tag', bool(located),
                        f'{len(located)} of {len(camera.values)} images located',
                        'start the camera and apriltag_localizer; the tag must be in view'))
    text, ok = report(checks)
    print(text, flush=True)
    sys.exit(0 if ok else 1)
