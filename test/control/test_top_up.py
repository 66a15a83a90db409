"""An untuned bottle's request in two motions: aimed short, topped up on what the first taught,
judged as one request; a tuned one in one motion, topped up only where it fell short."""
import dataclasses

import pytest

from tams_pour.control.amount import AmountOutcome
from tams_pour.control.controller import ControlParameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.control.top_up import (
    FIRST_SHARE,
    MOST_MOTIONS,
    combined,
    first_aim,
    remainder,
    topped_up,
)

REQUEST = AmountRequest(0.1, 'normal')


def motion(poured, **extra):
    return AmountOutcome(False, f'{poured * 1000:.1f} g', poured=poured, poured_by='scale',
                         fill=0.4, **extra)


def test_only_an_untuned_closed_loop_request_is_aimed_short():
    assert first_aim(REQUEST, ControlParameters(flow_spread=0.3)).amount == \
        pytest.approx(FIRST_SHARE * 0.1)
    assert first_aim(REQUEST, ControlParameters(flow_spread=0.05)) is REQUEST
    open_loop = dataclasses.replace(REQUEST, open_loop=True)
    assert first_aim(open_loop, ControlParameters(flow_spread=0.3)) is open_loop


def test_the_rest_is_poured_only_after_a_clean_motion_that_left_more_than_the_tolerance():
    assert remainder(REQUEST, [motion(0.07)], 0.003).amount == pytest.approx(0.03)
    assert remainder(REQUEST, [motion(0.05), motion(0.03)], 0.003).amount == \
        pytest.approx(0.02)                                  # both ran out: a third
    assert remainder(REQUEST, [motion(0.098)], 0.003) is None            # close enough
    assert remainder(REQUEST, [motion(0.11)], 0.003) is None             # over: nothing to add
    assert remainder(REQUEST, [motion(0.01)] * MOST_MOTIONS, 0.003) is None
    for bad in (dict(fault='scale'), dict(canceled=True), dict(final=False)):
        assert remainder(REQUEST, [motion(0.05, **bad)], 0.003) is None, bad
    assert remainder(REQUEST, [dataclasses.replace(motion(0.05), poured_by='wrist')],
                     0.003) is None


def test_the_motions_are_judged_as_the_request():
    done = combined(REQUEST, [motion(0.078), motion(0.0215, spilled=1e-5)], 0.003)
    assert done.success and done.poured == pytest.approx(0.0995)
    assert done.spilled == pytest.approx(1e-5) and done.fill == 0.4
    assert 'in 2 motions' in done.reason and 'motion 2: 21.5 g' in done.reason
    over = combined(REQUEST, [motion(0.106)], 0.003)        # the first alone went over
    assert not over.success and '+6.0 g' in over.reason
    faulted = combined(REQUEST, [motion(0.05, fault='scale')], 0.003)
    assert not faulted.success and faulted.fault == 'scale'


def test_an_untuned_request_is_topped_up_on_what_each_motion_taught():
    calls = []

    def pouring(share):
        """A motion that pours ``share`` of what it is asked for."""
        def pour(wanted, believed, before):
            calls.append((wanted.amount, believed.flow_spread, before))
            return motion(wanted.amount * share)
        return pour
    learned = ControlParameters(flow_spread=0.05)
    tuned = topped_up(REQUEST, learned, 0.003, pouring(1.0), lambda: learned)
    assert calls == [(0.1, 0.05, None)] and tuned.poured == pytest.approx(0.1)
    assert tuned.reason == '100.0 g'                 # one motion: its own outcome
    calls.clear()
    over = topped_up(REQUEST, learned, 0.003, pouring(1.2), lambda: learned)
    assert len(calls) == 1 and over.poured == pytest.approx(0.12)
    calls.clear()
    done = topped_up(REQUEST, ControlParameters(flow_spread=0.3), 0.003, pouring(0.5),
                     lambda: learned)
    assert [round(a, 4) for a, _, _ in calls] == [0.08, 0.06, 0.03]       # each runs out
    assert [s for _, s, _ in calls] == [0.3, 0.05, 0.05]         # the next on what it taught
    assert [len(b) for _, _, b in calls] == [0, 1, 2]
    assert len(calls) == MOST_MOTIONS and done.poured == pytest.approx(0.085)
    calls.clear()
    stopped = topped_up(REQUEST, ControlParameters(flow_spread=0.3), 0.003, pouring(0.5),
                        lambda: learned, cancelled=lambda: True)
    assert len(calls) == 1 and stopped.canceled and not stopped.success
    assert stopped.reason.startswith('canceled before the top-up')


def test_a_tuned_request_that_fell_short_is_topped_up():
    """A learned bottle 11 g short (its discharge learned from one pour): the rest is poured,
    the first motion asked for the whole amount and told it may be the only one (``before``
    None), the next ones told the motions before them."""
    calls = []
    learned = ControlParameters(flow_spread=0.05)

    def pour(wanted, believed, before):
        calls.append((round(wanted.amount, 5), before and [o.reason for o in before]))
        return motion(wanted.amount * (0.89 if before is None else 1.0))
    done = topped_up(REQUEST, learned, 0.003, pour, lambda: learned)
    assert calls == [(0.1, None), (0.011, ['89.0 g'])]
    assert done.poured == pytest.approx(0.1) and done.success
    assert 'in 2 motions (the first, asked for the whole amount, fell short)' in done.reason
