"""What the simulated lab plays live, as a real lab's drivers would see it (thesis 5.2-5.4).

The batch simulator (:mod:`.lab`) writes finished bags. To test the recording tools without
hardware, the same lab is played in real time (``simulate_lab --live``): the motion-capture
*rigid body* (not the mouth: the markers' case, ``body_to_mouth`` of config/lab.yaml away
from it) and the scale's readings. This module makes the timed samples; the player
(``simulate_lab --live``, its ``LivePlayer``) publishes them. Three sessions, in the order a
lab does them:

- ``pivot`` (for ``calibrate mouth``): the mouth held in a dimple while the bottle is turned
  about it (a cone of 15-35 deg, twice round), then stood upright on the scale;
- ``glass`` (for ``calibrate glass``): the mouth brought to the glass's inside bottom centre
  and held there;
- ``record``: a recording of one configuration (:func:`~.lab.simulate_recording`), cut after
  its first motions and their rest (a short recording for tests).

Times in s from the session's start; poses (n, 4, 4) of the body in the world frame, metres.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geometry.transforms import (
    Array,
    invert_transform,
    matrix_from_quaternion,
    rotation_about_axis,
    rotation_z,
    transform_from,
)
from ..motion.recording import MotionSummary
from .lab import Lab, RecordingPlan, simulate_recording

__all__ = ['LiveSession', 'pivot_session', 'glass_session', 'recording_session',
           'HAND_TREMOR']

#: m rms, how far a hand holding the mouth still wanders (the pivot slips in its dimple as
#: much)
HAND_TREMOR = 0.0003


@dataclass(frozen=True)
class LiveSession:
    """Timed samples of one session: body poses at the mocap rate, scale readings at the
    scale's (kg; ``stable`` as the scale would flag them), and the ground truth of its motions
    (times from the session's start)."""

    pose_time: Array                  # (n,) s
    world2body: Array                 # (n, 4, 4)
    weight_time: Array                # (m,) s
    weight: Array                     # (m,) kg
    stable: Array                     # (m,) bool
    truths: tuple[MotionSummary, ...] = ()

    @property
    def duration(self) -> float:
        return float(max(self.pose_time[-1], self.weight_time[-1] if len(self.weight_time)
                         else 0.0))


def _bodies(lab: Lab, world2mouth: Array, rng: np.random.Generator) -> Array:
    """The body poses of mouth poses (n, 4, 4), with the mocap's noise."""
    body = world2mouth @ invert_transform(lab.body2mouth)
    body[:, :3, 3] += rng.normal(0.0, lab.motion_capture_noise, (len(body), 3))
    return body


def _tremor(rng: np.random.Generator, n: int, rate: float, rms: float) -> Array:
    """(n, 3) m of a hand's wander: noise smoothed over 0.1 s (a hand drifts, it does not
    jitter from sample to sample, so averaging many poses does not undo it), ``rms`` m."""
    width = max(1, int(0.1 * rate))
    raw = rng.normal(0.0, 1.0, (n + width, 3))
    kernel = np.ones(width) / width
    smooth = np.column_stack([np.convolve(raw[:, k], kernel, mode='valid')[:n]
                              for k in range(3)])
    return smooth * rms / max(float(np.sqrt(np.mean(np.sum(smooth ** 2, axis=1)))), 1e-12)


def _flags(weight: Array, step: float = 0.0015) -> Array:
    """Stable where the last three readings agree within ``step`` kg (how a scale decides)."""
    change = np.abs(np.diff(weight, prepend=weight[:1]))
    before = np.concatenate([[0.0], change[:-1]])
    return (change <= step) & (before <= step)


def _resting_scale(lab: Lab, load: float, duration: float,
                   rng: np.random.Generator) -> tuple[Array, Array]:
    t = np.arange(0.0, duration, 1.0 / lab.weight_rate)
    noisy = load + rng.normal(0.0, lab.scale.noise, len(t))
    return t, np.round(noisy / lab.scale.resolution) * lab.scale.resolution


def _upright_on_scale(lab: Lab) -> Array:
    """The mouth (4, 4) of the bottle standing on the scale, in the world frame."""
    return lab.world2glass @ transform_from(rotation_z(0.4)[:3, :3], lab.scale_top)


def pivot_session(lab: Lab, seed: int = 0, turning: float = 8.0,
                  upright: float = 5.0) -> LiveSession:
    """The pivot motion for ``calibrate mouth``: ``turning`` s about the held mouth, then
    ``upright`` s standing still and empty on the scale."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / lab.pose_rate
    t = np.arange(0.0, turning, dt)
    pivot = _upright_on_scale(lab)
    pivot[:3, 3] += [0.0, -0.15, 0.05]                   # a dimple beside the scale
    tilt = np.radians(25.0 + 10.0 * np.sin(2 * np.pi * t / 3.1))
    azimuth = 2 * np.pi * 2 * t / turning
    axes = np.column_stack([np.cos(azimuth), np.sin(azimuth), np.zeros_like(t)])
    mouths = np.repeat(pivot[None], len(t), axis=0)
    for i in range(len(t)):
        mouths[i, :3, :3] = rotation_about_axis(axes[i], tilt[i]) @ pivot[:3, :3]
    mouths[:, :3, 3] += _tremor(rng, len(t), lab.pose_rate, HAND_TREMOR)
    t_up = np.arange(turning, turning + upright, dt)
    rest = np.repeat(_upright_on_scale(lab)[None], len(t_up), axis=0)
    rest[:, :3, 3] += rng.normal(0.0, HAND_TREMOR / 10, (len(t_up), 3))   # on the scale
    weight_time, weight = _resting_scale(lab, 0.0, turning + upright, rng)
    # the empty bottle (``calibrate bottle`` weighs it while it stands there)
    weight[weight_time >= turning + 0.3] += lab.cell.bottle.empty_mass
    weight = np.round(weight / lab.scale.resolution) * lab.scale.resolution
    return LiveSession(np.concatenate([t, t_up]), _bodies(lab, np.concatenate([mouths, rest]),
                                                          rng),
                       weight_time, weight, _flags(weight))


def glass_session(lab: Lab, seed: int = 0, hold: float = 3.0) -> LiveSession:
    """For ``calibrate glass``: 1.5 s from the scale to the glass's inside bottom centre, held
    there ``hold`` s, 1.5 s back."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / lab.pose_rate
    start = _upright_on_scale(lab)
    at_glass = transform_from(start[:3, :3], lab.world2glass[:3, 3])
    t = np.arange(0.0, 3.0 + hold, dt)
    s = np.clip(np.minimum(t / 1.5, (3.0 + hold - t) / 1.5), 0.0, 1.0)
    s = 0.5 - 0.5 * np.cos(np.pi * s)
    mouths = np.repeat(start[None], len(t), axis=0)
    mouths[:, :3, 3] = start[:3, 3] + s[:, None] * (at_glass[:3, 3] - start[:3, 3])
    mouths[:, :3, 3] += _tremor(rng, len(t), lab.pose_rate, HAND_TREMOR)
    weight_time, weight = _resting_scale(lab, 0.0, 3.0 + hold, rng)
    return LiveSession(t, _bodies(lab, mouths, rng), weight_time, weight, _flags(weight))


def recording_session(lab: Lab, plan: RecordingPlan, motions: int | None = None,
                      bag: str = '') -> LiveSession:
    """The recording of ``plan``, cut after its first ``motions`` motions (None: whole) and the
    rest that follows the last of them; the ground truth's times from the session's start,
    its ``bag`` set to ``bag`` (where the recording tool will write it, relative to its root)."""
    recording, truths = simulate_recording(plan, lab)
    kept = truths if motions is None else truths[:motions]
    t0 = float(recording.pose_time[0])
    if motions is not None and motions < len(truths):
        # the rest after the last kept motion: half-way to the next lift
        end = 0.5 * (kept[-1].end + truths[motions].start)
    else:
        end = float(recording.pose_time[-1])
    poses = recording.pose_time <= end
    readings = recording.weight_time <= end
    world2mouth = np.repeat(np.eye(4)[None], int(poses.sum()), axis=0)
    world2mouth[:, :3, :3] = matrix_from_quaternion(recording.pose[poses, 3:])
    world2mouth[:, :3, 3] = recording.pose[poses, :3]
    # the mocap noise is in the recording already: the body gets none of its own
    world2body = world2mouth @ invert_transform(lab.body2mouth)
    weight = recording.weight[readings]
    shifted = tuple(dataclasses.replace(m, bag=bag or m.bag, start=round(m.start - t0, 4),
                                        end=round(m.end - t0, 4)) for m in kept)
    return LiveSession(recording.pose_time[poses] - t0, world2body,
                       recording.weight_time[readings] - t0, weight, _flags(weight), shifted)
