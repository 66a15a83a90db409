"""The robot model (trees of links and joints) and its URDF, checked against the YAML numbers
and against an independent URDF parser (urdf_parser_py)."""
import math

import numpy as np
import pytest

from tams_pour.core.robot_model import Joint, Link, Origin, Tree
from tams_pour.core.urdf import urdf_from_tree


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


def test_the_cell_urdf_reads_back_with_urdf_parser_py(tree, cell):
    from urdf_parser_py.urdf import URDF
    robot = URDF.from_xml_string(urdf_from_tree(tree))
    assert {link.name for link in robot.links} == {link.name for link in tree.links}
    joints = {j.name: j for j in robot.joints}
    for joint in tree.joints:
        parsed = joints[joint.name]
        assert (parsed.parent, parsed.child) == (joint.parent, joint.child)
        assert np.allclose(parsed.origin.xyz, joint.origin.xyz, atol=1e-9)
        assert np.allclose(parsed.origin.rpy, joint.origin.rpy, atol=1e-9)
    # the table top stands where config/cell.yaml puts it: 0.78 m above the world
    world2table = tree.fixed_transform(cell.world_frame, cell.table.frame)
    assert world2table[2, 3] == pytest.approx(0.78)
    # the UR5 joints carry the limits of the YAML
    pan = joints[cell.joint_names[0]]
    assert pan.limit.upper == pytest.approx(2 * math.pi)
    assert pan.limit.velocity == pytest.approx(math.pi)
