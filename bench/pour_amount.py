"""Requested amounts on the in-process cell: closed loop against open loop (table 7.2 style).

    ./env.sh python3 bench/pour_amount.py [--count 12] [--seed 1] [--spread 0.3]
    ./env.sh python3 bench/pour_amount.py --count 30 --draw-plant 0.3 --plant-seed 3 \
        --control TUNED.yaml --no-open-loop  # docs/results.md: the +-30 % table

Draws ``--count`` requests (20-150 g, fills 200-700 g, the four types in turn) and pours each
on the in-process cell (:mod:`tams_pour.sim.pour`), closed loop and replayed open
loop (the thesis' behaviour), measured on the settled glass scale. With ``--spread S`` the
plant's discharge and glugging coefficients, viscosity factor, bottle empty mass and scale lag
are each drawn S away from the controller's values (seeded), for each request; with
``--arrival S`` the readings reach the sequence S s late at the median, stamped on arrival as
through ROS (the delays drawn as measured on this host, seeded); with
``--draw-plant S`` one plant is drawn for all, the one ``pour_amount_batch --draw-plant S
--seed N`` gives the simulated cell (``--plant-seed N``); with ``--speed F`` the arm runs
speed-scaled at F throughout (the UR's slider), with ``--drop F`` its speed falls to F 0.5 s
into the flow for ``--drop-for`` s (a safeguard slow-down) and comes back; with ``--learn``
every closed-loop pour learns from the ones before (a fresh database); with ``--sensors
scale,wrist`` each request is also closed on the wrist sensor (a glass on no scale; the
scale only measures the result). Prints one row per
request and the median and largest |error| and spill of each column. The acceptance table
runs through the ROS interfaces; this one runs without a master in a few minutes.
"""
from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np

from tams_pour.cell.config import Cell, load_cell
from tams_pour.control.adaptation import POUR_TYPES
from tams_pour.control.controller import load_control_parameters
from tams_pour.control.learning import LearnedDatabase, Learning
from tams_pour.control.preparation import AmountRequest
from tams_pour.motion.motion import Motion
from tams_pour.planning.pourer import Pourer
from tams_pour.ros.motion_msgs import load_motions
from tams_pour.sim.cell import Injection
from tams_pour.sim.plant import PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TYPES = POUR_TYPES                  # the requests' types, in turn


def parser_with_trajectories(doc: str) -> argparse.ArgumentParser:
    """The bench's argument parser with ``--trajectories`` (the demo's bag by default)."""
    parser = argparse.ArgumentParser(description=doc.split('\n\n')[0])
    parser.add_argument('--trajectories', default=os.path.join(ROOT, '.cache',
                                                               'trajectories.bag'))
    return parser


def in_process_cell(trajectories: str) -> tuple[Cell, Pourer, list[Motion]]:
    """The cell, its pourer and the motions of ``trajectories``."""
    cell = load_cell()
    return cell, Pourer(cell), load_motions(trajectories)


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--count', type=int, default=12)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--spread', type=float, default=0.0)
    parser.add_argument('--control', default=os.path.join(ROOT, 'config', 'pouring.yaml'),
                        help="the controller's parameters (tune_pouring's file)")
    parser.add_argument('--draw-plant', type=float, default=None, metavar='S',
                        help='one plant S away for all requests, seeded by --plant-seed')
    parser.add_argument('--plant-seed', type=int, default=3)
    parser.add_argument('--no-open-loop', action='store_true')
    parser.add_argument('--arrival', type=float, default=0.0, metavar='S',
                        help='median delay (s) of a reading on its way to the server, drawn '
                             'as measured through ROS (0: none)')
    parser.add_argument('--speed', type=float, default=1.0, metavar='F',
                        help="the arm's speed scaling throughout (0..1)")
    parser.add_argument('--drop', type=float, default=None, metavar='F',
                        help='the speed falls to F 0.5 s into the flow')
    parser.add_argument('--drop-for', type=float, default=1.0, metavar='S')
    parser.add_argument('--learn', action='store_true',
                        help='learn from every closed-loop pour (a fresh database)')
    parser.add_argument('--sensors', default='scale',
                        help='what the closed loop closes on, comma-separated: scale, wrist '
                             '(each request poured once per sensor)')
    args = parser.parse_args()
    sensors = [s.strip() for s in args.sensors.split(',') if s.strip()]
    modes = [(f'closed on the {s}', s, False) for s in sensors]
    if not args.no_open_loop:
        modes.append(('open loop', 'scale', True))
    injections = ([Injection('speed_scaled', after_flow=None, at=0.0, factor=args.speed)]
                  if args.speed < 1 else [])
    if args.drop is not None:
        injections.append(Injection('speed_scaled', factor=args.drop, duration=args.drop_for))
    cell, pourer, motions = in_process_cell(args.trajectories)
    control = load_control_parameters(args.control, cell.liquid)
    rng = np.random.default_rng(args.seed)
    rows: dict[str, list] = {name: [] for name, _, _ in modes}
    folder = tempfile.TemporaryDirectory()
    learning = (Learning(LearnedDatabase(os.path.join(folder.name, 'learned.yaml')),
                         cell.bottle, cell.liquid.name, control) if args.learn else None)
    print('| request | type | fill | ' + ' | '.join(f'{name}: poured | spilled | error'
                                                  for name, _, _ in modes) + ' |')
    print('| --- | --- | --- |' + ' --- | --- | --- |' * len(modes))
    for k in range(args.count):
        amount, fill, kind = rng.uniform(0.02, 0.15), rng.uniform(0.2, 0.7), TYPES[k % 4]
        plant = PlantParameters.nominal(cell, seed=k)
        if args.draw_plant is not None:
            plant = drawn_parameters(plant, cell.bottle, args.draw_plant,
                                     np.random.default_rng(args.plant_seed))
        elif args.spread:
            plant = drawn_parameters(plant, cell.bottle, args.spread, rng)
        cells = []
        for name, sensor, open_loop in modes:
            request = AmountRequest(amount, kind, open_loop=open_loop, sensor=sensor)
            result = simulate_amount_pour(pourer, motions, request,
                                          fill, cell.named_states['pour_default'], plant,
                                          control, arrival=args.arrival, seed=k,
                                          injections=injections,
                                          learning=None if open_loop else learning)
            # every pour that ran counts, within its tolerance or not (an open loop misses by
            # design); one a fault ended says which input
            if result.duration > 0:
                rows[name].append((result.error, result.spilled))
                fault = result.outcome.fault if result.outcome is not None else ''
                cells.append(f'{result.measured * 1000:.1f} g | {result.spilled * 1000:.1f} g '
                             f'| {result.error * 1000:+.1f} g' + (f' ({fault} fault)' if fault
                                                                  else ''))
            else:
                cells.append(f'refused: {result.reason[:60]} | | ')
        print(f'| {amount * 1000:.1f} g | {kind} | {fill * 1000:.0f} g | ' + ' | '.join(cells)
              + ' |', flush=True)
    for name, _, _ in modes:
        if rows[name]:
            error = np.abs([e for e, _ in rows[name]]) * 1000
            spill = np.array([s for _, s in rows[name]]) * 1000
            print(f'{name}: {len(error)} pours, median |error| {np.median(error):.2f} g, max '
                  f'{error.max():.2f} g, max spilled {spill.max():.2f} g')


if __name__ == '__main__':
    main()
