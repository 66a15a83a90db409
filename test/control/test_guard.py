"""The pour's guard: a stall of this process does not count against the inputs' deadlines."""
import math

import numpy as np

from tams_pour.control.guard import PourGuard, Topics
from tams_pour.control.watchdog import WatchParameters

JOINTS = [f'joint{k}' for k in range(6)]


def guard():
    """Deadlines at the shipped floors: scale 0.4 s (10 Hz), wrist and joint states 0.25 s,
    the driver 1 s; every input fresh at 0 s."""
    g = PourGuard(WatchParameters(), Topics(), (0.1, 0.01, 0.008), tare=0.0,
                  scale_lag=0.25, k_min=0.5, joint_names=JOINTS, turned=lambda stamp: 0.0)
    for name in ('scale', 'wrist', 'joint_states'):
        g.newest[name] = 0.0
    return g


def deadline_fault(g, now, heartbeat=0.0):
    return g.check(now, heartbeat, None, lambda stamp: np.zeros(6))


def test_a_stall_of_this_process_does_not_make_the_inputs_late():
    g = guard()
    assert not g.cycle(0.1, 0.008)                          # a normal cycle is no stall
    # this process did not run from 0.1 to 0.4 s; the joint states' backlog is still unread
    assert g.cycle(0.4, 0.3)
    for name in ('scale', 'wrist'):
        g.newest[name] = 0.395                              # read; the joint states not yet
    assert deadline_fault(g, 0.41, heartbeat=0.4) is None   # 0.11 s of running time
    # the joint states stay silent: late once silent for 0.25 s of the time this ran
    assert deadline_fault(g, 0.53, heartbeat=0.5) is None
    g.newest['scale'] = g.newest['wrist'] = 0.56
    fault = deadline_fault(g, 0.56, heartbeat=0.55)
    assert fault is not None and fault.input == 'joint_states'
    assert 'no reading for 0.56 s (0.30 s of it this server stalled)' in fault.text, fault.text
    assert g.failed(0.56, 0.55) == ['joint_states']


def test_without_a_stall_the_deadline_is_the_readings_age():
    g = guard()
    for k in range(1, 33):
        assert not g.cycle(k * 0.008, 0.008)
    g.newest['scale'] = g.newest['wrist'] = 0.26
    fault = deadline_fault(g, 0.26, heartbeat=0.26)
    assert fault.input == 'joint_states' and '(deadline 0.25 s)' in fault.text
    assert 'stalled' not in fault.text


def test_a_stall_before_the_newest_reading_excuses_nothing():
    g = guard()
    assert g.cycle(0.3, 0.3)                               # a stall from 0 to 0.3 s
    g.newest['joint_states'] = 0.31
    g.newest['scale'] = g.newest['wrist'] = 0.57
    fault = deadline_fault(g, 0.57, heartbeat=0.57)
    assert fault.input == 'joint_states' and 'stalled' not in fault.text
    assert math.isclose(g._stalled_since(0.31), 0.0)
