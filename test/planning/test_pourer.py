"""The pourer's planning core (thesis 6.4) on a simulated human motion, without ROS."""
from dataclasses import replace

import numpy as np
import pytest

from tams_pour.motion.extraction import extract_recording
from tams_pour.planning.cartesian import interpolate_poses
from tams_pour.planning.parameters import PourParameters, pour_segment
from tams_pour.planning.pourer import PlanningError, Pourer
from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording


@pytest.fixture(scope='module')
def motions():
    lab = load_lab()
    plan = plan_recordings(lab, 3, 1, [1])[0]
    from dataclasses import replace
    rec, _ = simulate_recording(replace(plan, bottles=1), lab)
    extracted = extract_recording(rec, bag=plan.path, configuration=1)
    return [m.motion for m in extracted if m.valid]


@pytest.fixture(scope='module')
def pourer(cell):
    return Pourer(cell)


@pytest.fixture(scope='module')
def plan(pourer, motions, cell):
    return pourer.plan(motions[0], cell.named_states['pour_default'])


def test_plan_is_complete_and_within_the_limits_by_finite_differences(plan, cell, pourer):
    # a second method, not the planner's own check: velocities and accelerations of the
    # sampled trajectory by finite differences, the capsules' surface points against the table
    # and each other by brute force
    assert plan.cartesian.complete
    whole = plan.trajectory
    dt = np.diff(whole.t)
    velocity = np.diff(whole.q, axis=0) / dt[:, None]
    assert np.all(np.abs(velocity) <= cell.limits.velocity * 1.001)
    acceleration = np.diff(velocity, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    assert np.all(np.abs(acceleration) <= cell.limits.acceleration * 1.02)
    assert np.all(whole.q >= cell.limits.lower) and np.all(whole.q <= cell.limits.upper)
    model = pourer.collision
    a, b, r = model.segments(whole.q[::5])
    s = np.linspace(0.0, 1.0, 21)[:, None]
    points = a[:, :, None, :] + (b - a)[:, :, None, :] * s              # (m, c, 21, 3)
    lowest = (points[..., 2] - r[None, :, None])[:, model.moving].min()
    assert lowest > 0.0                                                 # above the table top
    for i, j in model.self_pairs:
        gap = np.linalg.norm(points[:, i, :, None] - points[:, j, None, :], axis=-1).min()
        assert gap - r[i] - r[j] > 0.0, model.self_pair_names[model.self_pairs.index((i, j))]
    # it starts and ends where the arm stands, at rest
    assert np.allclose(whole.q[0], cell.named_states['pour_default'])
    assert np.allclose(whole.q[-1], cell.named_states['pour_default'], atol=1e-6)
    assert np.allclose(whole.qd[[0, -1]], 0.0, atol=1e-9)


def test_approach_ends_exactly_at_the_first_pour_state_and_no_start_duplicate(plan, pourer):
    # the thesis' approximate approach goal made the arm jerk before pouring (8.2.2.2)
    assert np.abs(plan.approach.q[-1] - plan.pour.q[0]).max() < 1e-9
    assert np.abs(plan.approach.qd[-1]).max() < 1e-9 and np.abs(plan.pour.qd[0]).max() < 1e-9
    first_tool = pourer.kin.fk(plan.pour.q[0], pourer.tool) @ pourer.tool2mouth
    assert np.linalg.norm(first_tool[:3, 3] - plan.human_mouth[0]) < 1e-6
    # MoveIt's computeCartesianPath repeated the start state (8.2.1.2): ours does not
    steps = np.abs(np.diff(plan.cartesian.q, axis=0)).max(axis=1)
    assert steps.min() > 0
    times = plan.trajectory.t
    assert np.all(np.diff(times) > 0)


def test_pour_follows_the_human_path_exactly(plan, pourer):
    # the timed pour stays on the checked path: every sample is on the joint path
    path = plan.cartesian.q
    for q in plan.pour.q[::10]:
        assert np.abs(path - q).max(axis=1).min() < 0.02
    f = plan.fidelity
    assert f.duration_ratio >= 1.0 and f.lag_max >= 0.0
    # no timing beats what the limits allow on this path
    assert 1.0 <= f.ratio_bound <= f.duration_ratio


def test_with_high_limits_the_arm_keeps_the_human_timeline(motions, cell):
    from dataclasses import replace

    from tams_pour.cell.config import ArmLimits
    fast = replace(cell, limits=ArmLimits(cell.limits.lower, cell.limits.upper,
                                          cell.limits.velocity * 2, cell.limits.acceleration * 20,
                                          cell.limits.jerk * 40, cell.limits.effort))
    plan = Pourer(fast).plan(motions[0], cell.named_states['pour_default'])
    assert plan.fidelity.duration_ratio < 1.05
    assert plan.fidelity.deviation_median < 0.01
    assert 1.0 <= plan.fidelity.ratio_bound <= plan.fidelity.duration_ratio


def test_interpolation_keeps_steps_short_and_the_start_once():
    t = np.array([0.0, 1.0])
    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[1, 0, 3] = 0.1
    times, out, src = interpolate_poses(t, poses, eef_step=0.01)
    assert len(out) == 11 and src[0] == 0 and src[-1] == 1 and np.all(src[1:-1] == -1)
    assert np.allclose(np.diff(out[:, 0, 3]), 0.01)


FOUR_DEG = np.radians(4)


def interpolate_pose_by_pose(t, poses, eef_step=0.01, max_angle=FOUR_DEG):
    """The step-by-step definition the vectorised interpolation was written from."""
    from tams_pour.geometry.transforms import (
        matrix_from_quaternion,
        quaternion_conjugate,
        quaternion_from_matrix,
        quaternion_multiply,
    )

    def slerp(q0, q1, s):
        dot = float(np.dot(q0, q1))
        if dot < 0:
            q1, dot = -q1, -dot
        if dot > 0.9995:
            out = q0[None] + s[:, None] * (q1 - q0)[None]
        else:
            theta = np.arccos(dot)
            out = (np.sin((1 - s) * theta)[:, None] * q0
                   + np.sin(s * theta)[:, None] * q1) / np.sin(theta)
        return out / np.linalg.norm(out, axis=1, keepdims=True)
    p = poses[:, :3, 3]
    q = quaternion_from_matrix(poses[:, :3, :3])
    out_t, out_T, out_src = [t[:1]], [poses[:1]], [np.zeros(1, dtype=int)]
    for i in range(1, len(t)):
        dist = float(np.linalg.norm(p[i] - p[i - 1]))
        rel = quaternion_multiply(quaternion_conjugate(q[i - 1]), q[i])
        angle = 2 * np.arccos(min(1.0, abs(float(rel[3]))))
        n = max(1, int(np.ceil(max(dist / eef_step, angle / max_angle))))
        s = np.arange(1, n + 1) / n
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, 3] = p[i - 1] + s[:, None] * (p[i] - p[i - 1])
        T[:, :3, :3] = matrix_from_quaternion(slerp(q[i - 1], q[i], s))
        T[-1] = poses[i]
        src = np.full(n, -1)
        src[-1] = i
        out_t.append(t[i - 1] + s * (t[i] - t[i - 1]))
        out_T.append(T)
        out_src.append(src)
    return np.concatenate(out_t), np.concatenate(out_T), np.concatenate(out_src)


