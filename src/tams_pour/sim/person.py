"""A simulated person pouring from a tracked bottle (the human motions of thesis chapter 7.2).

One call of :func:`synthesize_pour` makes one motion, from lifting the bottle off the scale to
putting it back, in the glass frame, at the motion-capture rate. The pour itself is closed-loop
with the liquid model: the person tilts until the liquid flows at a comfortable rate, keeps it
there, and tilts back when the glass approaches the configuration's marker (reacting with a
delay and anticipating the stream still in the air), so durations and amounts come from the
physics rather than from a script.

What the thesis observed is built in:

- the pour point is above and close to the outer edge of the glass (7.2, 1);
- the mouth is kept level while tilting (the hand rises), and the hand does not go all the way
  down while tilting back, so the mouth returns higher than it came (7.2, 2); slow pours bring
  the hand back down more (7.2.4);
- high pours start close, move away and up while the liquid flows, and come back close before
  the end (7.2.3);
- with a spout the tracked mouth sits a spout length farther out (7.2.2);
- the pour that empties a bottle is tilted much more (7.2.1);
- physiological tremor (8-12 Hz, below a millimetre) and slow corrections (fig. 6.6).

Frames: the glass frame (z up, origin at the inside bottom centre); ``u`` is the horizontal unit
vector from the glass axis towards the pour point; the bottle tilts towards the glass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from ..geometry.transforms import (
    Array,
    matrix_from_rotation_vector,
    quaternion_from_matrix,
    rotation_about_axis,
    rotation_z,
)
from ..liquid.model import BottleModel, GlassGeometry, PourState
from ..motion.recording import Configuration

__all__ = ['Person', 'Intent', 'HumanMotion', 'synthesize_pour', 'tremor']

DEG = math.pi / 180


@dataclass(frozen=True)
class Person:
    """Habits of one person: tremor amplitude (m) and frequency (Hz), slow drift (m RMS),
    speed factor, pour height above the rim (m), side (rad) from which they pour."""

    name: str
    tremor: float = 0.0006
    tremor_hz: float = 10.0
    drift: float = 0.002
    speed: float = 1.0
    height: float = 0.035
    side: float = 0.0


@dataclass(frozen=True)
class Intent:
    """What the person means to do: pour ``target`` kg into the glass (inf: empty the bottle);
    ``failure`` is None or one of spill, aborted, repeated, unusual."""

    target: float
    configuration: Configuration
    failure: str | None = None


@dataclass
class HumanMotion:
    """A motion from lift-off (t = 0) to set-down (t[-1]).

    t : (n,) s; position : (n, 3) m and quaternion : (n, 4) of the mouth in the glass frame;
    liquid masses in kg.
    """

    t: Array
    position: Array
    quaternion: Array
    liquid_before: float
    liquid_after: float
    glass_amount: float
    spilled: float
    max_tilt: float
    events: dict = field(default_factory=dict)


def _smoothstep(s: Array) -> Array:
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)           # min-jerk profile


def _catmull_rom(points: Array, s: Array) -> Array:
    """Positions (k, 3) at parameters s (k,) in [0, 1] along a Catmull-Rom curve through
    ``points`` (m, 3), uniform in the segment index."""
    p = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
    m = len(points) - 1
    x = np.clip(s, 0, 1) * m
    i = np.minimum(x.astype(int), m - 1)
    u = (x - i)[:, None]
    p0, p1, p2, p3 = p[i], p[i + 1], p[i + 2], p[i + 3]
    return 0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u ** 2
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * u ** 3)


def _orientation(phi: float, theta: Array, psi: float) -> Array:
    """Rotations (k, 3, 3): heading phi, tilt theta (k,) towards the glass, spin psi."""
    base = rotation_z(phi)[:3, :3]
    tilt = rotation_about_axis([0.0, -1.0, 0.0], theta)          # axis z -> (-sin, 0, cos)
    spin = rotation_z(psi)[:3, :3]
    return np.einsum('ij,kjl,lm->kim', base, tilt, spin)


def tremor(rng: np.random.Generator, t: Array, person: Person) -> tuple[Array, Array]:
    """Hand jitter of one person: position offsets (k, 3) m and small rotation vectors (k, 3)
    rad. Three sinusoids near the tremor frequency with slowly varying amplitude, plus slowly
    wandering corrections (low-passed noise around 1 Hz)."""
    k = len(t)
    pos = np.zeros((k, 3))
    for _ in range(3):
        f = person.tremor_hz + rng.uniform(-1.2, 1.2)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        envelope = 1 + 0.35 * np.sin(2 * np.pi * rng.uniform(0.2, 0.5) * t + rng.uniform(0, 6.3))
        pos += np.outer(np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3)) * envelope, direction)
    pos *= person.tremor / np.sqrt(np.mean(pos ** 2) * 3 + 1e-18)
    dt = float(np.median(np.diff(t))) if k > 1 else 1 / 240
    alpha = 1 - math.exp(-2 * math.pi * 1.0 * dt)             # 1 Hz, applied twice
    drift = rng.normal(size=(k, 3))
    for _ in range(2):
        drift = lfilter([alpha], [1, alpha - 1], drift, axis=0)
    drift -= drift.mean(axis=0)
    drift *= person.drift / (np.sqrt(np.mean(drift ** 2) * 3) + 1e-18)
    rotation = (pos / max(person.tremor, 1e-9) * (0.25 * DEG)
                + drift / max(person.drift, 1e-9) * (0.4 * DEG))
    return pos + drift, rotation


class _Pourer:
    """State of one synthesis (see :func:`synthesize_pour`)."""

    def __init__(self, rng: np.random.Generator, person: Person, intent: Intent,
                 model: BottleModel, glass: GlassGeometry, scale_top: Array, liquid: float,
                 dt: float) -> None:
        self.rng, self.person, self.intent = rng, person, intent
        self.model, self.glass, self.dt = model, glass, dt
        cfg = intent.configuration
        self.slow, self.high, self.spout = cfg.slow, cfg.high, cfg.spout
        self.last = math.isinf(intent.target)
        self.L = model.bottle.height / 2                          # hand to mouth
        self.pace = person.speed * (0.55 if self.slow else 1.0) * rng.uniform(0.9, 1.1)
        self.phi = math.pi / 2 + person.side + rng.normal(0, 0.08)
        self.u = np.array([math.cos(self.phi), math.sin(self.phi), 0.0])
        self.psi = rng.uniform(-math.pi, math.pi)
        rim = glass.height
        # the mouth over the rim, the stream falling just inside it
        edge = glass.inner_radius + rng.uniform(-0.006, 0.002)
        if intent.failure == 'spill':
            edge += rng.uniform(0.035, 0.05)                     # misses the glass
        if self.spout:
            edge += model.bottle.spout_length * 0.8
        height = person.height * rng.uniform(0.8, 1.25) + (0.01 if self.spout else 0.0)
        self.p_pour = edge * self.u + np.array([0, 0, rim + height])
        self.p_start = np.asarray(scale_top, dtype=float)
        self.max_reach = 0.10                    # m from the glass axis while pouring
        self.state = PourState(model, glass, liquid)
        self.liquid_before = liquid
        self.t: list[float] = []
        self.p: list[Array] = []
        self.theta: list[float] = []
        self.events: dict = {}

    # -- helpers --------------------------------------------------------------------------------

    def axis(self, theta: float) -> Array:
        return math.cos(theta) * np.array([0, 0, 1.0]) - math.sin(theta) * self.u

    def emit(self, p: Array, theta: float) -> None:
        self.t.append(len(self.t) * self.dt)
        self.p.append(np.array(p, dtype=float))
        self.theta.append(float(theta))

    def pose(self, p: Array, theta: float) -> Array:
        T = np.eye(4)
        T[:3, :3] = _orientation(self.phi, np.array([theta]), self.psi)[0]
        T[:3, 3] = p
        return T

    def travel(self, points: list, duration: float, theta0: float, theta1: float,
               tilt_from: float = 0.0, tilt_to: float = 1.0) -> None:
        """Move along a curve through ``points`` in ``duration`` s (min-jerk timing) while the
        tilt goes from theta0 to theta1 between fractions tilt_from and tilt_to."""
        n = max(2, int(round(duration / self.dt)))
        s = _smoothstep(np.arange(1, n + 1) / n)
        path = _catmull_rom(np.array(points, dtype=float), s)
        w = _smoothstep((np.arange(1, n + 1) / n - tilt_from) / max(tilt_to - tilt_from, 1e-6))
        for p, f in zip(path, w):
            theta = theta0 + (theta1 - theta0) * f
            self.state.step(self.pose(p, theta), self.dt)
            self.emit(p, theta)

    # -- phases ---------------------------------------------------------------------------------

    def approach(self) -> None:
        lift = self.p_start + [0, 0, 0.06]
        pre = self.p_pour + 0.015 * self.u
        # people wander sideways (along the glass x axis) on the way, some more than others
        mid = (lift + pre) / 2 + [self.rng.normal(0.02, 0.05), 0, 0.015]
        volume = self.state.bottle / self.model.liquid.density
        onset = self.model.onset_tilt(volume) if volume > 0 else math.pi / 2
        self.theta_pre = max(20 * DEG, onset - self.rng.uniform(22, 30) * DEG)
        if self.intent.failure == 'aborted':        # never tilted far: an aborted pour
            self.theta_abort = self.rng.uniform(28, 46) * DEG
            self.theta_pre = min(self.theta_pre, self.theta_abort - 8 * DEG)
        points = [self.p_start, lift]
        if self.intent.failure == 'unusual':                     # a far detour first (fig. 7.4)
            far = np.array([-0.38, 0.24, 0.30]) + self.rng.uniform(-0.04, 0.04, 3)
            points += [far]
            self.events['detour'] = far.tolist()
        points += [mid, pre]
        duration = (1.3 + (1.2 if self.intent.failure == 'unusual' else 0.0)) / self.pace
        self.travel(points, duration * self.rng.uniform(0.9, 1.1), 0.0, self.theta_pre, 0.55, 1.0)

    def pour(self, target: float) -> None:
        """Closed-loop tilting until ``target`` kg more are in the glass (or the bottle is
        empty)."""
        dt = self.dt
        q_want = (0.018 if self.slow else 0.040) * self.person.speed * self.rng.uniform(0.85, 1.15)
        w_up = (30 if self.slow else 55) * DEG * self.person.speed
        w_down = (70 if self.slow else 140) * DEG * self.person.speed
        theta_max = (150 if self.last else 118) * DEG
        if self.intent.failure == 'aborted':
            theta_max = self.theta_abort
        delay = max(1, int(round(self.rng.uniform(0.15, 0.3) / dt)))
        anticipation = 0.3
        start_glass = self.state.in_glass
        theta = self.theta
        p = self.p[-1].copy()
        hold = self.p_pour.copy()
        far = hold.copy()
        if self.high:
            rise = self.rng.uniform(0.06, 0.10) if self.spout else self.rng.uniform(0.10, 0.15)
            far = hold + self.u * self.rng.uniform(0.0, 0.02) + [0, 0, rise]
        aim = self.glass.inner_radius * self.rng.uniform(0.2, 0.5)
        rates: list[float] = []
        poured: list[float] = []
        mode, t_mode, quiet = 'in', 0.0, 0.0
        flowing_since = None
        theta_now = theta[-1]
        for _ in range(int(20 / dt)):
            q_seen = rates[-delay] if len(rates) >= delay else 0.0
            got = poured[-delay] if len(poured) >= delay else 0.0
            if mode == 'in':
                if q_seen >= q_want or theta_now >= theta_max:
                    mode = 'hold'
                else:
                    theta_now += w_up * dt
            elif mode == 'hold':
                t_mode += dt
                if not self.last and self.intent.failure != 'aborted':
                    theta_now += float(np.clip((q_want - q_seen) / q_want, -1, 1)) * 20 * DEG * dt
                if self.intent.failure == 'aborted' and t_mode > 0.5:
                    mode = 'out'
                elif not self.last and got + q_seen * anticipation >= target:
                    mode = 'out'
                elif self.last:
                    quiet = quiet + dt if q_seen < 0.002 else 0.0
                    if self.state.bottle < 0.003 or quiet > 0.5:
                        mode = 'out'
            if mode == 'out':
                break
            theta_now = float(np.clip(theta_now, 0, theta_max))
            # position: level mouth; high pours move away and up while it flows, back near the end
            if self.high:
                if q_seen > 0.5 * q_want and flowing_since is None:
                    flowing_since = len(rates)
                near_end = got >= 0.6 * target if not self.last else self.state.bottle < 0.06
                goal = far if flowing_since is not None and not near_end else hold
                p += (goal - p) * min(1.0, dt / (0.6 if goal is far else 0.35))
            else:
                p += (hold - p) * min(1.0, dt / 0.25)
            # the person watches the stream and moves so that it lands just inside the near
            # edge: outwards when it would shoot across the glass, inwards when it falls short
            q, wetted, glug = self.state.last_flow
            if q > 0 and self.intent.failure != 'spill':            # spilling: not watching
                landing, _, below = self.state.stream(self.pose(p, theta_now), q, wetted, glug)
                if not below:
                    error = float(landing @ self.u[:2]) - aim
                    # ... but keeps the bottle within reach of the glass (a hand's width)
                    room = self.max_reach - float(p[:2] @ self.u[:2])
                    step = float(np.clip(-error * min(1.0, 5.0 * dt), -0.05, min(room, 0.05)))
                    shift = step * self.u
                    hold, far, p = hold + shift, far + shift, p + shift
            rate, _ = self.state.step(self.pose(p, theta_now), dt)
            rates.append(rate)
            poured.append(self.state.in_glass + self.state.spilled - start_glass)
            self.emit(p, theta_now)
        self.events.setdefault('pour_starts', []).append(self.t[-len(rates)] if rates else None)
        self.tilt_back(w_down)

    def tilt_back(self, w_down: float) -> None:
        """Tilt back to about 25 deg; the hand stays up partly, so the mouth rises."""
        dt = self.dt
        theta0 = self.theta[-1]
        f = self.rng.uniform(0.2, 0.3) if self.slow else self.rng.uniform(0.4, 0.6)
        hand0 = self.p[-1] - self.L * self.axis(theta0)
        theta = theta0
        end = 25 * DEG
        while theta > end:
            theta = max(end, theta - w_down * dt)
            drop = (1 - f) * self.L * (math.cos(theta) - math.cos(theta0))
            hand = hand0 - np.array([0, 0, 1.0]) * drop
            p = hand + self.L * self.axis(theta)
            self.state.step(self.pose(p, theta), dt)
            self.emit(p, theta)

    def retreat_and_come_back(self) -> None:
        """Repeated failure: away across the y toggle without putting the bottle down, back."""
        p = self.p[-1]
        away = p + self.u * self.rng.uniform(0.17, 0.22) + [0, 0, 0.04]
        self.travel([p, away], 1.0 / self.pace, self.theta[-1], 10 * DEG)
        pre = self.p_pour + 0.015 * self.u
        self.travel([away, pre], 1.0 / self.pace, 10 * DEG, self.theta_pre, 0.4, 1.0)

    def go_home(self) -> None:
        p = self.p[-1]
        above = self.p_start + [0, 0, 0.05]
        points = [p, p + self.u * 0.03 + [0, 0, 0.02]]
        if self.intent.failure == 'spill':                        # out of the pouring area
            out = np.array([self.rng.uniform(0.24, 0.40), p[1] + 0.05, p[2] + 0.05])
            points.append(out)
            self.events['out_of_area'] = out.tolist()
        points += [(p + above) / 2 + [self.rng.normal(0.02, 0.05), 0, 0.05], above, self.p_start]
        duration = (1.3 + (0.8 if self.intent.failure == 'spill' else 0.0)) / self.pace
        self.travel(points, duration * self.rng.uniform(0.9, 1.1), self.theta[-1], 0.0, 0.0, 0.45)


def synthesize_pour(rng: np.random.Generator, person: Person, intent: Intent,
                    model: BottleModel, glass: GlassGeometry, scale_top: Array,
                    liquid: float, rate: float = 240.0) -> HumanMotion:
    """One motion in the glass frame (see the module docstring).

    Parameters
    ----------
    scale_top : array, shape (3,), m
        Mouth position of the bottle standing on the scale, in the glass frame.
    liquid : float, kg
        Liquid in the bottle when it is lifted.
    rate : float, Hz
        Motion-capture rate.
    """
    pourer = _Pourer(rng, person, intent, model, glass, scale_top, liquid, 1.0 / rate)
    pourer.emit(pourer.p_start, 0.0)
    pourer.approach()
    if intent.failure == 'repeated':
        pourer.pour(intent.target / 2)
        pourer.retreat_and_come_back()
        pourer.pour(intent.target / 2)
    else:
        pourer.pour(intent.target)
    pourer.go_home()
    t = np.array(pourer.t)
    position = np.array(pourer.p)
    theta = np.array(pourer.theta)
    jitter, rotvec = tremor(rng, t, person)
    # the hand holds the bottle: jitter fades in after lifting and out before putting down
    fade = np.minimum(_smoothstep(t / 0.3), _smoothstep((t[-1] - t) / 0.3))[:, None]
    position = position + jitter * fade
    R = matrix_from_rotation_vector(rotvec * fade) @ _orientation(pourer.phi, theta, pourer.psi)
    st = pourer.state
    return HumanMotion(t, position, quaternion_from_matrix(R), liquid, st.bottle, st.in_glass,
                       st.spilled, float(theta.max()), pourer.events)
