"""The simulated cell's liquid: mass conservation, the stream's fall, the drawn plants."""
import math

import numpy as np
import pytest

from tams_pour.geometry.transforms import matrix_from_rpy, transform_from
from tams_pour.liquid.model import GlassGeometry
from tams_pour.sim.plant import LiquidPlant, PlantParameters, drawn_parameters


@pytest.fixture
def glass(cell):
    return GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)


def pouring_pose(tilt_deg: float, height: float = 0.95):
    """The mouth over the glass centre, tilted about y."""
    return transform_from(matrix_from_rpy([0, math.radians(tilt_deg), 0]), [0.0, 0.0, height])


def test_mass_is_conserved_and_the_stream_lands_after_its_fall(cell, glass):
    plant = LiquidPlant(cell.bottle, glass, PlantParameters(), fill=0.5)
    plant.advance(0.01, pouring_pose(110))
    assert plant.rate > 0.0 and plant.landed == 0.0           # all still in the air
    fall = math.sqrt(2 * (0.95 - 0.8) / 9.81)                  # about 0.17 s
    t = 0.01
    while t < 0.01 + fall - 0.02:
        t += 0.01
        plant.advance(t, pouring_pose(110))
    assert plant.landed == 0.0
    for _ in range(10):
        t += 0.01
        plant.advance(t, pouring_pose(110))
    assert plant.landed > 0.0
    total = plant.fill + plant.landed + plant.in_flight + plant.spilled
    assert total == pytest.approx(0.5, abs=1e-12)


def test_the_scale_reading_lags_the_landed_liquid(cell, glass):
    params = PlantParameters(glass_empty_mass=0.2)
    plant = LiquidPlant(cell.bottle, glass, params, fill=0.5)
    t = 0.0
    while plant.landed < 0.03:
        t += 0.008
        plant.advance(t, pouring_pose(120))
    assert plant.scale.filtered < plant.glass_load - 0.005      # behind by more than 5 g
    while t < 5.0:                                              # upright: it settles
        t += 0.008
        plant.advance(t, None)
    assert plant.scale.reading() == pytest.approx(plant.glass_load, abs=2e-4)


def test_fill_outside_the_bottle_is_refused(cell, glass):
    plant = LiquidPlant(cell.bottle, glass, PlantParameters(), fill=0.1)
    with pytest.raises(ValueError, match='bottle fill 900.0 g'):
        plant.set_fill(0.9)
    plant.set_fill(0.3)
    plant.empty_glass()
    assert plant.fill == 0.3 and plant.landed == 0.0


def test_a_drawn_plant_is_thirty_percent_away_in_every_drawn_parameter(cell):
    base = PlantParameters()
    drawn = drawn_parameters(base, cell.bottle, 0.3, np.random.default_rng(4))
    for name in ('discharge_coefficient', 'glug_coefficient', 'viscosity_factor'):
        ratio = getattr(drawn.liquid, name) / getattr(base.liquid, name)
        assert ratio == pytest.approx(1.3) or ratio == pytest.approx(0.7)
    assert drawn.bottle_empty_mass / cell.bottle.empty_mass in (pytest.approx(1.3),
                                                                pytest.approx(0.7))
    assert drawn.scale.lag / base.scale.lag in (pytest.approx(1.3), pytest.approx(0.7))


def test_a_late_step_integrates_the_poses_the_bottle_had_not_the_last(cell):
    """A stall of the node that steps the plant: 3 s at once along the stamped poses lands
    what 8 ms steps land; the same 3 s at the last pose (the old advance) does not."""
    import math as _math

    from tams_pour.geometry.transforms import transform_from
    from tams_pour.liquid.model import GlassGeometry
    from tams_pour.sim.plant import LiquidPlant, PlantParameters
    glass = GlassGeometry(transform_from(np.eye(3), [0.0, 0.0, 0.0]), cell.glass.inner_radius,
                          cell.glass.inner_height)

    def mouths(times):            # tilting to 120 deg over 2 s, back by 3 s, over the glass
        tilt = np.radians(120.0) * np.clip(np.minimum(times / 2.0, (3.0 - times) / 1.0), 0, 1)
        out = []
        for a in np.atleast_1d(tilt):
            r = np.array([[1, 0, 0], [0, _math.cos(a), -_math.sin(a)],
                          [0, _math.sin(a), _math.cos(a)]])
            out.append(transform_from(r, [0.0, -0.03, 0.2]))
        return np.array(out)
    steady, stalled = (LiquidPlant(cell.bottle, glass, PlantParameters(seed=1), 0.4)
                       for _ in range(2))
    for t in np.arange(0.008, 4.0 + 1e-9, 0.008):
        steady.advance(float(t), mouths(t - 0.004)[0])
    stalled.advance_along(4.0, mouths)
    assert steady.landed + steady.spilled > 0.05                 # it poured
    assert abs(stalled.landed - steady.landed) < 1e-3
    assert abs(stalled.fill - steady.fill) < 1e-3
    once = LiquidPlant(cell.bottle, glass, PlantParameters(seed=1), 0.4)
    once.advance(1.0, mouths(1.0)[0])
    once.advance(4.0, mouths(2.0)[0])         # 3 s held at one pose: not what happened
    assert abs(once.fill - steady.fill) > 0.01


def test_a_liquids_plant_argument_holds_its_table_values():
    import yaml

    from tams_pour.cell.config import load_liquids
    from tams_pour.nodes.pour_amount_batch import liquid_plant_argument
    syrup = load_liquids()['simple_syrup']
    assert yaml.safe_load(liquid_plant_argument('simple_syrup')) == {
        'density': syrup.density, 'viscosity_factor': syrup.viscosity_factor}
    with pytest.raises(SystemExit, match="no liquid 'syrup'.*simple_syrup"):
        liquid_plant_argument('syrup')
