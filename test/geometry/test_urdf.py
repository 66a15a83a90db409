"""The URDF generator: the cell's URDF read back by an independent parser (urdf_parser_py)
has the tree's links, joints, origins and the YAML's limits."""
import math

import numpy as np
import pytest

from tams_pour.geometry.urdf import urdf_from_tree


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
