"""What the amount-pour sequence needs of the cell: small protocols for the arm, the sensors and
the clock.

:class:`~tams_pour.control.sequence.AmountSequence` talks to the cell only through these.
The ROS adapters (:mod:`tams_pour.ros.amount_service`) implement them on the real drivers'
topics and actions; the in-process cell (:mod:`tams_pour.sim.cell`) on the
simulated arm and liquid, where faults are injected at exact times. So the same sequence, with
the same watchdogs, runs on both.

Every stamp is on the sequence's clock (:class:`Clock`, seconds): ROS time through ROS, the
simulated time in process. A sensor reading's stamp is when it was received (a scale on a
serial line has no stamp of its own, and a reading that arrives late is late for the
controller too).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ..arm.trajectory import JointTrajectory
from ..geometry.transforms import Array

__all__ = ['Clock', 'Arm', 'Scale', 'Wrist', 'JointReading', 'GoalReport', 'GOAL_STATES']

#: the states of the goal sent last, as actionlib names them (lower case)
GOAL_STATES = ('pending', 'active', 'succeeded', 'canceled', 'rejected', 'aborted', 'lost')


class Clock(Protocol):
    def now(self) -> float:
        """Seconds on the cell's clock."""
        ...

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` pass (in process: the cell steps on)."""
        ...


@dataclass(frozen=True)
class JointReading:
    """A joint state: ``stamp`` s, positions ``q`` (6,) rad, velocities ``qd`` (6,) rad/s."""

    stamp: float
    q: Array
    qd: Array


@dataclass(frozen=True)
class GoalReport:
    """The arm driver's word on the goal sent last: ``state`` one of :data:`GOAL_STATES`,
    ``text`` its reason (refusals and aborts), ``sent`` and ``accepted`` s on the clock
    (``accepted`` nan until the driver has said so)."""

    state: str
    text: str = ''
    sent: float = float('nan')
    accepted: float = float('nan')


class Arm(Protocol):
    """A FollowJointTrajectory driver with its joint states (ur_robot_driver's
    scaled_pos_joint_traj_controller and /joint_states, or the simulated arm)."""

    def latest(self) -> JointReading | None:
        """The newest joint state (None before the first)."""
        ...

    def heartbeat(self) -> float:
        """When the driver last showed it is alive (its action status), s; -inf never."""
        ...

    def check(self, trajectory: JointTrajectory,
              start_state: tuple[Array, Array, Array]) -> None:
        """Raise :class:`~tams_pour.errors.TrajectoryRefused` if the motion from
        ``start_state`` (q, qd, qdd (6,)) through ``trajectory`` breaks a limit."""
        ...

    def send(self, trajectory: JointTrajectory, start: float, at: float | None = None) -> None:
        """Send a checked goal whose points start at ``start`` s (it replaces the running goal
        from there; 0: at once), stamped for its arrival at ``at`` s (None: now). A scaled
        controller takes a stamp's lead at the goal's arrival, so an adapter that hands the
        goal over later than ``at`` (its message built first) stamps it ``(1 - f)`` of that
        delay later."""
        ...

    def cancel(self) -> None:
        """Cancel every goal: the driver brakes within its limits."""
        ...

    def goal(self) -> GoalReport:
        """The state of the goal sent last."""
        ...

    def stopped(self) -> str:
        """Why the arm may not move now, with what to do ('' when it may): a protective
        stop, the robot program not running, the trajectory controller stopped, the robot
        not powered (ur_robot_driver's status topics; the speed scaling is not a stop)."""
        ...

    def transit(self) -> float:
        """How long a goal takes to reach the driver (s): a scaled controller takes a goal's
        stamp on its clock at arrival, so on a slowed arm a goal must be stamped that much
        of (1 - f) later."""
        ...

    def speed_scaling(self) -> float:
        """The factor the arm's scaled controller applies to trajectory time now (0..1;
        ``/speed_scaling_factor``; 1 where the driver does not say)."""
        ...

    def recorded(self) -> tuple[Array, Array, Array]:
        """Every joint state since the last call: stamps (k,) s, q and qd (k, 6)."""
        ...


class Scale(Protocol):
    """The glass scale (kg)."""

    def readings_after(self, t: float) -> list[tuple[float, float]]:
        """(stamp s, kg) of the readings received after ``t``, oldest first (strictly: a
        ROS stamp near 1.8e9 s has 0.2 us steps, so ``t`` plus a nanosecond is ``t``)."""
        ...


class Wrist(Protocol):
    """The wrist force-torque sensor, the gripper calibrated out (N, in its own frame)."""

    def readings_after(self, t: float) -> list[tuple[float, Array]]:
        """(stamp s, force (3,) N) of the readings received after ``t``, oldest first."""
        ...
