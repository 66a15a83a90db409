"""The bottle rack: bottles standing in known slots on the table (thesis 6.1: the bartender
takes a bottle from the table and puts it back).

The slots are fixed to the table like the scale, so their places come from
``config/cell.yaml`` (the ``rack`` entry) and not from the camera: a bottle is put back where it
was taken, so nothing moves them between serves, and a slot that holds no bottle is found by
the wrist sensor's weight after the grasp rather than by a tag the bottle would have to wear.
Each slot names its bottle (a type of ``bottles.yaml``), the liquid in it (``liquids.yaml``)
and whether it wears its pour spout: the slot is the bottle's entry in the database. Lengths
in m, in the table-top frame.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..geometry.transforms import Array, rotation_z, transform_from
from .config import CONFIG_DIR, Bottle, Cell, Liquid, load_bottles, load_liquids

__all__ = ['Rack', 'RackSlot', 'load_rack', 'SLOT_CLEARANCE']

#: m, the least gap between two bottles standing in neighbouring slots (the open fingers of
#: the 3-finger gripper reach about 4 cm beyond the bottle they close on)
SLOT_CLEARANCE = 0.06


@dataclass(frozen=True)
class RackSlot:
    """One slot: where its bottle stands and what it is.

    ``table2slot`` (4, 4) is the slot's frame on the table top, z up, at the bottom centre of
    the bottle standing in it.
    """

    name: str
    frame: str
    table2slot: Array
    bottle: Bottle
    liquid: Liquid
    spout: bool = False           # the bottle wears its pour spout (then it pours type spout)

    @property
    def bottle_frame(self) -> str:
        """The tf frame of the bottle that belongs in this slot (its mouth), as the simulated
        cell names it."""
        return f'bottle_{self.name}'

    @property
    def xy(self) -> Array:
        """The slot's centre (2,) in the table-top frame, m."""
        return self.table2slot[:2, 3]

    def table2mouth(self, yaw: float = 0.0) -> Array:
        """The mouth frame (4, 4) of the bottle standing in the slot, turned ``yaw`` rad about
        its axis (the bottle is round: the yaw is the grasp's choice)."""
        return self.table2slot @ transform_from(rotation_z(yaw)[:3, :3],
                                                [0.0, 0.0, self.bottle.height])


@dataclass(frozen=True)
class Rack:
    """The slots, by name in the order of the cell file."""

    frame: str
    table2rack: Array
    slots: tuple[RackSlot, ...]

    def slot(self, name: str) -> RackSlot:
        for slot in self.slots:
            if slot.name == name:
                return slot
        raise KeyError(f'no slot {name!r} in the rack (slots: '
                       f'{", ".join(s.name for s in self.slots)})')

    def holding(self, liquid: str) -> list[RackSlot]:
        """The slots whose bottle holds ``liquid`` (a name of the liquid table)."""
        return [s for s in self.slots if s.liquid.name == liquid]


def load_rack(cell: Cell, bottles_path: str | None = None) -> Rack:
    """The cell's rack (its ``rack`` entry); raises ConfigError naming a bad entry, an unknown
    bottle or liquid, or two slots too close for the gripper. A cell without a rack has an
    empty one."""
    raw = cell.raw.get('rack')
    if raw is None:
        return Rack('rack', np.eye(4), ())
    database = os.path.dirname(bottles_path) if bottles_path else CONFIG_DIR
    bottles = load_bottles(bottles_path)
    liquids = load_liquids(os.path.join(database, 'liquids.yaml'))
    try:
        frame = str(raw['frame'])
        origin = raw.get('origin', {})
        xyz = [float(v) for v in origin.get('xyz', (0.0, 0.0, 0.0))]
        yaw = float(origin.get('rpy', (0.0, 0.0, 0.0))[2])
        table2rack = transform_from(rotation_z(yaw)[:3, :3], xyz)
        slots = []
        for entry in raw['slots']:
            name = str(entry['name'])
            x, y = (float(v) for v in entry['xy'])
            bottle, liquid = str(entry['bottle']), str(entry['liquid'])
            if bottle not in bottles:
                raise ConfigError(f'rack slot {name!r}: bottle {bottle!r} is not in the bottle '
                                  f'table ({", ".join(sorted(bottles))})')
            if liquid not in liquids:
                raise ConfigError(f'rack slot {name!r}: liquid {liquid!r} is not in the liquid '
                                  f'table ({", ".join(sorted(liquids))})')
            spout = bool(entry.get('spout', False))
            if spout and bottles[bottle].spout_length <= 0:
                raise ConfigError(f'rack slot {name!r}: bottle {bottle!r} has no pour spout in '
                                  f'the bottle table')
            slots.append(RackSlot(name, f'{frame}_{name}',
                                  table2rack @ transform_from(np.eye(3), [x, y, 0.0]),
                                  bottles[bottle], liquids[liquid], spout))
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f'rack: missing or bad entry {err}') from err
    _check_spacing(slots)
    _check_on_table(slots, cell)
    return Rack(frame, table2rack, tuple(slots))


def _check_on_table(slots: list[RackSlot], cell: Cell) -> None:
    half = np.array(cell.table.size[:2]) / 2
    for slot in slots:
        if (np.abs(slot.xy) + slot.bottle.body_radius > half).any():
            raise ConfigError(f'rack slot {slot.name!r} at {np.round(slot.xy, 3).tolist()} m: '
                              f'its bottle does not stand on the table top (+-{half[0]:.2f}, '
                              f'+-{half[1]:.2f} m)')


def _check_spacing(slots: list[RackSlot]) -> None:
    names = [s.name for s in slots]
    if len(set(names)) != len(names):
        raise ConfigError(f'rack: slot names must differ, got {names}')
    for k, a in enumerate(slots):
        for b in slots[k + 1:]:
            gap = (math.dist(a.xy, b.xy) - a.bottle.body_radius - b.bottle.body_radius)
            if gap < SLOT_CLEARANCE:
                raise ConfigError(f'rack: slots {a.name!r} and {b.name!r} leave {gap * 1e3:.0f} '
                                  f'mm between their bottles, the gripper needs '
                                  f'{SLOT_CLEARANCE * 1e3:.0f} mm')
