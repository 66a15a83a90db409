"""The pour score (control/evaluation.py), the yardstick of the human / robot table (7.2).

Checked against closed-form values of hand-made pours, not against the simulated lab (whose
ground truth the same liquid model made): an upright bottle pours nothing, a bottle turned
mouth down over the glass empties into it, beside the glass it spills everything, more than
the glass holds overflows by the difference, and the mass is conserved in every case.
"""
import numpy as np
import pytest

from tams_pour.control.evaluation import score_pour
from tams_pour.geometry.transforms import rotation_about_axis, transform_from
from tams_pour.liquid.model import BottleModel, GlassGeometry


@pytest.fixture(scope='module')
def setup(cell):
    # the cell's glass, written out: inner radius 34 mm, rim 107 mm above the glass bottom
    glass = GlassGeometry(np.eye(4), 0.034, 0.107)
    assert glass.capacity == pytest.approx(GlassGeometry.of(np.eye(4), cell.glass).capacity)
    return BottleModel(cell.bottle), glass


def held(tilt_deg, x=0.0, seconds=20.0, height=0.16):
    """A mouth held still ``height`` m above the glass bottom, tilted about x."""
    t = np.linspace(0.0, seconds, int(seconds * 100) + 1)
    pose = transform_from(rotation_about_axis([1, 0, 0], np.radians(tilt_deg)), [x, 0.0, height])
    return t, np.tile(pose, (len(t), 1, 1))


@pytest.mark.parametrize('tilt, x, initial, poured, spilled', [
    (0, 0.0, 0.300, 0.0, 0.0),                 # upright: nothing runs out
    (60, 0.0, 0.300, 0.0, 0.0),                # 60 deg: the level stays below the mouth
    (180, 0.0, 0.100, 0.100, 0.0),             # mouth down over the glass: all of it goes in
    (180, 0.3, 0.100, 0.0, 0.100),             # 0.3 m beside the glass: all of it spills
    (180, 0.0, 0.600, None, None),             # more than the glass holds: it overflows
])
def test_closed_form_pours(setup, tilt, x, initial, poured, spilled):
    model, glass = setup
    t, path = held(tilt, x)
    score = score_pour(model, t, path, initial, glass)
    assert score.poured + score.spilled + score.left == pytest.approx(initial, abs=1e-6)
    if poured is None:                         # the glass full, the rest on the table
        capacity = glass.capacity * model.liquid.density     # kg of water
        assert score.poured == pytest.approx(capacity, abs=0.001)
        assert score.spilled == pytest.approx(initial - capacity - score.left, abs=1e-6)
        assert score.left < 0.001
        return
    assert score.poured == pytest.approx(poured, abs=0.001)           # to the gram
    assert score.spilled == pytest.approx(spilled, abs=0.001)


def test_a_level_bottle_pours_from_a_full_bottle_but_not_from_a_low_one(setup):
    # the level reaches the mouth sooner the fuller the bottle (thesis ch. 4): held level
    # (90 deg), 600 g flows, 100 g does not, and the fuller the bottle the more it pours
    model, glass = setup
    t, path = held(90)
    full = score_pour(model, t, path, 0.600, glass)
    low = score_pour(model, t, path, 0.100, glass)
    assert 0.1 < full.poured < 0.388 and low.poured == pytest.approx(0.0, abs=1e-6)
    middle = score_pour(model, t, path, 0.300, glass)
    assert low.poured < middle.poured < full.poured
