"""The table's AprilTag seen by the simulated camera: the camera pose to 5 mm and 0.5 deg."""
import numpy as np
import pytest

from tams_pour.cell.tree import cell_tree
from tams_pour.geometry.transforms import invert_transform, matrix_from_rpy, transform_from
from tams_pour.lab.tag_camera import CameraModel, TagMissing, locate_tag, render_tag


def angle_between(A, B):
    cos = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_the_cell_camera_is_located_by_the_tag_within_5_mm_and_half_a_degree(cell):
    tree = cell_tree(cell)
    camera = CameraModel.of(cell.camera.intrinsics)
    tag = cell.table_tag
    world2tag = tree.fixed_transform(cell.world_frame, tag.frame)
    world2camera = tree.fixed_transform(cell.world_frame, cell.camera.optical_frame)
    camera2tag = invert_transform(world2camera) @ world2tag
    rng = np.random.default_rng(7)
    for _ in range(5):                                   # blur and noise of their own
        image = render_tag(camera, camera2tag, tag.size, tag.family, tag.id, rng=rng)
        found = world2tag @ invert_transform(locate_tag(image, camera, tag.size,
                                                        tag.family, tag.id))
        assert np.linalg.norm(found[:3, 3] - world2camera[:3, 3]) < 0.005
        assert angle_between(found, world2camera) < 0.5


def test_random_oblique_views_of_a_tag_are_recovered():
    """Views 25-60 deg from the tag's normal, like the cell's (about 54 deg); nearly frontal
    views are known to be less precise in rotation (the tilt of a square seen face on is
    ambiguous to about a degree)."""
    camera = CameraModel(640, 480, 600.0, 600.0, 320.0, 240.0)
    rng = np.random.default_rng(3)
    for _ in range(10):
        oblique = rng.uniform(np.radians(25), np.radians(60)) * rng.choice((-1, 1))
        camera2tag = transform_from(matrix_from_rpy([np.pi + oblique,
                                                     rng.uniform(-0.5, 0.5),
                                                     rng.uniform(-np.pi, np.pi)]),
                                    [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1),
                                     rng.uniform(0.6, 1.2)])
        found = locate_tag(render_tag(camera, camera2tag, 0.2, rng=rng), camera, 0.2)
        assert np.linalg.norm(found[:3, 3] - camera2tag[:3, 3]) < 0.005
        assert angle_between(found, camera2tag) < 0.5


def test_without_the_tag_in_view_there_is_a_reason_and_no_pose():
    camera = CameraModel(640, 480, 600.0, 600.0, 320.0, 240.0)
    away = transform_from(matrix_from_rpy([np.pi, 0, 0]), [3.0, 0.0, 1.0])   # far off-image
    image = render_tag(camera, away, 0.2, rng=np.random.default_rng(0))
    with pytest.raises(TagMissing, match='not in view .no tag detected.'):
        locate_tag(image, camera, 0.2)
    other = render_tag(camera, transform_from(matrix_from_rpy([np.pi, 0, 0]), [0, 0, 0.8]),
                       0.2, tag_id=5, rng=np.random.default_rng(0))
    with pytest.raises(TagMissing, match=r'saw ids \[5\]'):
        locate_tag(other, camera, 0.2, tag_id=0)
