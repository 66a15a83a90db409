"""Pick and place of a bottle in a rack slot (thesis 6.1 and 6.9: the bartender takes the
bottle from the table, calls the pourer, and puts it back).

A **pick**: from the arm's state, the empty hand moves to the pre-grasp pose, ``approach`` m
back from the grasp along the gripper's approach axis (joint-space transport, RRT-Connect where
the straight line is blocked); then straight in until the tool frame is at the bottle's middle
(the grasp of thesis 6.4.1); the fingers close; the hand lifts the bottle ``lift`` m straight up.
A **place** is the reverse: the held bottle, upright, to ``lift`` m above its slot; straight
down until its bottom is ``set_down`` m above the table; the fingers open; the hand retreats
``approach`` m straight back. A plan is the move before the gripper acts and the move after.

The grasp's heading about the bottle's axis is free (the bottle is round): the gripper
approaches along the horizontal line from the arm's base through the slot (the arm reaching
out), then headings ``yaw_step`` to either side in turn, up to ``yaw_span``, until one plans.
Of a heading's IK solutions at the grasp, the one nearest the arm's state is tried first.

The straight moves are Cartesian paths (:func:`~tams_pour.planning.cartesian.cartesian_path`,
every 5 mm) timed by TOPP-RA along a line at ``straight_speed`` m/s: joint-space lines between
the IK solutions at their ends leave a horizontal 10 cm approach near the table by 3-5 mm,
enough to push a bottle the fingers are about to close on. The timed samples are checked
against the line (``line_tolerance``), not assumed on it.

Collisions: the empty hand against the table, glass, pedestal and every bottle standing in the
rack; the held bottle against the same. The bottle being taken or left is not an obstacle in
the straight moves beside it: the open fingers surround it there, and the palm stops short of
it by the grasp's geometry (:func:`~tams_pour.cell.gripper.palm_gap`, checked when the
planner is built); a held bottle resting on the table is checked as the empty hand there.

Hand-written: MoveIt's pick and place (its grasp and place stages) is not in Debian, and the
parts it would be made of, IK, transport, timing and collision checks, are this package's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..arm.collision import CollisionModel, VerticalCylinder, standing_bottle
from ..arm.kinematics import UR5Kinematics
from ..arm.trajectory import check_limits, spline_through
from ..cell.config import ArmLimits, Bottle, Cell
from ..cell.gripper import grasp_transform, palm_gap
from ..cell.rack import Rack, RackSlot
from ..cell.tree import cell_tree
from ..errors import PlanningError
from ..geometry.transforms import Array, invert_transform, transform_from
from .cartesian import cartesian_path
from .safety import Deadline
from .timing import PlanningTimeError, TimedPath, concatenate, follow_timeline
from .transport import rrt_connect, straight_path
from .transport_timing import move_to

__all__ = ['HandlingParameters', 'Handling', 'BottleHandler', 'standing_bottles']

PICK, PLACE = 'pick', 'place'


@dataclass(frozen=True)
class HandlingParameters:
    """How a bottle is taken and put back; lengths in m, angles in rad."""

    approach: float = 0.10          # pre-grasp (and retreat) distance along the approach axis
    lift: float = 0.05              # straight up from the slot before carrying
    set_down: float = 0.002         # the bottle's bottom above the table when released
    yaw_step: float = math.radians(15.0)
    yaw_span: float = math.radians(90.0)
    line_tolerance: float = 0.002   # the tool's largest distance from a straight move's line
    upright_tolerance: float = math.radians(5.0)   # the held bottle's axis while carried
    min_height: float = 0.02        # the tool frame above the table while moving freely
    max_height: float = 0.75        # ... and below
    speed: float = 0.7              # share of the arm's velocity/acceleration limits, moving
    straight_speed: float = 0.1     # m/s of the tool in the straight moves beside the bottles
    time_budget: float = 2.0        # s of planning
    seed: int = 0
    topp: str = 'compiled'          # TOPP-RA of the straight moves: compiled or 'toppra'


@dataclass(frozen=True)
class Handling:
    """A planned pick or place of the bottle in ``slot``.

    ``reach`` takes the arm from its state to the start of the straight move ``inward``
    (the pre-grasp, or above the slot); the gripper acts at the end of ``inward`` (closes for a
    pick, opens for a place); ``outward`` follows (the lift, or the retreat). All at rest at
    their ends.
    """

    kind: str
    slot: RackSlot
    yaw: float                      # rad, the grasp's heading about the bottle axis (table)
    reach: TimedPath
    inward: TimedPath
    outward: TimedPath
    planning_time: float = field(default=0.0, compare=False)   # s

    @property
    def before(self) -> TimedPath:
        """The arm's motion before the gripper acts, one trajectory."""
        return concatenate([self.reach, self.inward])

    @property
    def grasp_state(self) -> Array:
        """Joint positions (6,) where the gripper acts."""
        return self.inward.q[-1]

    @property
    def end_state(self) -> Array:
        return self.outward.q[-1]

    @property
    def duration(self) -> float:
        return self.reach.duration + self.inward.duration + self.outward.duration


