"""Pouring an amount on a speed-scaled arm (the UR's slider, a safeguard slow-down, a pause),
in process: the loop times its cut on the arm's trajectory time."""
import math

import pytest

from tams_pour.control.preparation import AmountRequest
from tams_pour.sim.cell import Injection
from tams_pour.sim.plant import PlantParameters
from tams_pour.sim.pour import simulate_amount_pour

pytestmark = pytest.mark.slow          # make test-fast leaves it out


def pour(pourer, motions, cell, control, amount, *injections):
    return simulate_amount_pour(pourer, motions, AmountRequest(amount, 'normal'), 0.45,
                                cell.named_states['pour_default'], PlantParameters(seed=1),
                                control, injections=injections)


@pytest.mark.parametrize('amount', [0.08, 0.15])
def test_at_half_speed_the_amount_is_poured(pourer, recorded_motions, cell, control, amount):
    half = Injection('speed_scaled', after_flow=None, at=0.0, factor=0.5)
    result = pour(pourer, recorded_motions, cell, control, amount, half)
    assert abs(result.poured - amount) <= 0.005, result.reason
    assert result.spilled < 5e-4 and result.within_limits
    # the arm ran at half speed: the same request at full speed is reported much sooner
    full = pour(pourer, recorded_motions, cell, control, amount)
    assert result.reported_at > 1.4 * full.reported_at


def test_the_cut_of_a_slowed_arm_is_stamped_on_its_trajectory_time(pourer, recorded_motions,
                                                                   cell, control):
    """A drop to 30 % in the flow: every goal joins the arm's motion (none refused), the
    bottle ends upright without a spill. The grams depend on when the speed changes against
    the cut (a cut is predicted at the speed of its moment: a drop after it pours on, a rise
    pours less); docs/results.md has the figures."""
    drop = Injection('speed_scaled', factor=0.3, duration=1.0)
    result = pour(pourer, recorded_motions, cell, control, 0.15, drop)
    assert result.truth.goals_rejected == 0, 'a goal did not join the arm\'s motion'
    assert result.spilled < 5e-4 and not result.outcome.fault, result.reason
    assert math.isfinite(result.truth.upright_after(result.truth.fault_time))


def test_a_paused_arm_pours_nothing_and_says_why(pourer, recorded_motions, cell, control):
    paused = Injection('speed_scaled', after_flow=None, at=0.0, factor=0.0)
    result = pour(pourer, recorded_motions, cell, control, 0.08, paused)
    assert result.poured < 5e-4 and not result.outcome.success
    assert 'the arm is paused' in result.reason and 'set_speed_slider' in result.reason
