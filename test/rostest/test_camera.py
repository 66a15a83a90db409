"""The camera located by the table's AprilTag on tf (runs under test/camera.test)."""
import json
import threading

import numpy as np
import pytest
import rospy
import tf2_ros
from std_msgs.msg import String
from std_srvs.srv import SetBool

from tams_pour.cell.config import load_cell
from tams_pour.ros.conversions import transform_from_transform_msg


@pytest.fixture(scope='module')
def world():
    rospy.init_node('test_camera', anonymous=True, disable_signals=True)
    cell = load_cell()
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    statuses, lock = [], threading.Lock()

    def on_status(msg):
        with lock:
            statuses.append((rospy.get_time(), json.loads(msg.data)))
    rospy.Subscriber('/apriltag_localizer/status', String, on_status)
    occlude = rospy.ServiceProxy('/sim_cell/occlude_camera', SetBool)
    occlude.wait_for_service(30)
    rospy.sleep(3.0)
    return cell, buffer, statuses, occlude


def lookup(buffer, parent, child):
    msg = buffer.lookup_transform(parent, child, rospy.Time(0), rospy.Duration(5.0))
    return transform_from_transform_msg(msg.transform), msg.header.stamp.to_sec()


def test_the_localised_camera_is_within_5_mm_and_half_a_degree_of_the_true_one(world):
    cell, buffer, statuses, _ = world
    truth, _ = lookup(buffer, cell.world_frame, cell.camera.optical_frame)
    found, stamp = lookup(buffer, cell.world_frame, 'camera_localized')
    assert rospy.get_time() - stamp < 1.5                     # fresh (images at 1 Hz)
    assert np.linalg.norm(found[:3, 3] - truth[:3, 3]) < 0.005
    cos = (np.trace(found[:3, :3].T @ truth[:3, :3]) - 1) / 2
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 0.5
    assert statuses and statuses[-1][1]['status'] == 'located'


def test_without_the_tag_in_view_the_status_says_so_and_no_pose_is_fresh(world):
    cell, buffer, statuses, occlude = world
    assert occlude(True).success
    try:
        rospy.sleep(3.5)
        t = rospy.get_time()
        _, stamp = lookup(buffer, cell.world_frame, 'camera_localized')
        assert t - stamp > 2.0                                 # the last pose, not renewed
        recent = [s for when, s in statuses if when > t - 2.0]
        assert recent and all(s['status'] == 'tag not in view' for s in recent)
        assert 'not in view' in recent[-1]['reason']
        assert recent[-1]['last_located_age_s'] > 1.0
    finally:
        occlude(False)
    rospy.sleep(2.5)
    _, stamp = lookup(buffer, cell.world_frame, 'camera_localized')
    assert rospy.get_time() - stamp < 1.5                     # located again
