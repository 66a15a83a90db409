"""The Robotiq 3-finger gripper's registers (robotiq_3f_gripper_articulated_msgs), without ROS.

The gripper's driver (ros-industrial ``robotiq_3f_gripper_control``) publishes the input
registers on ``Robotiq3FGripperRobotInput`` and writes the output registers it receives on
``Robotiq3FGripperRobotOutput``, as the manual names them: ``rACT`` activates, ``rMOD`` the
grasping mode (0 basic), ``rGTO`` goes to the requested position ``rPRA`` (0 open .. 255
closed) at speed ``rSPA`` and force ``rFRA``; the gripper answers ``gIMC`` (3: activated and
its mode set), ``gSTA`` (0 moving, 1 or 2: one, two or all fingers stopped on an object, 3 at
the requested position), ``gDTA/B/C`` per finger (2: stopped on an object while closing),
``gPRA`` the request it took, ``gPOA`` where finger A is, ``gFLT`` a fault code.
:func:`command` and :func:`status_of` are the adapter's (``nodes/robotiq_3f_adapter``) and
the simulated gripper's (``nodes/sim_gripper``) shared reading of them.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ['OUTPUTS', 'FAULTS', 'DELAYED', 'command', 'reset', 'GripperStatus', 'status_of']

#: the output registers, in the message's order
OUTPUTS = ('rACT', 'rMOD', 'rGTO', 'rATR', 'rGLV', 'rICF', 'rICS', 'rPRA', 'rSPA', 'rFRA',
           'rPRB', 'rSPB', 'rFRB', 'rPRC', 'rSPC', 'rFRC', 'rPRS', 'rSPS', 'rFRS')

#: gFLT: the manual's fault codes
FAULTS = {
    0x05: 'action delayed: the activation (reactivation) must complete first',
    0x06: 'action delayed: the mode change must complete first',
    0x07: 'the activation bit must be set before an action (rACT)',
    0x09: 'the communication chip is not ready (booting?)',
    0x0A: 'changing mode fault: interference on the scissor axis (under 20 s)',
    0x0B: 'automatic release in progress',
    0x0D: 'activation fault: check that nothing interferes with the fingers',
    0x0E: 'changing mode fault: interference on the scissor axis (over 20 s)',
    0x0F: 'automatic release completed: reset and activate again',
}

CLOSED, OPEN = 255, 0
#: the faults that only say an action waits for the activation or a mode change
DELAYED = (FAULTS[0x05], FAULTS[0x06])


def command(close: bool, speed: int = 255, force: int = 150) -> dict[str, int]:
    """The output registers that activate (if needed), keep the basic mode and go to closed or
    open."""
    for name, value in (('speed', speed), ('force', force)):
        if not 0 <= value <= 255:
            raise ValueError(f'gripper {name}: a register is 0..255, got {value}')
    registers = dict.fromkeys(OUTPUTS, 0)
    registers.update(rACT=1, rMOD=0, rGTO=1, rPRA=CLOSED if close else OPEN, rSPA=speed,
                     rFRA=force)
    return registers


def reset() -> dict[str, int]:
    """All output registers 0: the reset before an activation."""
    return dict.fromkeys(OUTPUTS, 0)


@dataclass(frozen=True)
class GripperStatus:
    """The input registers read: activated, moving, the request taken, an object held."""

    activated: bool
    activating: bool           # gACT set: the activation is under way or done
    moving: bool
    requested: int
    on_object: bool
    at_request: bool
    fault: str                 # '' none, else the manual's reason

    def done(self, requested: int) -> bool:
        """The fingers stopped after taking ``requested`` (on an object or there)."""
        return (self.requested == requested and not self.moving
                and (self.on_object or self.at_request))


def status_of(registers) -> GripperStatus:
    """Read an input message (anything with the ``g...`` attributes)."""
    fault = int(registers.gFLT)
    fault_text = '' if fault == 0 else FAULTS.get(fault, f'fault code 0x{fault:02X}')
    fingers = (int(registers.gDTA), int(registers.gDTB), int(registers.gDTC))
    return GripperStatus(
        activated=int(registers.gACT) == 1 and int(registers.gIMC) == 3,
        activating=int(registers.gACT) == 1,
        moving=int(registers.gSTA) == 0 and int(registers.gGTO) == 1,
        requested=int(registers.gPRA),
        on_object=int(registers.gSTA) in (1, 2) or 2 in fingers,
        at_request=int(registers.gSTA) == 3,
        fault=fault_text)
