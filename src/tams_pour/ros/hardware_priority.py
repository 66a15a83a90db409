"""The simulated hardware's scheduling priority.

What the simulated cell stands in for keeps its own clock: the UR's controller and the
sensors' and gripper's electronics are computers of their own, and ur_robot_driver runs its
RTDE thread in a real-time class where it may. On one host the simulated nodes share the
cores with the trajectory server, the tools and the tests (the joint states' gaps of 0.25 s
that failed CI runs were the arm node's own garbage collector, docs/results.md; the share of
the cores is the other half of keeping time). So each simulated device asks for a lower
nice value (a larger share of a contended core; not a real-time class, which a Python process
that is ever busy would turn into a stall of everything else). Where that is not permitted
(neither root nor CAP_SYS_NICE) it says so and runs as it is.

Call :func:`run_as_hardware` first in a node's ``main``, before ``rospy.init_node``: a nice
value on Linux belongs to a thread, and the threads rospy starts take their creator's.
"""
from __future__ import annotations

import os
import sys

__all__ = ['HARDWARE_NICE', 'run_as_hardware']

#: the nice value of a simulated device (the default of processes is 0, the least -20)
HARDWARE_NICE = -10


def run_as_hardware(name: str, nice: int = HARDWARE_NICE) -> bool:
    """Lower this thread's nice value to ``nice`` (never raise it); True once it is there.
    ``name`` names the node in the line printed when it is refused (stderr: rosout is not up
    yet)."""
    try:
        if os.getpriority(os.PRIO_PROCESS, 0) > nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        return True
    except PermissionError:
        print(f'{name}: runs at the normal priority (nice {nice}, as a device with a clock of '
              'its own, needs root or CAP_SYS_NICE)', file=sys.stderr)
        return False
