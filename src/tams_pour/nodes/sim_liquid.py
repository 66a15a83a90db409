"""Simulated liquid, glass scale and wrist force-torque sensor of the cell (thesis 4.2, 8.3.1).

Integrates :class:`tams_pour.sim.plant.LiquidPlant` along the bottle mouth's pose
while the fingers hold the bottle, and publishes what a real lab's drivers would. The pose
comes from the arm's ``/joint_states`` through the cell's kinematics and the grasp (the held
bottle moves with the tool; the plant steps on the arm's own states), the glass and the arm's
base stand where the cell description puts them. Each tick integrates the time since the last
in the arm's 8 ms steps along the stamped joint states (a late tick is physical, not one step at
the last pose). (Its ticks take about 15 % of a core;
the whole core it took before was OpenBLAS spinning, see :mod:`tams_pour.nodes`.)

- ``~scale_topic`` (``/glass_scale/weight``, ``std_msgs/Float64``, kg): the scale under the
  glass, at its rate (10 Hz), lagged, rounded to 0.1 g;
- ``~wrench_topic`` (``/robotiq_ft_wrench``, ``geometry_msgs/WrenchStamped`` in the sensor's
  frame, as robotiq_ft_sensor's ``rq_sensor`` names it): the FT150's reading of the held
  bottle and liquid (the gripper calibrated out: zeroed empty before the session), m (g - a)
  with a the bottle's centre's acceleration by the last two joint states' velocities;
- ``~ft_accessor`` (``/robotiq_ft_sensor_acc``, ``robotiq_ft_sensor/sensor_accessor``, the
  driver's service): ``COMMAND_SET_ZERO`` (or the old string ``SET ZRO``/``SET_ZRO``) zeroes
  the sensor at its present load; the serial number, firmware and production year answer too;
- ``/sim_cell/liquid`` (``tams_pour/LiquidState``, 25 Hz): the ground truth, for tests and
  tables only.

With ``~rack`` (false) the cell's bottles are the rack's (``config/cell.yaml``), each holding
``initial_fill`` g of its slot's liquid with that liquid's nominal physics: the plant pours
from the bottle ``/sim_cell/held_bottle`` (``std_msgs/String``, sim_gripper's) names, the glass,
its scale and the wrist sensor shared.

Service ``/sim_cell/set_liquid`` (``tams_pour/SetLiquid``): set the bottle's fill, empty the
glass, put the pour spout on or off (tests and tuning only).

Parameters (private; the plant's physics, independent of what the controller believes):
rate (Hz, 125), scale_topic, wrench_topic, ft_accessor, initial_fill (g, 500), spout (false),
plant/discharge_coefficient, plant/glug_coefficient, plant/viscosity_factor,
plant/density (kg/m^3), plant/bottle_empty_mass, plant/glass_empty_mass (kg; defaults the
database's), plant/scale_lag (s, 0.25), plant/scale_noise (kg), plant/ft_noise (N),
plant/ft_bias (3 N), plant/seed; cell_config, bottles_config. The density and the viscosity
factor default to the liquid table's for the cell's ``bottle/liquid`` (another liquid's, and
the bottle holds that liquid while the controller believes the cell's:
``pour_amount_batch --liquid-plant NAME``).
"""
from __future__ import annotations

import collections
import dataclasses
import threading

