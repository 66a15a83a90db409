"""The pour's time scaling (planning/timing.py): the speed the limits admit, the bound it
gives."""
import numpy as np

from tams_pour.cell.config import ArmLimits
from tams_pour.planning.timing import duration_bound, follow_timeline, max_path_speed


def limits(velocity=1.0, acceleration=3.0, jerk=40.0):
    return ArmLimits(np.full(6, -10.0), np.full(6, 10.0), np.full(6, velocity),
                     np.full(6, acceleration), np.full(6, jerk), np.full(6, 100.0))


def test_path_speed_on_a_line_is_the_velocity_limit():
    d1 = np.tile([0.5, 0, 0, 0, 0, 0], (5, 1))           # 0.5 rad per second of human time
    speed = max_path_speed(d1, np.zeros_like(d1), limits(velocity=2.0))
    assert np.allclose(speed, 4.0, rtol=1e-6)


def test_path_speed_on_a_circle_is_the_centripetal_limit():
    # q1, q2 = r cos s, r sin s at s = 0: q1' = 0, q1'' = -r, so r s'^2 <= a there
    r, a = 0.5, 3.0
    d1 = np.array([[0.0, r, 0, 0, 0, 0]])
    d2 = np.array([[-r, 0.0, 0, 0, 0, 0]])
    speed = max_path_speed(d1, d2, limits(velocity=100.0, acceleration=a))
    assert abs(speed[0] - np.sqrt(a / r)) < 1e-6
    # elsewhere both joints move: (q1'', q2'') is (s'^2, s'') rotated by -s, which must stay in
    # the square |.| <= a/r, so s'^2 can reach a/r (|cos s| + |sin s|) with the right s''
    s = 0.7
    d1 = np.array([[-r * np.sin(s), r * np.cos(s), 0, 0, 0, 0]])
    d2 = np.array([[-r * np.cos(s), -r * np.sin(s), 0, 0, 0, 0]])
    x = max_path_speed(d1, d2, limits(velocity=100.0, acceleration=a))[0] ** 2
    assert abs(x - a / r * (abs(np.cos(s)) + abs(np.sin(s)))) < 1e-6


def test_path_speed_is_the_largest_with_some_admissible_path_acceleration():
    # the definition, checked directly on random paths: at x = s'^2 some s'' keeps every joint
    # within |q' s'' + q'' x| <= a, and 0.1 % faster none does (or the velocity limit binds)
    rng = np.random.default_rng(4)
    d1, d2 = rng.normal(0, 1, (500, 6)), rng.normal(0, 20, (500, 6))
    d1[::5, 3] = 0.0                                   # joints that do not move on the path
    lim = limits(velocity=1.0, acceleration=3.0)
    x = max_path_speed(d1, d2, lim) ** 2

    def gap(x):          # min over joints of the s'' upper ends minus max of the lower ends
        moving = np.abs(d1) > 1e-9
        with np.errstate(divide='ignore', invalid='ignore'):
            low = np.where(moving, (-3.0 - d2 * x[:, None]) / np.abs(d1), -np.inf)
            high = np.where(moving, (3.0 - d2 * x[:, None]) / np.abs(d1), np.inf)
            lo = np.where(d1 < 0, -high, low)
            hi = np.where(d1 < 0, -low, high)
        still = np.where(moving, 0.0, np.abs(d2) * x[:, None] - 3.0).max(axis=1)
        return hi.min(axis=1) - lo.max(axis=1), still
    meets, still = gap(x)
    assert np.all(meets >= -1e-9) and np.all(still <= 1e-9)
    velocity_bound = 1.0 / np.max(d1 ** 2, axis=1)          # |q'| s' <= 1 for every joint
    faster, still = gap(x * 1.001)
    assert np.all((faster < 0) | (still > 0) | (x * 1.001 > velocity_bound))


