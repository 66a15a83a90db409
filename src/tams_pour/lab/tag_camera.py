"""The camera and the table's AprilTag (thesis 2.7, 4.2 item 1): render, detect, locate.

- :func:`render_tag`: what a pinhole camera sees of a tag lying in the table plane (the
  simulated cell's camera): the tag's texture (OpenCV's ``DICT_APRILTAG_36h11`` marker, which
  Debian's AprilTag 3 detector decodes as the same id) mapped by the plane's homography onto a
  table-coloured image, Gaussian blur and noise.
- :func:`locate_tag`: the tag's pose in the camera from an image, with Debian's
  ``python3-apriltag`` detector and OpenCV's ``solvePnP`` (``SOLVEPNP_IPPE_SQUARE``, the
  solver for a square of known size). No detection of the wanted id is a :class:`TagMissing`
  with the reason, never a pose.

Frames: the tag frame has its origin at the tag centre, z out of the tag (up from the table),
x to the right and y up in the tag's own image; ``size`` is the edge of its black square (m).
Optical frames as ROS's: z forward, x right, y down. Intrinsics ``K`` (3, 3) in pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry.transforms import Array, transform_from

__all__ = ['CameraModel', 'TagMissing', 'tag_corners', 'render_tag', 'locate_tag']

_FAMILIES = {'tag36h11': cv2.aruco.DICT_APRILTAG_36h11}
_TEXTURE = 400                       # px of the black square in the texture


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera without distortion: ``width`` x ``height`` px, focal lengths and
    principal point in px."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def of(cls, intrinsics: tuple[float, ...]) -> CameraModel:
        """From (width, height, fx, fy, cx, cy) as in config/cell.yaml."""
        w, h, fx, fy, cx, cy = intrinsics
        return cls(int(w), int(h), fx, fy, cx, cy)

    @property
    def K(self) -> Array:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


class TagMissing(Exception):
    """The wanted tag is not in the image (the reason says what was seen)."""


def tag_corners(size: float) -> Array:
    """Corners (4, 3) m of the black square in the tag frame, in the order of the detector's
    ``lb-rb-rt-lt`` (named in the detector's tag coordinates, whose y points down: its
    left-bottom is our right-top; checked by rendering a known pose)."""
    h = size / 2
    return np.array([[h, h, 0.0], [-h, h, 0.0], [-h, -h, 0.0], [h, -h, 0.0]])


def _texture(family: str, tag_id: int) -> Array:
    if family not in _FAMILIES:
        raise ValueError(f'tag family {family!r}: one of {sorted(_FAMILIES)}')
    dictionary = cv2.aruco.getPredefinedDictionary(_FAMILIES[family])
    return cv2.aruco.drawMarker(dictionary, int(tag_id), _TEXTURE)


def render_tag(camera: CameraModel, camera2tag: Array, size: float, family: str = 'tag36h11',
               tag_id: int = 0, blur: float = 0.8, noise: float = 3.0, table: int = 150,
               rng: np.random.Generator | None = None) -> Array:
    """A grey image (height, width) uint8 of the tag posed at ``camera2tag`` (4, 4) in the
    camera's optical frame on a table of grey level ``table`` around it (a white margin of one
    cell), blurred (Gaussian, sigma ``blur`` px) with noise (sigma ``noise`` grey levels)."""
    texture = _texture(family, tag_id)
    margin = _TEXTURE // 8                                   # one cell of white around it
    canvas = np.full((_TEXTURE + 2 * margin,) * 2, 255, np.uint8)
    canvas[margin:-margin, margin:-margin] = texture
    scale = size / _TEXTURE
    outer = (_TEXTURE / 2 + margin) * scale                  # m, half edge of the canvas
    # texture pixel (u, v) -> tag frame (x right, y up)
    corners = np.array([[-outer, outer, 0], [outer, outer, 0], [outer, -outer, 0],
                        [-outer, -outer, 0]])
    points = camera2tag[:3, :3] @ corners.T + camera2tag[:3, 3:4]
    if np.any(points[2] <= 1e-3):
        raise ValueError('the tag is behind the camera')
    pixels = (camera.K @ points)[:2] / points[2]
    n = canvas.shape[0] - 1
    source = np.array([[0, 0], [n, 0], [n, n], [0, n]], dtype=np.float32)
    homography = cv2.getPerspectiveTransform(source, pixels.T.astype(np.float32))
    image = np.full((camera.height, camera.width), table, np.uint8)
    warped = cv2.warpPerspective(canvas, homography, (camera.width, camera.height),
                                 flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                 borderValue=0)
    mask = cv2.warpPerspective(np.full_like(canvas, 255), homography,
                               (camera.width, camera.height), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    weight = mask.astype(float) / 255.0
    out = image * (1 - weight) + warped * weight
    if blur > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur)
    if noise > 0:
        out = out + (rng or np.random.default_rng()).normal(0.0, noise, out.shape)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def locate_tag(image: Array, camera: CameraModel, size: float, family: str = 'tag36h11',
               tag_id: int = 0, detector=None) -> Array:
    """camera2tag (4, 4) of the tag ``tag_id`` in a grey image (height, width) uint8; raises
    TagMissing when it is not detected (with the ids that were)."""
    import apriltag
    image = np.ascontiguousarray(image, dtype=np.uint8)
    if image.ndim != 2:
        raise ValueError(f'image: expected a grey image (height, width), got {image.shape}')
    detector = detector or apriltag.apriltag(family)
    found = detector.detect(image)
    mine = [d for d in found if d['id'] == tag_id]
    if not mine:
        seen = sorted(int(d['id']) for d in found)
        raise TagMissing(f'tag {family} id {tag_id} not in view'
                         + (f' (saw ids {seen})' if seen else ' (no tag detected)'))
    corners = np.asarray(mine[0]['lb-rb-rt-lt'], dtype=np.float64)
    # IPPE_SQUARE wants the corners as (-h, h), (h, h), (h, -h), (-h, -h)
    order = [1, 0, 3, 2]
    ok, rvec, tvec = cv2.solvePnP(tag_corners(size)[order], corners[order], camera.K,
                                  np.zeros(5), flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        raise TagMissing(f'tag {family} id {tag_id}: solvePnP found no pose')
    R, _ = cv2.Rodrigues(rvec)
    return transform_from(R, tvec.ravel())
