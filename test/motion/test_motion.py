"""The helper (thesis 6.5): filters, velocities, CSV."""
import io

import numpy as np
import pandas as pd
import pytest

from tams_pour.geometry.transforms import quaternion_from_rpy
from tams_pour.motion.motion import Motion, MotionMeta, central_velocities, csv_name, unique_names


def motion(n=50):
    t = np.linspace(0, 2, n)
    pos = np.column_stack([0.1 * t, 0.05 * np.sin(t), 0.2 + 0 * t])
    q = quaternion_from_rpy(np.column_stack([np.radians(60) * t, 0 * t, 0 * t]))
    return Motion.from_arrays(t, pos, q)


def test_velocity_formula_of_6_4_5():
    t = np.array([0.0, 0.1, 0.3, 0.4])
    x = np.array([[0.0], [1.0], [2.0], [4.0]])
    v = central_velocities(t, x)
    assert v[0, 0] == 0 and v[-1, 0] == 0
    assert v[1, 0] == pytest.approx(2.0 / 0.3) and v[2, 0] == pytest.approx(3.0 / 0.3)


def test_filters():
    m = motion()
    assert np.all(np.degrees(m.tilt_filter(np.radians(60)).tilt()) > 60)
    far = m.distance_filter(0.21)
    assert np.all(far.distance_to_origin() <= 0.21) and 0 < len(far) < len(m)
    assert len(m.point_skip(1)) == len(m)
    skipped = m.point_skip(3)
    assert np.allclose(skipped.time[:-1], m.time[::3]) and skipped.time[-1] == m.time[-1]
    for bad in (0, -2, 1.5):
        with pytest.raises(ValueError, match='point skip must be an integer >= 1'):
            m.point_skip(bad)


def test_csv_round_trip_and_pandas():
    m = motion()
    text = m.to_csv()
    df = pd.read_csv(io.StringIO(text))
    assert list(df.columns)[:9] == ['time', 'x', 'y', 'z', 'qx', 'qy', 'qz', 'qw', 'tilt_deg']
    assert df['tilt_deg'].iloc[-1] == pytest.approx(120.0, abs=1e-3)
    assert df['speed'].iloc[0] == 0.0
    back = Motion.from_csv(text)
    assert np.allclose(back.position, m.position, atol=1e-6)
    assert np.allclose(back.quaternion, m.quaternion, atol=1e-7)


def test_csv_names_like_the_thesis_with_suffix_on_collision():
    meta = MotionMeta(initial_mass=0.6404, poured_mass=0.0557, configuration=3)
    assert csv_name(meta) == 'init_640_pour_56_config_3.csv'
    from tams_pour.motion.recording import Failure
    failed = MotionMeta(initial_mass=0.6404, poured_mass=0.0557, configuration=3, valid=False,
                        failure=Failure.OUT_OF_RANGE)
    assert csv_name(failed) == 'init_640_pour_56_config_3_out_of_range.csv'
    assert unique_names(['a.csv', 'a.csv', 'b.csv', 'a.csv']) == ['a.csv', 'a_2.csv', 'b.csv',
                                                                 'a_3.csv']


def test_bad_motions():
    with pytest.raises(ValueError, match='NaN'):
        Motion.from_arrays([0, 1], [[0, 0, np.nan], [0, 0, 0]], [[0, 0, 0, 1]] * 2)
    with pytest.raises(ValueError, match='expected positions'):
        Motion.from_arrays([0, 1], [[0, 0, 0]], [[0, 0, 0, 1]] * 2)
