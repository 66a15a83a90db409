"""The simulated arm's acceptance rules and braking, on a plain clock (no ROS)."""
import numpy as np
import pytest

from tams_pour.arm.trajectory import JointTrajectory
from tams_pour.sim.arm import ErrorCode, GoalRejected, SimulatedArm


@pytest.fixture
def arm(cell):
    return SimulatedArm(cell.joint_names, cell.limits, cell.named_states['pour_default'])


def goal(q, t):
    return JointTrajectory(np.atleast_1d(np.asarray(t, float)), np.atleast_2d(q))


def test_one_point_goal_is_reached_in_time(arm, cell):
    q0 = cell.named_states['pour_default']
    target = q0 + [0.3, 0, 0, 0, 0, 0.5]
    spline = arm.execute(cell.joint_names, goal(target, 4.0), start=100.0, now=100.0)
    assert spline.end == pytest.approx(104.0)
    assert np.allclose(arm.state(104.0).q, target)
    assert arm.moving(103.9) and not arm.moving(104.01)


def test_joint_order_of_the_goal_is_mapped(arm, cell):
    names = list(cell.joint_names)[::-1]
    q0 = cell.named_states['pour_default']
    target = q0 + [0.1, 0, 0, 0, 0, 0]
    arm.execute(names, goal(target[::-1], 2.0), 0.0, 0.0)
    assert np.allclose(arm.state(3.0).q, target)


def test_unknown_joint_is_invalid_joints(arm, cell):
    names = list(cell.joint_names[:5]) + ['elbow_joint']
    with pytest.raises(GoalRejected) as err:
        arm.execute(names, goal(np.zeros(6), 2.0), 0.0, 0.0)
    assert err.value.code == ErrorCode.INVALID_JOINTS
    assert "unknown joints ['elbow_joint']" in err.value.reason


def test_over_speed_is_invalid_goal_and_the_arm_is_unchanged(arm, cell):
    q0 = cell.named_states['pour_default']
    with pytest.raises(GoalRejected) as err:
        arm.execute(cell.joint_names, goal(q0 + [2.0, 0, 0, 0, 0, 0], 0.5), 0.0, 0.0)
    assert err.value.code == ErrorCode.INVALID_GOAL
    assert 'exceeds the limit' in err.value.reason
    assert np.allclose(arm.state(1.0).q, q0)


def test_first_point_at_zero_must_be_the_current_state(arm, cell):
    q0 = cell.named_states['pour_default']
    traj = JointTrajectory(np.array([0.0, 2.0]), np.vstack([q0 + 0.05, q0 + 0.1]))
    with pytest.raises(GoalRejected, match='time_from_start 0') as err:
        arm.execute(cell.joint_names, traj, 0.0, 0.0)
    assert err.value.code == ErrorCode.INVALID_GOAL
    ok = JointTrajectory(np.array([0.0, 2.0]), np.vstack([q0 + 1e-4, q0 + 0.1]))
    arm.execute(cell.joint_names, ok, 0.0, 0.0)
    assert np.allclose(arm.state(2.0).q, q0 + 0.1)


def test_trajectory_entirely_in_the_past(arm, cell):
    with pytest.raises(GoalRejected) as err:
        arm.execute(cell.joint_names, goal(cell.named_states['pour_default'], 1.0), 0.0, 5.0)
    assert err.value.code == ErrorCode.OLD_HEADER_TIMESTAMP


def test_stop_brakes_within_the_acceleration_limit(arm, cell):
    q0 = cell.named_states['pour_default']
    arm.execute(cell.joint_names, goal(q0 + [1.0, 0, 0, 0, 0, 1.0], 3.0), 0.0, 0.0)
    moving = arm.state(1.2)
    assert np.abs(moving.qd).max() > 0.5
    end = arm.stop(1.2)
    t = np.arange(1.2, end + 0.5, 0.002)
    states = [arm.state(x) for x in t]
    qd = np.array([s.qd for s in states])
    qdd = np.array([s.qdd for s in states])
    assert np.all(np.abs(qdd) <= cell.limits.acceleration * (1 + 1e-9))
    assert np.all(np.abs(np.diff(qd, axis=0)) / 0.002 <= cell.limits.acceleration * (1 + 1e-6))
    assert np.allclose(qd[-1], 0.0) and not arm.moving(end + 0.01)
    # it stops short of the old target
    assert abs(states[-1].q[0] - q0[0]) < 1.0


def test_new_goal_while_moving_starts_from_the_moving_state(arm, cell):
    q0 = cell.named_states['pour_default']
    arm.execute(cell.joint_names, goal(q0 + [1.0, 0, 0, 0, 0, 0], 3.0), 0.0, 0.0)
    before = arm.state(1.0)
    arm.execute(cell.joint_names, goal(q0, 3.0), 1.0, 1.0)
    after = arm.state(1.0)
    assert np.allclose(before.q, after.q) and np.allclose(before.qd, after.qd)


def test_a_slow_check_does_not_make_the_arm_jump_ahead(arm, cell):
    q0 = cell.named_states['pour_default']
    clock = iter([10.7])                   # the check ended 0.7 s after the goal arrived
    spline = arm.execute(cell.joint_names, goal(q0 + [0.5, 0, 0, 0, 0, 0], 3.0), 10.0, 10.0,
                         clock=lambda: next(clock))
    assert spline.start == pytest.approx(10.7) and spline.end == pytest.approx(13.7)
    assert np.allclose(arm.state(10.7).q, q0) and np.allclose(arm.state(10.7).qd, 0.0)


