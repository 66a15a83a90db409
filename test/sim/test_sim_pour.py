"""Pouring a requested amount on the in-process cell, closed loop against open loop (the ROS
acceptance runs through the nodes)."""
import dataclasses
import math
import os

import numpy as np
import pytest

from tams_pour.cell.config import CONFIG_DIR
from tams_pour.control.adaptation import adapt_motion, pour_type, shift_tilt, stretch_flow
from tams_pour.control.controller import ControlParameters, load_control_parameters
from tams_pour.control.preparation import AmountRequest, ending_spill, prepare_pour
from tams_pour.errors import RequestRefused
from tams_pour.liquid.model import BottleModel, GlassGeometry, jet_variants, simulate_pour
from tams_pour.planning.parameters import PourParameters
from tams_pour.sim.cell import Injection
from tams_pour.sim.plant import PlantParameters, drawn_parameters
from tams_pour.sim.pour import simulate_amount_pour

pytestmark = pytest.mark.slow          # make test-fast leaves it out


@pytest.fixture(scope='module')
def motions(recorded_motions):
    return recorded_motions


def test_the_tilt_shift_keeps_the_mouth_and_the_upright_poses(motions):
    motion = motions[0]
    onset = math.radians(80.0)
    shifted = shift_tilt(motion, math.radians(6.0), onset)
    assert np.allclose(shifted.position, motion.position)
    before, after = motion.tilt(), shifted.tilt()
    low = before < onset / 2
    assert np.allclose(after[low], before[low], atol=1e-9)
    high = (before >= onset) & (before < math.radians(160))
    assert np.allclose(after[high] - before[high], math.radians(6.0), atol=1e-6)


def test_stretching_the_flow_slows_only_its_window(motions):
    motion = motions[0]
    window = motion.tilt() > math.radians(70)
    stretched = stretch_flow(motion, window, 2.0)
    index = np.flatnonzero(window)
    assert np.allclose(stretched.time[:index[0] + 1], motion.time[:index[0] + 1])
    span = motion.time[index[-1]] - motion.time[index[0]]
    assert stretched.duration == pytest.approx(motion.duration + span)


def test_the_adaptation_keeps_a_full_bottles_fast_stream_in_the_glass(motions, cell):
    """From a full bottle the spout's stream leaves the lip fast. The scale cannot tell the
    tuner how fast (only the flow), so a stream 30 % faster for the same flow must land in the
    glass too: adapted for the model alone, some spout motions overshoot the glass."""
    control = load_control_parameters(os.path.join(CONFIG_DIR, 'pouring.yaml'), cell.liquid)
    model = BottleModel(cell.bottle, spout=True, liquid=control.liquid)
    glass = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
    amount, fill = 0.083, 0.69

    def spilled(adapted):
        poses = adapted.motion.transforms()
        return max(simulate_pour(variant, adapted.motion.time, poses, fill, glass,
                                 substep=0.02).spilled_before(amount)
                   for variant in jet_variants(model))

    def adapted(motion, jets):
        try:
            return adapt_motion(motion, model, fill, amount, glass, jets=jets)
        except RequestRefused:                 # spills even as recorded: not offered
            return None

    spout = [m for m in motions if pour_type(m.meta) == 'spout']
    model_only = [spilled(a) for a in (adapted(m, False) for m in spout) if a is not None]
    checked = [a for a in (adapted(m, True) for m in spout) if a is not None]
    assert max(model_only) > 0.005                       # the case exists in these motions
    assert len(checked) >= len(model_only) // 2          # a few refuse: they spill however tilted
    assert max(spilled(a) for a in checked) < 1e-4
    assert min(a.expected for a in checked) > amount     # and they still pour enough


@pytest.mark.parametrize('amount, fill, kind, seed', [(0.06, 0.45, 'normal', 1),
                                                       (0.035, 0.3, 'spout', 2)])
def test_closed_loop_pours_the_amount_where_open_loop_misses(pourer, motions, cell, amount,
                                                              fill, kind, seed):
    assert any(pour_type(m.meta) == kind for m in motions)
    plant = PlantParameters(seed=seed)          # noise and rounding of its own, nominal physics
    # the controller as tune_pouring left it on the simulated cell (the package's file)
    control = load_control_parameters(os.path.join(CONFIG_DIR, 'pouring.yaml'), cell.liquid)
    closed, opened = (simulate_amount_pour(pourer, motions, AmountRequest(amount, kind,
                                                                          open_loop=open_loop),
                                           fill, cell.named_states['pour_default'], plant,
                                           control)
                      for open_loop in (False, True))
    assert closed.success, closed.reason
    assert abs(closed.error) <= 0.005, closed           # the goal's maximum, on the scale
    assert closed.spilled < 0.0005
    assert closed.within_limits and opened.within_limits
    assert not math.isnan(closed.cut_time)              # ended by the loop, not the plan
    assert abs(opened.error) > 2 * abs(closed.error) + 0.002, opened


