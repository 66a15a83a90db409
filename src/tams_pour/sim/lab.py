"""The simulated pouring lab: recordings of people pouring, with ground truth (thesis ch. 5).

A recording follows the cycle of thesis 5.3 in one configuration of table 5.1: the bottle
stands on the scale, is lifted, poured up to the configuration's marker (the liquid model
decides when that is reached, so scale and motion agree), put back; the glass is poured back
while the bottle rests; an empty bottle is refilled on the scale. The recording ends when its
number of bottles has been emptied (its file name, listing 5.1). The failures the thesis met
are drawn per pour and labelled.

The scale reads the load at 10 Hz with a per-recording bias, noise and 1 g resolution; putting
the bottle down makes it bounce; a "scale bump" is a hand left on the scale while putting the
bottle down, which makes the poured amount negative. Everything is deterministic for a seed:
each recording draws from its own child of the seed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cell.config import Cell
from ..errors import ConfigError
from ..geometry.transforms import (
    Array,
    matrix_from_quaternion,
    quaternion_from_matrix,
    transform_from_xyz_rpy,
)
from ..lab.config import load_lab_setup
from ..liquid.model import BottleModel, GlassGeometry
from ..motion.recording import CONFIGURATIONS, Failure, MotionSummary, Recording
from .person import HumanMotion, Intent, Person, synthesize_pour

__all__ = ['Lab', 'RecordingPlan', 'load_lab', 'plan_recordings', 'simulate_recording',
           'FAILURE_LABELS', 'BAG_EPOCH']

#: How a drawn failure (the person's intent) shows in the extraction (thesis 7.1.1);
#: ``unusual`` stays valid.
FAILURE_LABELS: dict[str, Failure | None] = {
    'spill': Failure.OUT_OF_RANGE, 'aborted': Failure.NOT_TILTED,
    'scale_bump': Failure.NEGATIVE_AMOUNT, 'repeated': Failure.REPEATED, 'unusual': None}
BAG_EPOCH = 1527840000.0             # 2018-06-01 08:00 UTC, the recordings' clock


@dataclass(frozen=True)
class ScaleModel:
    """The lab's USB scale (kg, s): 1 g steps, a bias per recording, noise, a bounce."""

    resolution: float
    bias: float
    noise: float
    settle_time: float


@dataclass(frozen=True)
class Lab:
    """The simulated recording lab of config/lab.yaml, parsed once (``raw`` is the YAML)."""

    raw: dict
    cell: Cell
    people: tuple[Person, ...]
    world2table: Array
    table2glass: Array
    glass: GlassGeometry                # in its own frame (world2glass = identity)
    markers: tuple[float, ...]
    frames: tuple[str, str, str]        # world, table, glass
    topics: tuple[str, str]             # pose, weight
    pose_rate: float                    # Hz
    weight_rate: float                  # Hz
    scale: ScaleModel
    scale_in_glass: tuple[float, float, float]   # m, the weighing plate in the glass frame
    motion_capture_noise: float         # m
    body2mouth: Array                   # (4, 4) the mouth on the mocap rigid body (true)
    fill: tuple[float, float]           # kg of liquid after a refill
    empty_below: float                  # kg: a bottle with less is refilled
    rest: tuple[float, float]           # s on the scale between pours
    configurations: tuple[int, ...]     # of the recordings, in turn
    bottles: tuple[int, ...]            # emptied per recording, in turn
    failures: tuple[tuple[str, float], ...]   # (kind, probability per pour)

    @property
    def world2glass(self) -> Array:
        return self.world2table @ self.table2glass

    def marker_mass(self, marker: int) -> float:
        """Liquid (kg) in the glass filled up to pour marker 1, 2 or 3."""
        h = self.markers[marker - 1]
        return math.pi * self.glass.inner_radius ** 2 * h * 1000.0

    @property
    def scale_top(self) -> Array:
        """Mouth of the bottle standing on the scale, in the glass frame."""
        return np.array(self.scale_in_glass) + [0, 0, self.cell.bottle.height]


