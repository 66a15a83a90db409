"""/pourAmount and the simulated liquid on the simulated cell (runs under test/pour_amount.test)."""
import contextlib
import math
import signal
import subprocess
import threading
import time

import actionlib
import numpy as np
import pytest
import rospy
from actionlib_msgs.msg import GoalStatus
from cell_moves import wait_until, within_limits
from extracted import extracted_lab, trajectory_server
from recorder import JointStates, Messages
from std_msgs.msg import Float64, String

from tams_pour.cell.config import load_cell
from tams_pour.msg import LiquidState, PourAmountAction, PourAmountGoal
from tams_pour.planning.pourer import Pourer
from tams_pour.srv import SetLiquid


@pytest.fixture(scope='module')
def cell_and_server(tmp_path_factory):
    bag, _ = extracted_lab(tmp_path_factory, 6, 2, '2,8')
    process = trajectory_server(bag)
    rospy.init_node('test_pour_amount', anonymous=True, disable_signals=True)
    cell = load_cell()
    client = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    assert client.wait_for_server(rospy.Duration(60))
    set_liquid = rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid)
    set_liquid.wait_for_service(30)
    world = dict(cell=cell, client=client, set_liquid=set_liquid,
                 states=JointStates(cell.joint_names),
                 liquid=Messages('/sim_cell/liquid', LiquidState, 100),
                 scale=Messages('/glass_scale/weight', Float64, 100), pourer=Pourer(cell),
                 results=Messages('/tams_pour/pour_result', String, 100))
    # every recorder connected and hearing its topic before the first goal (no fixed wait)
    for name in ('liquid', 'scale'):
        assert world[name].wait(lambda m: True, 30), f'no {name} messages'
    world['states'].wait_past(rospy.get_time())
    wait_until(world['results'].connected, 30, 'the result topic connected')
    yield world
    process.terminate()
    process.wait(10)


def fresh(world, fill=450.0):
    asked = rospy.get_time()
    answer = world['set_liquid'](fill, True, 0)
    assert answer.success, answer.message
    # the cell's state says so (the server waits for the scale to settle by itself)
    assert world['liquid'].wait(lambda m: abs(m.bottle - fill) < 0.05 and m.glass < 0.05, 10,
                              asked), 'the simulated liquid was not reset'


def run(world, goal, cancel_in=None, timeout=150.0):
    """Send ``goal`` (cancelled on its first feedback of phase ``cancel_in``); returns (state,
    result, phases seen)."""
    client, phases = world['client'], []
    done = threading.Event()

    def feedback(f):
        if not phases or phases[-1] != f.phase:
            phases.append(f.phase)
            if f.phase == cancel_in and not done.is_set():
                done.set()
                client.cancel_goal()
    sent = rospy.get_time()
    client.send_goal(goal, feedback_cb=feedback)
    assert client.wait_for_result(rospy.Duration(timeout))
    # a cancel's result comes once the bottle is upright; the measured outcome on the result
    # topic once the arm is back
    assert world['results'].wait(lambda m: '"/pourAmount"' in m.data, 60, sent)
    return client.get_state(), client.get_result(), phases


def tilt_of(world, q):
    pourer = world['pourer']
    T = pourer.table2base @ pourer.kin.fk(q, world['cell'].tool_frame)
    return math.degrees(math.acos(np.clip(T[2, 2], -1, 1)))


