"""Compile the numba kernels ahead of use: ``python3 -m tams_pour.warm_up``.

The IK, the branch following, the forward kinematics, the collision scan, TOPP-RA's passes
(:mod:`.planning.topp_kernels`) and the liquid model's steps (:mod:`.liquid.kernels`) are
compiled with numba on their first call and cached next to their modules (numba's
``cache=True``; a user-wide cache where the package directory is not writable). Compiling
them all takes about half a minute on two cores, which would otherwise fall into the first
plan (inside its time budget). ``make build`` runs this once;
afterwards a process loads them from the cache in a fraction of a second, until a source file
of theirs changes.

Each kernel is called with the argument types the planner gives it, on the serial and the
parallel path (:data:`~tams_pour.arm.ik.PARALLEL_POSES`,
:data:`~tams_pour.arm.collision.PARALLEL_STATES`): a call with other types would compile
again.
"""
from __future__ import annotations

import time

import numpy as np

from .arm.collision import PARALLEL_STATES
from .arm.ik import PARALLEL_POSES
from .cell.config import Cell, load_cell
from .liquid.model import BottleModel, GlassGeometry, PourState
from .planning.cartesian import follow_branches
from .planning.pourer import Pourer
from .planning.rotation_search import _turned
from .planning.timing import duration_bound, follow_timeline

__all__ = ['warm_up']


def warm_up(cell: Cell | None = None) -> float:
    """Compile (or load from the cache) every kernel of the planner and the liquid model;
    returns the seconds it took."""
    started = time.perf_counter()
    cell = cell or load_cell()
    pourer = Pourer(cell)
    q0 = np.asarray(cell.named_states['pour_default'], dtype=float)
    line = q0 + np.linspace(0.0, 0.3, 64)[:, None] * np.array([1.0, 0.2, -0.2, 0.1, 0.3, 0.5])
    poses = pourer.kin.fk(line, pourer.tool)                     # forward kinematics
    _turned(np.eye(4)[None], poses)                              # the turned motion
    for n in (1, PARALLEL_POSES):                                 # serial and parallel IK
        pourer.kin.ik(np.resize(poses, (n, 4, 4)), pourer.tool, seed=q0)
    follow_branches(pourer.kin, pourer.tool, poses, q0[None], np.arange(len(poses)) * 0.01)
    pourer.collision.colliding(line)
    pourer.collision.first_collisions([line])                    # serial scan
    paths = max(8, -(-PARALLEL_STATES // len(line)))
    pourer.collision.first_collisions([line] * paths)            # parallel scan
    s = np.linspace(0.0, 1.0, len(line))
    follow_timeline(s, line, cell.limits)                        # TOPP-RA's passes
    duration_bound(s, line, cell.limits)                         # the bound's passes
    state = PourState(BottleModel(cell.bottle), GlassGeometry(np.eye(4), 0.03, 0.1), 0.5,
                      jet_speeds=(0.7, 1.3))                     # the liquid model
    state.step(poses[0], 0.01)
    state.steps(poses[:3], np.full(3, 0.01), np.full(3, 0.01), upright_from=1)
    state.stream(poses[0], 1e-5, 1e-4, False)
    state.model.onset_tilt(1e-4)
    return time.perf_counter() - started


def main() -> None:
    print(f'warm_up: the compiled kernels ready in {warm_up():.1f} s')


if __name__ == '__main__':
    main()