def test_a_goal_starting_later_replaces_the_running_one_from_its_state_then(arm, cell):
    """joint_trajectory_controller keeps the running trajectory until a new goal's start and
    goes on from its state there: position, velocity and acceleration continuous."""
    q0 = cell.named_states['pour_default']
    first = q0 + [0.8, 0, 0, 0, 0, 0]
    arm.execute(cell.joint_names, goal(first, 4.0), 0.0, 0.0)
    moving = arm.state(1.5)
    assert abs(moving.qd[0]) > 0.1                      # mid-motion at the new start
    second = q0 + [0.2, 0, 0, 0, 0, 0.3]
    arm.execute(cell.joint_names, goal(second, 3.0), start=1.5, now=1.0)
    t = np.arange(1.0, 4.6, 0.001)
    q, qd = np.array([arm.state(x).q for x in t]), np.array([arm.state(x).qd for x in t])
    assert np.abs(np.diff(q, axis=0)).max() < 0.01             # no jump in position
    qdd = np.diff(qd, axis=0) / 0.001
    assert np.abs(qdd).max() <= cell.limits.acceleration.max() * 1.01     # nor in velocity
    assert np.allclose(arm.state(4.5).q, second)
    assert arm.state(1.2).qd[0] > 0.1                  # still moving towards the first goal


def test_at_half_speed_a_goal_takes_twice_as_long_on_the_clock(arm, cell):
    # the scaled controller: the trajectory advances f dt per step
    q0 = cell.named_states['pour_default']
    target = q0 + [0.3, 0, 0, 0, 0, 0]
    arm.set_speed_scaling(0.0, 0.5)
    arm.execute(cell.joint_names, goal(target, 4.0), start=10.0, now=10.0)
    assert arm.end_time_after(10.0) == pytest.approx(18.0)
    assert arm.moving(17.9) and not arm.moving(18.01)
    mid = arm.state(14.0)                       # the motion's middle, 2 s into its 4
    assert mid.q[0] == pytest.approx(q0[0] + 0.15, abs=1e-6)
    # the joint speed is half the unscaled one at the same point of the motion
    arm.set_speed_scaling(20.0, 1.0)
    unscaled = SimulatedArm(cell.joint_names, cell.limits, q0)
    unscaled.execute(cell.joint_names, goal(target, 4.0), start=10.0, now=10.0)
    assert mid.qd[0] == pytest.approx(0.5 * unscaled.state(12.0).qd[0], rel=1e-6)


def test_paused_the_arm_holds_and_goes_on_where_it_was(arm, cell):
    q0 = cell.named_states['pour_default']
    target = q0 + [0.3, 0, 0, 0, 0, 0]
    arm.execute(cell.joint_names, goal(target, 4.0), start=0.0, now=0.0)
    arm.set_speed_scaling(1.0, 0.0)            # the program paused 1 s in
    still = arm.state(3.0)
    assert np.allclose(still.qd, 0.0) and arm.end_time_after(3.0) == float('inf')
    assert np.allclose(arm.state(9.0).q, still.q)
    arm.set_speed_scaling(9.0, 1.0)             # play: the rest of the motion
    assert arm.moving(9.5) and np.allclose(arm.state(30.0).q, target)
    # the ramp up takes 1 s of the clock and 0.5 s of the motion; the rest at full speed
    tau_stop = arm.scaling.tau(3.0)
    assert tau_stop == pytest.approx(1.5)
    assert arm.end_time_after(9.0) == pytest.approx(9.0 + 1.0 + (4.0 - tau_stop - 0.5))


def test_a_goal_stamped_ahead_starts_that_far_ahead_on_the_trajectory_time(arm, cell):
    q0 = cell.named_states['pour_default']
    arm.set_speed_scaling(0.0, 0.5)
    arm.execute(cell.joint_names, goal(q0 + [0.2, 0, 0, 0, 0, 0], 2.0), start=10.2, now=10.0)
    # 0.2 s of trajectory time ahead is 0.4 s on the clock at 50 %
    assert np.allclose(arm.state(10.39).q, q0) and not np.allclose(arm.state(10.45).q, q0)


def test_a_goal_decoded_late_starts_where_its_arrival_maps_its_stamp(arm, cell):
    """At 50 % a goal stamped 0.2 s ahead of its arrival at 10.0 s starts 0.2 s of trajectory
    time after 10.0 s even when the node takes it 0.05 s later: at the callback it would start
    (1 - f) 0.05 s of trajectory time later, a jump on the plan at every renewal."""
    q0 = cell.named_states['pour_default']
    arm.set_speed_scaling(0.0, 0.5)
    on_time = SimulatedArm(cell.joint_names, cell.limits, q0)
    on_time.set_speed_scaling(0.0, 0.5)
    target = goal(q0 + [0.2, 0, 0, 0, 0, 0], 2.0)
    on_time.execute(cell.joint_names, target, start=10.2, now=10.0)
    arm.execute(cell.joint_names, target, start=10.2, now=10.05, arrived=10.0)
    for t in (10.3, 10.5, 11.0, 13.0):
        assert np.allclose(arm.state(t).q, on_time.state(t).q, atol=1e-9), t
    at_callback = SimulatedArm(cell.joint_names, cell.limits, q0)
    at_callback.set_speed_scaling(0.0, 0.5)
    at_callback.execute(cell.joint_names, target, start=10.2, now=10.05)
    assert not np.allclose(at_callback.state(11.0).q, on_time.state(11.0).q, atol=1e-6)