def test_bound_is_about_the_human_duration_when_the_limits_allow_it():
    s = np.linspace(0.0, 2.0, 201)
    q = np.zeros((201, 6))
    q[:, 0] = 0.2 * s                                        # 0.2 rad/s, limit 1 rad/s
    # from rest to 0.2 rad/s at 3 rad/s^2 and back: 1/30 s of lag, the end slowed by as much
    bound = duration_bound(s, q, limits())
    assert 2.0 < bound < 2.04


def test_bound_is_the_rest_to_rest_time_when_the_human_is_too_fast():
    s = np.linspace(0.0, 2.0, 201)
    q = np.zeros((201, 6))
    q[:, 0] = 2.0 * s                                        # 4 rad at 2 rad/s, limit 1 rad/s
    # 1/3 s up to 1 rad/s, 11/3 rad cruising, 1/3 s down: 13/3 s
    bound = duration_bound(s, q, limits())
    assert abs(bound - 13 / 3) < 0.01
    timed = follow_timeline(s, q, limits())
    assert timed.duration >= bound
    assert np.abs(timed.qd).max() <= 1.0 + 1e-6


def test_bound_stays_a_bound_on_a_jittery_path():
    # capture jitter makes q'' large and the s'' bounds fall steeply with the speed; the passes
    # must not collapse to a standstill there (they once gave an infinite bound)
    s = np.linspace(0.0, 2.0, 481)                           # 240 Hz
    noise = np.random.default_rng(3).normal(0.0, 3e-4, (481, 6))  # rad, sensor noise
    q = np.outer(s, [0.3, -0.2, 0.2, 0.4, 0.5, 0.6]) + noise
    bound = duration_bound(s, q, limits())
    timed = follow_timeline(s, q, limits())
    assert 2.0 < bound <= timed.duration




def test_timing_is_never_ahead_of_the_human_and_within_the_limits():
    # a fast start and a slow middle: the arm falls behind, then catches up, never ahead
    s = np.linspace(0.0, 3.0, 721)                           # 240 Hz
    q = np.zeros((721, 6))
    q[:, 0] = np.where(s < 1.0, 1.5 * s, 1.5 + 0.2 * (s - 1.0))
    q[:, 0] = np.convolve(np.pad(q[:, 0], 30, mode='edge'), np.ones(61) / 61, mode='valid')
    lim = limits(velocity=1.0, acceleration=3.0, jerk=40.0)
    timed = follow_timeline(s, q, lim)
    lag = timed.arrival - s
    assert lag.min() >= -1e-3                                # s, never ahead of the human
    assert lag.max() > 0.2                                   # it did fall behind
    assert lag[-100] < 0.5 * lag.max()                       # and caught up
    assert np.abs(timed.qd).max() <= 1.0 + 1e-6
    assert np.abs(timed.qdd).max() <= 3.0 + 1e-6
    assert np.allclose(timed.qd[[0, -1]], 0.0) and np.allclose(timed.q[-1], q[-1], atol=1e-6)


def test_timing_of_a_line_is_close_to_the_time_optimal_bound():
    s = np.linspace(0.0, 2.0, 481)
    q = np.zeros((481, 6))
    q[:, 0] = 2.0 * s                                        # twice the velocity limit
    timed = follow_timeline(s, q, limits(jerk=400.0))
    bound = duration_bound(s, q, limits())                   # 13/3 s, see above
    # the jerk ramps at start and stop cost a/j each, the averaging window at most 0.2 s
    assert bound <= timed.duration <= bound + 0.25


def test_total_jerk_keeps_every_sample_within_the_jerk_limit():
    from tams_pour.planning.timing import executed_jerk
    s = np.linspace(0.0, 2.0, 481)
    q = np.zeros((481, 6))
    q[:, 5] = 0.8 * np.sin(2 * np.pi * s)                    # a whipping wrist: q''' to 200
    q[:, 0] = 0.3 * s
    lim = limits(velocity=6.0, acceleration=10.0, jerk=40.0)
    total = follow_timeline(s, q, lim, jerk='total')
    assert executed_jerk(total).max() <= 40.0 * (1 + 1e-6)
    scaling = follow_timeline(s, q, lim, jerk='scaling')
    # the path's own jerk at speed is left to the scaling mode: faster, more jerk
    assert scaling.duration < total.duration
    assert executed_jerk(scaling).max() > 40.0


