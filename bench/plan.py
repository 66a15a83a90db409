"""Planning time: one complete pour, a pick and a place, and a full 360 deg scan, against
baselines in the same run.

    ./env.sh python3 bench/plan.py [--motions 10] [--step 1] [--repeat 3] [--profile 25]

Prints the median time to plan one complete pour (rotation choice, IK, Cartesian path,
collision checks, TOPP-RA timing, approach and return; ``--rotation-choice``, default the
planner's ``best``) over the first valid motions of the demo data set, with TOPP-RA's passes
compiled (the planner's default) and by the ``toppra`` library (the baseline), their ratio and
how far the two sets of plans differ; the same plans with the rack's bottles standing (the
obstacles of a serve); the median time to plan a pick from the rack and a place back
(``--repeat`` of each slot, :mod:`tams_pour.planning.handling`), straight moves timed by the
compiled passes and by ``toppra``; the time of a 360 deg
reachability scan of one motion with our compiled IK, and the same scan with the C++
``ur-analytic-ik`` called once per pose as the IK (the baseline), with their ratio. Both
scans run in this process on the same motion and give the same result. ``--profile N`` also
prints the N functions with the most own time (cProfile) of the plans and of our scan, to see
where the time goes before optimising.
"""
from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import pstats
import statistics
import time

import numpy as np
from ur_analytic_ik import ur5 as reference

from tams_pour.arm.ik import arrange_branches
from tams_pour.arm.kinematics import UR5Kinematics
from tams_pour.cell.config import load_cell
from tams_pour.cell.rack import load_rack
from tams_pour.planning.handling import BottleHandler, HandlingParameters, standing_bottles
from tams_pour.planning.parameters import PourParameters
from tams_pour.planning.pourer import PlanningError, Pourer
from tams_pour.planning.reachability import scan_rotations
from tams_pour.ros.motion_msgs import load_motions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class PerPoseIK(UR5Kinematics):
    """Our kinematics with the IK replaced by ur-analytic-ik, one call per pose."""

    def ik(self, base2link, link='s_model_tool0', seed=None):
        poses = np.asarray(base2link, dtype=float).reshape(-1, 4, 4)
        n = len(poses)
        seeds = np.zeros((n, 6)) if seed is None else np.broadcast_to(seed, (n, 6))
        T06 = self._dh2base @ poses @ np.linalg.inv(self.flange2link(link))
        q = np.zeros((n, 8, 6))
        valid = np.zeros((n, 8), dtype=bool)
        for i, T in enumerate(T06):
            sols = np.array(reference.inverse_kinematics(T)).reshape(-1, 6)
            q[i, :len(sols)] = sols
            valid[i, :len(sols)] = True
        # the same normalisation, deduplication and order as ours
        return arrange_branches(q, valid, np.where(valid.any(axis=1), 0, 2), seeds, self.limits)


@contextlib.contextmanager
def profiled(what: str, top: int):
    """cProfile around the block; prints the ``top`` entries by own time (0: no profiling)."""
    if not top:
        yield
        return
    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        print(f'-- profile of {what}: {top} functions with the most own time')
        pstats.Stats(profile).sort_stats('tottime').print_stats(top)


def plan_all(pourer: Pourer, motions: list, q0, params: PourParameters) -> dict:
    """motion id -> (seconds, plan) of every motion that plans."""
    out = {}
    for m in motions:
        t0 = time.perf_counter()
        try:
            plan = pourer.plan(m, q0, params)
        except PlanningError:
            continue
        out[m.meta.id] = (time.perf_counter() - t0, plan)
    return out


def handling_times(cell, q0, topp: str, repeat: int) -> tuple[list, list]:
    """Seconds of every pick (from q0) and place (back, from the pick's end) of each slot."""
    rack = load_rack(cell)
    handler = BottleHandler(cell, rack)
    params = HandlingParameters(topp=topp)
    picks, places = [], []
    for slot in rack.slots:
        for _ in range(repeat):
            handler.set_occupied([s.name for s in rack.slots])
            pick = handler.pick(slot.name, q0, params)
            handler.set_occupied([s.name for s in rack.slots if s is not slot])
            place = handler.place(slot.name, pick.end_state, params)
            picks.append(pick.planning_time)
            places.append(place.planning_time)
    return picks, places


def median_time(run: dict) -> float:
    return statistics.median(t for t, _ in run.values())


