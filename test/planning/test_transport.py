"""Joint-space transport planning: edges, the straight line, RRT-Connect around an obstacle."""
import numpy as np

from tams_pour.planning.safety import Deadline
from tams_pour.planning.transport import edge, rrt_connect, shortcut, straight_path


def box_free(q):
    """A wall: joints 0 and 1 may not both be within 0.4 rad of 0 (a square obstacle); True
    when no state of the path q (m, 6) is in it."""
    q = np.atleast_2d(q)
    return not np.any((np.abs(q[:, 0]) < 0.4) & (np.abs(q[:, 1]) < 0.4))


def test_edges_are_fine_enough_and_end_exactly():
    a, b = np.zeros(6), np.array([0.5, -0.1, 0, 0, 0, 0.2])
    states = edge(a, b)
    assert np.array_equal(states[0], a) and np.array_equal(states[-1], b)
    assert np.abs(np.diff(states, axis=0)).max() <= 0.02 + 1e-12


def test_rrt_connect_goes_around_what_the_straight_line_hits():
    a = np.array([-1.0, 0.0, 0, 0, 0, 0])
    b = np.array([1.0, 0.0, 0, 0, 0, 0])
    assert straight_path(a, b, box_free) is None
    rng = np.random.default_rng(3)
    path = rrt_connect(a, b, box_free, np.full(6, -2.0), np.full(6, 2.0), rng, Deadline.never())
    assert path is not None
    assert np.array_equal(path[0], a) and np.array_equal(path[-1], b)
    for p, q in zip(path[:-1], path[1:]):                     # every edge is free
        assert box_free(edge(p, q))
    # the same generator state gives the same path
    again = rrt_connect(a, b, box_free, np.full(6, -2.0), np.full(6, 2.0),
                        np.random.default_rng(3), Deadline.never())
    assert all(np.array_equal(p, q) for p, q in zip(path, again))


def test_shortcut_keeps_the_ends_and_drops_needless_vertices():
    path = [np.zeros(6) + k * 0.1 for k in range(6)]          # a straight line, in pieces
    short = shortcut(path, lambda q: True,
                     np.random.default_rng(0))
    assert np.array_equal(short[0], path[0]) and np.array_equal(short[-1], path[-1])
    assert len(short) < len(path)
