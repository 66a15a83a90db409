"""IK throughput: our compiled UR5 IK against the C++ ``ur-analytic-ik`` called per pose.

Both solve the same 10,000 random reachable poses (DH frame 6 in the DH base, which is what
ur-analytic-ik works in); the solution sets are compared first, then timed in this process.

    ./env.sh python3 bench/ik.py [--poses 10000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from ur_analytic_ik import ur5 as reference

from tams_pour.arm.kinematics import UR5Kinematics
from tams_pour.cell.config import load_cell


def same_solution_sets(ours: np.ndarray, count: np.ndarray, theirs: list) -> int:
    """Number of poses whose solution sets differ (angles compared modulo 2 pi)."""
    bad = 0
    for i, ref in enumerate(theirs):
        ref = np.array(ref).reshape(-1, 6)
        mine = ours[i, :count[i]]
        if len(ref) != len(mine):
            bad += 1
            continue
        for r in ref:
            d = np.abs(np.angle(np.exp(1j * (mine - r))))
            if not np.any(np.all(d < 1e-6, axis=1)):
                bad += 1
                break
    return bad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--poses', type=int, default=10000)
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    cell = load_cell()
    kin = UR5Kinematics.from_cell(cell)
    rng = np.random.default_rng(0)
    q = rng.uniform(cell.limits.lower, cell.limits.upper, (args.poses, 6))
    # DH base -> DH frame 6 (= ur5_base -> ur5_tool0), the frames ur-analytic-ik uses
    T06 = kin._dh2base @ kin.fk(q, 'ur5_tool0')
    base_poses = kin.fk(q, 'ur5_tool0')

    theirs = [reference.inverse_kinematics(T) for T in T06]
    ours = kin.ik(base_poses, 'ur5_tool0')
    differ = same_solution_sets(ours.q, ours.count, theirs)
    print(f'solution sets: {args.poses - differ}/{args.poses} poses identical '
          f'({int(ours.count.sum())} solutions in all)')
    if differ:
        raise SystemExit(f'{differ} poses differ: not timing different computations')

    def best(fn) -> float:
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    t_ref = best(lambda: [reference.inverse_kinematics(T) for T in T06])
    t_ours = best(lambda: kin.ik(base_poses, 'ur5_tool0'))
    n = args.poses
    print(f'ur-analytic-ik (C++, per pose):      {t_ref / n * 1e6:7.2f} us/pose '
          f'{n / t_ref:10.0f} poses/s')
    print(f'tams_pour UR5Kinematics.ik:          {t_ours / n * 1e6:7.2f} us/pose '
          f'{n / t_ours:10.0f} poses/s  (normalised, deduplicated, sorted)')
    print(f'ratio ours/ur-analytic-ik throughput: {t_ref / t_ours:.2f}x')


if __name__ == '__main__':
    main()
