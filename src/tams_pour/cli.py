"""Argument types for the command-line tools: bad input is refused while the arguments are
parsed, before any work, with argparse's one-line error naming the argument and exit code 2.

    parser.add_argument('--kernels', type=count(0), default=20)
    parser.add_argument('--json', type=output_file)
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable

__all__ = ['count', 'positive', 'in_range', 'existing_file', 'existing_folder', 'output_file',
           'output_folder', 'interruptible', 'wait_for_master']


def count(least: int, most: int | None = None) -> Callable[[str], int]:
    """An integer >= ``least`` (and <= ``most``)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a whole number, got {text!r}') from None
        if value < least or (most is not None and value > most):
            bound = f'from {least} to {most}' if most is not None else f'>= {least}'
            raise argparse.ArgumentTypeError(f'must be {bound}, got {value}')
        return value
    parse.__name__ = 'count'
    return parse


def in_range(low: float, high: float = math.inf, low_open: bool = True) -> Callable[[str], float]:
    """A finite number in (low, high] (or [low, high] with ``low_open=False``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
        below = value <= low if low_open else value < low
        if not math.isfinite(value) or below or value > high:
            left = '(' if low_open else '['
            raise argparse.ArgumentTypeError(f'must be in {left}{low:g}, {high:g}], got {text}')
        return value
    parse.__name__ = 'number'
    return parse


positive = in_range(0.0)


def existing_file(path: str) -> str:
    if not path:                       # '' is 'not given' (argparse applies types to defaults)
        return path
    if not os.path.exists(path):
        raise argparse.ArgumentTypeError(f'{path}: no such file')
    if os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a folder, not a file')
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f'{path}: not readable')
    return path


def existing_folder(path: str) -> str:
    if not path:                       # '' is 'not given' (argparse applies types to defaults)
        return path
    if not os.path.exists(path):
        raise argparse.ArgumentTypeError(f'{path}: no such folder')
    if not os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a file, not a folder')
    try:
        os.listdir(path)
    except OSError as err:
        raise argparse.ArgumentTypeError(f'{path}: cannot read the folder ({err.strerror})') \
            from None
    return path


def _writable_parent(path: str) -> None:
    parent = os.path.dirname(os.path.abspath(path))
    probe = parent
    while not os.path.exists(probe):                # created on writing: the first existing
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise argparse.ArgumentTypeError(f'{path}: {probe} is a file, not a folder')
    if not os.access(probe, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f'{path}: {probe} is not writable')
    # the permission bits do not tell (root may write anywhere by them, /proc takes no new
    # file): a file made and removed there does, before any work is done
    try:
        with tempfile.NamedTemporaryFile(dir=probe, prefix='.tams_pour_probe_'):
            pass
    except OSError as err:
        raise argparse.ArgumentTypeError(f'{path}: cannot create a file in {probe} '
                                         f'({err.strerror})') from None


def output_file(path: str) -> str:
    """A file to write: not a folder, its folder writable (or creatable)."""
    if not path:                       # '' is 'not given' (argparse applies types to defaults)
        return path
    if os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a folder, not a file')
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f'{path}: not writable')
    _writable_parent(path)
    return path


def output_folder(path: str) -> str:
    """A folder to write into: not a file, writable (or creatable)."""
    if not path:                       # '' is 'not given' (argparse applies types to defaults)
        return path
    if os.path.exists(path) and not os.path.isdir(path):
        raise argparse.ArgumentTypeError(f'{path}: is a file, not a folder')
    if os.path.isdir(path):
        if not os.access(path, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f'{path}: not writable')
    else:
        _writable_parent(path)
    return path


def interruptible(prog: str, main: Callable[[], None]) -> None:
    """Run ``main``; Ctrl-C ends it with one line (no traceback) and exit code 130."""
    try:
        main()
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        print(f'{prog}: interrupted; no output was changed', file=sys.stderr)
        sys.exit(130)


def pour_goal(prog: str, client, goal, timeout: float = 300.0):
    """Send a ``/pourAmount`` goal and wait for its result (None: none in ``timeout`` s, the
    goal cancelled). Ctrl-C cancels the goal and waits until the server says the bottle is
    upright (its result) before it ends the tool: a tool that dies leaves no pour running.
    An early result (``final`` false: a fault or cancel, told while the arm is on its way
    back) is returned once the server has published its measured outcome on
    ``/tams_pour/pour_result`` (it holds the cell until then: a next goal would be refused)."""
    import json
    import threading

    import rospy
    from std_msgs.msg import String
    measured = threading.Event()
    sent = rospy.get_time()

    def on_outcome(msg) -> None:
        data = json.loads(msg.data)
        if data.get('service') == '/pourAmount' and data.get('stamp', 0.0) >= sent:
            measured.set()
    outcomes = rospy.Subscriber('/tams_pour/pour_result', String, on_outcome, queue_size=10)
    try:
        return _wait_for_pour(prog, client, goal, timeout, measured)
    finally:
        outcomes.unregister()


def _wait_for_pour(prog: str, client, goal, timeout: float, measured):
    import rospy
    client.send_goal(goal)
    try:
        if not client.wait_for_result(rospy.Duration(timeout)):
            client.cancel_goal()
            return None
        result = client.get_result()
        if result is not None and not result.final and not measured.wait(120.0):
            print(f'{prog}: no measured outcome from /pourAmount in 120 s', file=sys.stderr)
        return result
    except KeyboardInterrupt:
        client.cancel_goal()
        print(f'{prog}: interrupted: the pour was cancelled; waiting for the bottle to be '
              f'upright', file=sys.stderr)
        if client.wait_for_result(rospy.Duration(30.0)):
            result = client.get_result()
            print(f'{prog}: {result.reason if result else "no result"}', file=sys.stderr)
        else:
            print(f'{prog}: no answer from /pourAmount in 30 s: check the arm', file=sys.stderr)
        raise


def wait_for_master(prog: str, timeout: float) -> None:
    """Exit 1 with a clear message when no ROS master answers within ``timeout`` s (rospy
    itself would keep trying for ever)."""
    import rosgraph
    deadline = time.monotonic() + timeout
    while not rosgraph.is_master_online():
        if time.monotonic() > deadline:
            sys.exit(f'{prog}: no ROS master at {rosgraph.get_master_uri()} after '
                     f'{timeout:g} s (start roscore or a launch file first)')
        time.sleep(0.2)
