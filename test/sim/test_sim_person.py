"""A synthesised human pour (sim/person.py): it leaves from and returns to the bottle's
place on the scale, moves at human speeds, tilts the bottle past the pouring angle, and the
liquid adds up (what left the bottle is in the glass or spilled)."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import tilt_angle
from tams_pour.liquid.model import BottleModel
from tams_pour.motion.recording import CONFIGURATIONS
from tams_pour.sim.lab import load_lab
from tams_pour.sim.person import Intent, Person, synthesize_pour


@pytest.fixture(scope='module')
def pour():
    lab = load_lab()
    rng = np.random.default_rng(11)
    motion = synthesize_pour(rng, Person('test'), Intent(0.060, CONFIGURATIONS[2]),
                             BottleModel(lab.cell.bottle), lab.glass, lab.scale_top, 0.600)
    return lab, motion


def test_it_leaves_from_the_scale_and_comes_back(pour):
    lab, m = pour
    assert np.linalg.norm(m.position[0] - lab.scale_top) < 0.01
    assert np.linalg.norm(m.position[-1] - lab.scale_top) < 0.01
    assert np.degrees(tilt_angle(m.quaternion[[0, -1]])).max() < 10      # upright there


def test_human_speeds_and_a_real_pour(pour):
    _, m = pour
    speed = np.linalg.norm(np.diff(m.position, axis=0), axis=1) / np.diff(m.t)
    assert np.percentile(speed, 99) < 1.5                               # m/s
    assert 2.0 < m.t[-1] < 30.0
    assert np.degrees(m.max_tilt) > 60
    assert np.isclose(np.degrees(tilt_angle(m.quaternion)).max(), np.degrees(m.max_tilt),
                      atol=0.5)


def test_the_liquid_adds_up(pour):
    _, m = pour
    left_the_bottle = m.liquid_before - m.liquid_after
    assert left_the_bottle == pytest.approx(m.glass_amount + m.spilled, abs=1e-6)
    assert m.glass_amount == pytest.approx(0.060, abs=0.015)           # what was meant
