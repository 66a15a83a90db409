"""A lab's whole recording procedure without hardware (runs under test/lab_recording.test):
calibrate the mouth (pivot), the bottle (scale) and the glass on the live simulated lab, record
a person pouring with record.launch, extract the bag and compare with the lab's ground truth."""
import json
import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
import rosgraph
import rospkg
import rospy
import yaml
from std_srvs.srv import Trigger

from tams_pour.lab.mouth_tracking import load_mouth_offset
from tams_pour.motion.extraction import match_labels
from tams_pour.motion.recording import MotionSummary
from tams_pour.ros.bag_io import read_glass_calibration
from tams_pour.ros.extraction_run import ExtractorConfig, run_extraction
from tams_pour.sim.lab import load_lab

LINK = '/tmp/tams_pour_test_lab_scale'
PACKAGE = rospkg.RosPack().get_path('tams_pour')


def start(*args, name=None):
    """A tams_pour program in the background, its output kept for the failure message."""
    log = open(os.path.join(os.environ.get('ROS_HOME', '/tmp'), f'lab_{name or args[0]}.log'),
               'w')
    command = ['rosrun', 'tams_pour', *args] if not args[0].endswith('.launch') else \
        ['roslaunch', 'tams_pour', *args]
    process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    process.log_path = log.name
    return process


def finish(process, timeout):
    try:
        process.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGINT)
        process.wait(10)
    with open(process.log_path) as f:
        return process.returncode, f.read()


def stop(process):
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


