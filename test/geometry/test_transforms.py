"""Geometry helpers against tf.transformations, with seeded random round trips."""
import numpy as np
import pytest
import tf.transformations as tft

from tams_pour.geometry import transforms as g

rng = np.random.default_rng(42)


def random_quaternions(n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_matrix_and_quaternion_match_tf():
    for q in random_quaternions(200):
        assert np.allclose(g.matrix_from_quaternion(q), tft.quaternion_matrix(q)[:3, :3],
                           atol=1e-12)
        q_back = g.quaternion_from_matrix(tft.quaternion_matrix(q)[:3, :3])
        assert np.allclose(q_back, q if q[3] >= 0 else -q, atol=1e-12)


def test_quaternion_from_matrix_near_180_degrees():
    # trace near -1: the w-based formula would divide by ~0; Shepperd picks the largest part
    for axis in np.eye(3):
        R = g.rotation_about_axis(axis, np.pi - 1e-9)
        q = g.quaternion_from_matrix(R)
        assert np.allclose(g.matrix_from_quaternion(q), R, atol=1e-12)


def test_rpy_matches_tf_euler():
    for rpy in rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], (300, 3)):
        q = g.quaternion_from_rpy(rpy)
        assert np.allclose(q, tft.quaternion_from_euler(*rpy, axes='sxyz'), atol=1e-12)
        assert np.allclose(g.rpy_from_quaternion(q), tft.euler_from_quaternion(q, axes='sxyz'),
                           atol=1e-9)


@pytest.mark.parametrize('pitch', [np.pi / 2, -np.pi / 2])
def test_rpy_gimbal_lock_reproduces_rotation(pitch):
    R = g.matrix_from_rpy([0.7, pitch, -0.4])
    rpy = g.rpy_from_matrix(R)
    assert rpy[0] == 0.0
    assert abs(rpy[1] - pitch) < 1e-12
    assert np.allclose(g.matrix_from_rpy(rpy), R, atol=1e-12)


def test_transforms_compose_and_invert_like_tf():
    for _ in range(100):
        q = random_quaternions(1)[0]
        p = rng.uniform(-1, 1, 3)
        A2B = g.transform_from_pq(p, q)
        expected = tft.concatenate_matrices(tft.translation_matrix(p), tft.quaternion_matrix(q))
        assert np.allclose(A2B, expected, atol=1e-12)
        assert np.allclose(g.invert_transform(A2B), tft.inverse_matrix(expected), atol=1e-12)
        assert np.allclose(g.invert_transform(A2B) @ A2B, np.eye(4), atol=1e-12)


def test_vectorised_shapes():
    q = random_quaternions(12).reshape(3, 4, 4)
    assert g.matrix_from_quaternion(q).shape == (3, 4, 3, 3)
    T = g.transform_from_pq(np.zeros((3, 4, 3)), q)
    assert g.invert_transform(T).shape == (3, 4, 4, 4)
    assert g.tilt_angle(q).shape == (3, 4)


def test_rotation_about_glass_z_keeps_height_distance_and_tilt():
    poses = g.transform_from_pq(rng.uniform(-0.2, 0.2, (50, 3)), random_quaternions(50))
    turned = g.rotate_about_z(poses, 0.8)
    assert np.allclose(turned[:, 2, 3], poses[:, 2, 3])
    assert np.allclose(np.linalg.norm(turned[:, :2, 3], axis=1),
                       np.linalg.norm(poses[:, :2, 3], axis=1))
    assert np.allclose(g.tilt_angle(g.pq_from_transform(turned)[1]),
                       g.tilt_angle(g.pq_from_transform(poses)[1]))
    assert np.allclose(g.rotation_z(0.8), tft.rotation_matrix(0.8, [0, 0, 1]))


def test_tilt_angle():
    assert g.tilt_angle([0, 0, 0, 1]) == pytest.approx(0.0)
    q = tft.quaternion_about_axis(np.radians(117), [0, 1, 0])
    assert np.degrees(g.tilt_angle(q)) == pytest.approx(117, abs=1e-9)
    upside_down = tft.quaternion_about_axis(np.pi, [1, 0, 0])
    assert np.degrees(g.tilt_angle(upside_down)) == pytest.approx(180)


def test_align_quaternion_signs_makes_sequence_continuous():
    q = np.array([tft.quaternion_about_axis(a, [0, 0, 1]) for a in np.linspace(0, 3 * np.pi, 40)])
    q[::3] *= -1
    aligned = g.align_quaternion_signs(q)
    assert np.all(np.einsum('ij,ij->i', aligned[1:], aligned[:-1]) > 0)
    assert np.allclose(np.abs(np.einsum('ij,ij->i', aligned, q)), 1.0)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match='target: expected shape'):
        g.check_transform(np.eye(3), 'target')
    with pytest.raises(ValueError, match='NaN'):
        g.check_quaternion([np.nan, 0, 0, 1])
    with pytest.raises(ValueError, match='unit quaternions'):
        g.check_quaternion([0, 0, 0, 2])
