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
    assert state.tracked and state.rate == 24
    assert monitor.state(0.35).reason == 'no pose for 0.25 s'
    assert not monitor.pose(0.36, np.full((4, 4), np.nan))
    assert 'NaN' in monitor.state(0.36).reason
    assert monitor.pose(0.37, np.eye(4))
    assert monitor.state(0.37).tracked