def test_unknown_jerk_scope_is_refused():
    import pytest
    s = np.linspace(0.0, 1.0, 50)
    with pytest.raises(ValueError, match='jerk: expected one of scaling, total'):
        follow_timeline(s, np.zeros((50, 6)), limits(), jerk='none')


def _synthetic_paths():
    """The paths above: a slow line, a too fast one, a jittery one, a fast start and slow
    middle (behind, then catching up), a whipping wrist."""
    s = np.linspace(0.0, 3.0, 721)
    fast_start = np.zeros((721, 6))
    fast_start[:, 0] = np.where(s < 1.0, 1.5 * s, 1.5 + 0.2 * (s - 1.0))
    fast_start[:, 0] = np.convolve(np.pad(fast_start[:, 0], 30, mode='edge'), np.ones(61) / 61,
                                   mode='valid')
    line = np.linspace(0.0, 2.0, 481)
    whip = np.zeros((481, 6))
    whip[:, 5], whip[:, 0] = 0.8 * np.sin(2 * np.pi * line), 0.3 * line
    jitter = (np.outer(line, [0.3, -0.2, 0.2, 0.4, 0.5, 0.6])
              + np.random.default_rng(3).normal(0.0, 3e-4, (481, 6)))
    return [(line, np.outer(line, [0.2, 0, 0, 0, 0, 0]), limits()),
            (line, np.outer(line, [2.0, 0, 0, 0, 0, 0]), limits()),
            (line, jitter, limits()), (s, fast_start, limits()),
            (line, whip, limits(velocity=6.0, acceleration=10.0, jerk=40.0))]


def _same_timing(s, q, lim, jerk='scaling'):
    """follow_timeline with the compiled TOPP-RA passes and with toppra's: the same samples
    (toppra's LP solver and the compiled lines agree to rounding)."""
    compiled = follow_timeline(s, q, lim, jerk=jerk, topp='compiled')
    reference = follow_timeline(s, q, lim, jerk=jerk, topp='toppra')
    assert len(compiled.t) == len(reference.t), (len(compiled.t), len(reference.t))
    assert np.abs(compiled.q - reference.q).max() < 1e-6
    assert np.abs(compiled.qd - reference.qd).max() < 1e-5
    assert np.abs(compiled.arrival - reference.arrival).max() < 1e-5


def test_the_compiled_passes_time_a_path_as_toppra_does():
    for s, q, lim in _synthetic_paths():
        _same_timing(s, q, lim)
    s, q, lim = _synthetic_paths()[-1]
    _same_timing(s, q, lim, jerk='total')          # the speed-capped re-runs of the ladder


def test_the_compiled_passes_time_the_labs_pours_as_toppra_does(recorded_motions, pourer, cell):
    """On the pour paths of the lab's motions as the planner gives them (the full set of valid
    motions: bench/plan.py, docs/results.md)."""
    from tams_pour.planning.parameters import PourParameters
    q0 = cell.named_states['pour_default']
    for motion in recorded_motions[:4]:
        plan = pourer.plan(motion, q0, PourParameters())
        t_src, q_src, _ = plan.cartesian.at_sources()
        _same_timing(t_src, q_src, PourParameters().limits(cell.limits))


def test_unknown_topp_method_is_refused():
    import pytest
    s = np.linspace(0.0, 1.0, 50)
    with pytest.raises(ValueError, match='topp: expected one of compiled, toppra'):
        follow_timeline(s, np.zeros((50, 6)), limits(), topp='fast')
