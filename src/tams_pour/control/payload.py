"""The held payload's acceleration on a motion of the arm, and the force it then puts on the
wrist sensor (thesis table 4.1: the FT sensor as a source of the weight).

A rigid payload of mass m whose centre accelerates by ``a`` (world frame) pulls on the sensor
with m (g - a), g = (0, 0, -9.81) m/s²: at rest its weight, on a motion its weight
less the force that accelerates it. The acceleration of a point fixed to the tool follows from
the joint state (q, q̇, q̈) by the chain rule, a = J q̈ + J̇ q̇; rather than the Jacobian and its
derivative, :func:`centre_acceleration` takes the point along the joint-space parabola
q(s) = q + q̇ s + q̈ s²/2 at s = -h, 0, +h and its central second difference, which is that
same a up to O(h²) (h = 10 ms: within 1e-4 m/s² of h = 1 ms on all six joints swinging at up
to 1.9 rad/s, a hundredth of a gram on the bottle) with the compiled forward kinematics and
no second derivative code of its own.

Liquid moving inside the bottle (its centre shifting, sloshing) and the jet's reaction on the
bottle are left out: the payload is taken as rigid. Units: m, s, kg, N; frames named A2B.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..geometry.transforms import Array
from ..liquid.kernels import GRAVITY

__all__ = ['GRAVITY_VECTOR', 'centre_acceleration', 'payload_force']

#: m/s², gravity in the world frame (z up)
GRAVITY_VECTOR = np.array([0.0, 0.0, -GRAVITY])

#: s, the step of the second difference (module docstring)
STEP = 0.01


def centre_acceleration(centre_of: Callable[[Array], Array], q: Array, qd: Array,
                        qdd: Array, h: float = STEP) -> Array:
    """The acceleration (3,) m/s² in the world frame of the point ``centre_of`` places.

    Parameters
    ----------
    centre_of : callable, q (3, 6) rad -> (3, 3) m
        The point's world positions at joint positions, one row each.
    q, qd, qdd : array, shape (6,)
        The joint state: rad, rad/s, rad/s².
    h : float, s
        The step of the central difference.
    """
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    s = np.array([-h, 0.0, h])[:, None]
    points = centre_of(q + qd * s + 0.5 * qdd * s * s)
    return (points[0] - 2.0 * points[1] + points[2]) / (h * h)


def payload_force(mass: float, acceleration: Array) -> Array:
    """The force (3,) N, world frame, a payload of ``mass`` kg whose centre accelerates by
    ``acceleration`` (3,) m/s² puts on what holds it: m (g - a)."""
    return mass * (GRAVITY_VECTOR - np.asarray(acceleration, dtype=float))
