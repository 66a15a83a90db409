"""The pouring cell read from ``config/cell.yaml`` and the object database beside it.

The database (thesis 4.2) is three tables: ``bottles.yaml`` (geometry, empty mass, spout),
``glasses.yaml`` (inner radius, height, empty mass) and ``liquids.yaml`` (density,
viscosity). The cell names its bottle, its glass and the liquid by their keys.

:func:`load_cell` gives a typed :class:`Cell`; :mod:`.tree` builds its kinematic trees.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import yaml

from ..errors import ConfigError
from ..geometry.transforms import Array

__all__ = ['CONFIG_DIR', 'DH', 'ArmLimits', 'Bottle', 'Cell', 'GlassConfig', 'Liquid',
           'PlateConfig', 'FingerConfig', 'GripperConfig', 'BottleMount', 'CameraConfig',
           'TagConfig', 'load_cell', 'load_bottles', 'load_glasses', 'load_liquids']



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
