"""Records one bag of a person pouring (thesis 5.3, listing 5.1): ``record.launch``.

    roslaunch tams_pour record.launch config:=N person:=NAME [root:=DIR] [camera:=true]

Records the recording contract's topics (docs/recording_format.md: the bottle mouth, the
scale, tf and tf_static with the glass; the camera image with ``~camera``; also the tracking
and scale status, for a later look at what went wrong) with ``rosbag record`` into
``<root>/<configuration>/<person>/<n>.bag``, ``n`` counted up from the bags already there
(:func:`~tams_pour.motion.recording.next_bag_path`). A configuration outside table 5.1, a bad
name, or an existing bag (``~number`` given) is refused before anything is recorded.

Every ``~status_period`` s it prints one line, so the person running the experiment sees a
problem at once::

    [record 3/anna/2.bag 01:23 4.1 MB] pose 240 Hz | scale 0.652 kg stable |
        tracking: tracked, 240 Hz | scale: reading 10 Hz          (one line)

A problem is marked ``!!``: ``pose 0 Hz`` (nothing from the mouth publisher), ``tracking:
LOST ...``, ``scale: no readings`` or ``scale: DISCONNECTED``. The recording ends
with Ctrl-C or the ``~stop`` service (``std_srvs/Trigger``, answering with the bag); the bag
is complete only then (rosbag writes ``<n>.bag.active`` until it closes).

Parameters (private): config, person (required), root (``~/tams_pour_recordings``), number
(0: the next), camera (false), pose_topic (``/bottle/pose``), weight_topic
(``/scale/weight``), stable_topic (``/scale/stable``), image_topic
(``/camera/image_raw``), tracking_topic (``/bottle/tracking``), scale_status_topic
(``/scale/status``), status_period (s, 1).
"""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time

import rospy
from geometry_msgs.msg import PoseStamped
from roslib.packages import find_node
from std_msgs.msg import Bool, Float64, String
from std_srvs.srv import Trigger, TriggerResponse

from ..motion.recording import next_bag_path
from ..ros.params import param


