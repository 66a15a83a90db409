"""Extract pouring motions from recordings (thesis 6.1): the ``extract`` command-line tool.

    rosrun tams_pour extract --bag-folder DIR [--bags '*/*/*.bag'] --out-bag trajectories.bag
                             [--csv-folder DIR] [--summary-json F] [parameters...]

No master is needed; with ``--show`` (and a master) the motions are shown in rviz as the
extractor node does. The flags mirror the extractor node's private parameters
(``--x-limit`` <-> ``~x_limit``). Units: metres, degrees, kilograms.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import fields

from .. import cli
from ..ros.extraction_run import ExtractorConfig, check_outputs, run_extraction

__all__ = ['main', 'add_parameter_flags', 'config_from_args']


def add_parameter_flags(parser: argparse.ArgumentParser) -> None:
    d = ExtractorConfig()
    parser.add_argument('--bag-folder', type=cli.existing_folder, default=d.bag_folder,
                        help='folder of the recordings')
    parser.add_argument('--bags', nargs='+', default=list(d.bags),
                        help="bag names or globs relative to the folder ('**' recurses)")
    parser.add_argument('--out-bag', type=cli.output_file, default=d.out_bag,
                        help='bag of Trajectory messages')
    parser.add_argument('--csv-folder', type=cli.output_folder, default=d.csv_folder,
                        help='one CSV per motion (replaced whole with --overwrite)')
    parser.add_argument('--bottle-weight', type=float, default=d.bottle_weight,
                        help='empty bottle, kg (%(default)s)')
    parser.add_argument('--x-limit', type=float, default=d.x_limit,
                        help='pouring area limit on the glass x axis, m (%(default)s)')
    parser.add_argument('--y-toggle', type=float, default=d.y_toggle,
                        help='line on the glass y axis for the repeat check, m (%(default)s)')
    parser.add_argument('--min-tilt', type=float, default=d.min_tilt,
                        help='minimal tilt of a pour, deg (%(default)s)')
    parser.add_argument('--max-weight-diff', type=float, default=d.max_weight_diff,
                        help='largest change between readings still "unchanged", kg '
                             '(%(default)s)')
    parser.add_argument('--min-weight-repetition', type=cli.count(1),
                        default=d.min_weight_repetition,
                        help='unchanged comparisons for a stable weight (%(default)s)')
    parser.add_argument('--show-whole-bag', type=_bool, default=d.show_whole_bag,
                        help='with --show: all motions of a bag at once (true) or one by one')


def _bool(text: str) -> bool:
    if text.lower() in ('1', 'true', 'yes', 'on'):
        return True
    if text.lower() in ('0', 'false', 'no', 'off'):
        return False
    raise argparse.ArgumentTypeError(f'expected true or false, got {text!r}')


def config_from_args(args: argparse.Namespace) -> ExtractorConfig:
    values = {f.name: getattr(args, f.name) for f in fields(ExtractorConfig)
              if hasattr(args, f.name)}
    values['bags'] = tuple(values.get('bags', ()))
    return ExtractorConfig(**values)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='extract', description=__doc__.splitlines()[0],
                                     epilog='Without a master; --show needs one.')
    add_parameter_flags(parser)
    parser.add_argument('--summary-json', type=cli.output_file, default='',
                        help='per-motion summary (JSON)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace a CSV folder that is not empty')
    parser.add_argument('--pose-topic', default='/bottle/pose')
    parser.add_argument('--weight-topic', default='/scale/weight')
    parser.add_argument('--weight-unit', choices=['kg', 'g'], default='kg')
    parser.add_argument('--glass-calibration', type=cli.existing_file, default='',
                        help='YAML world -> glass instead of the bag\'s /tf_static')
    parser.add_argument('--allow-nan', action='store_true',
                        help='drop poses with NaN instead of refusing the bag')
    parser.add_argument('--show', action='store_true', help='markers in rviz (needs a master)')
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        config.params()
        check_outputs(config, args.overwrite)
    except ValueError as err:
        parser.error(str(err))
    cli.interruptible('extract', lambda: _extract(config, args.show))


def _extract(config: ExtractorConfig, with_show: bool) -> None:
    show = None
    if with_show:
        from ..ros.motion_show import MotionShow
        show = MotionShow(config.show_whole_bag)
    run = run_extraction(config, lambda line: print(line, flush=True), show)
    for error in run.errors:
        print(f'extract: {error}', file=sys.stderr)
    print(run.stats.line() if run.stats else 'nothing extracted')
    if not run.motions:
        sys.exit(1)