def differences(reference: dict, other: dict) -> str:
    """How far two runs' plans are apart: the same motions planned, the same rotation, the
    joint paths and the duration ratios."""
    common = sorted(set(reference) & set(other))
    rotation = sum(reference[k][1].rotation == other[k][1].rotation for k in common)
    joints, ratio = 0.0, 0.0
    for k in common:
        a, b = reference[k][1], other[k][1]
        if len(a.trajectory.q) == len(b.trajectory.q):
            joints = max(joints, float(np.abs(a.trajectory.q - b.trajectory.q).max()))
        else:
            joints = float('inf')
        ratio = max(ratio, abs(a.fidelity.duration_ratio - b.fidelity.duration_ratio))
    return (f'planned: {len(reference)} and {len(other)} motions; same rotation {rotation} of '
            f'{len(common)}; joint paths at most {joints:.2e} rad apart; duration ratios at '
            f'most {ratio:.2e} apart')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', default=os.path.join(ROOT, '.cache', 'trajectories.bag'))
    parser.add_argument('--motions', type=int, default=10)
    parser.add_argument('--step', type=float, default=1.0)
    parser.add_argument('--profile', type=int, default=0, metavar='N',
                        help='print the N functions with the most own time (cProfile)')
    parser.add_argument('--rotation-choice', choices=('best', 'first'), default='best')
    parser.add_argument('--repeat', type=int, default=3,
                        help='scans of ours, the median reported (the baseline scans once)')
    args = parser.parse_args()
    cell = load_cell()
    q0 = cell.named_states['pour_default']
    valid = [m for m in load_motions(args.trajectories) if m.meta.valid][:args.motions]
    pourer = Pourer(cell)
    runs = {}
    for topp in ('toppra', 'compiled'):
        params = PourParameters(rotation_choice=args.rotation_choice, topp=topp)
        with profiled(f'{len(valid)} complete pour plans, TOPP-RA {topp}', args.profile):
            runs[topp] = plan_all(pourer, valid, q0, params)
        times = [t for t, _ in runs[topp].values()]
        print(f'complete pour plans, TOPP-RA {topp}: {len(times)} of {len(valid)} motions, '
              f'median {statistics.median(times):.3f} s (min {min(times):.3f}, '
              f'max {max(times):.3f})')
    print(f'ratio toppra / compiled (medians): '
          f'{median_time(runs["toppra"]) / median_time(runs["compiled"]):.2f}; '
          f'{differences(runs["toppra"], runs["compiled"])}')
    standing = Pourer(cell)
    standing.set_standing(standing_bottles(load_rack(cell).slots))
    runs['rack'] = plan_all(standing, valid, q0, PourParameters(
        rotation_choice=args.rotation_choice))
    times = [t for t, _ in runs['rack'].values()]
    print(f'complete pour plans with the rack\'s bottles standing: {len(times)} of '
          f'{len(valid)} motions, median {statistics.median(times):.3f} s; ratio to without: '
          f'{median_time(runs["rack"]) / median_time(runs["compiled"]):.2f}; '
          f'{differences(runs["compiled"], runs["rack"])}')
    handling = {topp: handling_times(cell, q0, topp, args.repeat)
                for topp in ('toppra', 'compiled')}
    for topp, (picks, places) in handling.items():
        print(f'pick and place plans, straight moves by TOPP-RA {topp}: pick median '
              f'{statistics.median(picks):.3f} s (max {max(picks):.3f}), place median '
              f'{statistics.median(places):.3f} s (max {max(places):.3f}), '
              f'{len(picks)} of each')
    ratio = [statistics.median(handling['toppra'][k]) / statistics.median(handling['compiled'][k])
             for k in (0, 1)]
    print(f'ratio toppra / compiled (medians): pick {ratio[0]:.2f}, place {ratio[1]:.2f}')
    motion = valid[0]
    scans = []
    with profiled('the 360 deg scan', args.profile):
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            ours = scan_rotations(pourer, motion, q0, PourParameters(), args.step)
            scans.append(time.perf_counter() - t0)
    t_ours = statistics.median(scans)
    baseline = Pourer(cell)
    baseline.kin = PerPoseIK(baseline.tree, cell.joint_names, cell.dh, cell.limits,
                             cell.base_frame, cell.prefix + 'base', cell.prefix + 'tool0')
    baseline.collision.kin = baseline.kin
    t0 = time.perf_counter()
    theirs = scan_rotations(baseline, motion, q0, PourParameters(), args.step)
    t_theirs = time.perf_counter() - t0
    same = all(abs(a.completion - b.completion) < 1e-9 and a.reachable == b.reachable
               for a, b in zip(ours.results, theirs.results))
    n = len(ours.results)
    print(f'360 deg scan of motion {motion.meta.id} ({n} rotations, step {args.step} deg): '
          f'our IK {t_ours:.2f} s (median of {len(scans)}: '
          f'{", ".join(f"{x:.2f}" for x in scans)}), ur-analytic-ik per pose {t_theirs:.2f} s, '
          f'ratio {t_theirs / t_ours:.2f}; same result: {same} '
          f'(average {ours.average:.2%}, best {ours.best:.2%})')


if __name__ == '__main__':
    main()
