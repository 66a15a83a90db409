"""Joint-space transport planning (thesis 6.4.8): the approach to the pour and the return.

A straight line in joint space when every state on it satisfies the transport constraints,
else RRT-Connect (Kuffner and LaValle 2000) with the constraint checked on every edge, followed
by random shortcutting. The constraint is a callable on joint paths (the pourer's: bottle
upright, tool above the table and below a height, no collision, on every state); the random
generator is the caller's, seeded per plan, so a request always gives the same path.

Hand-written, and kept so: the field's library, OMPL, has Python wheels on PyPI (``ompl``),
but this search is a few hundred edges in six dimensions under one callable constraint, the
plans must stay identical while the planner is restructured, and OMPL's RRTConnect would need
its own state-validity and seeding plumbing; replacing it is a separate, measured change.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..geometry.transforms import Array
from .safety import Deadline

__all__ = ['Check', 'edge', 'straight_path', 'rrt_connect', 'shortcut']

Check = Callable[[Array], bool]        # joint path (m, 6) rad -> all its states are fine


def edge(a: Array, b: Array, resolution: float = 0.02) -> Array:
    """States (n, 6) from a to b, at most ``resolution`` rad apart on every joint."""
    n = max(2, int(np.ceil(np.abs(b - a).max() / resolution)) + 1)
    s = np.linspace(0, 1, n)[:, None]
    return a + s * (b - a)


def straight_path(a: Array, b: Array, ok: Check) -> list | None:
    """[a, b] if every state of the joint line between them is ok, else None."""
    return [a, b] if ok(edge(a, b)) else None


def rrt_connect(a: Array, b: Array, ok: Check, lower: Array, upper: Array,
                rng: np.random.Generator, deadline: Deadline, iterations: int = 600,
                step: float = 0.3) -> list | None:
    """Vertices [a, ..., b] of a path whose edges are all ok, shortcut; None if none was found
    in ``iterations``. Samples uniformly within [lower, upper] (6,) rad; ``step`` rad is the
    largest extension (max-norm)."""
    trees: list[tuple[list, list]] = [([a], [-1]), ([b], [-1])]

    def extend(tree, target):
        nodes, parents = tree
        near = int(np.argmin(np.abs(np.asarray(nodes) - target).max(axis=1)))
        delta = target - nodes[near]
        dist = np.abs(delta).max()
        new = target if dist <= step else nodes[near] + delta * (step / dist)
        if not ok(edge(nodes[near], new)):
            return None
        nodes.append(new)
        parents.append(near)
        return len(nodes) - 1

    def branch(tree, index):
        nodes, parents = tree
        out = []
        while index != -1:
            out.append(nodes[index])
            index = parents[index]
        return out

    for k in range(iterations):
        deadline.check('searching a transport path (RRT-Connect)')
        sample = rng.uniform(lower, upper)
        grow, other = trees[k % 2], trees[(k + 1) % 2]
        new = extend(grow, sample)
        if new is None:
            continue
        target = grow[0][new]
        while True:                                   # connect the other tree greedily
            reached = extend(other, target)
            if reached is None:
                break
            if np.abs(other[0][reached] - target).max() < 1e-9:
                first = branch(grow, new)[::-1]
                second = branch(other, reached)
                path = first + second[1:]
                if k % 2 == 1:
                    path = path[::-1]
                return shortcut(path, ok, rng)
    return None


def shortcut(path: list, ok: Check, rng: np.random.Generator, tries: int = 60) -> list:
    """``path`` with random pairs of vertices joined directly where that edge is ok."""
    path = list(path)
    for _ in range(tries):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i < 2:
            continue
        if ok(edge(path[i], path[j])):
            path = path[:i + 1] + path[j:]
    return path
