"""The pouring cell read from ``config/cell.yaml`` and the object database beside it.

The database (thesis 4.2) is three tables: ``bottles.yaml`` (geometry, empty mass, spout),
``glasses.yaml`` (inner radius, height, empty mass) and ``liquids.yaml`` (density,
viscosity). The cell names its bottle, its glass and the liquid by their keys.

:func:`load_cell` gives a typed :class:`Cell`; :func:`cell_tree` and :func:`bottle_tree` build
the kinematic trees that the URDF generator writes and the kinematics computes with. The UR5
joint origins follow ur_description: its ``base_link`` is the DH base turned by pi about z and
``tool0`` is DH frame 6, so the analytic DH solution applies to the URDF chain unchanged.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError
from ..geometry.robot_model import Joint, JointLimit, Link, Origin, Shape, Tree
from ..geometry.transforms import Array

__all__ = ['CONFIG_DIR', 'DH', 'ArmLimits', 'Bottle', 'Cell', 'GlassConfig', 'Liquid',
           'PlateConfig', 'FingerConfig', 'GripperConfig', 'BottleMount', 'CameraConfig',
           'TagConfig', 'load_cell', 'load_bottles', 'load_glasses', 'load_liquids', 'cell_tree',
           'bottle_tree']



def _config_dir() -> str:
    """The package's ``config/``: beside ``src/`` in the source tree (or a devel space, whose
    package links to it), else ``share/tams_pour/config`` of the install prefix this module was
    installed under (catkin puts the library in ``<prefix>/lib/python3/dist-packages``)."""
    here = os.path.dirname(os.path.abspath(__file__))
    source = os.path.normpath(os.path.join(here, '..', '..', '..', 'config'))
    if os.path.isfile(os.path.join(source, 'cell.yaml')):
        return source
    folder = here
    while os.path.dirname(folder) != folder:
        folder = os.path.dirname(folder)
        installed = os.path.join(folder, 'share', 'tams_pour', 'config')
        if os.path.isfile(os.path.join(installed, 'cell.yaml')):
            return installed
    return source                  # reported by the first read: "<path>: cannot read ..."


CONFIG_DIR = _config_dir()
HALF_PI = math.pi / 2


@dataclass(frozen=True)
class DH:
    """UR DH parameters in metres; alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)."""

    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float


@dataclass(frozen=True)
class ArmLimits:
    """Per-joint limits, arrays of shape (6,): |q| <= position (rad), |qd| <= velocity
    (rad/s), |qdd| <= acceleration (rad/s^2), |qddd| <= jerk (rad/s^3), effort (N m)."""

    lower: Array
    upper: Array
    velocity: Array
    acceleration: Array
    jerk: Array
    effort: Array

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0,
               jerk: float = 1.0) -> ArmLimits:
        """Limits with the velocity, acceleration and jerk bounds multiplied by factors."""
        for name, factor in (('velocity', velocity), ('acceleration', acceleration),
                             ('jerk', jerk)):
            if not 0 < factor <= 1:
                raise ValueError(f'{name} scaling must be in (0, 1], got {factor}')
        return ArmLimits(self.lower, self.upper, self.velocity * velocity,
                         self.acceleration * acceleration, self.jerk * jerk, self.effort)


@dataclass(frozen=True)
class Bottle:
    """A bottle type of the bottle table; lengths in m, masses in kg, volume in m^3.

    The bottle frame is the mouth (centre of the opening), +z along the bottle axis.
    """

    name: str
    empty_mass: float
    capacity: float
    body_radius: float
    body_height: float
    shoulder_height: float
    neck_radius: float
    neck_height: float
    mouth_radius: float
    lip_thickness: float
    rgba: tuple[float, float, float, float]
    spout_length: float = 0.0
    spout_mouth_radius: float = 0.0

    @property
    def height(self) -> float:
        return self.body_height + self.shoulder_height + self.neck_height

    @property
    def grasp_in_mouth(self) -> float:
        """z of the grasp point in the mouth frame: half the bottle height below (6.4.1)."""
        return -self.height / 2


@dataclass(frozen=True)
class Liquid:
    """A liquid of the liquid table."""

    name: str
    density: float                # kg/m^3
    viscosity: float              # mPa s, dynamic (for the record)
    viscosity_factor: float       # the liquid model's factor on the outflow (1: water)


@dataclass(frozen=True)
class GlassConfig:
    """The glass: frame at the inside bottom centre, z up (thesis 5.2, 5.4); metres. Its
    shape and empty mass come from the glass table (``type``)."""

    frame: str
    outer_radius: float
    inner_radius: float
    height: float                 # outer height above the table (or its stand)
    bottom_thickness: float
    stand_height: float           # the upside-down cup it stands on (0: none)
    stand_radius: float
    markers: tuple[float, ...]    # pour markers 1-3: liquid heights above the glass frame
    empty_mass: float = 0.21      # kg, what the scale under it weighs of the empty glass

    @property
    def inner_height(self) -> float:
        """Height of the rim above the glass frame (m)."""
        return self.height - self.bottom_thickness

    @property
    def capacity(self) -> float:
        """Volume (m^3) up to the rim."""
        return math.pi * self.inner_radius ** 2 * self.inner_height

    @property
    def footprint_radius(self) -> float:
        """Radius (m) of what stands on the table: the glass or its stand."""
        return max(self.outer_radius, self.stand_radius)


@dataclass(frozen=True)
class PlateConfig:
    """A horizontal plate: its frame on the top surface, z up; ``size`` (x, y, z) in m."""

    frame: str
    size: tuple[float, float, float]


@dataclass(frozen=True)
class FingerConfig:
    """The three fingers of the gripper: joints, angles (rad), speed (rad/s), geometry (m)."""

    joints: tuple[str, ...]
    open: float
    closed: float
    velocity: float
    base_xyz: tuple[tuple[float, float, float], ...]   # finger bases in the palm frame
    length: float


@dataclass(frozen=True)
class GripperConfig:
    palm_frame: str
    tool_frame: str
    finger: FingerConfig


@dataclass(frozen=True)
class CameraConfig:
    """The RGB-D camera on its tripod: its body frame and its optical frame (z forward)."""

    frame: str
    optical_frame: str
    # pinhole intrinsics of its colour image (px): width, height, fx, fy, cx, cy
    intrinsics: tuple[float, ...] = (640, 480, 615.0, 615.0, 320.0, 240.0)


@dataclass(frozen=True)
class TagConfig:
    """The AprilTag the camera locates the table with."""

    frame: str
    size: float                   # m, the black square's side
    family: str                   # e.g. tag36h11
    id: int


@dataclass(frozen=True)
class BottleMount:
    """How the cell's bottle is held and where it stands when free."""

    frame: str                    # the bottle frame on tf (its mouth)
    home_frame: str               # stands upright on this frame's plate when free
    grasp_tolerance: float        # m, gripper to grasp point for a grasp


