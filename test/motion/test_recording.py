"""Recording helpers: configurations from bag paths and from the thesis' flags (table 5.1),
the motion summary's JSON round trip, and where the next recording goes (listing 5.1)."""
import pytest

from tams_pour.motion.recording import (
    CONFIGURATIONS,
    MotionSummary,
    configuration_from_flags,
    configuration_from_path,
)


def test_configuration_from_a_bag_path():
    assert configuration_from_path('7/anna/2.bag') == 7
    assert configuration_from_path('lab/3/ben/1.bag') == 3
    assert configuration_from_path('anna/2.bag') == 0                 # no configuration folder
    assert configuration_from_path('12/anna/2.bag') == 0              # table 5.1 has 1-9


def test_configuration_from_the_flags_where_they_name_one():
    assert configuration_from_flags(spout=False, high=True, slow=False) == 6
    assert configuration_from_flags(spout=True, high=True, slow=False) == 9
    assert configuration_from_flags(spout=False, high=False, slow=False) == 0   # 1, 2 or 3
    assert configuration_from_flags(spout=True, high=False, slow=False) == 0    # 7 or 8
    assert configuration_from_flags(spout=False, high=False, slow=True) == 0    # 4 or 5
    # each of table 5.1's markers is 1-3
    assert {c.marker for c in CONFIGURATIONS.values()} == {1, 2, 3}


def test_summary_json_round_trip_keeps_the_extra_keys():
    s = MotionSummary('1/anna/1.bag', 0, 1.5, 6.0, 600.0, 55.0, 1, True, None,
                      extra={'max_tilt_deg': 101.5})
    d = s.to_json()
    assert d['max_tilt_deg'] == 101.5 and d['poured_amount'] == 55.0
    assert MotionSummary.from_json(d) == s


def test_the_next_bag_counts_up_and_a_recording_cut_off_keeps_its_number(tmp_path):
    from tams_pour.motion.recording import next_bag_path
    assert next_bag_path(str(tmp_path), 3, 'anna') == str(tmp_path / '3' / 'anna' / '1.bag')
    folder = tmp_path / '3' / 'anna'
    folder.mkdir(parents=True)
    (folder / '1.bag').write_bytes(b'')
    (folder / '2.bag.active').write_bytes(b'')          # rosbag was killed while recording
    (folder / 'notes.txt').write_text('')
    assert next_bag_path(str(tmp_path), 3, 'anna') == str(folder / '3.bag')


@pytest.mark.parametrize('configuration, person, reason', [
    (10, 'anna', 'not in thesis table 5.1'), (0, 'anna', 'not in thesis table 5.1'),
    (3, '', 'a name of letters'), (3, '../etc', 'a name of letters')])
def test_a_bag_outside_table_5_1_or_the_recordings_folder_is_refused(tmp_path, configuration,
                                                                       person, reason):
    from tams_pour.motion.recording import next_bag_path
    with pytest.raises(ValueError, match=reason):
        next_bag_path(str(tmp_path), configuration, person)