def load_lab(path: str | None = None, cell: Cell | None = None) -> Lab:
    """The simulated lab of ``path`` (default config/lab.yaml): its geometry
    (:func:`~tams_pour.lab.config.load_lab_setup`) and the people, scale and recordings."""
    setup = load_lab_setup(path, cell)
    raw, cell = setup.raw, setup.cell
    try:
        people = tuple(Person(**p) for p in raw['people'])
        s, rec = raw['scale'], raw['recordings']
        return Lab(raw, cell, people, setup.world2table, setup.table2glass,
                   GlassGeometry.of(np.eye(4), cell.glass), cell.glass.markers,
                   frames=setup.frames, topics=setup.topics, pose_rate=setup.pose_rate,
                   weight_rate=setup.weight_rate,
                   scale=ScaleModel(float(s['resolution']), float(s['bias']), float(s['noise']),
                                    float(s['settle_time'])),
                   scale_in_glass=setup.scale_in_glass,
                   motion_capture_noise=float(raw['motion_capture_noise']),
                   body2mouth=transform_from_xyz_rpy(raw['body_to_mouth']['xyz'],
                                                     raw['body_to_mouth']['rpy']),
                   fill=(float(raw['fill'][0]), float(raw['fill'][1])),
                   empty_below=float(raw['empty_below']),
                   rest=(float(raw['rest'][0]), float(raw['rest'][1])),
                   configurations=tuple(int(c) for c in rec['configurations']),
                   bottles=tuple(int(b) for b in rec['bottles']),
                   failures=tuple((str(k), float(v)) for k, v in raw['failures'].items()))
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise ConfigError(f'{setup.path}: missing or bad entry {err}') from err


@dataclass(frozen=True)
class RecordingPlan:
    """One recording to simulate: configuration, person, bottles to empty, its relative path."""

    configuration: int
    person: Person
    bottles: int
    path: str
    seed: np.random.SeedSequence
    start: float


def plan_recordings(lab: Lab, seed: int, n_bags: int = 13,
                    configurations: list[int] | None = None,
                    n_people: int | None = None) -> list[RecordingPlan]:
    """The data set: ``n_bags`` recordings cycling through the configurations and people."""
    configs = [c for c in lab.configurations if not configurations or c in configurations]
    if configurations:
        unknown = sorted(set(configurations) - set(CONFIGURATIONS))
        if unknown:
            raise ValueError(f'unknown configurations {unknown} (table 5.1 has 1-9)')
        configs = configs or list(configurations)
        missing = [c for c in configurations if c not in configs]
        configs += missing
    people = lab.people[:n_people] if n_people else lab.people
    if not people:
        raise ValueError('at least one person is needed')
    bottles = lab.bottles
    children = np.random.SeedSequence(seed).spawn(n_bags)
    plans = []
    used: dict[str, int] = {}
    for k in range(n_bags):
        config = configs[k % len(configs)]
        person = people[k % len(people)]
        n = int(bottles[k % len(bottles)])
        path = f'{config}/{person.name}/{n}.bag'
        used[path] = used.get(path, 0) + 1
        if used[path] > 1:                                  # same config, person and count
            path = f'{config}/{person.name}/{n}_{used[path]}.bag'
        plans.append(RecordingPlan(config, person, n, path, children[k],
                                   BAG_EPOCH + 3600.0 * k))
    return plans


