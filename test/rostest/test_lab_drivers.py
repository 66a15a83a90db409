"""The lab's drivers (runs under test/lab_drivers.test): the scale driver reads a pseudo-
terminal that plays a real scale's bytes, garbage, lines cut across writes and an unplug;
the mouth publisher moves the rigid body to the mouth and reports a lost body."""
import time

import numpy as np
import pytest
import rospy
from geometry_msgs.msg import PoseStamped
from recorder import Messages
from std_msgs.msg import Bool, Float64, String

from tams_pour.geometry.transforms import pq_from_transform, rotation_about_axis, transform_from
from tams_pour.lab.mouth_tracking import load_mouth_offset
from tams_pour.lab.scale_protocol import format_line
from tams_pour.sim.pty_scale import PtyScale

LINK = '/tmp/tams_pour_test_scale'


@pytest.fixture(scope='module')
def scale():
    rospy.init_node('test_lab_drivers', anonymous=True, disable_signals=True)
    device = PtyScale(LINK)
    topics = (Messages('/scale/weight', Float64), Messages('/scale/stable', Bool),
              Messages('/scale/status', String))
    yield device, topics
    device.close()


def _send_until(device, line, topic, value, timeout=10.0):
    """Send ``line`` at 10 Hz until ``value`` (kg) is published."""
    deadline = rospy.get_time() + timeout
    while rospy.get_time() < deadline:
        device.send(line)
        if topic.wait(lambda m: abs(m.data - value) < 5e-5, 0.1):
            return True
    return False


def test_the_driver_publishes_kilograms_and_the_scales_stability_flag(scale):
    device, (weight, stable, status) = scale
    assert _send_until(device, format_line('and', 0.6523, True), weight, 0.6523), \
        'no reading published: is the driver reading the pty?'
    start = rospy.get_time()
    device.send(b'US,+00650')                 # a line cut across two writes
    time.sleep(0.05)
    device.send(b'.1  g\r\n')
    got = weight.wait(lambda m: abs(m.data - 0.6501) < 5e-5, 3.0, start)
    assert got, 'the cut line was not read whole'
    assert stable.wait(lambda m: m.data is False, 3.0, start)
    assert status.wait(lambda m: m.data.startswith('reading'), 3.0)


def test_garbage_and_an_overload_are_refused_and_never_published(scale):
    device, (weight, _, status) = scale
    start = rospy.get_time()
    device.send(b'\xff\xfe\x00garbage\r\nOL,+9999.9  g\r\n')
    device.send(format_line('and', 0.3001, True))
    assert weight.wait(lambda m: abs(m.data - 0.3001) < 5e-5, 3.0, start)
    values = [m.data for m in weight.since(start)]
    assert all(abs(v - 0.3001) < 5e-5 for v in values), values      # nothing else came out
    assert status.wait(lambda m: 'lines refused' in m.data, 3.0, start)


def test_an_unplugged_scale_is_reported_and_its_return_is_read(scale):
    device, (weight, _, status) = scale
    start = rospy.get_time()
    device.unplug()
    lost = status.wait(lambda m: m.data.startswith('DISCONNECTED'), 5.0, start)
    assert lost, [m.data for m in status.since(start)]
    time.sleep(1.0)                                 # it stays away a while
    device.plug()
    assert _send_until(device, format_line('and', 0.4242, True), weight, 0.4242), \
        'no reading after the scale came back'
    assert status.wait(lambda m: m.data.startswith('reading'), 3.0, start)


@pytest.fixture(scope='module')
def mocap():
    rospy.init_node('test_lab_drivers', anonymous=True, disable_signals=True)
    import rospkg
    path = rospkg.RosPack().get_path('tams_pour') + '/config/mouth_offset.yaml'
    body = rospy.Publisher('/test_mocap/body/pose', PoseStamped, queue_size=50)
    mouth, tracking = Messages('/bottle/pose', PoseStamped), Messages('/bottle/tracking', String)
    deadline = rospy.get_time() + 10
    while body.get_num_connections() == 0 and rospy.get_time() < deadline:
        time.sleep(0.05)
    return body, mouth, tracking, load_mouth_offset(path)


def _pose_msg(T, frame='world', stamp=None):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp = stamp or rospy.Time.now()
    p, q = pq_from_transform(T)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = q
    return msg


def test_the_mouth_is_the_body_moved_by_the_offset_with_the_bodys_stamp(mocap):
    body, mouth, tracking, offset = mocap
    start = rospy.get_time()
    world2body = transform_from(rotation_about_axis([0.2, 1, 0], 0.8), [0.9, 0.4, 1.1])
    stamp = rospy.Time.from_sec(1234.5)
    for _ in range(20):
        body.publish(_pose_msg(world2body, stamp=stamp))
        time.sleep(0.01)
    got = mouth.wait(lambda m: m.header.stamp == stamp, 3.0, start)
    assert got
    p = got[-1].pose.position
    expected = (world2body @ offset)[:3, 3]
    assert np.abs(np.array([p.x, p.y, p.z]) - expected).max() < 1e-6
    assert got[-1].header.frame_id == 'world'
    assert tracking.wait(lambda m: m.data.startswith('tracked'), 3.0, start)