def test_vectorised_interpolation_equals_the_step_by_step_one(motions):
    for motion in motions[:3]:
        poses = motion.transforms()
        poses[::7, :3, 3] += 0.03                        # long steps: several inserted poses
        expected = interpolate_pose_by_pose(motion.time, poses)
        got = interpolate_poses(motion.time, poses)
        assert len(got[0]) == len(expected[0]) > len(motion)
        assert np.array_equal(got[2], expected[2])
        assert np.allclose(got[0], expected[0], atol=1e-12)
        assert np.allclose(got[1], expected[1], atol=1e-12)
    from tams_pour.geometry.transforms import matrix_from_rpy
    turns = np.tile(np.eye(4), (6, 1, 1))                 # 30-170 deg per step: slerp's arcs
    turns[:, :3, :3] = [matrix_from_rpy(a) for a in np.radians(
        [[0, 0, 0], [30, 0, 0], [30, 40, 0], [30, 40, 170], [-60, 40, 170], [-60, 40, 175]])]
    t = np.arange(6.0)
    expected, got = interpolate_pose_by_pose(t, turns), interpolate_poses(t, turns)
    assert len(got[0]) == len(expected[0]) > 60
    assert np.array_equal(got[2], expected[2])
    assert np.allclose(got[1], expected[1], atol=1e-12)


