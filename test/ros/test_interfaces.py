"""Message, service and action definitions: the drivers' md5sums, thesis field names."""
import control_msgs.msg as control
import controller_manager_msgs.msg as manager
import controller_manager_msgs.srv as manager_srv
import pytest
import robotiq_3f_gripper_articulated_msgs.msg as gripper
import robotiq_ft_sensor.srv as ft_sensor
import ur_dashboard_msgs.msg as dashboard
import ur_msgs.srv as ur_srv

import tams_pour.msg as msg
import tams_pour.srv as srv


@pytest.mark.parametrize('cls, md5', [
    (control.FollowJointTrajectoryGoal, '69636787b6ecbde4d61d711979bc7ecb'),
    (control.FollowJointTrajectoryResult, '493383b18409bfb604b4e26c676401d2'),
    (control.FollowJointTrajectoryFeedback, '10817c60c2486ef6b33e97dcd87f4474'),
    (control.JointTolerance, 'f544fe9c16cf04547e135dd6063ff5be'),
])
def test_control_msgs_md5sums_match_upstream(cls, md5):
    assert cls._md5sum == md5


# the md5sums the real packages' generated code carries (ur_robot_driver's ur_dashboard_msgs,
# ros_control's controller_manager_msgs for Noetic, ros-industrial robotiq): a message that
# differs by one field or constant would be refused by the real driver's topic or service
@pytest.mark.parametrize('cls, md5', [
    (dashboard.SafetyMode, '5da08725a63d4237bad689481131a84b'),
    (dashboard.RobotMode, '73b72d58742c4889c47118411b03a3b4'),
    (manager.ControllerState, 'aeb6b261d97793ab74099a3740245272'),
    (manager_srv.ListControllers, '1341feb2e63fa791f855565d0da950d8'),
    (manager_srv.SwitchController, 'b29a7abc673b2c54c14b54e50f8d06a5'),
    (gripper.Robotiq3FGripperRobotInput, '4d0701156e580a420c48833f57bc83f3'),
    (gripper.Robotiq3FGripperRobotOutput, '31ba91390a569c669af204c3d006a806'),
    (ft_sensor.sensor_accessor, 'c8c699ce907261a9c404410e16c0ef0d'),
    (ur_srv.SetSpeedSliderFraction, '172aeb6c49379a44cf68480fa5bfad3c'),
])
def test_the_real_drivers_md5sums(cls, md5):
    assert cls._md5sum == md5


def fields(cls):
    return list(zip(cls.__slots__, cls._slot_types))


def test_pose_stamped_array_as_listing_2_6():
    assert fields(msg.PoseStampedArray) == [('header', 'std_msgs/Header'),
                                            ('data', 'geometry_msgs/PoseStamped[]')]


def test_trajectory_keeps_the_thesis_fields_first():
    assert fields(msg.Trajectory)[:8] == [
        ('stampedPoses', 'tams_pour/PoseStampedArray'), ('bottleSpout', 'bool'),
        ('high', 'bool'), ('person', 'bool'), ('slow', 'bool'), ('valid', 'bool'),
        ('initialAmount', 'int32'), ('pouredAmount', 'int32')]


@pytest.mark.parametrize('service, request_fields, response_fields', [
    (srv.GripperControl, [('close', 'bool')], [('success', 'bool')]),
    (srv.Smooth, [('kernels', 'int32'), ('inputPoses', 'geometry_msgs/Pose[]')],
     [('outputPoses', 'geometry_msgs/Pose[]')]),
    (srv.Pour, [('id', 'int32'), ('parameters', 'float64[]')], [('success', 'bool')]),
    (srv.PourHumanly, [('glassPose', 'geometry_msgs/Pose'), ('pouredAmount', 'float64'),
                       ('initialAmount', 'float64')], [('success', 'bool')]),
])
def test_services_as_listings_6_1_to_6_4(service, request_fields, response_fields):
    assert fields(service._request_class) == request_fields
    assert fields(service._response_class) == response_fields


def test_show_trajectory_action_as_listing_6_5():
    assert fields(msg.ShowTrajectoryGoal) == [
        ('trajectory_ids', 'int32[]'), ('configurationFilters', 'int32[]'), ('filter', 'bool'),
        ('pour_amount_max', 'int32'), ('initial_amount_max', 'int32'),
        ('pour_amount_min', 'int32'), ('initial_amount_min', 'int32'), ('min_angle', 'int32'),
        ('skip', 'int32'), ('max_distance', 'float64')]
    assert fields(msg.ShowTrajectoryResult) == [('success', 'bool')]
    assert fields(msg.ShowTrajectoryFeedback) == [('task_state', 'string')]
