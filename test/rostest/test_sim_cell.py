"""The simulated cell through its ROS interfaces (runs under rostest: test/sim_cell.test)."""
import actionlib
import numpy as np
import pytest
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from cell_moves import bottle_in, grasp_again, make_goal, wait_until
from control_msgs.msg import FollowJointTrajectoryAction
from recorder import JointStates, Messages

from tams_pour.arm.kinematics import UR5Kinematics
from tams_pour.cell.config import load_cell
from tams_pour.cell.tree import cell_tree
from tams_pour.ros.conversions import transform_from_transform_msg
from tams_pour.sim.arm import ErrorCode
from tams_pour.srv import GripperControl

ACTION = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'


@pytest.fixture(scope='module')
def ros():
    rospy.init_node('test_sim_cell', anonymous=True, disable_signals=True)
    cell = load_cell()
    client = actionlib.SimpleActionClient(ACTION, FollowJointTrajectoryAction)
    assert client.wait_for_server(rospy.Duration(30)), 'no action server'
    recorder = JointStates(cell.joint_names)
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    deadline = rospy.get_time() + 10
    while not recorder.rows and rospy.get_time() < deadline:
        rospy.sleep(0.05)
    return cell, client, recorder, buffer


def test_joint_states_at_125_hz(ros):
    _, _, recorder, _ = ros
    t0 = rospy.get_time()
    wait_until(lambda: len(recorder.between(t0)[0]) >= 250, what='250 joint states')
    stamps, _, _ = recorder.between(t0)
    # the rate from the messages' own stamps, not from the wall clock around them
    assert np.median(np.diff(stamps)) == pytest.approx(1 / 125, abs=0.5e-3)
    assert np.all(np.diff(stamps) > 0)


def test_five_second_trajectory_reaches_the_goal_and_tf_matches_fk(ros):
    cell, client, recorder, buffer = ros
    q0 = recorder.latest()
    target = q0 + np.array([0.4, 0.15, -0.2, 0.1, 0.3, -0.5])
    middle = (q0 + target) / 2
    sent = rospy.get_time()
    client.send_goal(make_goal(cell.joint_names, [(2.5, middle), (5.0, target)]))
    assert client.wait_for_result(rospy.Duration(15))
    assert client.get_state() == GoalStatus.SUCCEEDED
    assert client.get_result().error_code == ErrorCode.SUCCESSFUL
    wait_until(lambda: np.abs(recorder.latest() - target).max() < 1e-9, what='the target')
    q_end = recorder.latest()
    # 5 s from leaving q0 to reaching the target, on the joint states' own stamps
    t, q, _ = recorder.between(sent - 0.5)          # with samples at rest before the goal
    moving = np.flatnonzero(np.abs(q - q0).max(axis=1) > 1e-9)
    arrived = np.flatnonzero(np.abs(q - target).max(axis=1) < 1e-9)
    assert moving[0] > 0, 'no sample at rest before the motion'
    assert t[arrived[0]] - t[moving[0] - 1] == pytest.approx(5.0, abs=0.02), (
        moving[:3], arrived[:3], len(t), t[0], sent)
    tree = cell_tree(cell)
    kin = UR5Kinematics.from_cell(cell, tree)
    # tf at the stamp of a joint state at the target: the latest tf may still be
    # robot_state_publisher's of a sample a few micrometres before it
    msg = buffer.lookup_transform('world', 's_model_tool0', rospy.Time.from_sec(t[arrived[0]]),
                                  rospy.Duration(2))
    world2tool = transform_from_transform_msg(msg.transform)
    expected = tree.fixed_transform('world', cell.base_frame) @ kin.fk(q_end, 's_model_tool0')
    assert np.linalg.norm(world2tool[:3, 3] - expected[:3, 3]) < 1e-6
    assert np.abs(world2tool[:3, :3] - expected[:3, :3]).max() < 1e-6