def test_unreachable_glass_and_bad_motions_are_refused(pourer, motions, cell):
    far = Pourer(cell, base2glass=pourer.base2glass @ np.array(
        [[1, 0, 0, 2.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    with pytest.raises(PlanningError, match='no plan for motion'):
        far.plan(motions[0], cell.named_states['pour_default'],
                 PourParameters(angle_step=np.radians(45)))
    with pytest.raises(ValueError, match='no part is tilted more than'):
        pour_segment(motions[0], PourParameters(min_tilt=np.radians(179)))
    with pytest.raises(ValueError, match='current joint state'):
        pourer.plan(motions[0], np.full(6, np.nan))


def test_service_parameters():
    p = PourParameters.from_service([])
    assert p == PourParameters()
    p = PourParameters.from_service([2.0, 1.5, 0.3, 40, 0.9, 2])
    assert (p.max_acceleration, p.max_velocity, p.max_distance, p.min_tilt,
            p.min_plan_completion, p.point_skip) == (2.0, 1.5, 0.3, pytest.approx(np.radians(40)),
                                                     0.9, 2)     # the service says degrees
    with pytest.raises(ValueError, match='expected 0 or 6 values'):
        PourParameters.from_service([1.0])
    with pytest.raises(ValueError, match='point skip'):
        PourParameters.from_service([2.0, 1.5, 0.3, 40, 0.9, 0])
    from tams_pour.cell.config import load_cell
    with pytest.raises(ValueError, match='exceeds the arm limit'):
        PourParameters(max_acceleration=50.0).limits(load_cell().limits)


def test_the_time_budget_is_checked_inside_the_rotation_work(pourer, motions, cell):
    # a clock that advances one "second" per look: the budget runs out after 10 looks, inside
    # the rotations' Cartesian paths (hundreds of poses, a look every DEADLINE_POSES), not
    # only between rotations
    looks = iter(range(10 ** 6))
    params = PourParameters(time_budget=10.0)
    with pytest.raises(PlanningError, match='time budget of 10 s used up') as caught:
        pourer.plan(motions[0], cell.named_states['pour_default'], params,
                    clock=lambda: float(next(looks)))
    assert 'following the Cartesian path' in str(caught.value)
    assert len({a.angle for a in caught.value.attempts}) <= 1       # within the first rotation
    assert next(looks) < 15                                       # it stopped right there


def test_the_same_request_gives_the_same_plan_whatever_came_before(pourer, motions, cell):
    q0 = cell.named_states['pour_default']
    first = pourer.plan(motions[0], q0)
    pourer.plan(motions[1], q0)                        # another request in between
    again = pourer.plan(motions[0], q0)
    # the same to 1e-9 rad (multi-threaded BLAS may differ in the last bit, 1e-16)
    assert first.trajectory.q.shape == again.trajectory.q.shape
    assert np.allclose(first.trajectory.q, again.trajectory.q, rtol=0, atol=1e-9)
    assert np.allclose(first.trajectory.t, again.trajectory.t, rtol=0, atol=1e-9)
    # in the thesis' rotation order the approach is really sampled (RRT-Connect: the straight
    # joint line breaks the transport constraints there), so another seed gives another one
    thesis = PourParameters(rotation_choice='first')
    first = pourer.plan(motions[0], q0, thesis)
    assert np.allclose(first.trajectory.q, pourer.plan(motions[0], q0, thesis).trajectory.q,
                       rtol=0, atol=1e-9)
    other = pourer.plan(motions[0], q0, replace(thesis, seed=1))
    middle = first.approach.q[len(first.approach.q) // 2]
    assert np.abs(middle - other.approach.q[len(other.approach.q) // 2]).max() > 1e-3


def test_best_rotation_is_the_least_ratio_of_those_timed_and_first_keeps_the_thesis_order(
        pourer, motions, cell):
    q0 = cell.named_states['pour_default']
    best = pourer.plan(motions[0], q0, PourParameters(rotation_choice='best'))
    planned = [a for a in best.attempts if a.outcome.value == 'planned']
    assert 1 <= len(planned) <= 3
    # every rotation timed in full is planned again on its own: none has a smaller ratio
    ratios = []
    for attempt in planned:
        segment = pourer.prepare(motions[0], PourParameters())
        glass2mouth, results, _ = pourer.cartesian_for_rotation(segment, attempt.angle,
                                                                PourParameters(), q0,
                                                                attempt.side)
        path = next(p for q, p, _ in results if p is not None and np.allclose(q, attempt.q_start))
        again = pourer._time(segment, glass2mouth, attempt.angle, path, q0,
                             PourParameters().limits(cell.limits), PourParameters(),
                             pourer_deadline(), np.random.default_rng(0), False)
        ratios.append(again.fidelity.duration_ratio)
    assert best.fidelity.duration_ratio <= min(ratios) * 1.01 + 1e-9
    # the thesis' order: the first rotation tried that has a complete path is the one planned
    first = pourer.plan(motions[0], q0, PourParameters(rotation_choice='first'))
    order = pourer.rotations(pourer.prepare(motions[0], PourParameters()), q0, PourParameters())
    tried = [a.angle for a in first.attempts]
    assert first.rotation == tried[-1] and tried[0] == order[0]
    assert all(a.outcome.value != 'planned' for a in first.attempts[:-1])


def pourer_deadline():
    from tams_pour.planning.safety import Deadline
    return Deadline.never()


def test_unknown_rotation_choice_and_jerk_scope_are_refused():
    with pytest.raises(ValueError, match="rotation_choice: expected one of best, first, got 'any'"):
        PourParameters(rotation_choice='any')
    with pytest.raises(ValueError, match='jerk: expected one of scaling, total'):
        PourParameters(jerk='some')


def test_rank_estimate_is_the_human_time_over_the_speed_the_limits_allow():
    from tams_pour.cell.config import ArmLimits
    from tams_pour.planning.cartesian import CartesianPath
    from tams_pour.planning.plan import rank_estimates
    lim = ArmLimits(np.full(6, -10.0), np.full(6, 10.0), np.full(6, 1.0), np.full(6, 3.0),
                    np.full(6, 40.0), np.full(6, 100.0))
    t = np.linspace(0.0, 2.0, 201)
    paths = []
    for speed in (0.5, 2.0, 4.0):                  # rad per second of human time, limit 1
        q = np.zeros((201, 6))
        q[:, 0] = speed * t
        paths.append(CartesianPath(t, q, np.arange(201), 1.0, ''))
    # never faster than the human: 1; else the velocity limit sets the path speed
    assert np.allclose(rank_estimates(paths, lim), [1.0, 2.0, 4.0], rtol=1e-6)
