r"""Quasi-static outflow of a liquid from a tilted bottle into a glass (thesis 4.1, 4.2).

The model answers, for a sequence of bottle-mouth poses and an initial liquid mass, how much
flows out when, how much lands in the glass and how much is spilled. It is what the simulated
lab pours with and what scores a robot's pour.

Geometry
--------
The bottle is axisymmetric: a cylindrical body (inner radius ``body_radius - lip_thickness``),
a conical shoulder, a cylindrical neck whose bore is the mouth (radius ``r``). The bottle frame
is the mouth centre, +z out of the mouth along the axis. Tilted by ``theta`` (angle between the
axis and the vertical), a point at axial coordinate z <= 0 and lateral coordinate x (towards the
low side) lies ``z cos(theta) - x sin(theta)`` above the mouth centre.

Free surface
------------
Quasi-static: the surface is a horizontal plane (no sloshing). The volume below a plane at
height h, V(theta, h), is summed over thin axial slices, each a circular segment; it is
tabulated once per bottle over theta (1 deg) and h, and inverted by interpolation for the
surface height h_s(theta, V). The bottle holds V_hold(theta) = V(theta, h_lip) without pouring,
h_lip = -r sin(theta) being the lowest point of the lip.

Outflow
-------
Over the lip, with the head d(x) = h_s + x sin(theta) above each point of the opening,

    Q_lip = C_d k_visc sqrt(2 g) \int_wetted b(x) sqrt(d(x)) kappa(theta) dx,

b(x) = 2 sqrt(r^2 - x^2) the chord of the circular mouth, kappa = sin(theta) below 90 deg tilt
(the weir: the chord at height z = -x sin(theta), dz = sin(theta) dx, i.e. the issue's
C_d sqrt(2g) \int b(z) sqrt(h - z) dz) and 1 beyond (an orifice facing down: velocity normal to
its area, so upside down Q = C_d A sqrt(2 g h)). C_d = 0.62 (sharp-edged orifice); k_visc is a
viscosity factor (1 for water, < 1 for syrups).

Glugging (the "vacuum effect" of thesis 4.1): every volume that leaves must be replaced by air
entering through the same mouth. While part of the opening is dry, air passes there; once the
mouth is submerged it must bubble in against the outflow, which limits the flow to

    Q_air = C_g (pi D^2 / 4) sqrt(g D) (1 + k_i sin^2 theta) + C_a A_dry sqrt(g D),

D = 2r: the flooding limit of counter-current flow in a tube, of the order found for inverted
bottles by Clanet & Searby ("On the glug-glug of ideal bottles", J. Fluid Mech. 510, 2004:
Q ~ 0.2 (pi D^2/4) sqrt(g D)); inclined bottles empty faster because the air rises along the
upper wall (k_i). A_dry is the dry part of the opening. Q = min(Q_lip, Q_air). A bottle with a
pour spout is vented (no air limit), its lip lies ``spout_length`` further along the axis and
its opening is the spout's.

Stream and spilling
-------------------
The stream leaves the wetted part of the lip at the mean exit speed Q / (C_d A_wet) along the
bottle axis and falls ballistically to the height of the glass rim; the share of its
cross-section (radius from continuity at that speed; doubled while glugging, when the stream
pulses and sprays) that lands inside the rim circle goes into the glass, the rest is spilled.
A stream leaving below the rim goes in if the lip is inside the glass. An overfull glass spills.
Mass is conserved exactly: every outflow step is split into glass and spill shares summing to it.

Assumptions: a Newtonian liquid (the liquid table's density; its viscosity only through
``viscosity_factor``), no surface tension or dripping along the outside of the
neck, no sloshing, instant transit of the stream. Constants C_g = 0.2, k_i = 1, C_a = 1 are
order-of-magnitude calibrations (an upright-to-inverted 0.75 l bottle with a 22 mm mouth
empties at tens of ml/s), exposed in :class:`LiquidParameters`.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..cell.config import Bottle, GlassConfig, Liquid
from ..geometry.transforms import Array, pose_tilt
from . import kernels
from .kernels import GRAVITY

__all__ = ['LiquidParameters', 'GlassGeometry', 'BottleModel', 'PourResult', 'simulate_pour',
           'GRAVITY', 'JET_SPREAD', 'JET_SPEEDS', 'jet_variants']

#: how far the stream's speed at the lip may be from the model's for the same flow: the scale
#: tells a tuner the flow (the discharge coefficient times the viscosity factor), not how fast
#: the stream leaves the lip (the flow over the discharge coefficient), which sets where it
#: lands; a viscosity factor this far off moves the speed as much
JET_SPREAD = 0.3
JET_SPEEDS = (1.0 - JET_SPREAD, 1.0 + JET_SPREAD)     # times the model's


@dataclass(frozen=True)
class LiquidParameters:
    """The liquid (density, viscosity factor: the liquid table's; defaults water) and the
    model's coefficients (module docstring; ``tune_pouring`` fits them)."""

    density: float = 998.0              # kg/m^3
    discharge_coefficient: float = 0.62
    viscosity_factor: float = 1.0
    glug_coefficient: float = 0.2
    inclination_gain: float = 1.0
    air_gap_coefficient: float = 1.0

    def of(self, liquid: Liquid) -> LiquidParameters:
        """These coefficients for ``liquid`` of the liquid table."""
        return dataclasses.replace(self, density=liquid.density,
                                   viscosity_factor=liquid.viscosity_factor)


@dataclass(frozen=True)
class GlassGeometry:
    """A cylindrical glass: ``world2glass`` (4, 4) at the inside bottom centre, z up."""

    world2glass: Array
    inner_radius: float
    height: float                       # inner height of the rim above the glass frame, m

    @property
    def capacity(self) -> float:
        return float(np.pi * self.inner_radius ** 2 * self.height)

    @functools.cached_property
    def glass2world(self) -> Array:
        """The inverse of ``world2glass`` (4, 4), once per glass."""
        return np.linalg.inv(self.world2glass)

    @functools.cached_property
    def record(self) -> Array:
        """The glass as the compiled steps take it (:func:`.liquid_kernels.glass_record`)."""
        return kernels.glass_record(self.glass2world, self.inner_radius, self.height,
                                    self.capacity)

    @classmethod
    def of(cls, world2glass: Array, glass: GlassConfig) -> GlassGeometry:
        """The cell's glass (its inner radius and rim height) at ``world2glass`` (4, 4)."""
        return cls(np.asarray(world2glass, dtype=float), glass.inner_radius, glass.inner_height)


@functools.lru_cache(maxsize=16)
def _volume_table(profile: tuple, step: float, n_theta: int, n_h: int) -> tuple:
    """V(theta, h) table for the inner radius profile ``profile`` (radii of slices from the
    mouth down, ``step`` m apart)."""
    radius = np.array(profile)
    z = -(np.arange(len(radius)) + 0.5) * step                   # slice centres, mouth = 0
    theta = np.linspace(0.0, np.pi, n_theta)
    reach = len(radius) * step + radius.max()
    h = np.linspace(-reach, reach, n_h)
    table = np.empty((n_theta, n_h))
    for i, th in enumerate(theta):
        s = max(np.sin(th), 1e-12)
        c = (z[None, :] * np.cos(th) - h[:, None]) / s             # (n_h, n_slices)
        u = np.clip(c / radius[None, :], -1.0, 1.0)
        area = radius ** 2 * (np.arccos(u) - u * np.sqrt(1.0 - u * u))
        table[i] = area.sum(axis=1) * step
    return theta, h, np.maximum.accumulate(table, axis=1)


#: the tilts (rad) at which :meth:`BottleModel.onset_tilt` looks for the onset
_ONSET_TILTS = np.radians(np.arange(0.0, 180.01, 0.25))


class BottleModel:
    """Free surface and outflow of one bottle (see the module docstring for the equations).

    Parameters
    ----------
    bottle : Bottle
    spout : bool
        A vented pour spout is attached.
    liquid : LiquidParameters
    """

    def __init__(self, bottle: Bottle, spout: bool = False,
                 liquid: LiquidParameters = LiquidParameters(), slice_step: float = 5e-4) -> None:
        self.bottle = bottle
        self.liquid = liquid
        self.spout = spout and bottle.spout_length > 0
        self.lip_offset = bottle.spout_length if self.spout else 0.0
        self.mouth_radius = bottle.spout_mouth_radius if self.spout else bottle.mouth_radius
        body = bottle.body_radius - bottle.lip_thickness
        neck = bottle.mouth_radius
        depth = np.arange(0.0, bottle.height + self.lip_offset, slice_step) + slice_step / 2
        s = depth - self.lip_offset                                # below the bottle mouth
        shoulder_top = bottle.neck_height
        shoulder_bottom = bottle.neck_height + bottle.shoulder_height
        radius = np.where(s < shoulder_top, neck, np.where(
            s < shoulder_bottom,
            neck + (body - neck) * (s - shoulder_top) / bottle.shoulder_height, body))
        radius = np.where(s < 0, self.mouth_radius, radius)       # the spout's bore
        self.theta_grid, self.h_grid, self.table = _volume_table(
            tuple(np.round(radius, 9)), slice_step, 181, 700)
        self.capacity = float(self.table[0, -1])
        self._onset_holds: Array | None = None
        self.coefficients = kernels.coefficients(self.mouth_radius, self.lip_offset,
                                                 self.spout, liquid)

    def with_liquid(self, liquid: LiquidParameters) -> BottleModel:
        """The same bottle with ``liquid`` (the geometry's tables are shared)."""
        other = copy.copy(self)
        other.liquid = liquid
        other.coefficients = kernels.coefficients(self.mouth_radius, self.lip_offset,
                                                  self.spout, liquid)
        return other

    # -- statics ------------------------------------------------------------------------------

    def volume_below(self, theta: float, h: float) -> float:
        """Liquid volume (m^3) below a horizontal plane h m above the lip centre at tilt theta."""
        return kernels.volume_below(self.table, self.h_grid, float(theta), float(h))

    def surface_height(self, theta: float, volume: float) -> float:
        """Height (m) of the free surface above the lip centre holding ``volume`` m^3."""
        return kernels.surface_height(self.table, self.h_grid, float(theta), float(volume))

    def lip_height(self, theta: float) -> float:
        """Lowest point of the lip relative to its centre (m)."""
        return -self.mouth_radius * float(np.sin(theta))

    def hold_volume(self, theta: float) -> float:
        """Largest volume (m^3) the bottle holds at tilt theta without pouring."""
        return kernels.hold_volume(self.table, self.h_grid, self.coefficients, float(theta))

    def onset_tilt(self, volume: float) -> float:
        """Smallest tilt (rad), in steps of 0.25 deg, at which ``volume`` m^3 starts to flow
        out."""
        if self._onset_holds is None:         # what each step holds, once per model
            self._onset_holds = np.array([self.hold_volume(th) for th in _ONSET_TILTS])
        pouring = np.flatnonzero(self._onset_holds < volume)
        return float(_ONSET_TILTS[pouring[0]]) if len(pouring) else float(np.pi)

    # -- outflow ------------------------------------------------------------------------------

    def outflow(self, theta: float, volume: float) -> tuple[float, float, bool]:
        """(Q m^3/s, wetted area m^2, air-limited) at tilt theta holding ``volume`` m^3."""
        return kernels.outflow(self.table, self.h_grid, self.coefficients, float(theta),
                               float(volume))


@dataclass(frozen=True)
class PourResult:
    """Masses over time of a simulated pour, kg, shape (n,) each (t in s)."""

    t: Array
    bottle: Array           # liquid left in the bottle
    glass: Array            # liquid in the glass
    spilled: Array
    rate: Array             # outflow, kg/s
    tilt: Array             # rad
    glugging: Array         # bool

    @property
    def poured(self) -> float:
        return float(self.glass[-1] - self.glass[0])

    def spilled_before(self, amount: float) -> float:
        """kg spilled until the glass had gained ``amount`` kg (all of it, if it never did):
        where a controller ends the pour."""
        reached = np.flatnonzero(self.glass - self.glass[0] >= amount)
        return float(self.spilled[reached[0] if len(reached) else -1])

    @property
    def outflow_duration(self) -> float:
        """Seconds with a noticeable outflow (> 1 g/s)."""
        dt = np.diff(self.t, append=self.t[-1])
        return float(np.sum(dt[self.rate > 1e-3]))


class PourState:
    """Integrates a pour step by step (used by the simulated person, who reacts to it); the
    steps are :func:`.liquid_kernels.pour_steps`."""

    def __init__(self, model: BottleModel, glass: GlassGeometry, liquid_mass: float,
                 glass_mass: float = 0.0, jet_speeds: tuple[float, ...] = ()) -> None:
        self.model = model
        self.glass = glass
        self.bottle = float(liquid_mass)
        self.in_glass = float(glass_mass)
        self.spilled = 0.0
        # what a stream leaving the lip this many times as fast would have spilled (kg) of
        # the same outflow: the landing only, a cheap check of :func:`jet_variants`' kind
        self.jet_speeds = tuple(jet_speeds)
        self._jet_speeds = np.array(self.jet_speeds, dtype=float)
        self.jet_spilled = [0.0] * len(self.jet_speeds)
        self.last_flow = (0.0, 0.0, False)        # (Q m^3/s, wetted m^2, air-limited)

    def step(self, world2mouth: Array, dt: float, substep: float = 1.0 / 480) -> tuple[float, bool]:
        """Advance by ``dt`` s holding the mouth at ``world2mouth`` (4, 4); returns
        (outflow kg/s, glugging)."""
        rates, glugging, _ = self.steps(np.asarray(world2mouth, dtype=float)[None],
                                        np.array([dt], dtype=float),
                                        np.array([substep], dtype=float))
        return float(rates[0]), bool(glugging[0])

    def steps(self, world2mouth: Array, durations: Array, substeps: Array,
              upright_from: int | None = None) -> tuple[Array, Array, int]:
        """:meth:`step` along poses (n, 4, 4), ``durations[k]`` (n,) s at pose k in steps of at
        most ``substeps[k]`` (n,) s. From step ``upright_from`` on, they end at the first step
        without flow whose tilt holds what is left (None: never). Returns the outflow (kg/s)
        and glugging of each step taken, and their number."""
        state = np.array([self.bottle, self.in_glass, self.spilled, *self.last_flow,
                          *self.jet_spilled], dtype=float)
        n = len(world2mouth)
        rates, glugging, taken = kernels.pour_steps(
            self.model.table, self.model.h_grid, self.model.coefficients, self.glass.record,
            self._jet_speeds, np.ascontiguousarray(world2mouth, dtype=float),
            np.asarray(durations, dtype=float), np.asarray(substeps, dtype=float), state,
            n if upright_from is None else upright_from)
        self.bottle, self.in_glass, self.spilled = (float(x) for x in state[:3])
        self.last_flow = (float(state[3]), float(state[4]), bool(state[5]))
        self.jet_spilled = [float(x) for x in state[kernels.STATE_FIXED:]]
        return rates[:taken], glugging[:taken], int(taken)

    def stream(self, world2mouth: Array, q: float, wetted: float, air_limited: bool,
               speed_factor: float = 1.0) -> tuple[Array, float, bool]:
        """Where the stream (leaving the lip ``speed_factor`` times as fast as the model says)
        meets the rim plane: (x, y) in the glass frame (m), its radius (m), and whether it
        leaves the lip below the rim (then (x, y) is the lip itself)."""
        coefficients, glass = self.model.coefficients, self.glass.record
        start, direction = kernels.jet_origin(coefficients, glass,
                                              np.asarray(world2mouth, dtype=float))
        x, y, width, below_rim = kernels.landing(coefficients, glass, start, direction,
                                                 float(q), float(wetted), bool(air_limited),
                                                 float(speed_factor))
        return np.array([x, y]), float(width), bool(below_rim)


def jet_variants(model: BottleModel) -> list[BottleModel]:
    """``model`` with the stream leaving the lip :data:`JET_SPREAD` slower and faster for the
    same flow."""
    variants = []
    for speed in JET_SPEEDS:
        liquid = dataclasses.replace(
            model.liquid, discharge_coefficient=model.liquid.discharge_coefficient / speed,
            viscosity_factor=model.liquid.viscosity_factor * speed)
        variants.append(model.with_liquid(liquid))
    return variants


def simulate_pour(model: BottleModel, t: ArrayLike, world2mouth: ArrayLike,
                  liquid_mass: float, glass: GlassGeometry,
                  glass_mass: float = 0.0, substep: float = 1.0 / 480) -> PourResult:
    """Pour along mouth poses ``world2mouth`` (n, 4, 4) at times ``t`` (n,) s from a bottle
    holding ``liquid_mass`` kg, integrating in steps of at most ``substep`` s; see the module
    docstring."""
    t = np.asarray(t, dtype=float)
    poses = np.asarray(world2mouth, dtype=float)
    if poses.shape != (len(t), 4, 4):
        raise ValueError(f'world2mouth: expected shape ({len(t)}, 4, 4), got {poses.shape}')
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ValueError('t: needs at least two strictly increasing times')
    if not np.all(np.isfinite(poses)):
        raise ValueError('world2mouth: contains NaN or infinite values')
    if liquid_mass < 0 or liquid_mass > model.capacity * model.liquid.density * 1.0001:
        raise ValueError(f'liquid_mass {liquid_mass:.3f} kg does not fit the bottle '
                         f'(capacity {model.capacity * model.liquid.density:.3f} kg)')
    state = PourState(model, glass, liquid_mass, glass_mass)
    n = len(t)
    out = {k: np.zeros(n) for k in ('bottle', 'glass', 'spilled', 'rate')}
    glug = np.zeros(n, dtype=bool)
    out['bottle'][0], out['glass'][0] = state.bottle, state.in_glass
    for i in range(1, n):
        rate, glug[i] = state.step(poses[i - 1], t[i] - t[i - 1], substep)
        out['rate'][i] = rate
        out['bottle'][i], out['glass'][i], out['spilled'][i] = (state.bottle, state.in_glass,
                                                                state.spilled)
    tilt = pose_tilt(poses)
    return PourResult(t, out['bottle'], out['glass'], out['spilled'], out['rate'], tilt, glug)
