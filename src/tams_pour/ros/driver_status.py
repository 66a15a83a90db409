"""ur_robot_driver's status on the server's side: robot and safety mode, the robot program, the
trajectory controller, the speed scaling.

The latched topics of the driver's node (``<driver_ns>/robot_mode``, ``safety_mode``,
``robot_program_running``) and ``/speed_scaling_factor`` are kept as they arrive; the
controller manager's ``list_controllers`` is asked once a second on a timer of its own (a
service call inside the control cycle could hold it). :meth:`DriverStatus.stopped` says what
stops the arm and what to do (:func:`~tams_pour.control.driver_state.why_stopped`). A driver
that publishes none of these (not ur_robot_driver) stops nothing here: the preflight check
names what is missing.
"""
from __future__ import annotations

import threading

import rospy
from controller_manager_msgs.srv import ListControllers
from std_msgs.msg import Bool, Float64
from ur_dashboard_msgs.msg import RobotMode, SafetyMode

from ..control.driver_state import DriverState, why_stopped

__all__ = ['DriverStatus']


class DriverStatus:
    """The latest of the driver's status (module docstring).

    Parameters
    ----------
    driver_ns : str
        The driver node's namespace (``/ur_hardware_interface``).
    controller : str
        The trajectory controller goals go to.
    speed_topic : str
    manager : str
        The controller manager's namespace ('' = do not ask it).
    """

    def __init__(self, driver_ns: str = '/ur_hardware_interface',
                 controller: str = 'scaled_pos_joint_traj_controller',
                 speed_topic: str = '/speed_scaling_factor',
                 manager: str = '/controller_manager') -> None:
        self.controller = controller
        self._lock = threading.Lock()
        self._values: dict = {}
        ns = driver_ns.rstrip('/')
        self._subs = [
            rospy.Subscriber(f'{ns}/robot_mode', RobotMode,
                             lambda m: self._set('robot_mode', int(m.mode)), queue_size=2),
            rospy.Subscriber(f'{ns}/safety_mode', SafetyMode,
                             lambda m: self._set('safety_mode', int(m.mode)), queue_size=2),
            rospy.Subscriber(f'{ns}/robot_program_running', Bool,
                             lambda m: self._set('program_running', bool(m.data)),
                             queue_size=2),
            rospy.Subscriber(speed_topic, Float64,
                             lambda m: self._set('speed_scaling', float(m.data)), queue_size=2),
        ]
        self._list = (rospy.ServiceProxy(f'{manager.rstrip("/")}/list_controllers',
                                         ListControllers) if manager else None)
        if self._list is not None:
            self._timer = rospy.Timer(rospy.Duration(1.0), self._ask_manager)

    def _set(self, name: str, value) -> None:
        with self._lock:
            self._values[name] = value

    def _ask_manager(self, _event=None) -> None:
        assert self._list is not None
        try:
            listed = self._list().controller
        except (rospy.ServiceException, rospy.ROSException):
            self._set('controller_running', None)       # no manager: unknown
            return
        state = next((c.state for c in listed if c.name == self.controller), None)
        self._set('controller_running', None if state is None else state == 'running')

    def state(self) -> DriverState:
        with self._lock:
            v = dict(self._values)
        return DriverState(v.get('robot_mode'), v.get('safety_mode'), v.get('program_running'),
                           v.get('controller_running'), self.controller)

    def stopped(self) -> str:
        """What stops the arm and what to do ('' when nothing does, or nothing is known)."""
        return why_stopped(self.state())

    def speed_scaling(self) -> float:
        """The factor on ``/speed_scaling_factor`` (1 before any)."""
        with self._lock:
            return float(self._values.get('speed_scaling', 1.0))

    def heard(self) -> dict:
        """What has been heard so far, by name (for the preflight check)."""
        with self._lock:
            return dict(self._values)