def test_over_speed_is_refused_with_invalid_goal(ros):
    cell, client, recorder, _ = ros
    q0 = recorder.latest()
    client.send_goal(make_goal(cell.joint_names, [(0.5, q0 + [1.5, 0, 0, 0, 0, 0])]))
    assert client.wait_for_result(rospy.Duration(5))
    assert client.get_state() == GoalStatus.REJECTED
    result = client.get_result()
    assert result.error_code == ErrorCode.INVALID_GOAL
    assert 'ur5_shoulder_pan_joint velocity' in result.error_string
    rospy.sleep(0.2)
    assert np.abs(recorder.latest() - q0).max() < 1e-12     # nothing moved


def test_unknown_joints_and_bad_times_are_refused(ros):
    cell, client, recorder, _ = ros
    q0 = recorder.latest()
    names = list(cell.joint_names[:5]) + ['wrist_3_joint']
    client.send_goal(make_goal(names, [(2.0, q0)]))
    client.wait_for_result(rospy.Duration(5))
    assert client.get_result().error_code == ErrorCode.INVALID_JOINTS
    # five of the six joints: INVALID_JOINTS as joint_trajectory_controller answers
    client.send_goal(make_goal(list(cell.joint_names[:5]), [(2.0, q0[:5])]))
    client.wait_for_result(rospy.Duration(5))
    result = client.get_result()
    assert result.error_code == ErrorCode.INVALID_JOINTS, result.error_string
    assert 'missing joints' in result.error_string and cell.joint_names[5] in result.error_string
    client.send_goal(make_goal(cell.joint_names, [(2.0, q0), (2.0, q0 + 0.01)]))
    client.wait_for_result(rospy.Duration(5))
    result = client.get_result()
    assert result.error_code == ErrorCode.INVALID_GOAL
    assert 'increase strictly' in result.error_string
    client.send_goal(make_goal(cell.joint_names, [(0.0, q0 + 0.2), (2.0, q0)]))
    client.wait_for_result(rospy.Duration(5))
    result = client.get_result()
    assert result.error_code == ErrorCode.INVALID_GOAL
    assert 'time_from_start 0' in result.error_string


def test_cancel_stops_the_arm_within_the_acceleration_limit(ros):
    cell, client, recorder, _ = ros
    q0 = recorder.latest()
    target = q0 + np.array([-1.2, 0, 0, 0, 0, 1.2])
    sent = rospy.get_time()
    client.send_goal(make_goal(cell.joint_names, [(3.0, target)]))
    # cancel while it moves fast (not after a fixed sleep)
    wait_until(lambda: len(recorder.between(sent)[2]) and
               np.abs(recorder.between(sent)[2][-1]).max() > 0.5, what='moving at 0.5 rad/s')
    t_cancel = rospy.get_time()
    client.cancel_goal()
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.PREEMPTED
    wait_until(lambda: recorder.between(t_cancel)[0][-1:].size and
               np.abs(recorder.between(t_cancel)[2][-1]).max() < 1e-9, what='rest')
    t, q, qd = recorder.between(t_cancel - 0.5, rospy.get_time())
    acc = np.diff(qd, axis=0) / np.diff(t)[:, None]
    # mean acceleration between two samples is bounded by the peak acceleration
    assert np.all(np.abs(acc) <= cell.limits.acceleration * (1 + 1e-6))
    assert np.abs(qd[-1]).max() < 1e-9                      # at rest
    assert np.abs(q[-1] - target).max() > 0.1               # stopped short of the target
    velocity_at_cancel = np.abs(qd[np.searchsorted(t, t_cancel)]).max()
    assert velocity_at_cancel > 0.3                         # it was moving when cancelled


