"""Whether the UR lets the arm move, and what to do when it does not.

ur_robot_driver says it on latched topics of its node (``/ur_hardware_interface``):
``robot_mode`` and ``safety_mode`` (ur_dashboard_msgs) and ``robot_program_running``
(std_msgs/Bool); the trajectory controller is listed by the controller manager. When one of
them stops the arm, the driver ends the running goal without a reason of its own (the
controller is stopped and preempts it), so the reason has to come from here.
:func:`why_stopped` turns the latest of them into a sentence that names the way out (the
pendant, or the dashboard's service). Unknown values (a driver that has not said yet, or a
driver without these topics) do not stop anything: the preflight check names them.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ['RobotMode', 'SafetyMode', 'DriverState', 'why_stopped', 'MOVING_SAFETY']


class RobotMode(enum.IntEnum):
    """ur_dashboard_msgs/RobotMode."""

    NO_CONTROLLER = -1
    DISCONNECTED = 0
    CONFIRM_SAFETY = 1
    BOOTING = 2
    POWER_OFF = 3
    POWER_ON = 4
    IDLE = 5
    BACKDRIVE = 6
    RUNNING = 7
    UPDATING_FIRMWARE = 8


class SafetyMode(enum.IntEnum):
    """ur_dashboard_msgs/SafetyMode."""

    NORMAL = 1
    REDUCED = 2
    PROTECTIVE_STOP = 3
    RECOVERY = 4
    SAFEGUARD_STOP = 5
    SYSTEM_EMERGENCY_STOP = 6
    ROBOT_EMERGENCY_STOP = 7
    VIOLATION = 8
    FAULT = 9
    VALIDATE_JOINT_ID = 10
    UNDEFINED_SAFETY_MODE = 11
    AUTOMATIC_MODE_SAFEGUARD_STOP = 12
    SYSTEM_THREE_POSITION_ENABLING_STOP = 13


#: the safety modes in which the arm moves
MOVING_SAFETY = (SafetyMode.NORMAL, SafetyMode.REDUCED)

_DASHBOARD = '/ur_hardware_interface/dashboard'


@dataclass(frozen=True)
class DriverState:
    """The latest of the driver's status (None: not heard)."""

    robot_mode: int | None = None
    safety_mode: int | None = None
    program_running: bool | None = None
    controller_running: bool | None = None
    controller: str = 'scaled_pos_joint_traj_controller'


def _name(enum_type, value: int) -> str:
    try:
        return enum_type(value).name
    except ValueError:
        return str(value)


def why_stopped(state: DriverState) -> str:
    """What stops the arm and what to do, or '' (module docstring)."""
    safety = state.safety_mode
    if safety is not None and safety not in MOVING_SAFETY:
        if safety == SafetyMode.PROTECTIVE_STOP:
            return (f'the arm is in a protective stop: remove its cause, then unlock it on the '
                    f'pendant or call {_DASHBOARD}/unlock_protective_stop (5 s after it at the '
                    f'earliest), then press play or call {_DASHBOARD}/play')
        if safety in (SafetyMode.SAFEGUARD_STOP, SafetyMode.AUTOMATIC_MODE_SAFEGUARD_STOP):
            return ('the arm is in a safeguard stop: close the safeguard (its input on the '
                    'control box), then press play')
        if safety in (SafetyMode.SYSTEM_EMERGENCY_STOP, SafetyMode.ROBOT_EMERGENCY_STOP):
            return ('the emergency stop is pressed: release it, power the arm on and release '
                    'the brakes on the pendant, then press play')
        return (f'the safety mode is {_name(SafetyMode, safety)}: see the pendant\'s log, '
                f'then restart the safety ({_DASHBOARD}/restart_safety)')
    mode = state.robot_mode
    if mode is not None and mode != RobotMode.RUNNING:
        return (f'the robot is {_name(RobotMode, mode)}: power it on and release the brakes '
                f'on the pendant or call {_DASHBOARD}/power_on and {_DASHBOARD}/brake_release')
    if state.program_running is False:
        return (f'the robot program is not running: press play on the pendant or call '
                f'{_DASHBOARD}/play')
    if state.controller_running is False:
        return (f'{state.controller} is not running: start it with '
                f'/controller_manager/switch_controller')
    return ''
