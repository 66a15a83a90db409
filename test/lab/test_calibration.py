"""Calibrating the recording lab: the pivot, the upright stand, the glass, still windows."""
import math

import numpy as np
import pytest

from tams_pour.errors import RequestRefused
from tams_pour.geometry.transforms import invert_transform, rotation_about_axis, transform_from
from tams_pour.lab.calibration import (
    glass_from_mouth,
    mean_pose,
    pivot_calibration,
    still_window,
    transform_yaml,
    upright_rotation,
)
from tams_pour.sim.lab import load_lab
from tams_pour.sim.live_lab import glass_session, pivot_session


@pytest.fixture(scope='module')
def lab():
    return load_lab()


def test_the_pivot_recovers_the_mouth_on_the_body_within_a_millimetre(lab):
    session = pivot_session(lab, seed=4)
    turning = session.pose_time < 8.0
    result = pivot_calibration(session.world2body[turning])
    truth = lab.body2mouth[:3, 3]
    assert np.linalg.norm(result.offset - truth) < 1e-3
    # the residual is the hand's tremor and the mocap's noise: a fraction of a millimetre
    assert 1e-4 < result.rms < 8e-4
    assert math.degrees(result.turn) > 30


def test_the_upright_stand_gives_the_mouth_its_level_frame(lab):
    session = pivot_session(lab, seed=4)
    body = mean_pose(session.world2body[session.pose_time > 8.5])
    offset = transform_from(upright_rotation(body), lab.body2mouth[:3, 3])
    mouth = body @ offset
    assert mouth[:3, 2] == pytest.approx([0, 0, 1], abs=1e-4)          # the axis is up
    # and the offset maps every recorded body pose to the true mouth's axis
    true_mouths = session.world2body @ lab.body2mouth
    ours = session.world2body @ offset
    angle = np.degrees(np.arccos(np.clip(np.einsum('ni,ni->n', true_mouths[:, :3, 2],
                                                   ours[:, :3, 2]), -1, 1)))
    assert angle.max() < 0.1


def test_a_pivot_without_turning_or_with_nan_is_refused():
    still = np.repeat(np.eye(4)[None], 50, axis=0)
    tilted = still.copy()
    tilted[:, :3, :3] = rotation_about_axis([1, 0, 0], np.radians(np.linspace(0, 8, 50)))
    # 8 deg end to end is 4 deg either side of the mean axis
    with pytest.raises(RequestRefused, match='turned by 4.0 deg'):
        pivot_calibration(tilted)
    broken = still.copy()
    broken[3, 0, 3] = np.nan
    with pytest.raises(RequestRefused, match='NaN'):
        pivot_calibration(broken)
    with pytest.raises(RequestRefused, match='10 poses'):
        pivot_calibration(still[:5])


def test_the_glass_is_where_the_mouth_was_held_still(lab):
    session = glass_session(lab, seed=2)
    mouths = session.world2body @ lab.body2mouth
    window = still_window(session.pose_time, mouths[:, :3, 3], 1.0, 0.001)
    assert window is not None
    held = mouths[window]
    glass = glass_from_mouth(mean_pose(held))
    assert np.linalg.norm(glass[:3, 3] - lab.world2glass[:3, 3]) < 5e-4
    assert glass[:3, 2] == pytest.approx([0, 0, 1])
    # the window is one of the hold, not of the approach
    assert 1.5 <= session.pose_time[window][0] and session.pose_time[window][-1] <= 4.6


def test_a_moving_mouth_has_no_still_window():
    t = np.arange(0, 3, 0.01)
    positions = np.column_stack([0.002 * t, np.zeros_like(t), np.zeros_like(t)])   # 2 mm/s
    assert still_window(t, positions, 1.0, 0.0005) is None
    assert still_window(t, positions, 1.0, 0.0015) is not None


def test_the_calibration_yaml_is_what_the_extractor_reads(tmp_path):
    import yaml

    from tams_pour.geometry.transforms import transform_from_pq
    T = transform_from(rotation_about_axis([0, 0, 1], 0.3), [0.9, 0.5, 0.8])
    data = yaml.safe_load(transform_yaml('world', 'glass', T, 'a comment'))
    assert data['frame_id'] == 'world' and data['child_frame_id'] == 'glass'
    back = transform_from_pq(data['translation'], data['rotation'])
    assert np.abs(back - T).max() < 1e-5
    assert np.abs(invert_transform(back) @ T - np.eye(4)).max() < 1e-5
