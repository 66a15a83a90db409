"""Simulate the pouring lab: recordings (bags) of people pouring, with ground truth.

    rosrun tams_pour simulate_lab --out DIR --seed N [--bags 13] [--configs 1-9] [--persons K]

Writes ``DIR/<configuration>/<person>/<emptied bottles>.bag`` in the format of
docs/recording_format.md and ``DIR/ground_truth.json``. Deterministic for a seed. No master.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from .. import cli
from ..core.files import write_text_atomic
from ..core.lab import RecordingPlan, load_lab, plan_recordings, simulate_recording


def parse_configs(text: str) -> list[int]:
    """'1-3,7' -> [1, 2, 3, 7]."""
    out: list[int] = []
    try:
        for part in text.split(','):
            if '-' in part:
                a, b = part.split('-')
                out += list(range(int(a), int(b) + 1))
            elif part.strip():
                out.append(int(part))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'configurations like 1-9 or 1,3,7; got {text!r}') from err
    return out


def _simulate(args: tuple) -> tuple[str, list, int, float]:
    plan, lab_path, out = args
    from ..ros.bag_io import write_recording  # rosbag in the worker only
    lab = load_lab(lab_path)
    started = time.time()
    recording, truths = simulate_recording(plan, lab)
    write_recording(os.path.join(out, plan.path), recording, *lab.topics)
    return plan.path, [t.to_json() for t in truths], len(recording.pose_time), time.time() - started


def simulate(out: str, seed: int, n_bags: int = 13, configs=None, persons=None,
             lab_path=None, jobs: int = 0, quiet: bool = False) -> list[dict]:
    """Simulate the data set into ``out``; returns the ground truth (list of dicts)."""
    lab = load_lab(lab_path)
    plans: list[RecordingPlan] = plan_recordings(lab, seed, n_bags, configs, persons)
    jobs = jobs or min(len(plans), os.cpu_count() or 1)
    truth: dict[str, list] = {}
    work = [(p, lab_path, out) for p in plans]
    started = time.time()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for k, (path, truths, n_poses, seconds) in enumerate(pool.map(_simulate, work), 1):
            truth[path] = truths
            if not quiet:
                print(f'[{k}/{len(plans)}] {path}: {len(truths)} motions, {n_poses} poses '
                      f'({seconds:.1f} s)', flush=True)
    ordered = [m for p in plans for m in truth[p.path]]
    write_text_atomic(os.path.join(out, 'ground_truth.json'), json.dumps(ordered, indent=1) + '\n')
    if not quiet:
        valid = sum(m['valid'] for m in ordered)
        print(f'simulated {len(ordered)} motions in {len(plans)} recordings ({valid} valid) '
              f'in {time.time() - started:.1f} s -> {out}')
    return ordered


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='simulate_lab', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=cli.output_folder, required=True, help='output folder')
    parser.add_argument('--seed', type=cli.count(0), required=True)
    parser.add_argument('--bags', type=cli.count(1), default=13, help='number of recordings (13)')
    parser.add_argument('--configs', type=parse_configs, default=None,
                        help='configurations of table 5.1 to record, e.g. 1-9 or 1,3,7')
    parser.add_argument('--persons', type=cli.count(1), default=None,
                        help='number of people (all)')
    parser.add_argument('--lab', type=cli.existing_file, default=None,
                        help='lab description (config/lab.yaml)')
    parser.add_argument('--jobs', type=cli.count(0), default=0,
                        help='parallel workers (0: the cores)')
    args = parser.parse_args(argv)
    try:
        simulate(args.out, args.seed, args.bags, args.configs, args.persons, args.lab, args.jobs)
    except ValueError as err:
        sys.exit(f'simulate_lab: {err}')