@pytest.mark.parametrize('goal, because', [
    (PourAmountGoal(amount=0.0, type='normal', motion_id=-1), 'positive number of grams'),
    (PourAmountGoal(amount=float('nan'), type='normal', motion_id=-1), 'positive number'),
    (PourAmountGoal(amount=50.0, type='sideways', motion_id=-1), "unknown pouring type"),
    (PourAmountGoal(amount=600.0, type='normal', motion_id=-1), 'more than the bottle holds'),
    (PourAmountGoal(amount=50.0, type='normal', motion_id=99999), 'unknown motion id'),
    (PourAmountGoal(amount=50.0, type='normal', motion_id=-1, sensor='thermometer'),
     "unknown sensor 'thermometer'"),
    (PourAmountGoal(amount=50.0, type='normal', motion_id=-1, glass_frame='nowhere'),
     'nowhere'),
])
def test_a_bad_goal_is_refused_with_the_reason_and_the_arm_does_not_move(cell_and_server,
                                                                         goal, because):
    world = cell_and_server
    fresh(world)
    before, t0 = world['states'].latest(), rospy.get_time()
    state, result, _ = run(world, goal)
    world['states'].wait_past(rospy.get_time() + 0.3)      # a motion would have begun by then
    _, q, _ = world['states'].between(t0)
    assert state == GoalStatus.ABORTED and not result.success
    assert because in result.reason, result.reason
    assert np.abs(q - before).max() < 1e-12


def test_the_simulated_liquid_answers_its_service_and_refuses_an_overfull_bottle(cell_and_server):
    world = cell_and_server
    answer = world['set_liquid'](5000.0, False, -1)
    assert not answer.success and 'capacity' in answer.message
    asked = rospy.get_time()
    answer = world['set_liquid'](300.0, True, -1)
    assert answer.success and answer.bottle_fill == pytest.approx(300.0)
    assert world['liquid'].wait(lambda m: abs(m.bottle - 300.0) < 0.05, 10, asked), \
        'the simulated liquid never said 300 g'


def test_a_pour_is_ended_by_the_loop_measured_on_the_glass_scale_and_a_second_is_rejected(
        cell_and_server):
    """One 50 g pour; a second goal sent while it runs is rejected with the reason, and the
    first runs to its end untouched by it (poured, measured, no fault)."""
    world = cell_and_server
    fresh(world)
    tare = np.mean([m.data for m in world['scale'].since(rospy.get_time() - 0.5)])
    second = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    assert second.wait_for_server(rospy.Duration(10))

    def send_second():
        wait_until(lambda: world['client'].get_state() == GoalStatus.ACTIVE, 30,
                   'the first goal active')
        second.send_goal(PourAmountGoal(amount=40.0, type='normal', motion_id=-1))
    sender = threading.Thread(target=send_second, daemon=True)
    sender.start()
    t0 = rospy.get_time()
    state, result, phases = run(world, PourAmountGoal(amount=50.0, type='normal',
                                                      motion_id=-1))
    sender.join(10)
    assert second.wait_for_result(rospy.Duration(10))
    assert second.get_state() == GoalStatus.REJECTED
    assert 'another pour is running' in second.get_result().reason
    # success is within max(2 g, 3 %), and a miss is honest; this checks the path and the
    # measurement, the grams only to 10 g (accuracy is the nominal table's, docs/results.md)
    assert not result.fault and result.poured_by == 'scale', result.reason
    assert abs(result.poured - 50.0) <= 10.0, result.reason
    assert result.success == (abs(result.poured - 50.0) <= result.tolerance), result.reason
    assert state == (GoalStatus.SUCCEEDED if result.success else GoalStatus.ABORTED)
    assert phases == ['choose', 'plan', 'approach', 'pour', 'return']
    assert math.isfinite(result.predicted)                 # ended by the loop, not the plan
    assert result.fill == pytest.approx(450.0, abs=10.0)    # the wrist sensor, 0.2 N steps
    # 0.5 s of the scale after the result (the server reported once it had settled)
    ended = rospy.get_time()
    wait_until(lambda: len(world['scale'].since(ended)) >= 5, 10, '0.5 s of the scale')
    settled = np.mean([m.data for m in world['scale'].since(ended)])
    assert result.poured == pytest.approx((settled - tare) * 1000, abs=0.5)
    truth = world['liquid'].last()
    assert truth.glass == pytest.approx(result.poured, abs=0.5)
    assert truth.spilled < 0.5
    t, q, qd = world['states'].between(t0)
    assert within_limits(world['cell'].limits, t, q, qd)
    assert np.abs(q[-1] - q[0]).max() < 1e-3 and tilt_of(world, q[-1]) < 5.0


