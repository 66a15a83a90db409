"""UR5 forward and analytic inverse kinematics."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import transform_from

rng = np.random.default_rng(7)
IK_LINKS = ['ur5_tool0', 'ur5_ee_link', 'ft150_link', 's_model_tool0']


def random_q(cell, n):
    q = rng.uniform(cell.limits.lower, cell.limits.upper, (n, 6))
    return q


@pytest.mark.parametrize('link', IK_LINKS)
def test_fk_of_every_ik_solution_is_the_pose_on_10000_random_poses(cell, kin, link):
    q = random_q(cell, 10000)
    poses = kin.fk(q, link)
    sol = kin.ik(poses, link, seed=q)
    assert np.all(sol.count >= 1)
    flat = sol.q.reshape(-1, 6)
    valid = ~np.isnan(flat[:, 0])
    assert valid.sum() == sol.count.sum()
    error = np.abs(kin.fk(flat[valid], link) - np.repeat(poses, 8, axis=0)[valid]).max()
    assert error < 1e-9
    # seeded with the configuration that made the pose, the nearest solution is that one
    assert np.abs(sol.q[:, 0] - q).max() < 1e-6


def test_solution_counts_are_the_known_distribution(cell, kin):
    sol = kin.ik(kin.fk(random_q(cell, 4000), 'ur5_tool0'), 'ur5_tool0')
    share = np.bincount(sol.count, minlength=9) / 4000
    assert share[8] > 0.7 and share[1] == 0 and share[3] == 0 and share[5] == 0 and share[7] == 0
    assert share[[2, 4, 6, 8]].sum() == pytest.approx(1.0)


def test_solutions_are_within_limits_and_ordered_by_seed_distance(cell, kin):
    q = random_q(cell, 500)
    seed = random_q(cell, 500)
    sol = kin.ik(kin.fk(q), seed=seed)
    for i in range(500):
        s = sol.solutions(i)
        assert np.all(s >= cell.limits.lower) and np.all(s <= cell.limits.upper)
        d = np.linalg.norm(s - seed[i], axis=1)
        assert np.all(np.diff(d) >= -1e-12)


def test_joint_representation_follows_the_seed(cell, kin):
    q = np.array([0.3, -1.2, 1.0, -0.5, 1.1, 0.2])
    pose = kin.fk(q)
    far = q + np.array([-2 * np.pi, 0, 0, 2 * np.pi, 0, -2 * np.pi])     # inside +-2 pi
    best = kin.ik_nearest(pose, far)
    assert np.allclose(best, far, atol=1e-9)
    assert abs(kin.ik_nearest(pose, q)[0] - 0.3) < 1e-9


def test_unreachable_far_pose_has_no_solution_and_says_why(kin):
    sol = kin.ik(transform_from(np.eye(3), [1.2, 0.0, 0.3]), 'ur5_tool0')
    assert sol.count[0] == 0
    assert 'out of reach' in sol.why(0)


def test_pose_inside_shoulder_cylinder_has_no_solution(kin, cell):
    # tool0 pointing down with the wrist centre on the base axis: closer than d4 to it
    R = np.diag([1.0, -1.0, -1.0])
    pose = transform_from(R, [0.0, 0.0, 0.4])
    sol = kin.ik(pose, 'ur5_tool0')
    assert sol.count[0] == 0
    assert 'cylinder' in sol.why(0)


def test_wrist_singularity_merges_the_two_wrist_branches(kin):
    q = np.array([0.2, -1.3, 1.4, -0.4, 0.0, 0.5])     # q5 = 0: wrist axes 4 and 6 aligned
    pose = kin.fk(q, 'ur5_tool0')
    sol = kin.ik(pose, 'ur5_tool0', seed=q)
    # this shoulder branch is singular (its +-q5 pairs coincide: 2 elbow solutions), the
    # other shoulder branch is not (4 solutions)
    assert sol.count[0] == 6
    assert np.sum(np.abs(sol.solutions(0)[:, 4]) < 1e-9) == 2
    assert np.abs(kin.fk(sol.solutions(0), 'ur5_tool0') - pose).max() < 1e-9
    assert sol.solutions(0)[0, 5] == pytest.approx(0.5)  # free q6 taken from the seed


def test_elbow_singularity_at_full_stretch_has_one_solution(kin):
    q = np.array([0.0, -1.0, 0.0, -1.0, 1.2, 0.0])     # q3 = 0: at the edge of the reach
    sol = kin.ik(kin.fk(q, 'ur5_tool0'), 'ur5_tool0', seed=q)
    # the elbow branches coincide; every other shoulder/wrist branch puts the wrist farther
    # from the shoulder than the stretched arm reaches
    assert sol.count[0] == 1
    assert np.abs(sol.solutions(0)[0] - q).max() < 1e-6


def test_shoulder_singularity_wrist_centre_on_the_d4_cylinder(kin):
    from scipy.optimize import brentq
    dh = kin.dh
    q = np.array([0.4, 0.0, 1.0, -0.7, 1.0, 0.3])

    def wrist_centre_in_arm_plane(q2):
        qq = q.copy()
        qq[1] = q2
        T = kin._dh2base @ kin.fk(qq, 'ur5_tool0')
        p05 = T[:3, 3] - dh.d6 * T[:3, 2]
        return p05[0] * np.cos(qq[0]) + p05[1] * np.sin(qq[0])

    # with the wrist centre's in-plane horizontal offset zero, it lies exactly d4 from the
    # base axis and the two shoulder branches coincide
    q[1] = brentq(wrist_centre_in_arm_plane, -2.5, -1.0, xtol=1e-15)
    pose = kin.fk(q, 'ur5_tool0')
    sol = kin.ik(pose, 'ur5_tool0', seed=q)
    assert sol.count[0] == 4
    assert np.abs(kin.fk(sol.solutions(0), 'ur5_tool0') - pose).max() < 1e-8
    assert np.abs(sol.solutions(0)[0] - q).max() < 1e-6


def test_fk_for_every_link_of_the_chain(kin):
    q = np.array([0.1, -1.0, 1.2, -0.3, 0.4, 0.5])
    for link in ['ur5_base_link', 'ur5_shoulder_link', 'ur5_upper_arm_link', 'ur5_forearm_link',
                 'ur5_wrist_1_link', 'ur5_wrist_2_link', 'ur5_wrist_3_link', 'ur5_ee_link',
                 'ur5_tool0', 'ft150_link', 's_model_palm', 's_model_tool0']:
        T = kin.fk(q, link)
        assert T.shape == (4, 4)
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.allclose(kin.fk(q, 'ur5_shoulder_link')[:3, 3], [0, 0, kin.dh.d1])


def test_ik_refuses_links_that_are_not_fixed_to_the_wrist(kin):
    with pytest.raises(ValueError, match='IK is defined for links fixed to ur5_wrist_3_link'):
        kin.ik(np.eye(4), 'ur5_forearm_link')


def test_bad_input(kin):
    with pytest.raises(ValueError, match='target pose'):
        kin.ik(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match=r'expected shape \(\.\.\., 6\)'):
        kin.fk(np.zeros(5))


def test_large_ik_calls_from_several_threads_at_once_give_the_same_solutions(kin, cell):
    # calls this large are spread over the cores; the trajectory server's callbacks may make
    # them from several threads at once, which the threading layer must allow
    from concurrent.futures import ThreadPoolExecutor

    from tams_pour.arm.ik import PARALLEL_POSES
    poses = kin.fk(random_q(cell, 2 * PARALLEL_POSES), 'ur5_tool0')
    one = kin.ik(poses[:PARALLEL_POSES - 1], 'ur5_tool0')          # one range, no threads
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: kin.ik(poses, 'ur5_tool0'), range(8)))
    for sol in results:
        assert np.array_equal(sol.count, results[0].count)
        assert np.array_equal(sol.q, results[0].q, equal_nan=True)
    assert np.array_equal(results[0].q[:PARALLEL_POSES - 1], one.q, equal_nan=True)
