"""TOPP-RA's two passes for joint velocity and acceleration limits, compiled with numba.

``toppra`` (the maintained TOPP-RA) times the pour, and :mod:`.timing` keeps it as the
reference: :func:`paced_profile` computes the same profile for the one kind of problem the
pour poses, and a test compares the two on the lab's motions. Why by hand: toppra's passes
are Python loops that call its (compiled) LP solver once per stage and pass, some 900 calls of
Python overhead per run on a 450-point grid; a pour plan runs it three times per timed
candidate (the jerk ladder) for up to three candidates, which was most of a plan's time.

The problem (Pham & Pham 2018, with the interpolation discretisation toppra uses): on the
grid s_0..s_N, with u_i = s'' and x_i = s'^2 on stage i and x_{i+1} = x_i + 2 delta_i u_i,

- joint accelerations |q'(s_i) u + q''(s_i) x| <= a at s_i, and the same at s_{i+1} written in
  stage i's variables, |(q'(s_{i+1}) + 2 delta_i q''(s_{i+1})) u + q''(s_{i+1}) x| <= a;
- joint velocities |q'(s_i)| s' <= v_i: x <= min_j (v_ij / |q'_ij|)^2.

Every constraint bounds u by a line in x, from above or below, so the LPs of a stage need no
solver: for a fixed x, u lies between the lowest upper line and the highest lower line; the
x for which some u exists is where every lower line stays under every upper line, an interval
whose ends come from the pairs of lines (a dozen of each, so 169 pairs per stage).

- :func:`controllable_sets`: toppra's backward pass, K_i = the x_i from which the end (at
  rest) can still be reached;
- :func:`paced_forward`: the forward pass of :class:`~.timing._PacedTOPPRA`: at each stage the
  largest u that keeps x_{i+1} controllable and under the human clock's cap
  (1 + min(catch_up, gain * lag))^2, and where that cap is out of reach the smallest (the
  hardest braking), with toppra's guards against rounding (x_{i+1} lowered by 1e-8 or 0.01 %,
  and an x_i that allows no step lowered by 0.1 %, at most ten times).

Arrays: ``P``, ``Q`` (N + 1, R) the coefficients of u and x of the R acceleration rows per
stage, ``limit`` (R,) their bounds, ``x_max`` (N + 1,) the velocity bounds on x, ``deltas``
(N,) the grid steps (s of human time), ``grid`` (N + 1,).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry.transforms import Array

__all__ = ['stage_rows', 'controllable_sets', 'paced_forward']

TINY = 1e-8             # toppra's guards against rounding (toppra.constants)
SMALL = 1e-5
MAX_TRIES = 10
NO_MOTION = 1e-12       # a row whose u coefficient is below this bounds x alone
FEASIBLE = 1e-10        # how far (relative) a lower bound of u may exceed an upper one


def stage_rows(d1: Array, d2: Array, grid: Array, acceleration: Array,
               velocity: Array) -> tuple[Array, Array, Array, Array]:
    """The stage constraints of the problem (module docstring).

    Parameters
    ----------
    d1, d2 : (N + 1, 6) q'(s) and q''(s) at the grid points
    grid : (N + 1,) s
    acceleration : (6,) rad/s^2 joint limits
    velocity : (N + 1, 6) rad/s joint velocity bounds at each grid point

    Returns
    -------
    P, Q : (N + 1, 12) the u and x coefficients of the acceleration rows
    limit : (12,) their bounds
    x_max : (N + 1,) the velocity bound on x = s'^2 (1e16 where no joint moves, toppra's)
    """
    deltas = np.diff(grid)[:, None]
    P = np.concatenate([d1, np.vstack([d1[1:] + 2.0 * deltas * d2[1:], d1[-1:]])], axis=1)
    Q = np.concatenate([d2, np.vstack([d2[1:], d2[-1:]])], axis=1)
    moving = np.abs(d1) > 1e-12
    speed = np.where(moving, velocity / np.where(moving, np.abs(d1), 1.0), 1e8)
    x_max = np.minimum(speed.min(axis=1), 1e8) ** 2
    return P, Q, np.concatenate([acceleration, acceleration]), x_max


@njit(cache=True)
def _lines(P, Q, limit, i, delta, k_low, k_high, up_c, up_d, low_c, low_d):
    """The lines u <= c + d x (``up_*``) and u >= c + d x (``low_*``) of stage ``i`` with
    the next x in [k_low, k_high]; returns their counts and the bound on x of rows without
    u. The next x's upper bound is the last upper line (:func:`paced_forward` lifts its cap
    there)."""
    n_up, n_low, x_cap = 0, 0, math.inf
    for r in range(P.shape[1]):
        p, q, a = P[i, r], Q[i, r], limit[r]
        if abs(p) > NO_MOTION:
            d = -q / p
            up_c[n_up], up_d[n_up] = abs(a / p), d                 # |p u + q x| <= a
            low_c[n_low], low_d[n_low] = -abs(a / p), d
            n_up += 1
            n_low += 1
        elif abs(q) > 0.0:
            x_cap = min(x_cap, a / abs(q))
    inverse = 1.0 / (2.0 * delta)
    up_c[n_up], up_d[n_up] = k_high * inverse, -inverse           # x + 2 delta u <= k_high
    low_c[n_low], low_d[n_low] = k_low * inverse, -inverse        # x + 2 delta u >= k_low
    return n_up + 1, n_low + 1, x_cap


@njit(cache=True)
def _x_interval(n_up, n_low, up_c, up_d, low_c, low_d, low, high):
    """The x in [low, high] for which every lower line stays under every upper line."""
    for m in range(n_up):
        for k in range(n_low):
            slope = low_d[k] - up_d[m]
            room = up_c[m] - low_c[k]
            if slope > 0.0:
                high = min(high, room / slope)
            elif slope < 0.0:
                low = max(low, room / slope)
            elif room < 0.0:
                return math.nan, math.nan
    if low > high:
        if low - high > FEASIBLE * max(1.0, abs(high)):
            return math.nan, math.nan
        low = high
    return low, high


@njit(cache=True)
def _u_interval(n_up, n_low, up_c, up_d, low_c, low_d, x):
    high, low = math.inf, -math.inf
    for m in range(n_up):
        high = min(high, up_c[m] + up_d[m] * x)
    for k in range(n_low):
        low = max(low, low_c[k] + low_d[k] * x)
    return low, high


@njit(cache=True)
def controllable_sets(P, Q, limit, x_max, deltas, x_end):
    """K (N + 1, 2): the x_i from which x_N = ``x_end`` is reachable; NaN from the first
    stage where none is (the path is not controllable within the limits)."""
    n = len(deltas)
    K = np.full((n + 1, 2), math.nan)
    K[n, 0], K[n, 1] = x_end, x_end
    rows = P.shape[1] + 1
    up_c, up_d, low_c, low_d = (np.empty(rows), np.empty(rows), np.empty(rows),
                                np.empty(rows))
    for i in range(n - 1, -1, -1):
        n_up, n_low, x_cap = _lines(P, Q, limit, i, deltas[i], K[i + 1, 0], K[i + 1, 1],
                                    up_c, up_d, low_c, low_d)
        low, high = _x_interval(n_up, n_low, up_c, up_d, low_c, low_d, 0.0,
                                min(x_max[i], x_cap))
        if math.isnan(low):
            return K
        K[i, 0], K[i, 1] = max(low, 0.0), high
    return K


@njit(cache=True)
def paced_forward(P, Q, limit, deltas, grid, K, catch_up, gain):
    """x (N + 1,) of the paced greedy forward pass from rest (module docstring); NaN from
    the stage where no step was found."""
    n = len(deltas)
    xs = np.zeros(n + 1)
    clock = np.zeros(n + 1)                   # robot time at each grid point
    rows = P.shape[1] + 1
    up_c, up_d, low_c, low_d = (np.empty(rows), np.empty(rows), np.empty(rows),
                                np.empty(rows))
    if K[0, 0] > SMALL:                       # rest at the start is not controllable
        xs[:] = math.nan
        return xs
    tries, i = 0, 0
    while i < n:
        x = xs[i]
        if i > 0:                # from the x taken now (a retry lowers it)
            mean = 0.5 * (math.sqrt(xs[i - 1]) + math.sqrt(max(x, 0.0)))
            clock[i] = clock[i - 1] + deltas[i - 1] / max(mean, 1e-9)
        lag = clock[i] - grid[i]
        cap = (1.0 + min(catch_up, max(gain * lag, 0.0))) ** 2
        k_low, k_high = K[i + 1, 0], K[i + 1, 1]
        n_up, n_low, _ = _lines(P, Q, limit, i, deltas[i], k_low,
                                min(k_high, max(cap, k_low)), up_c, up_d, low_c, low_d)
        low, high = _u_interval(n_up, n_low, up_c, up_d, low_c, low_d, x)
        if low - high <= FEASIBLE * max(1.0, abs(high)):
            u = high                                   # the fastest under the cap
        else:                                          # the cap out of reach: brake hardest
            up_c[n_up - 1] = k_high * (1.0 / (2.0 * deltas[i]))   # the next x uncapped
            low, high = _u_interval(n_up, n_low, up_c, up_d, low_c, low_d, x)
            if low - high <= FEASIBLE * max(1.0, abs(high)):
                u = low
            elif tries < MAX_TRIES:
                xs[i] = max(x - TINY, 0.999 * x)
                tries += 1
                continue
            else:
                xs[i + 1:] = math.nan
                return xs
        tries = 0
        x_next = x + 2.0 * deltas[i] * u
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(k_high, max(k_low, x_next))
        i += 1
    return xs


# -- the duration bound's passes (timing.max_path_speed, timing.duration_bound) ---------------

@njit(cache=True)
def max_speed_squared(d1, d2, velocity, acceleration):
    """x (n,): the largest s'^2 at each sample that some s'' makes admissible (TOPP's maximum
    velocity curve, :func:`~.timing.max_path_speed`), at most 1e6; d1, d2 (n, 6)."""
    n, dof = d1.shape
    x = np.empty(n)
    alpha = np.empty(dof)
    beta = np.empty(dof)
    for i in range(n):
        best = 1e6
        for j in range(dof):
            speed = abs(d1[i, j])
            if speed > 1e-9:
                best = min(best, (velocity[j] / speed) ** 2)
                alpha[j], beta[j] = acceleration[j] / speed, -d2[i, j] / d1[i, j]
            else:
                if abs(d2[i, j]) > 0.0:
                    best = min(best, acceleration[j] / abs(d2[i, j]))
                alpha[j], beta[j] = math.inf, 0.0
        # the s'' intervals of joints j and k stop meeting where their lines cross
        for j in range(dof):
            for k in range(dof):
                spread = beta[j] - beta[k]
                if spread > 0.0:
                    best = min(best, (alpha[j] + alpha[k]) / spread)
        x[i] = best
    return x


@njit(cache=True)
def _best_start(alpha, gamma, step):
    """The s'^2 = y >= 0 that maximises y + 2 step min_j(alpha_j + gamma_j y) (one row of
    :func:`~.timing._best_starts`; inf where it grows without end)."""
    dof = len(alpha)
    slope, finite = math.inf, False
    for j in range(dof):
        if math.isfinite(alpha[j]):
            finite = True
            slope = min(slope, gamma[j])
    if not finite or 1.0 + 2.0 * step * slope > 0.0:
        return math.inf
    best_y, best_value = 0.0, -math.inf
    for p in range(-1, dof):
        for q in range(dof):
            if p < 0:                            # y = 0 first, then the crossings
                if q > 0:
                    break
                y = 0.0
            else:
                if not (math.isfinite(alpha[p]) and math.isfinite(alpha[q])
                        and gamma[p] != gamma[q]):
                    continue                     # no crossing (numpy's 0 there: y = 0 again)
                y = (alpha[q] - alpha[p]) / (gamma[p] - gamma[q])
                if not (math.isfinite(y) and y > 0.0):
                    y = 0.0
            value = math.inf
            for j in range(dof):
                if math.isfinite(alpha[j]):
                    value = min(value, alpha[j] + gamma[j] * y)
            value = y + 2.0 * step * value
            if value > best_value:
                best_y, best_value = y, value
    return best_y


@njit(cache=True)
def integration_pass(alpha, gamma, ceiling, step):
    """s'^2 (n,) of one integration pass from rest along the arrays (n, 6), (n,)
    (:func:`~.timing._pass`)."""
    n, dof = alpha.shape
    x = np.zeros(n)
    for i in range(n - 1):
        y = min(x[i], _best_start(alpha[i], gamma[i], step))
        reach = math.inf
        for j in range(dof):
            reach = min(reach, alpha[i, j] + gamma[i, j] * y)
        x[i + 1] = min(ceiling[i + 1], max(y + 2.0 * step * reach, 0.0))
    return x
