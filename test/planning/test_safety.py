"""The request checks of core.safety, with closed-form cases and the cell's own geometry."""
import math

import numpy as np
import pytest

from tams_pour.arm.kinematics import UR5Kinematics
from tams_pour.cell.gripper import FingerGeometry, grasp_transform
from tams_pour.cell.tree import cell_tree
from tams_pour.geometry.transforms import rotation_z, transform_from
from tams_pour.planning.safety import (
    RequestRefused,
    SafetyConfig,
    bottle_held,
    check_motion_valid,
    check_planning_limits,
    check_release,
    check_smooth_request,
    release_surfaces,
    upright_glass,
)


def rotation_x(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def test_upright_glass_keeps_the_yaw_only_and_refuses_a_tilted_glass():
    pose = rotation_z(0.7) @ rotation_x(math.radians(3))
    pose[:3, 3] = [0.1, -0.2, 0.09]
    out = upright_glass(pose, math.radians(5))
    assert np.allclose(out[:3, 2], [0, 0, 1])                          # axis straight up
    assert math.atan2(out[1, 0], out[0, 0]) == pytest.approx(0.7, abs=1e-3)
    assert np.allclose(out[:3, 3], [0.1, -0.2, 0.09])
    with pytest.raises(RequestRefused, match='90.0 deg from the table normal'):
        upright_glass(rotation_x(math.pi / 2), math.radians(5))
    with pytest.raises(RequestRefused, match='6.0 deg'):
        upright_glass(rotation_x(math.radians(6)), math.radians(5))


def test_invalid_motions_only_when_allowed():
    check_motion_valid(3, False, 'out_of_range', allow=True)
    with pytest.raises(RequestRefused,
                       match=r'motion 3 is marked invalid by the extractor \(out_of_range\)'):
        check_motion_valid(3, False, 'out_of_range', allow=False)


def test_limits_and_smooth_bounds():
    config = SafetyConfig()
    check_planning_limits(3.0, 3.14, config)
    check_planning_limits(None, None, config)
    with pytest.raises(RequestRefused, match='max acceleration 1e-06'):
        check_planning_limits(1e-6, 1.0, config)
    with pytest.raises(RequestRefused, match='max velocity 0.01'):
        check_planning_limits(1.0, 0.01, config)
    check_smooth_request(6000, 200, config)
    with pytest.raises(RequestRefused, match='6000 kernels'):
        check_smooth_request(6000, 6000, config)
    with pytest.raises(RequestRefused, match='20001 poses'):
        check_smooth_request(20001, 20, config)


def test_fingers_on_the_bottle_hold_it(cell):
    fingers = FingerGeometry.from_cell(cell)
    r = cell.bottle.body_radius
    # tips touch the body where sin(angle) = (base offset - radius) / finger length
    contact = math.asin((fingers.base_offset - r) / fingers.length)
    assert bottle_held(np.full(3, contact), fingers, r)
    assert not bottle_held(np.full(3, fingers.open), fingers, r)
    assert not bottle_held(np.full(3, fingers.closed), fingers, r)
    assert not bottle_held(np.array([]), fingers, r)


def release_setup(cell):
    tree = cell_tree(cell)
    surfaces = release_surfaces(cell, tree)
    assert [(s.name, s.half_x, s.half_y) for s in surfaces] == [('table', 0.40, 0.50),
                                                                ('scale', 0.08, 0.08)]
    glass = tree.fixed_transform(cell.table.frame, cell.glass.frame)
    return tree, surfaces, [('glass', glass[0, 3], glass[1, 3], 0.04)]


def bottom(table2mouth, height):
    return table2mouth @ transform_from(np.eye(3), [0, 0, -height])


def test_release_only_where_the_bottle_can_stand(cell):
    tree, surfaces, keep_out = release_setup(cell)
    b = cell.bottle
    args = (b.body_radius, 0.01, math.radians(10))
    scale = tree.fixed_transform(cell.frame('table'), cell.frame('scale'))
    on_scale = scale @ transform_from(np.eye(3), [0, 0, 0.004])
    assert check_release(on_scale, surfaces, keep_out, *args) == 'scale'
    on_table = transform_from(np.eye(3), [0.25, 0.2, 0.002])
    assert check_release(on_table, surfaces, keep_out, *args) == 'table'
    with pytest.raises(RequestRefused, match='75 mm above the table'):
        check_release(transform_from(np.eye(3), [0.25, 0.2, 0.075]), surfaces, keep_out, *args)
    with pytest.raises(RequestRefused, match='over no surface'):
        check_release(transform_from(np.eye(3), [0.9, 0.0, 0.0]), surfaces, keep_out, *args)
    with pytest.raises(RequestRefused, match='tilted 30 deg'):
        check_release(rotation_x(math.radians(30)) @ on_table, surfaces, keep_out, *args)
    with pytest.raises(RequestRefused, match='on the glass'):
        check_release(transform_from(np.eye(3), [keep_out[0][1] + 0.05, keep_out[0][2], 0.0]),
                      surfaces, keep_out, *args)


def test_the_cell_starts_with_the_bottle_in_mid_air(cell):
    # pour_default holds the bottle upright well above the table: letting go would drop it
    tree, surfaces, keep_out = release_setup(cell)
    kin = UR5Kinematics.from_cell(cell, tree)
    table2base = tree.fixed_transform(cell.frame('table'), cell.base_frame)
    table2mouth = table2base @ kin.fk(cell.named_states['pour_default'], cell.tool_frame) @ \
        grasp_transform(cell.bottle)
    with pytest.raises(RequestRefused, match='it would drop'):
        check_release(bottom(table2mouth, cell.bottle.height), surfaces, keep_out,
                      cell.bottle.body_radius, 0.01, math.radians(10))
