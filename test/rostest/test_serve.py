"""/serve on the simulated cell with the rack (runs under test/serve.test): orders refused
before anything moves, two orders from two bottles served and the bottles back in their
slots, a cancel during a pour."""
import threading

import actionlib
import numpy as np
import pytest
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from cell_moves import wait_until
from extracted import extracted_lab, trajectory_server
from recorder import JointStates, Messages
from std_msgs.msg import String

from tams_pour.cell.config import load_cell
from tams_pour.cell.rack import load_rack
from tams_pour.msg import LiquidState, ServeAction, ServeGoal, ServeOrder
from tams_pour.ros.conversions import transform_from_transform_msg


@pytest.fixture(scope='module')
def world(tmp_path_factory):
    bag, _ = extracted_lab(tmp_path_factory, 6, 2, '2,8')
    process = trajectory_server(bag)
    rospy.init_node('test_serve', anonymous=True, disable_signals=True)
    cell = load_cell()
    client = actionlib.SimpleActionClient('/serve', ServeAction)
    assert client.wait_for_server(rospy.Duration(90))
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    out = dict(cell=cell, rack=load_rack(cell), client=client, buffer=buffer,
               states=JointStates(cell.joint_names),
               liquid=Messages('/sim_cell/liquid', LiquidState, 100),
               held=Messages('/sim_cell/held_bottle', String, 10))
    assert out['liquid'].wait(lambda m: True, 30), 'no /sim_cell/liquid'
    assert out['held'].wait(lambda m: m.data == '', 30), 'the hand is not empty at the start'
    out['states'].wait_past(rospy.get_time())
    yield out
    process.terminate()
    process.wait(10)


def serve(world, orders, cancel=None, timeout=600.0):
    """Send a serve of ``orders`` ((bottle, liquid, g, type)); cancel at the first feedback
    matching ``cancel`` ((order, phase, pour phase)). Returns (state, result, feedback keys)."""
    client, seen = world['client'], []
    sent = threading.Event()

    def feedback(f):
        key = (f.order, f.phase, f.pour_phase)
        if not seen or seen[-1] != key:
            seen.append(key)
        if cancel is not None and key == cancel and not sent.is_set():
            sent.set()
            client.cancel_goal()
    goal = ServeGoal(orders=[ServeOrder(glass_frame='', bottle=b, liquid=liquid, amount=g,
                                        type=kind) for b, liquid, g, kind in orders])
    client.send_goal(goal, feedback_cb=feedback)
    assert client.wait_for_result(rospy.Duration(timeout)), 'no serve result'
    return client.get_state(), client.get_result(), seen


def bottle_offsets(world):
    """Each rack bottle's (mm off its slot's centre, deg off upright, mm of its bottom above
    the table), from tf."""
    out = {}
    for slot in world['rack'].slots:
        msg = world['buffer'].lookup_transform(slot.frame, f'bottle_{slot.name}', rospy.Time(0),
                                               rospy.Duration(3))
        slot2mouth = transform_from_transform_msg(msg.transform)
        out[slot.name] = (float(np.hypot(*slot2mouth[:2, 3])) * 1e3,
                          float(np.degrees(np.arccos(np.clip(slot2mouth[2, 2], -1, 1)))),
                          (slot2mouth[2, 3] - slot.bottle.height) * 1e3)
    return out


def test_a_bad_order_refuses_the_serve_before_anything_moves(world):
    before = rospy.get_time()
    state, result, seen = serve(world, [('front', '', 50.0, 'normal'),
                                        ('middle', '', 30.0, 'normal')])
    assert state == GoalStatus.ABORTED
    assert "order 1: no slot 'middle' in the rack (slots: front, back)" in result.reason
    assert [r.status for r in result.rows] == ['refused', 'refused']
    assert all('no slot' in r.reason for r in result.rows)
    assert seen == []
    # a type no recorded motion of this lab pours (configurations 2 and 8)
    state, result, seen = serve(world, [('front', '', 50.0, 'slow')])
    assert state == GoalStatus.ABORTED and seen == []
    assert "order 0: there is no valid motion of type 'slow' (recorded: normal, spout)" \
        in result.reason
    world['states'].wait_past(rospy.get_time())
    _, q, _ = world['states'].between(before)
    assert np.abs(q - q[0]).max() < 1e-6, 'the arm moved for a refused serve'


def test_two_orders_from_two_bottles_are_poured_and_the_bottles_put_back(world):
    spilled_before = world['liquid'].last().spilled
    state, result, seen = serve(world, [('front', 'water', 60.0, 'normal'),
                                        ('', 'simple_syrup', 40.0, 'normal')])
    rows = result.rows
    summary = [(r.slot, r.status, round(r.poured, 1), round(r.error, 1), r.reason)
               for r in rows]
    assert [r.slot for r in rows] == ['front', 'back'], summary
    assert all(r.status in ('served', 'missed') for r in rows), summary
    # the scale glass's orders: within 5 g each (issue 30), weighed by the scale
    assert all(abs(r.error) <= 5.0 and r.poured_by == 'scale' for r in rows), summary
    assert state == (GoalStatus.SUCCEEDED if result.success else GoalStatus.ABORTED)
    # nothing spilled (the simulated liquid's ground truth)
    assert world['liquid'].last().spilled - spilled_before < 0.05
    # each order went pick -> pour -> place, and the pour's phases in between
    for k in (0, 1):
        phases = [p for o, p, _ in seen if o == k]
        assert phases[0] == 'pick' and phases[-1] == 'place' and 'pour' in phases, seen
    # the wrist weighed each bottle as the simulated liquid filled it (450 g) within 10 g
    assert all(abs(r.fill - 450.0) < 10.0 for r in rows), summary
    # every bottle back in its slot within 5 mm, upright within 0.5 deg, on the table
    wait_until(lambda: world['held'].last().data == '', 10, 'the hand empty')
    for name, (off, tilt, height) in bottle_offsets(world).items():
        assert off < 5.0 and tilt < 0.5 and abs(height) < 0.5, (name, off, tilt, height)


def test_a_cancel_in_the_pour_brings_the_bottle_upright_and_back_to_its_slot(world):
    state, result, seen = serve(world, [('front', '', 80.0, 'normal'),
                                        ('back', '', 30.0, 'normal')],
                                cancel=(0, 'pour', 'pour'))
    assert state == GoalStatus.PREEMPTED, (state, result.reason)
    assert result.rows[0].status == 'canceled', result.rows[0].reason
    assert result.rows[1].status == 'not reached'
    assert 'place' in [p for o, p, _ in seen if o == 0], seen
    wait_until(lambda: world['held'].last().data == '', 10, 'the hand empty')
    for name, (off, tilt, height) in bottle_offsets(world).items():
        assert off < 5.0 and tilt < 0.5 and abs(height) < 0.5, (name, off, tilt, height)
