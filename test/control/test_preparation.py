"""The one check of an amount to pour (control/preparation.check_amount), for /pourAmount's
measured fill and /pourHumanly's initial amount alike: grams in its reasons, kg in its
arguments."""
import math

import pytest

from tams_pour.control.preparation import AmountRequest, check_amount, check_form, check_request
from tams_pour.errors import RequestRefused


def test_an_amount_that_fits_passes():
    check_amount(0.05, 0.6, 0.388, known_by='the initial amount', bottle_capacity=0.75)
    check_request(AmountRequest(0.08), 0.45, 0.3, {})


@pytest.mark.parametrize('amount, in_bottle, reason', [
    (5.0, 10.0, 'the initial amount 10000 g is more than the bottle can hold (750 g)'),
    (0.6, 0.1, '600 g is more than the bottle holds now (100 g the initial amount)'),
    (0.45, 0.7, '450 g is more than the glass takes (388 g of room left)'),
    (0.0, 0.1, 'amount must be a positive number of grams, got 0'),
    (math.nan, 0.1, 'amount must be a positive number of grams, got nan'),
    (0.05, -0.1, "the bottle's amount (the initial amount) must be a positive number of "
                 "grams, got -100"),
])
def test_the_reason_names_the_input_in_grams(amount, in_bottle, reason):
    with pytest.raises(RequestRefused) as err:
        check_amount(amount, in_bottle, 0.388, known_by='the initial amount',
                     bottle_capacity=0.75)
    assert str(err.value) == reason


def test_a_request_names_the_measured_fill():
    with pytest.raises(RequestRefused, match=r'^600 g is more than the bottle holds now '
                                             r'\(450 g measured\)$'):
        check_request(AmountRequest(0.6), 0.45, 0.3, {})
    with pytest.raises(RequestRefused, match='unknown pouring type'):
        check_request(AmountRequest(0.05, 'sideways'), 0.45, 0.3, {})


def test_a_goal_of_the_wrong_form_is_refused_before_anything_is_weighed():
    """Type, amount and motion need no weighing: refused with the same reasons as after it."""
    for request, because in ((AmountRequest(0.05, 'sideways'), 'unknown pouring type'),
                             (AmountRequest(float('nan')), 'positive number'),
                             (AmountRequest(0.0), 'positive number of grams'),
                             (AmountRequest(0.05, motion_id=7), 'unknown motion id 7'),
                             (AmountRequest(0.05, motion_id=-3), 'motion_id must be -1')):
        with pytest.raises(RequestRefused, match=because):
            check_form(request, {})
    check_form(AmountRequest(5.0), {})          # more than any bottle: known only when weighed
