"""The trajectory server's parameters, read once into a typed record.

Nothing reads ROS parameters per request: the server reads :class:`ServerConfig` in ``main()``
and again only when ``~reload`` (std_srvs/Trigger) is called, which checks the new values and
answers with the reason when they are bad (the old ones stay). Angles are degrees on the
parameter server and radians in the record.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace

import rospy

from ..cell.config import Liquid
from ..control.amount import SequenceConfig
from ..control.controller import ControlParameters, load_control_parameters
from ..control.watchdog import WatchParameters
from ..errors import ConfigError
from ..motion.colours import COLOR_MAPS
from ..planning.parameters import PourParameters
from ..planning.safety import SafetyConfig
from .params import config_path, param

__all__ = ['ServerConfig', 'read_server_config', 'read_planner', 'read_safety',
           'set_server_params', 'default_learned_path']

VIEWS = ('line', 'arrows')
DEGREES = ('min_tilt', 'angle_step')          # ~planner/<name> given in degrees


@dataclass(frozen=True)
class ServerConfig:
    """Private parameters of the trajectory server (see its module docstring)."""

    trajectories: str
    marker_topic: str = '/tams_pour/markers'
    color_map: str = 'time'
    view: str = 'line'
    arrow_every: int = 3
    lab_config: str = ''
    action_ns: str = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'
    gripper_service: str = '/gripper/control'
    glass_pose_frame: str = 'table_top'
    planner: PourParameters = PourParameters()
    safety: SafetyConfig = SafetyConfig()
    pouring_config: str = ''                   # YAML of the controller ('' = the package's)
    control: ControlParameters = ControlParameters()
    scale_topic: str = '/glass_scale/weight'
    wrench_topic: str = '/robotiq_ft_wrench'
    ft_accessor: str = '/robotiq_ft_sensor_acc'  # the FT driver's zeroing ('' none)
    pour_records: str = ''                     # folder for a record of each /pourAmount ('' off)
    learned: str = ''                          # the learned values' database ('' no learning)
    sequence: SequenceConfig = SequenceConfig()  # ~fail_safe/*: leases, watchdogs, tolerance


def default_learned_path() -> str:
    """Where the server keeps what the pours taught unless ``~learned`` says otherwise: the ROS
    home (``~/.ros`` or ``$ROS_HOME``), as a ROS user expects a node's own state."""
    import rospkg
    return os.path.join(rospkg.get_ros_home(), 'tams_pour', 'learned.yaml')


def read_planner() -> PourParameters:
    """``~planner/<name>`` for the fields of PourParameters (degrees as there); an unknown name
    is refused."""
    known = {f.name for f in fields(PourParameters)}
    given = rospy.get_param('~planner', {}) or {}
    if not isinstance(given, dict):
        raise ConfigError(f'~planner: expected a mapping, got {given!r}')
    unknown = sorted(set(given) - known)
    if unknown:
        raise ConfigError(f'~planner: unknown parameters {unknown} (known: {sorted(known)})')
    values = dict(given)
    for name in DEGREES:                      # degrees on the parameter server, as Pour.srv
        if name in values:
            values[name] = math.radians(float(values[name]))
    try:
        return PourParameters(**values)
    except (TypeError, ValueError) as err:
        raise ConfigError(f'~planner: {err}') from err


def read_fail_safe(driver_timeout: float) -> SequenceConfig:
    """``~fail_safe/<name>`` for the scalar fields of SequenceConfig and ``~fail_safe/watch/
    <name>`` for WatchParameters (seconds, kg; the driver's deadline is ``~driver_timeout``);
    an unknown name is refused."""
    given = rospy.get_param('~fail_safe', {}) or {}
    if not isinstance(given, dict):
        raise ConfigError(f'~fail_safe: expected a mapping, got {given!r}')
    values = dict(given)
    watch = values.pop('watch', {}) or {}
    if not isinstance(watch, dict):
        raise ConfigError(f'~fail_safe/watch: expected a mapping, got {watch!r}')
    for where, known, got in (('~fail_safe', {f.name for f in fields(SequenceConfig)} - {'watch'},
                               values),
                              ('~fail_safe/watch', {f.name for f in fields(WatchParameters)}
                               - {'driver_timeout'}, watch)):
        unknown = sorted(set(got) - known)
        if unknown:
            raise ConfigError(f'{where}: unknown parameters {unknown} (known: {sorted(known)})')
    try:
        return SequenceConfig(**values, watch=WatchParameters(**watch,
                                                              driver_timeout=driver_timeout))
    except (TypeError, ValueError) as err:
        raise ConfigError(f'~fail_safe: {err}') from err


