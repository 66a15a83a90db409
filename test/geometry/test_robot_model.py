"""The robot model: trees of links and joints, their fixed transforms and refusals."""
import math

import numpy as np
import pytest

from tams_pour.geometry.robot_model import Joint, Link, Origin, Tree


def small_tree():
    return Tree('t', (Link('a'), Link('b'), Link('c'), Link('d')), (
        Joint('ab', 'fixed', 'a', 'b', Origin((1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2))),
        Joint('bc', 'fixed', 'b', 'c', Origin((0.0, 2.0, 0.0), (0.0, 0.0, 0.0))),
        Joint('ad', 'fixed', 'a', 'd', Origin((0.0, 0.0, 3.0), (0.0, 0.0, 0.0)))))


def test_fixed_transforms_compose_up_and_down_the_tree():
    tree = small_tree()
    # a -> c: 1 m along x, turn 90 deg about z, then 2 m along the new y (= -x of a)
    a2c = tree.fixed_transform('a', 'c')
    assert np.allclose(a2c[:3, 3], [1.0 - 2.0, 0.0, 0.0])
    assert np.allclose(a2c[:3, 0], [0, 1, 0])
    # d -> c goes up to a and down again: d is 3 m above a
    d2c = tree.fixed_transform('d', 'c')
    assert np.allclose(d2c[:3, 3], [-1.0, 0.0, -3.0])
    assert [j.name for j in tree.chain('a', 'c')] == ['ab', 'bc']
    with pytest.raises(ValueError, match='not below'):
        tree.chain('c', 'a')


def test_a_tree_with_two_roots_or_a_missing_link_is_refused():
    with pytest.raises(ValueError, match='single root'):
        Tree('t', (Link('a'), Link('b')), ())
    with pytest.raises(ValueError, match='unknown link'):
        Tree('t', (Link('a'),), (Joint('ax', 'fixed', 'a', 'x', Origin((0, 0, 0), (0, 0, 0))),))
