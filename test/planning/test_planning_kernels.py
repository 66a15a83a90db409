"""Each numba kernel of the planner (the Cartesian path's branch following, the rotations'
stacked products) against its own source interpreted (test/kernel_reference.py), on the
arguments of a small real workload: every IK start of a short line followed, and the turns
of a few rotations, the pour of a fast line timed (TOPP-RA's passes) and its duration bound."""
import numpy as np
from kernel_reference import assert_every_kernel_checked

from tams_pour.geometry.transforms import rotation_z
from tams_pour.planning import cartesian, rotation_search, timing, topp_kernels

#: a free state away from pour_default's wrist singularity (test_cartesian's)
FREE = np.array([0.0, -2.0, -1.8, -0.9, 1.57, 0.0])
MODULES = (cartesian, rotation_search, topp_kernels)


def workload(pourer, q0):
    start = pourer.kin.fk(q0, pourer.tool)
    poses = np.tile(start, (5, 1, 1))
    poses[:, :3, 3] += np.linspace(0, 1, 5)[:, None] * np.array([0.05, 0.08, 0.0])
    starts = pourer.kin.ik(poses[0], pourer.tool, seed=q0).solutions(0)
    cartesian.cartesian_paths(pourer.kin, poses, np.linspace(0, 2, 5), starts,
                              pourer.collision, pourer.tool)
    turns = np.stack([rotation_z(a) for a in (0.0, 0.4, -0.4)])
    rotation_search._turned(turns, poses)
    s = np.linspace(0.0, 1.0, 121)
    line = np.outer(s, [2.0, -0.5, 0.3, 0.0, 0.8, 1.0])     # faster than the limits allow
    timing.follow_timeline(s, line, pourer.cell.limits)
    timing.duration_bound(s, line, pourer.cell.limits)


def test_every_planning_kernel_equals_its_interpreted_source(pourer):
    assert_every_kernel_checked(MODULES, workload, pourer, FREE)
