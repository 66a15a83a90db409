"""The preflight checklist's judgements: rates by stamps, a scale at rest, the bottle held."""
import numpy as np

from tams_pour.cell.preflight import holding_check, rate_check, report, stable_check


def test_a_rate_is_judged_by_the_stamps_and_silence_names_the_source():
    stamps = np.arange(250) / 125.0
    assert rate_check('/joint_states', stamps, 100.0, 2.0, 'the arm driver').ok
    slow = rate_check('/joint_states', stamps[::3], 100.0, 2.0, 'the arm driver')
    assert not slow.ok and '42 Hz' in slow.seen and 'slower' in slow.fix
    silent = rate_check('/glass_scale/weight', [], 5.0, 2.0, 'the scale driver')
    assert not silent.ok and 'start the scale driver' in silent.fix


def test_a_moving_scale_and_an_empty_gripper_fail_with_their_fixes():
    still = stable_check('scale', [0.2104, 0.2105, 0.2104], 0.0003)
    moving = stable_check('scale', [0.2104, 0.2112], 0.0003)
    assert still.ok and not moving.ok and 'keep the table' in moving.fix
    held = holding_check('bottle', [9.81 * 0.6] * 5, 0.45)
    empty = holding_check('bottle', [0.3] * 5, 0.45)
    assert held.ok and not empty.ok and 'put the bottle in the gripper' in empty.fix
    text, ok = report([still, moving])
    assert not ok and text.endswith('1 of 2 passed; failed: scale')
    assert '[FAIL] scale' in text and 'fix: the scale is moving' in text
