"""The planner's duration bound against TOPP-RA (the maintained ``toppra``) on the same paths.

    ./env.sh python3 bench/timing_bound.py [--motions 10] [--acceleration 3]

For the first valid motions of the demo data set this plans each pour, takes the checked joint
path q(s) of its pour segment (s: the human's clock) and compares, as ratios to the human's
duration:

- ``bound``: :func:`tams_pour.planning.timing.duration_bound`, the yardstick plan_report prints
  (rest to rest within the velocity and acceleration limits, the clock never ahead of the
  human's at any pose; jerk and reserves left out);
- ``toppra free``: TOPP-RA's time-optimal parameterisation of the same path with the same
  joint velocity and acceleration limits, rest to rest, allowed to run ahead of the human;
- ``toppra paced``: the same with the human clock as a seventh coordinate q7(s) = s of
  velocity bound 1, i.e. never faster than the person along the path (so never catching up);
- ``planned``: what the planner's timing achieved.

Both TOPP-RA problems run in this process on the same spline of the path; the time each takes
is printed. TOPP-RA's discretisation is conservative, so its free duration approaches the true
optimum from above as ``--grid`` gets finer; the bound should be just below it.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import replace

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from tams_pour.cell.config import ArmLimits, load_cell
from tams_pour.planning.pourer import PlanningError, Pourer
from tams_pour.planning.timing import duration_bound
from tams_pour.ros.motion_msgs import load_motions

GRID_STEP = 0.002           # s of human time between TOPP-RA's grid points (--grid)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def toppra_duration(s: np.ndarray, q: np.ndarray, limits: ArmLimits, human_pace: bool) -> float:
    """Time-optimal rest-to-rest duration (s) of the path q (n, 6) at human times s (n,)."""
    s = s - s[0]
    keep = np.concatenate([[True], np.diff(s) > 1e-9])       # the spline needs increasing s
    s, q = s[keep], q[keep]
    velocity, acceleration = limits.velocity, limits.acceleration
    if human_pace:                                           # q7(s) = s, |q7'| <= 1
        q = np.column_stack([q, s])
        velocity = np.append(velocity, 1.0)
        acceleration = np.append(acceleration, 1e3)          # no bound that matters
    path = toppra.SplineInterpolator(s, q)
    constraints = [toppra.constraint.JointVelocityConstraint(
                       np.column_stack([-velocity, velocity])),
                   toppra.constraint.JointAccelerationConstraint(
                       np.column_stack([-acceleration, acceleration]),
                       discretization_scheme=toppra.constraint.DiscretizationType.Interpolation)]
    grid = np.linspace(0, s[-1], max(400, int(s[-1] / GRID_STEP)))
    algorithm = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid,
                                        parametrizer='ParametrizeConstAccel')
    trajectory = algorithm.compute_trajectory(0, 0)
    if trajectory is None:
        raise PlanningError('TOPP-RA found no parameterisation')
    return float(trajectory.duration)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', default=os.path.join(ROOT, '.cache', 'trajectories.bag'))
    parser.add_argument('--motions', type=int, default=10)
    parser.add_argument('--acceleration', type=float, default=0.0,
                        help='rad/s^2 for every joint (0: the cell\'s)')
    parser.add_argument('--grid', type=float, default=GRID_STEP,
                        help='s of human time between TOPP-RA grid points')
    args = parser.parse_args()
    globals()['GRID_STEP'] = args.grid
    cell = load_cell()
    if args.acceleration > 0:
        cell = replace(cell, limits=replace(cell.limits,
                                            acceleration=np.full(6, args.acceleration)))
    q0 = cell.named_states['pour_default']
    pourer = Pourer(cell)
    rows, times = [], {'bound': [], 'free': [], 'paced': []}
    print(f'{"motion":>6} {"bound":>7} {"toppra free":>12} {"toppra paced":>13} {"planned":>8}')
    for motion in [m for m in load_motions(args.trajectories) if m.meta.valid][:args.motions]:
        try:
            plan = pourer.plan(motion, q0)
        except PlanningError as err:
            print(f'{motion.meta.id:>6} not planned: {err}')
            continue
        s, q, _ = plan.cartesian.at_sources()
        human = float(s[-1] - s[0])
        values = {}
        for name, function, extra in (('bound', duration_bound, ()),
                                      ('free', toppra_duration, (False,)),
                                      ('paced', toppra_duration, (True,))):
            t0 = time.perf_counter()
            values[name] = function(s, q, cell.limits, *extra) / human
            times[name].append(time.perf_counter() - t0)
        values['planned'] = plan.fidelity.duration_ratio
        rows.append(values)
        print(f'{motion.meta.id:>6} {values["bound"]:7.3f} {values["free"]:12.3f} '
              f'{values["paced"]:13.3f} {values["planned"]:8.3f}')
    if not rows:
        return
    median = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    gap = statistics.median(r['free'] / r['bound'] for r in rows)
    pace = statistics.median(r['paced'] / r['free'] for r in rows)
    print(f'median ratios to the human duration: bound {median["bound"]:.3f}, TOPP-RA free '
          f'{median["free"]:.3f}, TOPP-RA never faster than the human {median["paced"]:.3f}, '
          f'planned {median["planned"]:.3f}')
    print(f'TOPP-RA free / bound {gap:.4f} (TOPP-RA approaches the optimum from above as its '
          f'grid gets finer, --grid); never faster than the human / free {pace:.3f}')
    print(f'time per path: bound {statistics.median(times["bound"]) * 1000:.1f} ms, TOPP-RA '
          f'{statistics.median(times["free"]) * 1000:.1f} ms / '
          f'{statistics.median(times["paced"]) * 1000:.1f} ms (median)')


if __name__ == '__main__':
    main()