# (a cancel in the pour: test/fail_safe.test)
@pytest.mark.parametrize('phase', ['plan', 'approach'])
def test_a_cancel_brings_the_bottle_upright_within_the_limits(cell_and_server, phase):
    world = cell_and_server
    fresh(world)
    t0 = rospy.get_time()
    state, result, phases = run(world, PourAmountGoal(amount=80.0, type='normal',
                                                      motion_id=-1), cancel_in=phase)
    assert state == GoalStatus.PREEMPTED, (state, result.reason)
    assert f'canceled in {phase}' in result.reason, result.reason
    world['states'].wait_past(rospy.get_time())
    t, q, qd = world['states'].between(t0)
    assert within_limits(world['cell'].limits, t, q, qd)
    assert tilt_of(world, q[-1]) < 5.0
    assert np.abs(q[-1] - q[0]).max() < 1e-3               # back where it started
    if phase == 'plan':
        assert np.abs(q - q[0]).max() < 1e-12               # it never moved
        assert result.poured == 0.0
    assert world['liquid'].last().spilled < 0.5


def test_ctrl_c_on_a_tool_cancels_its_pour_and_waits_for_the_bottle_upright(cell_and_server):
    """SIGINT to pour_amount_batch while it pours: it cancels its goal and ends only once the
    server says the bottle is upright (no liquid leaves the bottle after it ended)."""
    world = cell_and_server
    fresh(world)
    since = rospy.get_time()
    tool = subprocess.Popen(['rosrun', 'tams_pour', 'pour_amount_batch', '--count', '1',
                             '--no-open-loop'], stderr=subprocess.PIPE, text=True)
    try:
        peak = [0.0]                      # the tool sets its own fill first

        def flowing(m):
            peak[0] = max(peak[0], m.bottle)
            return m.bottle < peak[0] - 2.0
        assert world['liquid'].wait(flowing, 120, since), 'no flow'
        tool.send_signal(signal.SIGINT)
        _, err = tool.communicate(timeout=60)
    finally:
        if tool.poll() is None:
            tool.kill()
    ended = rospy.get_time()
    assert tool.returncode == 130, err
    assert 'interrupted: the pour was cancelled' in err and 'canceled in pour' in err, err
    deadline = time.monotonic() + 10
    while world['liquid'].last().header.stamp.to_sec() < ended + 2.0:
        assert time.monotonic() < deadline, 'no liquid state 2 s after the tool ended'
        time.sleep(0.05)
    at_end = [m.bottle for m in world['liquid'].since(ended)]
    assert at_end[0] - at_end[-1] < 0.5, f'{at_end[0] - at_end[-1]:.2f} g left the bottle after'
    # this pour's measured outcome: the server publishes it once the arm is back and its lock
    # free (any /pourAmount message let the next test stop the arm while this one returned)
    assert world['results'].wait(lambda m: '"/pourAmount"' in m.data and 'canceled in pour'
                                 in m.data, 60, since)


def test_a_stopped_arm_is_refused_before_planning_naming_what_to_do(cell_and_server):
    from std_srvs.srv import Trigger
    world = cell_and_server
    fresh(world)
    dashboard = '/ur_hardware_interface/dashboard/'
    stop, play = (rospy.ServiceProxy(dashboard + n, Trigger) for n in ('stop', 'play'))
    before, t0 = world['states'].latest(), rospy.get_time()
    assert stop().success
    try:
        state, result, phases = run(world, PourAmountGoal(amount=40.0, type='normal',
                                                          motion_id=-1))
    finally:
        assert play().success
    assert state == GoalStatus.ABORTED and 'plan' not in phases
    assert 'the robot program is not running' in result.reason, result.reason
    assert f'{dashboard}play' in result.reason
    _, q, _ = world['states'].between(t0)
    assert np.abs(q - before).max() < 1e-12


