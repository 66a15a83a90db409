"""Calibrating the recording lab (thesis 5.2, 5.4), in the order a lab does it.

    rosrun tams_pour calibrate mouth                      # the mouth on the rigid body
    rosrun tams_pour calibrate bottle --bottle water_075  # its empty weight, from the scale
    rosrun tams_pour calibrate glass                      # where the glass stands

(mouth and glass write ``~/tams_pour_recordings/{mouth,glass}.yaml`` unless ``--out``,
where record.launch looks for them.)

``mouth``: hold the bottle mouth in one point (a dimple in the table) and turn the bottle
about it for ``--duration`` s, then stand it upright and still (on the scale); the pivot
calibration (:func:`~tams_pour.lab.calibration.pivot_calibration`) gives the mouth on the
rigid body with its residual, the upright stand its rotation. Writes the offset YAML that
``mouth_publisher _offset:=`` reads. Input: the driver's rigid body (``--body-topic``).

``bottle``: the empty bottle on the scale; the mean of ``--duration`` s of still (and, where
the scale flags it, stable) readings goes into the bottle database (``--bottles``, the line
``empty_mass:`` of the bottle, comments kept) and is printed as the extractor's
``--bottle-weight``.

``glass``: hold the bottle mouth at the inside bottom centre of the glass; the mouth pose
(``--pose-topic``, from mouth_publisher) averaged over a still second is the glass frame
(z up, x the mouth's heading). Writes the glass calibration YAML (the extractor's
``--glass-calibration``) and, with ``--launch``, a launch snippet that publishes it on
/tf_static for record.launch (``glass:=`` takes the YAML directly).

Every output is written atomically; nothing is written when the input was not good enough
(the reason is printed, exit 1).
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import threading
import time

import numpy as np

from .. import cli
from ..cell.config import CONFIG_DIR
from ..errors import RequestRefused
from ..files import write_text_atomic
from ..geometry.transforms import transform_from
from ..lab.calibration import (
    glass_from_mouth,
    mean_pose,
    pivot_calibration,
    still_window,
    transform_yaml,
    upright_rotation,
)
from ..lab.mouth_tracking import save_mouth_offset
from ..ros.conversions import transform_from_pose

#: where record.launch looks for the calibrations (its root's default)
RECORDINGS = os.path.expanduser('~/tams_pour_recordings')


class _Poses:
    """Stamped poses (4, 4) of a PoseStamped topic (thread-safe); NaN poses are counted."""

    def __init__(self, topic: str) -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []
        self.lost = 0
        self._lock = threading.Lock()
        self._sub = rospy.Subscriber(topic, PoseStamped, self._on_pose, queue_size=500)

    def _on_pose(self, msg) -> None:
        with self._lock:
            try:
                pose = transform_from_pose(msg.pose)
            except ValueError:                   # NaN or no rotation: the body is not seen
                self.lost += 1
                return
            self.times.append(msg.header.stamp.to_sec())
            self.poses.append(pose)

    def since(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            times = np.array(self.times)
            keep = times >= t
            return times[keep], np.array(self.poses)[keep] if keep.any() else np.zeros((0, 4, 4))


def _now() -> float:
    import rospy
    return rospy.get_time()


def _wait_still(poses: _Poses, since: float, duration: float, tolerance: float,
                timeout: float, what: str) -> np.ndarray:
    """The poses of the first still window of ``duration`` s after ``since``; prints how far
    from still the mouth is while waiting."""
    deadline = time.monotonic() + timeout
    said = 0.0
    while time.monotonic() < deadline:
        times, found = poses.since(since)
        if len(times) >= 3:
            window = still_window(times, found[:, :3, 3], duration, tolerance)
            if window is not None:
                return found[window]
            if time.monotonic() - said > 1.0:
                said = time.monotonic()
                recent = found[times >= times[-1] - duration][:, :3, 3]
                spread = np.max(np.linalg.norm(recent - recent.mean(axis=0), axis=1))
                print(f'calibrate: {what}: hold still ({spread * 1000:.1f} mm of movement in '
                      f'the last {duration:g} s, {tolerance * 1000:.1f} mm allowed)', flush=True)
        time.sleep(0.1)
    raise RequestRefused(f'{what}: no still {duration:g} s within {timeout:g} s '
                         f'({poses.lost} NaN poses: is the body tracked?)')


def calibrate_mouth(args: argparse.Namespace) -> None:
    import rospy
    poses = _Poses(args.body_topic)
    print(f'calibrate mouth: hold the bottle mouth in one point and turn the bottle about it '
          f'(tilt it 20-40 deg all round) for {args.duration:g} s; starting now', flush=True)
    start = _now()
    rospy.sleep(args.duration)
    times, turning = poses.since(start)
    if len(times) < 10:
        raise RequestRefused(f'{len(times)} poses on {args.body_topic} in {args.duration:g} s '
                             f'({poses.lost} NaN): is the mocap driver publishing the body?')
    result = pivot_calibration(turning)
    print(f'calibrate mouth: pivot from {len(times)} poses, turned {np.degrees(result.turn):.0f}'
          f' deg: the mouth at {np.round(result.offset * 1000, 1).tolist()} mm on the body, '
          f'residual {result.rms * 1000:.2f} mm rms, {result.residuals.max() * 1000:.2f} mm '
          'max', flush=True)
    if result.rms > args.max_residual:
        raise RequestRefused(f'the pivot residual {result.rms * 1000:.2f} mm rms is over '
                             f'{args.max_residual * 1000:.1f} mm: the mouth slipped; again, '
                             'with the mouth in a dimple')
    print('calibrate mouth: now stand the bottle upright and still (on the scale)', flush=True)
    upright = _wait_still(poses, _now(), 1.0, args.tolerance, args.timeout, 'upright stand')
    body = mean_pose(upright)
    offset = transform_from(upright_rotation(body), result.offset)
    save_mouth_offset(args.out, offset, args.body_frame,
                      f'the bottle mouth on the rigid body {args.body_topic}: rosrun tams_pour '
                      f'calibrate mouth, {time.strftime("%Y-%m-%d %H:%M")}\npivot: '
                      f'{len(times)} poses, turned {np.degrees(result.turn):.0f} deg, residual '
                      f'{result.rms * 1000:.2f} mm rms')
    print(f'calibrate mouth: wrote {args.out} (mouth_publisher _offset:={args.out})')


def calibrate_glass(args: argparse.Namespace) -> None:
    poses = _Poses(args.pose_topic)
    print('calibrate glass: hold the bottle mouth at the inside bottom centre of the glass, '
          'still', flush=True)
    held = _wait_still(poses, _now(), args.duration, args.tolerance, args.timeout, 'the glass')
    mouth = mean_pose(held)
    world2glass = glass_from_mouth(mouth)
    comment = (f'world -> glass: rosrun tams_pour calibrate glass, '
               f'{time.strftime("%Y-%m-%d %H:%M")}, the mouth ({args.pose_topic}) held still '
               f'{args.duration:g} s ({len(held)} poses)')
    write_text_atomic(args.out, transform_yaml(args.world_frame, args.glass_frame, world2glass,
                                               comment))
    print(f'calibrate glass: the glass at {np.round(world2glass[:3, 3], 4).tolist()} m in '
          f'{args.world_frame}; wrote {args.out} (extract --glass-calibration {args.out}; '
          f'record.launch glass:={args.out})')
    if args.launch:
        write_text_atomic(args.launch, _glass_launch(os.path.abspath(args.out)))
        print(f'calibrate glass: wrote {args.launch} (<include file="{args.launch}"/>)')


def _glass_launch(path: str) -> str:
    return ('<launch>\n'
            '  <!-- the glass calibrated by rosrun tams_pour calibrate glass, on /tf_static -->\n'
            '  <node pkg="tams_pour" type="lab_frames" name="glass_frame">\n'
            f'    <param name="glass_calibration" value="{path}"/>\n'
            '  </node>\n'
            '</launch>\n')


def calibrate_bottle(args: argparse.Namespace) -> None:
    import rospy
    from std_msgs.msg import Bool, Float64
    readings: list[tuple[float, float]] = []
    flags: list[tuple[float, bool]] = []
    rospy.Subscriber(args.weight_topic, Float64,
                     lambda m: readings.append((time.monotonic(), m.data)), queue_size=50)
    rospy.Subscriber(args.stable_topic, Bool,
                     lambda m: flags.append((time.monotonic(), m.data)), queue_size=50)
    unit = 1e-3 if args.unit == 'g' else 1.0
    print(f'calibrate bottle: put the empty, dry bottle {args.bottle!r} on the scale', flush=True)
    deadline = time.monotonic() + args.timeout
    while time.monotonic() < deadline:
        time.sleep(0.2)
        now = time.monotonic()
        window = [v * unit for t, v in readings if t >= now - args.duration]
        unstable = any(not f for t, f in flags if t >= now - args.duration)
        covered = readings and now - readings[0][0] >= args.duration
        if covered and len(window) >= 3 and not unstable and window[0] > 0.005 and \
                max(window) - min(window) <= args.spread:
            mass = float(np.mean(window))
            _set_empty_mass(args.bottles, args.bottle, mass)
            print(f'calibrate bottle: {args.bottle} weighs {mass * 1000:.1f} g empty '
                  f'({len(window)} readings); wrote {args.bottles} (extract --bottle-weight '
                  f'{mass:.4f})')
            return
    raise RequestRefused(f'no still reading of a bottle on {args.weight_topic} within '
                         f'{args.timeout:g} s ({len(readings)} readings)')


def _set_empty_mass(path: str, bottle: str, mass: float) -> None:
    """Replace the ``empty_mass:`` line of ``bottle`` in the YAML ``path`` (its comments and
    layout kept); raises RequestRefused when the bottle or its line is not there."""
    with open(path) as f:
        lines = f.read().splitlines(keepends=True)
    inside = False
    for i, line in enumerate(lines):
        if re.match(r'^\S', line):
            inside = line.split(':', 1)[0].strip() == bottle
        elif inside:
            match = re.match(r'^(\s+empty_mass:\s*)([^#\s]+)(.*)$', line.rstrip('\n'))
            if match:
                lines[i] = f'{match.group(1)}{mass:.4f}{match.group(3)}\n'
                write_text_atomic(path, ''.join(lines))
                return
    raise RequestRefused(f'{path}: no bottle {bottle!r} with an empty_mass line (add the '
                         'bottle\'s geometry first)')


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='calibrate', description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest='what', required=True)
    mouth = commands.add_parser('mouth', help='the mouth on the mocap rigid body (pivot)')
    mouth.add_argument('--body-topic', default='/mocap/bottle/pose',
                       help='the driver\'s rigid body (geometry_msgs/PoseStamped)')
    mouth.add_argument('--body-frame', default='bottle_body', help='its name in the YAML')
    mouth.add_argument('--duration', type=cli.in_range(2.0), default=8.0,
                       help='s of turning about the held mouth (8)')
    mouth.add_argument('--max-residual', type=cli.in_range(0.0), default=0.002,
                       help='m rms the pivot may miss by (0.002)')
    mouth.add_argument('--out', type=cli.output_file,
                       default=os.path.join(RECORDINGS, 'mouth.yaml'),
                       help='offset YAML (~/tams_pour_recordings/mouth.yaml, where '
                            'record.launch looks)')
    glass = commands.add_parser('glass', help='the glass, from the mouth held in it')
    glass.add_argument('--pose-topic', default='/bottle/pose', help='the mouth (PoseStamped)')
    glass.add_argument('--duration', type=cli.in_range(0.2), default=1.0,
                       help='s the mouth must be still (1)')
    glass.add_argument('--world-frame', default='world')
    glass.add_argument('--glass-frame', default='glass')
    glass.add_argument('--out', type=cli.output_file,
                       default=os.path.join(RECORDINGS, 'glass.yaml'),
                       help='calibration YAML (~/tams_pour_recordings/glass.yaml, where '
                            'record.launch looks)')
    glass.add_argument('--launch', type=cli.output_file, default='',
                       help='also a launch snippet publishing it on /tf_static')
    bottle = commands.add_parser('bottle', help='the empty bottle\'s weight, from the scale')
    bottle.add_argument('--bottle', required=True, help='its name in the bottle database')
    bottle.add_argument('--bottles', type=cli.existing_file,
                        default=os.path.join(CONFIG_DIR, 'bottles.yaml'),
                        help='the bottle database (config/bottles.yaml)')
    bottle.add_argument('--weight-topic', default='/scale/weight')
    bottle.add_argument('--stable-topic', default='/scale/stable')
    bottle.add_argument('--unit', choices=('kg', 'g'), default='kg')
    bottle.add_argument('--duration', type=cli.in_range(0.2), default=2.0,
                        help='s of still readings to average (2)')
    bottle.add_argument('--spread', type=cli.in_range(0.0), default=0.002,
                        help='kg the readings may vary by (0.002)')
    for sub in (mouth, glass):
        sub.add_argument('--tolerance', type=cli.in_range(0.0), default=0.001,
                         help='m a still mouth may move (0.001)')
    for sub in (mouth, glass, bottle):
        sub.add_argument('--timeout', type=cli.in_range(0.0), default=60.0,
                         help='s to wait for the input (60)')
    args = parser.parse_args(argv)
    for path in (getattr(args, 'out', ''), getattr(args, 'launch', '')):
        if path:
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    cli.wait_for_master('calibrate', 10.0)
    import rospy
    rospy.init_node(f'calibrate_{args.what}', anonymous=True, disable_signals=True)
    try:
        {'mouth': calibrate_mouth, 'glass': calibrate_glass,
         'bottle': calibrate_bottle}[args.what](args)
    except (RequestRefused, OSError) as err:
        sys.exit(f'calibrate {args.what}: {err}')