class Recorder:
    def __init__(self, path: str, topics: list[str], status_topics: dict[str, str],
                 root: str, period: float = 1.0) -> None:
        self.path, self.topics, self.root, self.period = path, topics, root, period
        self.name = os.path.relpath(path, root)
        self._poses: list[float] = []
        self._weight: float | None = None
        self._stable: bool | None = None
        self._tracking = 'no status yet (is mouth_publisher running?)'
        self._scale = 'no status yet (is scale_driver running?)'
        self._lock = threading.Lock()
        self._process: subprocess.Popen | None = None
        self._stop_lock = threading.Lock()
        self._ended: str | None = None
        self._started = time.monotonic()
        rospy.Subscriber(status_topics['pose'], PoseStamped, self._on_pose, queue_size=100)
        rospy.Subscriber(status_topics['weight'], Float64, self._on_weight, queue_size=10)
        rospy.Subscriber(status_topics['stable'], Bool, self._on_stable, queue_size=10)
        rospy.Subscriber(status_topics['tracking'], String, self._on_tracking, queue_size=5)
        rospy.Subscriber(status_topics['scale'], String, self._on_scale_status, queue_size=5)

    # -- what comes in ---------------------------------------------------------------------

    def _on_pose(self, _msg) -> None:
        with self._lock:
            self._poses.append(time.monotonic())

    def _on_weight(self, msg) -> None:
        self._weight = msg.data

    def _on_stable(self, msg) -> None:
        self._stable = msg.data

    def _on_tracking(self, msg) -> None:
        self._tracking = msg.data

    def _on_scale_status(self, msg) -> None:
        self._scale = msg.data

    # -- recording -------------------------------------------------------------------------

    def start(self) -> None:
        os.makedirs(os.path.dirname(self.path), exist_ok=True)
        # the recorder itself, not the `rosbag record` wrapper: the wrapper runs it as a child
        # and leaves on SIGINT before the child has closed the bag
        found = find_node('rosbag', 'record')
        command = [*(found[:1] or ['rosbag', 'record']), '--quiet', '-O', self.path,
                   *self.topics]
        # its own process group: a Ctrl-C of the launch reaches it through us, in order
        self._process = subprocess.Popen(command, start_new_session=True)
        self._started = time.monotonic()
        rospy.loginfo('record: %s <- %s', self.path, ' '.join(self.topics))

    def stop(self) -> str:
        """End the recording (once; again returns the same); returns what happened (the bag
        and its size, or the failure)."""
        with self._stop_lock:
            if self._ended is None:
                self._ended = self._stop()
            return self._ended

    def _stop(self) -> str:
        process = self._process
        if process is None:
            return 'not recording'
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)          # the group: a wrapper's child too
            try:
                process.wait(15.0)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
        deadline = time.monotonic() + 5.0                   # the rename after the close
        while os.path.exists(self.path + '.active') and time.monotonic() < deadline:
            time.sleep(0.05)
        self._process = None
        if os.path.exists(self.path):
            size = os.path.getsize(self.path) / 1e6
            return f'recorded {self.path} ({size:.1f} MB, {self._clock()})'
        return (f'rosbag record ended with code {process.returncode} and did not close '
                f'{self.path} (look for {self.path}.active)')

    def _clock(self) -> str:
        seconds = int(time.monotonic() - self._started)
        return f'{seconds // 60:02d}:{seconds % 60:02d}'

    def line(self) -> str:
        """The live status line (module docstring)."""
        now = time.monotonic()
        with self._lock:
            self._poses = [t for t in self._poses if t >= now - 1.0]
            rate = len(self._poses)
        active = self.path + '.active'
        size = os.path.getsize(active) / 1e6 if os.path.exists(active) else 0.0
        parts = [f'pose {rate} Hz' if rate else '!! pose 0 Hz: no mouth poses']
        if self._weight is None:
            parts.append('!! scale: no reading')
        else:
            flag = {True: ' stable', False: ' unstable', None: ''}[self._stable]
            parts.append(f'scale {self._weight:.3f} kg{flag}')
        tracking = f'tracking: {self._tracking}'
        parts.append(tracking if self._tracking.startswith('tracked') else '!! ' + tracking)
        scale = f'scale: {self._scale}'
        parts.append(scale if self._scale.startswith('reading') else '!! ' + scale)
        return f'[record {self.name} {self._clock()} {size:.1f} MB] ' + ' | '.join(parts)

    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None


def main() -> None:
    rospy.init_node('record', disable_signals=False)
    try:
        configuration = param('config', 0)
        person = param('person', '')
        root = os.path.expanduser(param('root', '~/tams_pour_recordings'))
        number = param('number', 0)
        path = next_bag_path(root, configuration, person)
        if number:
            path = os.path.join(os.path.dirname(path), f'{number}.bag')
            for existing in (path, path + '.active'):
                if os.path.exists(existing):
                    raise ValueError(f'{existing} exists: recordings are never overwritten '
                                     '(leave ~number at 0 for the next free one)')
        topics = [param('pose_topic', '/bottle/pose'), param('weight_topic', '/scale/weight'),
                  param('stable_topic', '/scale/stable'), '/tf', '/tf_static',
                  param('tracking_topic', '/bottle/tracking'),
                  param('scale_status_topic', '/scale/status')]
        if param('camera', False):
            topics.append(param('image_topic', '/camera/image_raw'))
        period = param('status_period', 1.0)
    except ValueError as err:
        rospy.logfatal('record: %s', err)
        raise SystemExit(1) from err
    recorder = Recorder(path, topics, {'pose': topics[0], 'weight': topics[1],
                                       'stable': topics[2], 'tracking': topics[5],
                                       'scale': topics[6]}, root, period)
    done = threading.Event()

    def on_stop(_request) -> TriggerResponse:
        message = recorder.stop()
        done.set()
        return TriggerResponse(success=os.path.exists(path), message=message)

    recorder.start()
    rospy.Service('~stop', Trigger, on_stop)
    rospy.on_shutdown(recorder.stop)
    while not rospy.is_shutdown() and not done.is_set():
        if not recorder.running():
            rospy.logerr('record: rosbag record stopped by itself; %s', recorder.stop())
            raise SystemExit(1)
        print(recorder.line(), flush=True)
        done.wait(period)
    print(f'record: {recorder.stop()}', flush=True)
    if done.is_set():
        time.sleep(1.0)                     # the ~stop caller gets its answer before we exit
