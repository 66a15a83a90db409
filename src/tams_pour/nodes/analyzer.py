"""The analyzer (thesis 6.2): select motions on the trajectory server and show them in rviz.

    rosrun tams_pour analyzer [--ids 3 7 12 | --configs 1 2 3 --poured-min 40 ...]
                              [--min-angle 50] [--max-distance 0.5] [--skip 3]
                              [--color time|tilt|direction|initial|poured] [--arrows]

Sends a ``/showTrajectory`` goal (listing 6.5), prints the progress and the matching motions,
and leaves the markers on ``/tams_pour/markers``. Needs a running trajectory_server.
"""
from __future__ import annotations

import argparse
import sys

from .. import cli
from ..motion.colours import COLOR_MAPS


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='analyzer', description=__doc__.splitlines()[0])
    parser.add_argument('--ids', type=cli.count(0), nargs='+', default=[], help='motions by id')
    parser.add_argument('--configs', type=cli.count(1, 9), nargs='+', default=[],
                        help='configurations (table 5.1) to keep')
    parser.add_argument('--poured-min', type=cli.count(0), default=0, help='g (0: no bound)')
    parser.add_argument('--poured-max', type=cli.count(0), default=0, help='g (0: no bound)')
    parser.add_argument('--initial-min', type=cli.count(0), default=0, help='g (0: no bound)')
    parser.add_argument('--initial-max', type=cli.count(0), default=0, help='g (0: no bound)')
    parser.add_argument('--min-angle', type=cli.count(0, 180), default=0,
                        help='drop poses tilted less, deg')
    parser.add_argument('--max-distance', type=cli.in_range(0.0, low_open=False), default=0.0,
                        help='drop poses farther from the glass, m (0: keep)')
    parser.add_argument('--skip', type=cli.count(1), default=1, help='keep every n-th pose')
    parser.add_argument('--color', choices=COLOR_MAPS, default='time')
    parser.add_argument('--arrows', action='store_true', help='arrow view (fig. 6.2 right)')
    parser.add_argument('--server', default='/trajectory_server')
    parser.add_argument('--timeout', type=cli.positive, default=30.0,
                        help='s to wait for the master, the server and the result')
    args = parser.parse_args(argv)
    cli.wait_for_master('analyzer', args.timeout)
    import rospy

    from tams_pour.errors import ConfigError
    from tams_pour.msg import ShowTrajectoryGoal
    from tams_pour.ros.server_config import set_server_params
    from tams_pour.ros.show_client import ShowClient
    rospy.init_node('analyzer', anonymous=True, disable_signals=True)
    try:
        set_server_params(args.server, {'color_map': args.color,
                                        'view': 'arrows' if args.arrows else 'line'},
                          args.timeout)
    except ConfigError as err:
        sys.exit(f'analyzer: {err} (is the trajectory_server running?)')
    client = ShowClient('/showTrajectory')
    if not client.wait_for_server(args.timeout):
        sys.exit('analyzer: no /showTrajectory server (is the trajectory_server running?)')
    goal = ShowTrajectoryGoal(trajectory_ids=args.ids, configurationFilters=args.configs,
                              filter=not args.ids, pour_amount_max=args.poured_max,
                              initial_amount_max=args.initial_max,
                              pour_amount_min=args.poured_min,
                              initial_amount_min=args.initial_min, min_angle=args.min_angle,
                              skip=args.skip, max_distance=args.max_distance)

    def on_state(state: dict) -> None:
        print(f'\ranalyzer: {state["stage"]} {state["done"]}/{state["total"]}', end='',
              flush=True)
    result, states = client.show(goal, args.timeout, on_state)
    print()
    if not result or not result.success:
        sys.exit(f'analyzer: {client.status_text() or "no result within the timeout"}')
    last = states[-1] if states else {}
    rows = last.get('motions', [])
    print(f'{"id":>4} {"config":>6} {"initial g":>9} {"poured g":>8} {"valid":>5} {"s":>6}')
    for r in rows:
        print(f'{r["id"]:>4} {r["configuration"]:>6} {r["initial"]:>9.0f} {r["poured"]:>8.0f} '
              f'{str(r["valid"]):>5} {r["duration"]:>6.2f}')
    print(f'analyzer: {len(rows)} motions shown, coloured by {args.color}')
