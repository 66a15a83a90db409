"""The simulated lab: determinism, the human patterns of thesis 7.2, tremor, scale, failures."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import invert_transform, tilt_angle
from tams_pour.motion.recording import CONFIGURATIONS
from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording

pytestmark = pytest.mark.slow          # make test-fast leaves it out


@pytest.fixture(scope='module')
def lab():
    return load_lab()


def recording(lab, config, seed=11, bottles=1):
    plan = plan_recordings(lab, seed, 1, [config])[0]
    from dataclasses import replace
    return simulate_recording(replace(plan, bottles=bottles), lab)


@pytest.fixture(scope='module')
def regular(lab):
    return recording(lab, 1)


def glass_frame(lab, rec):
    g2w = invert_transform(rec.world2glass)
    return rec.pose[:, :3] @ g2w[:3, :3].T + g2w[:3, 3]


def segments(rec, truths, lab):
    pos = glass_frame(lab, rec)
    tilt = np.degrees(tilt_angle(rec.pose[:, 3:]))
    for t in truths:
        m = (rec.pose_time >= t.start) & (rec.pose_time <= t.end)
        yield t, rec.pose_time[m] - t.start, pos[m], tilt[m]


def test_deterministic_for_a_seed(lab):
    a, ta = recording(lab, 2, seed=3)
    b, tb = recording(lab, 2, seed=3)
    c, _ = recording(lab, 2, seed=4)
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.weight, b.weight)
    assert [t.to_json() for t in ta] == [t.to_json() for t in tb]
    assert len(a.pose) != len(c.pose) or not np.array_equal(a.pose, c.pose)


def test_rates_and_units(regular):
    rec, _ = regular
    assert np.median(np.diff(rec.pose_time)) == pytest.approx(1 / 240, rel=1e-3)
    assert np.median(np.diff(rec.weight_time)) == pytest.approx(0.1, rel=1e-3)
    steps = np.round(rec.weight * 1000, 6)
    assert np.allclose(steps, np.round(steps))                   # 1 g resolution
    assert rec.weight.max() < 0.9 and rec.weight.min() > -0.01     # kilograms


def test_pour_point_is_above_and_close_to_the_outer_edge(lab, regular):
    rec, truths = regular
    radius = lab.glass.inner_radius
    for t, _, pos, tilt in segments(rec, truths, lab):
        if not t.valid or t.extra['last_of_bottle']:
            continue
        pouring = tilt > 70
        r = np.hypot(pos[pouring, 0], pos[pouring, 1])
        assert radius - 0.012 < np.median(r) < radius + 0.03
        assert np.min(pos[pouring, 2]) > lab.glass.height          # above the rim


def elevation_going_and_returning(pos, tilt, radius):
    """Median mouth height within 4..12 cm of the glass axis before and after the pour."""
    r = np.hypot(pos[:, 0], pos[:, 1])
    peak = int(np.argmax(tilt))
    band = (r > radius + 0.02) & (r < radius + 0.10)
    going = band & (np.arange(len(r)) < peak)
    coming = band & (np.arange(len(r)) > peak)
    return np.median(pos[going, 2]), np.median(pos[coming, 2])


def test_elevation_lower_going_than_returning_less_so_when_slow(lab, regular):
    differences = {}
    for name, rec_truth in (('regular', regular), ('slow', recording(lab, 4))):
        rec, truths = rec_truth
        d = [np.subtract(*elevation_going_and_returning(pos, tilt, lab.glass.inner_radius))[()]
             for t, _, pos, tilt in segments(rec, truths, lab) if t.valid]
        differences[name] = -np.median(d)
    assert differences['regular'] > 0.02          # returns at least 2 cm higher
    assert 0 < differences['slow'] < differences['regular']


def test_high_pours_start_close_move_away_and_come_back(lab):
    rec, truths = recording(lab, 6)
    checked = 0
    for t, _, pos, tilt in segments(rec, truths, lab):
        if not t.valid or t.extra['last_of_bottle']:
            continue
        # the flowing phase: tilted beyond 70 deg until the final tilting back begins
        end = np.flatnonzero(tilt > tilt.max() - 15)[-1]
        pouring = np.flatnonzero(tilt[:end] > 70)
        z = pos[pouring, 2]
        third = max(1, len(z) // 4)
        assert np.max(z) > z[:third].mean() + 0.04          # rises while flowing
        assert z[-third:].mean() < np.max(z) - 0.03         # back closer at the end
        checked += 1
    assert checked >= 3


def test_spout_pours_are_shifted_outwards(lab, regular):
    def pour_radius(rec_truth):
        rec, truths = rec_truth
        return np.median([np.median(np.hypot(*pos[tilt > 70, :2].T))
                          for t, _, pos, tilt in segments(rec, truths, lab) if t.valid])
    assert pour_radius(recording(lab, 7)) > pour_radius(regular) + 0.015


def test_last_pour_of_a_bottle_is_tilted_more(regular):
    _, truths = regular
    last = [t.extra['max_tilt_deg'] for t in truths if t.extra['last_of_bottle']]
    others = [t.extra['max_tilt_deg'] for t in truths if t.valid and not t.extra['last_of_bottle']]
    assert last and min(last) > np.median(others) + 5


def test_tremor_is_millimetre_jitter_at_8_to_12_hz(lab, regular):
    rec, truths = regular
    t = next(t for t in truths if t.valid)
    m = (rec.pose_time >= t.start + 0.5) & (rec.pose_time <= t.end - 0.5)
    x = glass_frame(lab, rec)[m]
    # remove the voluntary motion (slow) and look at the spectrum of what remains
    from scipy.signal import savgol_filter, welch
    residual = x - savgol_filter(x, 41, 3, axis=0)
    f, power = welch(residual, fs=240.0, nperseg=min(256, len(residual)), axis=0)
    peak = f[np.argmax(power.sum(axis=1))]
    assert 7.0 <= peak <= 13.0
    amplitude = np.sqrt(np.mean(np.sum(residual ** 2, axis=1)))
    assert 0.0001 < amplitude < 0.002


def test_scale_and_motions_agree(lab, regular):
    rec, truths = regular
    bottle = lab.cell.bottle.empty_mass
    for t in truths:
        before = rec.weight[(rec.weight_time < t.start - 0.3) & (rec.weight_time > t.start - 1.0)]
        after = rec.weight[(rec.weight_time > t.end + 0.6) & (rec.weight_time < t.end + 1.0)]
        assert np.median(before) - bottle == pytest.approx(t.initial_amount / 1000, abs=0.002)
        if not t.extra['scale_bump']:
            assert np.median(before) - np.median(after) == pytest.approx(
                t.poured_amount / 1000, abs=0.002)
        lifted = rec.weight[(rec.weight_time > t.start + 0.3) & (rec.weight_time < t.end - 0.3)]
        assert np.all(np.abs(lifted) < 0.003)


def test_default_plan_is_13_recordings_of_about_220_motions(lab):
    plans = plan_recordings(lab, 1)
    assert len(plans) == 13
    assert {p.configuration for p in plans} == set(range(1, 10))
    assert all(p.path == f'{p.configuration}/{p.person.name}/{p.bottles}.bag' or '_' in p.path
               for p in plans)


def test_failures_are_labelled(lab):
    kinds = set()
    for seed in range(20, 26):
        _, truths = recording(lab, 2, seed=seed, bottles=2)
        kinds |= {t.failure for t in truths}
        for t in truths:
            if t.extra['scale_bump']:
                assert t.poured_amount < 0 and t.failure == 'negative_amount'
            if t.failure == 'not_tilted':
                assert t.extra['max_tilt_deg'] < 50
    assert {'out_of_range', 'not_tilted', 'negative_amount'} <= kinds


def test_configurations_table_5_1():
    assert CONFIGURATIONS[9].spout and CONFIGURATIONS[9].high and CONFIGURATIONS[9].marker == 2
    assert CONFIGURATIONS[5].slow and CONFIGURATIONS[5].marker == 3
