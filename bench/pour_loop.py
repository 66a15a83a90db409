"""One control cycle of the adaptive pour, against the UR's 8 ms (125 Hz) cycle.

    ./env.sh python3 bench/pour_loop.py [--pours 4] [--fill-spread 0.038]

Pours ``--pours`` requests (types in turn, 40-120 g from 300-600 g) on the in-process cell
(:mod:`tams_pour.sim.pour`) and times every control cycle of their pour parts:
the weight estimate (the observer's step and correction), the prediction (the cut built with
Ruckig, its mouth poses, the liquid model along it), the decision and, on the cycle that ends
the pour, the re-timed replacement. The same pours run twice: the fill taken as weighed (a
tuned or learned bottle), and weighed among the fills ``--fill-spread`` kg allows (an untuned
bottle's 30 % of the empty mass by default: nine shadows and filters,
:data:`~tams_pour.control.controller.FILL_HYPOTHESES`). Prints for each the median and the
99th percentile and their ratio to 8 ms (below 1: fits a cycle of the arm's controller), and
the second's ratio to the first.
"""
from __future__ import annotations

import numpy as np
from pour_amount import in_process_cell, parser_with_trajectories  # bench/, beside this

from tams_pour.control.controller import FILL_WEIGHED_FROM, ControlParameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.sim.plant import PlantParameters
from tams_pour.sim.pour import simulate_amount_pour

UR_CYCLE = 0.008


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--pours', type=int, default=4)
    parser.add_argument('--fill-spread', type=float, default=0.038,
                        help='kg, the fill spread of the second run (an untuned bottle\'s)')
    args = parser.parse_args()
    if args.fill_spread < FILL_WEIGHED_FROM:
        parser.error(f'--fill-spread: below {FILL_WEIGHED_FROM} kg the fill is taken as weighed')
    cell, pourer, motions = in_process_cell(args.trajectories)
    medians = []
    for label, spread in (('the fill as weighed', 0.0),
                          (f'fills weighed ({args.fill_spread * 1000:.0f} g spread)',
                           args.fill_spread)):
        print(f'-- {label}', flush=True)
        times = _cycle_times(cell, pourer, motions, args.pours,
                             ControlParameters(fill_spread=spread))
        median, p99 = np.median(times), np.percentile(times, 99)
        medians.append((median, p99))
        print(f'{len(times)} cycles: median {median * 1000:.2f} ms ({median / UR_CYCLE:.2f} of '
              f'the 8 ms cycle), 99th percentile {p99 * 1000:.2f} ms ({p99 / UR_CYCLE:.2f})',
              flush=True)
    (m0, p0), (m1, p1) = medians
    print(f'fills weighed against as weighed: median x{m1 / m0:.2f}, 99th percentile '
          f'x{p1 / p0:.2f}')


def _cycle_times(cell, pourer, motions, pours: int, control: ControlParameters) -> list[float]:
    """Seconds each control cycle of ``pours`` requests' pour parts took."""
    rng = np.random.default_rng(0)
    times: list[float] = []
    for k in range(pours):
        kind = ('normal', 'high', 'slow', 'spout')[k % 4]
        amount, fill = rng.uniform(0.04, 0.12), rng.uniform(0.3, 0.6)
        result = simulate_amount_pour(pourer, motions, AmountRequest(amount, kind), fill,
                                      cell.named_states['pour_default'], PlantParameters(),
                                      control, cycle_times=times)
        print(f'{kind:6s} {amount * 1000:5.1f} g from {fill * 1000:3.0f} g: '
              f'{result.measured * 1000:5.1f} g ({result.reason})', flush=True)
    return times


if __name__ == '__main__':
    main()
