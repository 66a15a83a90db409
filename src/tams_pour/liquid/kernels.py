"""The liquid model's inner loop, compiled with numba (the equations: :mod:`.liquid`).

The adaptive pour's controller integrates the model along the way upright of every cut it
weighs, once or twice per 20 ms cycle (:meth:`~tams_pour.control.controller.Controller
.predict`): some forty steps of the outflow, the glass share of the stream and its two jet
variants. In Python that took most of the cycle's 8 ms. No library integrates this model, so
the steps are written here as scalar numba functions, and :class:`~.liquid.BottleModel` and
:class:`~.liquid.PourState` call them (one implementation for the simulated lab, the plant
and the controller). The arithmetic follows the Python it replaced operation by operation, so
the numbers agree to rounding (about 1e-15 relative).

Arrays: ``table`` V(theta, h) (n_theta, n_h) m^3 on the uniform grids theta = 0..pi and
``h_grid`` (n_h,) m; ``coefficients`` (:data:`N_COEFFICIENTS`,), see :func:`coefficients`;
``glass`` (:data:`N_GLASS`,), see :func:`glass_record`; poses (4, 4) world <- mouth.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ['coefficients', 'glass_record', 'volume_below', 'surface_height', 'hold_volume',
           'outflow', 'jet_origin', 'landing', 'glass_share', 'pour_steps', 'GRAVITY',
           'N_COEFFICIENTS', 'N_GLASS', 'STATE_FIXED']

GRAVITY = 9.81
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(24)

# coefficients: the bottle's opening and the liquid's model coefficients
_RADIUS, _LIP_OFFSET, _SPOUT, _DENSITY, _DISCHARGE, _VISCOSITY, _GLUG, _INCLINATION, _AIR_GAP = \
    range(9)
N_COEFFICIENTS = 9
# glass: glass <- world (3 x 4, row-major), then the inner radius, rim height and capacity
_G2W, _GLASS_RADIUS, _RIM, _CAPACITY = 0, 12, 13, 14
N_GLASS = 15
#: the state vector of :func:`pour_steps`: bottle, in_glass, spilled (kg), the last flow
#: (Q m^3/s, wetted m^2, air-limited 0/1), then what each jet variant spilled (kg)
STATE_FIXED = 6


def coefficients(mouth_radius: float, lip_offset: float, spout: bool, liquid) -> np.ndarray:
    """The :data:`N_COEFFICIENTS` numbers of a bottle's opening and ``liquid``
    (:class:`~.liquid.LiquidParameters`)."""
    return np.array([mouth_radius, lip_offset, float(spout), liquid.density,
                     liquid.discharge_coefficient, liquid.viscosity_factor,
                     liquid.glug_coefficient, liquid.inclination_gain,
                     liquid.air_gap_coefficient])


def glass_record(glass2world: np.ndarray, inner_radius: float, height: float,
                 capacity: float) -> np.ndarray:
    """The :data:`N_GLASS` numbers of a glass (``glass2world`` (4, 4): glass <- world)."""
    return np.concatenate([np.asarray(glass2world, dtype=float)[:3].ravel(),
                           [inner_radius, height, capacity]])


@njit(cache=True)
def _theta_index(n_theta, theta):
    """Row below ``theta`` (rad, clipped to [0, pi]) and the fraction towards the next."""
    theta = min(max(theta, 0.0), math.pi)
    pos = theta / math.pi * (n_theta - 1)
    i = min(int(pos), n_theta - 2)
    return i, pos - i


@njit(cache=True)
def volume_below(table, h_grid, theta, h):
    """Liquid volume (m^3) below a horizontal plane ``h`` m above the lip centre at tilt
    ``theta`` (bilinear on the table)."""
    i, f = _theta_index(table.shape[0], theta)
    pos = (h - h_grid[0]) / (h_grid[1] - h_grid[0])
    n = h_grid.shape[0]
    if pos <= 0:
        j, g = 0, 0.0
    elif pos >= n - 1:
        j, g = n - 2, 1.0
    else:
        j = int(pos)
        g = pos - j
    below = (1 - f) * table[i, j] + f * table[i + 1, j]
    above = (1 - f) * table[i, j + 1] + f * table[i + 1, j + 1]
    return below + g * (above - below)


@njit(cache=True)
def surface_height(table, h_grid, theta, volume):
    """Height (m) of the free surface above the lip centre holding ``volume`` m^3: the tilt's
    row, interpolated between the table's rows, inverted as ``np.interp`` does (a binary
    search for the last grid point at or below the volume; the row is non-decreasing)."""
    i, f = _theta_index(table.shape[0], theta)
    n = h_grid.shape[0]
    first = (1 - f) * table[i, 0] + f * table[i + 1, 0]
    last = (1 - f) * table[i, n - 1] + f * table[i + 1, n - 1]
    if volume < first:
        return h_grid[0]
    if volume >= last:
        return h_grid[n - 1]
    lo, hi = 0, n - 1                       # row[lo] <= volume < row[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if (1 - f) * table[i, mid] + f * table[i + 1, mid] <= volume:
            lo = mid
        else:
            hi = mid
    x0 = (1 - f) * table[i, lo] + f * table[i + 1, lo]
    if x0 == volume:
        return h_grid[lo]
    x1 = (1 - f) * table[i, hi] + f * table[i + 1, hi]
    slope = (h_grid[hi] - h_grid[lo]) / (x1 - x0)
    return slope * (volume - x0) + h_grid[lo]


@njit(cache=True)
def hold_volume(table, h_grid, c, theta):
    """Largest volume (m^3) the bottle holds at tilt ``theta`` without pouring."""
    return volume_below(table, h_grid, theta, -c[_RADIUS] * math.sin(theta))


@njit(cache=True)
def outflow(table, h_grid, c, theta, volume):
    """(Q m^3/s, wetted area m^2, air-limited) at tilt ``theta`` holding ``volume`` m^3."""
    r = c[_RADIUS]
    h_s = surface_height(table, h_grid, theta, volume)
    s = math.sin(theta)
    if h_s <= -r * s or volume <= 0:
        return 0.0, 0.0, False
    low = -r if s < 1e-9 else max(-r, -h_s / s)
    high = r
    lip, wetted = 0.0, 0.0
    for k in range(_GAUSS_X.shape[0]):
        x = (high - low) / 2 * _GAUSS_X[k] + (high + low) / 2
        w = (high - low) / 2 * _GAUSS_W[k]
        chord = 2 * math.sqrt(max(r * r - x * x, 0.0))
        lip += w * chord * math.sqrt(max(h_s + x * s, 0.0))
        wetted += w * chord
    kappa = s if theta <= math.pi / 2 else 1.0
    q_lip = (c[_DISCHARGE] * c[_VISCOSITY] * math.sqrt(2 * GRAVITY) * kappa * lip)
    if c[_SPOUT] > 0:
        return q_lip, wetted, False
    area = math.pi * r * r
    dry = max(area - wetted, 0.0)
    opening = c[_GLUG] * area * (1 + c[_INCLINATION] * s * s)
    q_air = math.sqrt(GRAVITY * (2 * r)) * (opening + c[_AIR_GAP] * dry)
    if q_air < q_lip:
        return q_air, wetted, True
    return q_lip, wetted, False


@njit(cache=True)
def jet_origin(c, glass, pose):
    """Where the stream starts (3,) and its direction (3,), in the glass frame, with the mouth
    at ``pose``: the centroid of the wetted part, about halfway between lip and centre."""
    ax, ay, az = pose[0, 2], pose[1, 2], pose[2, 2]
    # the lateral direction: straight down less its part along the axis
    lx, ly, lz = az * ax, az * ay, -1.0 + az * az
    norm = math.sqrt(lx * lx + ly * ly + lz * lz)
    if norm > 1e-9:
        lx, ly, lz = lx / norm, ly / norm, lz / norm
    else:
        lx, ly, lz = pose[0, 0], pose[1, 0], pose[2, 0]
    r, offset = c[_RADIUS], c[_LIP_OFFSET]
    half = r * 0.5
    sx = pose[0, 3] + ax * offset + lx * r - lx * half
    sy = pose[1, 3] + ay * offset + ly * r - ly * half
    sz = pose[2, 3] + az * offset + lz * r - lz * half
    start = np.empty(3)
    direction = np.empty(3)
    for row in range(3):
        m = glass[_G2W + 4 * row:_G2W + 4 * row + 4]
        start[row] = m[0] * sx + m[1] * sy + m[2] * sz + m[3]
        direction[row] = m[0] * ax + m[1] * ay + m[2] * az
    return start, direction


@njit(cache=True)
def landing(c, glass, start, direction, q, wetted, air_limited, speed_factor):
    """Where the stream meets the rim plane, (x, y) in the glass frame (m), its radius (m),
    and whether it leaves the lip below the rim (then (x, y) is where it starts)."""
    speed = speed_factor * q / max(c[_DISCHARGE] * wetted, 1e-9)
    vx, vy, vz = direction[0] * speed, direction[1] * speed, direction[2] * speed
    rim = glass[_RIM]
    if start[2] <= rim:
        return start[0], start[1], 0.0, True
    fall = 2 * GRAVITY * (start[2] - rim)
    t = (vz + math.sqrt(vz * vz + fall)) / GRAVITY
    speed_rim = math.sqrt(vx * vx + vy * vy + vz * vz + fall)
    width = math.sqrt(q / max(speed_rim, 1e-6) / math.pi) * (2.0 if air_limited else 1.0)
    return start[0] + vx * t, start[1] + vy * t, width, False


@njit(cache=True)
def glass_share(c, glass, start, direction, q, wetted, air_limited, speed_factor):
    """The share of the stream's cross-section that lands inside the rim circle."""
    x, y, width, below_rim = landing(c, glass, start, direction, q, wetted, air_limited,
                                     speed_factor)
    d = math.hypot(x, y)
    radius = glass[_GLASS_RADIUS]
    if below_rim:
        return 1.0 if d < radius else 0.0
    return min(max((radius - d + width) / (2 * width), 0.0), 1.0)


