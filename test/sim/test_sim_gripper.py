"""Grasping and releasing the bottle in the simulated gripper."""
import numpy as np
import pytest

from tams_pour.cell.gripper import FingerGeometry
from tams_pour.geometry.transforms import transform_from
from tams_pour.sim.gripper import SimulatedGripper


def make(cell, grasped):
    fingers = FingerGeometry.from_cell(cell)
    table2bottle = transform_from(np.eye(3), [-0.2, -0.3, 0.035 + cell.bottle.height])
    return SimulatedGripper(fingers, cell.bottle, 'table_top', 's_model_tool0', table2bottle,
                            grasped=grasped)


def test_closing_at_the_grasp_point_holds_the_bottle(cell):
    g = make(cell, grasped=False)
    grasp_point = g.bottle_pose @ np.linalg.inv(g.tool2bottle)
    assert g.close(10.0, grasp_point)
    assert g.bottle_parent == 's_model_tool0'
    assert np.allclose(g.bottle_pose[:3, 3], [0, 0, cell.bottle.height / 2])
    end = g.motion_end()
    contact = g.finger_angle(end + 1)
    assert g.fingers.open < contact < g.fingers.closed


def test_closing_away_from_the_bottle_grasps_nothing(cell):
    g = make(cell, grasped=False)
    far = transform_from(np.eye(3), [0.3, 0.3, 0.3])
    assert not g.close(0.0, far)
    assert g.bottle_parent == 'table_top'
    assert g.finger_angle(10.0) == pytest.approx(g.fingers.closed)


def test_opening_puts_the_bottle_down_upright(cell):
    g = make(cell, grasped=True)
    tool = transform_from(np.eye(3), [0.1, -0.05, 0.4])
    placed = g.open(0.0, tool)
    assert g.bottle_parent == 'table_top'
    assert np.allclose(placed[:3, 3], [0.1, -0.05, cell.bottle.height])
    assert np.allclose(placed[:3, :3], np.eye(3))
