"""The analyzer's selection (thesis 6.2, listing 6.5) and the pattern measures of 7.2."""
import json

import numpy as np
import pytest

from tams_pour.motion import analysis
from tams_pour.motion import colours as colormaps
from tams_pour.motion.motion import Motion, MotionMeta


def make(i, config, poured, initial, valid=True, n=100):
    t = np.linspace(0, 4, n)
    s = np.sin(np.pi * t / 4)
    pos = np.column_stack([0 * t, 0.30 - 0.26 * s, 0.2 + 0.02 * (t > 2)])
    tilt = np.radians(100) * s
    q = np.column_stack([np.sin(tilt / 2), 0 * t, 0 * t, np.cos(tilt / 2)])
    return Motion.from_arrays(t, pos, q, meta=MotionMeta(id=i, configuration=config,
                                                          poured_mass=poured / 1000,
                                                          initial_mass=initial / 1000,
                                                          valid=valid))


MOTIONS = [make(0, 1, 55, 640), make(1, 1, 60, 585), make(2, 7, 52, 500),
           make(3, 3, 110, 300, valid=False), make(4, 7, 40, 200)]


def test_by_ids_in_the_given_order():
    chosen = analysis.select(MOTIONS, analysis.Selection(trajectory_ids=(4, 0)))
    assert [m.meta.id for m in chosen] == [4, 0]
    with pytest.raises(ValueError, match=r'unknown trajectory ids \[9\]'):
        analysis.select(MOTIONS, analysis.Selection(trajectory_ids=(9,)))


@pytest.mark.parametrize('kwargs, ids', [
    ({'configuration_filters': (7,)}, [2, 4]),
    ({'pour_amount_min': 52, 'pour_amount_max': 60}, [0, 1, 2]),
    ({'initial_amount_min': 300, 'initial_amount_max': 600}, [1, 2, 3]),
    ({'configuration_filters': (1, 7), 'initial_amount_max': 590}, [1, 2, 4]),
    ({}, [0, 1, 2, 3, 4])])
def test_by_properties(kwargs, ids):
    chosen = analysis.select(MOTIONS, analysis.Selection(filter=True, **kwargs))
    assert [m.meta.id for m in chosen] == ids


def test_pose_filters_and_progress():
    seen = []
    chosen = analysis.select(MOTIONS, analysis.Selection(
        filter=True, min_angle=np.radians(60), max_distance=0.25, skip=2),
        lambda d, t: seen.append((d, t)))
    assert seen[-1] == (5, 5)
    for m in chosen:
        assert np.all(np.degrees(m.tilt()) > 60) and np.all(m.distance_to_origin() <= 0.25)
    # a filter that removes every pose drops the motion
    assert analysis.select(MOTIONS, analysis.Selection(filter=True, max_distance=0.01)) == []


def test_bad_selections():
    with pytest.raises(ValueError, match='minimum 80 g above maximum 60 g'):
        analysis.Selection(filter=True, pour_amount_min=80, pour_amount_max=60)
    with pytest.raises(ValueError, match='must not be negative'):
        analysis.Selection(max_distance=-1.0)


def test_task_state_is_machine_readable():
    state = json.loads(analysis.task_state('shown', 2, 2, MOTIONS[:2]))
    assert state['stage'] == 'shown' and state['motions'][1] == {
        'id': 1, 'configuration': 1, 'initial': 585.0, 'poured': 60.0, 'valid': True,
        'failure': None, 'duration': 4.0, 'poses': 100}


def test_elevation_difference_sees_the_higher_return():
    pattern = analysis.elevation_difference(MOTIONS, band=(0.06, 0.2))
    assert pattern.motions == 5 and pattern.difference == pytest.approx(0.02, abs=1e-3)
    low = analysis.lowest_points(MOTIONS)
    assert low.shape == (5, 3) and np.allclose(low[:, 2], 0.2)


def test_colour_maps():
    m = MOTIONS[0]
    heat = colormaps.time_colors(m.time)
    assert np.allclose(heat[0], [1, 0, 0, 1]) and np.allclose(heat[-1], [0, 0, 1, 1])
    tilt = colormaps.tilt_colors(m.tilt())
    assert tilt[0, 2] > tilt[len(m) // 2, 2] and tilt[len(m) // 2, 0] > tilt[0, 0]
    direction = colormaps.direction_colors(m.position)
    assert np.allclose(direction[10], colormaps.BLUE) and np.allclose(direction[-10],
                                                                      colormaps.RED)
    failed = colormaps.failed_colors(m.position[:, 1] > 0.25)
    assert np.allclose(failed[0], colormaps.RED) and np.allclose(failed[50], colormaps.BLACK)


def test_choose_motion_picks_the_valid_motion_closest_in_amounts():
    from tams_pour.motion.analysis import choose_motion
    from tams_pour.motion.motion import Motion, MotionMeta
    t = np.linspace(0, 1, 10)
    pos = np.zeros((10, 3))
    quat = np.tile([0, 0, 0, 1.0], (10, 1))

    def motion(i, poured, initial, valid=True):
        return Motion.from_arrays(t, pos, quat, meta=MotionMeta(
            id=i, poured_mass=poured / 1000, initial_mass=initial / 1000, valid=valid))
    motions = [motion(0, 50, 600), motion(1, 80, 600), motion(2, 52, 300),
               motion(3, 55, 600, valid=False)]
    assert choose_motion(motions, 54, 590).meta.id == 0       # the invalid one is never taken
    assert choose_motion(motions, 52, 310).meta.id == 2
    assert choose_motion(motions, 79, 400).meta.id == 1       # poured weighs more
    with pytest.raises(ValueError, match='no valid motion'):
        choose_motion(motions[3:], 50, 600)