@njit(cache=True)
def pour_steps(table, h_grid, c, glass, jet_speeds, poses, durations, substeps, state,
               upright_from):
    """Steps of the pour, one per pose: ``durations[k]`` s holding the mouth at ``poses[k]``
    (n, 4, 4), integrated in steps of at most ``substeps[k]`` s. ``state``
    (:data:`STATE_FIXED` + len(jet_speeds),) is updated in place. From step ``upright_from``
    on, the steps end at the first without flow whose tilt holds what is left (the bottle is
    upright enough). Returns the outflow (kg/s) and glugging of each step (n,) and the number
    of steps taken."""
    n = poses.shape[0]
    rates = np.zeros(n)
    glugging = np.zeros(n, dtype=np.bool_)
    rho = c[_DENSITY]
    capacity = glass[_CAPACITY] * rho
    start = np.zeros(3)
    direction = np.zeros(3)
    for k in range(n):
        pose = poses[k]
        dt = durations[k]
        theta = math.acos(min(max(pose[2, 2], -1.0), 1.0))
        count = max(1, int(math.ceil(dt / substeps[k])))
        h = dt / count
        total, glug = 0.0, False
        state[3], state[4], state[5] = 0.0, 0.0, 0.0
        have_origin = False                     # the pose holds over the step
        for _ in range(count):
            volume = state[0] / rho
            q, wetted, air_limited = outflow(table, h_grid, c, theta, volume)
            if q <= 0:
                break
            dv = min(q * h, max(volume - hold_volume(table, h_grid, c, theta), 0.0))
            if dv <= 0:
                break
            dm = min(dv * rho, state[0])
            if not have_origin:
                start, direction = jet_origin(c, glass, pose)
                have_origin = True
            room = max(capacity - state[1], 0.0)
            into = min(dm * glass_share(c, glass, start, direction, q, wetted, air_limited,
                                        1.0), room)
            for i in range(jet_speeds.shape[0]):
                other = glass_share(c, glass, start, direction, q, wetted, air_limited,
                                    jet_speeds[i])
                state[STATE_FIXED + i] += dm - min(dm * other, room)
            state[3], state[4], state[5] = q, wetted, 1.0 if air_limited else 0.0
            state[0] -= dm
            state[1] += into
            state[2] += dm - into
            total += dm
            glug = glug or air_limited
        rates[k] = total / dt
        glugging[k] = glug
        if (k >= upright_from and rates[k] <= 0
                and hold_volume(table, h_grid, c, theta) > state[0] / rho):
            return rates, glugging, k + 1
    return rates, glugging, n