@dataclass(frozen=True)
class Cell:
    """The cell description, parsed once (``raw`` is the YAML, for the URDF generator)."""

    raw: dict
    bottle: Bottle
    liquid: Liquid
    joint_names: tuple[str, ...]
    limits: ArmLimits
    dh: DH
    prefix: str
    world_frame: str
    table: PlateConfig            # size (x, y, thickness)
    scale: PlateConfig
    glass: GlassConfig
    gripper: GripperConfig
    bottle_mount: BottleMount
    mount_plate: PlateConfig      # the arm's pedestal, its frame at the base of the arm
    camera: CameraConfig
    table_tag: TagConfig

    @property
    def base_frame(self) -> str:
        return self.prefix + 'base_link'

    @property
    def tool_frame(self) -> str:
        return self.gripper.tool_frame

    @property
    def named_states(self) -> dict[str, Array]:
        return {k: np.array(v, dtype=float)
                for k, v in self.raw['ur5'].get('named_states', {}).items()}

    def frame(self, key: str) -> str:
        return str(self.raw[key]['frame'])


def _read_yaml(path: str) -> dict:
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as err:
        raise ConfigError(f'{path}: cannot read ({err.strerror})') from err
    except yaml.YAMLError as err:
        raise ConfigError(f'{path}: not valid YAML ({err})') from err
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: expected a mapping at the top level')
    return data


