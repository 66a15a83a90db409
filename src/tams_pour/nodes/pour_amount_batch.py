"""Requested amounts through /pourAmount on the running cell, closed loop and open loop.

    roslaunch tams_pour pour.launch rviz:=false [plant:="{...}"] &
    rosrun tams_pour pour_amount_batch --count 30 [--seed 1] [--out amounts.json]
    rosrun tams_pour pour_amount_batch --draw-plant 0.3 --seed 3     # the plant mapping
    rosrun tams_pour pour_amount_batch --liquid-plant olive_oil      # another liquid's

Draws ``--count`` requests (20-150 g, initial fills 200-700 g, the four types in turn), sets
the simulated bottle's fill and empties the glass (``/sim_cell/set_liquid``, with the spout
for the spout type), sends each as a PourAmount goal closed loop and, with ``--open-loop``
(default on), again replayed open loop (the thesis' behaviour), and tabulates like thesis
table 7.2: request, type, initial fill, poured (the glass scale, settled, less its tare),
spilled (the simulated cell's ground truth), error, and whether the executed joint states
stayed within the limits. Prints the medians and maxima. ``--untuned`` first resets the
server's learned values of its bottle and liquid to never taught (the controller's values, 30 %
uncertain) and prints the first pour's error and the later pours' median and largest: the
server learns from every pour (:mod:`tams_pour.control.learning`). ``--draw-plant S`` prints the
``plant`` launch argument of a plant drawn S away from the controller's values (seeded) and
exits: launch the cell with it to measure the robustness. ``--liquid-plant NAME`` prints the
one of a bottle holding that liquid of config/liquids.yaml (its density and viscosity factor),
for a controller that believes the cell's liquid. ``--sensors scale,wrist`` pours each request
closed on the scale and again closed on the wrist sensor (the glass stays on the scale, which
then only measures: both sensors' accuracy on the same requests).
"""
from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from .. import cli
from ..control.evaluation import batch_requests


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='pour_amount_batch',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=cli.count(1), default=30)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--no-open-loop', dest='open_loop', action='store_false',
                        help='skip the open-loop baseline')
    parser.add_argument('--sensors', type=sensors_list, default=('scale',),
                        help='what the closed loop closes on, comma-separated: scale, wrist '
                             '(each request poured once per sensor; measured on the scale)')
    parser.add_argument('--draw-plant', type=cli.positive, default=None, metavar='S',
                        help='print the plant launch argument drawn S away, and exit')
    parser.add_argument('--liquid-plant', default=None, metavar='NAME',
                        help='print the plant launch argument of this liquid of '
                             'config/liquids.yaml, and exit')
    parser.add_argument('--untuned', action='store_true',
                        help="start the server's learned values of its bottle and liquid "
                             "afresh: the controller's values, 30 %% uncertain")
    parser.add_argument('--server', default='/trajectory_server',
                        help='the trajectory server node (its ~learned, for --untuned)')
    parser.add_argument('--out', type=cli.output_file, default=None,
                        help='write the rows as JSON')
    parser.add_argument('--timeout', type=cli.positive, default=30.0,
                        help='s to wait for the master and the action server')
    args = parser.parse_args(argv)
    if args.draw_plant is not None:
        print(plant_argument(args.draw_plant, args.seed))
        return
    if args.liquid_plant is not None:
        print(liquid_plant_argument(args.liquid_plant))
        return
    cli.interruptible('pour_amount_batch', lambda: run(args))


def plant_argument(spread: float, seed: int) -> str:
    """The ``plant:=`` mapping of sim.launch for a plant ``spread`` away (seeded)."""
    from ..cell.config import load_cell
    from ..sim.plant import PlantParameters, drawn_parameters
    cell = load_cell()
    plant = drawn_parameters(PlantParameters.nominal(cell), cell.bottle, spread,
                             np.random.default_rng(seed))
    values = {'discharge_coefficient': plant.liquid.discharge_coefficient,
              'glug_coefficient': plant.liquid.glug_coefficient,
              'viscosity_factor': plant.liquid.viscosity_factor,
              'bottle_empty_mass': plant.bottle_empty_mass, 'scale_lag': plant.scale.lag}
    return _mapping(values)


def _mapping(values: dict[str, float | None]) -> str:
    """``values`` as the YAML flow mapping a ``plant:=`` launch argument takes."""
    return '{' + ', '.join(f'{k}: {v:.6g}' for k, v in values.items()) + '}'


def liquid_plant_argument(name: str) -> str:
    """The ``plant:=`` mapping of sim.launch for a bottle holding liquid ``name`` of the
    liquid table; exits naming the table's liquids for an unknown one."""
    from ..cell.config import load_liquids
    liquids = load_liquids()
    if name not in liquids:
        raise SystemExit(f'pour_amount_batch: --liquid-plant: no liquid {name!r} in '
                         f'config/liquids.yaml (one of {", ".join(sorted(liquids))})')
    liquid = liquids[name]
    return _mapping({'density': liquid.density, 'viscosity_factor': liquid.viscosity_factor})


