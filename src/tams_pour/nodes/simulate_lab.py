"""Simulate the pouring lab: recordings (bags) of people pouring, with ground truth.

    rosrun tams_pour simulate_lab --out DIR --seed N [--bags 13] [--configs 1-9] [--persons K]

Writes ``DIR/<configuration>/<person>/<emptied bottles>.bag`` in the format of
docs/recording_format.md and ``DIR/ground_truth.json``. Deterministic for a seed. No master.

    rosrun tams_pour simulate_lab --live pivot|glass|record [--config N --person NAME
        --motions K --truth FILE] [--body-topic T] [--pty-link PATH] [--preset and]

plays a session live instead (:mod:`tams_pour.sim.live_lab`), for the recording tools
without hardware: the mocap rigid body on ``--body-topic`` (``geometry_msgs/PoseStamped``),
the scale as a byte stream on a pseudo-terminal linked at ``--pty-link`` (open it with
``scale_driver _port:=PATH``). ``pivot`` turns the bottle about its held mouth and stands it
empty on the scale (``calibrate mouth``, then ``calibrate bottle``), ``glass`` holds the mouth
at the glass (``calibrate glass``), ``record`` is a person pouring (``record.launch``); its
ground truth (``t0``, the session's start in ROS time, and the motions' times from it)
goes to ``--truth``. Needs a master.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

from .. import cli
from ..files import write_text_atomic
from ..sim.lab import RecordingPlan, load_lab, plan_recordings, simulate_recording


def parse_configs(text: str) -> list[int]:
    """'1-3,7' -> [1, 2, 3, 7]."""
    out: list[int] = []
    try:
        for part in text.split(','):
            if '-' in part:
                a, b = part.split('-')
                out += list(range(int(a), int(b) + 1))
            elif part.strip():
                out.append(int(part))
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'configurations like 1-9 or 1,3,7; got {text!r}') from err
    return out


def _simulate(args: tuple) -> tuple[str, list, int, float]:
    plan, lab_path, out = args
    from ..ros.bag_io import write_recording  # rosbag in the worker only
    lab = load_lab(lab_path)
    started = time.time()
    recording, truths = simulate_recording(plan, lab)
    write_recording(os.path.join(out, plan.path), recording, *lab.topics)
    return plan.path, [t.to_json() for t in truths], len(recording.pose_time), time.time() - started


def simulate(out: str, seed: int, n_bags: int = 13, configs=None, persons=None,
             lab_path=None, jobs: int = 0, quiet: bool = False) -> list[dict]:
    """Simulate the data set into ``out``; returns the ground truth (list of dicts)."""
    lab = load_lab(lab_path)
    plans: list[RecordingPlan] = plan_recordings(lab, seed, n_bags, configs, persons)
    jobs = jobs or min(len(plans), os.cpu_count() or 1)
    truth: dict[str, list] = {}
    work = [(p, lab_path, out) for p in plans]
    started = time.time()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for k, (path, truths, n_poses, seconds) in enumerate(pool.map(_simulate, work), 1):
            truth[path] = truths
            if not quiet:
                print(f'[{k}/{len(plans)}] {path}: {len(truths)} motions, {n_poses} poses '
                      f'({seconds:.1f} s)', flush=True)
    ordered = [m for p in plans for m in truth[p.path]]
    write_text_atomic(os.path.join(out, 'ground_truth.json'), json.dumps(ordered, indent=1) + '\n')
    if not quiet:
        valid = sum(m['valid'] for m in ordered)
        print(f'simulated {len(ordered)} motions in {len(plans)} recordings ({valid} valid) '
              f'in {time.time() - started:.1f} s -> {out}')
    return ordered


class LivePlayer:
    """Plays a session of the simulated lab live (:mod:`tams_pour.sim.live_lab`): each body
    pose as ``geometry_msgs/PoseStamped`` in the world frame at its time (stamped with it, as
    a mocap driver stamps the capture), each scale reading as a line of the chosen preset on
    the pseudo-terminal behind ``pty_link`` (:class:`~tams_pour.sim.pty_scale.PtyScale`).
    rospy is imported here, not with the module: the batch mode needs no ROS."""

    def __init__(self, body_topic: str, world_frame: str, pty_link: str,
                 preset: str = 'and') -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped

        from ..lab.scale_protocol import format_line
        from ..sim.pty_scale import PtyScale
        self.pub = rospy.Publisher(body_topic, PoseStamped, queue_size=100)
        self.world_frame = world_frame
        self.scale = PtyScale(pty_link)
        self.preset = preset
        format_line(preset, 0.0)                    # an unknown preset fails here, not later

    def play(self, session, progress: Callable[[str], None] | None = None,
             start_delay: float = 0.5) -> float:
        """Play ``session`` (a :class:`~tams_pour.sim.live_lab.LiveSession`) in real time;
        returns the ROS time (s) of its time 0."""
        import rospy
        from geometry_msgs.msg import PoseStamped

        from ..lab.scale_protocol import format_line
        from ..ros.conversions import pose_from_transform
        t0 = rospy.get_time() + start_delay
        poses, readings = 0, 0
        n_poses, n_readings = len(session.pose_time), len(session.weight_time)
        said = time.monotonic()
        message = PoseStamped()
        message.header.frame_id = self.world_frame
        while (poses < n_poses or readings < n_readings) and not rospy.is_shutdown():
            now = rospy.get_time() - t0
            while poses < n_poses and session.pose_time[poses] <= now:
                message.pose = pose_from_transform(session.world2body[poses])
                message.header.stamp = rospy.Time.from_sec(t0 + session.pose_time[poses])
                self.pub.publish(message)
                poses += 1
            while readings < n_readings and session.weight_time[readings] <= now:
                self.scale.send(format_line(self.preset, float(session.weight[readings]),
                                            bool(session.stable[readings])))
                readings += 1
            self.scale.read_commands()              # a polling driver's commands: unused
            if progress and time.monotonic() - said > 5.0:
                said = time.monotonic()
                progress(f'{now:.0f} of {session.duration:.0f} s played')
            time.sleep(0.002)
        return t0

    def close(self) -> None:
        self.scale.close()


def play_live(args: argparse.Namespace) -> None:
    """``--live``: one session played in real time (module docstring)."""
    import rospy

    from ..sim.lab import plan_recordings
    from ..sim.live_lab import glass_session, pivot_session, recording_session
    lab = load_lab(args.lab)
    if args.live == 'record':
        people = [p for p in lab.people if p.name == args.person]
        if not people:
            raise ValueError(f'--person {args.person!r}: not one of the lab\'s people '
                             f'{[p.name for p in lab.people]}')
        plan = plan_recordings(lab, args.seed, 1, [args.config])[0]
        plan = replace(plan, person=people[0], bottles=1)
        bag = args.bag or f'{args.config}/{args.person}/1.bag'
        session = recording_session(lab, plan, args.motions, bag)
    elif args.live == 'pivot':
        session = pivot_session(lab, args.seed)
    else:
        session = glass_session(lab, args.seed)
    cli.wait_for_master('simulate_lab', args.timeout)
    rospy.init_node('simulate_lab_live', disable_signals=True)
    player = LivePlayer(args.body_topic, lab.frames[0], args.pty_link, args.preset)
    print(f'simulate_lab: playing {args.live} ({session.duration:.0f} s): the body on '
          f'{args.body_topic}, the scale ({args.preset}) on {args.pty_link} -> '
          f'{player.scale.device}', flush=True)
    rospy.sleep(args.wait)                      # the subscribers connect
    try:
        t0 = player.play(session, lambda line: print(f'simulate_lab: {line}', flush=True))
    finally:
        player.close()
    if args.truth:
        truths = [m.to_json() for m in session.truths]
        write_text_atomic(args.truth, json.dumps({'t0': t0, 'motions': truths}, indent=1)
                          + '\n')
    print(f'simulate_lab: played {len(session.truths)} motions' if args.live == 'record'
          else f'simulate_lab: played {args.live}', flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='simulate_lab', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=cli.output_folder, help='output folder (batch mode)')
    parser.add_argument('--seed', type=cli.count(0), default=None)
    parser.add_argument('--live', choices=('pivot', 'glass', 'record'), default=None,
                        help='play a session live instead (needs a master)')
    parser.add_argument('--config', type=cli.count(1, 9), default=1,
                        help='--live record: the configuration of table 5.1 (1)')
    parser.add_argument('--person', default='anna', help='--live record: who pours (anna)')
    parser.add_argument('--motions', type=cli.count(1), default=3,
                        help='--live record: motions before the recording ends (3)')
    parser.add_argument('--truth', type=cli.output_file, default='',
                        help='--live record: the ground truth of the played motions (JSON)')
    parser.add_argument('--bag', default='',
                        help='--live record: the bag the truth names, relative to the '
                             'recordings\' root (<config>/<person>/1.bag)')
    parser.add_argument('--body-topic', default='/mocap/bottle/pose',
                        help='--live: the rigid body\'s PoseStamped topic')
    parser.add_argument('--pty-link', default='/tmp/tams_pour_scale',
                        help='--live: where the scale\'s terminal is linked')
    parser.add_argument('--preset', default='and', help='--live: the scale\'s line format')
    parser.add_argument('--wait', type=cli.in_range(0.0, low_open=False), default=1.0,
                        help='--live: s before playing (the subscribers connect)')
    parser.add_argument('--timeout', type=cli.in_range(0.0), default=10.0,
                        help='--live: s to wait for the master')
    parser.add_argument('--bags', type=cli.count(1), default=13, help='number of recordings (13)')
    parser.add_argument('--configs', type=parse_configs, default=None,
                        help='configurations of table 5.1 to record, e.g. 1-9 or 1,3,7')
    parser.add_argument('--persons', type=cli.count(1), default=None,
                        help='number of people (all)')
    parser.add_argument('--lab', type=cli.existing_file, default=None,
                        help='lab description (config/lab.yaml)')
    parser.add_argument('--jobs', type=cli.count(0), default=0,
                        help='parallel workers (0: the cores)')
    args = parser.parse_args(argv)
    if args.seed is None:
        args.seed = 0 if args.live else parser.error('--seed is required')
    try:
        if args.live:
            play_live(args)
        elif not args.out:
            parser.error('--out is required (or --live)')
        else:
            simulate(args.out, args.seed, args.bags, args.configs, args.persons, args.lab,
                     args.jobs)
    except ValueError as err:
        sys.exit(f'simulate_lab: {err}')
