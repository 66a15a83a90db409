"""Simulated colour camera of the cell: renders the table's AprilTag as the camera sees it.

Publishes ``~image`` (``/camera/color/image_raw``, ``sensor_msgs/Image`` mono8) and
``~camera_info`` (``/camera/color/camera_info``) at ``~rate`` Hz (1: the camera stands still,
and rendering and detecting cost the cell's two cores), the tag (family, id, size from
config/cell.yaml) posed as the cell description places the camera's optical frame and the
tag, with blur and noise (:func:`tams_pour.lab.tag_camera.render_tag`). The service
``/sim_cell/occlude_camera`` (``std_srvs/SetBool``) hides the tag (for tests: someone stands
in the way).

Parameters (private): rate, image, camera_info, blur (px, 0.8), noise (grey levels, 3),
seed; cell_config, bottles_config.
"""
from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import SetBool, SetBoolResponse

from ..cell.config import Cell
from ..cell.tree import cell_tree
from ..geometry.transforms import transform_from
from ..lab.tag_camera import CameraModel, render_tag
from ..ros.params import load_cell_from_params, param


def camera_info(camera: CameraModel, frame: str, stamp: rospy.Time) -> CameraInfo:
    info = CameraInfo(width=camera.width, height=camera.height, distortion_model='plumb_bob',
                      D=[0.0] * 5, K=camera.K.ravel().tolist(),
                      R=np.eye(3).ravel().tolist(),
                      P=np.hstack([camera.K, np.zeros((3, 1))]).ravel().tolist())
    info.header.frame_id, info.header.stamp = frame, stamp
    return info


class SimCameraNode:
    def __init__(self, cell: Cell) -> None:
        self.cell = cell
        self.camera = CameraModel.of(cell.camera.intrinsics)
        self.tag = cell.table_tag
        self.frame = cell.camera.optical_frame
        self.blur, self.noise = param('blur', 0.8), param('noise', 3.0)
        self.rng = np.random.default_rng(param('seed', 0))
        self.occluded = False
        # both frames are fixed in the cell description: no tf listener needed
        self.camera2tag = cell_tree(cell).fixed_transform(self.frame, self.tag.frame)
        self.image_pub = rospy.Publisher(param('image', '/camera/color/image_raw'), Image,
                                         queue_size=2)
        self.info_pub = rospy.Publisher(param('camera_info', '/camera/color/camera_info'),
                                        CameraInfo, queue_size=2)
        self.service = rospy.Service('/sim_cell/occlude_camera', SetBool, self.on_occlude)
        self.timer = rospy.Timer(rospy.Duration(1.0 / param('rate', 1.0)), self.on_tick)

    def on_occlude(self, request) -> SetBoolResponse:
        self.occluded = bool(request.data)
        return SetBoolResponse(success=True, message='occluded' if self.occluded else 'clear')

    def on_tick(self, event) -> None:
        camera2tag = self.camera2tag
        if self.occluded:                   # the tag far out of the image: a bare table
            camera2tag = transform_from(np.eye(3), [50.0, 0.0, 1.0]) @ camera2tag
        image = render_tag(self.camera, camera2tag, self.tag.size,
                           self.tag.family, self.tag.id, self.blur, self.noise,
                           rng=self.rng)
        stamp = rospy.Time.now()
        out = Image(height=image.shape[0], width=image.shape[1], encoding='mono8',
                    is_bigendian=0, step=image.shape[1], data=image.tobytes())
        out.header.frame_id, out.header.stamp = self.frame, stamp
        self.image_pub.publish(out)
        self.info_pub.publish(camera_info(self.camera, self.frame, stamp))


def main() -> None:
    rospy.init_node('sim_camera')
    try:
        SimCameraNode(load_cell_from_params())
    except ValueError as err:
        rospy.logfatal('sim_camera: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
