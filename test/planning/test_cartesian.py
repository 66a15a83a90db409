"""The Cartesian path (thesis 6.4.4): followed poses checked by forward kinematics, and each
way it can stop (no IK, collision) with its reason and the fraction achieved."""
import numpy as np
import pytest

from tams_pour.planning.cartesian import Stop, cartesian_path, cartesian_paths
from tams_pour.planning.pourer import Pourer


@pytest.fixture(scope='module')
def setup(cell):
    pourer = Pourer(cell)
    # away from pour_default's wrist singularity (a line from there flips wrist 3), free
    q0 = np.array([0.0, -2.0, -1.8, -0.9, 1.57, 0.0])
    assert not pourer.collision.colliding(q0[None])[0]
    return pourer, q0, pourer.kin.fk(q0, pourer.tool)


def line(start, offset, n=5):
    """Tool poses (n, 4, 4) from ``start`` moving by ``offset`` (3,) m, orientation kept."""
    poses = np.tile(start, (n, 1, 1))
    poses[:, :3, 3] += np.linspace(0, 1, n)[:, None] * np.asarray(offset)
    return poses


def test_a_reachable_line_is_followed_exactly(setup):
    pourer, q0, start = setup
    poses = line(start, [0.10, 0.0, 0.05])
    path = cartesian_path(pourer.kin, poses, np.linspace(0, 2, 5), q0, pourer.collision,
                          pourer.tool, eef_step=0.01)
    assert path.complete and path.stop == Stop.COMPLETE and path.reason == ''
    assert np.allclose(path.q[0], q0)
    reached = pourer.kin.fk(path.q[path.source >= 0], pourer.tool)
    assert np.allclose(reached, poses, atol=1e-9)                  # FK of the states = poses
    steps = np.linalg.norm(np.diff(pourer.kin.fk(path.q, pourer.tool)[:, :3, 3], axis=0),
                           axis=1)
    assert steps.max() <= 0.01 + 1e-9                             # eef_step
    assert len(path.t) == len(path.q) and np.all(np.diff(path.t) > 0)


def test_an_unreachable_pose_stops_the_path_with_its_time(setup):
    pourer, q0, start = setup
    poses = line(start, [0.10, 0.0, 0.0])
    poses[3, :3, 3] += [0.0, 0.0, 1.5]                             # 1.5 m up: out of reach
    # no interpolation (eef_step larger than any step): the path meets the far pose at once
    path = cartesian_path(pourer.kin, poses, np.array([0.0, 1.0, 2.0, 3.0, 4.0]), q0,
                          pourer.collision, pourer.tool, eef_step=5.0)
    assert path.stop == Stop.NO_IK and not path.complete
    assert path.reason.startswith('no IK solution at t = 3.000 s')
    assert path.fraction == pytest.approx(0.5)                     # poses 0-2 of 0-4


def test_a_path_into_the_table_stops_at_the_collision(setup, cell):
    pourer, q0, start = setup
    table2tool = pourer.table2base @ start
    down = pourer.base2table[:3, :3] @ [0.0, 0.0, -(table2tool[2, 3] + 0.05)]
    path = cartesian_path(pourer.kin, line(start, down, 9), np.linspace(0, 4, 9), q0,
                          pourer.collision, pourer.tool, eef_step=0.01)
    assert path.stop == Stop.COLLISION, path.reason
    assert 'collision with the' in path.reason and path.fraction < 1
    # the last state kept is free
    assert not pourer.collision.colliding(path.q[-1:])[0]


def test_all_starts_at_once_equal_one_by_one(setup):
    pourer, q0, start = setup
    poses = line(start, [0.05, 0.08, 0.0])
    starts = pourer.kin.ik(poses[0], pourer.tool, seed=q0).solutions(0)
    assert len(starts) >= 2
    together = cartesian_paths(pourer.kin, poses, np.linspace(0, 2, 5), starts,
                               pourer.collision, pourer.tool)
    for q_start, path in zip(starts, together):
        alone = cartesian_path(pourer.kin, poses, np.linspace(0, 2, 5), q_start,
                               pourer.collision, pourer.tool)
        assert path.fraction == alone.fraction and path.stop == alone.stop
        assert np.allclose(path.q, alone.q, rtol=0, atol=1e-9)
