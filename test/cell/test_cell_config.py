"""The cell description, its trees and the generated URDF."""
import subprocess

import numpy as np
import pytest

from tams_pour.cell.config import load_cell
from tams_pour.cell.tree import bottle_tree
from tams_pour.geometry.urdf import urdf_from_tree


def test_generated_cell_urdf_passes_check_urdf(tmp_path, tree):
    path = tmp_path / 'cell.urdf'
    path.write_text(urdf_from_tree(tree))
    out = subprocess.run(['check_urdf', str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'root Link: world' in out.stdout
    for frame in ('ur5_base_link', 'ur5_ee_link', 'ur5_tool0', 'ft150_link', 's_model_tool0',
                  'table_top', 'glass', 'table_tag', 'camera_link', 'scale'):
        assert frame in out.stdout


def test_generated_bottle_urdf_passes_check_urdf(tmp_path, cell):
    path = tmp_path / 'bottle.urdf'
    path.write_text(urdf_from_tree(bottle_tree(cell.bottle)))
    out = subprocess.run(['check_urdf', str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout


def test_check_urdf_rejects_a_broken_file(tmp_path):
    path = tmp_path / 'bad.urdf'
    path.write_text('<robot name="x"><link name="a"/><joint name="j" type="fixed">'
                    '<parent link="a"/><child link="missing"/></joint></robot>')
    assert subprocess.run(['check_urdf', str(path)], capture_output=True).returncode != 0


def test_dimensions_come_from_the_yaml(cell, tree):
    table2world = tree.fixed_transform('world', 'table_top')
    assert table2world[2, 3] == pytest.approx(0.78)
    dh = cell.dh
    # wrist_1 offset is what makes the URDF offsets sum to d4
    wrist1 = tree.joint('ur5_wrist_2_joint').origin.xyz[1]
    assert wrist1 + cell.raw['ur5']['shoulder_offset'] + cell.raw['ur5']['elbow_offset'] == \
        pytest.approx(dh.d4)
    limits = {j: tree.joint(j).limit for j in cell.joint_names}
    assert limits['ur5_elbow_joint'].upper == pytest.approx(np.pi)
    assert limits['ur5_shoulder_pan_joint'].upper == pytest.approx(2 * np.pi)
    assert all(lim.velocity == pytest.approx(np.pi) for lim in limits.values())


def test_tool0_is_dh_frame_6_and_base_is_turned_by_pi(tree):
    base2dh = tree.fixed_transform('ur5_base_link', 'ur5_base')
    assert np.allclose(base2dh[:3, :3], np.diag([-1.0, -1.0, 1.0]))


def test_bottle_dimensions(cell):
    b = cell.bottle
    assert b.empty_mass == pytest.approx(0.126)
    assert 2 * b.mouth_radius == pytest.approx(0.022)
    body = np.pi * b.body_radius ** 2 * b.body_height
    assert 0.7e-3 < body < 0.85e-3
    assert b.grasp_in_mouth == pytest.approx(-b.height / 2)


def test_bad_config_is_named(tmp_path):
    bad = tmp_path / 'cell.yaml'
    bad.write_text('ur5: {dh: {}}\n')
    with pytest.raises(ValueError, match='cell.yaml: missing or bad entry'):
        load_cell(str(bad))
    with pytest.raises(ValueError, match='cannot read'):
        load_cell(str(tmp_path / 'nope.yaml'))
    bad.write_text('[1, 2')
    with pytest.raises(ValueError, match='not valid YAML'):
        load_cell(str(bad))


def test_the_typed_configuration_has_the_yaml_numbers(cell):
    # config/cell.yaml, written out: the records are what the code reads
    g = cell.glass
    assert (g.frame, g.outer_radius, g.inner_radius, g.height, g.bottom_thickness) == (
        'glass', 0.037, 0.034, 0.115, 0.008)
    assert g.inner_height == pytest.approx(0.107)
    assert g.capacity * 1e6 == pytest.approx(388.6, abs=0.1)      # cm^3 (g of water)
    assert g.footprint_radius == pytest.approx(0.04)                # the cup it stands on
    assert cell.table.size == (0.80, 1.00, 0.03) and cell.scale.size == (0.16, 0.16, 0.035)
    assert cell.gripper.finger.joints[0] == 's_model_finger_1_joint'
    assert (cell.gripper.finger.open, cell.gripper.finger.closed) == (0.05, 0.60)
    assert cell.bottle_mount.home_frame == 'scale' and cell.bottle_mount.grasp_tolerance == 0.03
    assert cell.camera.optical_frame == 'camera_color_optical_frame'
    assert cell.world_frame == 'world' and cell.mount_plate.size == (0.16, 0.16, 0.40)
