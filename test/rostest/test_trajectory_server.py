"""Analyzer selections through the ShowTrajectory action and /smooth
(test/trajectory_server.test)."""
import json

import numpy as np
import pytest
import rospy
from extracted import extracted_lab, trajectory_server
from geometry_msgs.msg import Pose
from visualization_msgs.msg import Marker, MarkerArray

from tams_pour.msg import ShowTrajectoryGoal
from tams_pour.ros.show_client import ShowClient, is_final
from tams_pour.srv import Smooth


@pytest.fixture(scope='module')
def server(tmp_path_factory):
    bag, summary = extracted_lab(tmp_path_factory, 4, 2, '1,7')
    process = trajectory_server(bag)
    rospy.init_node('test_trajectory_server', anonymous=True, disable_signals=True)
    client = ShowClient('/showTrajectory')
    assert client.wait_for_server(60)
    markers = []
    rospy.Subscriber('/tams_pour/markers', MarkerArray, markers.append, queue_size=10)
    yield client, json.loads(summary.read_text()), markers
    process.terminate()
    process.wait(10)


def run(client, goal):
    result, states = client.show(goal, 60)
    assert result is not None, 'no result within 60 s'
    assert is_final(states[-1]), states[-1]
    rospy.sleep(0.3)                                     # the markers travel on their own topic
    return result, states


def test_select_by_ids(server):
    client, summary, markers = server
    result, states = run(client, ShowTrajectoryGoal(trajectory_ids=[2, 5, 0]))
    assert result.success
    assert [m['id'] for m in states[-1]['motions']] == [2, 5, 0]
    strips = [m for m in markers[-1].markers if m.ns == 'motions']
    assert markers[-1].markers[0].action == Marker.DELETEALL and len(strips) == 3
    assert [s.id for s in strips] == [0, 1, 2]                    # stable ids


def test_select_by_properties_matches_the_summary(server):
    client, summary, _ = server
    goal = ShowTrajectoryGoal(filter=True, configurationFilters=[7], pour_amount_min=45,
                              pour_amount_max=60, initial_amount_min=200)
    result, states = run(client, goal)
    expected = [i for i, m in enumerate(summary) if m['configuration'] == 7
                and 45 <= round(m['poured_amount']) <= 60 and round(m['initial_amount']) >= 200]
    assert result.success and expected
    assert [m['id'] for m in states[-1]['motions']] == expected
    assert states[0]['stage'] == 'selecting'


def test_pose_filters_thin_out_the_motions(server):
    client, summary, markers = server
    full, _ = run(client, ShowTrajectoryGoal(trajectory_ids=[1]))
    n_full = len(markers[-1].markers[1].points)
    run(client, ShowTrajectoryGoal(trajectory_ids=[1], min_angle=60, max_distance=0.2, skip=3))
    strip = markers[-1].markers[1]
    assert 0 < len(strip.points) < n_full / 3
    pts = np.array([[p.x, p.y, p.z] for p in strip.points])
    assert np.all(np.linalg.norm(pts, axis=1) <= 0.2 + 1e-9)


def test_unknown_id_is_refused_with_the_reason(server):
    client, _, _ = server
    result, states = run(client, ShowTrajectoryGoal(trajectory_ids=[9999]))
    assert not result.success
    assert 'unknown trajectory ids [9999]' in client.status_text()
    assert states[-1]['stage'].startswith('error: ') and '9999' in states[-1]['stage']


def test_smooth_service(server):
    rospy.wait_for_service('/smooth', 10)
    call = rospy.ServiceProxy('/smooth', Smooth)
    poses = []
    for k in range(200):
        p = Pose()
        p.position.x = 0.001 * k + 0.001 * np.sin(k * 2.3)
        p.orientation.w = 1.0
        poses.append(p)
    out = call(20, poses).outputPoses
    x = np.array([p.position.x for p in out])
    assert len(out) == 200 and np.abs(np.diff(x, 2)).max() < 0.0005
    same = call(0, poses).outputPoses
    assert [p.position.x for p in same] == [p.position.x for p in poses]
    with pytest.raises(rospy.ServiceException, match='kernels must be an integer >= 0'):
        call(-3, poses)


