"""The simulated cell in one process, behind the protocols of :mod:`tams_pour.control.devices`.

:class:`SimulatedCell` steps the simulated UR5 (:class:`~tams_pour.sim.arm.
SimulatedArm`) and the liquid (:class:`~tams_pour.sim.plant.LiquidPlant` with its glass
scale and wrist sensor) on one simulated clock, in the arm's 8 ms steps: the joint states at
125 Hz, the wrist sensor at 100 Hz, the scale at its own rate, the driver's action status at
5 Hz. A goal reaches the arm ``transmission`` s after it is sent. The amount-pour sequence
(:class:`~tams_pour.control.sequence.AmountSequence`) runs on it unchanged: its
``clock.sleep`` is what steps the cell, so the whole pour is deterministic.

**Faults** (:class:`Injection`) are injected at exact times, ``after_flow`` s after liquid
first leaves the bottle (or ``at`` s on the clock): a scale that freezes, falls silent or reads
a share of the truth; a wrist sensor that falls silent or freezes; joint states that stop; the
server killed (its sleep raises :class:`ServerKilled`; the cell goes on under
:meth:`SimulatedCell.run_until`) or stopped for ``duration`` s (the world goes on meanwhile);
goals delayed by ``delay`` s on their way; the driver killed (the arm brakes and holds where it
is, as a UR does when its external control stops; nothing it is sent arrives) and back after
``duration`` s; a cancel; a protective stop (the arm brakes, the program stops, the goal is
preempted; unlocked and played when it ends); a safeguard slow-down of the arm's speed
scaling (:class:`~tams_pour.sim.ur_robot.URRobot`). :attr:`SimulatedCell.truth` logs what
really happened.

The world frame here is the arm's base frame. Masses kg, times s, forces N.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..arm.trajectory import JointTrajectory, check_goal
from ..control.amount import UPRIGHT_MARGIN
from ..control.devices import GoalReport, JointReading
from ..control.driver_state import SafetyMode, why_stopped
from ..control.payload import centre_acceleration
from ..control.preparation import mouths_in_base
from ..geometry.transforms import Array, pose_tilt, transform_from
from ..liquid.model import GlassGeometry
from ..planning.pourer import Pourer
from .arm import GoalRejected, SimulatedArm
from .plant import LiquidPlant, PlantParameters
from .ur_robot import UNLOCK_AFTER, URRobot

__all__ = ['Injection', 'SimulatedCell', 'ServerKilled', 'FAULT_KINDS', 'ARM_STEP']

ARM_STEP = 0.008             # s, the arm's 125 Hz
WRIST_PERIOD = 0.01          # s, the FT150's 100 Hz
STATUS_PERIOD = 0.2          # s, actionlib's status at 5 Hz
#: the spread (log) of a reading's arrival delay: through ROS on this 2-core host, the wrist
#: sensor's stamps against their arrival in the server had a median of 2-4 ms, 6-9 ms at the
#: 90th and 16-19 ms at the 99th percentile, up to 50 ms (docs/results.md, 2026-12-24)
ARRIVAL_SIGMA = 0.66
ARRIVAL_CAP = 0.06           # s

#: what :class:`Injection` can do
FAULT_KINDS = ('scale_frozen', 'scale_silent', 'scale_scaled', 'wrist_silent', 'wrist_frozen',
               'joints_stalled', 'server_killed', 'server_stopped', 'goal_delay',
               'driver_killed', 'cancel', 'protective_stop', 'speed_scaled')


class ServerKilled(BaseException):
    """The sequence's process is gone (``kill -9``): raised from its sleep, not caught by it
    (a BaseException, as a process that dies handles nothing)."""


@dataclass(frozen=True)
class Injection:
    """A fault of ``kind`` (:data:`FAULT_KINDS`) from ``after_flow`` s after liquid first
    leaves the bottle, or from ``at`` s on the clock, for ``duration`` s (inf: for good);
    ``factor`` of the truth the scale reads (scale_scaled, about its tare) or of the arm's
    speed (speed_scaled: a safeguard slow-down), ``delay`` s the goals take (goal_delay). A
    protective_stop is unlocked and the program played again when it ends (at least
    :data:`~tams_pour.sim.ur_robot.UNLOCK_AFTER` s: the controller refuses before)."""

    kind: str
    after_flow: float | None = 0.5
    at: float | None = None
    duration: float = math.inf
    factor: float = 0.5
    delay: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f'fault {self.kind!r}: not one of {", ".join(FAULT_KINDS)}')
        if (self.after_flow is None) == (self.at is None):
            raise ValueError(f'fault {self.kind}: give after_flow or at, not both')
        if not self.duration > 0 or not self.delay >= 0:
            raise ValueError(f'fault {self.kind}: duration and delay must be positive')
        if self.kind == 'protective_stop' and self.duration < UNLOCK_AFTER:
            raise ValueError(f'fault protective_stop: it can be unlocked {UNLOCK_AFTER} s after '
                             f'it at the earliest, not {self.duration} s')
        if self.kind == 'server_stopped' and math.isinf(self.duration):
            raise ValueError('fault server_stopped: give its duration (a process stopped for '
                             'good is server_killed)')


@dataclass
class Truth:
    """What really happened (the cell's log): per arm step ``t`` s, ``q`` (6,) rad, the
    mouth's tilt rad and the onset of what the bottle holds (rad), the glass's and the
    bottle's kg; the fault's clock time (nan before it) and the first flow's."""

    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    mouths: list = field(default_factory=list)
    tilt: list = field(default_factory=list)
    onset: list = field(default_factory=list)
    landed: list = field(default_factory=list)
    bottle: list = field(default_factory=list)      # kg the bottle holds
    fault_time: float = math.nan
    flow_start: float = math.nan
    goals_received: int = 0              # goals that reached a live driver
    goals_sent_to_dead: int = 0
    goals_refused_stopped: int = 0       # goals that reached a stopped controller
    goals_rejected: int = 0              # goals the arm's own check refused

    def upright_after(self, t: float, margin: float = UPRIGHT_MARGIN) -> float:
        """The first time (s) at ``t`` or later from which the bottle stays upright (its tilt
        ``margin`` below the onset of what it holds, the sequence's own measure); nan if it
        never does."""
        times, tilt, onset = (np.asarray(x) for x in (self.t, self.tilt, self.onset))
        upright = tilt <= onset - margin
        tilted = np.flatnonzero(~upright & (times >= t))
        if len(tilted) == 0:
            return float(times[np.searchsorted(times, t)]) if times[-1] >= t else math.nan
        k = tilted[-1] + 1
        return float(times[k]) if k < len(times) else math.nan

    def landed_at(self, t: float) -> float:
        k = int(np.searchsorted(self.t, t, side='right')) - 1
        return float(self.landed[max(k, 0)])


class _Port:
    def __init__(self, cell: SimulatedCell) -> None:
        self.cell = cell


class _ArmPort(_Port):
    """The :class:`~tams_pour.control.devices.Arm` of the simulated cell."""

    def latest(self) -> JointReading | None:
        return self.cell._joints[-1] if self.cell._joints else None

    def heartbeat(self) -> float:
        return self.cell._heartbeat

    def check(self, trajectory: JointTrajectory, start_state) -> None:
        cell = self.cell
        check_goal(trajectory, start_state, cell.arm.limits, cell.arm.joint_names)

    def send(self, trajectory: JointTrajectory, start: float, at: float | None = None) -> None:
        self.cell._send(('goal', trajectory, start))     # handed over at once: at is now

    def cancel(self) -> None:
        self.cell._send(('cancel', None, 0.0))

    def goal(self) -> GoalReport:
        return self.cell._report

    def stopped(self) -> str:
        return '' if self.cell._driver_dead else why_stopped(self.cell.robot.state())

    def transit(self) -> float:
        # a goal sent in one step is delivered at the first step its transmission has ended
        return math.ceil(self.cell.transmission / ARM_STEP - 1e-9) * ARM_STEP

    def speed_scaling(self) -> float:
        return self.cell.arm.speed_scaling(self.cell.t)

    def recorded(self) -> tuple[Array, Array, Array]:
        rows, self.cell._recorded = self.cell._recorded, []
        if not rows:
            return np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6))
        return (np.array([r.stamp for r in rows]), np.array([r.q for r in rows]),
                np.array([r.qd for r in rows]))