def test_gripper_releases_the_bottle_and_grasps_it_again_where_it_stands(ros):
    cell, client, recorder, buffer = ros
    rospy.wait_for_service('/gripper/control', 10)
    control = rospy.ServiceProxy('/gripper/control', GripperControl)

    assert np.allclose(bottle_in(buffer, 's_model_tool0')[:3, 3],
                       [0, 0, cell.bottle.height / 2], atol=1e-6)
    assert control(False).success
    wait_until(lambda: bottle_in(buffer, 'table_top')[2, 3] == pytest.approx(
        cell.bottle.height, abs=1e-6), what='the bottle on the table on tf')
    put_down = bottle_in(buffer, 'table_top')
    assert put_down[2, 3] == pytest.approx(cell.bottle.height, abs=1e-6)
    assert put_down[2, 2] == pytest.approx(1.0)                       # upright
    # closing in the air, away from it, grasps nothing
    assert control(True).success
    rospy.sleep(0.2)
    assert np.allclose(bottle_in(buffer, 'table_top'), put_down, atol=1e-9)
    assert control(False).success
    grasp_again(*ros, control, put_down)
    held = bottle_in(buffer, 's_model_tool0')
    assert np.allclose(held[:3, 3], [0, 0, cell.bottle.height / 2], atol=1e-6)
    # it came along: lifted with the tool
    wait_until(lambda: bottle_in(buffer, 'table_top')[2, 3] > put_down[2, 3] + 0.1,
               what='the lift')


def test_a_driver_that_dies_mid_motion_is_noticed_within_the_driver_timeout(ros):
    # a second simulated arm in its own namespace, killed while it executes a 6 s trajectory
    import subprocess
    import threading
    import time

    from tams_pour.arm.trajectory import JointTrajectory
    from tams_pour.ros.arm_client import ArmClient, ExecutionError
    cell = ros[0]
    ns = '/arm2/follow_joint_trajectory'
    driver = subprocess.Popen(['rosrun', 'tams_pour', 'sim_arm', '__name:=sim_arm2',
                               f'_action_ns:={ns}', 'joint_states:=/arm2/joint_states',
                               '_driver_ns:=/arm2/ur_hardware_interface',
                               '_controller_manager:=/arm2/controller_manager',
                               '_speed_topic:=/arm2/speed_scaling_factor'])
    try:
        arm = ArmClient(cell.joint_names, cell.limits, ns, '/arm2/joint_states',
                        driver_timeout=1.5, driver_ns='/arm2/ur_hardware_interface')
        arm.wait(30.0)
        q0 = arm.current()
        traj = JointTrajectory(np.array([3.0, 6.0]), np.array([q0 + [0.4, 0, 0, 0, 0, 0], q0]))
        outcome = {}

        def run():
            try:
                outcome['result'] = arm.execute(traj)
            except ExecutionError as err:
                outcome['error'] = err
                outcome['at'] = time.monotonic()
        worker = threading.Thread(target=run)
        started = time.monotonic()
        worker.start()
        while arm.current() is None or np.abs(arm.current() - q0).max() < 0.01:
            time.sleep(0.01)                                     # it moves: kill the driver
        driver.kill()
        killed = time.monotonic()
        worker.join(30)
        assert 'went away' in str(outcome.get('error')), outcome
        # noticed after the status timeout, before the 6 s trajectory would have ended (the
        # old client waited for its end plus 10 s)
        assert outcome['at'] < started + traj.duration, (outcome['at'] - killed)
    finally:
        driver.kill()
        driver.wait(10)


def test_a_late_goal_is_refused_naming_the_late_stamp_first(ros):
    """A goal that arrives after its stamp loses its earlier points and then jumps; the cause
    to name is the late stamp, not the acceleration it leads to."""
    cell, client, recorder, _ = ros
    q0 = recorder.latest()
    goal = make_goal(cell.joint_names, [(0.3, q0 + [0.3, 0, 0, 0, 0, 0]), (0.6, q0)])
    goal.trajectory.header.stamp = rospy.Time.from_sec(rospy.get_time() - 0.25)
    client.send_goal(goal)
    assert client.wait_for_result(rospy.Duration(5))
    assert client.get_state() == GoalStatus.REJECTED
    text = client.get_result().error_string
    assert text.startswith('late stamp: the goal arrived 0.2'), text
    assert 'its earlier points were dropped, and then: ' in text


def _latest(topic, kind, timeout=10.0):
    return rospy.wait_for_message(topic, kind, timeout=timeout)


