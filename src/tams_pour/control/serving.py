"""A serve's orders before anything moves, and the bottle in the hand after a pick (the
bartender, thesis 6.1, 6.9; the ``/serve`` action is :mod:`tams_pour.ros.serve_service`).

:func:`resolve_orders` turns every order into the slot whose bottle serves it and refuses the
whole serve, naming the order and the reason, when one cannot be served: an unknown slot or
liquid, a slot holding another liquid than asked, a bad amount or type (or one no recorded
motion pours), more than the bottle
holds, or more into a glass than the glass holds. :func:`weighed_fill` checks by the wrist
sensor's weight that the hand holds the slot's bottle and says how full it is. Masses in kg.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cell.config import GlassConfig
from ..cell.rack import Rack, RackSlot
from ..errors import RequestRefused
from ..geometry.transforms import Array
from ..liquid.kernels import GRAVITY
from .adaptation import POUR_TYPES

__all__ = ['Order', 'resolve_orders', 'weighed_fill', 'WEIGHT_TOLERANCE']

#: kg: how far the held weight may lie outside an empty to a full bottle of the slot's type
#: (the wrist sensor's noise and zero drift over a serve)
WEIGHT_TOLERANCE = 0.03


@dataclass(frozen=True)
class Order:
    """One order of a serve: ``amount`` kg of ``liquid`` from the bottle in slot ``bottle``
    ('' either: the other decides) into the glass ``glass_frame`` ('' the cell's)."""

    glass_frame: str
    bottle: str
    liquid: str
    amount: float
    kind: str


def resolve_orders(orders: list[Order], rack: Rack, glasses: dict[str, GlassConfig],
                   kinds: set[str] | None = None) -> list[RackSlot]:
    """The slot serving each order, in order; raises RequestRefused naming the first order
    that cannot be served and why. ``glasses``: the glasses that can be served, by frame;
    ``kinds``: the pour types with a valid recorded motion (None: every type)."""
    if not orders:
        raise RequestRefused('no orders')
    slots = []
    poured: dict[str, float] = {}
    for k, order in enumerate(orders):
        where = f'order {k}'
        if not (math.isfinite(order.amount) and order.amount > 0):
            raise RequestRefused(f'{where}: the amount must be > 0 g, got '
                                 f'{order.amount * 1000:g} g')
        if order.kind not in POUR_TYPES:
            raise RequestRefused(f'{where}: type {order.kind!r} is not one of '
                                 f'{", ".join(POUR_TYPES)}')
        if kinds is not None and order.kind not in kinds:
            raise RequestRefused(f'{where}: there is no valid motion of type {order.kind!r} '
                                 f'(recorded: {", ".join(sorted(kinds)) or "none"})')
        if order.glass_frame not in glasses:
            raise RequestRefused(f'{where}: glass {order.glass_frame!r} cannot be served (the '
                                 f'glasses on a scale: {", ".join(sorted(glasses))})')
        slot = _slot_of(order, rack, where)
        if slot.spout != (order.kind == 'spout'):
            raise RequestRefused(f'{where}: slot {slot.name!r}\'s bottle '
                                 + ('wears a pour spout: it pours type spout only'
                                    if slot.spout else 'has no pour spout for type spout'))
        full = slot.bottle.capacity * slot.liquid.density
        if order.amount > full:
            raise RequestRefused(f'{where}: {order.amount * 1000:.0f} g is more than a full '
                                 f'{slot.bottle.name} bottle holds ({full * 1000:.0f} g of '
                                 f'{slot.liquid.name})')
        glass = glasses[order.glass_frame]
        poured[order.glass_frame] = poured.get(order.glass_frame, 0.0) + \
            order.amount / slot.liquid.density
        if poured[order.glass_frame] > glass.capacity:
            raise RequestRefused(f'{where}: the orders into glass {order.glass_frame!r} come to '
                                 f'{poured[order.glass_frame] * 1e6:.0f} ml so far, more than '
                                 f'it holds ({glass.capacity * 1e6:.0f} ml)')
        slots.append(slot)
    return slots


def _slot_of(order: Order, rack: Rack, where: str) -> RackSlot:
    liquids = sorted({s.liquid.name for s in rack.slots})
    if order.bottle:
        try:
            slot = rack.slot(order.bottle)
        except KeyError as err:
            raise RequestRefused(f'{where}: {err.args[0]}') from err
        if order.liquid and slot.liquid.name != order.liquid:
            raise RequestRefused(f'{where}: slot {slot.name!r} holds {slot.liquid.name}, not '
                                 f'{order.liquid}')
        return slot
    if not order.liquid:
        raise RequestRefused(f'{where}: name a bottle (a slot) or a liquid')
    holding = rack.holding(order.liquid)
    if not holding:
        raise RequestRefused(f'{where}: no bottle in the rack holds {order.liquid} (the rack '
                             f'holds {", ".join(liquids)})')
    return holding[0]


def weighed_fill(forces: Array, slot: RackSlot) -> float:
    """The liquid (kg) in the held bottle from the wrist sensor's forces (k, 3) N at rest
    (zeroed with the hand empty); raises RequestRefused when the weight is not that of the
    slot's bottle, empty to full (none held, or another)."""
    forces = np.asarray(forces, dtype=float)
    if forces.ndim != 2 or forces.shape[1] != 3 or len(forces) == 0:
        raise RequestRefused(f'the wrist sensor gave no readings to weigh the bottle of slot '
                             f'{slot.name!r}')
    mass = float(np.linalg.norm(forces.mean(axis=0)) / GRAVITY)
    empty = slot.bottle.empty_mass
    full = empty + slot.bottle.capacity * slot.liquid.density
    if not empty - WEIGHT_TOLERANCE <= mass <= full + WEIGHT_TOLERANCE:
        raise RequestRefused(f'the hand weighs {mass * 1000:.0f} g, not a {slot.bottle.name} '
                             f'bottle of slot {slot.name!r} ({empty * 1000:.0f} g empty to '
                             f'{full * 1000:.0f} g full): none or another bottle was taken')
    return max(mass - empty, 0.0)
