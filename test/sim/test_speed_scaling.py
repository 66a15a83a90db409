"""The trajectory time of a scaled controller against the clock."""
import math

import pytest

from tams_pour.sim.speed_scaling import ScaledClock


def test_never_set_it_is_the_clock():
    clock = ScaledClock()
    assert clock.tau(12.5) == 12.5 and clock.factor(3.0) == 1.0
    assert clock.clock_at(14.0, 12.0) == 14.0


def test_a_drop_ramps_and_the_time_is_its_integral():
    clock = ScaledClock(ramp=1.0)
    clock.set(10.0, 0.3)                        # 100 % -> 30 % in 0.7 s
    assert clock.factor(10.35) == pytest.approx(0.65) and clock.rate(10.35) == -1.0
    assert clock.factor(11.0) == pytest.approx(0.3) and clock.rate(11.0) == 0.0
    ramp = 0.7 - 0.5 * 0.7 ** 2                  # trajectory time over the ramp
    assert clock.tau(10.7) == pytest.approx(10.0 + ramp)
    assert clock.tau(12.7) == pytest.approx(10.0 + ramp + 0.6)
    for t in (10.2, 10.7, 12.0):                 # the inverse
        assert clock.clock_at(clock.tau(t), 10.0) == pytest.approx(t)
    clock.set(12.7, 1.0)                         # back up from there
    assert clock.factor(13.05) == pytest.approx(0.65)
    assert clock.tau(20.0) > clock.tau(13.4)


def test_paused_the_time_stands_and_bad_factors_are_refused():
    clock = ScaledClock()
    clock.set(0.0, 0.0)
    assert clock.tau(5.0) == pytest.approx(0.5) and clock.clock_at(0.6, 5.0) == math.inf
    with pytest.raises(ValueError, match='within \\[0, 1\\]'):
        clock.set(6.0, 1.5)
    with pytest.raises(ValueError, match='before the last one'):
        clock.set(-1.0, 0.5)