def load_bottles(path: str | None = None) -> dict[str, Bottle]:
    """The bottle table, by name."""
    path = path or os.path.join(CONFIG_DIR, 'bottles.yaml')
    bottles = {}
    for name, b in _read_yaml(path).items():
        try:
            spout = b.get('spout') or {}
            bottles[name] = Bottle(
                name=name, empty_mass=float(b['empty_mass']), capacity=float(b['capacity']),
                body_radius=float(b['body_radius']), body_height=float(b['body_height']),
                shoulder_height=float(b['shoulder_height']), neck_radius=float(b['neck_radius']),
                neck_height=float(b['neck_height']), mouth_radius=float(b['mouth_radius']),
                lip_thickness=float(b['lip_thickness']),
                rgba=tuple(float(c) for c in b.get('color', (0.2, 0.5, 0.3, 0.6))),  # type: ignore
                spout_length=float(spout.get('length', 0.0)),
                spout_mouth_radius=float(spout.get('mouth_radius', 0.0)))
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f'{path}: bottle {name!r}: missing or bad entry {err}') from err
    return bottles


def _table(path: str, what: str) -> dict[str, dict]:
    table = _read_yaml(path)
    for name, entry in table.items():
        if not isinstance(entry, dict):
            raise ConfigError(f'{path}: {what} {name!r}: expected a mapping, got {entry!r}')
    return table


def load_glasses(path: str | None = None) -> dict[str, dict]:
    """The glass table, by type: the keys of the cell's ``glass`` entry they provide."""
    path = path or os.path.join(CONFIG_DIR, 'glasses.yaml')
    glasses = _table(path, 'glass')
    for name, g in glasses.items():
        try:
            radii = float(g['inner_radius']), float(g['outer_radius'])
            ok = (0 < radii[0] < radii[1] and float(g['height']) > float(g['bottom_thickness'])
                  >= 0 and float(g['empty_mass']) > 0)
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f'{path}: glass {name!r}: missing or bad entry {err}') from err
        if not ok:
            raise ConfigError(f'{path}: glass {name!r}: need 0 < inner_radius < outer_radius, '
                              'height > bottom_thickness >= 0, empty_mass > 0')
    return glasses


def load_liquids(path: str | None = None) -> dict[str, Liquid]:
    """The liquid table, by name."""
    path = path or os.path.join(CONFIG_DIR, 'liquids.yaml')
    liquids = {}
    for name, entry in _table(path, 'liquid').items():
        try:
            liquid = Liquid(name, float(entry['density']), float(entry['viscosity']),
                            float(entry.get('viscosity_factor', 1.0)))
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f'{path}: liquid {name!r}: missing or bad entry {err}') from err
        if not (liquid.density > 0 and liquid.viscosity > 0 and liquid.viscosity_factor > 0):
            raise ConfigError(f'{path}: liquid {name!r}: density, viscosity and '
                              'viscosity_factor must be positive')
        liquids[name] = liquid
    return liquids


def _entry(table: dict, key, path: str, what: str):
    if key not in table:
        raise ConfigError(f'{path}: {what} {key!r} is not in the {what} table ({sorted(table)})')
    return table[key]


