"""Extraction time of the default simulated data set against merely iterating its messages.

    ./env.sh python3 bench/extract.py [--folder DIR]

The baseline reads every message of every bag with rosbag (deserialised, as any rosbag user
would); the extraction reads the same bags (parsing the serialized poses directly), cuts the
motions and checks them. Both run in this process, on the same files; the ratio is printed.
Without --folder the data set is simulated once into .cache/lab_seed1 (as make demo does).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import time

import rosbag

from tams_pour.motion.extraction import ExtractionParams, extract_recording
from tams_pour.motion.recording import configuration_from_path
from tams_pour.ros.bag_io import read_recording
from tams_pour.ros.extraction_run import find_bags

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--folder', default=os.path.join(ROOT, '.cache', 'lab_seed1'))
    parser.add_argument('--repeat', type=int, default=2)
    args = parser.parse_args()
    if not os.path.exists(os.path.join(args.folder, 'ground_truth.json')):
        subprocess.run(['rosrun', 'tams_pour', 'simulate_lab', '--out', args.folder, '--seed',
                        '1'], check=True)
    bags = [os.path.join(args.folder, b) for b in find_bags(args.folder, ['**/*.bag'])]
    messages = sum(rosbag.Bag(b).get_message_count() for b in bags)

    def iterate() -> int:
        n = 0
        for path in bags:
            with rosbag.Bag(path) as bag:
                for _ in bag.read_messages():
                    n += 1
        return n

    def extract() -> int:
        n = 0
        for path in bags:
            rel = os.path.relpath(path, args.folder)
            n += len(extract_recording(read_recording(path), ExtractionParams(), rel,
                                       configuration_from_path(rel)))
        return n

    def best(fn):
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = fn()
            times.append(time.perf_counter() - t0)
        return min(times), result

    t_iter, n_msgs = best(iterate)
    t_extract, n_motions = best(extract)
    print(f'{len(bags)} bags, {messages} messages ({os.path.relpath(args.folder, ROOT)})')
    print(f'rosbag read_messages, every message:  {t_iter:6.2f} s')
    print(f'tams_pour extraction ({n_motions} motions): {t_extract:6.2f} s')
    print(f'ratio extraction / bare read: {t_extract / t_iter:.2f}')


if __name__ == '__main__':
    main()
