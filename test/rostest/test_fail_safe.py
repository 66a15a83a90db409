"""Fail-safe pouring through ROS on the simulated cell (runs under test/fail_safe.test).

The trajectory server runs apart from the cell (a process of this test, so that it can be
killed with SIGKILL or stopped with SIGSTOP while the simulated arm goes on), its scale, wrist
and joint-state topics and its arm's action through a relay (test/rostest/fault_relay.py, a
process of its own) that freezes, silences, scales or delays them, as a failing sensor or a
slow network would. Each row: the
fault 0.5 s into the flow (by the ground truth's bottle), then the grams landed over the
request, the seconds from the fault to the bottle upright (tilt 10 deg below the onset of what
it holds, from the joint states) and to the result. The table is written to
``$ROS_HOME/fail_safe_table.md``. make test runs the short table (80 g; cancel at 150 g);
``FAIL_SAFE_FULL=1 rostest tams_pour fail_safe.test`` every row at 80 and 150 g
(docs/results.md holds a run of it)."""
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import actionlib
import numpy as np
import pytest
import rospy
from actionlib_msgs.msg import GoalStatus
from cell_moves import within_limits
from control_msgs.msg import (
    FollowJointTrajectoryActionGoal,
)
from extracted import extracted_lab
from recorder import JointStates, Messages
from std_msgs.msg import String

from tams_pour.cell.config import load_cell
from tams_pour.liquid.model import BottleModel
from tams_pour.msg import LiquidState, PourAmountAction, PourAmountGoal
from tams_pour.planning.pourer import Pourer
from tams_pour.srv import SetLiquid

ARM = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'
WRIST = '/robotiq_ft_wrench'
RELAY = '/relay'
ROWS = []
#: FAIL_SAFE_FULL=1: every row at 80 and 150 g (the table of docs/results.md); else the short
#: table of make test
FULL = os.environ.get('FAIL_SAFE_FULL') == '1'


class RelayControl:
    """The test's end of test/rostest/fault_relay.py (its own process): :meth:`set` a fault,
    returning the ROS time it took effect there."""

    def __init__(self):
        self.process = subprocess.Popen(
            [sys.executable, os.path.join(os.path.dirname(__file__), 'fault_relay.py')]
            + (['--sensors'] if FULL else []))
        self.states = Messages(RELAY + '/state', String, 200)
        self.pub = rospy.Publisher(RELAY + '/set', String, queue_size=10)
        self._seq = 0
        assert self.states.wait(lambda m: True, 60), 'the fault relay did not start'

    def set(self, **change):
        self._seq += 1
        seq = self._seq
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:      # the subscription may still be connecting
            self.pub.publish(String(data=json.dumps(dict(change, seq=seq))))
            found = self.states.wait(lambda m: json.loads(m.data)['seq'] == seq, 0.5)
            if found:
                return json.loads(found[0].data)['applied']
        raise AssertionError(f'the fault relay did not take {change}')

    def reset(self):
        return self.set(reset=True)

    def close(self):
        self.process.terminate()
        self.process.wait(10)


def start_server(bag):
    relayed = [f'_wrench_topic:={RELAY}{WRIST}', f'/joint_states:={RELAY}/joint_states']
    return subprocess.Popen(['rosrun', 'tams_pour', 'trajectory_server',
                             f'_trajectories:={bag}', '__name:=trajectory_server',
                             "_learned:=''",            # the fault table without learning
                             f'_scale_topic:={RELAY}/glass_scale/weight',
                             f'_action_ns:={RELAY}{ARM}'] + (relayed if FULL else []))


@pytest.fixture(scope='module')
def world(tmp_path_factory):
    bag, _ = extracted_lab(tmp_path_factory, 6, 2, '2,8')
    rospy.init_node('test_fail_safe', anonymous=True, disable_signals=True)
    relay = RelayControl()
    cell = load_cell()
    w = dict(cell=cell, bag=bag, relay=relay, pourer=Pourer(cell),
             states=JointStates(cell.joint_names),
             liquid=Messages('/sim_cell/liquid', LiquidState, 2000),
             set_liquid=rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid),
             results=Messages('/tams_pour/pour_result', String, 100),
             model=BottleModel(cell.bottle))
    w['set_liquid'].wait_for_service(30)
    w['server'] = start_server(bag)
    w['client'] = connect()
    yield w
    w['server'].terminate()
    w['server'].wait(10)
    if 'driver' in w:
        w['driver'].terminate()
    relay.close()
    # pytest captures the fixture's output (fd 1 too): the table goes to a file
    table = os.path.join(os.environ.get('ROS_HOME', os.path.expanduser('~/.ros')),
                         'fail_safe_table.md')
    with open(table, 'w') as out:
        out.write('| fault | request g | landed over g | upright after s | told after s | '
                  'result |\n|---|---|---|---|---|---|\n')
        for row in ROWS:
            out.write('| ' + ' | '.join(row) + ' |\n')


