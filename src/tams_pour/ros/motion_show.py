"""Extracted motions in rviz while the extractor runs (thesis 6.1.3): a bag at once or one
motion after the other, failed motions black with their out-of-area poses red."""
from __future__ import annotations

import rospy
from visualization_msgs.msg import MarkerArray

from ..motion.extraction import ExtractedMotion
from .markers import motion_markers

__all__ = ['MotionShow']


class MotionShow:
    """Publishes extracted motions as markers: a bag at once or motion by motion (6.1.3)."""

    def __init__(self, whole_bag: bool, delay: float = 1.0, color_map: str = 'time',
                 topic: str = '/tams_pour/markers') -> None:
        if not rospy.core.is_initialized():
            rospy.init_node('extract', anonymous=True, disable_signals=True)
        self.whole_bag = whole_bag
        self.delay = delay
        self.color_map = color_map
        self.pub = rospy.Publisher(topic, MarkerArray, queue_size=2, latch=True)

    def __call__(self, bag: str, motions: list[ExtractedMotion]) -> None:
        groups = [motions] if self.whole_bag else [[m] for m in motions]
        for group in groups:
            if rospy.is_shutdown():
                return
            self.pub.publish(motion_markers([m.motion for m in group], self.color_map,
                                            [m.out_of_range for m in group]))
            rospy.sleep(self.delay)
