"""genpy <-> rosbridge JSON for every field type, the glob whitelists and the bridge settings."""
import base64
import json
import math

import genpy
import pytest
from actionlib_msgs.msg import GoalStatusArray
from geometry_msgs.msg import Pose, PoseStamped
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Header, Int8, UInt64
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker

from tams_pour.bridge.config import BridgeConfig, Whitelist, parse_globs
from tams_pour.bridge.conversion import ConversionError, json_to_message, message_to_json
from tams_pour.bridge.session import RequestError, message_class
from tams_pour.msg import ShowTrajectoryActionGoal
from tams_pour.srv import SmoothRequest


def to_message(data, cls):
    return json_to_message(data, cls, message_class)


def roundtrip(message):
    """Through JSON text, as on the wire."""
    text = json.dumps(message_to_json(message), allow_nan=False)
    return to_message(json.loads(text), type(message))


def test_nested_messages_arrays_and_times_round_trip():
    point = JointTrajectoryPoint(positions=[0.1, -2.5, 3.0], velocities=[1e-9, 0, 0],
                                 time_from_start=genpy.Duration(2, 500))
    traj = JointTrajectory(header=Header(seq=7, stamp=genpy.Time(1700000000, 999999999),
                                         frame_id='ur5_base_link'),
                           joint_names=['a', 'b', 'c'], points=[point, point])
    data = message_to_json(traj)
    assert data['header']['stamp'] == {'secs': 1700000000, 'nsecs': 999999999}
    assert data['points'][1]['time_from_start'] == {'secs': 2, 'nsecs': 500}
    assert roundtrip(traj) == traj


def test_uint8_arrays_travel_as_base64_both_ways_and_as_integer_lists_in():
    image = Image(height=1, width=3, encoding='mono8', step=3, data=bytes([0, 127, 255]))
    data = message_to_json(image)
    assert data['data'] == base64.b64encode(bytes([0, 127, 255])).decode()
    assert roundtrip(image).data == bytes([0, 127, 255])
    assert to_message({'data': [1, 2, 3]}, Image).data == bytes([1, 2, 3])
    with pytest.raises(ConversionError, match=r'data\[1\]: 256 is out of range for uint8'):
        to_message({'data': [1, 256]}, Image)
    with pytest.raises(ConversionError, match='data: expected base64'):
        to_message({'data': '***'}, Image)


def test_fixed_length_arrays_are_checked():
    marker = to_message({'pose': {'orientation': {'w': 1}}}, Marker)
    assert marker.pose.orientation.w == 1.0
    from geometry_msgs.msg import PoseWithCovariance
    with pytest.raises(ConversionError, match='covariance: expected 36 elements'):
        to_message({'covariance': [0.0] * 35}, PoseWithCovariance)


def test_missing_fields_keep_their_defaults_and_constants_are_not_fields():
    goal = to_message({'goal': {'trajectory_ids': [2, 5], 'max_distance': 0.5}},
                      ShowTrajectoryActionGoal)
    assert list(goal.goal.trajectory_ids) == [2, 5] and goal.goal.max_distance == 0.5
    assert goal.goal.filter is False and goal.goal_id.id == '' and goal.header.stamp.secs == 0
    status = message_to_json(GoalStatusArray())
    assert set(status) == {'header', 'status_list'}             # no PENDING, ACTIVE, ...
    with pytest.raises(ConversionError, match="has no field 'PENDING'"):
        to_message({'status_list': [{'PENDING': 0}]}, GoalStatusArray)


def test_non_finite_floats_go_out_as_null_and_come_back_as_nan():
    pose = Pose()
    pose.position.x = math.nan
    pose.position.y = math.inf
    data = message_to_json(pose)
    assert data['position']['x'] is None and data['position']['y'] is None
    json.dumps(data, allow_nan=False)                           # valid JSON for a browser
    assert math.isnan(to_message({'position': {'x': None}}, Pose).position.x)


