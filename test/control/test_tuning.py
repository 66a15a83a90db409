"""Self-tuning from recorded pours: the fit finds a plant drawn 30 % away from the model from
what its scale saw (never from the plant's parameters), and the tuned loop pours to the gram
where the untuned one misses."""
import numpy as np
import pytest

from tams_pour.control.controller import ControlParameters
from tams_pour.control.preparation import AmountRequest
from tams_pour.control.tuning import MIN_FLOW_SPREAD, fit_pours, replay_scale, tuned_parameters
from tams_pour.liquid.model import GlassGeometry, LiquidParameters
from tams_pour.sim.plant import PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour

pytestmark = pytest.mark.slow          # make test-fast leaves it out

FIT = ((0.08, 0.6, 'normal'), (0.05, 0.35, 'normal'), (0.06, 0.4, 'spout'))   # the lab's types


@pytest.fixture(scope='module')
def plant(cell):
    """30 % away in every drawn value (seeded: the discharge and the glugging lower, the scale
    faster, the bottle lighter than the table says)."""
    base = PlantParameters.nominal(cell, seed=3)
    return drawn_parameters(base, cell.bottle, 0.3, np.random.default_rng(3))


@pytest.fixture(scope='module')
def pours(pourer, recorded_motions, cell, plant):
    control = ControlParameters(liquid=LiquidParameters().of(cell.liquid))
    return control, [simulate_amount_pour(pourer, recorded_motions, AmountRequest(a, kind),
                                          fill, cell.named_states['pour_default'], plant,
                                          control) for a, fill, kind in FIT]


def test_the_replay_of_the_plants_own_values_reproduces_its_scale(pourer, cell, plant, pours):
    _, results = pours
    record = results[0].record
    glass = GlassGeometry.of(pourer.base2glass, cell.glass)
    true_offset = cell.bottle.empty_mass - plant.bottle_empty_mass
    replayed = replay_scale(record, cell.bottle, glass, plant.liquid, plant.scale.lag,
                            true_offset)
    assert np.max(np.abs(replayed - record.readings)) < 3e-4     # the scale's noise, rounding
    assert record.readings[-1] > 0.03


def test_the_fit_recovers_the_plant_from_three_pours(pourer, recorded_motions, cell, plant,
                                                     pours):
    control, results = pours
    # untuned, they miss (success says so) but end cleanly: what a fit needs
    assert all(r.record is not None and r.outcome.fault == '' and r.within_limits
               for r in results), [r.reason for r in results]
    glass = GlassGeometry.of(pourer.base2glass, cell.glass)
    result = fit_pours([r.record for r in results], cell.bottle, glass, control)
    lip = plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor
    assert result.liquid.discharge_coefficient == pytest.approx(lip, rel=0.03)
    assert result.liquid.glug_coefficient == pytest.approx(plant.liquid.glug_coefficient,
                                                           rel=0.05)
    assert result.scale_lag == pytest.approx(plant.scale.lag, abs=0.02)
    tuned = tuned_parameters(control, result, cell.bottle.empty_mass)
    assert tuned.bottle_empty_mass == pytest.approx(plant.bottle_empty_mass, abs=0.004)
    assert tuned.flow_spread == MIN_FLOW_SPREAD
    assert result.rms_after < result.rms_before / 5
    # a request the fitting pours did not make: the tuned loop meets it, the untuned misses
    request = AmountRequest(0.1, 'normal')
    untuned, tuned_pour = (simulate_amount_pour(pourer, recorded_motions, request, 0.3,
                                                cell.named_states['pour_default'], plant, c)
                           for c in (control, tuned))
    assert abs(tuned_pour.error) <= 0.002, tuned_pour
    assert tuned_pour.spilled < 0.0005
    assert abs(untuned.error) > 0.005, untuned
