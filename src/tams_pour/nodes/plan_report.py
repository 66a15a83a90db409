"""Plan every valid motion offline and report the human-timeline fidelity (thesis 7.3.1).

    rosrun tams_pour plan_report --trajectories F [--kernels 20] [--acceleration 3.0]
                                 [--rotation-choice best|first] [--jerk scaling|total]
                                 [--limit N] [--json F]

For each valid motion: is there a complete plan for the cell (rotation search, IK, Cartesian
path, approach and return under the constraints), the duration ratio robot/human of the pour
the least ratio the limits allow on the planned path (a bound: the arm no faster than its
velocity and acceleration limits admit at any point) and the time-synchronised deviation of the
bottle mouth. ``--acceleration`` (rad/s^2) sets the
joint acceleration limit for planning and checking (default: the cell's, 3.0; the thesis text
states no value; the jerk limit scales along). Prints the medians per configuration and
overall. No master.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from .. import cli
from ..cell.config import ArmLimits, load_cell
from ..files import write_text_atomic
from ..planning.parameters import ROTATION_CHOICES, PourParameters
from ..planning.pourer import PlanningError, Pourer
from ..planning.timing import JERK_SCOPES

FITS = 1.05         # the goal: within 5 % of the human's duration


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='plan_report', description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', type=cli.existing_file, required=True)
    parser.add_argument('--kernels', type=cli.count(0), default=20)
    parser.add_argument('--acceleration', type=cli.positive, default=None,
                        help='rad/s^2, every joint')
    parser.add_argument('--limit', type=cli.count(0), default=0,
                        help='only the first N valid motions (0: all)')
    parser.add_argument('--rotation-choice', choices=ROTATION_CHOICES, default='best',
                        help='best: the rotation timed closest to the human; first: the '
                             'thesis order (~planner/rotation_choice)')
    parser.add_argument('--jerk', choices=JERK_SCOPES, default='scaling',
                        help="what the jerk limit bounds: the time scaling's own jerk or all "
                             'of it (~planner/jerk)')
    parser.add_argument('--json', type=cli.output_file, default=None)
    args = parser.parse_args(argv)
    cli.interruptible('plan_report', lambda: report(args))


def report(args: argparse.Namespace) -> None:
    from ..ros.motion_msgs import load_motions
    cell = load_cell()
    if args.acceleration:
        base = cell.limits
        factor = args.acceleration / float(base.acceleration.max())
        cell = replace(cell, limits=ArmLimits(base.lower, base.upper, base.velocity,
                                              np.full(6, args.acceleration), base.jerk * factor,
                                              base.effort))
    pourer = Pourer(cell)
    q0 = cell.named_states['pour_default']
    valid = [m for m in load_motions(args.trajectories) if m.meta.valid]
    if args.limit:
        valid = valid[:args.limit]
    params = PourParameters(kernels=args.kernels, rotation_choice=args.rotation_choice,
                            jerk=args.jerk)
    rows = []
    for k, m in enumerate(valid, 1):
        t0 = time.perf_counter()
        row = {'motion': m.meta.id, 'configuration': m.meta.configuration}
        try:
            plan = pourer.plan(m, q0, params)
            f = plan.fidelity
            row.update(planned=True, duration_ratio=f.duration_ratio, ratio_bound=f.ratio_bound,
                       deviation_median=f.deviation_median, deviation_max=f.deviation_max,
                       jerk_share=f.jerk_share, rotation_deg=float(np.degrees(plan.rotation)),
                       seconds=time.perf_counter() - t0)
        except (PlanningError, ValueError) as err:
            row.update(planned=False, reason=str(err)[:200], seconds=time.perf_counter() - t0)
        rows.append(row)
        print(f'\rplan_report: {k}/{len(valid)}', end='', flush=True, file=sys.stderr)
    print(file=sys.stderr)
    if args.json:
        write_text_atomic(args.json, json.dumps(rows, indent=1) + '\n')
    acc = float(cell.limits.acceleration.max())
    print(f'{len(valid)} valid motions, {args.kernels} kernels, acceleration limit {acc:g} '
          f'rad/s^2, rotation choice {args.rotation_choice}, jerk limit on the {args.jerk}')
    print('ratio: robot/human pour duration; bound: the least ratio the limits allow on the '
          'planned path;')
    print(f'"fits": motions whose bound is <= {FITS:g}, i.e. where the limits allow keeping '
          'the human timeline, with their medians')
    print('r/b: the median of ratio / bound per motion; jerk: the largest joint jerk of the '
          'timed pour / the limit (median)')
    print(f'{"config":>6} {"motions":>7} {"planned":>7} {"ratio":>6} {"bound":>6} {"r/b":>6} '
          f'{"dev mm":>7} {"jerk":>5} {"plan s":>6} {"fits":>5} {"ratio":>6} {"dev mm":>7}')
    for config in sorted({r['configuration'] for r in rows}) + ['all']:
        sel = [r for r in rows if config == 'all' or r['configuration'] == config]
        ok = [r for r in sel if r['planned']]
        if not ok:
            print(f'{config:>6} {len(sel):>7} {0:>7}')
            continue
        fits = [r for r in ok if r['ratio_bound'] <= FITS]
        tail = (f'{len(fits):>5} {median(fits, "duration_ratio"):>6.3f} '
                f'{median(fits, "deviation_median") * 1000:>7.1f}' if fits else f'{0:>5}')
        over = float(np.median([r['duration_ratio'] / r['ratio_bound'] for r in ok]))
        print(f'{config:>6} {len(sel):>7} {len(ok):>7} {median(ok, "duration_ratio"):>6.3f} '
              f'{median(ok, "ratio_bound"):>6.3f} {over:>6.3f} '
              f'{median(ok, "deviation_median") * 1000:>7.1f} {median(ok, "jerk_share"):>5.2f} '
              f'{median(sel, "seconds"):>6.2f} {tail}')


def median(rows: list, key: str) -> float:
    return float(np.median([r[key] for r in rows]))
