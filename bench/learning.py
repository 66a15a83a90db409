"""Learning from every pour on plants the controller was never tuned for (in process).

    ./env.sh python3 bench/learning.py [--plants 1-10] [--requests 6] [--spread 0.3]

For each plant seed N of ``--plants`` (a range ``A-B`` or a list ``A,B``), one plant is drawn
``--spread`` away from the controller's values (``drawn_parameters`` seeded N: every drawn
value is printed), and ``--requests`` requests (20-150 g from fills 200-700 g, the four types
in turn, seeded N) are poured on it in sequence, each learning from the pours before it
through a fresh database (:mod:`tams_pour.control.learning`), the controller starting from
``--control``'s values (the shipped tuned ones: untuned for this plant) said to be
``--prior-spread`` uncertain. With ``--liquid NAME`` the plant pours that liquid of
config/liquids.yaml with its own physics (its density and viscosity factor; ``--spread 0``:
the model's coefficients), the controller starting from water's values (the density the
table's: the bottle's label says what it holds), learning into the liquid's own entry.
Prints a row per pour and, at the end, the first pours' largest |error| and the later pours'
median and largest |error|, the largest spill and how many executed within the limits. The
acceptance table runs through ROS (the server learning, ``pour_amount_batch --untuned``);
this one runs without a master.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import tempfile

import numpy as np

from tams_pour.cell.config import load_liquids
from tams_pour.control.controller import load_control_parameters
from tams_pour.control.learning import LEARNED, LearnedDatabase, Learning
from tams_pour.control.preparation import AmountRequest
from tams_pour.liquid.model import LiquidParameters
from tams_pour.sim.plant import DRAWN, PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pour_amount import ROOT, TYPES, in_process_cell, parser_with_trajectories  # noqa: E402


def seeds(text: str) -> list[int]:
    """``A-B`` or ``A,B,...`` as plant seeds."""
    if '-' in text:
        low, high = (int(x) for x in text.split('-'))
        return list(range(low, high + 1))
    return [int(x) for x in text.split(',')]


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--plants', type=seeds, default=seeds('1-10'))
    parser.add_argument('--requests', type=int, default=6)
    parser.add_argument('--spread', type=float, default=0.3)
    parser.add_argument('--control', default=os.path.join(ROOT, 'config', 'pouring.yaml'))
    parser.add_argument('--liquid', default=None,
                        help='pour this liquid of config/liquids.yaml with its own physics, '
                             "the controller starting from water's (the density the table's)")
    parser.add_argument('--prior-spread', type=float, default=0.3,
                        help="how uncertain the controller's values are said to be (relative)")
    args = parser.parse_args()
    cell, pourer, motions = in_process_cell(args.trajectories)
    # untuned for this plant, and saying so: the learning's prior and the flow factor's
    base = dataclasses.replace(load_control_parameters(args.control, cell.liquid),
                               flow_spread=args.prior_spread, tuned_for='')
    nominal = PlantParameters.nominal(cell)
    liquid_name = cell.liquid.name
    if args.liquid is not None:
        liquid = load_liquids()[args.liquid]
        liquid_name = liquid.name
        nominal = dataclasses.replace(nominal, liquid=LiquidParameters().of(liquid))
        water = load_liquids()['water']
        base = dataclasses.replace(base, liquid=dataclasses.replace(
            base.liquid.of(water), density=liquid.density))
    first, later, spills, within = [], [], [], []
    print('| plant | pour | request | type | fill | poured | spilled | error | within limits |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for seed in args.plants:
        rng = np.random.default_rng(seed)
        factors = {name: float(1.0 + args.spread * rng.choice((-1.0, 1.0))) for name in DRAWN}
        plant = drawn_parameters(nominal, cell.bottle, args.spread,
                                 np.random.default_rng(seed))
        truth = (plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor,
                 plant.liquid.glug_coefficient, plant.scale.lag, plant.bottle_empty_mass)
        print(f'plant {seed}: ' + ', '.join(f'{n} x{f:.2f}' for n, f in factors.items())
              + '; so (as learned below, the discharge times the viscosity factor): '
              + ', '.join(f'{n} {v:.4g}' for n, v in zip(LEARNED, truth)), flush=True)
        requests = np.random.default_rng(1000 + seed)
        with tempfile.TemporaryDirectory() as folder:
            learning = Learning(LearnedDatabase(os.path.join(folder, 'learned.yaml')),
                                cell.bottle, liquid_name, base)
            for k in range(args.requests):
                amount, fill = requests.uniform(0.02, 0.15), requests.uniform(0.2, 0.7)
                kind = TYPES[k % len(TYPES)]
                result = simulate_amount_pour(
                    pourer, motions, AmountRequest(amount, kind), fill,
                    cell.named_states['pour_default'], dataclasses.replace(plant, seed=k),
                    base, learning=learning)
                (first if k == 0 else later).append(abs(result.error))
                spills.append(result.spilled)
                within.append(result.within_limits)
                print(f'| {seed} | {k + 1} | {amount * 1000:.1f} g | {kind} | {fill * 1000:.0f} g '
                      f'| {result.measured * 1000:.1f} g | {result.spilled * 1000:.1f} g | '
                      f'{result.error * 1000:+.1f} g | {result.within_limits} |', flush=True)
            estimate = learning.estimate
            print(f'plant {seed} learned: ' + ', '.join(
                f'{n} {m:.4g} +- {s:.2g}' for n, m, s in zip(LEARNED, estimate.mean,
                                                           estimate.std)), flush=True)
    first_ms, later_ms = np.array(first) * 1000, np.array(later) * 1000
    print(f'first pours: {len(first_ms)}, max |error| {first_ms.max():.2f} g; later pours: '
          f'{len(later_ms)}, median |error| {np.median(later_ms):.2f} g, max '
          f'{later_ms.max():.2f} g; max spilled {max(spills) * 1000:.2f} g; within the limits '
          f'{sum(within)} of {len(within)}')


if __name__ == '__main__':
    main()