def read_safety() -> SafetyConfig:
    d = SafetyConfig()
    config = SafetyConfig(
        max_glass_tilt=math.radians(param('max_glass_tilt', math.degrees(d.max_glass_tilt))),
        allow_invalid_motions=param('allow_invalid_motions', d.allow_invalid_motions),
        min_acceleration=param('min_acceleration', d.min_acceleration),
        min_velocity=param('min_velocity', d.min_velocity),
        release_height=param('release_height', d.release_height),
        release_tilt=math.radians(param('release_tilt', math.degrees(d.release_tilt))),
        smooth_max_poses=param('smooth_max_poses', d.smooth_max_poses),
        smooth_max_kernels=param('smooth_max_kernels', d.smooth_max_kernels),
        check_bottle_held=param('check_bottle_held', d.check_bottle_held),
        driver_timeout=param('driver_timeout', d.driver_timeout))
    for name in ('max_glass_tilt', 'min_acceleration', 'min_velocity', 'release_height',
                 'release_tilt', 'driver_timeout'):
        if not getattr(config, name) > 0:
            raise ConfigError(f'~{name}: must be > 0, got {getattr(config, name)}')
    return config


def read_server_config(liquid: Liquid | None = None) -> ServerConfig:
    """Every private parameter of the server, checked; raises ConfigError naming the bad one.
    ``liquid`` (the cell's, of the liquid table) gives the controller its density and
    viscosity."""
    d = ServerConfig('')
    try:
        config = ServerConfig(
            trajectories=param('trajectories', ''), marker_topic=param('marker_topic',
                                                                        d.marker_topic),
            color_map=param('color_map', d.color_map), view=param('view', d.view),
            arrow_every=param('arrow_every', d.arrow_every),
            lab_config=param('lab_config', d.lab_config),
            action_ns=param('action_ns', d.action_ns),
            gripper_service=param('gripper_service', d.gripper_service),
            glass_pose_frame=param('glass_pose_frame', d.glass_pose_frame),
            planner=read_planner(), safety=read_safety(),
            pouring_config=param('pouring_config', config_path('pouring.yaml')),
            scale_topic=param('scale_topic', d.scale_topic),
            wrench_topic=param('wrench_topic', d.wrench_topic),
            ft_accessor=param('ft_accessor', d.ft_accessor),
            pour_records=param('pour_records', d.pour_records),
            learned=param('learned', default_learned_path()))
        config = replace(config, control=load_control_parameters(config.pouring_config,
                                                                  liquid),
                         sequence=read_fail_safe(config.safety.driver_timeout))
        config.sequence.check_against(config.control)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    if not config.trajectories:
        raise ConfigError('~trajectories: the bag of extracted motions is not set')
    if config.color_map not in COLOR_MAPS:
        raise ConfigError(f'~color_map: {config.color_map!r} is not one of {COLOR_MAPS}')
    if config.view not in VIEWS:
        raise ConfigError(f'~view: {config.view!r} is not one of {VIEWS}')
    if config.arrow_every < 1:
        raise ConfigError(f'~arrow_every: must be >= 1, got {config.arrow_every}')
    return config


def set_server_params(server: str, values: dict, timeout: float = 10.0) -> None:
    """Set private parameters of a running trajectory server (``server`` is its node name) and
    make it read them: ``<server>/reload``. Raises ConfigError with the server's reason."""
    from std_srvs.srv import Trigger
    for name, value in values.items():
        rospy.set_param(f'{server}/{name}', value)
    try:
        rospy.wait_for_service(f'{server}/reload', timeout)
        answer = rospy.ServiceProxy(f'{server}/reload', Trigger)()
    except (rospy.ROSException, rospy.ServiceException) as err:
        raise ConfigError(f'{server}/reload: {err}') from err
    if not answer.success:
        raise ConfigError(f'{server}/reload: {answer.message}')
