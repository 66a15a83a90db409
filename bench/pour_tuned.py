"""How far the plant may be from the model: the loop untuned and after self-tuning, in-process.

    ./env.sh python3 bench/pour_tuned.py [--spread 0.3 0.5] [--seed 3] [--count 8]

For each ``--spread`` S, draws one plant S away from the controller's values in every drawn
value (discharge and glugging coefficients, viscosity factor, bottle empty mass, scale lag;
``drawn_parameters`` with ``--seed``), pours the four fitting pours of ``tune_pouring`` on it
(:data:`tams_pour.nodes.tune_pouring.FIT_POURS`), fits
(:func:`tams_pour.control.tuning.fit_pours`), and pours ``--count`` requests (20-150 g,
fills 200-700 g, the four types in turn) with the shipped controller (untuned) and the tuned
one. Prints the fitted values against the plant's and the median and largest |error| and
spill of each. The same as ``tune_pouring`` and ``pour_amount_batch`` through ROS, on one
clock and without a master.
"""
from __future__ import annotations

import os

import numpy as np
from pour_amount import ROOT, TYPES, in_process_cell, parser_with_trajectories  # bench/

from tams_pour.control.controller import load_control_parameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.control.tuning import fit_pours, tuned_parameters
from tams_pour.liquid.model import GlassGeometry
from tams_pour.nodes.tune_pouring import FIT_POURS
from tams_pour.sim.plant import PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--spread', type=float, nargs='+', default=[0.3, 0.5])
    parser.add_argument('--seed', type=int, default=3)
    parser.add_argument('--count', type=int, default=8)
    args = parser.parse_args()
    cell, pourer, motions = in_process_cell(args.trajectories)
    shipped = load_control_parameters(os.path.join(ROOT, 'config', 'pouring.yaml'),
                                      cell.liquid)
    glass = GlassGeometry.of(pourer.base2glass, cell.glass)
    home = cell.named_states['pour_default']
    for spread in args.spread:
        plant = drawn_parameters(PlantParameters.nominal(cell, seed=args.seed), cell.bottle,
                                 spread, np.random.default_rng(args.seed))
        fitting = [simulate_amount_pour(pourer, motions, AmountRequest(a / 1000, kind), f / 1000,
                                        home, plant, shipped) for a, kind, f in FIT_POURS[:4]]
        failed = [p.reason for p in fitting if not p.success]
        if failed:
            print(f'spread {spread}: a fitting pour failed: {failed[0]}')
            continue
        result = fit_pours([p.record for p in fitting], cell.bottle, glass, shipped)
        tuned = tuned_parameters(shipped, result, shipped.empty_mass(cell.bottle))
        lip = plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor
        print(f'spread {spread} (seed {args.seed}): plant lip {lip:.3f}, glugging '
              f'{plant.liquid.glug_coefficient:.3f}, lag {plant.scale.lag:.3f} s, empty '
              f'{plant.bottle_empty_mass * 1000:.1f} g; fitted '
              f'{result.liquid.discharge_coefficient:.3f}, {result.liquid.glug_coefficient:.3f}, '
              f'{result.scale_lag:.3f} s, {tuned.bottle_empty_mass * 1000:.1f} g')
        rng = np.random.default_rng(1)
        rows: dict[str, list[tuple[float, float]]] = {'untuned': [], 'tuned': []}
        for k in range(args.count):
            amount, fill, kind = rng.uniform(0.02, 0.15), rng.uniform(0.2, 0.7), TYPES[k % 4]
            cells = []
            for name, control in (('untuned', shipped), ('tuned', tuned)):
                pour = simulate_amount_pour(pourer, motions, AmountRequest(amount, kind), fill,
                                            home, plant, control)
                if pour.success:
                    rows[name].append((pour.error, pour.spilled))
                    cells.append(f'{pour.error * 1000:+.1f} g')
                else:
                    cells.append(f'refused: {pour.reason[:50]}')
            print(f'  {amount * 1000:5.1f} g {kind:6} from {fill * 1000:3.0f} g: untuned '
                  f'{cells[0]}, tuned {cells[1]}', flush=True)
        for name, done in rows.items():
            if done:
                error = np.abs([e for e, _ in done]) * 1000
                print(f'  {name}: {len(done)} pours, median |error| {np.median(error):.2f} g, '
                      f'max {error.max():.2f} g, max spilled '
                      f'{max(s for _, s in done) * 1000:.2f} g')


if __name__ == '__main__':
    main()
