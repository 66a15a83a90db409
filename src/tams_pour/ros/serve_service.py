"""``/serve`` (``tams_pour/Serve`` action): the bartender's cycle on the cell (thesis 6.1,
6.9). For each order: take the bottle from its rack slot, pour the amount, put it back.

Before anything moves the whole goal is checked (:func:`~tams_pour.control.serving.
resolve_orders`: every order's slot, liquid, amount, type and glass) and the hand must be
empty; a bad order refuses the serve with the order's index and the reason in every row.

An order, with feedback ``phase`` pick / pour / place (and the pour's own phase and grams):

1. **pick**: the wrist sensor zeroed with the hand empty at rest, the pick planned
   (:class:`~tams_pour.planning.handling.BottleHandler`, every other bottle standing an
   obstacle) and run: the way to the bottle, the fingers closed (checked on the bottle by
   their joint states), the lift; then the held weight checked against the slot's bottle,
   empty to full (:func:`~tams_pour.control.serving.weighed_fill`);
2. **pour**: ``/pourAmount``'s sequence with the slot's bottle, liquid and learned values
   (:meth:`~tams_pour.ros.amount_service.AmountService.pour_held`), the rest of the rack
   standing as obstacles;
3. **place**: planned and run: the way above the slot, down, the fingers opened, the retreat.

Cancel: on the way to a bottle the arm brakes and the serve ends with the hand empty; during a
pour the pour's own cancel brings the bottle upright and back, and the bottle is then put back
in its slot; during a place the place is finished (the bottle is upright and almost down).
An order that fails (a pick or place not planned, the driver's abort, a wrong weight) ends
the serve: a bottle in the hand is put back first where that is still planned, else the arm
holds it still, and the row says which. The later orders are ``not reached``.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import threading
import traceback

import actionlib
import numpy as np
import rospy
from std_msgs.msg import String

from tams_pour.msg import PourAmountGoal, ServeAction, ServeFeedback, ServeResult, ServeRow

from ..cell.rack import RackSlot, load_rack
from ..control.adaptation import pour_type
from ..control.amount import AmountOutcome, Feedback
from ..control.controller import ControlParameters, load_control_parameters
from ..control.serving import Order, resolve_orders, weighed_fill
from ..errors import ExecutionError, PlanningError, RequestRefused
from ..planning.handling import BottleHandler, Handling, standing_bottles
from ..planning.pourer import Pourer
from ..planning.timing import TimedPath
from .amount_service import AmountService
from .conversions import msg_from_joint_trajectory
from .pour_service import PourService
from .server_config import ServerConfig

__all__ = ['ServeService']


class _Canceled(Exception):
    """The serve's goal was cancelled while the arm moved."""