def test_a_lost_body_is_reported_never_bridged(mocap):
    body, mouth, tracking, _ = mocap
    start = rospy.get_time()
    nan = np.eye(4)
    nan[:3, 3] = np.nan
    for _ in range(10):
        body.publish(_pose_msg(nan))
        time.sleep(0.01)
    assert tracking.wait(lambda m: 'NaN' in m.data, 3.0, start)
    time.sleep(0.3)
    assert not mouth.since(start), 'a pose was published for a NaN body'
    # seen again, then silence: the status says for how long
    start = rospy.get_time()
    body.publish(_pose_msg(np.eye(4)))
    assert tracking.wait(lambda m: m.data.startswith('tracked'), 3.0, start)
    assert tracking.wait(lambda m: m.data.startswith('LOST: no pose for'), 3.0, start)
    # a body in another frame is not published as if it were in the world
    start = rospy.get_time()
    for _ in range(10):
        body.publish(_pose_msg(np.eye(4), frame='camera'))
        time.sleep(0.01)
    time.sleep(0.3)
    assert not mouth.since(start)


def test_every_gap_past_the_timeout_is_reported_with_its_length(mocap):
    # a vrpn-style 240 Hz stream with gaps of 0.15-0.6 s (the node's timeout is 0.1 s): each
    # is reported lost while it lasts and, when the body is back, with its length by the stamps
    body, _, tracking, _ = mocap
    sent = []

    def stream(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            stamp = rospy.Time.now()
            body.publish(_pose_msg(np.eye(4), stamp=stamp))
            sent.append(stamp.to_sec())
            time.sleep(1 / 240)

    stream(0.5)
    gaps = []
    for pause in (0.15, 0.3, 0.45, 0.6):
        before = len(sent)
        time.sleep(pause)
        stream(0.4)
        gaps.append((sent[before - 1], sent[before]))
    assert tracking.wait(lambda m: 'back after a gap of' in m.data, 3.0, gaps[-1][1])
    ends = [last for last, _ in gaps[1:]] + [float('inf')]
    for (last, first), end in zip(gaps, ends):
        during = [m.data for m in tracking.arrived(last, end)]
        lost = [k for k, line in enumerate(during) if line.startswith('LOST: no pose for')]
        assert lost, (last, during)
        # after the loss (the gap before's report may arrive late, into this window)
        said = [line for line in during[lost[0]:] if 'back after a gap of' in line]
        assert said, (first - last, during)
        reported = float(said[0].split('gap of ')[1].split(' s')[0])
        assert abs(reported - (first - last)) < 0.006, (reported, first - last)


def test_a_polled_scale_is_asked_at_its_rate_and_its_answers_read(scale):
    device = PtyScale('/tmp/tams_pour_test_scale_polled')
    weight = Messages('/polled_scale/weight', Float64)
    stable = Messages('/polled_scale/stable', Bool)
    try:
        asked, deadline = b'', rospy.get_time() + 10
        while asked.count(b'SI\r\n') < 5 and rospy.get_time() < deadline:
            asked += device.read_commands()
            time.sleep(0.05)
        assert asked.count(b'SI\r\n') >= 5, asked        # MT-SICS: "send the weight now"
        start = rospy.get_time()
        device.send(format_line('sics', 0.1234, False))
        assert weight.wait(lambda m: abs(m.data - 0.1234) < 5e-5, 3.0, start)
        assert stable.wait(lambda m: m.data is False, 3.0, start)      # "S D": dynamic
    finally:
        device.close()


def test_the_body_can_come_from_tf(mocap):
    import tf2_ros
    from geometry_msgs.msg import TransformStamped
    _, _, _, offset = mocap
    mouth = Messages('/bottle_tf/pose', PoseStamped)
    broadcaster = tf2_ros.TransformBroadcaster()
    world2body = transform_from(rotation_about_axis([1, 0, 0.3], 0.5), [0.7, 0.2, 1.0])
    p, q = pq_from_transform(world2body)
    start = rospy.get_time()
    deadline = start + 10
    while not mouth.since(start) and rospy.get_time() < deadline:
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = rospy.Time.now(), 'world', \
            'test_body'
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = p
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = q
        broadcaster.sendTransform(t)
        time.sleep(0.02)
    got = mouth.since(start)
    assert got, 'nothing on /bottle_tf/pose'
    position = got[-1].pose.position
    assert np.abs(np.array([position.x, position.y, position.z])
                  - (world2body @ offset)[:3, 3]).max() < 1e-6
