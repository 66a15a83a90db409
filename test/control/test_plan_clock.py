"""The plan's time on a speed-scaled arm: the identity at full speed, a held factor, and a
factor on the move anticipated on its ramp (falling to the cell's slow-down, rising to 1)."""
import numpy as np
import pytest

from tams_pour.control.plan_clock import PlanClock


def ramped(start, rate, until, slowest=0.3, step=0.008):
    """A clock fed a factor from ``start`` moving at ``rate`` per s, once a cycle, for
    ``until`` s."""
    clock = PlanClock(slowest)
    for t in np.arange(0.0, until + 1e-9, step):
        clock.set(float(t), start + rate * t)
    return clock


def test_never_changed_it_is_the_identity():
    clock = PlanClock()
    clock.set(0.0, 1.0)
    clock.set(0.5, 1.0)
    assert clock.rate == 0 and clock.at(2.0) == 2.0
    assert clock.plan_after(0.7) == 0.7 and clock.clock_after(0.7) == 0.7


def test_a_falling_factor_is_anticipated_down_to_the_slow_down_and_held_there():
    clock = ramped(0.9, -1.0, 0.1)                 # at 0.804, falling 1 per s
    f0 = clock.factor
    assert f0 == pytest.approx(0.804) and clock.rate == pytest.approx(-1.0)
    # the ramp to 0.3 takes f0 - 0.3 s and covers f0 u - u^2 / 2 of plan, then 0.3 a s
    u = f0 - 0.3
    span = f0 * u - 0.5 * u ** 2 + 0.3 * (1.0 - u)
    assert clock.plan_after(1.0) == pytest.approx(span)
    assert clock.clock_after(span) == pytest.approx(1.0)
    assert np.allclose(clock.clock_after(clock.plan_after(np.array([0.1, 0.6, 3.0]))),
                       [0.1, 0.6, 3.0])
    # held at the present factor the same span would come sooner: the cut earlier
    assert clock.seconds(span) < 1.0


def test_a_rising_factor_is_anticipated_up_to_full_speed():
    clock = ramped(0.4, 1.0, 0.1)                  # at 0.496, rising
    u = 1.0 - clock.factor
    assert clock.plan_after(1.0) == pytest.approx(clock.factor * u + 0.5 * u ** 2 + (1 - u))
    assert clock.clock_after(clock.plan_after(1.0)) == pytest.approx(1.0)


def test_a_jittering_factor_counts_as_held():
    clock = PlanClock()
    for k, f in enumerate([1.0, 0.9999, 1.0, 0.9998]):
        clock.set(k * 0.008, f)
    assert clock.rate == 0.0
