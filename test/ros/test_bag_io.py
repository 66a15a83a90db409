"""Recordings through real bags: round trip, other formats, and broken input."""
import os

import numpy as np
import pytest
import rosbag
import yaml
from std_msgs.msg import Float32

from tams_pour.geometry.transforms import pq_from_transform
from tams_pour.ros.bag_io import BagError, read_recording, write_recording

pytestmark = pytest.mark.slow          # make test-fast leaves it out


@pytest.fixture(scope='module')
def one_bag(small_lab):
    folder, truth = small_lab
    return os.path.join(str(folder), truth[0]['bag'])


def test_round_trip(tmp_path, one_bag):
    rec = read_recording(one_bag)
    assert len(rec.pose_time) > 10000 and len(rec.weight) > 100
    out = str(tmp_path / 'copy.bag')
    write_recording(out, rec)
    again = read_recording(out)
    assert np.allclose(again.pose, rec.pose) and np.allclose(again.pose_time, rec.pose_time)
    assert np.allclose(again.weight, rec.weight)
    assert np.allclose(again.world2glass, rec.world2glass)
    with rosbag.Bag(out) as bag:
        topics = bag.get_type_and_topic_info().topics
    assert topics['/bottle/pose'].msg_type == 'geometry_msgs/PoseStamped'
    assert topics['/scale/weight'].msg_type == 'std_msgs/Float64'
    assert topics['/tf_static'].msg_type == 'tf2_msgs/TFMessage'
    assert topics['/bottle/pose'].frequency == pytest.approx(240, rel=0.05)


def rewrite(src, dst, change):
    """Copy a bag message by message through ``change(topic, msg, t)`` -> (topic, msg) or None."""
    with rosbag.Bag(src) as bag_in, rosbag.Bag(dst, 'w') as bag_out:
        for topic, msg, t in bag_in.read_messages():
            out = change(topic, msg, t)
            if out is not None:
                bag_out.write(out[0], out[1], t)


def test_float32_grams_other_topics_and_a_glass_calibration(tmp_path, one_bag):
    rec = read_recording(one_bag)
    out = str(tmp_path / 'other.bag')

    def change(topic, msg, t):
        if topic == '/scale/weight':
            return '/usb_scale/grams', Float32(msg.data * 1000)
        if topic == '/bottle/pose':
            return '/phasespace/bottle', msg
        return None                                       # no /tf_static
    rewrite(one_bag, out, change)
    p, q = pq_from_transform(rec.world2glass)
    calibration = tmp_path / 'glass.yaml'
    calibration.write_text(yaml.safe_dump({'frame_id': 'world', 'child_frame_id': 'glass',
                                           'translation': p.tolist(), 'rotation': q.tolist()}))
    with pytest.raises(BagError, match='no transform world -> glass'):
        read_recording(out, '/phasespace/bottle', '/usb_scale/grams', 'g')
    other = read_recording(out, '/phasespace/bottle', '/usb_scale/grams', 'g', str(calibration))
    assert np.allclose(other.weight, rec.weight, atol=1e-6)
    assert np.allclose(other.world2glass, rec.world2glass)


def test_missing_topic_is_named(one_bag):
    with pytest.raises(BagError, match=r'no messages on /scale/weigth \(topics: /bottle/pose'):
        read_recording(one_bag, weight_topic='/scale/weigth')


def test_truncated_bag(tmp_path, one_bag):
    cut = tmp_path / 'cut.bag'
    data = open(one_bag, 'rb').read()
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match='cut.bag: the bag is not indexed'):
        read_recording(str(cut))


def test_not_a_bag_and_no_file(tmp_path):
    junk = tmp_path / 'junk.bag'
    junk.write_text('hello')
    with pytest.raises(BagError, match='junk.bag: not a readable bag'):
        read_recording(str(junk))
    with pytest.raises(BagError, match='no such file'):
        read_recording(str(tmp_path / 'nothing.bag'))


def test_nan_poses_are_refused_or_dropped(tmp_path, one_bag):
    out = str(tmp_path / 'nan.bag')
    count = {'n': 0}

    def change(topic, msg, t):
        if topic == '/bottle/pose':
            count['n'] += 1
            if count['n'] % 1000 == 0:
                msg.pose.position.x = float('nan')
        return topic, msg
    rewrite(one_bag, out, change)
    with pytest.raises(BagError, match=r'poses on /bottle/pose contain NaN \(first at t ='):
        read_recording(out)
    rec = read_recording(out, allow_nan=True)
    assert np.all(np.isfinite(rec.pose))


def test_rosbags_reads_what_we_write(tmp_path, one_bag):
    from pathlib import Path

    from rosbags.highlevel import AnyReader
    with AnyReader([Path(one_bag)]) as reader:
        connections = [c for c in reader.connections if c.topic == '/scale/weight']
        values = [reader.deserialize(raw, c.msgtype).data
                  for c, _, raw in reader.messages(connections=connections)]
    assert len(values) == len(read_recording(one_bag).weight)


# listing 2.7 of the thesis, field for field
THESIS_TRAJECTORY = """tams_pour/PoseStampedArray stampedPoses
bool bottleSpout
bool high
bool person
bool slow
bool valid
int32 initialAmount
int32 pouredAmount
"""


def test_a_bag_of_motions_in_the_thesis_format_is_read(tmp_path):
    import genpy.dynamic
    import rospy
    from geometry_msgs.msg import PoseStamped

    from tams_pour.msg import PoseStampedArray, Trajectory
    from tams_pour.ros.motion_msgs import load_motions
    full = THESIS_TRAJECTORY + '\n' + '=' * 80 + '\nMSG: tams_pour/PoseStampedArray\n' + \
        PoseStampedArray._full_text
    ThesisTrajectory = genpy.dynamic.generate_dynamic('tams_pour/Trajectory', full)[
        'tams_pour/Trajectory']
    assert ThesisTrajectory._md5sum != Trajectory._md5sum        # not our definition
    path = str(tmp_path / 'thesis.bag')
    with rosbag.Bag(path, 'w') as bag:
        for k, (spout, high, slow, valid) in enumerate([(False, True, False, True),
                                                         (True, True, False, True),
                                                         (False, False, False, False)]):
            poses = PoseStampedArray()
            poses.header.frame_id = 'glass'
            for i in range(50):
                p = PoseStamped()
                p.header.stamp = rospy.Time(100 + k * 10 + i * 0.01)
                p.pose.position.x = 0.001 * i
                p.pose.orientation.w = 1.0
                poses.data.append(p)
            msg = ThesisTrajectory(stampedPoses=poses, bottleSpout=spout, high=high, person=True,
                                   slow=slow, valid=valid, initialAmount=600 - 80 * k,
                                   pouredAmount=80)
            bag.write('/trajectories', msg, rospy.Time(100 + k * 10))
    motions = load_motions(path)
    assert [m.meta.id for m in motions] == [0, 1, 2]
    assert [m.meta.configuration for m in motions] == [6, 9, 0]      # from the flags
    assert [m.meta.valid for m in motions] == [True, True, False]
    assert motions[1].meta.initial_mass == pytest.approx(0.520)
    assert motions[2].meta.failure == 'unknown'
    assert motions[0].time[0] == 0.0 and motions[0].time[-1] == pytest.approx(0.49)
    assert motions[0].meta.start_time == pytest.approx(100.0)
    assert np.allclose(motions[0].position[:, 0], 0.001 * np.arange(50))