@contextlib.contextmanager
def slider_at(fraction):
    """The UR's speed slider at ``fraction`` for the block, entered once the arm reports that
    speed scaling, and back at 1 after it."""
    from ur_msgs.srv import SetSpeedSliderFraction
    slider = rospy.ServiceProxy('/ur_hardware_interface/set_speed_slider',
                                SetSpeedSliderFraction)
    speed = Messages('/speed_scaling_factor', Float64, 10)
    assert slider(fraction).success
    try:
        assert speed.wait(lambda m: abs(m.data - fraction) < 1e-9, 10)
        yield
    finally:
        assert slider(1.0).success


def test_at_half_speed_the_loop_cuts_on_the_arms_trajectory_time(cell_and_server):
    """The UR's slider at 50 %: the scaled controller runs the trajectory at half speed and
    the cut is timed on its trajectory time (at 100 % timing it would land late)."""
    world = cell_and_server
    fresh(world)
    with slider_at(0.5):
        t0 = rospy.get_time()
        state, result, phases = run(world, PourAmountGoal(amount=60.0, type='normal',
                                                          motion_id=-1), timeout=240.0)
    truth = world['liquid'].last()
    assert abs(truth.glass - 60.0) <= 5.0, result.reason
    assert truth.spilled < 0.5 and math.isfinite(result.predicted)
    t, q, qd = world['states'].between(t0)
    assert within_limits(world['cell'].limits, t, q, qd)
    assert np.all(np.abs(qd) <= 0.5 * world['cell'].limits.velocity + 1e-6)


def test_at_zero_speed_nothing_is_poured_and_the_goal_says_why(cell_and_server):
    """The slider at 0 % (the arm paused): the request waits its 5 s for the arm, then is
    refused with what to do; the arm never moved and nothing left the bottle."""
    world = cell_and_server
    fresh(world)
    with slider_at(0.0):
        before, t0 = world['states'].latest(), rospy.get_time()
        state, result, phases = run(world, PourAmountGoal(amount=40.0, type='normal',
                                                          motion_id=-1))
    assert state == GoalStatus.ABORTED and not result.success
    assert 'the arm is paused' in result.reason and 'set_speed_slider' in result.reason, \
        result.reason
    _, q, _ = world['states'].between(t0)
    assert np.abs(q - before).max() < 1e-12
    truth = world['liquid'].last()
    assert truth.glass < 0.05 and abs(truth.bottle - 450.0) < 0.05


# the learning's pour runs before the wrist's zeroing, which puts the bottle down and grasps it
# again: after that regrasp the next pours on this cell were ended by the wrist-scale
# cross-check in their first grams (not traced; docs/results.md, 2026-12-24 third)

