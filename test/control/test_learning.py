"""Learning from every pour: the database keeps what each pour taught (and what it replaced),
the uncertainty reaches the controller, and a pour on a plant 30 % away from the controller's
values teaches the next one what the untuned controller misses."""
import dataclasses
import os

import numpy as np
import pytest

from tams_pour.control.amount import AmountOutcome
from tams_pour.control.controller import ControlParameters
from tams_pour.control.learning import (
    KEEP,
    LEARNED,
    UNTUNED_SPREAD,
    Estimate,
    LearnedDatabase,
    Learning,
    learned_control,
    prior_estimate,
    record_of,
)
from tams_pour.control.preparation import AmountRequest
from tams_pour.errors import ConfigError
from tams_pour.liquid.model import LiquidParameters
from tams_pour.sim.plant import PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour


def estimate(scale=1.0, pours=1):
    return Estimate((0.6 * scale, 0.2, 0.25, 0.128), (0.01, 0.02, 0.01, 0.005), pours,
                    '2026-12-24T00:00:00Z', f'pour {pours}')


def test_the_database_keeps_each_entry_and_the_ones_it_replaced(tmp_path):
    path = str(tmp_path / 'learned.yaml')
    database = LearnedDatabase(path)
    assert database.estimate('bottle', 'water') is None
    for k in range(KEEP + 3):
        database.store('bottle', 'water', estimate(1.0 + 0.01 * k, k + 1))
    database.store('bottle', 'olive_oil', estimate(0.5))
    again = LearnedDatabase(path)
    assert again.estimate('bottle', 'water') == estimate(1.0 + 0.01 * (KEEP + 2), KEEP + 3)
    previous = again.previous('bottle', 'water')
    assert len(previous) == KEEP and previous[0].pours == KEEP + 2   # newest first
    assert again.estimate('bottle', 'olive_oil').mean[0] == pytest.approx(0.3)
    assert [f for f in os.listdir(tmp_path)] == ['learned.yaml']    # no temporary left


def test_a_bad_database_is_named_with_the_reason(tmp_path):
    path = tmp_path / 'learned.yaml'
    path.write_text('bottle:\n  water:\n    discharge_coefficient: [0.6]\n')
    with pytest.raises(ConfigError, match=r'learned.yaml: bottle.water: a bad entry'):
        LearnedDatabase(str(path)).estimate('bottle', 'water')
    path.write_text('- a list\n')
    with pytest.raises(ConfigError, match='must be a mapping'):
        LearnedDatabase(str(path))
    with pytest.raises(ValueError, match='positive means and spreads'):
        Estimate((0.6, 0.2, 0.25, -0.1), (0.01,) * 4)


def test_the_uncertainty_reaches_the_flow_factors_prior(cell):
    key = f'{cell.bottle.name}/{cell.liquid.name}'
    control = ControlParameters(liquid=LiquidParameters().of(cell.liquid), flow_spread=0.05,
                                tuned_for=key)
    tuned = learned_control(control, prior_estimate(control, cell.bottle, cell.liquid.name))
    assert tuned.flow_spread == pytest.approx(0.05)     # as certain as its tuning says
    # the same values for another liquid: a start, not a tuning
    other = learned_control(control, prior_estimate(control, cell.bottle, 'olive_oil'))
    assert other.flow_spread == pytest.approx(UNTUNED_SPREAD) == pytest.approx(0.3)
    untuned = learned_control(control, prior_estimate(control, cell.bottle, cell.liquid.name,
                                                      0.3))
    assert untuned.flow_spread == pytest.approx(0.3)
    assert untuned.empty_mass(cell.bottle) == pytest.approx(cell.bottle.empty_mass)
    # a well-known discharge but a glugging no pour has shown yet: the wider one counts
    known = Estimate((0.6, 0.2, 0.25, 0.1), (0.006, 0.04, 0.01, 0.002))
    learned = learned_control(control, known)
    assert learned.flow_spread == pytest.approx(0.2)
    assert learned.liquid.discharge_coefficient == 0.6 and learned.bottle_empty_mass == 0.1
    assert learned.liquid.density == control.liquid.density      # the table's, not learned


