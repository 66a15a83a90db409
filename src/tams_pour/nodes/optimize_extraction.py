"""Search the extractor parameters of thesis table 7.1 for the best agreement with labels.

    rosrun tams_pour optimize_extraction --bag-folder DIR --labels DIR/ground_truth.json
        [--x-limits 0.15 0.2 0.3] [--tilts 50 75] [--weight-diffs 0.001 ... 0.1]
        [--repetitions 2 3 4]

The thesis tuned these by hand (7.1.1, future work 8.3.3.1). Each bag is read once; the
stable-weight segmentation is computed once per (weight difference, repetition) and the
other two parameters only reclassify. Prints the table with the best row marked.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from dataclasses import replace

from .. import cli
from ..motion.extraction import (
    ExtractionParams,
    classify,
    extract_recording,
    match_labels,
    statistics,
)
from ..motion.recording import MotionSummary, configuration_from_path
from ..ros.extraction_run import ExtractorConfig, find_bags


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='optimize_extraction',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--bag-folder', type=cli.existing_folder, required=True)
    parser.add_argument('--bags', nargs='+', default=['**/*.bag'])
    parser.add_argument('--labels', type=cli.existing_file, required=True,
                        help='ground truth JSON (simulate_lab)')
    parser.add_argument('--x-limits', type=cli.positive, nargs='+', default=[0.15, 0.20, 0.30],
                        help='m')
    parser.add_argument('--tilts', type=cli.in_range(0.0, 180.0), nargs='+',
                        default=[50.0, 75.0], help='deg')
    parser.add_argument('--weight-diffs', type=cli.positive, nargs='+',
                        default=[0.001, 0.005, 0.010, 0.020, 0.045, 0.065, 0.100], help='kg')
    parser.add_argument('--repetitions', type=cli.count(1), nargs='+', default=[2, 3, 4])
    parser.add_argument('--bottle-weight', type=cli.positive, default=0.126, help='kg')
    parser.add_argument('--y-toggle', type=cli.positive, default=ExtractorConfig.y_toggle,
                        help='m')
    parser.add_argument('--json', type=cli.output_file,
                        help='also write the rows as JSON (for figures --table)')
    args = parser.parse_args(argv)
    from ..ros.bag_io import BagError, read_recording
    try:
        with open(args.labels) as f:
            truths = [MotionSummary.from_json(d) for d in json.load(f)]
    except (OSError, ValueError, KeyError, TypeError) as err:
        sys.exit(f'optimize_extraction: {args.labels}: not a ground truth file ({err})')
    recordings = {}
    for rel in find_bags(args.bag_folder, args.bags):
        try:
            recordings[rel] = read_recording(f'{args.bag_folder}/{rel}')
        except BagError as err:
            print(f'optimize_extraction: skipped: {err}', file=sys.stderr)
    if not recordings:
        sys.exit('optimize_extraction: no readable bags')
    print(f'{len(recordings)} bags, {len(truths)} labelled motions')
    rows = []
    groups = list(itertools.product(args.weight_diffs, args.repetitions))
    for k, (w, r) in enumerate(groups, 1):
        base = ExtractionParams(args.bottle_weight, max(args.x_limits), args.y_toggle,
                                math.radians(min(args.tilts)), w, r)
        motions = []
        for rel, rec in recordings.items():
            motions += extract_recording(rec, base, rel, configuration_from_path(rel))
        for x, t in itertools.product(args.x_limits, args.tilts):
            params = replace(base, x_limit=x, min_tilt=math.radians(t))
            reclassified = [replace(m, failure=classify(m.max_x, m.max_tilt,
                                                        m.motion.meta.poured_mass,
                                                        m.crossings, params))
                            for m in motions]
            agreement = match_labels([m.summary() for m in reclassified], truths)
            rows.append((params, statistics(reclassified, params), agreement))
        print(f'\r[{k}/{len(groups)}] weight difference {w * 1000:.0f} g, repetition {r}',
              end='', flush=True, file=sys.stderr)
    print(file=sys.stderr)
    best = max(range(len(rows)), key=lambda i: (rows[i][2].correct, -rows[i][2].invented))
    print(f'{"":2}{"X, T, W, R":>16} {"extracted":>9} {"valid":>6} {"failed":>6} '
          f'{"X, T, P, R":>14} {"correct":>8} {"invented":>8}')
    for i, (params, stats, agreement) in enumerate(rows):
        reasons = ', '.join(str(stats.reasons[c]) for c in 'XTPR')
        print(f'{"*" if i == best else " ":2}{params.table_row():>16} {stats.extracted:>9} '
              f'{stats.valid:>6} {stats.failed:>6} {reasons:>14} '
              f'{agreement.correct:>4}/{agreement.truths:<3} {agreement.invented:>8}')
    if args.json:
        from ..files import write_text_atomic
        write_text_atomic(args.json, json.dumps([
            {'parameters': p.table_row(), 'extracted': st.extracted, 'valid': st.valid,
             'failed': st.failed, 'reasons': ', '.join(str(st.reasons[c]) for c in 'XTPR'),
             'correct': a.correct, 'truths': a.truths, 'invented': a.invented, 'best': i == best}
            for i, (p, st, a) in enumerate(rows)], indent=1) + '\n')
    params, stats, agreement = rows[best]
    print(f'best: (X, T, W, R) = ({params.table_row()}): {agreement.correct} of '
          f'{agreement.truths} motions right ({agreement.share:.1%}), '
          f'{agreement.invented} invented')
