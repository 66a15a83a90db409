"""The figures of thesis chapter 7 from extracted motions, as PNG files (no master).

    rosrun tams_pour figures --trajectories F --out DIR [--labels ground_truth.json]
                             [--table optimize.json] [--kernels 10]

Writes: fig_7_1_<bag>.png (all motions of each recording), fig_7_5_regular.png
(configurations 1-3, within 0.5 m of the glass, towards/away colours), fig_7_6_spout.png (7, 8),
fig_7_7_initial.png and fig_7_7_poured.png (spout motions by amount), fig_7_8_high.png (6, 9),
fig_7_9_slow.png (4, 5), fig_6_7_smoothing.png and fig_6_8_smoothing.png, table_7_1.png;
and prints the measured patterns of 7.2 (mean elevation going vs returning per group, lowest
pour points).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .. import cli
from ..lab.config import load_lab_setup
from ..motion import analysis
from ..motion.recording import FAILURE_LETTERS
from ..motion.smoothing import smooth

GROUPS = {'regular': ((1, 2, 3), 'fig_7_5_regular', 'Configurations 1, 2, 3 (regular)'),
          'spout': ((7, 8), 'fig_7_6_spout', 'Configurations 7, 8 (spout)'),
          'high': ((6, 9), 'fig_7_8_high', 'Configurations 6, 9 (high)'),
          'slow': ((4, 5), 'fig_7_9_slow', 'Configurations 4, 5 (slow)')}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='figures', description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', type=cli.existing_file, required=True,
                        help='bag of tams_pour/Trajectory')
    parser.add_argument('--out', type=cli.output_folder, required=True,
                        help='folder for the PNG files')
    parser.add_argument('--labels', type=cli.existing_file,
                        help='ground truth JSON (simulated lab), for the table')
    parser.add_argument('--table', type=cli.existing_file,
                        help='JSON rows of optimize_extraction --json')
    parser.add_argument('--kernels', type=cli.count(1), default=10,
                        help='for figs. 6.7/6.8 (10)')
    parser.add_argument('--max-distance', type=cli.positive, default=0.5, help='m')
    parser.add_argument('--pour', type=cli.count(0), metavar='ID',
                        help='only the figures of a planned pour of this motion (7.13, 7.14, '
                             '7.16), planned offline for the cell')
    parser.add_argument('--pour-kernels', type=cli.count(0), default=20)
    args = parser.parse_args(argv)
    from .. import plots
    from ..ros.bag_io import BagError
    from ..ros.motion_msgs import load_motions
    try:
        motions = load_motions(args.trajectories)
    except BagError as err:
        sys.exit(f'figures: {err}')
    if args.pour is not None:
        pour_pngs(args, motions, plots)
        return
    glass_cfg = load_lab_setup().cell.glass
    glass = plots.GlassDrawing(glass_cfg.outer_radius, glass_cfg.height,
                               glass_cfg.bottom_thickness)
    written = []
    for bag in sorted({m.meta.source_bag for m in motions}):
        chosen = [m for m in motions if m.meta.source_bag == bag]
        fig, n = plots.motions_figure(chosen, f'Recording {bag}', 'time', glass)
        name = 'fig_7_1_' + bag.replace('/', '_').replace('.bag', '') + '.png'
        written.append(plots.save(fig, os.path.join(args.out, name)))
    patterns = {}
    for key, (configs, name, title) in GROUPS.items():
        selection = analysis.Selection(configuration_filters=configs, filter=True,
                                       max_distance=args.max_distance)
        chosen = analysis.select(motions, selection)
        color = 'direction' if key in ('regular', 'slow') else 'time'
        fig, n = plots.motions_figure(chosen, f'{title}, within {args.max_distance} m',
                                      color, glass)
        written.append(plots.save(fig, os.path.join(args.out, name + '.png')))
        valid = [m for m in chosen if m.meta.valid]
        patterns[key] = (analysis.elevation_difference(valid), analysis.lowest_points(valid))
        if key == 'spout':
            amounts = np.array([[m.meta.initial_mass, m.meta.poured_mass] for m in valid])
            for column, amount in enumerate(('initial', 'poured')):
                low, high = (amounts[:, column].min(), amounts[:, column].max()) if len(
                    amounts) else (0.0, 1.0)
                fig, _ = plots.motions_figure(valid, f'{title} by {amount} amount', amount,
                                              glass, (low, high))
                written.append(plots.save(fig, os.path.join(args.out,
                                                            f'fig_7_7_{amount}.png')))
    example = max((m for m in motions if m.meta.valid and m.meta.configuration in (1, 2, 3)),
                  key=len, default=motions[0])
    result = smooth(example, args.kernels)
    (fig7, fig8), _ = plots.smoothing_figures(example, result, args.kernels)
    written.append(plots.save(fig7, os.path.join(args.out, 'fig_6_7_smoothing.png')))
    written.append(plots.save(fig8, os.path.join(args.out, 'fig_6_8_smoothing.png')))
    written.append(table_png(args, motions, plots))
    for path in written:
        print(f'figures: wrote {path}')
    print('figures: motion patterns of thesis 7.2 (valid motions, glass frame)')
    for key, (pattern, lowest) in patterns.items():
        radius = np.hypot(lowest[:, 0], lowest[:, 1]) if len(lowest) else np.array([np.nan])
        print(f'  {key:8s}: {pattern.motions:3d} motions, mouth {pattern.going:.3f} m going, '
              f'{pattern.returning:.3f} m returning: difference {pattern.difference * 100:+.1f} cm;'
              f' lowest pour points {np.median(radius):.3f} m from the glass axis '
              f'(outer radius {glass.outer_radius} m), '
              f'{np.median(lowest[:, 2]) if len(lowest) else np.nan:.3f} m high')


def table_png(args, motions, plots) -> str:
    header = ['X, T, W, R', 'extracted', 'valid', 'failed', 'X, T, P, R']
    if args.table:
        with open(args.table) as f:
            rows_json = json.load(f)
        rows = [[r['parameters'], r['extracted'], r['valid'], r['failed'], r['reasons']]
                + ([f"{r['correct']}/{r['truths']}"] if 'correct' in r else []) for r in rows_json]
        if rows_json and 'correct' in rows_json[0]:
            header.append('correct')
        best = next((i for i, r in enumerate(rows_json) if r.get('best')), None)
    else:
        counts = {letter: 0 for letter in 'XTPR'}
        for m in motions:
            if m.meta.failure in FAILURE_LETTERS:            # not UNKNOWN (thesis bags)
                counts[FAILURE_LETTERS[m.meta.failure]] += 1
        valid = sum(m.meta.valid for m in motions)
        rows = [['as extracted', len(motions), valid, len(motions) - valid,
                 ', '.join(str(counts[c]) for c in 'XTPR')]]
        best = 0
        if args.labels:
            from ..motion.extraction import match_labels
            from ..motion.recording import MotionSummary
            with open(args.labels) as f:
                truths = [MotionSummary.from_json(d) for d in json.load(f)]
            from ..motion.extraction import summary_of
            agreement = match_labels([summary_of(m) for m in motions], truths)
            header.append('correct')
            rows[0].append(f'{agreement.correct}/{agreement.truths}')
    fig, _ = plots.table_figure(header, [[str(c) for c in r] for r in rows],
                                'Table 7.1: extraction results (X cm, T deg, W g, R)', best)
    return plots.save(fig, os.path.join(args.out, 'table_7_1.png'))


def pour_pngs(args, motions, plots) -> None:
    from ..cell.config import load_cell
    from ..planning.parameters import PourParameters
    from ..planning.pourer import PlanningError, Pourer
    by_id = {m.meta.id: m for m in motions}
    if args.pour not in by_id:
        sys.exit(f'figures: unknown motion id {args.pour}')
    cell = load_cell()
    pourer = Pourer(cell)
    try:
        plan = pourer.plan(by_id[args.pour], cell.named_states['pour_default'],
                           PourParameters(kernels=args.pour_kernels))
    except (PlanningError, ValueError) as err:
        sys.exit(f'figures: motion {args.pour}: {err}')
    figs = plots.pour_figures(plan, pourer.kin, pourer.tool2mouth, pourer.tool, cell.limits,
                              f'motion {args.pour}, {args.pour_kernels} kernels')
    for fig, name in zip(figs, ('fig_7_13_speed', 'fig_7_14_joints', 'fig_7_16_timeline')):
        path = plots.save(fig, os.path.join(args.out, f'{name}_{args.pour}.png'))
        print(f'figures: wrote {path}')
    print(f'figures: motion {args.pour}: {plan.fidelity.line()}')
