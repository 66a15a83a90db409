"""/pour, /pourHumanly, /gripperControl on the simulated cell (runs under test/pour.test)."""
import json
import threading
import time

import numpy as np
import pytest
import rospy
from cell_moves import wait_until, within_limits
from extracted import extracted_lab, trajectory_server
from geometry_msgs.msg import Pose
from recorder import JointStates, Messages
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from tams_pour.cell.config import load_cell
from tams_pour.msg import LiquidState
from tams_pour.srv import GripperControl, Pour, PourHumanly


@pytest.fixture(scope='module')
def server(tmp_path_factory):
    bag, summary = extracted_lab(tmp_path_factory, 6, 1, '2')
    process = trajectory_server(bag)
    rospy.init_node('test_pour', anonymous=True, disable_signals=True)
    cell = load_cell()
    states = JointStates(cell.joint_names)
    results = []
    said = rospy.Subscriber('/tams_pour/pour_result', String,
                            lambda m: results.append(json.loads(m.data)))
    for name in ('/pour', '/pourHumanly', '/gripperControl'):
        rospy.wait_for_service(name, 60)
    wait_until(lambda: said.get_num_connections() > 0, 30, 'the result topic connected')
    states.wait_past(rospy.get_time())
    yield cell, states, results, json.loads(summary.read_text())
    process.terminate()
    process.wait(10)


def test_pour_executes_within_the_limits_and_scores_the_liquid(server):
    cell, states, results, summary = server
    pour = rospy.ServiceProxy('/pour', Pour)
    motion = next(i for i, m in enumerate(summary) if m['valid'])
    t0 = rospy.get_time()
    seen = len(results)
    assert pour(motion, []).success
    states.wait_past(rospy.get_time())
    t, q, qd = states.between(t0)
    moved = np.abs(q - q[0]).max()
    assert moved > 0.3                                      # the arm really poured
    assert within_limits(cell.limits, t, q, qd)
    assert np.abs(q[-1] - q[0]).max() < 1e-6               # back where it started
    report = result_after(results, seen, '/pour')
    assert report['motion'] == motion and report['executed_within_limits']
    assert report['robot_poured_g'] > 5 and report['robot_spilled_g'] < 5
    assert 1.0 <= report['duration_ratio_bound'] <= report['duration_ratio']
    human, robot = np.array(report['timeline']['human_s']), np.array(report['timeline']['robot_s'])
    assert len(human) == len(robot) > 10 and np.all(np.diff(human) > 0)
    assert np.all(np.diff(robot) >= 0) and np.all(robot >= human - 1e-3)   # never ahead
    assert robot[-1] / human[-1] == pytest.approx(report['duration_ratio'], rel=0.05)