class _ScalePort(_Port):
    def readings_after(self, t: float) -> list[tuple[float, float]]:
        now = self.cell.t + 1e-9
        return [r for r in self.cell._scale if t < r[0] <= now]


class _WristPort(_Port):
    def readings_after(self, t: float) -> list[tuple[float, Array]]:
        now = self.cell.t + 1e-9
        return [r for r in self.cell._wrist if t < r[0] <= now]


class _ClockPort(_Port):
    def now(self) -> float:
        return self.cell.t

    def sleep(self, seconds: float) -> None:
        self.cell._sleep(seconds)


class SimulatedCell:
    """The arm, the liquid and their sensors on one clock (module docstring).

    Parameters
    ----------
    pourer : Pourer
        Its kinematics, tool and glass (``pourer.base2glass``) are the cell's.
    plant : PlantParameters
    fill : float, kg
        Liquid in the bottle.
    q_home : array, shape (6,), rad
        The arm at rest.
    spout : bool
    transmission : float, s
        From sending a goal to its arrival at the driver.
    injections : sequence of Injection
    arrival : float, s
        The median delay of a scale or wrist reading on its way to the server, which stamps
        it on arrival (0: none). Drawn log-normal (:data:`ARRIVAL_SIGMA`) with ``seed``: what a
        Python node's callbacks see through ROS on a loaded host.
    seed : int
    """

    def __init__(self, pourer: Pourer, plant: PlantParameters, fill: float, q_home: Array,
                 spout: bool = False, transmission: float = 0.005,
                 injections=(), arrival: float = 0.0, seed: int = 0) -> None:
        cell = pourer.cell
        self.pourer = pourer
        self.arm = SimulatedArm(cell.joint_names, cell.limits, q_home)
        self.liquid = LiquidPlant(cell.bottle, GlassGeometry.of(pourer.base2glass, cell.glass),
                                  plant, fill, spout)
        # the wrist sensor reads in its own frame, as the FT150's driver publishes
        self.sensor_frame = cell.frame('ft150')
        tool2sensor = (np.linalg.inv(pourer.kin.fk(q_home, pourer.tool))
                       @ pourer.kin.fk(q_home, self.sensor_frame))
        self.sensor2centre = (np.linalg.inv(tool2sensor) @ pourer.tool2mouth @ transform_from(
            np.eye(3), [0, 0, -cell.bottle.height / 2]))[:3, 3]
        # zeroed with the gripper empty before the session, as the lab does: the zero's noise
        # stays as a bias (about 0.02 N an axis)
        self.liquid.wrench(pourer.kin.fk(q_home, self.sensor_frame), self.sensor2centre, False)
        self.liquid.force_torque.zero()
        self.transmission = transmission
        self.arrival = arrival
        self._delays = np.random.default_rng(seed)
        self.injections = list(injections)
        self.t = 0.0
        self.truth = Truth()
        self._scale_period = 1.0 / plant.scale.rate
        self._next = {'scale': self._scale_period, 'wrist': WRIST_PERIOD,
                      'status': STATUS_PERIOD}
        self._joints: list[JointReading] = []
        self._recorded: list[JointReading] = []
        self._scale: list[tuple[float, float]] = []
        self._wrist: list[tuple[float, Array]] = []
        self._heartbeat = -math.inf
        self._report = GoalReport('lost')
        self._pending: list[tuple[float, tuple, float]] = []    # (arrival, message, sent)
        self._driver_dead = False
        self.robot = URRobot()
        self._injected_stop = False          # a protective_stop injection holds the arm
        self._scaling = 1.0                  # the factor last applied to the arm
        self._stopped_once = False
        self._frozen_force: Array | None = None
        self._frozen_scale: float | None = None
        self._tare = float(self.liquid.scale.reading())
        self.cancel_requested = False
        self.wall_cycles: list[tuple[float, float]] = []      # (clock s, wall s computing)
        self._woke = time.perf_counter()
        self.arm_port, self.scale_port = _ArmPort(self), _ScalePort(self)
        self.wrist_port, self.clock = _WristPort(self), _ClockPort(self)
        self._record_joints()
        self._publish_status()

    # -- faults -------------------------------------------------------------------------------

    def _active(self, kind: str, t: float | None = None) -> Injection | None:
        t = self.t if t is None else t
        for injection in self.injections:
            if injection.kind != kind:
                continue
            begin = self._begin(injection)
            if begin <= t < begin + injection.duration:
                return injection
        return None

    def _begin(self, injection: Injection) -> float:
        if injection.at is not None:
            return injection.at
        if math.isnan(self.truth.flow_start) or injection.after_flow is None:
            return math.inf
        return self.truth.flow_start + injection.after_flow

    def fault_time(self) -> float:
        """When the first injection began (s; nan before it)."""
        times = [self._begin(i) for i in self.injections]
        first = min(times, default=math.inf)
        return first if first <= self.t else math.nan

    def cancelled(self) -> bool:
        """The caller's cancel (a 'cancel' injection, or :attr:`cancel_requested`)."""
        return self.cancel_requested or self._active('cancel') is not None

    # -- the protocols' side ------------------------------------------------------------------

    def _send(self, message: tuple) -> None:
        delayed = self._active('goal_delay')
        delay = self.transmission + (delayed.delay if delayed else 0.0)
        self._pending.append((self.t + delay, message, self.t))
        if message[0] == 'goal':
            self._report = GoalReport('pending', sent=self.t)

    def _sleep(self, seconds: float) -> None:
        now = time.perf_counter()
        self.wall_cycles.append((self.t, now - self._woke))
        end = self.t + max(seconds, 0.0)
        if self._active('server_killed', end) is not None:
            killed = self._begin(next(i for i in self.injections if i.kind == 'server_killed'))
            self.run_until(max(killed, self.t))
            raise ServerKilled(f'the server was killed at {killed:.3f} s')
        stop = self._active('server_stopped', end)
        if stop is not None and not self._stopped_once:
            self._stopped_once = True
            end = self._begin(stop) + stop.duration
        self.run_until(end)
        self._woke = time.perf_counter()

    def run_until(self, end: float) -> None:
        """Step the cell to ``end`` s (the arm's 8 ms steps)."""
        while self.t < end - 1e-9:
            self._step()

    # -- one step -------------------------------------------------------------------------------

    def _step(self) -> None:
        state = self.arm.state(self.t)
        mouth = mouths_in_base(self.pourer, state.q)[0]
        self._log(state, mouth)            # the pose the liquid has over the step
        was, load_cell = self.liquid.fill, self.liquid.scale.filtered
        self.liquid.advance(self.t + ARM_STEP, mouth)
        self.t = round(self.t + ARM_STEP, 9)
        if self.liquid.fill < was and math.isnan(self.truth.flow_start):
            self.truth.flow_start = self.t
        self._robot_events()
        self._deliver()
        self._driver_faults()
        if not self._driver_dead and self._active('joints_stalled') is None:
            self._record_joints()
        # a reading is taken in the step its period falls in (the scale's on its own clock,
        # the load cell between the step's ends), stamped when it arrives
        while self.t >= self._next['wrist'] - 1e-9:
            self._wrist_reading(self._arrival(self.t))
            self._next['wrist'] += WRIST_PERIOD
        while self.t >= self._next['scale'] - 1e-9:
            taken = self._next['scale']
            share = min(max(1.0 - (self.t - taken) / ARM_STEP, 0.0), 1.0)
            filtered = load_cell + share * (self.liquid.scale.filtered - load_cell)
            self._scale_reading(self._arrival(taken), filtered)
            self._next['scale'] += self._scale_period
        while self.t >= self._next['status'] - 1e-9:
            if not self._driver_dead:
                self._publish_status()
            self._next['status'] += STATUS_PERIOD

    def _arrival(self, taken: float) -> float:
        """The stamp of a reading taken at ``taken`` s: its arrival at the server (not before
        the step it was taken in ends)."""
        if self.arrival <= 0:
            return max(taken, self.t)
        delay = self.arrival * math.exp(ARRIVAL_SIGMA * self._delays.standard_normal())
        return max(taken + min(delay, ARRIVAL_CAP), self.t)

    def _reading(self) -> JointReading:
        state = self.arm.state(self.t)
        return JointReading(self.t, state.q, state.qd)

    def _record_joints(self) -> None:
        reading = self._reading()
        self._joints.append(reading)
        del self._joints[:-4]
        self._recorded.append(reading)

    def _publish_status(self) -> None:
        self._heartbeat = self.t
        if self._report.state == 'active' and not self.arm.moving(self.t):
            self._report = GoalReport('succeeded', sent=self._report.sent,
                                      accepted=self._report.accepted)

    def _deliver(self) -> None:
        due = [p for p in self._pending if p[0] <= self.t + 1e-9]
        self._pending = [p for p in self._pending if p[0] > self.t + 1e-9]
        for _, (kind, trajectory, start), sent in due:
            if self._driver_dead:
                self.truth.goals_sent_to_dead += 1
                continue
            if kind == 'cancel':
                self.arm.stop(self.t)
                self._report = GoalReport('canceled', sent=self._report.sent,
                                          accepted=self._report.accepted)
                continue
            self.truth.goals_received += 1
            if not self.robot.controller_running():
                self.truth.goals_refused_stopped += 1
                self._report = GoalReport('rejected', "Can't accept new action goals. "
                                          'Controller is not running.', sent=sent)
                continue
            try:
                self.arm.execute(self.arm.joint_names, trajectory, start or self.t, self.t)
            except GoalRejected as err:
                self.truth.goals_rejected += 1
                self._report = GoalReport('rejected', err.reason, sent=sent)
                continue
            self._report = GoalReport('active', sent=sent, accepted=self.t)

    def _robot_events(self) -> None:
        """The control box: a protective stop (unlocked and played again when it ends), a
        safeguard slow-down; a stop ends the running goal as the driver does (preempted, no
        reason of its own) and brakes the arm."""
        robot = self.robot
        stop = self._active('protective_stop')
        if stop is not None and robot.safety_mode != SafetyMode.PROTECTIVE_STOP:
            robot.protective_stop(self.t)
            self._injected_stop = True
        elif stop is None and self._injected_stop:
            self._injected_stop = not robot.unlock_protective_stop(self.t).success
            robot.play()
        robot.set_slow_down(min((i.factor for i in self.injections if i.kind == 'speed_scaled'
                                 and self._begin(i) <= self.t < self._begin(i) + i.duration),
                                default=1.0))
        if robot.take_stop_reason():
            self.arm.stop(self.t)
            if self._report.state in ('pending', 'active'):
                self._report = GoalReport('canceled', sent=self._report.sent,
                                          accepted=self._report.accepted)
        factor = robot.speed_scaling()
        if factor != self._scaling:
            self._scaling = factor
            self.arm.set_speed_scaling(self.t, factor)

    def _driver_faults(self) -> None:
        dead = self._active('driver_killed') is not None
        if dead and not self._driver_dead:
            self.arm.stop(self.t)              # external control stopped: brake and hold
            self._report = GoalReport('lost', 'the driver went away', sent=self._report.sent)
        elif not dead and self._driver_dead:
            self._report = GoalReport('lost', 'the driver restarted')
        self._driver_dead = dead

    def _wrist_reading(self, stamp: float) -> None:
        if self._active('wrist_silent') is not None:
            return
        frozen = self._active('wrist_frozen')
        if frozen is not None and self._frozen_force is not None:
            self._wrist.append((stamp, self._frozen_force))
            return
        state = self.arm.state(self.t)
        world2sensor = self.pourer.kin.fk(state.q, self.sensor_frame)
        acceleration = centre_acceleration(self._centres, state.q, state.qd, state.qdd)
        force = self.liquid.wrench(world2sensor, self.sensor2centre, True, acceleration)[0]
        if frozen is not None:
            self._frozen_force = force
        self._wrist.append((stamp, force))
        del self._wrist[:-400]

    def _centres(self, q: Array) -> Array:
        """The bottle's centre (k, 3) m in the base frame at joint positions ``q`` (k, 6)."""
        base2sensor = self.pourer.kin.fk(q, self.sensor_frame)
        return base2sensor[:, :3, :3] @ self.sensor2centre + base2sensor[:, :3, 3]

    def _scale_reading(self, stamp: float, filtered: float) -> None:
        value = float(self.liquid.scale.reading(filtered))
        if self._active('scale_silent') is not None:
            return
        if self._active('scale_frozen') is not None:
            if self._frozen_scale is None:
                self._frozen_scale = self._scale[-1][1] if self._scale else value
            value = self._frozen_scale
        scaled = self._active('scale_scaled')
        if scaled is not None:
            value = self._tare + (value - self._tare) * scaled.factor
        self._scale.append((stamp, value))
        del self._scale[:-200]

    def _log(self, state, mouth: Array) -> None:
        truth, liquid = self.truth, self.liquid
        truth.t.append(self.t)
        truth.q.append(state.q)
        truth.qd.append(state.qd)
        truth.mouths.append(mouth)
        truth.tilt.append(float(pose_tilt(mouth)))
        model = liquid.model
        truth.onset.append(model.onset_tilt(liquid.fill / model.liquid.density))
        truth.landed.append(liquid.landed)
        truth.bottle.append(liquid.fill)
        if math.isnan(truth.fault_time):
            truth.fault_time = self.fault_time()