def test_a_pour_a_fault_or_cancel_ended_teaches_nothing():
    t = np.linspace(0.0, 1.0, 5)
    executed = (t, np.zeros((5, 6)), np.zeros((5, 6)))
    readings = np.column_stack([t, np.linspace(0.0, 0.01, 5)])
    clean = AmountOutcome(True, 'ok', poured_by='scale', fill=0.4, executed=executed,
                          readings=readings)
    mouths = lambda q: np.repeat(np.eye(4)[None], len(q), axis=0)   # noqa: E731
    assert record_of(clean, mouths, False).fill == 0.4
    for bad in (dict(fault='scale'), dict(canceled=True), dict(poured_by='wrist'),
                dict(final=False)):
        assert record_of(dataclasses.replace(clean, **bad), mouths, False) is None


@pytest.mark.slow
def test_a_pour_on_an_untuned_plant_teaches_the_next(pourer, recorded_motions, cell,
                                                      tmp_path):
    """The plant 30 % away in every drawn value (seeded: the bottle 30 % lighter than the table
    says, the discharge and the glugging lower, the scale faster). Scored on the truth of
    another request than the one that taught."""
    plant = drawn_parameters(PlantParameters.nominal(cell, seed=3), cell.bottle, 0.3,
                             np.random.default_rng(3))
    control = ControlParameters(liquid=LiquidParameters().of(cell.liquid))    # untuned: 30 %
    learning = Learning(LearnedDatabase(str(tmp_path / 'learned.yaml')), cell.bottle,
                        cell.liquid.name, control)
    q_home = cell.named_states['pour_default']
    first = simulate_amount_pour(pourer, recorded_motions, AmountRequest(0.08, 'normal'), 0.6,
                                 q_home, plant, control, learning=learning)
    assert first.outcome.fault == '' and first.spilled < 5e-4, first.reason
    taught = learning.estimate
    assert taught.pours in (1, 2)          # untuned: aimed short, perhaps topped up
    truth = (plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor,
             plant.liquid.glug_coefficient, plant.scale.lag, plant.bottle_empty_mass)
    prior = prior_estimate(control, cell.bottle, cell.liquid.name)
    for k, name in enumerate(LEARNED):            # each within its stated spread
        assert abs(taught.mean[k] - truth[k]) <= 2.5 * taught.std[k], name
        assert taught.std[k] < prior.std[k], name
    for name in ('glug_coefficient', 'scale_lag', 'bottle_empty_mass'):   # what it showed
        k = LEARNED.index(name)
        assert abs(taught.mean[k] - truth[k]) < 0.3 * abs(prior.mean[k] - truth[k]), name
    request = AmountRequest(0.1, 'normal')
    second = simulate_amount_pour(pourer, recorded_motions, request, 0.35, q_home,
                                  dataclasses.replace(plant, seed=1), control,
                                  learning=learning)
    untuned = simulate_amount_pour(pourer, recorded_motions, request, 0.35, q_home,
                                   dataclasses.replace(plant, seed=1), control)
    assert abs(second.poured - 0.1) <= 0.003 and second.spilled < 5e-4, second.reason
    assert abs(untuned.poured - 0.1) > 0.005, untuned.reason
    assert learning.estimate.pours > taught.pours


def test_a_tuning_fit_is_stored_as_plain_numbers(cell, tmp_path):
    """tune_pouring's values come as numpy scalars (its fit's); the database stores them."""
    from tams_pour.control.learning import tuned_estimate
    from tams_pour.control.tuning import TuningResult
    control = ControlParameters(liquid=LiquidParameters().of(cell.liquid),
                                scale_lag=np.float64(0.25), bottle_empty_mass=np.float64(0.13))
    result = TuningResult(control.liquid, 0.25, 0.0, (1.0,), 1e-3, 1e-4, 10,
                          tuple(np.float64(x) for x in (1e-4, 1e-4, 1e-4, 1e-4)))
    estimate = tuned_estimate(control, result, cell.bottle, 4)
    database = LearnedDatabase(str(tmp_path / 'learned.yaml'))
    database.store(cell.bottle.name, cell.liquid.name, estimate)
    again = LearnedDatabase(str(tmp_path / 'learned.yaml')).estimate(cell.bottle.name,
                                                                     cell.liquid.name)
    assert again.pours == 4 and again.std[3] == pytest.approx(0.0013)   # 1 % at least
