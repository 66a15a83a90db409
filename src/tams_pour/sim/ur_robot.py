"""The UR control box as ur_robot_driver reports it: robot and safety mode, the External
Control program, the speed slider and the safety system's slow-down.

What the simulated arm's driver (``nodes/sim_arm``) publishes and answers comes from here:
``/ur_hardware_interface/robot_mode``, ``safety_mode`` (ur_dashboard_msgs),
``robot_program_running`` (std_msgs/Bool), ``/speed_scaling_factor`` (std_msgs/Float64), the
dashboard's std_srvs/Trigger services and ``set_speed_slider``. The rules are the UR's:

- the arm follows goals only while the robot is RUNNING, the safety mode NORMAL or REDUCED
  and the program running; its speed is the slider times the slow-down then, else 0;
- a protective stop stops the program; it can be unlocked 5 s after it happened at the
  earliest (the controller refuses before), and the program then needs ``play``;
- ``play`` needs a RUNNING robot in a normal safety mode; ``power_on`` leaves the robot IDLE,
  ``brake_release`` makes it RUNNING;
- the trajectory controller runs only while the program does (ur_robot_driver's
  controller_stopper stops it and starts it again).

The answers' wording follows the dashboard server's replies where they are short. Times in
seconds on the caller's clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..control.driver_state import MOVING_SAFETY, DriverState, RobotMode, SafetyMode

__all__ = ['URRobot', 'Answer', 'UNLOCK_AFTER']

#: s after a protective stop before the controller lets it be unlocked
UNLOCK_AFTER = 5.0


@dataclass(frozen=True)
class Answer:
    """A std_srvs/Trigger reply."""

    success: bool
    message: str


class URRobot:
    """The control box's state (module docstring); every change says whether the running
    motion must stop (``changed`` returns the reason once)."""

    def __init__(self) -> None:
        self.robot_mode = RobotMode.RUNNING
        self.safety_mode = SafetyMode.NORMAL
        self.program_running = True
        self.slider = 1.0
        self.slow_down = 1.0                 # the safety system's (a safeguard or reduced mode)
        self.controller_stopped = False      # by switch_controller
        self._stopped_at = -math.inf
        self._stop_reason = ''

    # -- what the driver publishes -----------------------------------------------------------

    def speed_scaling(self) -> float:
        """The factor the scaled controller applies (0 when the arm may not move)."""
        if not self.may_move():
            return 0.0
        return self.slider * self.slow_down

    def may_move(self) -> bool:
        return (self.robot_mode == RobotMode.RUNNING and self.safety_mode in MOVING_SAFETY
                and self.controller_running())

    def controller_running(self) -> bool:
        return self.program_running and not self.controller_stopped

    def state(self) -> DriverState:
        return DriverState(int(self.robot_mode), int(self.safety_mode), self.program_running,
                           self.controller_running())

    def take_stop_reason(self) -> str:
        """Why the running goal must end ('' if it need not); said once."""
        reason, self._stop_reason = self._stop_reason, ''
        return reason

    # -- events of the cell (the pendant, the safety system) ---------------------------------

    def protective_stop(self, now: float, cause: str = 'a collision was detected') -> None:
        self.safety_mode = SafetyMode.PROTECTIVE_STOP
        self._stopped_at = now
        self._stop_program(f'protective stop: {cause}')

    def set_slow_down(self, factor: float) -> None:
        if not 0.0 <= factor <= 1.0:
            raise ValueError(f'slow-down: must be within [0, 1], got {factor}')
        self.slow_down = factor

    def _stop_program(self, reason: str) -> None:
        if self.program_running:
            self._stop_reason = reason
        self.program_running = False

    def switch_controller(self, start: bool) -> None:
        """The trajectory controller started or stopped by the controller manager."""
        if not start and self.controller_running():
            self._stop_reason = 'the trajectory controller was stopped (switch_controller)'
        self.controller_stopped = not start

    # -- the dashboard and set_speed_slider --------------------------------------------------

    def set_speed_slider(self, fraction: float) -> bool:
        if not 0.0 <= fraction <= 1.0 or math.isnan(fraction):
            return False
        self.slider = fraction
        return True

    def play(self) -> Answer:
        if self.robot_mode != RobotMode.RUNNING:
            return Answer(False, f'Failed to execute: play (the robot is {self.robot_mode.name})')
        if self.safety_mode not in MOVING_SAFETY:
            return Answer(False, f'Failed to execute: play (safety mode '
                                 f'{self.safety_mode.name})')
        self.program_running = True
        return Answer(True, 'Starting program')

    def stop(self) -> Answer:
        self._stop_program('the robot program was stopped (dashboard stop)')
        return Answer(True, 'Stopped')

    def pause(self) -> Answer:
        self._stop_program('the robot program was paused (dashboard pause)')
        return Answer(True, 'Pausing program')

    def unlock_protective_stop(self, now: float) -> Answer:
        if self.safety_mode != SafetyMode.PROTECTIVE_STOP:
            return Answer(False, 'Failed to execute: unlock protective stop (no protective '
                                 'stop)')
        if now - self._stopped_at < UNLOCK_AFTER:
            return Answer(False, f'Cannot unlock protective stop until {UNLOCK_AFTER:.0f}s '
                                 f'after occurrence. Always inspect cause of protective stop '
                                 f'before unlocking')
        self.safety_mode = SafetyMode.NORMAL
        return Answer(True, 'Protective stop releasing')

    def power_off(self) -> Answer:
        self.robot_mode = RobotMode.POWER_OFF
        self._stop_program('the robot was powered off')
        return Answer(True, 'Powering off')

    def power_on(self) -> Answer:
        if self.robot_mode in (RobotMode.POWER_OFF, RobotMode.POWER_ON):
            self.robot_mode = RobotMode.IDLE
        return Answer(True, 'Powering on')

    def brake_release(self) -> Answer:
        if self.robot_mode in (RobotMode.POWER_OFF, RobotMode.POWER_ON, RobotMode.IDLE):
            self.robot_mode = RobotMode.RUNNING
        return Answer(True, 'Brake releasing')

    def close_safety_popup(self) -> Answer:
        return Answer(True, 'closing safety popup')