def result_after(results, seen, service, timeout=10.0):
    """The last result of ``service`` among those after the first ``seen``, waiting for one:
    the result topic and a service's reply travel on connections of their own."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        mine = [r for r in results[seen:] if r.get('service') == service]
        if mine:
            return mine[-1]
        time.sleep(0.02)
    raise AssertionError(f'no result of {service} within {timeout} s: {results[seen:]}')


def nothing_moves(states, call):
    before = states.latest()
    t0 = rospy.get_time()
    answer = call()
    states.wait_past(rospy.get_time() + 0.5)      # a motion would have started by then
    _, q, _ = states.between(t0)
    assert np.abs(q - before).max() < 1e-12
    return answer


def refused(server, call, because):
    """The call answers false, nothing moves, and the result topic says why."""
    _, states, results, _ = server
    seen = len(results)
    assert not nothing_moves(states, call).success
    mine = results[seen:]
    assert mine and not mine[-1]['success'], mine
    assert because in mine[-1]['reason'], mine[-1]['reason']
    return mine[-1]


def pose(x=0.0, y=-0.10, z=0.0, quaternion=(0, 0, 0, 1.0)):
    p = Pose()
    p.position.x, p.position.y, p.position.z = x, y, z
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quaternion
    return p


def test_bad_requests_answer_false_and_nothing_moves(server):
    cell, states, _, summary = server
    pour = rospy.ServiceProxy('/pour', Pour)
    humanly = rospy.ServiceProxy('/pourHumanly', PourHumanly)
    refused(server, lambda: pour(9999, []), 'unknown motion id 9999')
    refused(server, lambda: pour(0, [1.0, 2.0]), 'expected 0 or 6 values')
    refused(server, lambda: pour(0, [99.0, 1, 0.3, 35, 1, 1]), 'exceeds the arm limit')
    refused(server, lambda: humanly(pose(2.5, 0.0), 50.0, 600.0), 'no plan')     # unreachable
    refused(server, lambda: humanly(pose(float('nan')), 50.0, 600.0), 'glassPose')
    from tams_pour.ros.server_config import set_server_params
    set_server_params('/trajectory_server', {'glass_pose_frame': 'no_such_frame'})
    try:
        refused(server, lambda: humanly(pose(), 50.0, 600.0), 'no_such_frame')
    finally:
        set_server_params('/trajectory_server', {'glass_pose_frame': 'table_top'})


def test_a_motion_marked_invalid_is_not_replayed(server):
    summary = server[3]
    invalid = next(i for i, m in enumerate(summary) if not m['valid'])
    pour = rospy.ServiceProxy('/pour', Pour)
    refused(server, lambda: pour(invalid, []), f'motion {invalid} is marked invalid')


def test_a_glass_that_is_not_upright_is_refused(server):
    humanly = rospy.ServiceProxy('/pourHumanly', PourHumanly)
    s = np.sin(np.pi / 4)
    refused(server, lambda: humanly(pose(quaternion=(s, 0, 0, s)), 50.0, 600.0),
            'the glass axis is 90.0 deg from the table normal')
    tilted = (np.sin(np.radians(4)), 0, 0, np.cos(np.radians(4)))      # 8 deg
    refused(server, lambda: humanly(pose(quaternion=tilted), 50.0, 600.0), 'not upright')


def test_impossible_amounts_are_refused(server):
    humanly = rospy.ServiceProxy('/pourHumanly', PourHumanly)
    refused(server, lambda: humanly(pose(), 5000.0, 10000.0), 'more than the bottle can hold')
    refused(server, lambda: humanly(pose(), 600.0, 100.0), 'more than the bottle holds now')
    refused(server, lambda: humanly(pose(), 450.0, 700.0), 'more than the glass takes')
    refused(server, lambda: humanly(pose(), -5.0, 100.0), 'a positive number of grams')


def test_limits_too_low_to_plan_in_the_budget_are_refused_at_once(server):
    pour = rospy.ServiceProxy('/pour', Pour)
    motion = next(i for i, m in enumerate(server[3]) if m['valid'])
    refused(server, lambda: pour(motion, [1e-6, 1.0, 0.25, 35, 1, 1]),
            'max acceleration 1e-06 rad/s^2 is below the least')


def test_smooth_requests_beyond_the_limits_are_refused(server):
    from tams_pour.srv import Smooth
    smooth = rospy.ServiceProxy('/smooth', Smooth)
    poses = [pose(0.01 * k, 0.0, 0.1) for k in range(50)]
    assert len(smooth(5, poses).outputPoses) == 50
    with pytest.raises(rospy.ServiceException, match='6000 kernels: at most 200'):
        smooth(6000, poses)
    with pytest.raises(rospy.ServiceException, match='20001 poses: at most 20000'):
        smooth(5, [poses[0]] * 20001)


def test_pour_humanly_pours_the_amount_through_the_adaptive_pour(server):
    """Listing 6.4's request, served by /pourAmount's machinery (type normal): the bottle
    weighed, a motion chosen and adapted, the pour ended by the loop on the glass scale.
    ``success`` is /pourAmount's (within max(2 g, 3 %)): this fixture's motion 5 pours fast
    (flow x7) and landed 62.5 g (CI) and 66.2 g (here) for 60 g, honest 'missed's. The path
    is checked, and the grams only to 10 g: accuracy is the nominal table's
    (docs/results.md), with the motions of the lab."""
    from tams_pour.srv import SetLiquid
    cell, states, results, summary = server
    liquid = Messages('/sim_cell/liquid', LiquidState, 10)
    asked = rospy.get_time()
    answer = rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid)(450.0, True, 0)
    assert answer.success, answer.message
    assert liquid.wait(lambda m: abs(m.bottle - 450.0) < 0.5 and m.glass < 0.05, 20, asked), \
        'the simulated liquid was not reset'
    humanly = rospy.ServiceProxy('/pourHumanly', PourHumanly)
    glass = Pose()
    glass.position.x, glass.position.y = 0.0, -0.10        # where the cell's glass stands
    glass.orientation.w = 1.0
    seen = len(results)
    success = humanly(glass, 60.0, 450.0).success
    report = result_after(results, seen, '/pourHumanly')
    assert abs(report['fill_g'] - 450.0) < 10                 # the wrist sensor, 0.2 N steps
    assert report['predicted_g'] is not None                 # ended by the loop, not the plan
    assert 'of 60.0 g' in report['reason'], report
    assert abs(report['poured_g'] - 60.0) <= 10.0, report
    assert report['success'] == success, report
    if not success:                           # the reason says by how much, against what
        assert report['reason'].startswith('missed') and 'tolerance 2.0 g' in report['reason']
    assert 'executed within the limits: True' in report['reason']
    assert summary[report['motion']]['valid']


def test_the_pages_stop_brakes_a_pour_and_brings_the_arm_back(server):
    """/tams_pour/stop (the page's Stop) during a /pour replay: the arm brakes within its
    limits and goes back to where it started; /pour says it was stopped. (Before the
    gripper's test, which leaves no bottle in the gripper.)"""
    cell, states, results, summary = server
    pour = rospy.ServiceProxy('/pour', Pour)
    stop = rospy.ServiceProxy('/tams_pour/stop', Trigger)
    motion = next(i for i, m in enumerate(summary) if m['valid'])
    start = states.latest()
    t0 = rospy.get_time()
    seen = len(results)
    answer = {}
    caller = threading.Thread(target=lambda: answer.update(reply=pour(motion, [])))
    caller.start()
    deadline = time.monotonic() + 120
    while np.abs(states.latest() - start).max() < 0.2:
        assert time.monotonic() < deadline and caller.is_alive(), (
            'the arm never moved', answer.get('reply'), results[-1:])
        time.sleep(0.01)
    said = stop()
    assert said.success and '/pour stopped' in said.message, said.message
    caller.join(120)
    assert not caller.is_alive() and not answer['reply'].success
    reason = result_after(results, seen, '/pour')['reason']
    assert reason.startswith('stopped') and 'went back to where it started' in reason, reason
    states.wait_past(rospy.get_time())
    t, q, qd = states.between(t0)
    assert within_limits(cell.limits, t, q, qd)
    assert np.abs(q[-1] - start).max() < 1e-3
    assert not stop().success                   # nothing runs any more


def test_the_gripper_does_not_let_go_in_mid_air_and_no_bottle_means_no_pour(server):
    # runs last: it leaves the bottle on the table
    cell, states, results, summary = server
    gripper = rospy.ServiceProxy('/gripperControl', GripperControl)
    refused(server, lambda: gripper(False), 'it would drop')
    assert gripper(True).success                        # still held: closing changes nothing
    motion = next(i for i, m in enumerate(summary) if m['valid'])
    force = rospy.ServiceProxy('/gripperControl/force_open', Trigger)
    liquid = Messages('/sim_cell/liquid', LiquidState, 10)
    fingers = Messages('/joint_states', JointState, 200)
    asked = rospy.get_time()
    answer = force()
    assert answer.success and answer.message == 'opened'
    assert liquid.wait(lambda m: not m.held, 20, asked), 'the bottle is still held'
    # one finger state more: the server's copy has the open one too
    finger_joints = set(cell.gripper.finger.joints)
    assert fingers.wait(lambda m: bool(finger_joints & set(m.name)), 20, rospy.get_time()), \
        'no finger joint state'
    pour = rospy.ServiceProxy('/pour', Pour)
    humanly = rospy.ServiceProxy('/pourHumanly', PourHumanly)
    refused(server, lambda: pour(motion, []), 'no bottle in the gripper')
    refused(server, lambda: humanly(pose(), 50.0, 600.0), 'no bottle in the gripper')

