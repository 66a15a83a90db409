"""Picking a bottle from the rack and putting it back (planning/handling.py), without ROS:
the real robot model, the cell's rack, figures in mm and 0.1 deg."""
import math

import numpy as np
import pytest

from tams_pour.arm.collision import segment_distance
from tams_pour.arm.trajectory import check_limits, spline_through
from tams_pour.cell.rack import load_rack
from tams_pour.errors import ConfigError, PlanningError
from tams_pour.planning.handling import BottleHandler, HandlingParameters


@pytest.fixture(scope='module')
def rack(cell):
    return load_rack(cell)


@pytest.fixture()
def handler(cell, rack):
    return BottleHandler(cell, rack)


def _table2tool(handler, q):
    return handler.table2base @ handler.kin.fk(np.atleast_2d(q))


def _within_limits(cell, timed):
    spline = spline_through(timed.joint_trajectory(), 0.0,
                            (timed.q[0], np.zeros(6), np.zeros(6)))
    return check_limits(spline, cell.limits) is None


def _clearance_to(handler, q, held, others):
    """Smallest surface distance (m) of the robot's capsules (and the held bottle's) in the
    states q to the bodies of the bottles standing in ``others`` (slots), brute force: every
    capsule's segment against each bottle's axis (not the planner's scan)."""
    a, b, radii = handler.model(held).segments(q)
    worst = np.inf
    for slot in others:
        bottom = np.broadcast_to([*slot.xy, 0.0], a.shape)
        top = np.broadcast_to([*slot.xy, slot.bottle.height], a.shape)
        d = segment_distance(a, b, bottom, top) - radii - slot.bottle.body_radius
        worst = min(worst, float(d.min()))
    return worst


@pytest.mark.parametrize('name', ['front', 'back'])
def test_a_pick_grasps_the_slots_bottle_at_its_middle_and_lifts_it_straight(
        handler, cell, rack, name):
    slot = rack.slot(name)
    params = HandlingParameters()
    pick = handler.pick(name, cell.named_states['pour_default'], params)
    grasp = _table2tool(handler, pick.grasp_state)[0]
    # the tool frame on the bottle's axis at half its height, the bottle axis vertical
    assert np.linalg.norm(grasp[:2, 3] - slot.xy) < 0.5e-3
    assert abs(grasp[2, 3] - slot.bottle.height / 2) < 0.5e-3
    assert math.degrees(math.acos(min(1.0, grasp[2, 2]))) < 0.1
    # in along the approach axis: every state of the approach on the line through the grasp
    # along the tool's x, within 2 mm
    p = _table2tool(handler, pick.inward.q)[:, :3, 3]
    axis = grasp[:3, 0]
    off_line = np.linalg.norm(np.cross(p - grasp[:3, 3], axis), axis=1)
    assert off_line.max() < 2e-3
    assert abs(np.dot(p[0] - grasp[:3, 3], axis) + params.approach) < 0.5e-3
    # lifted straight up by params.lift, still upright
    lifted = _table2tool(handler, pick.outward.q)
    assert np.linalg.norm(lifted[:, :2, 3] - grasp[:2, 3], axis=1).max() < 2e-3
    assert abs(lifted[-1, 2, 3] - grasp[2, 3] - params.lift) < 0.5e-3
    assert all(_within_limits(cell, part) for part in (pick.reach, pick.inward, pick.outward))
    # the other bottle, standing, is never touched (the numpy reference of the model)
    others = [s for s in rack.slots if s.name != name]
    assert _clearance_to(handler, pick.before.q, None, others) >= 0.005
    assert _clearance_to(handler, pick.outward.q, slot.bottle, others) >= 0.005
    assert pick.planning_time > 0


