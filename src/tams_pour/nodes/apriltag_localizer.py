"""Locates the camera by the table's AprilTag and publishes its pose on tf (thesis 2.7, 4.2).

Subscribes ``~image`` (``sensor_msgs/Image``, mono8 or bgr8/rgb8) and ``~camera_info``;
detects the tag (family, id and size from config/cell.yaml) with Debian's AprilTag 3 and
solves its pose with OpenCV's ``solvePnP`` (:func:`tams_pour.lab.tag_camera.locate_tag`).
The tag's place is known (the table frame in config/cell.yaml), so the camera's pose is
``world2tag @ inv(camera2tag)``; it is broadcast on tf as ``~world_frame`` ->
``~camera_frame`` (default ``camera_localized``, beside the description's own camera frame,
which a real cell would not have), stamped with the image's stamp.

The glass is located by its known place on the tag's table (config/cell.yaml), not by a
marker of its own: with the camera located, the glass frame follows from the table's.

``~status`` (``std_msgs/String``, JSON) says for every image what happened: ``located`` with
the pose, or ``tag not in view`` with the reason, the age of the last pose and no new tf (a
missing tag never republishes an old pose as fresh).

Parameters (private): image (``/camera/color/image_raw``), camera_info
(``/camera/color/camera_info``), camera_frame, status; cell_config, bottles_config.
"""
from __future__ import annotations

import json

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String

from ..cell.config import Cell
from ..cell.tree import cell_tree
from ..geometry.transforms import invert_transform, rpy_from_matrix
from ..lab.tag_camera import CameraModel, TagMissing, locate_tag
from ..ros.conversions import stamped_transform
from ..ros.params import load_cell_from_params, param


def grey_from_msg(msg: Image) -> np.ndarray:
    """The image as grey (height, width) uint8; raises ValueError for other encodings."""
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if msg.encoding == 'mono8':
        return data.reshape(msg.height, msg.step)[:, :msg.width]
    if msg.encoding in ('bgr8', 'rgb8'):
        rgb = data.reshape(msg.height, msg.step)[:, :msg.width * 3].reshape(msg.height,
                                                                           msg.width, 3)
        return np.round(rgb.mean(axis=2)).astype(np.uint8)
    raise ValueError(f'image encoding {msg.encoding!r}: mono8, bgr8 or rgb8 only')


class AprilTagLocalizer:
    def __init__(self, cell: Cell) -> None:
        self.tag = cell.table_tag
        self.world = cell.world_frame
        self.world2tag = cell_tree(cell).fixed_transform(self.world, self.tag.frame)
        self.camera_frame = param('camera_frame', 'camera_localized')
        self.camera: CameraModel | None = None
        self.detector = None
        self.last_located: float | None = None
        self.tf_pub = tf2_ros.TransformBroadcaster()
        self.status_pub = rospy.Publisher(param('status', '~status'), String, queue_size=5)
        self.info_sub = rospy.Subscriber(param('camera_info', '/camera/color/camera_info'),
                                         CameraInfo, self.on_info, queue_size=2)
        self.image_sub = rospy.Subscriber(param('image', '/camera/color/image_raw'), Image,
                                          self.on_image, queue_size=1, buff_size=2 ** 22)

    def on_info(self, msg: CameraInfo) -> None:
        K = np.array(msg.K).reshape(3, 3)
        self.camera = CameraModel(msg.width, msg.height, K[0, 0], K[1, 1], K[0, 2], K[1, 2])

    def status(self, stamp: float, **values) -> None:
        values['stamp'] = stamp
        self.status_pub.publish(String(data=json.dumps(values)))

    def on_image(self, msg: Image) -> None:
        import apriltag
        stamp = msg.header.stamp.to_sec()
        if self.camera is None:
            self.status(stamp, status='no camera info yet')
            return
        self.detector = self.detector or apriltag.apriltag(self.tag.family)
        try:
            camera2tag = locate_tag(grey_from_msg(msg), self.camera, self.tag.size,
                                    self.tag.family, self.tag.id,
                                    self.detector)
        except (TagMissing, ValueError) as err:
            age = None if self.last_located is None else round(stamp - self.last_located, 3)
            self.status(stamp, status='tag not in view', reason=str(err),
                        last_located_age_s=age)
            return
        world2camera = self.world2tag @ invert_transform(camera2tag)
        self.tf_pub.sendTransform(stamped_transform(self.world, self.camera_frame,
                                                    world2camera, msg.header.stamp))
        self.last_located = stamp
        self.status(stamp, status='located', frame=self.camera_frame,
                    xyz=np.round(world2camera[:3, 3], 4).tolist(),
                    rpy=np.round(rpy_from_matrix(world2camera[:3, :3]), 4).tolist())


def main() -> None:
    rospy.init_node('apriltag_localizer')
    try:
        AprilTagLocalizer(load_cell_from_params())
    except ValueError as err:
        rospy.logfatal('apriltag_localizer: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
