"""Preparing a requested amount (choose, adapt, plan, the spill checks), TOPP-RA's passes
compiled against toppra's, in one run.

    ./env.sh python3 bench/prepare.py [--count 12] [--seed 1]

What ``/pourAmount`` spends before the arm moves (:func:`~tams_pour.control.preparation.
prepare_pour`), on the requests of the nominal table (``batch_requests``: 20-150 g, fills
200-700 g, the four types in turn) and the motions of the demo data set, the controller's
values as the cell's. An adapted motion (its flow stretched up to seven times) is timed far
more often than a replayed one: the jerk ladder reruns TOPP-RA until the averaged profile
keeps the limit. Prints per request the seconds of each and the motion each chose, then the
medians and their ratio.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from tams_pour.cell.config import load_cell
from tams_pour.control.controller import load_control_parameters
from tams_pour.control.evaluation import batch_requests
from tams_pour.control.preparation import AmountRequest, prepare_pour
from tams_pour.liquid.model import BottleModel, GlassGeometry
from tams_pour.planning.parameters import PourParameters
from tams_pour.planning.pourer import Pourer
from tams_pour.ros.motion_msgs import load_motions
from tams_pour.ros.params import config_path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trajectories', default=os.path.join(ROOT, '.cache', 'trajectories.bag'))
    parser.add_argument('--count', type=int, default=12)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    cell = load_cell()
    pourer = Pourer(cell)
    motions = [m for m in load_motions(args.trajectories) if m.meta.valid]
    control = load_control_parameters(config_path('pouring.yaml'), cell.liquid)
    glass = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
    home = cell.named_states['pour_default']
    seconds: dict[str, list[float]] = {'toppra': [], 'compiled': []}
    print('| request | type | fill | toppra s | compiled s | motion (toppra, compiled) |')
    print('| --- | --- | --- | --- | --- | --- |')
    for amount, kind, fill in batch_requests(args.count, args.seed):
        chosen = []
        model = BottleModel(cell.bottle, spout=kind == 'spout', liquid=control.liquid)
        for topp in ('toppra', 'compiled'):
            started = time.perf_counter()
            prepared = prepare_pour(pourer, motions, AmountRequest(amount / 1000, kind),
                                    fill / 1000, home, PourParameters(topp=topp), model, glass,
                                    control=control)
            seconds[topp].append(time.perf_counter() - started)
            chosen.append(f'{prepared.adaptation.motion.meta.id} at '
                          f'{np.degrees(prepared.plan.rotation):.0f} deg')
        print(f'| {amount:.1f} g | {kind} | {fill:.0f} g | {seconds["toppra"][-1]:.2f} | '
              f'{seconds["compiled"][-1]:.2f} | {", ".join(chosen)} |', flush=True)
    before, after = (statistics.median(seconds[k]) for k in ('toppra', 'compiled'))
    print(f'median: toppra {before:.2f} s, compiled {after:.2f} s, ratio {before / after:.2f}')


if __name__ == '__main__':
    main()