def test_a_place_sets_the_bottle_down_in_its_slot_and_retreats(handler, cell, rack):
    params = HandlingParameters()
    pick = handler.pick('back', cell.named_states['pour_default'], params)
    handler.set_occupied(['front'])
    place = handler.place('back', pick.end_state, params)
    slot = rack.slot('back')
    release = _table2tool(handler, place.grasp_state)[0]
    # released upright, its bottom set_down above the table, on the slot within 0.5 mm
    assert np.linalg.norm(release[:2, 3] - slot.xy) < 0.5e-3
    assert abs(release[2, 3] - slot.bottle.height / 2 - params.set_down) < 0.5e-3
    assert math.degrees(math.acos(min(1.0, release[2, 2]))) < 0.1
    # carried upright within the tolerance all the way
    carried = _table2tool(handler, place.before.q)
    assert np.degrees(np.arccos(np.clip(carried[:, 2, 2], -1, 1))).max() \
        <= math.degrees(params.upright_tolerance) + 0.1
    # the retreat goes back along the approach axis, the fingers clear of the bottle's slot
    p = _table2tool(handler, place.outward.q)[:, :3, 3]
    back = p[-1] - release[:3, 3]
    assert abs(np.linalg.norm(back) - params.approach) < 0.5e-3
    assert np.dot(back, release[:3, 0]) < -params.approach + 0.5e-3
    assert all(_within_limits(cell, part) for part in (place.reach, place.inward,
                                                       place.outward))


def test_a_place_then_a_pick_of_the_same_slot_joins(handler, cell):
    """The bartender's cycle: take, put back, take again, each from where the last ended."""
    q = cell.named_states['pour_default']
    pick = handler.pick('front', q)
    handler.set_occupied(['back'])
    place = handler.place('front', pick.end_state)
    handler.set_occupied(['front', 'back'])
    again = handler.pick('front', place.end_state)
    assert np.abs(again.reach.q[0] - place.end_state).max() < 1e-9
    assert np.abs(_table2tool(handler, again.grasp_state)[0][:2, 3]
                  - _table2tool(handler, place.grasp_state)[0][:2, 3]).max() < 0.5e-3


def test_impossible_requests_are_refused_with_their_reason(handler, cell, rack):
    q = cell.named_states['pour_default']
    handler.set_occupied(['back'])
    with pytest.raises(PlanningError, match="slot 'front' holds no bottle"):
        handler.pick('front', q)
    with pytest.raises(PlanningError, match="slot 'back' is taken"):
        handler.place('back', q)
    with pytest.raises(KeyError, match="no slot 'middle'.*front, back"):
        handler.pick('middle', q)


def test_a_slot_the_arm_cannot_take_from_is_refused_naming_why(cell):
    import dataclasses

    from tams_pour.cell.rack import Rack
    from tams_pour.geometry.transforms import transform_from
    rack = load_rack(cell)
    far = dataclasses.replace(rack.slots[0], name='far',
                              table2slot=transform_from(np.eye(3), [0.0, 0.30, 0.0]))
    handler = BottleHandler(cell, Rack('rack', np.eye(4), (far,)))
    # beside the arm's pedestal: every heading and branch collides on the way in
    with pytest.raises(PlanningError, match="no pick of slot 'far': [0-9]+x straight move in: "
                                            "collision"):
        handler.pick('far', cell.named_states['pour_default'],
                     HandlingParameters(time_budget=5.0))


def test_the_rack_refuses_slots_too_close_for_the_fingers(cell):
    import dataclasses
    raw = dict(cell.raw)
    raw['rack'] = {'frame': 'rack', 'slots': [
        {'name': 'a', 'xy': [0.2, 0.0], 'bottle': 'water_075', 'liquid': 'water'},
        {'name': 'b', 'xy': [0.2, 0.11], 'bottle': 'wine_075', 'liquid': 'milk'}]}
    with pytest.raises(ConfigError, match="slots 'a' and 'b' leave 34 mm"):
        load_rack(dataclasses.replace(cell, raw=raw))
    raw['rack']['slots'][1] = {'name': 'b', 'xy': [0.2, 0.3], 'bottle': 'wine_075',
                               'liquid': 'gin'}
    with pytest.raises(ConfigError, match="liquid 'gin' is not in the liquid table"):
        load_rack(dataclasses.replace(cell, raw=raw))
    raw['rack']['slots'][1] = {'name': 'b', 'xy': [0.38, 0.3], 'bottle': 'wine_075',
                               'liquid': 'milk'}
    with pytest.raises(ConfigError, match="slot 'b' at .0.38, 0.3. m: its bottle does not "
                                          "stand on the table"):
        load_rack(dataclasses.replace(cell, raw=raw))