class ServeService:
    """``/serve`` on the pour and amount services' machinery and lock (module docstring)."""

    def __init__(self, pour: PourService, amount: AmountService, config: ServerConfig) -> None:
        self.pour, self.amount = pour, amount
        self.home = pour.cell
        self.rack = load_rack(pour.cell)
        self.handler = BottleHandler(pour.cell, self.rack)
        tree = pour.pourer.tree
        cell = pour.cell
        self.handler.set_glass(tree.fixed_transform(cell.base_frame, cell.frame('glass')))
        # the glasses a serve can weigh: the one on the scale, by its frame ('' too)
        self.glasses = {'': cell.glass, cell.frame('glass'): cell.glass}
        # each liquid's controller values, read once
        self.controls: dict[str, ControlParameters] = {
            s.liquid.name: load_control_parameters(config.pouring_config, s.liquid)
            for s in self.rack.slots}
        self._pourers: dict[str, Pourer] = {}
        self.held: RackSlot | None = None
        self._cancel = threading.Event()
        self._moving = False              # a cancellable move of the serve's own runs
        # the rack for the page's bottle choice (latched)
        self.rack_pub = rospy.Publisher('/tams_pour/rack', String, queue_size=1, latch=True)
        self.rack_pub.publish(String(data=json.dumps({'slots': [
            {'name': s.name, 'bottle': s.bottle.name, 'liquid': s.liquid.name,
             'spout': s.spout} for s in self.rack.slots]})))
        self.server = actionlib.SimpleActionServer('/serve', ServeAction, self.on_serve,
                                                   auto_start=False)
        self.server.register_preempt_callback(self._on_preempt)
        self.server.start()

    # -- the action -----------------------------------------------------------------------------

    def _on_preempt(self) -> None:
        """A cancel: the pour running ends by its own cancel (the way upright, then back); a
        move of the serve's own brakes, unless it is a place's (finished: the bottle is
        upright and almost down)."""
        self._cancel.set()
        self.amount.cancel()
        if self._moving:
            self.pour.arm.cancel_all()

    def on_serve(self, goal) -> None:
        started = rospy.get_time()
        orders = [Order(o.glass_frame, o.bottle, o.liquid, o.amount / 1000, o.type)
                  for o in goal.orders]
        rows = [_row(k, o, '', o.liquid, 'not reached', '') for k, o in enumerate(orders)]
        if not self.pour.lock.acquire(blocking=False):
            reason = 'refused: another pour is running (goals are not queued)'
            self._finish(False, reason, [_with(r, status='refused', reason=reason)
                                         for r in rows], started)
            return
        self._cancel.clear()
        self.amount.cancel(False)
        try:
            self._serve(orders, rows, started)
        except Exception as err:   # a bug: the caller still gets an answer, the log the trace
            rospy.logerr('/serve: internal error:\n%s', traceback.format_exc())
            self.pour.arm.cancel_all()
            self._finish(False, f'internal error: {err!r}', rows, started)
        finally:
            self.pour.lock.release()

    def _serve(self, orders: list[Order], rows: list, started: float) -> None:
        try:
            slots = resolve_orders(orders, self.rack, self.glasses,
                                   {pour_type(m.meta) for m in self.amount.motions
                                    if m.meta.valid})
            angles = self.pour.finger_angles()
            if angles is None:
                raise RequestRefused('the finger joints are not on /joint_states: whether the '
                                     'hand is empty is unknown')
            if self.held is not None or self.pour.bottle_in_gripper(angles):
                raise RequestRefused('the hand holds a bottle: put it back first')
        except RequestRefused as err:
            reason = f'refused: {err}'
            self._finish(False, reason, [_with(r, status='refused', reason=reason)
                                         for r in rows], started)
            return
        for k, (order, slot) in enumerate(zip(orders, slots)):
            if self._cancel.is_set():
                break
            rows[k] = self._order(k, order, slot)
            rospy.loginfo('/serve: order %d: %s, %s', k, rows[k].status, rows[k].reason)
            if rows[k].status not in ('served', 'missed'):
                break
        served = all(r.status == 'served' for r in rows)
        ended = next((r for r in rows if r.status not in ('served', 'missed', 'not reached')),
                     None)
        reason = '' if served else (f'order {ended.order} {ended.status}: {ended.reason}'
                                    if ended is not None else
                                    '; '.join(f'order {r.order} missed: {r.reason}'
                                              for r in rows if r.status == 'missed'))
        if not served and not reason:
            reason = 'cancelled: the orders not reached were not served'
        self._finish(served, reason, rows, started)

    def _finish(self, success: bool, reason: str, rows: list, started: float) -> None:
        result = ServeResult(success=success, reason=reason, rows=rows,
                             duration=rospy.get_time() - started)
        self.pour.publish('/serve', success, reason or 'served',
                          {'rows': [_row_report(r) for r in rows]})
        if self.server.is_preempt_requested():
            self.server.set_preempted(result, reason)
        elif success:
            self.server.set_succeeded(result, 'served')
        else:
            self.server.set_aborted(result, reason)

    # -- one order --------------------------------------------------------------------------------

    def _order(self, k: int, order: Order, slot: RackSlot) -> ServeRow:
        t0 = rospy.get_time()
        row = _row(k, order, slot.name, slot.liquid.name, 'failed', '')
        try:
            fill = self._pick(k, slot)
        except _Canceled:
            return _with(row, status='canceled', duration=rospy.get_time() - t0,
                                       reason=self._after_trouble('cancelled on the pick'))
        except (PlanningError, ExecutionError, RequestRefused) as err:
            return _with(row, duration=rospy.get_time() - t0,
                                       reason=self._after_trouble(f'pick: {err}'))
        outcome = self.amount.pour_held(
            PourAmountGoal(glass_frame=order.glass_frame, amount=order.amount * 1000,
                           type=order.kind, motion_id=-1, open_loop=False),
            lambda f: self._feedback(k, 'pour', f))
        row = _poured(row, outcome, fill)
        try:
            self._place(k, slot)
        except (PlanningError, ExecutionError, RequestRefused, _Canceled) as err:
            return _with(row, status='failed', duration=rospy.get_time() - t0,
                                       reason=f'{row.reason}; place: {err}; the arm holds '
                                              f'the bottle still')
        return _with(row, duration=rospy.get_time() - t0)

    def _pick(self, k: int, slot: RackSlot) -> float:
        """Take the bottle of ``slot``; returns its fill (kg) by the wrist sensor."""
        self._feedback(k, 'pick')
        q = self.pour.arm.wait_at_rest()
        ok, text = self.amount.zeroing.zero(locked=True)
        if not ok and 'no force-torque driver' not in text:
            raise ExecutionError(f'the wrist sensor was not zeroed: {text}')
        self.handler.set_occupied(self._standing())
        pick = self.handler.pick(slot.name, q)
        self._show(pick)
        self._move(pick.before, 'the way to the bottle')
        self._hold(slot)
        ok, text = self.pour._call_gripper(True)
        if not ok:
            raise ExecutionError(f'closing on the bottle: {text}')
        self._wait_held()
        self._move(pick.outward, 'the lift')
        self.pour.arm.wait_at_rest()
        # half a second: the FT150's 0.08 N (8 g) a reading, 0.2 N steps, to about 1.5 g
        return weighed_fill(np.array(self._forces(50)), slot)

    def _place(self, k: int, slot: RackSlot) -> None:
        """Put the held bottle back in ``slot``."""
        self._feedback(k, 'place')
        q = self.pour.arm.wait_at_rest()
        self.handler.set_occupied(self._standing())
        place = self.handler.place(slot.name, q)
        self._show(place)
        self._move(place.before, 'the way to the slot', cancellable=False)
        ok, text = self.pour._call_gripper(False)
        if not ok:
            raise ExecutionError(f'opening in the slot: {text}')
        self.held = None
        self._move(place.outward, 'the retreat', cancellable=False)

    def _after_trouble(self, what: str) -> str:
        """After a failed or cancelled pick: a bottle in the hand is put back (or held still
        where that does not plan); says which."""
        if self.held is None:
            return f'{what}; the hand is empty'
        slot = self.held
        try:
            self._place(-1, slot)
        except (PlanningError, ExecutionError, RequestRefused, _Canceled) as err:
            return f'{what}; the bottle could not be put back ({err}): the arm holds it still'
        return f'{what}; the bottle is back in slot {slot.name!r}'

    # -- the cell ---------------------------------------------------------------------------------

    def _standing(self) -> list[str]:
        """The slots with a bottle in them now."""
        return [s.name for s in self.rack.slots if self.held is None or s is not self.held]

    def _hold(self, slot: RackSlot) -> None:
        """From now on the pour services pour from ``slot``'s bottle and liquid."""
        cell = dataclasses.replace(self.home, bottle=slot.bottle, liquid=slot.liquid)
        if slot.name not in self._pourers:
            pourer = Pourer(cell)
            pourer.set_standing(standing_bottles(s for s in self.rack.slots if s is not slot))
            self._pourers[slot.name] = pourer
        self.pour.hold(cell, self._pourers[slot.name])
        self.amount.hold(self.controls[slot.liquid.name])
        self.held = slot

    def _move(self, timed: TimedPath, what: str, cancellable: bool = True) -> None:
        """Run ``timed`` on the arm (checked against the limits by the client first)."""
        if cancellable and self._cancel.is_set():
            raise _Canceled(what)
        self._moving = cancellable
        try:
            result = self.pour.arm.execute(timed.joint_trajectory())
        finally:
            self._moving = False
        if cancellable and self._cancel.is_set():
            raise _Canceled(what)
        if not result.succeeded:
            raise ExecutionError(f'{what}: the arm driver reported {result.state_name} '
                                 f'({result.error_code}: {result.error_string})')

    def _wait_held(self, timeout: float = 1.0) -> None:
        """The fingers rest on the bottle by their joint states (the newest may predate the
        gripper's answer by a tick); raises RequestRefused with their angles after
        ``timeout`` s."""
        end = rospy.get_time() + timeout
        while True:
            try:
                self.pour.check_bottle_held()
                return
            except RequestRefused:
                if rospy.get_time() > end or rospy.is_shutdown():
                    raise
            rospy.sleep(0.02)

    def _forces(self, count: int = 10, timeout: float = 3.0) -> list:
        """``count`` wrist readings taken after now (N)."""
        since = rospy.get_time()
        while rospy.get_time() < since + timeout and not rospy.is_shutdown():
            rows = self.amount._wrench.readings_after(since)
            if len(rows) >= count:
                return [f for _, f in rows[:count]]
            rospy.sleep(0.02)
        return []

    def _show(self, handling: Handling) -> None:
        self.pour.plan_pub.publish(_trajectory_msg(self.pour, handling))

    def _feedback(self, k: int, phase: str, pour: Feedback | None = None) -> None:
        if not self.server.is_active():
            return
        self.server.publish_feedback(ServeFeedback(
            order=k, phase=phase, pour_phase=pour.phase if pour is not None else '',
            poured=pour.poured * 1000 if pour is not None else 0.0,
            predicted=pour.predicted * 1000 if pour is not None else 0.0))


