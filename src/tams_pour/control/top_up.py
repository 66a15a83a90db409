"""A bottle the controller was never tuned for: aim short, learn, pour the rest.

The first pour of a new bottle or liquid runs on values that may be 30 % off: the fill is
weighed against an empty mass that may be 40 g off, the scale's lag and the discharge are the
controller's. Its flow factor adapts, but the first grams decide the cut of a fast pour, and
an empty mass off makes the motion, adapted for the weighed fill, run out before the amount.
A person pouring from a bottle they do not know pours a little less and tops up; so does the
server. Where the values are untuned (the learned flow spread at least
:data:`UNTUNED_FROM`), the first motion is asked for :data:`FIRST_SHARE` of the amount; its
record teaches the learned values (:mod:`tams_pour.control.learning`), and a second motion, on
them, pours what is missing when that is more than the tolerance (and a third, where the
second ran out too). A pour cannot be undone, so
the share keeps the first motion short of the amount by more than it misses on such a plant
(up to 17 % over in the untuned tables). Tuned and learned bottles are asked for the whole
amount in one motion; where that motion ends short by more than the tolerance (a learned
bottle 11 g short through ROS, its discharge learned from one pour), the rest is topped up in
the same way, as a person would: a short pour can be mended, an over-pour cannot.

The request's outcome is the sum of its motions, judged against the amount asked for; a
fault or cancel in any ends the request there. A request in one motion is that motion's
outcome.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

from .amount import AmountOutcome
from .controller import ControlParameters
from .preparation import AmountRequest

__all__ = ['FIRST_SHARE', 'UNTUNED_FROM', 'MOST_MOTIONS', 'first_aim', 'remainder',
           'combined', 'topped_up']

#: one motion toward a request: (the request, the values to pour it with, the motions toward
#: the whole request before it, None where the request is poured alone) -> its outcome
Motion = Callable[[AmountRequest, ControlParameters, 'list[AmountOutcome] | None'],
                  AmountOutcome]

#: the share of the amount an untuned bottle's first motion is asked for
FIRST_SHARE = 0.8
#: a flow spread from which the controller's values count as untuned
UNTUNED_FROM = 0.15
#: motions a request may take (a motion adapted for a fill weighed 40 g off may run out before
#: its amount; the next, on what it taught, pours on)
MOST_MOTIONS = 3


def first_aim(request: AmountRequest, control: ControlParameters) -> AmountRequest:
    """What the first motion is asked for: :data:`FIRST_SHARE` of the amount where
    ``control`` is untuned (and the loop closed), else the request itself."""
    if request.open_loop or control.flow_spread < UNTUNED_FROM:
        return request
    return dataclasses.replace(request, amount=request.amount * FIRST_SHARE)


def remainder(request: AmountRequest, outcomes: list[AmountOutcome],
              tolerance: float) -> AmountRequest | None:
    """The next top-up after ``outcomes`` (the motions toward ``request`` so far): what is
    missing, where it is more than ``tolerance`` kg, the last motion ended cleanly, weighed on
    the glass scale, and fewer than :data:`MOST_MOTIONS` have run."""
    last = outcomes[-1]
    missing = request.amount - sum(o.poured for o in outcomes)
    if (last.fault or last.canceled or last.poured_by != 'scale' or not last.final
            or missing <= tolerance or len(outcomes) >= MOST_MOTIONS):
        return None
    return dataclasses.replace(request, amount=missing)


def combined(request: AmountRequest, outcomes: list[AmountOutcome],
             tolerance: float, aimed_short: bool = True) -> AmountOutcome:
    """The request's outcome from its motions (in order), judged against the amount asked
    for; ``aimed_short``: the first was asked for :data:`FIRST_SHARE` of it (else it fell
    short of the whole amount)."""
    last = outcomes[-1]
    poured = sum(o.poured for o in outcomes)
    spilled = sum(o.spilled for o in outcomes)
    error = poured - request.amount
    clean = not any(o.fault or o.canceled for o in outcomes)
    success = clean and abs(error) <= tolerance and all(o.within_limits for o in outcomes)
    why = (f'untuned: the first asked for {FIRST_SHARE:.0%}' if aimed_short else
           'the first, asked for the whole amount, fell short')
    head = (f'{"poured" if success else "missed: poured"} {poured * 1000:.1f} g of '
            f'{request.amount * 1000:.1f} g ({error * 1000:+.1f} g, tolerance '
            f'{tolerance * 1000:.1f} g) in {len(outcomes)} motion'
            f'{"s" if len(outcomes) > 1 else ""} ({why})')
    reason = head + ''.join(f'; motion {k + 1}: {o.reason}' for k, o in enumerate(outcomes))
    return dataclasses.replace(last, success=success, reason=reason, poured=poured,
                               spilled=spilled, fill=outcomes[0].fill, tolerance=tolerance,
                               within_limits=all(o.within_limits for o in outcomes))


def topped_up(request: AmountRequest, control: ControlParameters, tolerance: float,
              motion: Motion, next_control: Callable[[], ControlParameters],
              cancelled: Callable[[], bool] = lambda: False) -> AmountOutcome:
    """``request`` poured with ``control``'s values: aimed short where they are untuned, in one
    ``motion`` where they are tuned, and topped up while :func:`remainder` says more is due,
    each further motion with ``next_control()`` (what the motions before taught; module
    docstring). The first motion of a tuned request gets ``before`` None (it may be the
    request's only one: its caller reports it unless a top-up is due). A cancel seen between
    motions ends the request there, canceled."""
    aim = first_aim(request, control)
    whole = aim is request
    outcomes: list[AmountOutcome] = []
    wanted: AmountRequest | None = aim
    while wanted is not None:
        if outcomes:
            control = next_control()
        before = None if whole and not outcomes else list(outcomes)
        outcomes.append(motion(wanted, control, before))
        wanted = remainder(request, outcomes, tolerance)
        if wanted is not None and cancelled():
            done = combined(request, outcomes, tolerance, not whole)
            return dataclasses.replace(
                done, success=False, canceled=True,
                reason=f'canceled before the top-up (the arm did not move again); '
                       f'{done.reason}')
    if whole and len(outcomes) == 1:
        return outcomes[0]
    return combined(request, outcomes, tolerance, not whole)