def connect():
    client = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    assert client.wait_for_server(rospy.Duration(90))
    return client


def send(w, goal, **kwargs):
    """Send ``goal`` on the test's client and wait until the server has taken it (a refusal
    fails with its reason)."""
    client = w['client']
    client.send_goal(goal, **kwargs)
    deadline = time.monotonic() + 30
    while client.get_state() == GoalStatus.PENDING and time.monotonic() < deadline:
        time.sleep(0.01)
    assert client.get_state() in (GoalStatus.ACTIVE, GoalStatus.PREEMPTED,
                                  GoalStatus.SUCCEEDED, GoalStatus.ABORTED), (
        client.get_state(), client.get_goal_status_text())
    return client


def fresh(w, fill=450.0):
    w['relay'].reset()
    asked = rospy.get_time()
    answer = w['set_liquid'](fill, True, 0)
    assert answer.success, answer.message
    # the cell's state says so (the server waits for the scale to settle by itself)
    assert w['liquid'].wait(lambda m: abs(m.bottle - fill) < 0.05 and m.glass < 0.05, 10,
                              asked), 'the simulated liquid was not reset'


def flow_start(w, since, timeout=90.0):
    """ROS time the bottle first lost liquid after ``since`` (the ground truth)."""
    first = w['liquid'].wait(lambda m: True, 10, since)[0].bottle
    found = w['liquid'].wait(lambda m: m.bottle < first - 0.3, timeout, since)
    assert found, 'no flow'
    return found[0].header.stamp.to_sec()


def upright_after(w, t):
    """The first stamp after ``t`` from which the bottle stays upright (joint states)."""
    pourer, cell = w['pourer'], w['cell']
    stamps, q, _ = w['states'].between(t)
    fill = w['liquid'].last().bottle / 1000
    onset = w['model'].onset_tilt(fill / w['model'].liquid.density)
    tilts = np.array([math.acos(np.clip((pourer.table2base @ pourer.kin.fk(x, cell.tool_frame)
                                         @ pourer.tool2mouth)[2, 2], -1, 1)) for x in q])
    tilted = np.flatnonzero(tilts > onset - math.radians(10.0))
    if len(tilted) == 0:
        return stamps[0]
    k = tilted[-1] + 1
    return stamps[k] if k < len(stamps) else math.nan