def load_cell(path: str | None = None, bottles_path: str | None = None) -> Cell:
    """Read the cell description (defaults: the package's ``config/cell.yaml``); the glass and
    liquid tables are read from the bottle table's folder."""
    path = path or os.path.join(CONFIG_DIR, 'cell.yaml')
    database = os.path.dirname(bottles_path) if bottles_path else CONFIG_DIR
    raw = _read_yaml(path)
    glass = raw.get('glass')
    if isinstance(glass, dict) and 'type' in glass:
        glasses = load_glasses(os.path.join(database, 'glasses.yaml'))
        raw = {**raw, 'glass': {**_entry(glasses, glass['type'], path, 'glass'), **glass}}
    try:
        ur5 = raw['ur5']
        lim = ur5['limits']
        position = np.array(lim['position'], dtype=float)
        limits = ArmLimits(lower=-position, upper=position,
                           velocity=np.array(lim['velocity'], dtype=float),
                           acceleration=np.array(lim['acceleration'], dtype=float),
                           jerk=np.array(lim['jerk'], dtype=float),
                           effort=np.array(lim['effort'], dtype=float))
        for name in ('lower', 'velocity', 'acceleration', 'jerk', 'effort'):
            if getattr(limits, name).shape != (6,):
                raise ConfigError(f'limits.{name} needs 6 values')
        dh = DH(**{k: float(v) for k, v in ur5['dh'].items()})
        prefix = str(ur5.get('prefix', ''))
        joint_names = tuple(prefix + j for j in ur5['joints'])
        bottle_type = raw['bottle']['type']
        liquid_name = raw['bottle'].get('liquid', 'water')
        parts = _parts(raw, prefix)
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f'{path}: missing or bad entry {err}') from err
    bottle = _entry(load_bottles(bottles_path), bottle_type, path, 'bottle')
    liquid = _entry(load_liquids(os.path.join(database, 'liquids.yaml')), liquid_name, path,
                    'liquid')
    return Cell(raw=raw, bottle=bottle, liquid=liquid, joint_names=joint_names, limits=limits,
                dh=dh, prefix=prefix, **parts)


def _intrinsics(raw: dict | None) -> tuple[float, ...]:
    if raw is None:
        return CameraConfig('', '').intrinsics
    try:
        return tuple(float(raw[k]) for k in ('width', 'height', 'fx', 'fy', 'cx', 'cy'))
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f'camera intrinsics: need width, height, fx, fy, cx, cy, got {raw}'
                         ) from err


def _floats(values) -> tuple:
    return tuple(float(v) for v in values)


def _parts(raw: dict, prefix: str) -> dict:
    """The typed parts of the cell YAML (KeyError/TypeError/ValueError where one is bad)."""
    t, sc, g, gr, b = raw['table'], raw['scale'], raw['glass'], raw['gripper'], raw['bottle']
    f = gr['finger']
    plate = raw['ur5']['mount_plate']
    return {
        'world_frame': str(raw['world_frame']),
        'table': PlateConfig(str(t['frame']), (float(t['size'][0]), float(t['size'][1]),
                                               float(t['thickness']))),
        'scale': PlateConfig(str(sc['frame']), _floats(sc['size'])),  # type: ignore[arg-type]
        'glass': GlassConfig(str(g['frame']), float(g['outer_radius']), float(g['inner_radius']),
                             float(g['height']), float(g['bottom_thickness']),
                             float(g.get('stand_height', 0.0)),
                             float(g.get('stand_radius', g['outer_radius'])),
                             _floats(g.get('markers', ())), float(g['empty_mass'])),
        'gripper': GripperConfig(str(gr['palm_frame']), str(gr['tool_frame']), FingerConfig(
            tuple(str(j) for j in f['joints']), float(f['open']), float(f['closed']),
            float(f['velocity']), tuple(_floats(xyz) for xyz in f['base_xyz']),
            float(f['link_size'][2]))),
        'bottle_mount': BottleMount(str(b['frame']), str(b.get('home_frame', 'scale')),
                                    float(b.get('grasp_tolerance', 0.03))),
        'mount_plate': PlateConfig(prefix + 'mount_plate', _floats(plate['size'])),  # type: ignore[arg-type]
        'camera': CameraConfig(str(raw['camera']['frame']), str(raw['camera']['optical_frame']),
                               _intrinsics(raw['camera'].get('intrinsics'))),
        'table_tag': TagConfig(str(raw['table_tag']['frame']), float(raw['table_tag']['size']),
                               str(raw['table_tag']['family']), int(raw['table_tag']['id'])),
    }


# --------------------------------------------------------------------------------------------
# Trees


def _rgba(value: Any) -> tuple[float, float, float, float]:
    return tuple(float(c) for c in value)  # type: ignore[return-value]


def _cyl(radius: float, length: float, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), rgba=None,
         material: str = 'grey') -> Shape:
    return Shape('cylinder', (radius, length), Origin(tuple(xyz), tuple(rpy)),  # type: ignore
                 rgba or (0.7, 0.7, 0.7, 1.0), material)