import numpy as np
import rospy
from geometry_msgs.msg import WrenchStamped
from robotiq_ft_sensor.srv import (
    sensor_accessor,
    sensor_accessorRequest,
    sensor_accessorResponse,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from tams_pour.msg import LiquidState
from tams_pour.srv import SetLiquid, SetLiquidResponse

from ..arm.kinematics import UR5Kinematics
from ..cell.config import Bottle, Cell
from ..cell.gripper import FingerGeometry, grasp_transform
from ..cell.rack import load_rack
from ..cell.tree import cell_tree
from ..control.payload import centre_acceleration
from ..geometry.transforms import Array, transform_from
from ..liquid.model import GlassGeometry, LiquidParameters
from ..planning.safety import bottle_held
from ..ros.hardware_priority import run_as_hardware
from ..ros.params import load_cell_from_params, param
from ..sim.plant import LiquidPlant, PlantParameters

Accessor = sensor_accessorRequest
#: the driver's answers to its identity commands (a simulated sensor's)
IDENTITY = {Accessor.COMMAND_GET_SERIAL_NUMBER: 'SIMFT150', Accessor.COMMAND_GET_FIRMWARE_VERSION:
            'sim_liquid', Accessor.COMMAND_GET_PRODUCTION_YEAR: '2018'}
#: the old string commands (rq_sensor's ``command`` field)
COMMANDS = {'SET ZRO': Accessor.COMMAND_SET_ZERO, 'GET SNU': Accessor.COMMAND_GET_SERIAL_NUMBER,
            'GET FWV': Accessor.COMMAND_GET_FIRMWARE_VERSION,
            'GET PYE': Accessor.COMMAND_GET_PRODUCTION_YEAR}


@dataclasses.dataclass(frozen=True)
class RackBottle:
    """A bottle of the rack in the simulated cell: what it is and holds."""

    bottle: Bottle
    liquid: LiquidParameters
    liquid_name: str
    fill: float                   # kg
    spout: bool = False


def rack_bottles(cell: Cell, fill: float) -> dict[str, RackBottle]:
    """The rack's bottles by their frames (:attr:`~tams_pour.cell.rack.RackSlot.bottle_frame`),
    each with the nominal physics of its slot's liquid and ``fill`` kg."""
    return {slot.bottle_frame: RackBottle(slot.bottle, LiquidParameters().of(slot.liquid),
                                              slot.liquid.name, fill, slot.spout)
            for slot in load_rack(cell).slots}


def read_plant_parameters(cell: Cell) -> PlantParameters:
    """``~plant/*`` into the typed record (defaults: the model's nominal values for the cell's
    liquid, glass and bottle of the database)."""
    base = PlantParameters.nominal(cell)
    coefficients = dataclasses.replace(base.liquid, **{
        name: param(f'plant/{name}', getattr(base.liquid, name))
        for name in ('discharge_coefficient', 'glug_coefficient', 'viscosity_factor',
                     'density', 'inclination_gain', 'air_gap_coefficient')})
    scale = dataclasses.replace(base.scale, lag=param('plant/scale_lag', base.scale.lag),
                                noise=param('plant/scale_noise', base.scale.noise))
    bias = [float(x) for x in param('plant/ft_bias', list(base.force_torque.bias))]
    if len(bias) != 3:
        raise SystemExit(f'sim_liquid: ~plant/ft_bias: expected 3 forces (N), got {bias}')
    force_torque = dataclasses.replace(base.force_torque,
                                       noise=param('plant/ft_noise', base.force_torque.noise),
                                       bias=(bias[0], bias[1], bias[2]))
    empty = rospy.get_param('~plant/bottle_empty_mass', None)
    return PlantParameters(coefficients, scale, force_torque,
                           None if empty is None else float(empty),
                           param('plant/glass_empty_mass', base.glass_empty_mass),
                           param('plant/seed', base.seed))


class SimLiquidNode:
    def __init__(self, cell: Cell, parameters: PlantParameters) -> None:
        self.cell = cell
        self.world = cell.world_frame
        self.sensor_frame = cell.frame('ft150')
        self.fingers = FingerGeometry.from_cell(cell)
        self.finger_joints = list(cell.gripper.finger.joints)
        self._angles: dict[str, float] = {}
        tree = cell_tree(cell)
        self.kin = UR5Kinematics.from_cell(cell, tree)
        self.world2base = tree.fixed_transform(self.world, cell.base_frame)
        self.tool2mouth = grasp_transform(cell.bottle)
        self.tool2sensor = tree.fixed_transform(cell.tool_frame, self.sensor_frame)
        self.arm_joints = list(cell.joint_names)
        self._q: Array | None = None
        # the arm's stamped states, so that a tick that comes late (a loaded machine, a stall)
        # integrates the poses the arm really had, not the last one for the whole gap
        self._history: collections.deque[tuple[float, Array]] = collections.deque(maxlen=4000)
        # the last two (stamp, q, q') with velocities: the bottle's acceleration on the wrist
        self._motion: collections.deque[tuple[float, Array, Array]] = collections.deque(maxlen=2)
        world2glass = tree.fixed_transform(self.world, cell.frame('glass'))
        fill = param('initial_fill', 500.0) / 1000
        # the rack's bottles (~rack): each its own liquid and fill, the plant pours from the
        # one sim_gripper says is held
        self.rack = rack_bottles(cell, fill) if param('rack', False) else {}
        self.current = next(iter(self.rack), cell.bottle_mount.frame)
        bottle = self.rack[self.current].bottle if self.rack else cell.bottle
        self.plant = LiquidPlant(bottle, GlassGeometry.of(world2glass, cell.glass),
                                 parameters, fill, spout=param('spout', False))
        if self.rack:
            self._take(self.current)
        self.held_sub = rospy.Subscriber('/sim_cell/held_bottle', String, self._on_held,
                                         queue_size=5)
        self.plant.time = rospy.get_time()
        self._lock = threading.Lock()
        self._sensor2centre: Array | None = None
        self._next_scale = self._next_wrench = self._next_state = 0.0
        self.scale_pub = rospy.Publisher(param('scale_topic', '/glass_scale/weight'), Float64,
                                         queue_size=10)
        self.wrench_pub = rospy.Publisher(param('wrench_topic', '/robotiq_ft_wrench'),
                                          WrenchStamped, queue_size=10)
        self.state_pub = rospy.Publisher('/sim_cell/liquid', LiquidState, queue_size=10)
        self.joint_sub = rospy.Subscriber('/joint_states', JointState, self._on_joints,
                                          queue_size=20)
        self.service = rospy.Service('/sim_cell/set_liquid', SetLiquid, self.on_set)
        self.accessor = rospy.Service(param('ft_accessor', '/robotiq_ft_sensor_acc'),
                                      sensor_accessor, self.on_accessor)
        self.timer = rospy.Timer(rospy.Duration(1.0 / param('rate', 125.0)), self.on_tick)
        rospy.loginfo('sim_liquid: %.0f g in the bottle, glass at %s', self.plant.fill * 1000,
                      world2glass[:3, 3].round(3).tolist())

    def _on_joints(self, msg: JointState) -> None:
        for name, angle in zip(msg.name, msg.position):
            if name in self.finger_joints:
                self._angles[name] = angle
        index = {n: i for i, n in enumerate(msg.name)}
        if all(n in index for n in self.arm_joints):
            self._q = np.array([msg.position[index[n]] for n in self.arm_joints])
            stamp = msg.header.stamp.to_sec()
            with self._lock:
                self._history.append((stamp, self._q))
                if len(msg.velocity) == len(msg.name):
                    self._motion.append((stamp, self._q, np.array(
                        [msg.velocity[index[n]] for n in self.arm_joints])))

    def held(self) -> bool:
        angles = [self._angles.get(n) for n in self.finger_joints]
        return all(a is not None for a in angles) and bottle_held(
            np.array(angles, dtype=float), self.fingers, self.plant.bottle.body_radius)

    def _on_held(self, msg: String) -> None:
        """sim_gripper's held bottle: a rack bottle taken is the one the plant pours from."""
        if msg.data in self.rack and msg.data != self.current:
            with self._lock:
                self.rack[self.current] = dataclasses.replace(self.rack[self.current],
                                                              fill=self.plant.fill)
                try:
                    self._take(msg.data)
                except ValueError as err:
                    rospy.logerr('sim_liquid: %s took %s: %s', msg.data, self.current, err)
                    return
            rospy.loginfo('sim_liquid: pouring from %s (%s, %.0f g)', msg.data,
                          self.rack[msg.data].liquid_name, self.plant.fill * 1000)

    def _take(self, name: str) -> None:
        held = self.rack[name]
        self.plant.take_bottle(held.bottle, held.liquid, held.fill, held.bottle.empty_mass,
                               held.spout)
        self.tool2mouth = grasp_transform(held.bottle)
        self.current = name

    def on_set(self, request) -> SetLiquidResponse:
        with self._lock:
            try:
                if request.spout >= 0:
                    self.plant.set_spout(bool(request.spout))
                if request.bottle_fill >= 0:
                    self.plant.set_fill(request.bottle_fill / 1000)
                if request.empty_glass:
                    self.plant.empty_glass()
            except ValueError as err:
                return SetLiquidResponse(success=False, message=str(err),
                                         bottle_fill=self.plant.fill * 1000,
                                         glass=self.plant.landed * 1000)
            return SetLiquidResponse(success=True, message='set',
                                     bottle_fill=self.plant.fill * 1000,
                                     glass=self.plant.landed * 1000)

    def on_accessor(self, request) -> sensor_accessorResponse:
        """The FT150 driver's accessor: zero, or say who the sensor is."""
        command = request.command_id or COMMANDS.get(
            request.command.strip().upper().replace('_', ' '), 0)
        if command == Accessor.COMMAND_SET_ZERO:
            with self._lock:
                try:
                    self.plant.force_torque.zero()
                except ValueError as err:
                    return sensor_accessorResponse(success=False, res=str(err))
            rospy.loginfo('sim_liquid: the wrist sensor zeroed at its present load')
            return sensor_accessorResponse(success=True, res='Done')
        if command in IDENTITY:
            return sensor_accessorResponse(success=True, res=IDENTITY[command])
        return sensor_accessorResponse(
            success=False, res=f'unknown command (command_id {request.command_id}, command '
                               f'{request.command!r}): 1, 2, 4 or 8 (SET_ZERO)')

    def on_tick(self, event) -> None:
        now = rospy.get_time()
        if self._q is None:
            rospy.logwarn_throttle(5.0, 'sim_liquid: no arm joint states yet')
            return
        world2tool = self.world2base @ self.kin.fk(self._q, self.cell.tool_frame)
        world2mouth = world2tool @ self.tool2mouth
        world2sensor = world2tool @ self.tool2sensor
        held = self.held()
        with self._lock:
            plant = self.plant
            was_time, was_load = plant.time, plant.scale.filtered
            self._integrate(now, held)
            stamp = rospy.Time.from_sec(now)
            if now >= self._next_scale:
                # on the scale's own clock: the load cell at the reading's time (a late timer
                # tick neither shifts the next reading nor ages this one)
                period, taken = 1.0 / plant.parameters.scale.rate, self._next_scale
                share = (min(max((taken - was_time) / (now - was_time), 0.0), 1.0)
                         if now > was_time else 1.0)
                load = was_load + share * (plant.scale.filtered - was_load)
                self._next_scale += period
                if self._next_scale <= now:
                    self._next_scale = now + period
                self.scale_pub.publish(Float64(data=plant.scale.reading(load)))
            if now >= self._next_wrench:
                self._next_wrench = now + 1.0 / plant.parameters.force_torque.rate
                # the bottle's centre (half its height below the mouth) in the sensor frame
                sensor2mouth = np.linalg.inv(world2sensor) @ world2mouth
                centre = sensor2mouth @ transform_from(np.eye(3),
                                                       [0, 0, -plant.bottle.height / 2])
                q_now, acceleration = self._motion_at(now, centre[:3, 3])
                if q_now is not None:
                    # the sensor reads where the arm is at its stamp, not where the last joint
                    # state had it (10 ms at 0.5 rad/s turns the weight by 5 mrad: 0.045 N)
                    world2sensor = (self.world2base @ self.kin.fk(q_now, self.cell.tool_frame)
                                    @ self.tool2sensor)
                force, torque = plant.wrench(world2sensor, centre[:3, 3], held, acceleration)
                msg = WrenchStamped()
                msg.header.stamp, msg.header.frame_id = stamp, self.sensor_frame
                (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = force
                (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = torque
                self.wrench_pub.publish(msg)
            if now >= self._next_state:
                self._next_state = now + 0.04
                state = LiquidState(bottle=plant.fill * 1000, glass=plant.landed * 1000,
                                    in_flight=plant.in_flight * 1000,
                                    spilled=plant.spilled * 1000, rate=plant.rate * 1000,
                                    glugging=plant.glugging, held=held, spout=plant.model.spout)
                state.header.stamp = stamp
                self.state_pub.publish(state)

    def _motion_at(self, now: float, sensor2centre: Array) -> tuple[Array | None, Array]:
        """The joints (6,) rad at ``now`` and the bottle's centre's acceleration (3,) m/s² in
        the world frame, from the last two joint states: q, q' and the change of q' carried
        on from the last one (None and zero before there are two)."""
        if len(self._motion) < 2:
            return None, np.zeros(3)
        (t0, _, qd0), (t1, q1, qd1) = self._motion
        if t1 <= t0:
            return None, np.zeros(3)
        qdd = (qd1 - qd0) / (t1 - t0)
        ahead = min(max(now - t1, 0.0), 0.05)       # a stopped stream is not carried far
        q, qd = q1 + qd1 * ahead + 0.5 * qdd * ahead ** 2, qd1 + qdd * ahead

        def centres(q: Array) -> Array:
            world2sensor = (self.world2base @ self.kin.fk(q, self.cell.tool_frame)
                            @ self.tool2sensor)
            return world2sensor[:, :3, :3] @ sensor2centre + world2sensor[:, :3, 3]
        return q, centre_acceleration(centres, q, qd, qdd)

    def _integrate(self, now: float, held: bool) -> None:
        """Advance the plant to ``now`` along the arm's stamped states (interpolated; past the
        last one, where the arm holds when its driver stops)."""
        if not held:
            self.plant.advance_along(now, lambda mids: None)
            return
        stamps = np.array([s for s, _ in self._history])
        history = np.array([q for _, q in self._history])
        held_q = self._q if self._q is not None else history[-1]

        def mouths_at(mids: Array) -> Array:
            if len(stamps) < 2:
                qs = np.tile(held_q, (len(mids), 1))
            else:
                qs = np.column_stack([np.interp(mids, stamps, history[:, j])
                                      for j in range(6)])
            return np.array([self.world2base @ self.kin.fk(q, self.cell.tool_frame)
                             @ self.tool2mouth for q in qs])
        self.plant.advance_along(now, mouths_at)


def main() -> None:
    run_as_hardware('sim_liquid')
    rospy.init_node('sim_liquid')
    try:
        cell = load_cell_from_params()
        SimLiquidNode(cell, read_plant_parameters(cell))
    except ValueError as err:
        rospy.logfatal('sim_liquid: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