class _Timeline:
    """Pose samples (glass frame) and scale load intervals of one recording."""

    def __init__(self, dt: float, t0: float) -> None:
        self.dt = dt
        self.t0 = t0
        self.now = t0
        self.pos: list[Array] = []
        self.quat: list[Array] = []
        self.times: list[Array] = []
        self.load: list[tuple[float, float, float, float]] = []   # (start, end, kg, extra kg)

    def rest(self, position: Array, duration: float, load: float, extra: float = 0.0,
             extra_for: float = 0.0) -> None:
        n = max(1, int(round(duration / self.dt)))
        t = self.now + np.arange(n) * self.dt
        self.times.append(t)
        self.pos.append(np.tile(position, (n, 1)))
        self.quat.append(np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
        if extra:
            self.load.append((self.now, self.now + extra_for, load, extra))
            self.load.append((self.now + extra_for, self.now + n * self.dt, load, 0.0))
        else:
            self.load.append((self.now, self.now + n * self.dt, load, 0.0))
        self.now += n * self.dt

    def refill(self, position: Array, duration: float, empty: float, before: float,
               after: float) -> None:
        """Refill on the scale: the load rises steadily from ``before`` to ``after``."""
        n = max(1, int(round(duration / self.dt)))
        steps = 12
        for i in range(steps):
            share = (i + 0.5) / steps
            self.load.append((self.now + i * n * self.dt / steps,
                              self.now + (i + 1) * n * self.dt / steps,
                              empty + before + (after - before) * share, 0.0))
        t = self.now + np.arange(n) * self.dt
        self.times.append(t)
        self.pos.append(np.tile(position, (n, 1)))
        self.quat.append(np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
        self.now += n * self.dt

    def motion(self, m: HumanMotion) -> tuple[float, float]:
        t = self.now + m.t
        self.times.append(t[1:])               # t[0] is the resting pose already written
        self.pos.append(m.position[1:])
        self.quat.append(m.quaternion[1:])
        start, end = self.now, self.now + m.t[-1]
        self.now = end + self.dt
        return start, end


def _scale_readings(lab: Lab, rng: np.random.Generator, load: list, t0: float,
                    t1: float) -> tuple[Array, Array]:
    """10 Hz readings (kg) of the load intervals, with bounce, bias, noise and resolution."""
    s = lab.scale
    rate = lab.weight_rate
    t = np.arange(t0 + rng.uniform(0, 1 / rate), t1, 1 / rate)
    value = np.zeros_like(t)
    starts = np.array([iv[0] for iv in load])
    for (a, b, kg, extra) in load:
        inside = (t >= a) & (t < b)
        value[inside] = kg + extra
    # putting the bottle down: a short bounce at the start of each rest that follows a lift
    settle = s.settle_time
    lifted = [(a, kg) for (a, b, kg, _), prev in zip(load[1:], load[:-1]) if prev[1] < a - 1e-9]
    for a, kg in lifted:
        inside = (t >= a) & (t < a + settle)
        tau = t[inside] - a
        value[inside] += kg * 0.25 * np.exp(-tau / (settle / 3)) * np.cos(2 * np.pi * 7 * tau)
    # lifting: the hand takes over part of the weight during the last 0.15 s
    for (_, b, _kg, _), nxt in zip(load[:-1], np.append(starts[1:], np.inf)):
        if nxt > b + 1e-9:
            inside = (t >= b - 0.15) & (t < b)
            value[inside] *= (b - t[inside]) / 0.15
    bias = rng.uniform(-1, 1) * s.bias
    noisy = value + bias + rng.normal(0, s.noise, len(t))
    resolution = s.resolution
    reading = np.round(noisy / resolution) * resolution
    reading[value == 0] = np.round(rng.normal(0, s.noise, int(np.sum(value == 0)))
                                   / resolution) * resolution
    return t, reading


def simulate_recording(plan: RecordingPlan, lab: Lab) -> tuple[Recording, list[MotionSummary]]:
    """Simulate one recording; returns it (poses in the world frame) and its true motions."""
    rng = np.random.default_rng(plan.seed)
    cfg = CONFIGURATIONS[plan.configuration]
    bottle = lab.cell.bottle
    model = BottleModel(bottle, spout=cfg.spout)
    dt = 1.0 / lab.pose_rate
    timeline = _Timeline(dt, plan.start)
    home = lab.scale_top
    fill_low, fill_high = lab.fill
    rest_low, rest_high = lab.rest
    fail = dict(lab.failures)
    empty_mass = bottle.empty_mass
    liquid = rng.uniform(fill_low, fill_high)
    timeline.rest(home, 2.0, empty_mass + liquid)
    truths: list[MotionSummary] = []
    emptied = 0
    target_mass = lab.marker_mass(cfg.marker)
    while emptied < plan.bottles:
        target = target_mass * rng.uniform(0.94, 1.06)
        last = liquid < 1.3 * target
        draw = rng.uniform()
        failure = None
        for kind in ('spill', 'aborted', 'scale_bump', 'repeated', 'unusual'):
            if draw < fail[kind]:
                failure = kind
                break
            draw -= fail[kind]
        if last and failure in ('aborted', 'repeated', 'spill'):
            failure = None                  # the emptying pour keeps its own pattern
        intent = Intent(math.inf if last else target, cfg,
                            None if failure == 'scale_bump' else failure)
        motion = synthesize_pour(rng, plan.person, intent, model, lab.glass,
                                 home, liquid, lab.pose_rate)
        start, end = timeline.motion(motion)
        liquid = motion.liquid_after
        on_scale = empty_mass + liquid
        rest = rng.uniform(rest_low, rest_high)
        loss = motion.liquid_before - motion.liquid_after
        shown = loss                        # what the scale shows as poured
        if failure == 'scale_bump':         # a hand on the scale outweighs what was poured
            bump = loss + rng.uniform(0.03, 0.08)
            shown = loss - bump
            timeline.rest(home, rest, on_scale, bump, rng.uniform(1.0, 2.0))
        else:
            timeline.rest(home, rest, on_scale)
        label = FAILURE_LABELS.get(failure) if failure else None
        truths.append(MotionSummary(
            bag=plan.path, index=len(truths), start=round(start, 4), end=round(end, 4),
            initial_amount=round(motion.liquid_before * 1000, 2),
            poured_amount=round(shown * 1000, 2),
            configuration=plan.configuration, valid=label is None, failure=label,
            extra={'bottle_loss': round(loss * 1000, 2),
                   'glass_amount': round(motion.glass_amount * 1000, 2),
                   'spilled_amount': round(motion.spilled * 1000, 2),
                   'person': plan.person.name, 'last_of_bottle': bool(last),
                   'unusual': failure == 'unusual', 'scale_bump': failure == 'scale_bump',
                   'max_tilt_deg': round(math.degrees(motion.max_tilt), 1)}))
        if liquid < lab.empty_below or last:
            emptied += 1
            if emptied < plan.bottles:
                new = rng.uniform(fill_low, fill_high)
                timeline.refill(home, rng.uniform(4.0, 6.0), empty_mass, liquid, new)
                liquid = new
                timeline.rest(home, rng.uniform(1.0, 2.0), empty_mass + liquid)
    timeline.rest(home, 2.0, empty_mass + liquid)
    t = np.concatenate(timeline.times)
    glass2mouth_p = np.vstack(timeline.pos)
    glass2mouth_q = np.vstack(timeline.quat)
    noise = lab.motion_capture_noise
    glass2mouth_p = glass2mouth_p + rng.normal(0, noise, glass2mouth_p.shape)
    world2glass = lab.world2glass
    R = world2glass[:3, :3]
    position = glass2mouth_p @ R.T + world2glass[:3, 3]
    quaternion = quaternion_from_matrix(R @ matrix_from_quaternion(glass2mouth_q))
    weight_time, weight = _scale_readings(lab, rng, timeline.load, plan.start, timeline.now)
    recording = Recording(t, np.hstack([position, quaternion]), weight_time, weight,
                          world2glass, lab.world2table,
                          lab.frames)
    return recording, truths
