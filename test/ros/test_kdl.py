"""Our FK equals KDL's FK of the generated URDF chain (KDL tree built from urdf_parser_py)."""
import numpy as np
import pytest

from tams_pour.geometry.urdf import urdf_from_tree
from tams_pour.ros.kdl import chain_from_urdf, fk_kdl

rng = np.random.default_rng(3)


@pytest.mark.parametrize('tip', ['ur5_wrist_2_link', 'ur5_ee_link', 'ur5_tool0', 's_model_tool0'])
def test_fk_equals_kdl(cell, tree, kin, tip):
    chain = chain_from_urdf(urdf_from_tree(tree), 'ur5_base_link', tip)
    n = chain.getNrOfJoints()
    for q in rng.uniform(cell.limits.lower, cell.limits.upper, (300, 6)):
        assert np.abs(fk_kdl(chain, q[:n]) - kin.fk(q, tip)).max() < 1e-9


def test_fk_in_the_world_frame_equals_kdl(tree, kin):
    chain = chain_from_urdf(urdf_from_tree(tree), 'world', 's_model_tool0')
    world2base = tree.fixed_transform('world', 'ur5_base_link')
    q = np.array([0.1, -2.0, -2.2, 1.4, 0.3, -0.2])
    assert np.abs(fk_kdl(chain, q) - world2base @ kin.fk(q)).max() < 1e-9
