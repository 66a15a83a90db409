"""The end of an amount pour: the arm at rest, back home from a stopped approach, the way
upright from where the arm stands once a dead driver returns, and the weighing of what was
poured. Functions of the sequence that runs the pour (:class:`~tams_pour.control.amount.Host`)
and the joint states recorded so far (``executed``, appended to). Masses kg, times s."""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import ExecutionError, PlanningError, RequestRefused, TrajectoryRefused
from ..geometry.transforms import Array
from ..planning.parameters import PourParameters
from .amount import Host, weighed
from .loop import Loop, upright_cut

__all__ = ['wait_until_at_rest', 'back_home', 'upright_from_where_it_stands', 'measure',
           'wait_for_the_driver']


def wait_until_at_rest(host: Host, executed: list, duration: float) -> Array | None:
    """The arm's q (6,) once at rest (None if it never came to rest), for a pour of
    ``duration`` s of trajectory time (a slowed arm takes ``1 / f`` of it on the clock, at
    most ten minutes are waited)."""
    clock = min(duration / max(host.arm.speed_scaling(), 0.1), 600.0)
    try:
        q, _ = host.wait_at_rest(timeout=max(20.0, clock + 5.0), keep=executed)
        return q
    except ExecutionError:
        return None


def back_home(host: Host, executed: list, duration: float, q_home: Array,
              params: PourParameters) -> None:
    """The transport back to ``q_home`` (6,) once the braked arm is at rest."""
    q_now = wait_until_at_rest(host, executed, duration)
    if q_now is None or np.abs(q_now - q_home).max() < 1e-4:
        return
    try:
        back = host.pourer.return_path(q_now, q_home, params)
        host.arm.send(back.joint_trajectory(), 0.0)
    except (PlanningError, TrajectoryRefused) as err:
        host._progress(f'no way back from the approach: {err}')
        return
    wait_until_at_rest(host, executed, duration)


def wait_for_the_driver(host: Host, gone: Callable[[], bool], held: Callable[[], bool],
                        until: float) -> bool:
    """Wait (until clock ``until`` s) while the driver is ``gone`` or ``held`` (the arm may
    not move: a protective stop, its program stopped; or its joint states not yet back);
    whether it came back. Nothing is sent meanwhile."""
    stopped = host.arm.stopped()
    host._progress((f'the arm is stopped ({stopped}): waiting until that is cleared'
                    if stopped else 'the arm driver is gone: waiting for it to return') +
                   ', then the bottle is brought upright from where the arm stands')
    while gone() or held():
        if host.clock.now() > until:
            stopped = host.arm.stopped()
            host._progress(f'the arm stayed stopped ({stopped})' if stopped else
                           'the arm driver did not return')
            return False
        host.clock.sleep(0.1)
    return True


def upright_from_where_it_stands(host: Host, executed: list, loop: Loop, stop: float) -> None:
    """A returned driver's first motion: the way upright from where the arm stands, joining
    the plan's retreat (``stop``: s of the plan where the pour was stopped, inf: never)."""
    q_now = wait_until_at_rest(host, executed, loop.spline.end)
    if q_now is None:
        return
    still = np.zeros(6)
    via = loop.via_state(stop, forward=False)
    way = upright_cut((q_now, still, still), via, loop.retreat.q[0], loop.retreat,
                      loop.limits)
    if not loop.collision_free(way.q):
        host._progress('the way upright from where the arm stands would collide: it is '
                       'left to the operator')
        return
    # a driver just back may not hear its first goal (its connections are still being
    # made): sent again until it says it runs it
    arm, clock = host.arm, host.clock
    for _ in range(10):
        try:
            arm.check(way.joint_trajectory(), (q_now, still, still))
            arm.send(way.joint_trajectory(), 0.0)
        except TrajectoryRefused as err:
            host._progress(f'the way upright was refused: {err}')
            return
        waited = clock.now()
        while arm.goal().state == 'pending' and clock.now() - waited < 1.0:
            clock.sleep(0.05)
        if arm.goal().state != 'pending':
            break
        host._progress('the returned driver did not take the way upright yet; again')
    host._progress('the driver is back: bringing the bottle upright from where the arm '
                   'stood')
    clock.sleep(0.2)
    wait_until_at_rest(host, executed, loop.spline.end)


def measure(host: Host, failed: set[str], fill: float, tare: float
            ) -> tuple[float, str, float, str]:
    """poured (kg) and by which sensor, spilled (kg; nan unknown), notes: by the inputs
    that did not fail, the bottle's ``fill`` kg and the scale's ``tare`` kg before the
    pour."""
    notes = []
    scale_value = wrist_fill = noise = math.nan
    if 'scale' not in failed:
        try:
            scale_value = host.read_scale()[0] - tare
        except RequestRefused as err:
            notes.append(f'not weighed on the scale: {err}')
    if 'wrist' not in failed:
        try:
            wrist_fill, noise = host.weigh_noise()
        except (RequestRefused, ValueError) as err:
            notes.append(f'the bottle not weighed: {err}')
    poured, by, spilled, note = weighed(scale_value, fill - wrist_fill, noise)
    notes += [note] if note else []
    return poured, by, spilled, '; '.join(notes)
