"""Kernel smoothing (thesis 6.6)."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import (
    quaternion_from_matrix,
    quaternion_from_rpy,
    rotation_about_axis,
)
from tams_pour.motion.motion import Motion
from tams_pour.motion.smoothing import smooth


def clean_and_noisy(seconds=6.0, rate=240.0):
    t = np.arange(0, seconds, 1 / rate)
    s = t / seconds
    clean = np.column_stack([0.3 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5),
                             0.1 * np.sin(np.pi * s), 0.2 + 0.05 * np.sin(2 * np.pi * s)])
    direction = np.array([0.6, 0.64, 0.48])
    noisy = clean + 0.001 * np.outer(np.sin(2 * np.pi * 9 * t), direction)
    q = quaternion_from_rpy(np.column_stack([np.radians(100) * np.sin(np.pi * s), 0 * t, 0 * t]))
    return t, clean, noisy, q


def test_20_kernels_remove_a_9_hz_1_mm_tremor():
    t, clean, noisy, q = clean_and_noisy()
    result = smooth(Motion.from_arrays(t, noisy, q), 20)
    inner = slice(len(t) // 10, -len(t) // 10)

    def rms(x):
        return np.sqrt(np.mean(np.sum((x[inner] - clean[inner]) ** 2, axis=1)))
    assert rms(result.motion.position) * 3 <= rms(noisy)
    assert result.weights_.shape == (20, 7)
    curves = result.kernel_curves(0)
    assert curves.shape == (len(t), 20)
    assert np.allclose(curves.sum(axis=1), result.motion.position[:, 0])


def test_zero_kernels_mean_unchanged():
    t, _, noisy, q = clean_and_noisy()
    m = Motion.from_arrays(t, noisy, q)
    assert smooth(m, 0).motion is m


def test_orientation_stays_unit_and_continuous_across_180_degrees():
    # a bottle turned about its own axis through +-180 deg and tilted past 90 deg: Euler angles
    # would wrap and flip here
    t = np.linspace(0, 4, 600)
    R = np.stack([rotation_about_axis([0, 0, 1], a) @ rotation_about_axis([0, 1, 0], b)
                  for a, b in zip(np.linspace(2.5, 3.9, 600), np.linspace(0.2, 2.2, 600))])
    q = quaternion_from_matrix(R)
    q[::2] *= -1                                   # arbitrary signs, as a tracker may give
    m = Motion.from_arrays(t, np.zeros((600, 3)), q)
    out = smooth(m, 20).motion.quaternion
    assert np.allclose(np.linalg.norm(out, axis=1), 1.0)
    steps = np.arccos(np.clip(np.abs(np.einsum('ij,ij->i', out[1:], out[:-1])), -1, 1)) * 2
    assert steps.max() < np.radians(1.0)           # no jump anywhere
    angle = 2 * np.arccos(np.clip(np.abs(np.einsum('ij,ij->i', out, q)), -1, 1))
    assert np.degrees(angle[30:-30]).max() < 0.5   # and it follows the rotation


def test_bad_kernel_counts():
    t, _, noisy, q = clean_and_noisy(1.0, 20)
    m = Motion.from_arrays(t, noisy, q)
    with pytest.raises(ValueError, match='integer >= 0'):
        smooth(m, -1)
    with pytest.raises(ValueError, match='at most one kernel per pose'):
        smooth(m, 50)


def test_a_10_kernel_fit_of_a_recorded_motion_is_well_conditioned_and_close():
    # a simulated person's recorded pour (configuration 1), extracted as the extractor does
    from dataclasses import replace

    from tams_pour.motion.extraction import extract_recording
    from tams_pour.motion.smoothing import kernel_basis
    from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording
    lab = load_lab()
    plan = plan_recordings(lab, 3, 1, [1])[0]
    rec, _ = simulate_recording(replace(plan, bottles=1), lab)
    motion = next(m.motion for m in extract_recording(rec, bag=plan.path, configuration=1)
                  if m.valid)
    result = smooth(motion, 10)
    deviation = np.linalg.norm(result.motion.position - motion.position, axis=1)
    # the weights stay on the scale of the motion (they were +-5-8 m for a 0.3 m motion):
    # each within the motion's extent beyond the range it covers on its axis (the old fit
    # went 20-30 extents out)
    w = result.weights_[:, :3]
    low, high = motion.position.min(axis=0), motion.position.max(axis=0)
    margin = (high - low).max()
    assert np.all(w >= low - margin) and np.all(w <= high + margin)
    # ten kernels on a ~5 s pour: within 3 cm RMS and 8 cm at worst (20 kernels: far closer)
    assert np.sqrt(np.mean(deviation ** 2)) < 0.03 and deviation.max() < 0.08
    twenty = np.linalg.norm(smooth(motion, 20).motion.position - motion.position, axis=1)
    assert np.sqrt(np.mean(twenty ** 2)) < 0.5 * np.sqrt(np.mean(deviation ** 2))
    basis = kernel_basis(len(motion), 10)
    assert np.linalg.cond(basis.values.T @ basis.values) < 1e4
    assert np.allclose(basis.values.sum(axis=1), 1.0)
    # the fit is the least-squares one: a second method (lstsq on the design) agrees
    plain, *_ = np.linalg.lstsq(basis.values, motion.position, rcond=None)
    assert np.allclose(w, plain, atol=1e-4)