def run(args: argparse.Namespace) -> None:
    import actionlib
    import rospy

    from tams_pour.msg import LiquidState, PourAmountAction, PourAmountGoal
    from tams_pour.srv import SetLiquid

    from ..files import write_text_atomic
    cli.wait_for_master('pour_amount_batch', args.timeout)
    rospy.init_node('pour_amount_batch', anonymous=True, disable_signals=True)
    client = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    if not client.wait_for_server(rospy.Duration(args.timeout)):
        raise SystemExit('pour_amount_batch: no /pourAmount action server (is pour.launch '
                         'running?)')
    set_liquid = rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid)
    set_liquid.wait_for_service(args.timeout)
    if args.untuned:
        print(f'pour_amount_batch: {untuned(args.server)}', flush=True)
    truth: list = []
    rospy.Subscriber('/sim_cell/liquid', LiquidState, lambda m: truth.append(m), queue_size=5)
    rows = []
    print('| request | type | initial | loop | poured | spilled | error | within limits | '
          'motion |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    modes = [(sensor, False) for sensor in args.sensors] + (
        [('scale', True)] if args.open_loop else [])
    for amount, kind, fill in batch_requests(args.count, args.seed):
        for sensor, open_loop in modes:
            answer = set_liquid(fill, True, 1 if kind == 'spout' else 0)
            if not answer.success:
                raise SystemExit(f'pour_amount_batch: /sim_cell/set_liquid: {answer.message}')
            rospy.sleep(1.0)
            spilled_before = truth[-1].spilled if truth else 0.0
            result = cli.pour_goal('pour_amount_batch', client, PourAmountGoal(
                amount=amount, type=kind, motion_id=-1, open_loop=open_loop, sensor=sensor))
            rospy.sleep(0.5)
            spilled = (truth[-1].spilled - spilled_before) if truth else float('nan')
            row: dict[str, Any] = {
                'request_g': round(amount, 1), 'type': kind, 'initial_g': round(fill, 1),
                   'open_loop': open_loop, 'sensor': sensor,
                   'success': bool(result and result.success),
                   'poured_g': round(result.poured, 1) if result else None,
                   'spilled_g': round(spilled, 1), 'motion': result.motion_id if result else -1,
                   'reason': result.reason if result else 'no result'}
            row['error_g'] = (round(row['poured_g'] - amount, 1)
                              if row['poured_g'] is not None else None)
            row['within_limits'] = 'within the limits: True' in row['reason']
            rows.append(row)
            print(f"| {amount:.1f} g | {kind} | {fill:.0f} g | "
                  f"{'open' if open_loop else 'closed on the ' + sensor} | {row['poured_g']} g | "
                  f"{row['spilled_g']} g | {row['error_g']:+} g | {row['within_limits']} | "
                  f"{row['motion']} |" if row['error_g'] is not None else
                  f"| {amount:.1f} g | {kind} | {fill:.0f} g | failed: {row['reason']} |",
                  flush=True)
    for sensor, open_loop in modes:
        mine = [r for r in rows if r['open_loop'] == open_loop and r['sensor'] == sensor
                and r['error_g'] is not None]
        if mine:
            error = np.abs([r['error_g'] for r in mine])
            print(f"{'open loop' if open_loop else 'closed on the ' + sensor}: {len(mine)} "
                  f"pours, median "
                  f"|error| {np.median(error):.1f} g, max {error.max():.1f} g, max spilled "
                  f"{max(r['spilled_g'] for r in mine):.1f} g, within the limits "
                  f"{sum(r['within_limits'] for r in mine)}/{len(mine)}")
    closed = [r for r in rows if not r['open_loop'] and r['sensor'] == args.sensors[0]
              and r['error_g'] is not None]
    if args.untuned and len(closed) > 1:
        later = np.abs([r['error_g'] for r in closed[1:]])
        print(f"learning: first pour |error| {abs(closed[0]['error_g']):.1f} g; pours 2-"
              f"{len(closed)} median |error| {np.median(later):.1f} g, max {later.max():.1f} g")
    if args.out:
        write_text_atomic(args.out, json.dumps(rows, indent=1))


def sensors_list(text: str) -> tuple[str, ...]:
    """``--sensors``: names of :data:`~tams_pour.control.preparation.MEASURED_BY`."""
    from ..control.preparation import MEASURED_BY
    names = tuple(s.strip() for s in text.split(',') if s.strip())
    wrong = [s for s in names if s not in MEASURED_BY]
    if not names or wrong:
        raise argparse.ArgumentTypeError(f'{text!r}: sensors are {", ".join(MEASURED_BY)}, '
                                         'comma-separated')
    return names


def untuned(server: str) -> str:
    """Write the server's bottle and liquid into its learned database as never taught (the
    controller's values, :data:`~tams_pour.control.learning.UNTUNED_SPREAD` uncertain) and make
    it read them; returns what it did. Raises SystemExit where the server does not learn."""
    import dataclasses

    import rospy

    from ..cell.config import load_cell
    from ..control.controller import load_control_parameters
    from ..control.learning import UNTUNED_SPREAD, LearnedDatabase, prior_estimate
    from ..ros.params import config_path
    from ..ros.server_config import set_server_params
    learned = rospy.get_param(f'{server}/learned', None)
    if not learned:
        raise SystemExit(f'pour_amount_batch: --untuned: {server} does not learn (its ~learned '
                         'is empty or unset)')
    cell = load_cell(rospy.get_param(f'{server}/cell_config', config_path('cell.yaml')),
                     rospy.get_param(f'{server}/bottles_config', config_path('bottles.yaml')))
    control = load_control_parameters(rospy.get_param(f'{server}/pouring_config',
                                                      config_path('pouring.yaml')), cell.liquid)
    prior = dataclasses.replace(prior_estimate(control, cell.bottle, cell.liquid.name,
                                               UNTUNED_SPREAD),
                                by='pour_amount_batch --untuned')
    LearnedDatabase(learned).store(cell.bottle.name, cell.liquid.name, prior)
    set_server_params(server, {'learned': learned})
    return (f'{cell.bottle.name} with {cell.liquid.name} untuned in {learned} (the '
            f'controller\'s values {UNTUNED_SPREAD:.0%} uncertain)')
