"""Static tf of the recording lab: world -> table_top -> glass, from config/lab.yaml.

The motions of the analysis and the extraction are in the glass frame of the lab the people
were recorded in (thesis 5.2); rviz's fixed frame there is ``glass``, which nothing else
publishes when no cell runs. With ``~glass_calibration`` (the YAML ``calibrate glass``
writes) it publishes that world -> glass instead, for record.launch: the glass of a real lab.
Parameters (private): lab_config (default the package's), glass_calibration ('').
"""
from __future__ import annotations

import rospy
import tf2_ros

from ..lab.config import load_lab_setup
from ..ros.bag_io import BagError, glass_calibration
from ..ros.conversions import stamped_transform
from ..ros.params import param


def main() -> None:
    rospy.init_node('lab_frames')
    try:
        lab = load_lab_setup(param('lab_config', '') or None)
    except ValueError as err:
        rospy.logfatal('lab_frames: %s', err)
        raise SystemExit(1) from err
    cell = lab.cell
    world, table, glass = cell.world_frame, cell.table.frame, cell.glass.frame
    broadcaster = tf2_ros.StaticTransformBroadcaster()
    stamp = rospy.Time.now()
    calibration = param('glass_calibration', '')
    if calibration:
        try:
            parent, child, world2glass = glass_calibration(calibration)
        except BagError as err:
            rospy.logfatal('lab_frames: %s', err)
            raise SystemExit(1) from err
        broadcaster.sendTransform([stamped_transform(parent, child, world2glass, stamp)])
        rospy.loginfo('lab_frames: %s -> %s from %s', parent, child, calibration)
    else:
        broadcaster.sendTransform([stamped_transform(world, table, lab.world2table, stamp),
                                   stamped_transform(table, glass, lab.table2glass, stamp)])
        rospy.loginfo('lab_frames: %s -> %s -> %s (the recording lab)', world, table, glass)
    rospy.spin()
