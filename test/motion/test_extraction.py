"""The extractor core (thesis 6.1) on hand-made recordings."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import quaternion_from_rpy, transform_from_xyz_rpy
from tams_pour.motion.extraction import (
    ExtractionParams,
    classify,
    extract_recording,
    repeat_crossings,
    stable_weights,
    statistics,
)
from tams_pour.motion.recording import Failure, Recording

P = ExtractionParams()


def weights(*levels):
    """10 Hz readings: each (kg, seconds) level held for its time."""
    w = np.concatenate([np.full(int(round(s * 10)), kg) for kg, s in levels])
    return np.arange(len(w)) / 10.0, w


def test_stable_zero_between_two_stable_weights_is_a_motion_fig_6_1():
    _, w = weights((0.80, 3), (0.0, 4), (0.72, 3))
    st = stable_weights(w, P)
    assert [round(s.value_end, 3) for s in st] == [0.8, 0.0, 0.72]


def test_a_single_unchanged_comparison_is_not_stable():
    w = np.array([0.8, 0.8, 0.8, 0.3, 0.3, 0.0, 0.0, 0.0, 0.7, 0.7, 0.7])
    st = stable_weights(w, ExtractionParams(min_weight_repetition=2))
    assert [round(s.value_start, 2) for s in st] == [0.8, 0.0, 0.7]   # the 0.3 pair is not


def test_repeat_check_counts_crossings_but_not_jitter():
    y = np.concatenate([np.linspace(0.3, 0.05, 50), np.linspace(0.05, 0.3, 50)])
    pts = np.column_stack([np.zeros(100), y, np.zeros(100)])
    assert repeat_crossings(y, pts, 0.18, 0.005) == 2
    # jitter of 1 mm around the line while standing there is not counted
    jitter = 0.18 + 0.001 * np.sin(np.arange(200))
    pts2 = np.column_stack([np.zeros(200), jitter, np.zeros(200)])
    assert repeat_crossings(jitter, pts2, 0.18, 0.005) == 0
    # forth, back, forth: three crossings
    yy = np.concatenate([y, np.linspace(0.3, 0.05, 50)])
    pp = np.column_stack([np.zeros(150), yy, np.zeros(150)])
    assert repeat_crossings(yy, pp, 0.18, 0.005) == 3


def test_failure_priority_order_of_7_1_1():
    low, high = np.radians(10), np.radians(90)                 # tilts in rad, as the core's
    assert classify(0.25, low, -0.01, 5, P) == Failure.OUT_OF_RANGE
    assert classify(0.10, low, -0.01, 5, P) == Failure.NOT_TILTED
    assert classify(0.10, high, -0.01, 5, P) == Failure.NEGATIVE_AMOUNT
    assert classify(0.10, high, 0.05, 5, P) == Failure.REPEATED
    assert classify(0.10, high, 0.05, 2, P) is None


def synthetic_recording(tilt_deg=100.0, x_out=0.0, scale_after=0.680):
    """Bottle (126 g + 0.6 kg) on the scale, lifted for 4 s, tilted, put back."""
    world2glass = transform_from_xyz_rpy([1.0, 0.5, 0.8], [0, 0, 0.4])
    t = np.arange(0, 12, 1 / 240)
    lifted = (t > 3.0) & (t < 7.0)
    s = np.clip((t - 3.0) / 4.0, 0, 1)
    glass_pos = np.column_stack([np.where(lifted, 0.03 + x_out * np.sin(np.pi * s), 0.0),
                                 np.where(lifted, 0.30 - 0.26 * np.sin(np.pi * s), 0.30),
                                 np.full_like(t, 0.2)])
    tilt = np.radians(tilt_deg) * np.sin(np.pi * s) * lifted
    glass_q = quaternion_from_rpy(np.column_stack([tilt, np.zeros_like(t), np.zeros_like(t)]))
    R = world2glass[:3, :3]
    from tams_pour.geometry.transforms import matrix_from_quaternion, quaternion_from_matrix
    pose = np.hstack([glass_pos @ R.T + world2glass[:3, 3],
                      quaternion_from_matrix(R @ matrix_from_quaternion(glass_q))])
    wt, w = weights((0.726, 3.0), (0.0, 4.0), (scale_after, 5.0))
    return Recording(t, pose, wt, w, world2glass)


def test_extracts_one_motion_in_the_glass_frame_with_amounts_and_rebased_times():
    motions = extract_recording(synthetic_recording(), P, 'c/p/1.bag', 2, first_id=7)
    assert len(motions) == 1
    m = motions[0]
    meta = m.motion.meta
    assert m.valid and meta.id == 7 and meta.configuration == 2
    assert meta.poured_mass == pytest.approx(0.046) and meta.initial_mass == pytest.approx(0.6)
    assert m.motion.time[0] == 0.0 and m.motion.duration == pytest.approx(4.1, abs=0.15)
    # positions are back in the glass frame: the closest point is 4 cm in front of the glass
    assert np.min(m.motion.position[:, 1]) == pytest.approx(0.04, abs=1e-3)
    assert np.allclose(m.motion.position[:, 2], 0.2)
    assert np.degrees(m.max_tilt) == pytest.approx(100, abs=0.5)


@pytest.mark.parametrize('kwargs, failure', [
    ({'x_out': 0.3}, 'out_of_range'), ({'tilt_deg': 30}, 'not_tilted'),
    ({'scale_after': 0.75}, 'negative_amount')])
def test_failed_checks(kwargs, failure):
    m = extract_recording(synthetic_recording(**kwargs), P)[0]
    assert m.failure.value == failure and not m.motion.meta.valid
    if failure == 'out_of_range':
        assert m.out_of_range.any() and not m.out_of_range.all()


def test_statistics_line_like_table_7_1():
    motions = (extract_recording(synthetic_recording(), P)
               + extract_recording(synthetic_recording(x_out=0.3), P))
    line = statistics(motions, P).line()
    assert line == ('Parameters (X, T, W, R) = (20, 50, 045, 2): extracted 2, valid 1, failed 1, '
                    'reasons (X, T, P, R) = (1, 0, 0, 0)')


def test_bad_parameters():
    with pytest.raises(ValueError, match='min_weight_repetition'):
        ExtractionParams(min_weight_repetition=0)
