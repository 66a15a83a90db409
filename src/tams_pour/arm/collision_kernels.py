"""The compiled whole-path collision scan of :class:`~tams_pour.arm.collision.CollisionModel`
(numba): per state, only the distances that the capsules' motion since the last full check
can have made small are computed again (:func:`scan_paths`; :func:`scan_parallel` spreads
the paths over the cores). The model's numpy ``clearance`` is the reference the tests check
it against."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..geometry.transforms import Array, Index
from .kinematics import frames_at

__all__ = ['Compiled', 'scan_paths', 'scan_parallel', 'TABLE', 'SOLID', 'HOLLOW', 'PAIR']


#: item kinds of the compiled scan: a capsule against the table, a solid upright cylinder,
#: a hollow one (a glass), or another capsule
TABLE, SOLID, HOLLOW, PAIR = 0, 1, 2, 3


@dataclass(frozen=True)
class Compiled:
    """The collision model as arrays for :func:`scan_paths` (built by
    :meth:`CollisionModel._compiled`); frames are in the table frame."""

    root: Array           # (4, 4) table2base
    parent: Index         # (f,) frame slot each FK step starts from (slot 0: the root)
    origin: Array         # (f, 4, 4) the step's fixed transform
    axis: Array           # (f, 3) its rotation axis (unit)
    joint: Index          # (f,) arm joint index of its rotation, -1: none (fixed)
    link: Index           # (c,) frame slot of each capsule
    ends: Array           # (c, 2, 3) capsule ends in their link frame
    radius: Array         # (c,)
    kind: Index           # (items,) TABLE .. PAIR
    first: Index          # (items,) capsule
    second: Index         # (items,) the other capsule (PAIR) or the cylinder
    threshold: Array      # (items,) m: the item collides below this surface distance
    cylinders: Array      # (y, 7) x, y, radius, bottom, top, inner radius, floor


@njit(cache=True, inline='always')
def _segment_distance(ax: float, ay: float, az: float, bx: float, by: float, bz: float,
                      cx: float, cy: float, cz: float, dx: float, dy: float, dz: float
                      ) -> float:
    """Shortest distance between the segments a-b and c-d (Ericson 5.1.9), the same
    clamping as :func:`segment_distance`; scalars, so that no array view is made per pair."""
    d1x, d1y, d1z = bx - ax, by - ay, bz - az
    d2x, d2y, d2z = dx - cx, dy - cy, dz - cz
    rx, ry, rz = ax - cx, ay - cy, az - cz
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    eps = 1e-12
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
    t = (b * s + f) / e if e > eps else 0.0
    if t < 0:
        s = min(max(-c / a, 0.0), 1.0) if a > eps else 0.0
    elif t > 1:
        s = min(max((b - c) / a, 0.0), 1.0) if a > eps else 0.0
    t = min(max(t, 0.0), 1.0)
    ux = (ax + d1x * s) - (cx + d2x * t)
    uy = (ay + d1y * s) - (cy + d2y * t)
    uz = (az + d1z * s) - (cz + d2z * t)
    return np.sqrt(ux * ux + uy * uy + uz * uz)


@njit(cache=True, inline='always')
def _hollow(ax: float, ay: float, az: float, bx: float, by: float, bz: float, x: float,
            y: float, outer: float, bottom: float, top: float, inner: float, floor: float
            ) -> float:
    """:func:`_hollow_distance` of one segment a-b to a glass (its axis at x, y; radii,
    heights: :class:`VerticalCylinder`)."""
    best = np.inf
    for k in range(9):
        s = k / 8.0
        px = ax + (bx - ax) * s
        py = ay + (by - ay) * s
        z = az + (bz - az) * s
        radial = np.hypot(px - x, py - y)
        wall = np.hypot(max(inner - radial, 0.0, radial - outer), max(bottom - z, 0.0, z - top))
        solid = np.hypot(max(radial - outer, 0.0), max(bottom - z, 0.0, z - floor))
        best = min(best, wall, solid)
    return best


@njit(cache=True)
def _slack(kind: Index, first: Index, second: Index, threshold: Array, radius: Array,
           cylinders: Array, item: int, A: Array, B: Array) -> float:
    """Surface distance minus threshold of one item at capsule ends A, B (c, 3): < 0
    collides."""
    i = first[item]
    ax, ay, az, bx, by, bz = A[i, 0], A[i, 1], A[i, 2], B[i, 0], B[i, 1], B[i, 2]
    if kind[item] == TABLE:
        d = min(az, bz) - radius[i]
    elif kind[item] == PAIR:
        j = second[item]
        d = (_segment_distance(ax, ay, az, bx, by, bz, A[j, 0], A[j, 1], A[j, 2], B[j, 0],
                               B[j, 1], B[j, 2]) - radius[i] - radius[j])
    else:
        y = second[item]
        x0, y0, outer, bottom, top = (cylinders[y, 0], cylinders[y, 1], cylinders[y, 2],
                                      cylinders[y, 3], cylinders[y, 4])
        if kind[item] == HOLLOW:
            d = _hollow(ax, ay, az, bx, by, bz, x0, y0, outer, bottom, top, cylinders[y, 5],
                        cylinders[y, 6]) - radius[i]
        else:
            d = (_segment_distance(ax, ay, az, bx, by, bz, x0, y0, bottom, x0, y0, top)
                 - radius[i] - outer)
    return d - threshold[item]


@njit(cache=True)
def _capsule_ends(q: Array, root: Array, parent: Index, origin: Array, axis: Array,
                  joint: Index, link: Index, ends: Array, frames: Array, A: Array,
                  B: Array) -> None:
    """Capsule ends A, B (c, 3) in the table frame at joint state q (6,); ``frames``
    (f + 1, 3, 4) is scratch space for :func:`~tams_pour.arm.kinematics.frames_at`."""
    frames_at(q, root, parent, origin, axis, joint, frames)
    for i in range(link.shape[0]):
        k = link[i]
        for r in range(3):
            A[i, r] = (frames[k, r, 0] * ends[i, 0, 0] + frames[k, r, 1] * ends[i, 0, 1]
                       + frames[k, r, 2] * ends[i, 0, 2] + frames[k, r, 3])
            B[i, r] = (frames[k, r, 0] * ends[i, 1, 0] + frames[k, r, 1] * ends[i, 1, 1]
                       + frames[k, r, 2] * ends[i, 1, 2] + frames[k, r, 3])


@njit(cache=True)
def scan_paths(q: Array, offsets: Index, root: Array, parent: Index, origin: Array,
                axis: Array, joint: Index, link: Index, ends: Array, radius: Array,
                kind: Index, first: Index, second: Index, threshold: Array,
                cylinders: Array, reanchor: int, out: Index, begin: int, end: int) -> None:
    """The first colliding state of paths ``begin`` to ``end`` - 1 (path p: states
    ``offsets[p]`` to ``offsets[p + 1]`` - 1 of q (m, 6)) into ``out``, -1 where none; see
    :meth:`CollisionModel.first_collisions`."""
    c, items = link.shape[0], kind.shape[0]
    frames = np.empty((parent.shape[0] + 1, 3, 4))
    A, B = np.empty((c, 3)), np.empty((c, 3))
    anchor_a, anchor_b = np.empty((c, 3)), np.empty((c, 3))
    anchor_slack = np.empty(items)
    move = np.empty(c)
    for p in range(begin, end):
        out[p] = -1
        anchored = False
        for s in range(offsets[p], offsets[p + 1]):
            _capsule_ends(q[s], root, parent, origin, axis, joint, link, ends, frames, A, B)
            uncertain = 0
            hit = False
            if anchored:
                for i in range(c):
                    da = db = 0.0
                    for m in range(3):
                        da += (A[i, m] - anchor_a[i, m]) ** 2
                        db += (B[i, m] - anchor_b[i, m]) ** 2
                    move[i] = np.sqrt(max(da, db))
                for item in range(items):
                    bound = move[first[item]] + (move[second[item]] if kind[item] == PAIR
                                                 else 0.0)
                    if anchor_slack[item] - bound > 0:
                        continue                 # certified free: no point moved that far
                    uncertain += 1
                    if _slack(kind, first, second, threshold, radius, cylinders, item, A,
                              B) < 0:
                        hit = True
                        break
            if not hit and (not anchored or uncertain > reanchor):
                # a new anchor: every distance at this state
                for item in range(items):
                    anchor_slack[item] = _slack(kind, first, second, threshold, radius,
                                                cylinders, item, A, B)
                    if anchor_slack[item] < 0:
                        hit = True
                        break
                anchor_a[:] = A
                anchor_b[:] = B
                anchored = True
            if hit:
                out[p] = s - offsets[p]
                break


@njit(cache=True, parallel=True)
def scan_parallel(q: Array, offsets: Index, root: Array, parent: Index, origin: Array,
                   axis: Array, joint: Index, link: Index, ends: Array, radius: Array,
                   kind: Index, first: Index, second: Index, threshold: Array,
                   cylinders: Array, reanchor: int, out: Index, chunks: int) -> None:
    """:func:`scan_paths` of all paths, in ``chunks`` ranges on the cores (each path is
    scanned on its own: the result is the same as in one range)."""
    n = offsets.shape[0] - 1
    for k in prange(chunks):
        scan_paths(q, offsets, root, parent, origin, axis, joint, link, ends, radius, kind,
                    first, second, threshold, cylinders, reanchor, out, k * n // chunks,
                    (k + 1) * n // chunks)
