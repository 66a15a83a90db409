"""The wrist sensor weighs the held bottle on a moving arm: acceleration and bias taken off."""
import numpy as np
import pytest

from tams_pour.control.payload import GRAVITY_VECTOR
from tams_pour.control.wrist_weight import UNCOVERED_AFTER, Weighed, WristWeigher

SENSOR = 'ft150_link'
SENSOR2CENTRE = np.array([0.2, 0.0, 0.03])     # m, a bottle's centre beyond the gripper
MASS = 0.7                                     # kg
Q0 = np.array([0.2, -1.3, 1.6, -1.8, -1.5, 0.4])
RATE = 500.0                                   # Hz of the joint states


def swing(t, amplitude):
    """A swinging motion of all six joints: q, q' at times t (n,)."""
    w = np.array([1.1, 0.7, 0.9, 1.7, 1.3, 2.1])
    s = np.sin(np.outer(t, w))
    return Q0 + amplitude * s, amplitude * w * np.cos(np.outer(t, w))


def tilt(t, amplitude, duration=4.0):
    """A pour's approach: the joints go smoothly by ``amplitude`` from Q0 in ``duration`` s."""
    phase = np.pi * np.clip(np.asarray(t)[:, None] / duration, 0.0, 1.0)
    return (Q0 + amplitude * (1 - np.cos(phase)) / 2,
            amplitude * np.pi / (2 * duration) * np.sin(phase))


def weigher(kin):
    def centres(q):
        frames = kin.fk(np.atleast_2d(q), SENSOR)
        return frames[:, :3, :3] @ SENSOR2CENTRE + frames[:, :3, 3]
    return WristWeigher(centres, lambda q: kin.fk(np.atleast_2d(q), SENSOR)[:, :3, :3]), centres


def readings(kin, centres, t, amplitude, bias=(0.0, 0.0, 0.0), noise=0.0, seed=0,
             motion=swing):
    """What the sensor reads at t: m R^T (g - a) + bias + noise, the acceleration from the
    centre's own path differenced finely (not from the weigher's formula)."""
    h = 1e-4
    path = np.array([centres(motion(t + s, amplitude)[0]) for s in (-h, 0.0, h)])
    a = (path[0] - 2 * path[1] + path[2]) / h ** 2
    rotations = kin.fk(motion(t, amplitude)[0], SENSOR)[:, :3, :3]
    rng = np.random.default_rng(seed)
    forces = np.einsum('kji,kj->ki', rotations, MASS * (GRAVITY_VECTOR - a))
    return forces + bias + rng.normal(0.0, noise, forces.shape), a


def test_a_swinging_bottle_is_weighed_to_a_tenth_of_a_gram(kin):
    w, centres = weigher(kin)
    t = np.arange(0.0, 3.0, 1.0 / RATE)
    amplitude = np.array([0.3, 0.2, 0.25, 0.6, 0.4, 0.9])
    q, qd = swing(t, amplitude)
    w.joints(t, q, qd)
    forces, a = readings(kin, centres, t[50:-50:5], amplitude)
    for stamp, force in zip(t[50:-50:5], forces):
        w.reading(stamp, force)
    weighed = w.weighed()
    assert len(weighed) == len(forces) and all(r.compensated for r in weighed)
    error = np.array([w.mass(r) for r in weighed]) - MASS
    assert np.abs(error).max() < 1e-4                          # kg
    # the accelerations it took off were grams: the norm alone over g misses by them
    plain = np.linalg.norm(forces, axis=1) / np.linalg.norm(GRAVITY_VECTOR) - MASS
    assert np.abs(plain).max() > 0.01 and np.abs(a).max() > 0.3


