"""The fault table on the in-process cell: every fault 0.5 s into the flow, 80 g and 150 g.

    ./env.sh python3 bench/fault_table.py [--amounts 80 150] [--fill 450] [--seed 1]

Each row pours on :mod:`tams_pour.sim.pour` (the sequence ``/pourAmount`` runs) with
one :class:`~tams_pour.sim.cell.Injection`, and prints the grams landed (the
truth), over the request, the seconds from the fault to the bottle upright (tilt 10 deg below
the onset of what it holds), to the first result, the input the result names, and its reason.
A stopped server tells once it runs again (its row counts from then); a killed one never
does. The rows through ROS are test/fail_safe.test's. Then ``--lease-cost`` healthy pours,
each with the lease and with the whole plan as the goal: the lease's cost in accuracy.
"""
from __future__ import annotations

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from pour_amount import in_process_cell, parser_with_trajectories  # noqa: E402

from tams_pour.control.amount import SequenceConfig  # noqa: E402
from tams_pour.control.controller import load_control_parameters  # noqa: E402
from tams_pour.control.preparation import AmountRequest  # noqa: E402
from tams_pour.sim.cell import Injection  # noqa: E402
from tams_pour.sim.plant import PlantParameters  # noqa: E402
from tams_pour.sim.pour import simulate_amount_pour  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROWS = (('scale frozen', Injection('scale_frozen')),
        ('scale silent', Injection('scale_silent')),
        ('wrist silent', Injection('wrist_silent')),
        ('scale x0.5 (disagreeing)', Injection('scale_scaled')),
        ('joint states stalled', Injection('joints_stalled')),
        ('server kill -9', Injection('server_killed')),
        ('server SIGSTOP 5 s', Injection('server_stopped', duration=5.0)),
        ('goals delayed 0.5 s', Injection('goal_delay', delay=0.5)),
        ('cancel', Injection('cancel')),
        ('driver killed, back after 4 s', Injection('driver_killed', duration=4.0)))


def main() -> None:
    parser = parser_with_trajectories(__doc__)
    parser.add_argument('--amounts', type=float, nargs='+', default=[80.0, 150.0])
    parser.add_argument('--fill', type=float, default=450.0)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--horizon', type=float, default=None,
                        help='s of pouring each lease holds (the server\'s ~fail_safe/horizon; '
                             'default: the least the latency allows, plus a margin)')
    parser.add_argument('--rows', nargs='+', metavar='WORD',
                        help='only the faults whose name holds one of these words')
    parser.add_argument('--lease-cost', type=int, default=6, metavar='N',
                        help='healthy pours with and without the lease')
    args = parser.parse_args()
    cell, pourer, motions = in_process_cell(args.trajectories)
    control = load_control_parameters(os.path.join(ROOT, 'config', 'pouring.yaml'),
                                      cell.liquid)
    print('| fault | request g | landed g | over g | upright after s | told after s | '
          'names | result |')
    print('|---|---|---|---|---|---|---|---|')
    for name, injection in ROWS:
        if args.rows and not any(word in name for word in args.rows):
            continue
        for amount in args.amounts:
            result = simulate_amount_pour(
                pourer, motions, AmountRequest(amount / 1000, 'normal'), args.fill / 1000,
                cell.named_states['pour_default'], PlantParameters(seed=args.seed), control,
                injections=(injection,), config=SequenceConfig(horizon=args.horizon))
            truth = result.truth
            fault = truth.fault_time
            upright = truth.upright_after(fault) - fault
            told = result.reported_at - fault
            if injection.kind == 'server_stopped':
                told -= injection.duration
            if injection.kind == 'driver_killed':
                back = fault + injection.duration
                upright = truth.upright_after(back) - fault
            named = result.early.fault if result.early is not None else '-'
            reason = (result.early.reason if result.early is not None else
                      'no result: the server is dead')
            print(f'| {name} | {amount:.0f} | {result.poured * 1000:.1f} | '
                  f'{(result.poured * 1000 - amount):+.1f} | {upright:.2f} | '
                  f'{"-" if math.isnan(told) else f"{told:.2f}"} | {named} | '
                  f'{reason[:110]} |', flush=True)
    lease_cost(cell, pourer, motions, control, args.lease_cost, args.horizon)


def lease_cost(cell, pourer, motions, control, count: int, horizon: float | None) -> None:
    """The same healthy pours with the lease (``horizon`` s) and with the whole plan as the
    goal (a horizon longer than any plan): what the fail-safe costs in accuracy."""
    import numpy as np
    rng = np.random.default_rng(4)
    held = SequenceConfig(horizon=horizon).horizon_for(control)
    print(f'\n| request g | fill g | error, lease {held:g} s | error, whole plan | '
          'cut, lease | cut, whole plan |')
    print('|---|---|---|---|---|---|')
    for k in range(count):
        amount, fill = float(rng.uniform(30, 150)), float(rng.uniform(300, 650))
        rows = [simulate_amount_pour(pourer, motions, AmountRequest(amount / 1000, 'normal'),
                                     fill / 1000, cell.named_states['pour_default'],
                                     PlantParameters(seed=k), control, config=config)
                for config in (SequenceConfig(horizon=horizon), SequenceConfig(horizon=600.0))]
        print(f'| {amount:.1f} | {fill:.0f} | {rows[0].error * 1000:+.2f} g | '
              f'{rows[1].error * 1000:+.2f} g | {rows[0].cut_time:.3f} s | '
              f'{rows[1].cut_time:.3f} s |', flush=True)


if __name__ == '__main__':
    main()