def test_at_half_speed_a_two_second_goal_takes_four_and_the_factor_is_published(ros):
    from std_msgs.msg import Float64
    from ur_msgs.srv import SetSpeedSliderFraction
    cell, client, recorder, _ = ros
    slider = rospy.ServiceProxy('/ur_hardware_interface/set_speed_slider',
                                SetSpeedSliderFraction)
    assert not slider(1.5).success                    # outside [0, 1]: refused
    assert slider(0.5).success
    try:
        wait_until(lambda: abs(_latest('/speed_scaling_factor', Float64).data - 0.5) < 1e-9,
                   what='the factor at 0.5')
        q0 = recorder.latest()
        target = q0 + np.array([0.3, 0, 0, 0, 0, 0])
        sent = rospy.get_time()
        client.send_goal(make_goal(cell.joint_names, [(2.0, target)]))
        assert client.wait_for_result(rospy.Duration(15))
        assert client.get_state() == GoalStatus.SUCCEEDED
        t, q, _ = recorder.between(sent - 0.5)
        moving = np.flatnonzero(np.abs(q - q0).max(axis=1) > 1e-9)
        arrived = np.flatnonzero(np.abs(q - target).max(axis=1) < 1e-9)
        # the trajectory advances 0.5 dt per step: 4 s on the joint states' stamps
        assert t[arrived[0]] - t[moving[0] - 1] == pytest.approx(4.0, abs=0.02)
    finally:
        assert slider(1.0).success
    wait_until(lambda: _latest('/speed_scaling_factor', Float64).data == 1.0,
               what='the factor back at 1')


def test_a_stopped_program_preempts_the_goal_and_refuses_the_next_until_play(ros):
    from controller_manager_msgs.srv import ListControllers
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger
    cell, client, recorder, _ = ros
    dashboard = '/ur_hardware_interface/dashboard/'
    stop, play = (rospy.ServiceProxy(dashboard + n, Trigger) for n in ('stop', 'play'))
    listed = rospy.ServiceProxy('/controller_manager/list_controllers', ListControllers)
    q0 = recorder.latest()
    sent = rospy.get_time()
    client.send_goal(make_goal(cell.joint_names, [(3.0, q0 + [0.4, 0, 0, 0, 0, 0])]))
    wait_until(lambda: len(recorder.between(sent)[2]) and
               np.abs(recorder.between(sent)[2][-1]).max() > 0.1, what='moving')
    assert stop().success
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.PREEMPTED
    assert not _latest('/ur_hardware_interface/robot_program_running', Bool).data
    states = {c.name: c.state for c in listed().controller}
    assert states['scaled_pos_joint_traj_controller'] == 'stopped'
    wait_until(lambda: np.abs(recorder.between(sent)[2][-1]).max() < 1e-9, what='rest')
    client.send_goal(make_goal(cell.joint_names, [(2.0, q0)]))
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.REJECTED
    assert 'Controller is not running' in client.get_result().error_string
    assert play().success and _latest('/ur_hardware_interface/robot_program_running',
                                      Bool).data
    client.send_goal(make_goal(cell.joint_names, [(2.0, q0)]))
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.SUCCEEDED


def test_a_protective_stop_is_unlocked_five_seconds_after_it_at_the_earliest(ros):
    from std_srvs.srv import Trigger
    from ur_dashboard_msgs.msg import SafetyMode
    dashboard = '/ur_hardware_interface/dashboard/'
    unlock, play = (rospy.ServiceProxy(dashboard + n, Trigger)
                    for n in ('unlock_protective_stop', 'play'))
    stopped_at = rospy.get_time()
    assert rospy.ServiceProxy('/sim_arm/protective_stop', Trigger)().success
    assert _latest('/ur_hardware_interface/safety_mode', SafetyMode).mode == \
        SafetyMode.PROTECTIVE_STOP
    answer = unlock()
    assert not answer.success and 'until 5s after occurrence' in answer.message
    assert not play().success                         # not in a protective stop
    wait_until(lambda: rospy.get_time() - stopped_at > 4.9 and unlock().success, timeout=15.0,
               what='the unlock')
    assert rospy.get_time() - stopped_at >= 5.0
    assert _latest('/ur_hardware_interface/safety_mode', SafetyMode).mode == SafetyMode.NORMAL
    assert play().success


