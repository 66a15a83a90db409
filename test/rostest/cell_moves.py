"""Moves of the simulated cell's arm and gripper that tests share (a real master; no asserts
beyond the moves' own)."""
import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from control_msgs.msg import FollowJointTrajectoryGoal
from trajectory_msgs.msg import JointTrajectory as JointTrajectoryMsg
from trajectory_msgs.msg import JointTrajectoryPoint

from tams_pour.arm.kinematics import UR5Kinematics
from tams_pour.cell.tree import cell_tree
from tams_pour.ros.conversions import transform_from_transform_msg

ARM_ACTION = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'


def make_goal(names, points, velocities=None):
    msg = JointTrajectoryMsg(joint_names=list(names))
    for k, (t, q) in enumerate(points):
        p = JointTrajectoryPoint(positions=list(q), time_from_start=rospy.Duration(t))
        if velocities is not None:
            p.velocities = list(velocities[k])
        msg.points.append(p)
    return FollowJointTrajectoryGoal(trajectory=msg)


def within_limits(limits, t, q, qd):
    """Joint states ``t`` (k,) s, ``q``, ``qd`` (k, 6) within the arm's ``limits``: the
    velocities, and the accelerations between states (a hair over for the stamps' rounding)."""
    acc = np.diff(qd, axis=0) / np.diff(t)[:, None]
    return bool(np.all(np.abs(acc) <= limits.acceleration * (1 + 1e-6))
                and np.all(np.abs(qd) <= limits.velocity * (1 + 1e-9)))


def wait_until(condition, timeout=20.0, what='the condition'):
    """Poll ``condition()`` until true; fails after ``timeout`` s (a limit, not a window)."""
    deadline = rospy.get_time() + timeout
    while not condition():
        assert rospy.get_time() < deadline, f'{what} not reached within {timeout} s'
        rospy.sleep(0.02)


def bottle_in(buffer, frame):
    msg = buffer.lookup_transform(frame, 'bottle', rospy.Time(0), rospy.Duration(2))
    return transform_from_transform_msg(msg.transform)


def grasp_again(cell, client, recorder, buffer, control, put_down):
    """Drive the gripper down to the bottle standing at ``put_down`` (table frame; IK of the
    grasp pose) with the arm's action ``client``, close it with ``control`` (GripperControl),
    and go back where the arm stood (``recorder``: JointStates, ``buffer``: tf)."""
    tree = cell_tree(cell)
    kin = UR5Kinematics.from_cell(cell, tree)
    tool2bottle = np.eye(4)
    tool2bottle[2, 3] = cell.bottle.height / 2
    base2table = tree.fixed_transform(cell.base_frame, 'table_top')
    grasp = base2table @ put_down @ np.linalg.inv(tool2bottle)
    q0 = recorder.latest()
    q_grasp = kin.ik_nearest(grasp, q0)
    assert q_grasp is not None
    client.send_goal(make_goal(cell.joint_names, [(4.0, q_grasp)]))
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.SUCCEEDED
    # close once tf has the tool at the grasp pose (the gripper looks it up there)
    wait_until(lambda: np.abs(bottle_in(buffer, 's_model_tool0')[:3, 3]
                              - [0, 0, cell.bottle.height / 2]).max() < 1e-4,
               what='the tool at the grasp pose on tf')
    assert control(True).success
    client.send_goal(make_goal(cell.joint_names, [(4.0, q0)]))
    assert client.wait_for_result(rospy.Duration(10))
    assert client.get_state() == GoalStatus.SUCCEEDED