def _box(size, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), rgba=None, material='grey') -> Shape:
    return Shape('box', tuple(float(s) for s in size), Origin(tuple(xyz), tuple(rpy)),  # type: ignore
                 rgba or (0.7, 0.7, 0.7, 1.0), material)


def _ur5(cell: Cell) -> tuple[list[Link], list[Joint]]:
    """UR5 links and joints as in ur_description, from the DH parameters."""
    ur5, dh, p = cell.raw['ur5'], cell.dh, cell.prefix
    r = ur5['radii']
    blue, dark = _rgba(ur5['color']), _rgba(ur5['joint_color'])
    shoulder, elbow = float(ur5['shoulder_offset']), float(ur5['elbow_offset'])
    wrist_1_length = dh.d4 - elbow - shoulder
    rx = (HALF_PI, 0, 0)                             # turns a cylinder's axis onto y
    links = [
        Link(p + 'base_link', (_cyl(0.075, 0.086, (0, 0, 0.043), rgba=dark, material='ur_dark'),)),
        Link(p + 'shoulder_link', (
            _cyl(r['shoulder'], 0.12, (0, 0, 0), rgba=blue, material='ur_blue'),
            _cyl(r['shoulder'], 0.135, (0, 0.0675, 0), rx, dark, 'ur_dark'))),
        Link(p + 'upper_arm_link', (
            _cyl(r['upper_arm'], -dh.a2, (0, 0, -dh.a2 / 2), rgba=blue, material='ur_blue'),
            _cyl(r['upper_arm'] - 0.002, 0.12, (0, -0.06, -dh.a2), rx, dark, 'ur_dark'))),
        Link(p + 'forearm_link', (
            _cyl(r['forearm'], -dh.a3, (0, 0, -dh.a3 / 2), rgba=blue, material='ur_blue'),)),
        Link(p + 'wrist_1_link', (
            _cyl(r['wrist'], 0.11, (0, wrist_1_length - 0.03, 0), rx, dark, 'ur_dark'),)),
        Link(p + 'wrist_2_link', (
            _cyl(r['wrist'], 0.10, (0, 0, dh.d5 - 0.03), rgba=blue, material='ur_blue'),)),
        Link(p + 'wrist_3_link', (
            _cyl(r['wrist'] - 0.005, 0.05, (0, dh.d6 - 0.025, 0), rx, dark, 'ur_dark'),)),
        Link(p + 'ee_link', collision=False),
        Link(p + 'tool0', collision=False),
        Link(p + 'base', collision=False),
    ]
    lim = cell.limits
    names = cell.joint_names

    def rev(i: int, parent: str, child: str, xyz, rpy, axis) -> Joint:
        return Joint(names[i], 'revolute', p + parent, p + child, Origin(xyz, rpy), axis,
                     JointLimit(float(lim.lower[i]), float(lim.upper[i]),
                                float(lim.velocity[i]), float(lim.effort[i])))

    joints = [
        rev(0, 'base_link', 'shoulder_link', (0, 0, dh.d1), (0, 0, 0), (0, 0, 1)),
        rev(1, 'shoulder_link', 'upper_arm_link', (0, shoulder, 0), (0, HALF_PI, 0), (0, 1, 0)),
        rev(2, 'upper_arm_link', 'forearm_link', (0, elbow, -dh.a2), (0, 0, 0), (0, 1, 0)),
        rev(3, 'forearm_link', 'wrist_1_link', (0, 0, -dh.a3), (0, HALF_PI, 0), (0, 1, 0)),
        rev(4, 'wrist_1_link', 'wrist_2_link', (0, wrist_1_length, 0), (0, 0, 0), (0, 0, 1)),
        rev(5, 'wrist_2_link', 'wrist_3_link', (0, 0, dh.d5), (0, 0, 0), (0, 1, 0)),
        Joint(p + 'ee_fixed_joint', 'fixed', p + 'wrist_3_link', p + 'ee_link',
              Origin((0, dh.d6, 0), (0, 0, HALF_PI))),
        Joint(p + 'wrist_3_link-tool0_fixed_joint', 'fixed', p + 'wrist_3_link', p + 'tool0',
              Origin((0, dh.d6, 0), (-HALF_PI, 0, 0))),
        Joint(p + 'base_link-base_fixed_joint', 'fixed', p + 'base_link', p + 'base',
              Origin((0, 0, 0), (0, 0, math.pi))),
    ]
    return links, joints


