"""A serve's orders checked before anything moves, and the held bottle weighed
(control/serving.py), without ROS."""
import math

import numpy as np
import pytest

from tams_pour.cell.rack import load_rack
from tams_pour.control.serving import Order, resolve_orders, weighed_fill
from tams_pour.errors import RequestRefused
from tams_pour.liquid.kernels import GRAVITY


@pytest.fixture(scope='module')
def rack(cell):
    return load_rack(cell)


@pytest.fixture(scope='module')
def glasses(cell):
    return {'': cell.glass, 'glass': cell.glass}


def test_orders_name_a_slot_or_a_liquid(rack, glasses):
    slots = resolve_orders([Order('', 'front', '', 0.06, 'normal'),
                            Order('glass', '', 'simple_syrup', 0.04, 'slow'),
                            Order('', 'back', 'simple_syrup', 0.02, 'high')], rack, glasses)
    assert [s.name for s in slots] == ['front', 'back', 'back']


@pytest.mark.parametrize('order, reason', [
    (Order('', 'middle', '', 0.05, 'normal'), "order 1: no slot 'middle' in the rack"),
    (Order('', '', 'gin', 0.05, 'normal'), 'order 1: no bottle in the rack holds gin '
                                           r'\(the rack holds simple_syrup, water\)'),
    (Order('', 'front', 'milk', 0.05, 'normal'), "order 1: slot 'front' holds water, not milk"),
    (Order('', 'front', '', 0.0, 'normal'), 'order 1: the amount must be > 0 g'),
    (Order('', 'front', '', math.nan, 'normal'), 'order 1: the amount must be > 0 g'),
    (Order('', 'front', '', 0.05, 'fast'), "order 1: type 'fast' is not one of normal, high"),
    (Order('glass_7', 'front', '', 0.05, 'normal'), "order 1: glass 'glass_7' cannot be served"),
    (Order('', '', '', 0.05, 'normal'), 'order 1: name a bottle'),
    (Order('', 'back', '', 0.05, 'spout'), "order 1: slot 'back''s bottle has no pour spout"),
    (Order('', 'front', '', 0.9, 'normal'), 'order 1: 900 g is more than a full water_075 '
                                            r'bottle holds \(748 g of water\)'),
])
def test_a_bad_order_refuses_the_serve_naming_it(rack, glasses, order, reason):
    with pytest.raises(RequestRefused, match=reason):
        resolve_orders([Order('', 'front', '', 0.05, 'normal'), order], rack, glasses)


def test_an_order_of_a_type_no_recorded_motion_pours_is_refused(rack, glasses):
    orders = [Order('', 'front', '', 0.05, 'normal'), Order('', 'back', '', 0.03, 'slow')]
    resolve_orders(orders, rack, glasses, {'normal', 'slow'})
    with pytest.raises(RequestRefused, match="order 1: there is no valid motion of type 'slow' "
                                             r"\(recorded: high, normal\)"):
        resolve_orders(orders, rack, glasses, {'normal', 'high'})


def test_orders_into_one_glass_may_not_overflow_it(rack, glasses, cell):
    capacity = cell.glass.capacity * 998.0            # kg of water to the rim
    half = capacity / 2 * 0.9
    resolve_orders([Order('', 'front', '', half, 'normal')] * 2, rack, glasses)
    with pytest.raises(RequestRefused, match=r"order 2: the orders into glass '' come to "
                                             r"[0-9]+ ml so far, more than it holds"):
        resolve_orders([Order('', 'front', '', half, 'normal')] * 3, rack, glasses)


def test_the_held_weight_gives_the_fill_or_names_the_wrong_bottle(rack):
    slot = rack.slot('front')
    weight = (slot.bottle.empty_mass + 0.4321) * GRAVITY
    forces = np.tile([0.0, 0.0, -weight], (10, 1)) + [0.01, -0.01, 0.0]
    assert weighed_fill(forces, slot) == pytest.approx(0.4321, abs=1e-3)
    with pytest.raises(RequestRefused, match="the hand weighs 0 g, not a water_075 bottle of "
                                             "slot 'front' .126 g empty to 874 g full"):
        weighed_fill(np.zeros((10, 3)), slot)
    with pytest.raises(RequestRefused, match='the hand weighs 1500 g'):
        weighed_fill(np.tile([0.0, 0.0, -1.5 * GRAVITY], (5, 1)), slot)
    with pytest.raises(RequestRefused, match='no readings'):
        weighed_fill(np.zeros((0, 3)), slot)