def wait_for_output(process, text, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open(process.log_path) as f:
            if text in f.read():
                return
        assert process.poll() is None, open(process.log_path).read()
        time.sleep(0.1)
    raise AssertionError(f'{text!r} not printed in {timeout} s:\n{open(process.log_path).read()}')


def subscribers(topic):
    _, subs, _ = rosgraph.Master('/test').getSystemState()
    return next((nodes for name, nodes in subs if name == topic), [])


@pytest.fixture(scope='module')
def lab(tmp_path_factory):
    rospy.init_node('test_lab_recording', anonymous=True, disable_signals=True)
    return load_lab(), tmp_path_factory.mktemp('lab_recording')


@pytest.fixture(scope='module')
def calibrated(lab):
    """The procedure of docs/recording.md "Recording in your lab", steps 1-3."""
    truth, tmp = lab
    mouth_yaml, glass_yaml = str(tmp / 'mouth.yaml'), str(tmp / 'glass.yaml')
    bottles = str(tmp / 'bottles.yaml')
    shutil.copy(os.path.join(PACKAGE, 'config', 'bottles.yaml'), bottles)
    scale = start('scale_driver', f'_port:={LINK}', '_reconnect:=0.3',
                  '__name:=scale_driver_calibration', name='scale_calibration')
    try:
        # 1. the mouth on the body: pivot, then the bottle stands on the scale (2. its weight)
        mouth = start('calibrate', 'mouth', '--out', mouth_yaml, '--duration', '6')
        wait_for_output(mouth, 'starting now', 30)
        bottle = start('calibrate', 'bottle', '--bottle', 'water_075', '--bottles', bottles,
                       name='calibrate_bottle')
        player = start('simulate_lab', '--live', 'pivot', '--pty-link', LINK, '--wait', '0',
                       name='pivot')
        for process in (mouth, bottle, player):
            code, output = finish(process, 60)
            assert code == 0, output
        # 3. the glass, the mouth held in it
        publisher = start('mouth_publisher', f'_offset:={mouth_yaml}',
                          '_input:=/mocap/bottle/pose', '__name:=mouth_calibration',
                          name='mouth_calibration')
        glass = start('calibrate', 'glass', '--out', glass_yaml, '--launch',
                      str(tmp / 'glass.launch'), name='calibrate_glass')
        wait_for_output(glass, 'hold the bottle mouth', 30)
        player = start('simulate_lab', '--live', 'glass', '--pty-link', LINK, name='glass')
        for process in (glass, player):
            code, output = finish(process, 60)
            assert code == 0, output
        stop(publisher)
    finally:
        stop(scale)
    return mouth_yaml, glass_yaml, bottles


def test_the_pivot_finds_the_mouth_within_a_millimetre(lab, calibrated):
    truth, _ = lab
    offset = load_mouth_offset(calibrated[0])
    assert np.linalg.norm(offset[:3, 3] - truth.body2mouth[:3, 3]) < 1e-3
    # the mouth frame's axis (its tilt, which the extractor cuts on) to a tenth of a degree
    axis = offset[:3, 2] @ truth.body2mouth[:3, 2]
    assert np.degrees(np.arccos(min(axis, 1.0))) < 0.1


def test_the_bottle_and_the_glass_are_where_the_lab_has_them(lab, calibrated):
    truth, _ = lab
    with open(calibrated[2]) as f:
        empty = yaml.safe_load(f)['water_075']['empty_mass']
    assert abs(empty - truth.cell.bottle.empty_mass) < 1e-3           # to the gram
    world2glass = read_glass_calibration(calibrated[1])
    assert np.linalg.norm(world2glass[:3, 3] - truth.world2glass[:3, 3]) < 2e-3
    # the launch snippet publishes that file on /tf_static
    import xml.etree.ElementTree as ElementTree
    node = ElementTree.parse(os.path.join(os.path.dirname(calibrated[1]),
                                          'glass.launch')).getroot().find('node')
    assert node.get('type') == 'lab_frames'
    assert node.find('param').get('value') == os.path.abspath(calibrated[1])


def test_a_recording_is_extracted_into_the_lab_s_true_motions(lab, calibrated):
    _, tmp = lab
    mouth_yaml, glass_yaml, _ = calibrated
    root, truth_json = tmp / 'recordings', str(tmp / 'truth.json')
    record = start('record.launch', 'config:=1', 'person:=anna', f'root:={root}',
                   f'glass:={glass_yaml}', f'offset:={mouth_yaml}', f'scale_port:={LINK}',
                   name='record')
    try:
        deadline = time.monotonic() + 60
        while (len(subscribers('/bottle/pose')) < 2 or len(subscribers('/scale/weight')) < 2
               or len(subscribers('/mocap/bottle/pose')) < 1):
            assert time.monotonic() < deadline and record.poll() is None, \
                open(record.log_path).read()
            time.sleep(0.2)
        player = start('simulate_lab', '--live', 'record', '--config', '1', '--person', 'anna',
                       '--motions', '3', '--truth', truth_json, '--pty-link', LINK,
                       name='record_player')
        code, output = finish(player, 180)
        assert code == 0, output
        rospy.wait_for_service('/record/stop', 10)
        answer = rospy.ServiceProxy('/record/stop', Trigger)()
        assert answer.success, answer.message
        code, output = finish(record, 30)
    finally:
        stop(record)
    bag = root / '1' / 'anna' / '1.bag'
    assert bag.exists(), output
    # the live line was printed, with the tracking and the scale as they were
    lines = [line for line in output.splitlines() if line.startswith('[record 1/anna/1.bag')]
    assert any('pose 2' in line and 'tracking: tracked' in line and 'scale: reading' in line
               for line in lines), output[-3000:]

    with open(truth_json) as f:
        played = json.load(f)
    t0 = played['t0']
    truths = [MotionSummary.from_json(dict(m, start=m['start'] + t0, end=m['end'] + t0))
              for m in played['motions']]
    run = run_extraction(ExtractorConfig(bag_folder=str(root), out_bag=str(tmp / 'out.bag'),
                                         csv_folder='', summary_json=''), lambda line: None)
    assert not run.errors, run.errors
    extracted = [m.summary() for m in run.motions]
    agreement = match_labels(extracted, truths, time_tolerance=1.0, amount_tolerance=2.0)
    report = '\n'.join(f'{m.start - t0:7.2f}-{m.end - t0:6.2f} s {m.poured_amount:6.1f} g '
                       f'valid {m.valid}' for m in extracted)
    assert agreement.truths == 3
    assert agreement.correct == 3 and agreement.invented == 0, report


@pytest.mark.parametrize('arguments, reason', [
    (['config:=10', 'person:=anna'], 'configuration 10 is not in thesis table 5.1'),
    (['config:=1', 'person:=anna', 'number:=1'], '1.bag exists: recordings are never '
                                                 'overwritten')])
def test_record_refuses_a_configuration_outside_table_5_1_and_an_existing_bag(
        lab, calibrated, arguments, reason):
    _, tmp = lab
    root = tmp / 'recordings'
    (root / '1' / 'anna').mkdir(parents=True, exist_ok=True)
    (root / '1' / 'anna' / '1.bag').touch(exist_ok=True)
    before = sorted(p.name for p in (root / '1' / 'anna').iterdir())
    record = start('record.launch', *arguments, f'root:={root}', f'glass:={calibrated[1]}',
                   'drivers:=false', name='record_refused')
    code, output = finish(record, 60)
    assert reason in output, output[-2000:]
    assert sorted(p.name for p in (root / '1' / 'anna').iterdir()) == before
