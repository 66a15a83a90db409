"""Running a tornado event loop as a node's spin: it stops on Ctrl-C, SIGTERM (roslaunch) and
rospy shutdown (e.g. ``rosnode kill``). The nodes call ``rospy.init_node(...,
disable_signals=True)`` so that the signals reach this loop, not rospy's handlers."""
from __future__ import annotations

import signal

import rospy
import tornado.ioloop

__all__ = ['spin_event_loop']


def spin_event_loop() -> None:
    """Run the current IOLoop until a signal or rospy's shutdown stops it."""
    loop = tornado.ioloop.IOLoop.current()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: loop.add_callback_from_signal(loop.stop))
    rospy.on_shutdown(lambda: loop.add_callback(loop.stop))
    loop.start()