def _tool(cell: Cell) -> tuple[list[Link], list[Joint]]:
    """FT150, wireless adapter and the Robotiq 3-finger gripper with ``s_model_tool0``."""
    ft, wl, gr = cell.raw['ft150'], cell.raw['wireless'], cell.raw['gripper']
    fing = gr['finger']
    links = [
        Link(ft['frame'], (_cyl(ft['radius'], ft['length'], (0, 0, ft['length'] / 2),
                                rgba=_rgba(ft['color']), material='ft150'),)),
        Link(wl['frame'], (_cyl(wl['radius'], wl['length'], (0, 0, wl['length'] / 2),
                                rgba=_rgba(wl['color']), material='wireless'),)),
        Link(gr['palm_frame'], (_box(gr['palm_size'], (0, 0, gr['palm_size'][2] / 2),
                                     rgba=_rgba(gr['color']), material='gripper'),)),
        Link(gr['tool_frame'], collision=False),
    ]
    joints = [
        Joint(ft['frame'] + '_joint', 'fixed', ft['parent'], ft['frame'],
              Origin.from_dict(ft['origin'])),
        Joint(wl['frame'] + '_joint', 'fixed', ft['frame'], wl['frame'],
              Origin((0, 0, ft['length']))),
        Joint(gr['palm_frame'] + '_joint', 'fixed', wl['frame'], gr['palm_frame'],
              Origin((0, 0, wl['length']))),
        Joint(gr['tool_frame'] + '_joint', 'fixed', gr['palm_frame'], gr['tool_frame'],
              Origin.from_dict(gr['tool_origin'])),
    ]
    size = fing['link_size']
    for name, xyz, sign in zip(fing['joints'], fing['base_xyz'], fing['closing_direction']):
        link = name.replace('_joint', '_link')
        links.append(Link(link, (_box(size, (0, 0, size[2] / 2), rgba=_rgba(gr['finger_color']),
                                      material='finger'),)))
        joints.append(Joint(name, 'revolute', gr['palm_frame'], link,
                            Origin(tuple(float(v) for v in xyz)), (float(sign), 0.0, 0.0),  # type: ignore
                            JointLimit(0.0, float(fing['closed']), float(fing['velocity']),
                                       float(fing['effort']))))
    return links, joints


