"""The wrist-against-scale rules of control/watchdog.py on made-up readings, without a cell: a
scale reading half the flow is named once 12 g should show (of two sensors the one reading
less, unless the model holds it), and a healthy scale 4 g behind the wrist's view (through ROS
it was 6.2 g at an onset, with nothing on the scale yet) is not."""
import re

import numpy as np
import pytest

from tams_pour.control.watchdog import FlowCrossCheck, WatchParameters
from tams_pour.liquid.model import GRAVITY

REST = 10.0                      # N, the bottle at rest
TARE = 0.2                       # kg, the glass


def run(shown, flow=0.06, lag=0.0, until=1.5):
    """Pour ``flow`` kg/s from 0 s; the scale at 10 Hz shows ``shown(landed)`` kg of the
    ``landed`` kg; (time s of the first fault or None, the fault, the check)."""
    check = FlowCrossCheck(REST, TARE, lag, WatchParameters())
    for k in range(int(until * 100)):
        t = k * 0.01
        left = flow * t
        check.wrist(t, np.array([0.0, 0.0, REST - left * GRAVITY]))
        check.advance(t, 0.0)
        if k % 10 == 0:
            fault = check.scale(t, TARE + shown(left, t), (left, left))
            if fault is not None:
                return t, fault, check
    return None, None, check


def test_a_scale_showing_half_is_named_once_12_g_should_show():
    t, fault, _ = run(lambda landed, t: 0.5 * landed, flow=0.05)
    # the wrist's 0.1 s window lags the flow by 0.05 s: at 0.3 s 12.5 g should show and 7.5 g
    # do (a strike), at 0.4 s 17.5 g and 10 g; the rule before (from 15 g, a second reading
    # unless 9 g apart) struck first at 0.4 s and named it at 0.5 s
    assert t == pytest.approx(0.4), t
    assert fault.input == 'scale' and 'disagree' in fault.text


def test_a_healthy_scale_late_at_the_onset_is_not_a_fault():
    # 7 g behind the truth, 4 g behind the wrist's view (3 g behind it at 60 g/s)
    t, fault, check = run(lambda landed, t: max(landed - 0.007, 0.0))
    assert fault is None, fault.text
    assert check.lowest_share > 0.65 and check.widest == pytest.approx(0.004, abs=0.001)


def test_the_margins_say_how_close_the_rules_came():
    _, _, check = run(lambda landed, t: 0.9 * landed)
    text = check.margins()
    share = int(re.search(r'showed at least (\d+)% of it', text).group(1))
    assert 90 <= share <= 95 and 'the rule: 65%' in text, text


def test_the_sensor_reading_less_is_named_unless_the_model_holds_it():
    # a scale showing half: named while the model's span holds both views (at an onset the
    # model's timing alone is worth 5 g)
    _, fault, _ = run(lambda landed, t: 0.5 * landed, flow=0.05)
    assert fault.input == 'scale', fault.text

    def narrow(shown):                  # a model sure of what the scale shows
        check = FlowCrossCheck(REST, TARE, 0.0, WatchParameters())
        for k in range(150):
            t, left = k * 0.01, 0.05 * k * 0.01
            check.wrist(t, np.array([0.0, 0.0, REST - left * GRAVITY]))
            check.advance(t, 0.0)
            if k % 10 == 0:
                fault = check.scale(t, TARE + 0.5 * left, (shown(left), shown(left)))
                if fault is not None:
                    return fault
    # the model says the scale is right and the wrist is not: the wrist is named
    assert narrow(lambda left: 0.5 * left).input == 'wrist'
    # the model says the wrist is right: the scale, reading less
    assert narrow(lambda left: left).input == 'scale'


def test_the_wrist_view_is_as_old_as_its_window_centre():
    check = FlowCrossCheck(REST, TARE, 0.0, WatchParameters())
    assert check.view_time is None
    for k in range(50):
        check.wrist(k * 0.01, np.array([0.0, 0.0, REST]))
    # the readings of the last 0.1 s (0.39 or 0.40 ... 0.49 s): their mean stamp, 0.045 s
    # behind the newest
    assert check.view_time == pytest.approx(0.4425, abs=0.003)
