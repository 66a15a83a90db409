"""The cell's kinematic trees, which the URDF generator writes and the kinematics computes with.

:func:`cell_tree` is the whole cell, :func:`bottle_tree` a bottle alone. The UR5 joint origins
follow ur_description: its ``base_link`` is the DH base turned by pi about z and ``tool0`` is
DH frame 6, so the analytic DH solution applies to the URDF chain unchanged.
"""
from __future__ import annotations

import math
from typing import Any

from ..geometry.robot_model import Joint, JointLimit, Link, Origin, Shape, Tree
from .config import HALF_PI, Bottle, Cell

__all__ = ['cell_tree', 'bottle_tree']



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


#: m, the radius of the disc that marks a rack slot on the table (a mark, not an obstacle: the
#: bottle standing in it is the obstacle, and it moves)
SLOT_MARK_RADIUS = 0.05


def _rack(cell: Cell) -> tuple[list[Link], list[Joint]]:
    """The rack's slots (:mod:`.rack`) as frames on the table top, each marked by a disc."""
    raw = cell.raw.get('rack')
    if raw is None:
        return [], []
    frame, top = str(raw['frame']), cell.raw['table']['frame']
    origin = Origin.from_dict(raw.get('origin'))
    links = [Link(frame, collision=False)]
    joints = [Joint(frame + '_joint', 'fixed', top, frame, origin)]
    for slot in raw['slots']:
        name = f'{frame}_{slot["name"]}'
        links.append(Link(name, (_cyl(SLOT_MARK_RADIUS, 0.001, (0, 0, 0.0005),
                                      rgba=(0.35, 0.35, 0.38, 1.0), material='slot'),),
                          collision=False))
        x, y = (float(v) for v in slot['xy'])
        joints.append(Joint(name + '_joint', 'fixed', frame, name, Origin((x, y, 0.0))))
    return links, joints


def cell_tree(cell: Cell) -> Tree:
    """The whole cell: world, table with tag, scale, glass and rack, camera, UR5, FT150,
    gripper."""
    parts = [_environment(cell), _rack(cell), _ur5(cell), _tool(cell)]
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
