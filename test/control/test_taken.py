"""When a periodic sensor took its readings, from their arrivals (control/taken.py)."""
import numpy as np
import pytest

from tams_pour.control.taken import TakenTimes


def arrivals(taken, median=0.003, seed=0):
    """Delays drawn as measured through ROS (median 3 ms, a tail to 60 ms)."""
    rng = np.random.default_rng(seed)
    delays = np.minimum(median * np.exp(0.66 * rng.standard_normal(len(taken))), 0.06)
    return taken + delays


def test_readings_late_by_a_varying_delay_get_the_times_they_were_taken():
    """A scale 0.3 % slower than its nominal 10 Hz, silent for five readings: each reading's
    time within 2.5 ms of when it was taken (1 ms at the median: the least delay), where its
    arrival was up to tens of ms late."""
    counts = np.r_[np.arange(60), np.arange(65, 150)]
    taken = 12.0 + counts * 0.1003
    arrived = arrivals(taken)
    arrived[30] += 0.04                          # one held up longer still
    times = TakenTimes(0.1)
    estimate = np.array([times.taken(a) for a in arrived])
    late = (arrived - taken)[20:]
    error = (estimate - taken)[20:]              # once the hull has two seconds of readings
    assert late.max() > 0.04 and np.median(late) > 0.002
    assert np.abs(error).max() < 0.0025 and np.median(np.abs(error)) < 0.001, error


def test_a_reading_never_moves_later_nor_by_more_than_half_a_period():
    """A sensor off its rate (a burst, then a pause): no time moves later than its arrival or
    earlier than half a period before it."""
    arrived = np.cumsum(np.r_[np.full(20, 0.1), np.full(5, 0.02), 0.5, np.full(20, 0.1)])
    times = TakenTimes(0.1)
    estimate = np.array([times.taken(a) for a in arrived])
    moved = arrived - estimate
    assert np.all(moved >= -1e-12) and np.all(moved <= 0.05 + 1e-12)


def test_a_bad_period_is_refused():
    with pytest.raises(ValueError, match='period > 0'):
        TakenTimes(0.0)