@pytest.mark.parametrize('data, reason', [
    ({'pose': {'position': {'x': 'a'}}}, 'pose.position.x: expected a number (float64), got "a"'),
    ({'pose': {'position': {'x': True}}}, 'pose.position.x: expected a number'),
    ({'pose': {'position': [1, 2, 3]}},
     'pose.position: expected an object for geometry_msgs/Point'),
    ({'header': {'frame_id': 3}}, 'header.frame_id: expected a string, got 3'),
    ({'header': {'stamp': {'secs': 'x'}}}, 'header.stamp: expected {"secs": int, "nsecs": int}'),
    ({'header': {'stamp': {'secs': -1, 'nsecs': 0}}}, 'header.stamp: '),
    ({'pose': {'speed': 1}}, "pose.speed: geometry_msgs/Pose has no field 'speed'"),
    ({'header': {'seq': -1}}, 'header.seq: -1 is out of range for uint32'),
    ({'header': {'seq': 1.5}}, 'header.seq: expected an integer (uint32), got 1.5'),
    ('text', 'message: expected an object for geometry_msgs/PoseStamped'),
])
def test_wrong_types_are_refused_with_the_field_path(data, reason):
    with pytest.raises(ConversionError) as err:
        to_message(data, PoseStamped)
    assert reason in str(err.value)


def test_integer_ranges_and_booleans():
    assert to_message({'data': -128}, Int8).data == -128
    with pytest.raises(ConversionError, match='128 is out of range for int8'):
        to_message({'data': 128}, Int8)
    assert to_message({'data': 2 ** 64 - 1}, UInt64).data == 2 ** 64 - 1
    with pytest.raises(ConversionError, match='expected true or false'):
        to_message({'filter': 1}, type(ShowTrajectoryActionGoal().goal))


def test_service_requests_with_pose_lists():
    request = to_message({'kernels': 3, 'inputPoses': [{'position': {'x': 0.1}}] * 4},
                         SmoothRequest)
    assert request.kernels == 3 and len(request.inputPoses) == 4
    assert request.inputPoses[3].position.x == 0.1
    names = JointState(name=['a'], position=[1.0])
    assert roundtrip(names) == names


def test_message_class_accepts_ros1_and_ros2_spellings_and_names_unknown_types():
    assert message_class('geometry_msgs/Pose') is Pose
    assert message_class('geometry_msgs/msg/Pose') is Pose
    with pytest.raises(RequestError, match="unknown message type 'nope_msgs/Nothing'"):
        message_class('nope_msgs/Nothing')
    with pytest.raises(RequestError, match='expected a message type'):
        message_class(None)


def test_globs_in_rosbridge_syntax():
    assert parse_globs('[/joint_states, /tams_pour/*]', 'g') == ('/joint_states', '/tams_pour/*')
    assert parse_globs("['/a', \"/b\"]", 'g') == ('/a', '/b')
    assert parse_globs(['/a', '/b/*'], 'g') == ('/a', '/b/*')
    assert parse_globs('', 'g') == () and parse_globs('[]', 'g') == ()
    with pytest.raises(ValueError, match='unbalanced'):
        parse_globs('[/a', 'g')
    allowed = Whitelist(parse_globs('[/joint_states, /tams_pour/*]', 'g'))
    assert allowed.allows('/joint_states') and allowed.allows('/tams_pour/pour_result')
    assert allowed.allows('/tams_pour/a/b')                      # * crosses / as in fnmatch
    assert not allowed.allows('/joint_states_raw') and not allowed.allows('/rosout')
    assert Whitelist(()).allows('/anything')                     # empty: as rosbridge_suite


def test_default_whitelists_cover_the_package_interfaces_and_not_force_open():
    config = BridgeConfig()
    assert config.address == '127.0.0.1' and config.port == 9090
    for service in ('/pour', '/pourHumanly', '/smooth', '/gripperControl', '/rosapi/get_param'):
        assert config.services.allows(service)
    assert not config.services.allows('/gripperControl/force_open')
    assert not config.services.allows('/rosout/get_loggers')
    for topic in ('/showTrajectory/goal', '/tams_pour/pour_result', '/joint_states'):
        assert config.topics.allows(topic)
    arm = '/scaled_pos_joint_traj_controller/follow_joint_trajectory'
    assert not config.topics.allows(arm + '/goal')
    with pytest.raises(ValueError, match='~port'):
        BridgeConfig(port=0)
    with pytest.raises(ValueError, match='~max_rate'):
        BridgeConfig(max_rate=0)