@dataclass(frozen=True)
class _Poses:
    """Tool poses (4, 4) in the table frame of one heading: ``inner`` where the gripper acts,
    ``outer`` the other end of the straight move to it, ``after`` the end of the move after."""

    inner: Array
    outer: Array
    after: Array


class BottleHandler:
    """Plans picks and places for the cell's rack (see the module docstring)."""

    def __init__(self, cell: Cell, rack: Rack, base2glass: Array | None = None) -> None:
        if not rack.slots:
            raise PlanningError('the cell has no rack: no slots to pick from or place into')
        self.cell = cell
        self.rack = rack
        tree = cell_tree(cell)
        self.kin = UR5Kinematics.from_cell(cell, tree)
        self.base2table = tree.fixed_transform(cell.base_frame, cell.frame('table'))
        self.table2base = invert_transform(self.base2table)
        self._tree = tree
        self._base2glass = base2glass
        self._models: dict[str | None, CollisionModel] = {}
        self.occupied = {slot.name for slot in rack.slots}
        for bottle in {slot.bottle.name: slot.bottle for slot in rack.slots}.values():
            gap = palm_gap(cell, bottle)
            if gap < 0.005:
                raise PlanningError(f'the palm would touch a held {bottle.name} bottle '
                                    f'({gap * 1e3:.1f} mm): the grasp is too deep')

    # -- the world ------------------------------------------------------------------------------

    def set_glass(self, base2glass: Array) -> None:
        self._base2glass = np.asarray(base2glass, dtype=float)
        for model in self._models.values():
            model.set_glass(self._base2glass, self.cell)

    def set_occupied(self, slots) -> None:
        """The slots that hold a bottle now (names); raises KeyError naming an unknown one."""
        names = set(slots)
        for name in names:
            self.rack.slot(name)
        self.occupied = names

    def model(self, held: Bottle | None, without: str | None = None) -> CollisionModel:
        """The collision model of a hand holding ``held`` (None: empty), with every occupied
        slot's bottle standing but the one in slot ``without``."""
        key = None if held is None else held.name
        if key not in self._models:
            self._models[key] = CollisionModel(self.kin, self.cell, self._tree, self.base2table,
                                               self._base2glass, held=held)
        model = self._models[key]
        model.set_standing(standing_bottles(s for s in self.rack.slots
                                            if s.name in self.occupied and s.name != without))
        return model

    # -- planning -------------------------------------------------------------------------------

    def pick(self, slot_name: str, q_current: Array,
             params: HandlingParameters = HandlingParameters()) -> Handling:
        """Plan taking the bottle of ``slot_name`` with the empty hand from ``q_current`` (6,)
        at rest; raises PlanningError with the reason (KeyError: unknown slot)."""
        slot = self.rack.slot(slot_name)
        if slot_name not in self.occupied:
            raise PlanningError(f'slot {slot_name!r} holds no bottle to pick')
        return self._plan(PICK, slot, q_current, params)

    def place(self, slot_name: str, q_current: Array,
              params: HandlingParameters = HandlingParameters()) -> Handling:
        """Plan putting the held bottle (the slot's type) into ``slot_name`` from
        ``q_current`` (6,) at rest; raises PlanningError with the reason."""
        slot = self.rack.slot(slot_name)
        if slot_name in self.occupied:
            raise PlanningError(f'slot {slot_name!r} is taken: its bottle stands there')
        return self._plan(PLACE, slot, q_current, params)

    def _plan(self, kind: str, slot: RackSlot, q_current: Array,
              params: HandlingParameters) -> Handling:
        started = time.perf_counter()
        q_current = self.kin.check_q(q_current, 'the arm state')
        deadline = Deadline(params.time_budget, time.perf_counter)
        rng = np.random.default_rng(params.seed)
        reasons: dict[str, int] = {}
        for yaw in self._headings(slot, params):
            poses = self._poses(kind, slot, yaw, params)
            for states in self._branches(poses, q_current):
                try:
                    handling = self._attempt(kind, slot, yaw, poses, states, q_current, params,
                                             deadline, rng)
                except _Refused as refused:
                    reasons[refused.reason] = reasons.get(refused.reason, 0) + 1
                    continue
                return replace(handling, planning_time=time.perf_counter() - started)
            deadline.check(f'planning the {kind} of slot {slot.name!r}')
        why = ', '.join(f'{n}x {r}' for r, n in sorted(reasons.items(), key=lambda x: -x[1]))
        raise PlanningError(f'no {kind} of slot {slot.name!r}: '
                            f'{why or "no heading within reach"}')

    def _headings(self, slot: RackSlot, params: HandlingParameters) -> list[float]:
        """Headings (rad) in the order tried: outward from the arm's base, then alternately
        to either side."""
        base = self.table2base[:2, 3]
        out = math.atan2(slot.xy[1] - base[1], slot.xy[0] - base[0])
        steps = int(params.yaw_span // params.yaw_step) if params.yaw_step > 0 else 0
        return [out] + [out + sign * k * params.yaw_step for k in range(1, steps + 1)
                        for sign in (1, -1)]

    def _poses(self, kind: str, slot: RackSlot, yaw: float,
               params: HandlingParameters) -> _Poses:
        grasp = slot.table2mouth(yaw) @ invert_transform(grasp_transform(slot.bottle))
        up = transform_from(np.eye(3), [0.0, 0.0, params.lift])
        back = transform_from(np.eye(3), [-params.approach, 0.0, 0.0])
        if kind == PICK:
            return _Poses(grasp, grasp @ back, up @ grasp)
        released = transform_from(np.eye(3), [0.0, 0.0, params.set_down]) @ grasp
        return _Poses(released, up @ released, released @ back)

    def _branches(self, poses: _Poses, q_current: Array) -> list[tuple[Array, Array, Array]]:
        """(outer, inner, after) joint states of each IK branch of the inner pose, nearest the
        arm's state first; the outer and after states of the same branch (within 0.5 rad of
        the inner on every joint)."""
        base2 = self.base2table @ np.stack([poses.inner, poses.outer, poses.after])
        inner = self.kin.ik(base2[0], seed=q_current)
        out = []
        for k in range(int(inner.count[0])):
            q_in = inner.q[0, k]
            q_out, q_after = (self.kin.ik_nearest(base2[i], q_in) for i in (1, 2))
            if q_out is None or q_after is None or max(np.abs(q_out - q_in).max(),
                                                       np.abs(q_after - q_in).max()) > 0.5:
                continue
            out.append((q_out, q_in, q_after))
        out.sort(key=lambda s: float(np.abs(s[0] - q_current).max()))
        return out

    def _attempt(self, kind: str, slot: RackSlot, yaw: float, poses: _Poses,
                 states: tuple[Array, Array, Array], q_current: Array,
                 params: HandlingParameters, deadline: Deadline,
                 rng: np.random.Generator) -> Handling:
        q_outer = states[0]
        bottle = slot.bottle
        held_in, held_out = (None, bottle) if kind == PICK else (bottle, None)
        # the straight moves first: they are cheap and decide most headings
        inward = self._straight(q_outer, poses.outer, poses.inner, held_in, slot, params,
                                deadline, 'in')
        outward = self._straight(inward.q[-1], poses.inner, poses.after, held_out, slot,
                                 params, deadline, 'out')
        reach = self._reach(q_current, q_outer, held_in, slot if kind == PICK else None,
                            params, deadline, rng)
        return Handling(kind, slot, yaw, reach, inward, outward)

    def _straight(self, a: Array, pose_a: Array, pose_b: Array, held: Bottle | None,
                  slot: RackSlot, params: HandlingParameters, deadline: Deadline,
                  which: str) -> TimedPath:
        """The straight move from the state a (6,) at the tool pose pose_a to pose_b (4, 4,
        table frame): the Cartesian path timed by TOPP-RA at ``straight_speed`` along the
        line, checked against the limits (by the timing), the line and collisions
        (:meth:`_collides`)."""
        length = float(np.linalg.norm(pose_b[:3, 3] - pose_a[:3, 3]))
        path = cartesian_path(self.kin, self.base2table @ np.stack([pose_a, pose_b]),
                              np.array([0.0, length / params.straight_speed]), a, None,
                              self.cell.tool_frame, eef_step=0.005, deadline=deadline)
        if not path.complete:
            raise _Refused(f'straight move {which}: {path.stop.value}')
        if self._collides(path.q, held, slot):
            raise _Refused(f'straight move {which}: collision')
        try:
            timed = follow_timeline(path.t, path.q, self.cell.limits.scaled(params.speed,
                                                                            params.speed),
                                    deadline=deadline, topp=params.topp)
        except PlanningTimeError as err:
            raise _Refused(f'straight move {which}: {err}') from err
        p = (self.table2base @ self.kin.fk(timed.q))[:, :3, 3]
        off = _distance_to_segment(p, pose_a[:3, 3], pose_b[:3, 3]).max()
        if off > params.line_tolerance:
            raise _Refused(f'straight move {which} leaves its line by {off * 1e3:.1f} mm')
        if self._collides(timed.q, held, slot):
            raise _Refused(f'straight move {which}: collision of the timed move')
        return timed

    def _collides(self, q: Array, held: Bottle | None, slot: RackSlot) -> bool:
        """Whether a state of the straight move q (m, 6) beside ``slot`` collides, its bottle
        not an obstacle. A held bottle whose bottom is within the table margin stands on the
        table, or is about to, by design: those states are checked as the empty hand
        (the bottle is then where its slot is)."""
        empty = self.model(None, without=slot.name)
        if held is None:
            return empty.first_collisions([q])[0] >= 0
        carrying = self.model(held, without=slot.name)
        bottom = (self.table2base @ self.kin.fk(q))[:, 2, 3] - held.height / 2
        resting = bottom < carrying.margin
        parts = [part for part in (q[resting], q[~resting]) if len(part)]
        models = [m for m, part in zip((empty, carrying), (q[resting], q[~resting]))
                  if len(part)]
        return any(m.colliding(part).any() for m, part in zip(models, parts))

    def _reach(self, q_from: Array, q_to: Array, held: Bottle | None,
               leave: RackSlot | None, params: HandlingParameters, deadline: Deadline,
               rng: np.random.Generator) -> TimedPath:
        """The free move from q_from to q_to (6,), at rest at both ends: the empty hand above
        the table, or the held bottle upright, no collision; straight, else RRT-Connect."""
        model = self.model(held)
        cos_tol = math.cos(params.upright_tolerance)

        def ok(q: Array) -> bool:
            T = self.table2base @ self.kin.fk(np.atleast_2d(q))
            height = T[:, 2, 3]
            fine = (height > params.min_height) & (height < params.max_height)
            if held is not None:
                fine &= T[:, 2, 2] >= cos_tol
            return bool(fine.all() and model.first_collisions([np.atleast_2d(q)])[0] < 0)
        lower = np.maximum(self.cell.limits.lower, np.minimum(q_from, q_to) - 1.5)
        upper = np.minimum(self.cell.limits.upper, np.maximum(q_from, q_to) + 1.5)
        limits = self.cell.limits.scaled(params.speed, params.speed)
        for search in (lambda: straight_path(q_from, q_to, ok),
                       lambda: rrt_connect(q_from, q_to, ok, lower, upper, rng, deadline)):
            path = search()
            if path is None:
                continue
            timed = _timed(path[1:], limits, q_from, self.cell.limits)
            if ok(timed.q):
                return timed
        raise _Refused('no free move to the slot' if leave is not None else
                       'no free move above the slot')


def standing_bottles(slots) -> list[VerticalCylinder]:
    """The bottles standing in ``slots`` (RackSlot) as obstacles."""
    return [standing_bottle(s.name, float(s.xy[0]), float(s.xy[1]), s.bottle) for s in slots]


class _Refused(Exception):
    """One heading or branch does not plan, for ``reason``."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _timed(vertices: list, limits: ArmLimits, q_from: Array, arm: ArmLimits) -> TimedPath:
    """Ruckig through ``vertices`` from rest at q_from within ``limits``, the motion the
    controller interpolates checked against the ``arm``'s."""
    try:
        timed = move_to(vertices, limits, (q_from, np.zeros(6), np.zeros(6)))
    except PlanningTimeError as err:
        raise _Refused(f'timing: {err}') from err
    spline = spline_through(timed.joint_trajectory(), 0.0, (timed.q[0], np.zeros(6),
                                                            np.zeros(6)))
    violation = check_limits(spline, arm)
    if violation is not None:
        raise _Refused('timed move breaks a limit')
    return timed


def _distance_to_segment(p: Array, a: Array, b: Array) -> Array:
    """Distances (n,) of points p (n, 3) from the segment a-b (3,)."""
    d = b - a
    s = np.clip((p - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * d), axis=1)
