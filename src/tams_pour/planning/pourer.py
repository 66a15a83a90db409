"""The pourer (thesis 6.4): from a human motion to one joint trajectory for the UR5.

Steps, each a function of its own module where it is a component of its own:

1. the pour segment of the motion (6.5 filters: poses tilted more than ``min_tilt`` and within
   ``max_distance`` of the glass, first to last, point skip) smoothed with kernels (6.6);
2. bottle -> gripper (6.4.1): ``glass2tool = glass2mouth (tool2mouth)^-1``; the bottle is
   symmetric, so the grip about its axis is ours to choose: the gripper's approach axis is put
   on the horizontal tilt axis, where the last wrist joint turns the bottle (the thesis kept the
   recorded spin of the tracker);
3. rotation of the motion about the glass axis towards the gripper, then alternately left and
   right by ``angle_step`` until a plan is found or the circle is done (6.4.2);
4. every IK solution of the first pose (6.4.3) -> :func:`~tams_pour.planning.cartesian.
   cartesian_path`, accepted at ``min_plan_completion`` (6.4.4);
5. TOPP-RA along the human timeline, never ahead of it (:mod:`tams_pour.planning.timing`,
   6.4.5-6.4.6);
6. approach (fp) from the current state to exactly the first pour state and return (lp) to the
   start, under the transport constraints of 6.4.8 (bottle upright within ``upright_tolerance``
   of the table vertical, tool above the table and below ``max_height``): a straight line in
   joint space if it satisfies them, else RRT-Connect with shortcutting, checked along the
   path and again on the timed samples; the pour path itself runs without them (6.4.7).

:class:`~tams_pour.planning.plan.Plan` (:mod:`.plan`: the plan and the attempts' records)
reports the duration ratio robot/human and the time-synchronised deviation
of the bottle mouth from the human's (the thesis' fig. 7.16, measured).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..arm.collision import CollisionModel
from ..arm.kinematics import UR5Kinematics
from ..arm.trajectory import check_limits, spline_through
from ..cell.config import ArmLimits, Cell
from ..cell.gripper import grasp_transform
from ..cell.tree import cell_tree
from ..errors import PlanningError
from ..geometry.transforms import Array, Mask, invert_transform, pose_tilt
from ..motion.motion import Motion
from ..motion.smoothing import smooth
from .cartesian import CartesianPath
from .parameters import PourParameters, pour_segment
from .plan import STOP_OUTCOME, Attempt, Fidelity, Outcome, Plan, rank_estimates, travel
from .rotation_search import RotationJudgement, check_path, judge_rotations
from .safety import BudgetExceeded, Deadline
from .timing import (
    PlanningTimeError,
    TimedPath,
    concatenate,
    duration_bound,
    executed_jerk,
    follow_timeline,
)
from .transport import edge, rrt_connect, straight_path
from .transport_timing import move_to

__all__ = ['Pourer', 'PlanningError']

TIMED_CANDIDATES = 3        # complete paths timed in full when choosing the best rotation

#: paths ranked and checked for straight transports in one batch (between deadline checks)
BATCH = 24


class Pourer:
    """Plans pours for the cell (see the module docstring)."""

    def __init__(self, cell: Cell, base2glass: Array | None = None) -> None:
        self.cell = cell
        self.tree = cell_tree(cell)
        self.kin = UR5Kinematics.from_cell(cell, self.tree)
        self.tool = cell.tool_frame
        self.tool2mouth = grasp_transform(cell.bottle)
        self.mouth2tool = invert_transform(self.tool2mouth)
        self.base2table = self.tree.fixed_transform(cell.base_frame, cell.frame('table'))
        self.table2base = invert_transform(self.base2table)
        self.base2glass = (base2glass if base2glass is not None else
                           self.tree.fixed_transform(cell.base_frame, cell.frame('glass')))
        self.collision = CollisionModel(self.kin, cell, self.tree, self.base2table, self.base2glass)

    def set_glass(self, base2glass: Array) -> None:
        self.base2glass = np.asarray(base2glass, dtype=float)
        self.collision.set_glass(self.base2glass, self.cell)

    def set_standing(self, bottles: list) -> None:
        """The bottles standing on the table (:func:`~tams_pour.arm.collision.
        standing_bottle` cylinders), obstacles of the pour and its transports."""
        self.collision.set_standing(bottles)

    # -- constraints ----------------------------------------------------------------------------

    def transport_ok(self, q: Array, tolerance: float, max_height: float) -> bool:
        """Every state of the joint path q (m, 6) has the bottle upright within ``tolerance``
        rad of the table vertical, the tool between the table top and ``max_height`` m above
        it, and no collision (which keeps the bottle itself clear of the table); collisions
        by the path scan (:meth:`~tams_pour.arm.collision.CollisionModel.first_collisions`),
        only where the cheap constraints hold."""
        q = np.atleast_2d(q)
        return bool(self._upright_in_height(q, tolerance, max_height).all()
                    and self.collision.first_collisions([q])[0] < 0)

    def _upright_in_height(self, q: Array, tolerance: float | Array, max_height: float) -> Mask:
        """Mask (m,) of states q (m, 6): the transport constraints but collisions, with an
        upright ``tolerance`` (rad) for all or per state (m,)."""
        T = self._table2tool(q)
        height = T[:, 2, 3]
        return (T[:, 2, 2] >= np.cos(tolerance)) & (height > 0.0) & (height < max_height)

    # -- planning -------------------------------------------------------------------------------

    def prepare(self, motion: Motion, params: PourParameters) -> Motion:
        segment = pour_segment(motion, params)
        if params.kernels:
            kernels = min(params.kernels, max(len(segment) // 3, 1))
            segment = smooth(segment, kernels).motion
        return segment

    def tool_poses(self, glass2mouth: Array) -> Array:
        return self.base2glass @ glass2mouth @ self.mouth2tool

    def rotations(self, segment: Motion, q_current: Array, params: PourParameters) -> list[float]:
        """Rotation towards the gripper, then alternately left and right (thesis 6.4.2)."""
        glass2tool = invert_transform(self.base2glass) @ self.kin.fk(q_current, self.tool)
        E, P = glass2tool[:3, 3], segment.position[0]
        towards = math.atan2(E[1], E[0]) - math.atan2(P[1], P[0])
        step = params.angle_step
        n = int(round(2 * math.pi / step))
        angles = [towards]
        for iteration in range(1, n // 2 + 1):
            for direction in (1, -1):
                if len(angles) < n:
                    angles.append(towards + direction * iteration * step)
        return angles

    def cartesian_for_rotation(self, segment: Motion, angle: float, params: PourParameters,
                               seed: Array, side: float = 1.0,
                               deadline: Deadline | None = None):
        """All IK starts of one rotation and side: (glass2mouth, [(q_start, CartesianPath or
        None, reason)] nearest the seed first, why the first pose is unreachable or ''),
        every path checked for collisions (:func:`~tams_pour.planning.rotation_search.
        judge_rotations`, the judgement the scan makes too)."""
        for judgement in judge_rotations(self, segment, [angle], params, seed, 'all', deadline):
            if judgement.side == side:
                return judgement.glass2mouth, judgement.results, judgement.unreachable
        raise ValueError(f'side must be +1 or -1, got {side}')

    def plan(self, motion: Motion, q_current: Array, params: PourParameters = PourParameters(),
             progress: Callable[[str], None] | None = None,
             clock: Callable[[], float] = time.perf_counter,
             abort: Callable[[], bool] | None = None) -> Plan:
        """A complete plan: of the rotation the arm times closest to the human
        (``params.rotation_choice`` 'best') or the first complete one in the thesis' order
        ('first'); raises PlanningError (also when the time budget ``params.time_budget`` runs
        out, checked inside the rotation work), Canceled as soon as ``abort()`` is true."""
        started = time.perf_counter()
        deadline = Deadline(params.time_budget, clock, abort)
        q_current = self.kin.check_q(q_current, 'current joint state')
        limits = params.limits(self.cell.limits)
        segment = self.prepare(motion, params)
        attempts: list[Attempt] = []
        rng = np.random.default_rng(params.seed)
        search = self._search_best if params.rotation_choice == 'best' else self._search_first
        try:
            plan = search(motion, segment, q_current, limits, params, attempts, deadline, rng,
                          progress)
        except BudgetExceeded as err:
            raise PlanningError(f'no plan for motion {motion.meta.id}: {err} after '
                                f'{len(attempts)} attempts', attempts) from err
        t_src, q_src, _ = plan.cartesian.at_sources()
        human_duration = max(plan.human_time[-1] - plan.human_time[0], 1e-9)
        plan.fidelity = replace(plan.fidelity, ratio_bound=duration_bound(
            t_src, q_src, self.cell.limits) / human_duration)
        plan.attempts = attempts
        plan.planning_time = time.perf_counter() - started
        return plan

    @staticmethod
    def _record(judgement: RotationJudgement, params: PourParameters, attempts: list[Attempt]
                ) -> list[tuple[Array, CartesianPath]]:
        """Attempts of one judgement for the record; returns the (q_start, path) pairs whose
        path reaches the completion asked for, in start order."""
        angle, side = judgement.angle, judgement.side
        if judgement.unreachable:
            attempts.append(Attempt(angle, side, None, 0.0, Outcome.UNREACHABLE,
                                    judgement.unreachable))
            return []
        usable = []
        for q0, path, reason in judgement.results:
            if path is None:
                attempts.append(Attempt(angle, side, q0, 0.0, Outcome.FIRST_POSE_COLLIDES,
                                        reason))
            elif path.fraction < params.min_plan_completion:
                attempts.append(Attempt(angle, side, q0, path.fraction,
                                        STOP_OUTCOME[path.stop], reason))
            else:
                usable.append((q0, path))
        return usable

    def _search_first(self, motion: Motion, segment: Motion, q_current: Array,
                      limits: ArmLimits, params: PourParameters, attempts: list[Attempt],
                      deadline: Deadline, rng: np.random.Generator,
                      progress: Callable[[str], None] | None) -> Plan:
        """The thesis' search: rotations in order, the first that can be planned."""
        for k, angle in enumerate(self.rotations(segment, q_current, params)):
            deadline.check(f'rotation {math.degrees(angle):.0f} deg')
            for judgement in judge_rotations(self, segment, [angle], params, q_current, 'all',
                                             deadline):
                for q0, path in self._record(judgement, params, attempts):
                    plan = self._attempt(segment, judgement, q0, path, q_current, limits,
                                         params, deadline, rng, attempts)
                    if plan is not None:
                        return plan
            if progress:
                progress(f'rotation {math.degrees(angle):.0f} deg: no plan yet '
                         f'({k + 1} rotations tried)')
        raise self._no_plan(motion, attempts)

    def _search_best(self, motion: Motion, segment: Motion, q_current: Array,
                     limits: ArmLimits, params: PourParameters, attempts: list[Attempt],
                     deadline: Deadline, rng: np.random.Generator,
                     progress: Callable[[str], None] | None) -> Plan:
        """All rotations judged at once (collisions left for later); the paths that reach the
        end ranked by the duration their speed limits allow (:func:`rank_estimates`, ties in
        two decimals: the least joint travel); in that order each is checked for collisions
        and timed in full with approach and return until :data:`TIMED_CANDIDATES` plans
        exist, and of those the least duration ratio wins (ties within 1 %: the least joint
        travel)."""
        angles = self.rotations(segment, q_current, params)
        judgements = judge_rotations(self, segment, angles, params, q_current, 'none',
                                     deadline)
        candidates = [(judgement, q0, path) for judgement in judgements
                      for q0, path in self._record(judgement, params, attempts)]
        if progress:
            progress(f'{len(angles)} rotations judged: {len(candidates)} paths reach the end')
        if not candidates:
            raise self._no_plan(motion, attempts)
        # in batches, the deadline (and a cancel) checked between them (each path's numbers
        # are its own: a batch gives the same as all at once)
        paths = [p for _, _, p in candidates]
        estimated, straights = [], []
        for first in range(0, len(paths), BATCH):
            deadline.check('ranking the paths')
            estimated.append(rank_estimates(paths[first:first + BATCH], limits))
        for first in range(0, len(paths), BATCH):
            deadline.check('checking straight transports')
            straights.append(self.straight_transports(q_current, paths[first:first + BATCH],
                                                      params))
        estimates, straight = np.concatenate(estimated), np.concatenate(straights)
        order = np.lexsort((np.array([travel(path) for _, _, path in candidates]),
                            np.round(estimates, 2)))
        planned: list[Plan] = []
        checked: dict[int, CartesianPath] = {}
        # straight approach and return lines first: a rotation that needs a sampled transport
        # is taken only when no other can be planned
        for sampling in (False, True):
            for index in (int(i) for i in order):
                # the straight lines where they hold, RRT-Connect only where they do not (a
                # path whose pour could not be timed is not tried again)
                if straight[index] == sampling:
                    continue
                judgement, q0, path = candidates[index]
                deadline.check(f'rotation {math.degrees(judgement.angle):.0f} deg')
                if index not in checked:
                    checked[index] = check_path(self, path, len(segment))
                    if checked[index].fraction < params.min_plan_completion:
                        attempts.append(Attempt(judgement.angle, judgement.side, q0,
                                                checked[index].fraction, Outcome.COLLISION,
                                                checked[index].reason))
                path = checked[index]
                if path.fraction < params.min_plan_completion:
                    continue
                plan = self._attempt(segment, judgement, q0, path, q_current, limits, params,
                                     deadline, rng, attempts, sampling)
                if plan is not None:
                    planned.append(plan)
                    if len(planned) == TIMED_CANDIDATES:
                        break
            if planned:
                break
        if not planned:
            raise self._no_plan(motion, attempts)
        ratios = np.array([p.fidelity.duration_ratio for p in planned])
        close = [p for p, r in zip(planned, ratios) if r <= ratios.min() * 1.01]
        return min(close, key=lambda p: travel(p.cartesian))

    def _attempt(self, segment: Motion, judgement: RotationJudgement, q0: Array,
                 path: CartesianPath, q_current: Array, limits: ArmLimits,
                 params: PourParameters, deadline: Deadline, rng: np.random.Generator,
                 attempts: list[Attempt], sampling: bool = True) -> Plan | None:
        """Time one complete path with approach and return (``sampling``: RRT-Connect where
        the straight line fails); the attempt is recorded."""
        angle, side = judgement.angle, judgement.side
        try:
            plan = self._time(segment, judgement.glass2mouth, angle, path, q_current, limits,
                              params, deadline, rng, sampling)
        except (PlanningError, PlanningTimeError) as err:
            attempts.append(Attempt(angle, side, q0, path.fraction, Outcome.TIMING, str(err)))
            return None
        attempts.append(Attempt(angle, side, q0, path.fraction, Outcome.PLANNED))
        return plan

    @staticmethod
    def _no_plan(motion: Motion, attempts: list[Attempt]) -> PlanningError:
        best = max((a.fraction for a in attempts), default=0.0)
        counts: dict[str, int] = {}
        for a in attempts:
            counts[a.outcome.value] = counts.get(a.outcome.value, 0) + 1
        common = sorted(counts.items(), key=lambda kv: -kv[1])[:3]
        return PlanningError(f'no plan for motion {motion.meta.id} in {len(attempts)} attempts '
                             f'(best completion {best:.0%}; most often: '
                             f'{"; ".join(f"{n} x {k}" for k, n in common)})', attempts)

    def _time(self, segment: Motion, glass2mouth: Array, angle: float, path: CartesianPath,
              q_current: Array, limits: ArmLimits, params: PourParameters,
              deadline: Deadline, rng: np.random.Generator, sampling: bool = True) -> Plan:
        t_src, q_src, _ = path.at_sources()
        # the transports first (cheaper, and the pour starts and ends at rest on the path's
        # ends): a rotation whose approach or return fails is not timed at all
        approach = self._transport(q_current, q_src[0], limits, params, True, deadline, rng,
                                   sampling)
        if approach is None:
            raise PlanningError('no approach path under the transport constraints')
        deadline.check('planning the return')
        retreat = self._transport(q_current, q_src[-1], limits, params, False, deadline, rng,
                                  sampling)
        if retreat is None:
            raise PlanningError('no return path under the transport constraints')
        # the timing checks its own samples; where the motion the controller interpolates
        # between them still breaks a limit, it is timed again with a reserve
        for share in (1.0, 0.9, 0.8):
            pour = follow_timeline(t_src, q_src, limits.scaled(share, share, share),
                                   jerk=params.jerk, deadline=deadline, topp=params.topp)
            spline = spline_through(pour.joint_trajectory(), 0.0,
                                    (pour.q[0], np.zeros(6), np.zeros(6)))
            # against the planning limits (a share of the arm's): the margin absorbs what the
            # controller's interpolation does between the samples
            violation = check_limits(spline, limits)
            deadline.check('checking the timed pour against the limits')
            if violation is None:
                break
        else:
            assert violation is not None                # the loop ends on a violation
            raise PlanningError('timed pour breaks a limit: '
                                f'{violation.message(self.kin.joint_names)}')
        whole = concatenate([approach, pour, retreat])
        spline = spline_through(whole.joint_trajectory(), 0.0,
                                (whole.q[0], np.zeros(6), np.zeros(6)))
        violation = check_limits(spline, limits)
        if violation is not None:
            raise PlanningError('timed plan breaks a limit: '
                                f'{violation.message(self.kin.joint_names)}')
        if self.collision.first_collisions([whole.q])[0] >= 0:
            raise PlanningError('the timed plan collides')
        human_t = segment.time
        human_mouth = (self.base2glass @ glass2mouth)[:, :3, 3]
        robot = np.array([np.interp(np.clip(human_t, 0, pour.t[-1]), pour.t, pour.q[:, j])
                          for j in range(6)]).T
        robot_mouth = (self.kin.fk(robot, self.tool) @ self.tool2mouth)[:, :3, 3]
        deviation = np.linalg.norm(robot_mouth - human_mouth, axis=1)
        lag = pour.arrival - (t_src - t_src[0])          # robot time - human time per pose
        human_duration = max(human_t[-1] - human_t[0], 1e-9)
        # the bound (the yardstick, 40 ms a path) is computed by plan() for the chosen one
        fidelity = Fidelity(pour.duration / human_duration,
                            float(np.median(deviation)), float(deviation.max()),
                            float(max(lag.max(), 0.0)), float('nan'),
                            float((executed_jerk(pour) / self.cell.limits.jerk).max()))
        return Plan(replace(segment, position=glass2mouth[:, :3, 3]), angle, path, approach,
                        pour, retreat, whole, human_t, human_mouth, robot_mouth, fidelity,
                        t_src - t_src[0])

    def return_path(self, q_from: Array, q_home: Array, params: PourParameters) -> TimedPath:
        """A transport from ``q_from`` (6,) at rest back to ``q_home`` (6,) under the transport
        constraints (a cancelled approach goes back this way); raises PlanningError."""
        deadline = Deadline(params.time_budget, time.perf_counter)
        timed = self._transport(q_home, q_from, params.limits(self.cell.limits), params, False,
                                deadline, np.random.default_rng(params.seed))
        if timed is None:
            raise PlanningError('no way back under the transport constraints')
        return timed

    def _transport(self, home: Array, pour_end: Array, limits: ArmLimits,
                   params: PourParameters, to_pour: bool, deadline: Deadline,
                   rng: np.random.Generator, sampling: bool = True) -> TimedPath | None:
        """Approach (to_pour) from ``home`` (6,) to the pour's first state ``pour_end`` (6,),
        or return from its last to ``home``, at rest at both ends (the pour starts and ends at
        rest), checked on the timed samples; ``sampling`` False: the straight line only (no
        RRT-Connect)."""
        a, b = (home, pour_end) if to_pour else (pour_end, home)
        start = (a, np.zeros(6), np.zeros(6))
        tolerance = self._transport_tolerance(a, b, params)

        def ok(q: Array) -> bool:
            return self.transport_ok(q, tolerance, params.max_height)
        lower = np.maximum(self.cell.limits.lower, np.minimum(a, b) - 1.5)
        upper = np.minimum(self.cell.limits.upper, np.maximum(a, b) + 1.5)
        candidates = (lambda: straight_path(a, b, ok),
                      lambda: rrt_connect(a, b, ok, lower, upper, rng, deadline) if sampling
                      else None)
        for candidate in candidates:         # RRT-Connect only where the straight line fails
            path = candidate()
            if path is None:
                continue
            vertices = path[1:]
            try:                 # a reserve: the sampled result is checked against limits
                timed = move_to(vertices, limits.scaled(0.9, 0.9, 0.9), start,
                                deadline=deadline)
            except PlanningTimeError:
                continue
            if ok(timed.q):
                return timed
        return None

    def _transport_tolerance(self, a: Array, b: Array, params: PourParameters) -> float:
        """The upright tolerance (rad) of a transport from a to b (6,): the pour's own end
        states may be tilted beyond ``params.upright_tolerance``."""
        return _tolerance(params, self._tilts(np.stack([a, b])))

    def straight_transports(self, home: Array, paths: list[CartesianPath],
                            params: PourParameters) -> Mask:
        """Mask (len(paths),): both straight joint lines, ``home`` (6,) to the path's first
        state and its last state back, satisfy the transport constraints; the states of all
        lines checked in one pass (collisions with :meth:`~tams_pour.arm.collision.
        CollisionModel.first_collisions`). The same lines and checks as :meth:`_transport`."""
        if not paths:
            return np.zeros(0, dtype=bool)
        ends = np.array([[home, path.q[0], path.q[-1]] for path in paths])     # (k, 3, 6)
        tilt = self._tilts(ends.reshape(-1, 6)).reshape(-1, 3)
        lines, tolerances = [], []
        for k, path in enumerate(paths):
            for a, b, tilts in ((home, path.q[0], tilt[k, [0, 1]]),
                                (path.q[-1], home, tilt[k, [2, 0]])):
                lines.append(edge(a, b))
                tolerances.append(_tolerance(params, tilts))
        tolerance = np.repeat(tolerances, [len(line) for line in lines])
        fine = self._upright_in_height(np.concatenate(lines), tolerance, params.max_height)
        bounds = np.cumsum([0] + [len(line) for line in lines])
        good = np.array([fine[i:j].all() for i, j in zip(bounds[:-1], bounds[1:])])
        good = np.repeat(good.reshape(-1, 2).all(axis=1), 2)       # both lines or neither
        # collisions only where the cheap constraints hold
        free = np.zeros(len(lines), dtype=bool)
        index = np.flatnonzero(good)
        free[index] = np.array(self.collision.first_collisions([lines[i] for i in index])) < 0
        return (good & free).reshape(-1, 2).all(axis=1)

    def _table2tool(self, q: Array) -> Array:
        return self.table2base @ self.kin.fk(q, self.tool)

    def _tilts(self, q: Array) -> Array:
        """Angles (m,) in rad of the bottle axis (tool z) from the table vertical, states q
        (m, 6)."""
        return pose_tilt(self._table2tool(q))


def _tolerance(params: PourParameters, tilts: Array) -> float:
    """The upright tolerance (rad) of a transport whose ends are tilted ``tilts`` (2,) rad:
    ``params.upright_tolerance``, or more where the pour's own end states are tilted beyond."""
    return max(params.upright_tolerance, *(np.asarray(tilts) + 0.05))