def test_the_glass_frame_of_the_lab_is_on_tf(server):
    # rviz's fixed frame in analysis.launch and extract.launch: published by lab_frames
    import tf2_ros

    from tams_pour.ros.conversions import transform_from_transform_msg
    from tams_pour.sim.lab import load_lab
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    lab = load_lab()
    msg = buffer.lookup_transform('world', 'glass', rospy.Time(0), rospy.Duration(10.0))
    assert np.allclose(transform_from_transform_msg(msg.transform), lab.world2glass, atol=1e-6)


def test_parameters_change_only_through_reload_and_bad_ones_are_refused(server):
    from std_srvs.srv import Trigger
    client, summary, markers = server
    reload = rospy.ServiceProxy('/trajectory_server/reload', Trigger)
    first = summary[0]

    def colour_of_first():
        run(client, ShowTrajectoryGoal(trajectory_ids=[0]))
        strip = [m for m in markers[-1].markers if m.ns == 'motions'][0]
        return np.array([strip.colors[0].r, strip.colors[0].g, strip.colors[0].b])
    before = colour_of_first()                                   # time: red at the start
    rospy.set_param('/trajectory_server/color_map', 'poured')
    assert np.allclose(colour_of_first(), before)                # not read per request
    rospy.set_param('/trajectory_server/color_map', 'nonsense')
    answer = reload()
    assert not answer.success and "'nonsense' is not one of" in answer.message
    assert np.allclose(colour_of_first(), before)                # the old value stays
    rospy.set_param('/trajectory_server/color_map', 'poured')
    assert reload().success
    if first['valid']:
        # one motion: the middle of its own 10 g wide range, half way from yellow to red
        assert np.allclose(colour_of_first(), [1.0, 0.45, 0.05])
    rospy.set_param('/trajectory_server/color_map', 'time')
    assert reload().success


def test_a_learned_database_that_cannot_be_read_is_refused_on_reload(server, tmp_path):
    """The server's ~learned is checked like every other parameter: a file that is not a
    mapping is named, the old values stay, and the server goes on answering."""
    from std_srvs.srv import Trigger
    reload = rospy.ServiceProxy('/trajectory_server/reload', Trigger)
    bad = tmp_path / 'learned.yaml'
    bad.write_text('- a list, not bottles\n')
    rospy.set_param('/trajectory_server/learned', str(bad))
    try:
        answer = reload()
        assert not answer.success and str(bad) in answer.message, answer.message
        assert 'must be a mapping' in answer.message
    finally:
        rospy.set_param('/trajectory_server/learned', '')
    assert reload().success


def test_motion_service_gives_the_samples_the_page_plots(server):
    from tams_pour.srv import GetMotion
    _, summary, _ = server
    rospy.wait_for_service('/tams_pour/motion', 10)
    call = rospy.ServiceProxy('/tams_pour/motion', GetMotion)
    raw = call(2, 0)
    assert raw.success and raw.reason == ''
    n = len(raw.time)
    assert len(raw.tilt) == len(raw.speed) == len(raw.poses) == n > 50
    assert raw.time[0] == 0.0
    assert raw.time[-1] == pytest.approx(summary[2]['end'] - summary[2]['start'], abs=0.05)
    q = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
                  for p in raw.poses])
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (q[:, 0] ** 2 + q[:, 1] ** 2), -1, 1)))
    assert np.allclose(raw.tilt, tilt, atol=0.1)                    # 0.1 deg
    x = np.array([[p.position.x, p.position.y, p.position.z] for p in raw.poses])
    t = np.array(raw.time)
    central = np.linalg.norm(x[2:] - x[:-2], axis=1) / (t[2:] - t[:-2])
    assert np.allclose(raw.speed[1:-1], central, atol=1e-9) and raw.speed[0] == 0.0
    assert 0.02 < raw.glass_radius < 0.1 and 0.05 < raw.glass_height < 0.3
    smoothed = call(2, 20)
    assert smoothed.success and len(smoothed.time) == n
    assert np.std(np.diff(smoothed.speed)) < np.std(np.diff(raw.speed))   # smoother
    for bad, reason in ((len(summary), f'no motion {len(summary)}'), (-1, 'no motion -1')):
        answer = call(bad, 0)
        assert not answer.success and reason in answer.reason
    answer = call(0, 6000)
    assert not answer.success and '~smooth_max_kernels' in answer.reason
