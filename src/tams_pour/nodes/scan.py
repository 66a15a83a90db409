"""Reachability scan of motions around the glass (thesis 7.3, figs. 7.10-7.12), no master.

    rosrun tams_pour scan --trajectories F --id 12 [--step 1] [--kernels 20] --out DIR
    rosrun tams_pour scan --trajectories F --all [--step 10] --out DIR

One motion: every rotation 0-359 deg, the first pose reachable or not and the plan completion;
writes scan_<id>.json and scan_<id>.png (top view: green poses in the plan, red not, grey where
the first pose is out of reach, like fig. 7.12) and prints the average and best completion.
``--all``: the best and average completion of every valid motion, scan_all.json and the
histograms of fig. 7.10 (scan_histograms.png).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from .. import cli
from ..cell.config import load_cell
from ..files import write_text_atomic
from ..geometry.transforms import rotation_z
from ..planning.parameters import PourParameters
from ..planning.pourer import Pourer
from ..planning.reachability import scan_rotations


def scan_figure(scan, glass_radius: float, title: str):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.add_patch(Circle((0, 0), glass_radius, color='tab:blue', alpha=0.3))
    xy = np.column_stack([scan.path_xy, np.zeros(len(scan.path_xy))])
    for r in scan.results:
        turned = (rotation_z(r.angle)[:3, :3] @ xy.T).T[:, :2]
        if not r.reachable:
            ax.scatter(*turned.T, s=0.3, color='0.7')
            continue
        ax.scatter(*turned[r.achieved].T, s=0.3, color='tab:green')
        ax.scatter(*turned[~r.achieved].T, s=0.3, color='tab:red')
    ax.set_aspect('equal')
    ax.set_xlabel('x (m, glass frame)')
    ax.set_ylabel('y (m, glass frame)')
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    from matplotlib.lines import Line2D
    dot = dict(marker='o', linestyle='', markersize=5)
    ax.legend(handles=[Line2D([], [], color='tab:green', label='planned (Cartesian path reached)',
                              **dot),
                       Line2D([], [], color='tab:red', label='not reached in a reachable rotation',
                              **dot),
                       Line2D([], [], color='0.7', label='rotation unreachable (first pose)',
                              **dot),
                       Line2D([], [], color='tab:blue', alpha=0.3, label='glass', **dot)],
              loc='upper right', fontsize=8)
    fig.tight_layout()
    return fig


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='scan', description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', type=cli.existing_file, required=True)
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--id', type=cli.count(0), help='one motion')
    group.add_argument('--all', action='store_true', help='every valid motion')
    parser.add_argument('--step', type=cli.in_range(0.0, 360.0), default=None,
                        help='rotation step, deg in (0, 360] (1 for one motion, 10 for --all)')
    parser.add_argument('--kernels', type=cli.count(0), default=20,
                        help='smoothing (0: original)')
    parser.add_argument('--out', type=cli.output_folder, required=True,
                        help='folder for the JSON and PNG files')
    args = parser.parse_args(argv)
    cli.interruptible('scan', lambda: run(args))


def run(args: argparse.Namespace) -> None:
    from .. import plots
    from ..ros.bag_io import BagError
    from ..ros.motion_msgs import load_motions
    try:
        motions = {m.meta.id: m for m in load_motions(args.trajectories)}
    except BagError as err:
        sys.exit(f'scan: {err}')
    cell = load_cell()
    pourer = Pourer(cell)
    q0 = cell.named_states['pour_default']
    params = PourParameters(kernels=args.kernels)
    glass_radius = cell.glass.outer_radius
    if args.id is not None:
        if args.id not in motions:
            sys.exit(f'scan: unknown motion id {args.id}')
        step = args.step or 1.0
        started = time.time()
        scan = scan_rotations(pourer, motions[args.id], q0, params, step,
                              progress=lambda d, n: print(f'\rscan: {d}/{n} rotations', end='',
                                                          flush=True))
        print()
        name = f'scan_{args.id}'
        write_text_atomic(os.path.join(args.out, name + '.json'),
                          json.dumps(scan.to_json(), indent=1) + '\n')
        fig = scan_figure(scan, glass_radius,
                          f'motion {args.id}, {args.kernels} kernels: average '
                          f'{scan.average:.2%}, best {scan.best:.2%} '
                          f'({len(scan.reachable)}/{len(scan.results)} rotations reachable)')
        plots.save(fig, os.path.join(args.out, name + '.png'))
        print(f'scan: motion {args.id} ({args.kernels} kernels): average {scan.average:.2%}, '
              f'best {scan.best:.2%}, {len(scan.reachable)} of {len(scan.results)} rotations '
              f'reachable ({time.time() - started:.1f} s) -> {args.out}/{name}.json/.png')
        return
    step = args.step or 10.0
    rows = []
    valid = [m for m in motions.values() if m.meta.valid]
    for k, m in enumerate(valid, 1):
        try:
            scan = scan_rotations(pourer, m, q0, params, step)
            rows.append({'motion': m.meta.id, 'configuration': m.meta.configuration,
                         'average': scan.average, 'best': scan.best})
        except ValueError as err:
            rows.append({'motion': m.meta.id, 'error': str(err)})
        print(f'\rscan: {k}/{len(valid)} motions', end='', flush=True)
    print()
    write_text_atomic(os.path.join(args.out, 'scan_all.json'), json.dumps(rows, indent=1) + '\n')
    import matplotlib.pyplot as plt
    ok = [r for r in rows if 'best' in r]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    bins = np.arange(0, 101, 5)
    a.hist([math.floor(r['best'] * 100) for r in ok], bins=bins, color='tab:green')
    a.set_title('(a) best plan completion per motion')
    b.hist([math.floor(r['average'] * 100) for r in ok], bins=bins, color='tab:orange')
    b.set_title('(b) average plan completion over the rotations')
    for ax in (a, b):
        ax.set_xlabel('plan completion (%, rounded down)')
        ax.set_ylabel('motions')
    fig.suptitle(f'{len(ok)} valid motions, {args.kernels} kernels, rotations every {step:g} deg')
    fig.tight_layout()
    plots.save(fig, os.path.join(args.out, 'scan_histograms.png'))
    full = sum(r['best'] >= 1.0 for r in ok)
    print(f'scan: {full} of {len(ok)} valid motions ({full / max(len(ok), 1):.1%}) have a 100 % '
          f'plan from at least one rotation; mean of the averages '
          f'{np.mean([r["average"] for r in ok]):.1%} -> {args.out}/scan_all.json, '
          f'scan_histograms.png')
