"""rviz markers of motions (the visualizer of thesis 6.3): line strips with per-vertex colours.

Marker ids are stable: motion k of a view is id k in namespace ``motions``, so a new
selection replaces the old one (a DELETEALL marker comes first).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rospy
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..motion.colours import amount_range, motion_colors
from ..motion.motion import Motion

__all__ = ['motion_colors', 'line_strip', 'motion_markers', 'delete_all']


def delete_all(frame: str) -> Marker:
    m = Marker(action=Marker.DELETEALL)
    m.header.frame_id = frame
    return m


def line_strip(motion: Motion, colors: np.ndarray, marker_id: int, ns: str = 'motions',
               width: float = 0.002, stamp: rospy.Time | None = None) -> Marker:
    m = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, id=marker_id, ns=ns)
    m.header.frame_id = motion.frame
    m.header.stamp = stamp or rospy.Time(0)
    m.pose.orientation.w = 1.0
    m.scale.x = width
    m.points = [Point(*p) for p in motion.position]
    m.colors = [ColorRGBA(*c) for c in colors]
    return m


def motion_markers(motions: Sequence[Motion], color_map: str = 'time',
                   out_of_range: Sequence[np.ndarray] | None = None,
                   frame: str = 'glass') -> MarkerArray:
    """DELETEALL, then one line strip per motion (id = position in ``motions``); amount colours
    spread over the selection's amounts, with a text marker (ns ``legend``) naming the range."""
    array = MarkerArray(markers=[delete_all(frame)])
    span = amount_range(motions, color_map)
    for k, motion in enumerate(motions):
        out = out_of_range[k] if out_of_range is not None else None
        array.markers.append(line_strip(motion, motion_colors(motion, color_map, out, span), k))
    if color_map in ('initial', 'poured') and motions:
        text = Marker(type=Marker.TEXT_VIEW_FACING, action=Marker.ADD, id=0, ns='legend')
        text.header.frame_id = frame
        text.pose.position.z = 0.30
        text.pose.orientation.w = 1.0
        text.scale.z = 0.02
        text.color = ColorRGBA(1.0, 1.0, 1.0, 1.0)
        text.text = (f'{color_map} amount: yellow {span[0] * 1000:.0f} g -> red '
                     f'{span[1] * 1000:.0f} g')
        array.markers.append(text)
    return array


def arrow_markers(motions: Sequence[Motion], every: int = 3, ns: str = 'arrows',
                  length: float = 0.03) -> list[Marker]:
    """Every ``every``-th pose an arrow along the bottle axis and a flat box that shows the
    roll about it (thesis fig. 6.2 right). Ids: 2 k per pose, stable for a selection."""
    from ..geometry.transforms import matrix_from_quaternion, quaternion_from_matrix
    markers = []
    k = 0
    # a marker ARROW points along its x axis: turn x onto the bottle axis (local z)
    x_to_z = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    for motion in motions:
        R = matrix_from_quaternion(motion.quaternion[::every])
        q = quaternion_from_matrix(R @ x_to_z.T)
        for p, qa, qb in zip(motion.position[::every], q, motion.quaternion[::every]):
            arrow = Marker(type=Marker.ARROW, action=Marker.ADD, id=k, ns=ns)
            arrow.header.frame_id = motion.frame
            arrow.pose.position = Point(*p)
            arrow.pose.orientation.x, arrow.pose.orientation.y, arrow.pose.orientation.z, \
                arrow.pose.orientation.w = qa
            arrow.scale.x, arrow.scale.y, arrow.scale.z = length, 0.003, 0.004
            arrow.color = ColorRGBA(1.0, 0.85, 0.0, 1.0)
            box = Marker(type=Marker.CUBE, action=Marker.ADD, id=k + 1, ns=ns + '_roll')
            box.header.frame_id = motion.frame
            box.pose.position = Point(*p)
            box.pose.orientation.x, box.pose.orientation.y, box.pose.orientation.z, \
                box.pose.orientation.w = qb
            box.scale.x, box.scale.y, box.scale.z = 0.012, 0.003, 0.006
            box.color = ColorRGBA(0.55, 0.1, 0.75, 1.0)
            markers += [arrow, box]
            k += 2
    return markers


def scene_markers(frame: str, glass_radius: float, glass_height: float,
                  glass_bottom: float, table_z: float | None = None,
                  scale_xyz: Sequence[float] | None = None,
                  scale_size: Sequence[float] = (0.16, 0.16, 0.03)) -> list[Marker]:
    """The glass (translucent cylinder), the table plane and the scale, in ``frame``."""
    def marker(kind, marker_id, xyz, size, rgba):
        m = Marker(type=kind, action=Marker.ADD, id=marker_id, ns='scene')
        m.header.frame_id = frame
        m.pose.position = Point(*xyz)
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = size
        m.color = ColorRGBA(*rgba)
        return m
    out = [marker(Marker.CYLINDER, 0, (0, 0, glass_height / 2 - glass_bottom),
                  (2 * glass_radius, 2 * glass_radius, glass_height), (0.6, 0.8, 1.0, 0.35))]
    if table_z is not None:
        out.append(marker(Marker.CUBE, 1, (0, 0.15, table_z - 0.01), (0.8, 0.8, 0.02),
                          (0.72, 0.55, 0.36, 0.6)))
    if scale_xyz is not None:
        x, y, z = scale_xyz
        out.append(marker(Marker.CUBE, 2, (x, y, z - scale_size[2] / 2), scale_size,
                          (0.15, 0.15, 0.15, 0.9)))
    return out
