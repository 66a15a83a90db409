"""Each numba kernel of the arm (the IK, the FK, the collision scan) against its own source
interpreted (test/kernel_reference.py), on the arguments of a small real workload: IK of poses
near a free state (also through the parallel path), the frames of every link, the scan of
paths through free and colliding states, the branch arrangement of another solver's
branches."""
import numpy as np
from kernel_reference import assert_every_kernel_checked

from tams_pour.arm import collision_kernels, ik, kinematics

#: a free state away from pour_default's wrist singularity (test_cartesian's)
FREE = np.array([0.0, -2.0, -1.8, -0.9, 1.57, 0.0])
MODULES = (ik, kinematics, collision_kernels)


def workload(pourer, q0):
    kin, collision = pourer.kin, pourer.collision
    rng = np.random.default_rng(3)
    q = q0 + rng.normal(0, 0.3, (6, 6))
    poses = kin.fk(q, pourer.tool)
    kin.ik(poses, pourer.tool, seed=q0)                           # _solve_range
    kin.fk_all(q[:2], [pourer.cell.prefix + 'forearm_link', pourer.tool])  # _fk_many
    # the parallel paths, called small (they run from PARALLEL_* poses and states)
    dh = kin.dh
    pre, post = kin._dh2base, np.linalg.inv(kin.flange2link(pourer.tool))
    d = np.array([dh.d1, 0.0, 0.0, dh.d4, dh.d5, dh.d6])
    a = np.array([0.0, dh.a2, dh.a3, 0.0, 0.0, 0.0])
    lower, upper = np.asarray(kin.limits.lower), np.asarray(kin.limits.upper)
    out, count, reason = np.empty((6, 8, 6)), np.zeros(6, np.int64), np.zeros(6, np.int64)
    ik._solve_parallel(poses, pre, post, q, d, a, lower, upper, out, count, reason, 2)
    branches = np.repeat(q[:, None], 8, axis=1)
    ik.arrange_branches(branches, np.ones((6, 8), bool), np.zeros(6, np.int64), q,
                        kin.limits)
    collided = np.array([0.0, -0.5, 2.6, 0.0, 0.0, 0.0])   # the forearm folded onto the arm
    paths = [np.linspace(q0, q0 + 0.2, 12), np.linspace(q0, collided, 12)]
    collision.first_collisions(paths)                             # scan_paths
    # the segment distance of crossing and of parallel segments (inlined in the scan)
    for ends in ((0, 0, 0, 1, 0, 0, 0.5, -1, 0.2, 0.5, 1, 0.2),
                 (0, 0, 0, 1, 0, 0, 0, 0.1, 0, 1, 0.1, 0)):
        collision_kernels._segment_distance(*map(float, ends))
    m = collision._compiled()
    both = np.concatenate(paths)
    hits = np.empty(2, np.int64)
    collision_kernels.scan_parallel(both, np.array([0, 12, 24]), m.root, m.parent, m.origin,
                                    m.axis, m.joint, m.link, m.ends, m.radius, m.kind, m.first,
                                    m.second, m.threshold, m.cylinders, 4, hits, 2)


def test_every_arm_kernel_equals_its_interpreted_source(pourer):
    assert_every_kernel_checked(MODULES, workload, pourer, FREE)
