"""The wrist-against-scale rules of control/watchdog.py on made-up readings, without a cell: a
scale reading half the flow is named once 12 g should show (of two sensors the one reading
less, unless the model holds it), and a healthy scale 4 g behind the wrist's view (through ROS
it was 6.2 g at an onset, with nothing on the scale yet) is not."""
import re

import numpy as np
import pytest

from tams_pour.control.watchdog import FlowCrossCheck, WatchParameters
from tams_pour.liquid.model import GRAVITY

TARE = 0.2                       # kg, the glass


def run(shown, flow=0.06, lag=0.0, until=1.5):
    """Pour ``flow`` kg/s from 0 s; the scale at 10 Hz shows ``shown(landed)`` kg of the
    ``landed`` kg; (time s of the first fault or None, the fault, the check)."""
    check = FlowCrossCheck(TARE, lag, WatchParameters())
    for k in range(int(until * 100)):
        t = k * 0.01
        left = flow * t
        check.wrist(t, left)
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


def untuned(lag_spread, share=1.0, flow=0.09, fall=0.2, lag=0.4, rise=1.0, until=1.5):
    """A flow rising to ``flow`` kg/s over ``rise`` s, falling ``fall`` s into a glass whose scale
    lags ``lag`` s and shows ``share`` of it, while the check believes a lag of 0.25 s and the
    model's stream (k = 1) carries 1/1.69 of what is in flight: an untuned plant 30 % off in
    its discharge, viscosity and lag. (the first fault or None, the check)."""
    check = FlowCrossCheck(TARE, 0.25, WatchParameters(), lag_spread)
    dt, steps = 0.01, int(until * 100)
    left = np.cumsum([flow * min(k * dt / rise, 1.0) * dt for k in range(steps)])
    seen = 0.0
    for k in range(steps):
        t = k * dt
        landed = left[k - int(round(fall / dt))] if t >= fall else 0.0
        seen += (1.0 - np.exp(-dt / lag)) * (landed - seen)
        check.wrist(t, left[k])
        check.advance(t, (left[k] - landed) / 1.69)
        if k % 10 == 0:
            fault = check.scale(t, TARE + share * seen, (seen, seen))
            if fault is not None:
                return fault, check
    return None, check


def test_an_untuned_scale_slower_than_believed_is_within_the_lag_s_spread():
    """A scale lagging 0.4 s, believed 0.25 s (two of an untuned lag's spreads slower), with
    more in flight than the model says: by the believed lag it shows 68 % of what should show,
    3 points above the low rule's 65 % (in process an untuned plant's healthy pour, its lag
    0.325 s, went under it and was ended 46.5 g short). Told the lag is 30 % uncertain (the
    learning's spread), the check compares with the slowest lag within two spreads: the scale
    shows 90 %; a scale showing half is still named."""
    fault, believed = untuned(lag_spread=0.0)
    assert fault is None and 0.65 < believed.lowest_share < 0.7
    fault, spread = untuned(lag_spread=0.075)
    assert fault is None and 0.85 < spread.lowest_share < 1.0
    fault, _ = untuned(lag_spread=0.075, share=0.5)
    assert fault is not None and fault.input == 'scale', fault
    assert 'the scale\'s lag 0.100-0.400 s' in fault.text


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
        check = FlowCrossCheck(TARE, 0.0, WatchParameters())
        for k in range(150):
            t, left = k * 0.01, 0.05 * k * 0.01
            check.wrist(t, left)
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
    check = FlowCrossCheck(TARE, 0.0, WatchParameters())
    assert check.view_time is None
    for k in range(50):
        check.wrist(k * 0.01, 0.0)
    # the readings of the last 0.1 s (0.39 or 0.40 ... 0.49 s): their mean stamp, 0.045 s
    # behind the newest
    assert check.view_time == pytest.approx(0.4425, abs=0.003)


def turning(bias, flow_from, shown, watch, until=1.2):
    """The bottle (1 kg) turns 100 deg in 1 s in the sensor's frame, pouring 50 g/s from
    ``flow_from`` s, the wrist's force biased by ``bias`` (3,) N; the scale shows
    ``shown(left)`` kg; the model says what truly left. (time s of the first fault or None,
    the fault, the check)."""
    def up(angle):                       # gravity's direction in the sensor's frame
        return np.array([np.sin(angle), 0.0, -np.cos(angle)])
    mass = 1.0
    rest = mass * GRAVITY + up(0.0) @ bias        # N, the norm of the force at rest
    check = FlowCrossCheck(TARE, 0.0, watch)
    for k in range(int(until * 100)):
        t = k * 0.01
        angle = np.radians(100.0) * min(t, 1.0)
        left = 0.05 * max(t - flow_from, 0.0)
        weight = float(np.linalg.norm((mass - left) * GRAVITY * up(angle) + bias))
        check.wrist(t, (rest - weight) / GRAVITY)
        check.advance(t, 0.0, turn=float(np.radians(100.0) * min(check.view_time, 1.0)))
        if k % 10 == 0:
            fault = check.scale(t, TARE + shown(left), (left, left))
            if fault is not None:
                return t, fault, check
    return None, None, check


#: a bias the way gravity turns, read as outflow: |u0 - u| 1.53 at 100 deg
WORST = np.array([-np.sin(np.radians(100)), 0.0, np.cos(np.radians(100)) - 1.0])
WORST /= np.linalg.norm(WORST)


def test_a_wrist_bias_turning_with_the_sensor_is_not_a_fault():
    # 0.06 N the way gravity turns reads 9.4 g leaving by 100 deg with nothing flowing:
    # beyond 6 g and 15 %, a fault before the turn was allowed for (the rule of 2026-12-23)
    watch = WatchParameters(wrist_bias=0.06)
    t, fault, check = turning(0.06 * WORST, 2.0, lambda left: left, watch)
    assert fault is None, fault.text
    assert check.widest == pytest.approx(0.06 * 1.53 / GRAVITY, abs=0.001)
    t, fault, _ = turning(0.06 * WORST, 2.0, lambda left: left,
                          WatchParameters(wrist_bias=0.0))
    assert fault is not None and fault.input == 'wrist', t


def test_a_stream_beside_the_glass_is_still_named_while_the_sensor_turns():
    # the flow from 0.3 s and nothing arrives: the turn's allowance (5.9 g at 100 deg) delays
    # the fault by at most 0.2 s (10 g of the 50 g/s flow)
    times = []
    for bias in (0.0, 0.04):
        t, fault, _ = turning(np.zeros(3), 0.3, lambda left: 0.0,
                              WatchParameters(wrist_bias=bias))
        assert fault is not None and fault.input == 'scale', bias
        times.append(t)
    assert times[1] - times[0] <= 0.2 + 1e-9, times
