"""The mouth offset file and the tracking monitor: a loss is reported, with its reason."""
import numpy as np
import pytest

from tams_pour.errors import ConfigError
from tams_pour.geometry.transforms import rotation_about_axis, transform_from
from tams_pour.lab.mouth_tracking import TrackingMonitor, load_mouth_offset, save_mouth_offset


def test_the_offset_file_round_trips(tmp_path):
    offset = transform_from(rotation_about_axis([0.3, 0.1, 1.0], 0.7), [0.01, -0.02, 0.14])
    path = str(tmp_path / 'mouth.yaml')
    save_mouth_offset(path, offset, 'bottle_body', 'pivot: 2000 poses')
    assert np.abs(load_mouth_offset(path) - offset).max() < 1e-5
    assert open(path).read().startswith('# pivot: 2000 poses')


def test_a_broken_offset_file_names_itself_and_the_reason(tmp_path):
    path = tmp_path / 'mouth.yaml'
    path.write_text('translation: [0, 0]\nrotation: [0, 0, 0, 1]\n')
    with pytest.raises(ConfigError, match='mouth.yaml: not a mouth offset'):
        load_mouth_offset(str(path))
    with pytest.raises(ConfigError, match='missing.yaml'):
        load_mouth_offset(str(tmp_path / 'missing.yaml'))


def test_silence_and_nan_are_losses_and_a_good_pose_ends_them():
    monitor = TrackingMonitor(timeout=0.1)
    assert monitor.state(0.0).reason == 'no pose yet'
    for k in range(24):
        assert monitor.pose(k / 240, np.eye(4))
    state = monitor.state(0.1)
    assert state.tracked and state.rate == pytest.approx(240)
    assert monitor.state(0.35).reason == 'no pose for 0.25 s'
    assert not monitor.pose(0.36, np.full((4, 4), np.nan))
    assert 'NaN' in monitor.state(0.36).reason
    assert monitor.pose(0.37, np.eye(4))
    assert monitor.state(0.37).tracked


def test_the_rate_comes_from_the_stamps_not_the_arrivals():
    # a 240 Hz body whose poses arrive in bunches after a backlog: 0.5 s of them at once
    monitor = TrackingMonitor(timeout=0.1)
    for k in range(240):
        monitor.pose(1.0 + (k // 120) * 0.5, np.eye(4), stamp=0.5 + k / 240)
    assert monitor.state(1.5).rate == pytest.approx(240)


def test_a_gap_is_lost_at_its_deadline_and_reported_with_its_length_when_it_ends():
    monitor = TrackingMonitor(timeout=0.1)
    for k in range(48):
        monitor.pose(k / 240 + 0.004, np.eye(4), stamp=k / 240)
    last = 47 / 240
    assert monitor.deadline() == pytest.approx(last + 0.004 + 0.1)
    assert monitor.state(monitor.deadline() - 1e-3).tracked
    assert not monitor.state(monitor.deadline() + 1e-3).tracked
    # the body is seen again 0.3 s (by the stamps) after it was lost
    monitor.pose(last + 0.3 + 0.02, np.eye(4), stamp=last + 0.3)
    state = monitor.state(last + 0.32)
    assert state.tracked and state.gap == pytest.approx(0.3)
    assert state.line().endswith('(back after a gap of 0.30 s)')
    # a jitter under the timeout is no gap, and the report fades after a second
    monitor.pose(last + 0.38, np.eye(4), stamp=last + 0.36)
    assert monitor.state(last + 0.38).gap == pytest.approx(0.3)
    for k in range(1, 300):
        monitor.pose(last + 0.38 + k / 240, np.eye(4), stamp=last + 0.36 + k / 240)
    assert np.isnan(monitor.state(last + 0.38 + 299 / 240).gap)