def test_preflight_passes_on_the_simulated_cell_and_names_a_stopped_program(ros):
    import subprocess

    from std_srvs.srv import Trigger
    dashboard = '/ur_hardware_interface/dashboard/'
    done = subprocess.run(['rosrun', 'tams_pour', 'preflight'], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'preflight: ' in done.stdout and 'failed' not in done.stdout.splitlines()[-1]
    assert '[ ok ] /joint_states: 125 Hz' in done.stdout
    assert rospy.ServiceProxy(dashboard + 'stop', Trigger)().success
    try:
        done = subprocess.run(['rosrun', 'tams_pour', 'preflight'], capture_output=True,
                              text=True, timeout=60)
    finally:
        assert rospy.ServiceProxy(dashboard + 'play', Trigger)().success
    assert done.returncode == 1
    assert '[FAIL] the arm may move: the robot program is not running' in done.stdout
    assert f'{dashboard}play' in done.stdout
    assert '[ ok ] message definitions:' in done.stdout
    assert '[ ok ] /robotiq_ft_sensor_acc (the wrist sensor\'s zeroing): serial' in done.stdout


def test_preflight_names_a_driver_built_against_another_definition(ros):
    """A scale driver whose std_msgs/Float64 has another md5 (built against another release):
    the master lists the right type, the package's subscriber hears nothing, and the
    preflight names the definition, not only the silence."""
    import subprocess

    from std_msgs.msg import Float64

    class OtherFloat64(Float64):
        _md5sum = '0' * 32
    publisher = rospy.Publisher('/other_scale', OtherFloat64, queue_size=5)
    timer = rospy.Timer(rospy.Duration(0.1), lambda _: publisher.publish(OtherFloat64(0.2)))
    try:
        done = subprocess.run(['rosrun', 'tams_pour', 'preflight', '--scale', '/other_scale'],
                              capture_output=True, text=True, timeout=60)
    finally:
        timer.shutdown()
        publisher.unregister()
    assert done.returncode == 1, done.stdout
    assert (f'[FAIL] /other_scale definition: std_msgs/Float64 md5 {"0" * 32}; this package '
            f'has std_msgs/Float64 md5 {Float64._md5sum}') in done.stdout, done.stdout


def test_the_register_adapter_activates_the_gripper_and_closes_it_on_the_bottle(ros):
    """robotiq_3f_adapter against the simulated gripper's register protocol (the real
    driver's topics): it activates the inactive gripper, and its GripperControl closes on the
    held bottle (all fingers stopped on an object) and opens."""
    import subprocess

    from recorder import Messages
    from robotiq_3f_gripper_articulated_msgs.msg import (
        Robotiq3FGripperRobotInput,
        Robotiq3FGripperRobotOutput,
    )
    registers = Messages('/Robotiq3FGripperRobotInput', Robotiq3FGripperRobotInput, 500)
    # an action before the activation has completed is the manual's fault 0x05
    out = rospy.Publisher('/Robotiq3FGripperRobotOutput', Robotiq3FGripperRobotOutput,
                          queue_size=5, latch=True)
    wait_until(lambda: out.get_num_connections() > 0, what='the gripper listening')
    t0 = rospy.get_time()
    out.publish(Robotiq3FGripperRobotOutput(rACT=1))
    out.publish(Robotiq3FGripperRobotOutput(rACT=1, rGTO=1, rPRA=255))
    assert registers.wait(lambda m: m.gFLT == 0x05, 5, t0)
    out.publish(Robotiq3FGripperRobotOutput())                     # reset again
    adapter = subprocess.Popen(['rosrun', 'tams_pour', 'robotiq_3f_adapter',
                                '_service:=/gripper_3f/control'])
    try:
        rospy.wait_for_service('/gripper_3f/control', 30)
        assert registers.wait(lambda m: m.gIMC == 3 and m.gACT == 1, 5, t0)
        control = rospy.ServiceProxy('/gripper_3f/control', GripperControl)
        t1 = rospy.get_time()
        assert control(True).success                               # the bottle is held
        last = registers.wait(lambda m: m.gPRA == 255 and m.gSTA == 2, 5, t1)[-1]
        assert (last.gDTA, last.gDTB, last.gDTC, last.gFLT) == (2, 2, 2, 0)
        t2 = rospy.get_time()
        assert control(False).success                              # put down on the table
        assert registers.wait(lambda m: m.gPRA == 0 and m.gSTA == 3, 5, t2)
        t3 = rospy.get_time()
        assert control(True).success                  # in the air: nothing to stop on
        assert registers.wait(lambda m: m.gPRA == 255 and m.gSTA == 3, 5, t3)
        assert control(False).success
        # down at the bottle where it stands: closed on it again, all fingers on an object
        grasp_again(*ros, control, bottle_in(ros[3], 'table_top'))
        assert registers.wait(lambda m: m.gPRA == 255 and m.gSTA == 2, 5, rospy.get_time())
    finally:
        adapter.terminate()
        adapter.wait(10)


def test_the_wrist_sensor_zeroed_empty_weighs_the_bottle_without_its_bias(ros):
    """sim_cell.test gives the FT150 a bias of (0.4, -0.3, 0.8) N (drift since its last zero):
    the driver's SET_ZERO with the gripper empty takes it out, and the bottle grasped again
    weighs what it holds; the identity commands answer too."""
    from geometry_msgs.msg import WrenchStamped
    from robotiq_ft_sensor.srv import sensor_accessor, sensor_accessorRequest

    from tams_pour.liquid.model import GRAVITY
    from tams_pour.msg import LiquidState
    cell, client, recorder, buffer = ros
    wrench = Messages('/robotiq_ft_wrench', WrenchStamped, 200)
    liquid = Messages('/sim_cell/liquid', LiquidState, 20)
    rospy.wait_for_service('/robotiq_ft_sensor_acc', 10)
    accessor = rospy.ServiceProxy('/robotiq_ft_sensor_acc', sensor_accessor)
    control = rospy.ServiceProxy('/gripper/control', GripperControl)

    def force_error():
        """The mean of 20 readings less the held bottle's weight in the sensor frame (N)."""
        since = rospy.get_time()
        wait_until(lambda: len(wrench.since(since)) >= 22, 5, 'wrist readings')
        force = np.mean([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
                         for m in wrench.since(since)[2:22]], axis=0)
        msg = buffer.lookup_transform(cell.world_frame, cell.frame('ft150'), rospy.Time(0),
                                      rospy.Duration(2))
        world2sensor = transform_from_transform_msg(msg.transform)
        mass = cell.bottle.empty_mass + liquid.last().bottle / 1000
        return force - world2sensor[:3, :3].T @ [0.0, 0.0, -mass * GRAVITY]

    if not liquid.wait(lambda m: m.held, 2):     # left on the table by the test before
        assert control(False).success
        grasp_again(*ros, control, bottle_in(buffer, 'table_top'))
    assert liquid.wait(lambda m: m.held, 10, rospy.get_time())
    assert np.linalg.norm(force_error() - [0.4, -0.3, 0.8]) < 0.15    # the bias as it is
    serial = accessor(command_id=sensor_accessorRequest.COMMAND_GET_SERIAL_NUMBER)
    assert serial.success and serial.res
    assert control(False).success
    assert liquid.wait(lambda m: not m.held, 10, rospy.get_time())
    put_down = bottle_in(buffer, 'table_top')
    answer = accessor(command_id=sensor_accessorRequest.COMMAND_SET_ZERO)
    assert answer.success, answer.res
    assert accessor(command='SET_ZRO').success         # the old string form zeroes too
    grasp_again(*ros, control, put_down)
    assert liquid.wait(lambda m: m.held, 10, rospy.get_time())
    assert np.linalg.norm(force_error()) < 0.15                       # the bottle alone
    assert not accessor(command_id=3).success
