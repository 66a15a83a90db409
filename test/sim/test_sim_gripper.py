"""Grasping and releasing the bottle in the simulated gripper."""
import numpy as np
import pytest

from tams_pour.cell.gripper import FingerGeometry, grasp_transform
from tams_pour.geometry.transforms import transform_from
from tams_pour.sim.gripper import SimulatedGripper


def make(cell, grasped):
    fingers = FingerGeometry.from_cell(cell)
    table2bottle = transform_from(np.eye(3), [-0.2, -0.3, 0.035 + cell.bottle.height])
    return SimulatedGripper(fingers, {'bottle': (cell.bottle, table2bottle)}, 'table_top',
                            's_model_tool0', 'bottle' if grasped else None)


def test_closing_at_the_grasp_point_holds_the_bottle(cell):
    g = make(cell, grasped=False)
    grasp_point = g.pose('bottle') @ np.linalg.inv(grasp_transform(cell.bottle))
    assert g.close(10.0, grasp_point)
    assert g.parent('bottle') == 's_model_tool0'
    assert np.allclose(g.pose('bottle')[:3, 3], [0, 0, cell.bottle.height / 2])
    end = g.motion_end()
    contact = g.finger_angle(end + 1)
    assert g.fingers.open < contact < g.fingers.closed


def test_closing_away_from_the_bottle_grasps_nothing(cell):
    g = make(cell, grasped=False)
    far = transform_from(np.eye(3), [0.3, 0.3, 0.3])
    assert not g.close(0.0, far)
    assert g.parent('bottle') == 'table_top'
    assert g.finger_angle(10.0) == pytest.approx(g.fingers.closed)


def test_opening_puts_the_bottle_down_upright(cell):
    g = make(cell, grasped=True)
    tool = transform_from(np.eye(3), [0.1, -0.05, 0.4])
    name, placed = g.open(0.0, tool)
    assert name == 'bottle' and g.parent('bottle') == 'table_top'
    assert np.allclose(placed[:3, 3], [0.1, -0.05, cell.bottle.height])
    assert np.allclose(placed[:3, :3], np.eye(3))


def test_of_several_bottles_the_one_at_the_fingers_is_grasped_and_the_others_stay(cell):
    from tams_pour.cell.config import load_bottles
    wine = load_bottles()['wine_075']
    fingers = FingerGeometry.from_cell(cell)
    standing = {'water': (cell.bottle, transform_from(np.eye(3), [0.0, 0.0, cell.bottle.height])),
                'wine': (wine, transform_from(np.eye(3), [0.0, 0.15, wine.height]))}
    g = SimulatedGripper(fingers, standing, 'table_top', 's_model_tool0')
    at_wine = transform_from(np.eye(3), [0.01, 0.15, wine.height / 2])     # 10 mm off its axis
    assert g.close(0.0, at_wine)
    assert g.held == 'wine' and g.held_bottle is wine
    assert g.parent('water') == 'table_top'
    assert np.allclose(g.pose('water')[:3, 3], [0.0, 0.0, cell.bottle.height])
    # the fingers stop on the wine bottle's body, not the water bottle's
    assert g.finger_angle(10.0) == pytest.approx(fingers.contact_angle(wine.body_radius))
    name, placed = g.open(20.0, transform_from(np.eye(3), [0.2, 0.15, 0.3]))
    assert name == 'wine' and g.held is None
    assert np.allclose(placed[:3, 3], [0.2, 0.15, wine.height])
