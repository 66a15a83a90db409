"""The preflight checklist's judgements: rates by stamps, a scale at rest, the bottle held,
the definitions' md5s."""
import numpy as np

from tams_pour.cell.preflight import (
    definition_checks,
    holding_check,
    rate_check,
    report,
    stable_check,
)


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


def test_a_definition_of_another_md5_fails_naming_both():
    wanted = {'/glass_scale/weight': ('std_msgs/Float64', 'fdb28210bfa9d7c91146260178d9a584'),
              '/gripper/control': ('tams_pour/GripperControl', 'a' * 32)}
    seen = {'/glass_scale/weight': {'0' * 32: 'std_msgs/Float64'},
            '/gripper/control': {'a' * 32: 'tams_pour/GripperControl'}}
    checks = definition_checks(wanted, seen)
    assert [c.ok for c in checks] == [False]
    assert '0' * 32 in checks[0].seen and 'fdb28210' in checks[0].seen
    assert checks[0].name == '/glass_scale/weight definition'


def test_definitions_all_alike_are_one_line_counting_what_answered():
    wanted = {'/a': ('std_msgs/Float64', 'f' * 32), '/b': ('std_msgs/Bool', 'b' * 32)}
    checks = definition_checks(wanted, {'/a': {'f' * 32: 'std_msgs/Float64'}})
    assert len(checks) == 1 and checks[0].ok and '1 of 2' in checks[0].seen
