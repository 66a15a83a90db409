"""Pour many motions on the running cell and tabulate them like thesis table 7.2.

    roslaunch tams_pour pour.launch rviz:=false &
    rosrun tams_pour pour_batch --count 20 --kernels 0 20 [--out results.json]

Calls /pour for valid motions (every configuration in turn), with each kernel count in turn
(set as /trajectory_server/planner/kernels, then ``/trajectory_server/reload``), and collects
/tams_pour/pour_result: the human's
and the robot's poured grams (liquid model on the executed joint states), spilled grams,
duration ratio and synchronised deviation, and whether the executed samples stayed inside the
limits. Prints the table and its medians; runs in real time on the (simulated) arm.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .. import cli
from ..motion.motion import Motion


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='pour_batch', description=__doc__.splitlines()[0])
    parser.add_argument('--count', type=cli.count(1), default=20, help='motions per kernel count')
    parser.add_argument('--kernels', type=cli.count(0), nargs='+', default=[0, 20])
    parser.add_argument('--configs', type=cli.count(1, 9), nargs='+', default=[],
                        help='only these configurations (table 5.1)')
    parser.add_argument('--trajectories', type=cli.existing_file, default=None,
                        help='bag of the server (default: its ~trajectories parameter)')
    parser.add_argument('--out', type=cli.output_file, default=None,
                        help='write the rows as JSON')
    parser.add_argument('--timeout', type=cli.positive, default=30.0,
                        help='s to wait for the master and the trajectory server')
    args = parser.parse_args(argv)
    cli.interruptible('pour_batch', lambda: run(args))


def run(args: argparse.Namespace) -> None:
    import rospy

    from ..errors import ConfigError
    from ..files import write_text_atomic
    from ..ros.motion_msgs import load_motions
    from ..ros.pour_client import PourClient
    from ..ros.server_config import set_server_params
    cli.wait_for_master('pour_batch', args.timeout)
    rospy.init_node('pour_batch', anonymous=True, disable_signals=True)
    bag = args.trajectories or rospy.get_param('/trajectory_server/trajectories')
    valid = [m for m in load_motions(bag) if m.meta.valid
             and (not args.configs or m.meta.configuration in args.configs)]
    by_config: dict[int, list] = {}
    for m in valid:
        by_config.setdefault(m.meta.configuration, []).append(m)
    chosen: list[Motion] = []
    while len(chosen) < min(args.count, len(valid)):            # configurations in turn
        for config in sorted(by_config):
            if by_config[config] and len(chosen) < args.count:
                chosen.append(by_config[config].pop(0))
    try:
        client = PourClient(args.timeout)
    except rospy.ROSException as err:
        sys.exit(f'pour_batch: {err} (is pour.launch running?)')
    rows = []
    for kernels in args.kernels:
        try:
            set_server_params('/trajectory_server', {'planner/kernels': kernels}, args.timeout)
        except ConfigError as err:
            sys.exit(f'pour_batch: {err}')
        for k, m in enumerate(chosen, 1):
            ok, report = client.pour(m.meta.id)
            row = {'motion': m.meta.id, 'kernels': kernels, 'success': ok}
            row.update(report or {})
            rows.append(row)
            print(f'[kernels {kernels}: {k}/{len(chosen)}] motion {m.meta.id} (config '
                  f'{m.meta.configuration}): ' + (
                      f"human {row['human_poured_g']:.0f} g / robot {row['robot_poured_g']:.0f}"
                      f" g, spilled {row['robot_spilled_g']:.0f} g, ratio "
                      f"{row['duration_ratio']:.2f}, deviation {row['deviation_median_mm']:.1f} mm,"
                      f" within limits {row['executed_within_limits']}"
                      if 'robot_poured_g' in row else f"failed: {row.get('reason', '')}"),
                  flush=True)
    if args.out:
        write_text_atomic(args.out, json.dumps(rows, indent=1) + '\n')
    print(f'{"kernels":>7} {"pours":>5} {"planned":>7} {"human g":>8} {"robot g":>8} '
          f'{"|error| g":>9} {"spilled g":>9} {"ratio":>6} {"bound":>6} {"dev mm":>6} '
          f'{"in limits":>9}')
    for kernels in args.kernels:
        done = [r for r in rows if r['kernels'] == kernels and 'robot_poured_g' in r]
        if not done:
            print(f'{kernels:>7} no pour executed')
            continue

        def med(key: str, done: list = done) -> float:      # null (not finite) values left out
            return float(np.median([r[key] for r in done if r[key] is not None]))
        error = float(np.median([abs(r['robot_poured_g'] - r['human_poured_g']) for r in done]))
        print(f'{kernels:>7} {len([r for r in rows if r["kernels"] == kernels]):>5} '
              f'{len(done):>7} {med("human_poured_g"):>8.1f} {med("robot_poured_g"):>8.1f} '
              f'{error:>9.1f} {med("robot_spilled_g"):>9.1f} {med("duration_ratio"):>6.2f} '
              f'{med("duration_ratio_bound"):>6.2f} '
              f'{med("deviation_median_mm"):>6.1f} '
              f'{sum(r["executed_within_limits"] for r in done):>5}/{len(done)}')
    if not any('robot_poured_g' in r for r in rows):
        sys.exit(1)