def _environment(cell: Cell) -> tuple[list[Link], list[Joint]]:
    raw = cell.raw
    world, table = raw['world_frame'], raw['table']
    top = table['frame']
    tx, ty = table['size']
    th, leg, height = table['thickness'], table['leg_size'], table['origin']['xyz'][2]
    wood = _rgba(table['color'])
    table_shapes = [_box((tx, ty, th), (0, 0, -th / 2), rgba=wood, material='wood')]
    for sx in (-1, 1):
        for sy in (-1, 1):
            table_shapes.append(_box((leg, leg, height - th),
                                     (sx * (tx / 2 - leg), sy * (ty / 2 - leg), -(height + th) / 2),
                                     rgba=wood, material='wood'))
    tag, scale, glass, cam = raw['table_tag'], raw['scale'], raw['glass'], raw['camera']
    ur5 = raw['ur5']
    plate = ur5['mount_plate']
    g_h, g_b = glass['height'], glass['bottom_thickness']
    g_stand = float(glass.get('stand_height', 0.0))
    links = [
        Link(world, collision=False),
        Link(top, tuple(table_shapes)),
        Link(tag['frame'], (
            _box((tag['size'], tag['size'], 0.001), (0, 0, 0.0005), rgba=(1, 1, 1, 1),
                 material='white'),
            _box((tag['size'] * 0.8, tag['size'] * 0.8, 0.0012), (0, 0, 0.0006),
                 rgba=(0, 0, 0, 1), material='black')), collision=False),
        Link(scale['frame'], (_box(scale['size'], (0, 0, -scale['size'][2] / 2),
                                   rgba=_rgba(scale['color']), material='scale'),)),
        Link(glass['frame'], (
            _cyl(glass['outer_radius'], g_h, (0, 0, g_h / 2 - g_b), rgba=_rgba(glass['color']),
                 material='glass'),
            _cyl(float(glass.get('stand_radius', glass['outer_radius'])), g_stand,
                 (0, 0, -g_b - g_stand / 2), rgba=(0.9, 0.9, 0.88, 1.0), material='cup'))
             if g_stand > 0 else (_cyl(glass['outer_radius'], g_h, (0, 0, g_h / 2 - g_b),
                                       rgba=_rgba(glass['color']), material='glass'),)),
        Link(cell.prefix + 'mount_plate', (_box(plate['size'], (0, 0, -plate['size'][2] / 2),
                                                rgba=_rgba(plate['color']), material='plate'),)),
        Link(cam['frame'], (_box(cam['size'], rgba=_rgba(cam['color']), material='camera'),),
             collision=False),
        Link('camera_tripod', (_cyl(0.012, cam['tripod_height'], (0, 0, cam['tripod_height'] / 2),
                                    rgba=_rgba(cam['color']), material='camera'),),
             collision=False),
        Link(cam['optical_frame'], collision=False),
    ]
    ur5_origin = Origin.from_dict(ur5['origin'])
    cam_origin = Origin.from_dict(cam['origin'])
    joints = [
        Joint(top + '_joint', 'fixed', world, top, Origin.from_dict(table['origin'])),
        Joint(tag['frame'] + '_joint', 'fixed', top, tag['frame'], Origin.from_dict(tag['origin'])),
        Joint(scale['frame'] + '_joint', 'fixed', top, scale['frame'],
              Origin.from_dict(scale['origin'])),
        Joint(glass['frame'] + '_joint', 'fixed', top, glass['frame'],
              Origin.from_dict(glass['origin'])),
        Joint(cell.prefix + 'mount_plate_joint', 'fixed', ur5['parent'],
              cell.prefix + 'mount_plate', ur5_origin),
        Joint(cell.prefix + 'base_joint', 'fixed', cell.prefix + 'mount_plate', cell.base_frame),
        Joint(cam['frame'] + '_joint', 'fixed', world, cam['frame'], cam_origin),
        Joint('camera_tripod_joint', 'fixed', world, 'camera_tripod',
              Origin((cam_origin.xyz[0], cam_origin.xyz[1], 0.0))),
        Joint(cam['optical_frame'] + '_joint', 'fixed', cam['frame'], cam['optical_frame'],
              Origin((0, 0, 0), (-HALF_PI, 0, -HALF_PI))),
    ]
    return links, joints


def cell_tree(cell: Cell) -> Tree:
    """The whole cell: world, table with tag, scale and glass, camera, UR5, FT150, gripper."""
    parts = [_environment(cell), _ur5(cell), _tool(cell)]
    links = [link for part in parts for link in part[0]]
    joints = [joint for part in parts for joint in part[1]]
    return Tree('tams_pour_cell', tuple(links), tuple(joints))


def bottle_tree(bottle: Bottle, frame: str = 'bottle') -> Tree:
    """The bottle alone, its root link at the mouth (+z up the bottle axis)."""
    rgba = bottle.rgba
    body_top = -(bottle.neck_height + bottle.shoulder_height)
    shapes = [
        _cyl(bottle.body_radius, bottle.body_height, (0, 0, body_top - bottle.body_height / 2),
             rgba=rgba, material='bottle'),
        _cyl((bottle.body_radius + bottle.neck_radius) / 2, bottle.shoulder_height,
             (0, 0, body_top + bottle.shoulder_height / 2), rgba=rgba, material='bottle'),
        _cyl(bottle.neck_radius, bottle.neck_height, (0, 0, -bottle.neck_height / 2),
             rgba=rgba, material='bottle'),
    ]
    return Tree(f'{bottle.name}_bottle', (Link(frame, tuple(shapes)),), ())
