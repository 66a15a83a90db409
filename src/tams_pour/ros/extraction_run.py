"""An extraction run over a folder of recordings (thesis 6.1): the library behind the ``extract``
tool and the ``extractor`` node.

:func:`run_extraction` reads every bag (a bad bag is reported and skipped), cuts the motions
with :mod:`tams_pour.motion.extraction` and writes the Trajectory bag, the CSVs and the summary as
one set (:func:`write_outputs`). Units: metres, degrees, kilograms.
"""
from __future__ import annotations

import fnmatch
import glob
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from ..files import OutputSet
from ..motion.extraction import (
    ExtractedMotion,
    ExtractionParams,
    ExtractionStats,
    extract_recording,
    statistics,
)
from ..motion.motion import csv_name, unique_names
from ..motion.recording import configuration_from_path

__all__ = ['ExtractorConfig', 'ExtractionRun', 'run_extraction', 'find_bags', 'write_outputs',
           'check_outputs']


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
    min_tilt: float = math.degrees(ExtractionParams.min_tilt)      # deg, as the node's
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
        return ExtractionParams(self.bottle_weight, self.x_limit, self.y_toggle,
                                math.radians(self.min_tilt),
                                self.max_weight_diff, self.min_weight_repetition)


@dataclass
class ExtractionRun:
    motions: list[ExtractedMotion] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    stats: ExtractionStats | None = None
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
                   show: Callable[[str, list[ExtractedMotion]], None] | None = None,
                   write: bool = True) -> ExtractionRun:
    """Extract every bag; a bad bag is reported and skipped. Outputs are written at the end,
    each atomically."""
    from .bag_io import BagError, read_recording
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
    """Trajectory bag, CSVs and summary as one set (:class:`~tams_pour.files.OutputSet`:
    all or none, the CSV folder replaced whole); nothing at all when nothing was extracted."""
    if not run.motions:
        return
    with OutputSet() as out:
        if config.out_bag:
            import rospy

            from .bag_io import write_messages
            from .motion_msgs import trajectory_from_motion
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
