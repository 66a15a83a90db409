"""One control cycle of the adaptive pour, against the UR's 8 ms (125 Hz) cycle.

    ./env.sh python3 bench/pour_loop.py [--pours 4]

Pours ``--pours`` requests (types in turn, 40-120 g from 300-600 g) on the in-process cell
(:mod:`tams_pour.sim.pour`) and times every control cycle of their pour parts:
the weight estimate (the observer's step and correction), the prediction (the cut built with
Ruckig, its mouth poses, the liquid model along it), the decision and, on the cycle that ends
the pour, the re-timed replacement. Prints the median and the 99th percentile and their ratio
to 8 ms (below 1: fits a cycle of the arm's controller).
"""
from __future__ import annotations

import numpy as np
from pour_amount import in_process_cell, parser_with_trajectories  # bench/, beside this

from tams_pour.control.controller import ControlParameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.sim.plant import PlantParameters
from tams_pour.sim.pour import simulate_amount_pour

UR_CYCLE = 0.008


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--pours', type=int, default=4)
    args = parser.parse_args()
    cell, pourer, motions = in_process_cell(args.trajectories)
    rng = np.random.default_rng(0)
    times: list[float] = []
    for k in range(args.pours):
        kind = ('normal', 'high', 'slow', 'spout')[k % 4]
        amount, fill = rng.uniform(0.04, 0.12), rng.uniform(0.3, 0.6)
        result = simulate_amount_pour(pourer, motions, AmountRequest(amount, kind), fill,
                                      cell.named_states['pour_default'], PlantParameters(),
                                      ControlParameters(), cycle_times=times)
        print(f'{kind:6s} {amount * 1000:5.1f} g from {fill * 1000:3.0f} g: '
              f'{result.measured * 1000:5.1f} g ({result.reason})', flush=True)
    median, p99 = np.median(times), np.percentile(times, 99)
    print(f'{len(times)} cycles: median {median * 1000:.2f} ms ({median / UR_CYCLE:.2f} of the '
          f'8 ms cycle), 99th percentile {p99 * 1000:.2f} ms ({p99 / UR_CYCLE:.2f})')


if __name__ == '__main__':
    main()