def _trajectory_msg(pour: PourService, handling: Handling):
    return msg_from_joint_trajectory(pour.cell.joint_names,
                                     handling.before.joint_trajectory())


def _with(row: ServeRow, **fields) -> ServeRow:
    """A copy of the message ``row`` with ``fields`` changed."""
    out = copy.copy(row)
    for name, value in fields.items():
        setattr(out, name, value)
    return out


def _row(k: int, order: Order, slot: str, liquid: str, status: str, reason: str) -> ServeRow:
    return ServeRow(order=k, slot=slot, liquid=liquid, status=status,
                    amount=order.amount * 1000, poured=math.nan, spilled=math.nan,
                    error=math.nan, poured_by='', fill=math.nan, duration=0.0, reason=reason)


def _poured(row: ServeRow, outcome: AmountOutcome, fill: float) -> ServeRow:
    measured = bool(outcome.poured_by)
    status = ('served' if outcome.success else 'canceled' if outcome.canceled
              else 'missed' if measured and not outcome.fault else 'failed')
    return _with(
        row, status=status, poured=outcome.poured * 1000 if measured else math.nan,
        spilled=outcome.spilled * 1000 if measured else math.nan,
        error=(outcome.poured * 1000 - row.amount) if measured else math.nan,
        poured_by=outcome.poured_by, fill=fill * 1000, reason=outcome.reason)


def _row_report(row: ServeRow) -> dict:
    def grams(x: float):
        return None if not math.isfinite(x) else round(x, 1)
    return {'order': row.order, 'slot': row.slot, 'status': row.status,
            'amount_g': grams(row.amount), 'poured_g': grams(row.poured),
            'spilled_g': grams(row.spilled), 'error_g': grams(row.error),
            'poured_by': row.poured_by, 'fill_g': grams(row.fill),
            'duration_s': round(row.duration, 1), 'reason': row.reason}
