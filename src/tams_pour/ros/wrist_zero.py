"""``/tams_pour/zero_wrist`` (std_srvs/Trigger): zero the wrist's force-torque sensor through
its driver, with the gripper empty.

A pour weighs the bottle by the wrist sensor at rest (the fill, and the outflow the cross-check
compares with the glass scale), so the sensor must read the payload alone: the gripper's weight
and the sensor's drift zeroed out. The FT150's driver zeroes on ``robotiq_ft_sensor_acc``
(``COMMAND_SET_ZERO``) at whatever load it carries then. Zeroing with the bottle held would
make it weigh nothing: every fill would be read short by the bottle's weight and the request
refused. So the zero is taken here only when the fingers' joint states say the gripper is
empty, the arm stands still and no pour runs, and never by the pour itself (its weighing needs
the bottle in the gripper; a pick from a rack would zero before each grasp). The answer names
what the sensor read before and after. Forces in N.
"""
from __future__ import annotations

import numpy as np
import rospy
from robotiq_ft_sensor.srv import sensor_accessor, sensor_accessorRequest
from std_srvs.srv import Trigger, TriggerResponse

__all__ = ['WristZeroing', 'ZERO_TOLERANCE']

#: N: the force the sensor may read after its zero (its noise and 0.2 N steps)
ZERO_TOLERANCE = 0.5
#: rad/s: the arm counts as still below this joint speed
STILL = 1e-3


class WristZeroing:
    """The service; ``wrench`` has ``readings_after(t)`` -> [(stamp s, force (3,) N)],
    ``accessor()`` the driver's service name ('' none)."""

    def __init__(self, pour, wrench, accessor) -> None:
        self.pour, self.wrench, self.accessor = pour, wrench, accessor
        self.service = rospy.Service('/tams_pour/zero_wrist', Trigger, self.on_zero)

    def on_zero(self, _request) -> TriggerResponse:
        ok, text = self.zero()
        (rospy.loginfo if ok else rospy.logwarn)('/tams_pour/zero_wrist: %s', text)
        return TriggerResponse(success=ok, message=text)

    def zero(self, locked: bool = False) -> tuple[bool, str]:
        """Zero the sensor (see the module docstring); ``locked``: the caller holds the pour
        lock (a serve zeroes before each pick)."""
        name = self.accessor()
        if not name:
            return False, 'refused: no force-torque driver to zero (~ft_accessor is empty)'
        if not locked and not self.pour.lock.acquire(blocking=False):
            return False, 'refused: a pour is running'
        try:
            why = self._why_not()
            if why:
                return False, f'refused: {why}'
            before = self._force('before the zero')
            try:
                rospy.wait_for_service(name, 2.0)
                answer = rospy.ServiceProxy(name, sensor_accessor)(
                    command_id=sensor_accessorRequest.COMMAND_SET_ZERO, command='SET ZRO')
            except (rospy.ROSException, rospy.ServiceException) as err:
                return False, f'the force-torque driver did not zero: {name}: {err}'
            if not answer.success:
                return False, f'the force-torque driver did not zero: {name} said {answer.res!r}'
            after = self._force('after the zero')
        except RuntimeError as err:
            return False, str(err)
        finally:
            if not locked:
                self.pour.lock.release()
        if np.linalg.norm(after) > ZERO_TOLERANCE:
            return False, (f'the wrist sensor reads {np.linalg.norm(after):.2f} N after its '
                           f'zero (at most {ZERO_TOLERANCE} N): did the arm or the gripper '
                           f'move?')
        return True, (f'zeroed: the wrist sensor read {np.linalg.norm(before):.2f} N before, '
                      f'{np.linalg.norm(after):.2f} N after')

    def _why_not(self) -> str:
        """'' when the gripper is empty and the arm still, else why the zero is not taken."""
        angles = self.pour.finger_angles()
        if angles is None:
            return (f'the finger joints {self.pour.finger_joints} are not on /joint_states: '
                    f'whether the gripper is empty is unknown')
        if self.pour.bottle_in_gripper(angles):
            return ('the gripper holds the bottle: zeroed now, the sensor would weigh it as '
                    'nothing; open the gripper (gripper_control open) and zero again')
        latest = self.pour.arm.latest()
        if latest is None:
            return 'no joint states: whether the arm stands still is unknown'
        speed = float(np.abs(latest.qd).max())
        if speed > STILL:
            return f'the arm moves ({speed:.3f} rad/s): zero at rest'
        return ''

    def _force(self, when: str, count: int = 10, timeout: float = 2.0) -> np.ndarray:
        """The mean force (3,) N of ``count`` readings after the next three (one taken before
        may still be on its way)."""
        since = rospy.get_time()
        deadline = since + timeout
        while True:
            rows = self.wrench.readings_after(since)
            if len(rows) >= count + 3:
                return np.mean([f for _, f in rows[3:count + 3]], axis=0)
            if rospy.get_time() > deadline or rospy.is_shutdown():
                raise RuntimeError(f'no wrist sensor readings {when}: {len(rows)} in '
                                   f'{timeout:.0f} s')
            rospy.sleep(0.02)
