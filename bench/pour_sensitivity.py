"""What breaks the untuned loop first: the plant's values moved one at a time, in-process.

    ./env.sh python3 bench/pour_sensitivity.py [--spread 0.3] [--count 6] [--values scale_lag]
        [--flow-spread 0.3]

For each drawn value (:data:`tams_pour.sim.plant.DRAWN`: the discharge and glugging
coefficients, the viscosity factor, the bottle's empty mass, the scale's lag) and each sign, a
plant that differs from the nominal one in that value alone, by ``--spread``, pours the same
``--count`` requests (20-150 g, fills 200-700 g, the four types in turn) with the shipped
controller (``config/pouring.yaml``, fitted on the nominal plant; not tuned to this one; with
``--flow-spread`` its flow factor's prior widened from the tuned 0.05, as for a cell it has not
been tuned on). Prints
the median and largest |error| and the largest spill of each, and the mean of ``rate x lag
error`` at the cut for the lag rows: what a scale lagging more or less than the controller
believes puts between the landed estimate and the truth, however good the rest of the model.
"""
from __future__ import annotations

import dataclasses
import os

import numpy as np
from pour_amount import ROOT, TYPES, in_process_cell, parser_with_trajectories  # bench/

from tams_pour.control.controller import load_control_parameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.sim.plant import DRAWN, PlantParameters, scaled_parameters
from tams_pour.sim.pour import simulate_amount_pour


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--spread', type=float, default=0.3)
    parser.add_argument('--count', type=int, default=6)
    parser.add_argument('--values', nargs='+', choices=DRAWN, default=list(DRAWN))
    parser.add_argument('--flow-spread', type=float, default=None,
                        help="the flow factor's prior spread (default: the file's)")
    args = parser.parse_args()
    cell, pourer, motions = in_process_cell(args.trajectories)
    control = load_control_parameters(os.path.join(ROOT, 'config', 'pouring.yaml'),
                                      cell.liquid)
    if args.flow_spread is not None:
        control = dataclasses.replace(control, flow_spread=args.flow_spread)
    home = cell.named_states['pour_default']
    rng = np.random.default_rng(1)
    requests = [(rng.uniform(0.02, 0.15), rng.uniform(0.2, 0.7), TYPES[k % 4])
                for k in range(args.count)]
    print(f'the shipped controller (flow prior {control.flow_spread}), the plant '
          f'{args.spread:.0%} off in one value; {args.count} requests each')
    print('| value | factor | median abs error | max abs error | max spilled | rate x lag error '
          'at the cut |')
    print('| --- | --- | --- | --- | --- | --- |')
    for name in args.values:
        for sign in (-1.0, 1.0):
            factor = 1.0 + sign * args.spread
            plant = scaled_parameters(PlantParameters.nominal(cell), cell.bottle,
                                      {name: factor})
            errors, spills, lag_terms = [], [], []
            for amount, fill, kind in requests:
                pour = simulate_amount_pour(pourer, motions, AmountRequest(amount, kind), fill,
                                            home, plant, control)
                if not pour.success:
                    print(f'  {amount * 1000:.1f} g {kind} from {fill * 1000:.0f} g refused: '
                          f'{pour.reason[:70]}')
                    continue
                errors.append(abs(pour.error) * 1000)
                spills.append(pour.spilled * 1000)
                rate = _rate_at_cut(pour, plant.scale.lag)
                if rate is not None:
                    lag_terms.append(rate * (plant.scale.lag - control.scale_lag) * 1000)
            if not errors:
                print(f'| {name} | {factor:.2f} | every request refused | | | |')
                continue
            lag = f'{np.mean(lag_terms):+.1f} g' if name == 'scale_lag' and lag_terms else ''
            print(f'| {name} | {factor:.2f} | {np.median(errors):.2f} g | {max(errors):.2f} g '
                  f'| {max(spills):.2f} g | {lag} |', flush=True)


def _rate_at_cut(pour, lag: float) -> float | None:
    """kg/s landing at the cut, from the pour's readings a lag (s) later."""
    record = pour.record
    if record is None or not np.isfinite(pour.cut_time):
        return None
    rate = np.gradient(record.readings, record.reading_times)
    return float(np.interp(pour.cut_time + lag, record.reading_times, rate))


if __name__ == '__main__':
    main()