def test_a_glass_on_no_scale_is_poured_closed_on_the_wrist(pourer, motions, cell):
    """The bartender's other glasses stand on no scale: closed on the wrist sensor (its
    readings less the bottle's acceleration), the glass gets the amount within the goal's
    5 g, and the wrist's measure of it is within 2 g of the truth."""
    plant = PlantParameters(seed=1)
    control = load_control_parameters(os.path.join(CONFIG_DIR, 'pouring.yaml'), cell.liquid)
    lines = []
    result = simulate_amount_pour(pourer, motions, AmountRequest(0.06, 'normal', sensor='wrist'),
                                  0.45, cell.named_states['pour_default'], plant, control,
                                  injections=[Injection('scale_silent', after_flow=None,
                                                        at=0.0)], progress=lines.append)
    assert result.success, result.reason
    assert result.outcome.poured_by == 'wrist' and 'by the wrist sensor' in result.reason
    assert any(line.startswith('no glass scale') for line in lines)
    assert abs(result.poured - 0.06) <= 0.005, result       # the truth in the glass
    assert abs(result.measured - result.poured) <= 0.002
    assert result.spilled < 0.0005 and result.within_limits
    assert not math.isnan(result.cut_time)                  # ended by the loop


def test_a_plant_thirty_percent_off_is_still_poured_without_spilling(pourer, motions, cell):
    """The stated limit: 30 % away, the error may exceed the goal (see docs/results.md), but the
    loop still ends the pour, within the limits and without a spill; and says it missed."""
    plant = drawn_parameters(PlantParameters(seed=3), cell.bottle, 0.3,
                             np.random.default_rng(3))
    result = simulate_amount_pour(pourer, motions, AmountRequest(0.07, 'normal'), 0.4,
                                  cell.named_states['pour_default'], plant, ControlParameters())
    assert result.success == (abs(result.error) <= result.outcome.tolerance), result.reason
    assert result.success or result.reason.startswith('missed: '), result.reason
    assert result.spilled < 0.0005 and result.within_limits
    assert not math.isnan(result.cut_time)
    assert abs(result.error) < 0.035


def _told_the_truth(control, plant):
    """``control`` believing ``plant``'s own flow, lag and bottle (a perfect tune)."""
    liquid = dataclasses.replace(control.liquid, discharge_coefficient=(
        plant.liquid.discharge_coefficient * plant.liquid.viscosity_factor),
        glug_coefficient=plant.liquid.glug_coefficient)
    return dataclasses.replace(control, liquid=liquid, scale_lag=plant.scale.lag,
                               bottle_empty_mass=plant.bottle_empty_mass)


def test_a_motion_that_would_spill_as_the_pour_ends_gives_way_to_one_that_does_not(
        pourer, motions, cell):
    """On the +-30 % plant the stream leaves the lip 30 % slower than the model's for the same
    flow: a tune cannot see it. The first-ranked motion for 90 g from 340 g then spills as
    any cut brings the bottle upright (its slowing stream falls short of the rim), and the
    controller knows it only at the cut, when every way upright spills. The plan's dry run
    must see it before the arm moves and take another motion, which the plant pours clean."""
    plant = drawn_parameters(PlantParameters(seed=3), cell.bottle, 0.3,
                             np.random.default_rng(3))
    assert plant.liquid.viscosity_factor == pytest.approx(0.7)     # the slow stream
    control = _told_the_truth(
        load_control_parameters(os.path.join(CONFIG_DIR, 'pouring.yaml'), cell.liquid), plant)
    request, fill = AmountRequest(0.09, 'normal'), 0.34
    model = BottleModel(cell.bottle, liquid=control.liquid)
    glass = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
    home = cell.named_states['pour_default']
    unchecked = prepare_pour(pourer, motions, request, fill, home, PourParameters(), model,
                             glass)
    spill, at = ending_spill(pourer, unchecked.plan, unchecked.params, control, fill,
                             request.amount, False)
    assert spill > 3e-4 and abs(at - request.amount) < 0.01    # the case exists: 0.64 g
    checked = prepare_pour(pourer, motions, request, fill, home, PourParameters(), model,
                           glass, control=control)
    assert checked.adaptation.motion.meta.id != unchecked.adaptation.motion.meta.id
    assert f'motion {unchecked.adaptation.motion.meta.id}: ended at' in checked.tried[0]
    # with no other candidate to try, the spilling plan is taken, not the request refused
    only = prepare_pour(pourer, motions, request, fill, home, PourParameters(), model, glass,
                        tries=1, control=control)
    assert only.adaptation.motion.meta.id == unchecked.adaptation.motion.meta.id
    assert 'ended at' in only.tried[0]
    result = simulate_amount_pour(pourer, motions, request, fill, home, plant, control)
    assert result.success and result.motion == checked.adaptation.motion.meta.id
    assert result.spilled < 2e-5, result                  # what the ending check is for
    assert abs(result.error) < 0.005 and result.within_limits