def wait_still(w, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        _, q, _ = w['states'].between(rospy.get_time() - 0.5)
        if len(q) > 10 and np.abs(q - q[-1]).max() < 1e-6:
            return
        time.sleep(0.1)


def pour_with_fault(w, fault, amount=80.0, result_wait=3.0, dead=False):
    """Pour ``amount`` g, inject ``fault`` (a callable) 0.5 s into the flow; (landed over g,
    upright s, told s, result or None, state). ``dead``: the server will not answer."""
    fresh(w)
    t0 = rospy.get_time()
    client = send(w, PourAmountGoal(amount=amount, type='normal', motion_id=-1))
    start = flow_start(w, t0)
    while rospy.get_time() < start + 0.5:
        time.sleep(0.005)
    before = rospy.get_time()
    applied = fault()                # the relay's faults: the ROS time they took effect
    fault_time = before if applied is None else applied
    told = math.nan
    result = None
    if client.wait_for_result(rospy.Duration(result_wait)):
        told = rospy.get_time() - fault_time
        result = client.get_result()
    wait_still(w)
    rospy.sleep(1.5)                           # what was in flight lands
    landed = w['liquid'].last().glass
    upright = upright_after(w, fault_time) - fault_time
    if result is None and not dead and client.wait_for_result(rospy.Duration(60.0)):
        result = client.get_result()
    if result is not None:            # the server holds the cell until it has measured
        assert w['results'].wait(lambda m: '"/pourAmount"' in m.data, 60, t0), 'no outcome'
    return landed - amount, upright, told, result, client.get_state()


def row(name, amount, over, upright, told, result):
    ROWS.append((name, f'{amount:.0f}', f'{over:+.1f}', f'{upright:.2f}',
                 'no server' if math.isnan(told) else f'{told:.2f}',
                 (result.reason[:90] if result is not None else '(none)')))


def _set(attribute, value):
    return lambda relay: relay.set(**{attribute: value})


#: (name, the input the result must name, the relay's fault, in the short table)
FAULTS = (('scale frozen', 'scale', _set('scale', 'frozen'), True),
          ('scale silent', 'scale', _set('scale', 'silent'), False),
          ('wrist silent', 'wrist', _set('wrist', 'silent'), False),
          ('scale x0.5', 'scale', _set('scale', 'scaled'), True),
          ('joint states stalled', 'joint_states', _set('joints', 'silent'), False),
          ('goals delayed 0.5 s', 'goals', _set('delay', 0.5), True))
AMOUNTS = (80.0, 150.0) if FULL else (80.0,)


@pytest.mark.parametrize('amount', AMOUNTS)
@pytest.mark.parametrize('name, fault_input, set_up',
                         [f[:3] for f in FAULTS if FULL or f[3]])
def test_a_fault_through_ros_ends_the_pour_upright_and_is_named(world, name, fault_input,
                                                               set_up, amount):
    try:
        over, upright, told, result, _ = pour_with_fault(
            world, lambda: set_up(world['relay']), amount)
    finally:
        world['relay'].reset()
    row(name, amount, over, upright, told, result)
    assert upright <= 1.5, (name, upright, result.reason if result else None)
    assert told <= 2.0 and result.fault == fault_input and not result.success, result.reason
    assert not result.final                    # told while the arm was still on its way
    assert over <= 10.0, (name, over)


@pytest.mark.skipif(not FULL, reason='the full table only (FAIL_SAFE_FULL=1)')
@pytest.mark.parametrize('amount', AMOUNTS)
def test_a_stopped_server_leaves_the_arm_a_goal_that_ends_upright(world, amount):
    """SIGSTOP of the server for 5 s: its lease brings the bottle upright; once it runs
    again it names itself."""
    pid = world['server'].pid

    def stop():
        os.kill(pid, signal.SIGSTOP)
        threading.Timer(5.0, os.kill, (pid, signal.SIGCONT)).start()
    over, upright, told, result, _ = pour_with_fault(world, stop, amount, result_wait=9.0)
    told -= 5.0                                 # from when it runs again
    row('server SIGSTOP 5 s', amount, over, upright, told, result)
    assert upright <= 1.5 and over <= 10.0, (upright, over)
    assert told <= 2.0 and result.fault == 'server' and not result.success, result.reason


@pytest.mark.parametrize('amount', (80.0, 150.0) if FULL else (150.0,))
def test_a_cancel_in_the_flow_starts_the_way_upright_at_once(world, amount):
    """... and brings the arm back where it started within the limits, nothing spilled."""
    t0 = rospy.get_time()
    over, upright, told, result, state = pour_with_fault(
        world, lambda: world['client'].cancel_goal(), amount)
    row('cancel', amount, over, upright, told, result)
    assert state == GoalStatus.PREEMPTED and result.fault == 'cancel'
    assert 'canceled in pour' in result.reason, result.reason
    assert upright <= 1.5 and told <= 2.0, (upright, told)
    t, q, qd = world['states'].between(t0)
    assert within_limits(world['cell'].limits, t, q, qd)
    assert np.abs(q[-1] - q[0]).max() < 1e-3               # back where it started
    assert world['liquid'].last().spilled < 0.5
    assert result.stop_minimum > 0 and math.isfinite(result.after_stop)
    # what landed after the cancel, against the fastest stop the arm's limits allow
    ROWS[-1] = ROWS[-1][:5] + (f'after the cancel {result.after_stop:.1f} g, the fastest '
                               f'stop {result.stop_minimum:.1f} g',)


def test_a_cancel_while_planning_is_answered_within_0_2_s(world):
    fresh(world)
    phases = []
    client = send(world, PourAmountGoal(amount=80.0, type='normal', motion_id=-1),
                  feedback_cb=lambda f: phases.append(f.phase))
    deadline = time.monotonic() + 30
    while 'plan' not in phases and time.monotonic() < deadline:
        time.sleep(0.005)
    rospy.sleep(0.5)                           # inside the planner
    cancelled = rospy.get_time()
    client.cancel_goal()
    assert client.wait_for_result(rospy.Duration(5.0))
    answered = rospy.get_time() - cancelled
    assert world['results'].wait(lambda m: '"/pourAmount"' in m.data, 30, cancelled)
    ROWS.append(('cancel in planning', '80', '+0.0', '-', f'{answered:.3f}',
                 client.get_result().reason[:90]))
    assert client.get_state() == GoalStatus.PREEMPTED
    assert 'canceled in plan' in client.get_result().reason
    assert answered <= 0.2, answered


def test_a_killed_server_leaves_the_arm_a_goal_that_ends_upright(world):
    """kill -9 of the server: the arm holds a lease of 0.4 s, then the way upright."""
    server = world['server']
    over, upright, told, result, _ = pour_with_fault(
        world, lambda: os.kill(server.pid, signal.SIGKILL) if server.poll() is None else None,
        dead=True)
    row('server kill -9', 80, over, upright, told, result)
    # a server again for the rows after this one
    world['server'] = start_server(world['bag'])
    world['client'] = connect()
    assert result is None and math.isnan(told)
    assert upright <= 1.5 and over <= 10.0, (upright, over)


def test_a_dead_driver_is_named_sent_nothing_and_brings_the_bottle_upright_on_return(world):
    """kill -9 of the arm driver mid-pour: the arm holds where it is (as a UR does when its
    external control stops); the result names the driver within 2 s; nothing is sent to it;
    restarted, its first goal is the way upright from where the arm stands, before the server
    takes a new request. (Its joint states stop first: until its status is 1 s old too, that
    may be a stalled publisher of a live driver, and the stop is sent.)"""
    from ws_client import bridge_pid
    pid = bridge_pid('/sim_arm')
    goals = Messages(ARM + '/goal', FollowJointTrajectoryActionGoal, 500)
    box = {}

    def kill():
        box['killed'] = rospy.get_time()
        os.kill(pid, signal.SIGKILL)
    fresh(world)
    since = rospy.get_time()
    client = send(world, PourAmountGoal(amount=80.0, type='normal', motion_id=-1))
    start = flow_start(world, since)
    while rospy.get_time() < start + 0.5:
        time.sleep(0.005)
    kill()
    assert client.wait_for_result(rospy.Duration(5.0))
    told = rospy.get_time() - box['killed']
    result = client.get_result()
    assert result.fault == 'driver' and told <= 2.0, (told, result.reason)
    named = rospy.get_time()
    rospy.sleep(2.0)
    # joint states that stop may be a stalled publisher (then the stop goes out); once the
    # driver's status is gone too it is dead, and nothing more is sent
    sent_to_dead = goals.since(named + 0.05)
    assert not sent_to_dead, f'{len(sent_to_dead)} goals sent to the dead driver'
    # a new request while the bottle may still be tilted is refused
    second = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    assert second.wait_for_server(rospy.Duration(10))
    second.send_goal(PourAmountGoal(amount=40.0, type='normal', motion_id=-1))
    assert second.wait_for_result(rospy.Duration(10))
    assert second.get_state() == GoalStatus.REJECTED
    back = rospy.get_time()

    def outcome(m):                 # the first pour's, not the refusal's (it may come late)
        return '"/pourAmount"' in m.data and 'another pour is running' not in m.data
    driver = subprocess.Popen(['rosrun', 'tams_pour', 'sim_arm', '__name:=sim_arm',
                               f'_action_ns:={ARM}'])
    try:
        first = goals.wait(lambda m: True, 60, back)
        assert first, 'nothing sent to the driver once it was back'
        # from where the arm stands (the restarted driver's first joint states; this test's
        # subscription may connect after the server's)
        deadline = time.monotonic() + 30
        while not len(world['states'].between(back)[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(world['states'].between(back)[0]), 'no joint states from the driver back'
        held = world['states'].between(back)[1][0]
        start = np.array(first[0].goal.trajectory.points[0].positions)
        assert np.abs(start - held).max() < 1e-3, (start, held)
        # the server's outcome comes once the arm is back at rest
        assert world['results'].wait(outcome, 60, back)
        sent = next(t for t, m in goals.rows if t >= back)     # the way upright went out
        upright = upright_after(world, sent) - sent
        _, q, _ = world['states'].between(rospy.get_time() - 0.5)
        ROWS.append(('driver kill -9 (back after ~3 s)', '80',
                     f'{world["liquid"].last().glass - 80.0:+.1f}', f'{upright:.2f} after its '
                     f'first goal', f'{told:.2f}', result.reason[:90]))
        assert upright <= 1.5, upright
    finally:
        world['driver'] = driver
        world['results'].wait(outcome, 60, back)