def approach_after_rest(kin, bias, seed):
    """A weigher that weighed the bottle at rest at Q0 (200 readings), then saw the
    approach: joint 4 turns the sensor 92 deg with nothing leaving the bottle; its readings
    (bias and noise in) and the rest weighing's mean force."""
    w, centres = weigher(kin)
    rng = np.random.default_rng(seed)
    rest = (kin.fk(Q0, SENSOR)[:3, :3].T @ (MASS * GRAVITY_VECTOR) + bias
            + rng.normal(0.0, 0.08 / np.sqrt(200), 3))
    w.learn([Weighed(0.0, rest, pull_at(kin, Q0), True)], 200)
    amplitude = np.array([0.0, 0.0, 0.0, 1.6, 0.0, 0.0])
    t = np.arange(0.0, 4.5, 1.0 / RATE)
    w.joints(t, *tilt(t, amplitude))
    stamps = t[10:-30:5]                                       # 100 Hz
    forces, _ = readings(kin, centres, stamps, amplitude, bias, 0.08, seed + 100, tilt)
    for stamp, force in zip(stamps, forces):
        w.reading(stamp, force)
    weighed = w.weighed()
    w.learn(weighed)
    return w, weighed, rest


def pull_at(kin, q):
    return kin.fk(q, SENSOR)[:3, :3].T @ GRAVITY_VECTOR


def test_the_zeros_bias_is_learnt_while_the_full_bottle_turns(kin):
    # ten zeros, each leaving 0.02 N on every axis (the FT150's on 16 readings): where the
    # sensor had turned farthest (over 75 deg), nothing has left the bottle, and the
    # readings say so to a gram with the bias fitted; left in, it reads as grams leaving or
    # coming back
    rng = np.random.default_rng(11)
    fitted, left_in = [], []
    for seed in range(10):
        w, weighed, rest = approach_after_rest(kin, rng.normal(0.0, 0.02, 3), seed)
        assert w.bias_error < 0.01 and w.full_mass is not None
        pull = pull_at(kin, Q0)
        turn = np.degrees(np.arccos([r.pull @ pull / np.linalg.norm(r.pull)
                                     / np.linalg.norm(pull) for r in weighed]))
        far = [r for r, angle in zip(weighed, turn) if angle > 75.0]
        assert len(far) > 30
        fitted.append(w.full_mass - np.mean([w.mass(r) for r in far]))
        # the mass with the bias left in: the force's norm over the pull's
        left_in.append(np.linalg.norm(rest) / np.linalg.norm(GRAVITY_VECTOR)
                       - np.mean([np.linalg.norm(r.force) / np.linalg.norm(r.pull)
                                  for r in far]))
    assert np.abs(fitted).max() < 1.5e-3                          # kg
    assert np.sqrt(np.mean(np.square(fitted))) < 0.8e-3
    assert np.sqrt(np.mean(np.square(left_in))) > 2e-3


def test_before_the_bottle_turns_no_bias_is_taken(kin):
    w, centres = weigher(kin)
    t = np.arange(0.0, 1.0, 1.0 / RATE)
    q = np.tile(Q0, (len(t), 1))
    w.joints(t, q, np.zeros_like(q))
    for stamp in t[::5]:
        w.reading(stamp, kin.fk(Q0, SENSOR)[:3, :3].T @ (MASS * GRAVITY_VECTOR) + 0.03)
    w.learn(w.weighed()[:-5])
    assert w.full_mass is None and not np.any(w.bias)


def test_a_reading_waits_for_the_joint_states_then_is_weighed_at_rest(kin):
    w, _ = weigher(kin)
    t = np.arange(0.0, 0.5, 1.0 / RATE)
    q = np.tile(Q0, (len(t), 1))
    w.joints(t, q, np.zeros_like(q))
    weight = kin.fk(Q0, SENSOR)[:3, :3].T @ (MASS * GRAVITY_VECTOR)
    w.reading(0.49, weight)                  # newer than the joint states' last less 20 ms
    assert w.weighed() == []
    w.reading(0.49 + UNCOVERED_AFTER + 0.01, weight)   # the joint states stopped meanwhile
    first = w.weighed()[0]
    assert not first.compensated and w.mass(first) == pytest.approx(MASS, abs=1e-6)
    assert w.uncovered == 1