def test_an_untuned_bottle_is_poured_short_topped_up_and_every_motion_teaches(cell_and_server,
                                                                              tmp_path):
    """With ``~learned`` set the server updates the bottle's and liquid's entry after each
    motion (the result first, the update after it), the old entries kept. Where the learned
    values say the bottle is untuned, the first motion is asked for 80 % of the amount, it
    teaches the values, and a second motion pours the rest on them: one result for the amount
    asked for. The values taught are the simulated plant's own within their spreads (how far
    a pour teaches an untuned plant: test/control)."""
    import dataclasses

    from tams_pour.control.controller import load_control_parameters
    from tams_pour.control.learning import (
        LEARNED,
        UNTUNED_SPREAD,
        LearnedDatabase,
        prior_estimate,
    )
    from tams_pour.ros.params import config_path
    from tams_pour.ros.server_config import set_server_params
    from tams_pour.sim.plant import PlantParameters
    world = cell_and_server
    cell = world['cell']
    path = str(tmp_path / 'learned.yaml')
    control = load_control_parameters(config_path('pouring.yaml'), cell.liquid)
    untuned = dataclasses.replace(prior_estimate(control, cell.bottle, cell.liquid.name,
                                                 UNTUNED_SPREAD), by='the test: untuned')
    LearnedDatabase(path).store(cell.bottle.name, cell.liquid.name, untuned)
    set_server_params('/trajectory_server', {'learned': path})
    try:
        fresh(world)
        t0 = rospy.get_time()
        state, result, phases = run(world, PourAmountGoal(amount=60.0, type='normal',
                                                          motion_id=-1), timeout=300.0)
        motions = phases.count('choose')
        assert motions >= 2 and f'in {motions} motions' in result.reason, result.reason
        assert abs(result.poured - 60.0) <= result.tolerance, result.reason
        assert state == GoalStatus.SUCCEEDED and result.success
        assert world['liquid'].last().glass == pytest.approx(result.poured, abs=0.5)
        t, q, qd = world['states'].between(t0)
        assert within_limits(world['cell'].limits, t, q, qd)
        deadline = time.monotonic() + 60         # the update runs after the result
        while LearnedDatabase(path).estimate(cell.bottle.name,
                                             cell.liquid.name).pours < motions:
            assert time.monotonic() < deadline, 'not every motion taught'
            time.sleep(0.2)
        database = LearnedDatabase(path)
        found = database.estimate(cell.bottle.name, cell.liquid.name)
        previous = database.previous(cell.bottle.name, cell.liquid.name)
        assert [e.pours for e in previous] == list(range(motions - 1, -1, -1))
        assert previous[-1].by == 'the test: untuned'          # the first entry kept
        plant = PlantParameters.nominal(cell)
        truth = (plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor,
                 plant.liquid.glug_coefficient, plant.scale.lag, cell.bottle.empty_mass)
        for name, mean, std, true in zip(LEARNED, found.mean, found.std, truth):
            assert abs(mean - true) <= 2.5 * std + 0.01 * true, (name, mean, std, true)
    finally:
        set_server_params('/trajectory_server', {'learned': ''})

def test_the_wrist_is_zeroed_only_with_the_gripper_empty(cell_and_server):
    """/tams_pour/zero_wrist refuses while the bottle is held (the zero would weigh it as
    nothing); with the gripper open it zeroes through the FT driver's accessor, and the bottle
    grasped again weighs what the cell says it holds."""
    import tf2_ros
    from cell_moves import ARM_ACTION, bottle_in, grasp_again
    from control_msgs.msg import FollowJointTrajectoryAction
    from geometry_msgs.msg import WrenchStamped
    from std_srvs.srv import Trigger

    from tams_pour.liquid.model import GRAVITY
    from tams_pour.srv import GripperControl
    world = cell_and_server
    cell = world['cell']
    zero = rospy.ServiceProxy('/tams_pour/zero_wrist', Trigger)
    gripper = rospy.ServiceProxy('/gripper/control', GripperControl)
    wrench = Messages('/robotiq_ft_wrench', WrenchStamped, 100)
    arm = actionlib.SimpleActionClient(ARM_ACTION, FollowJointTrajectoryAction)
    assert arm.wait_for_server(rospy.Duration(10))
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    refused = zero()
    assert not refused.success and 'holds the bottle' in refused.message, refused.message
    assert gripper(False).success
    assert world['liquid'].wait(lambda m: not m.held, 10, rospy.get_time())
    put_down = bottle_in(buffer, 'table_top')
    answer = zero()
    assert answer.success and 'zeroed' in answer.message, answer.message
    grasp_again(cell, arm, world['states'], buffer, gripper, put_down)
    assert world['liquid'].wait(lambda m: m.held, 10, rospy.get_time())
    since, deadline = rospy.get_time(), time.monotonic() + 5
    while len(wrench.since(since)) < 20:
        assert time.monotonic() < deadline, 'no wrist readings'
        time.sleep(0.02)
    forces = [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
              for m in wrench.since(since)]
    weighed = np.linalg.norm(np.mean(forces, axis=0)) / GRAVITY
    held = cell.bottle.empty_mass + world['liquid'].last().bottle / 1000
    assert weighed == pytest.approx(held, abs=0.01)       # 10 g: the 0.2 N steps

