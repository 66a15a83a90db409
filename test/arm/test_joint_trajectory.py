"""Interpolation like joint_trajectory_controller and the limit check on the interpolated motion."""
import numpy as np
import pytest

from tams_pour.arm.trajectory import JointTrajectory, check_limits, spline_through

REST = (np.zeros(6), np.zeros(6), np.zeros(6))


def test_position_only_point_is_a_smooth_rest_to_rest_motion(cell):
    traj = JointTrajectory(np.array([4.0]), np.array([[0.5, -0.2, 0, 0, 0, 0]]))
    spline = spline_through(traj, 10.0, REST)
    t = np.linspace(9.0, 15.0, 6001)
    q, qd, qdd = spline.sample(t)
    assert np.allclose(q[t <= 10.0], 0.0) and np.allclose(q[t >= 14.0], [0.5, -0.2, 0, 0, 0, 0])
    assert np.allclose(qd[[0, -1]], 0.0) and np.allclose(qdd[[0, -1]], 0.0)
    # derivatives agree with finite differences of the positions
    assert np.abs(np.gradient(q, t, axis=0) - qd).max() < 1e-6
    assert check_limits(spline, cell.limits) is None


def test_given_velocities_give_cubics_through_the_points():
    traj = JointTrajectory(np.array([1.0, 2.0, 3.0]),
                           np.array([[0.2] * 6, [0.5] * 6, [0.6] * 6]),
                           np.array([[0.3] * 6, [0.2] * 6, [0.0] * 6]))
    spline = spline_through(traj, 0.0, REST)
    q, qd, _ = spline.sample([1.0, 2.0, 3.0])
    assert np.allclose(q, traj.q) and np.allclose(qd, traj.qd)


def test_quintic_matches_given_accelerations():
    traj = JointTrajectory(np.array([1.0, 2.0]), np.array([[0.2] * 6, [0.5] * 6]),
                           np.array([[0.3] * 6, [0.0] * 6]), np.array([[0.1] * 6, [0.0] * 6]))
    _, _, qdd = spline_through(traj, 0.0, REST).sample([1.0, 2.0])
    assert np.allclose(qdd, traj.qdd)


def test_overshoot_between_admissible_points_is_caught(cell):
    # both points are at rest and inside the limits; the motion between them is too fast
    traj = JointTrajectory(np.array([0.3]), np.array([[1.5, 0, 0, 0, 0, 0]]))
    violation = check_limits(spline_through(traj, 0.0, REST), cell.limits)
    assert violation is not None and violation.kind == 'velocity' and violation.joint == 0
    assert 0 < violation.time < 0.3
    assert 'ur5_shoulder_pan_joint velocity' in violation.message(cell.joint_names)


def test_acceleration_limit(cell):
    traj = JointTrajectory(np.array([1.0]), np.array([[0, 0, 0, 0, 0, 0.6]]))
    violation = check_limits(spline_through(traj, 0.0, REST), cell.limits)
    # peak 5.77 * 0.6 rad / (1 s)^2 = 3.46 rad/s^2 > 3.0; the first sample past 3.0 is reported
    assert violation.kind == 'acceleration' and violation.joint == 5
    assert 3.0 < abs(violation.value) < 3.01 and 0 < violation.time < 0.5


def test_a_first_point_a_millisecond_ahead_cannot_hide_its_jump(cell):
    # a late goal whose first kept point is 0.9 ms ahead and 0.2 rad/s slower than the arm:
    # the joining segment needs about 400 rad/s^2 between two samples of the 1 ms grid, with
    # the given accelerations (0) at both of its knots
    moving = (np.zeros(6), np.array([0.8, 0, 0, 0, 0, 0]), np.zeros(6))
    first = 0.8 * 0.0009
    traj = JointTrajectory(np.array([0.0009, 2.0009]),
                           np.array([[first, 0, 0, 0, 0, 0], [first + 0.6, 0, 0, 0, 0, 0]]),
                           np.array([[0.6, 0, 0, 0, 0, 0], [0.0] * 6]), np.zeros((2, 6)))
    violation = check_limits(spline_through(traj, 0.0, moving), cell.limits)
    assert violation is not None and violation.kind == 'acceleration' and violation.joint == 0
    assert 0 < violation.time < 0.0009 and abs(violation.value) > 100


def test_position_limit_of_the_elbow(cell):
    traj = JointTrajectory(np.array([4.0]), np.array([[0, 0, 3.3, 0, 0, 0]]))
    violation = check_limits(spline_through(traj, 0.0, REST), cell.limits)
    assert violation.kind == 'position' and violation.joint == 2


def test_trajectory_must_end_at_rest(cell):
    traj = JointTrajectory(np.array([2.0]), np.array([[0.5, 0, 0, 0, 0, 0]]),
                           np.array([[0.4, 0, 0, 0, 0, 0]]))
    violation = check_limits(spline_through(traj, 0.0, REST), cell.limits)
    assert violation.kind == 'final velocity'
    assert 'must end at rest' in violation.message(cell.joint_names)


def test_bad_trajectories_are_refused_with_reasons():
    with pytest.raises(ValueError, match='increase strictly; point 1'):
        JointTrajectory(np.array([1.0, 1.0]), np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r'q: expected shape \(2, 6\)'):
        JointTrajectory(np.array([1.0, 2.0]), np.zeros((2, 5)))
    with pytest.raises(ValueError, match='NaN'):
        JointTrajectory(np.array([1.0]), np.full((1, 6), np.nan))
    with pytest.raises(ValueError, match='no points'):
        spline_through(JointTrajectory(np.zeros(0), np.zeros((0, 6))))
