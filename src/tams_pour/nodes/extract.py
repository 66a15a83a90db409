"""Extract pouring motions from recordings (thesis 6.1): the ``extract`` command-line tool.

    rosrun tams_pour extract --bag-folder DIR [--bags '*/*/*.bag'] --out-bag trajectories.bag
                             [--csv-folder DIR] [--summary-json F] [parameters...]

No master is needed; with ``--show`` (and a master) the motions are shown in rviz as the
extractor node does. The flags mirror the extractor node's private parameters
(``--x-limit`` <-> ``~x_limit``). Units: metres, degrees, kilograms.
"""
from __future__ import annotations

import argparse
import fnmatch
import glob
import json
import os
import sys
import time
from dataclasses import dataclass, field, fields
from typing import Callable, Optional

from ..core.extraction import (ExtractedMotion, ExtractionParams, ExtractionStats,
                               extract_recording, statistics)
from ..core.files import OutputSet
from ..core.motion import csv_name, unique_names
from ..core.recording import configuration_from_path
from .. import cli

__all__ = ['ExtractorConfig', 'ExtractionRun', 'run_extraction', 'find_bags', 'main']


@dataclass(frozen=True)
class ExtractorConfig:
    """The 11 parameters of thesis 6.1 plus the format options; names as the node's."""

    bag_folder: str = '.'
    bags: tuple[str, ...] = ('**/*.bag',)
    out_bag: str = ''
    csv_folder: str = ''
    bottle_weight: float = ExtractionParams.bottle_weight
    x_limit: float = ExtractionParams.x_limit
    y_toggle: float = ExtractionParams.y_toggle
    min_tilt: float = ExtractionParams.min_tilt
    max_weight_diff: float = ExtractionParams.max_weight_diff
    min_weight_repetition: int = ExtractionParams.min_weight_repetition
    show_whole_bag: bool = True
    summary_json: str = ''
    pose_topic: str = '/bottle/pose'
    weight_topic: str = '/scale/weight'
    weight_unit: str = 'kg'
    glass_calibration: str = ''
    allow_nan: bool = False

    def params(self) -> ExtractionParams:
        return ExtractionParams(self.bottle_weight, self.x_limit, self.y_toggle, self.min_tilt,
                                self.max_weight_diff, self.min_weight_repetition)


@dataclass
class ExtractionRun:
    motions: list[ExtractedMotion] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    stats: Optional[ExtractionStats] = None
    bags: list[str] = field(default_factory=list)


def find_bags(folder: str, patterns) -> list[str]:
    """Bag paths relative to ``folder`` matching names or globs (``**`` recurses), sorted."""
    found: set[str] = set()
    for pattern in patterns:
        matches = glob.glob(os.path.join(folder, pattern), recursive=True)
        if not matches and not any(ch in pattern for ch in '*?['):
            matches = [os.path.join(folder, pattern)]        # named: reported if missing
        for path in matches:
            found.add(os.path.relpath(path, folder))
    return sorted(p for p in found if fnmatch.fnmatch(p, '*.bag') or not os.path.exists(
        os.path.join(folder, p)))


def run_extraction(config: ExtractorConfig, report: Callable[[str], None] = print,
                   show: Optional[Callable[[str, list[ExtractedMotion]], None]] = None,
                   write: bool = True) -> ExtractionRun:
    """Extract every bag; a bad bag is reported and skipped. Outputs are written at the end,
    each atomically."""
    from ..ros.bag_io import BagError, read_recording
    params = config.params()
    run = ExtractionRun(bags=find_bags(config.bag_folder, config.bags))
    if not run.bags:
        run.errors.append(f'{config.bag_folder}: no bags match {list(config.bags)}')
    for k, rel in enumerate(run.bags, 1):
        started = time.time()
        path = os.path.join(config.bag_folder, rel)
        try:
            rec = read_recording(path, config.pose_topic, config.weight_topic,
                                 config.weight_unit, config.glass_calibration or None,
                                 allow_nan=config.allow_nan)
            motions = extract_recording(rec, params, rel, configuration_from_path(rel),
                                        len(run.motions))
            if not motions:
                raise BagError(f'{path}: no motion found (the weight never went from the bottle '
                               f'to zero and back; is {config.weight_topic} the scale and '
                               f'--weight-unit {config.weight_unit} right?)')
        except BagError as err:
            run.errors.append(str(err))
            report(f'[{k}/{len(run.bags)}] {rel}: skipped: {err}')
            continue
        run.motions += motions
        valid = sum(m.valid for m in motions)
        report(f'[{k}/{len(run.bags)}] {rel}: {len(motions)} motions, {valid} valid '
               f'({time.time() - started:.1f} s)')
        if show:
            show(rel, motions)
    run.stats = statistics(run.motions, params)
    if write:
        write_outputs(config, run)
    return run


def write_outputs(config: ExtractorConfig, run: ExtractionRun) -> None:
    """Trajectory bag, CSVs and summary as one set (:class:`~tams_pour.core.files.OutputSet`:
    all or none, the CSV folder replaced whole); nothing at all when nothing was extracted."""
    if not run.motions:
        return
    with OutputSet() as out:
        if config.out_bag:
            import rospy

            from ..ros.bag_io import write_messages
            from ..ros.motion_msgs import trajectory_from_motion
            msgs = [trajectory_from_motion(m.motion) for m in run.motions]
            write_messages(out.file(config.out_bag), '/trajectories', msgs,
                           [rospy.Time.from_sec(m.motion.meta.start_time) for m in run.motions])
        if config.csv_folder:
            folder = out.folder(config.csv_folder)
            names = unique_names([csv_name(m.motion.meta) for m in run.motions])
            for name, m in zip(names, run.motions):
                with open(os.path.join(folder, name), 'w') as f:
                    f.write(m.motion.to_csv())
        if config.summary_json:
            # the id is the one the services take (/pour, ShowTrajectory)
            summary = [{'id': m.motion.meta.id, **m.summary().to_json()} for m in run.motions]
            with open(out.file(config.summary_json), 'w') as f:
                f.write(json.dumps(summary, indent=1) + '\n')


def check_outputs(config: ExtractorConfig, overwrite: bool) -> None:
    """Refuse, before any work, an extraction that would write nothing or mix sets."""
    if not (config.out_bag or config.csv_folder or config.summary_json):
        raise ValueError('nothing to write: give --out-bag, --csv-folder or --summary-json')
    folder = config.csv_folder
    if folder and os.path.isdir(folder) and os.listdir(folder) and not overwrite:
        raise ValueError(f'--csv-folder {folder}: not empty (its CSVs would mix with the new '
                         f'ones); --overwrite replaces it whole')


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
        from .extractor import MotionShow
        show = MotionShow(config.show_whole_bag)
    run = run_extraction(config, lambda line: print(line, flush=True), show)
    for error in run.errors:
        print(f'extract: {error}', file=sys.stderr)
    print(run.stats.line() if run.stats else 'nothing extracted')
    if not run.motions:
        sys.exit(1)
