"""Plausibility of the liquid outflow model (thesis 4.1, 7.3.3)."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import rotation_about_axis, transform_from
from tams_pour.liquid.model import (
    BottleModel,
    GlassGeometry,
    PourState,
    jet_variants,
    simulate_pour,
)


@pytest.fixture(scope='module')
def model(cell):
    return BottleModel(cell.bottle)


@pytest.fixture(scope='module')
def glass():
    return GlassGeometry(np.eye(4), 0.034, 0.107)


def mouth_poses(tilt, edge=0.045, height=0.147):
    """Mouth above the glass edge, tilted towards the glass axis."""
    return np.array([transform_from(rotation_about_axis([0, -1, 0], a), [edge, 0, height])
                     for a in tilt])


def human_tilt(t, peak_deg):
    return np.interp(t, [0, 1.2, 2.2, 3.0, 4.0],
                     np.radians([30, peak_deg, peak_deg, 30, 20]))


def test_typical_thesis_pour_56_g_from_640_g_with_1_to_3_s_of_flow(model, glass):
    t = np.arange(0, 4, 1 / 240)
    results = {pk: simulate_pour(model, t, mouth_poses(human_tilt(t, pk)), 0.640, glass)
               for pk in (84, 85, 86, 87)}
    amounts = {pk: r.poured * 1000 for pk, r in results.items()}
    # a peak tilt between 84 and 87 deg gives the 56 g of table 7.2
    assert min(amounts.values()) < 56 < max(amounts.values()), amounts
    for r in results.values():
        assert 1.0 <= r.outflow_duration <= 3.0
        assert r.spilled[-1] < 0.5e-3


def test_full_bottle_starts_pouring_at_a_smaller_tilt_than_a_nearly_empty_one(model):
    full, half, empty = (np.degrees(model.onset_tilt(v)) for v in (700e-6, 350e-6, 30e-6))
    assert full < half < empty
    assert full < 80 and empty > 95


def test_upside_down_full_bottle_empties_at_tens_of_ml_per_second(model, cell):
    # an unlimited orifice would give hundreds of ml/s
    r = cell.bottle.mouth_radius
    orifice = 0.62 * np.pi * r ** 2 * np.sqrt(2 * 9.81 * cell.bottle.height)
    assert orifice > 300e-6
    sink = GlassGeometry(np.eye(4), 1.0, 10.0)
    state = PourState(model, sink, 0.75)
    upside_down = transform_from(rotation_about_axis([0, 1, 0], np.pi), [0, 0, 0.5])
    elapsed = 0.0
    while state.bottle > 0.05:
        state.step(upside_down, 0.05)
        elapsed += 0.05
    rate = 0.70 / elapsed * 1e3                      # kg/s of water -> ml/s
    assert 15 < rate < 90
    q, _, glugging = model.outflow(np.pi, 700e-6)
    assert glugging and q < orifice / 5


def test_mass_is_conserved(model, glass):
    t = np.arange(0, 6, 1 / 240)
    tilt = np.interp(t, [0, 2, 4, 6], np.radians([0, 170, 170, 0]))
    # pour partly beside the glass so that some is spilled
    r = simulate_pour(model, t, mouth_poses(tilt, edge=0.06), 0.5, glass)
    total = r.bottle + r.glass + r.spilled
    assert np.abs(total - 0.5).max() < 1e-12
    assert r.spilled[-1] > 0.001 and r.glass[-1] > 0.001


def test_a_slower_stream_of_the_same_flow_falls_short_of_the_glass(model, glass):
    """The cheap check of the control cycle (the landing of a stream 30 % slower and faster,
    :attr:`PourState.jet_spilled`) spills what whole pours of :func:`jet_variants` spill."""
    t = np.arange(0, 4, 1 / 240)
    poses = mouth_poses(human_tilt(t, 95))
    state = PourState(model, glass, 0.5, jet_speeds=(0.7, 1.3))
    for i in range(1, len(t)):
        state.step(poses[i - 1], t[i] - t[i - 1])
    whole = [simulate_pour(variant, t, poses, 0.5, glass) for variant in jet_variants(model)]
    assert all(w.poured + w.spilled[-1] == pytest.approx(state.in_glass + state.spilled, abs=1e-6)
               for w in whole)                          # the same flow
    assert state.jet_spilled == pytest.approx([w.spilled[-1] for w in whole], abs=1e-6)
    assert state.spilled < 1e-4 and state.jet_spilled[0] > 0.01   # the slow one falls short


def test_pouring_beside_the_glass_spills_everything(model, glass):
    t = np.arange(0, 3, 1 / 240)
    r = simulate_pour(model, t, mouth_poses(human_tilt(t[:], 100), edge=0.25), 0.6, glass)
    assert r.glass[-1] == 0.0 and r.spilled[-1] > 0.02


def test_spout_moves_the_lip_and_removes_glugging(cell):
    spout = BottleModel(cell.bottle, spout=True)
    plain = BottleModel(cell.bottle)
    assert spout.mouth_radius < plain.mouth_radius
    assert spout.outflow(np.pi, 600e-6)[2] is False
    assert plain.outflow(np.pi, 600e-6)[2] is True


def test_viscosity_factor_slows_the_flow(cell):
    from tams_pour.liquid.model import LiquidParameters
    water = BottleModel(cell.bottle)
    syrup = BottleModel(cell.bottle, liquid=LiquidParameters(viscosity_factor=0.3))
    theta = np.radians(80)
    assert syrup.outflow(theta, 700e-6)[0] == pytest.approx(0.3 * water.outflow(theta, 700e-6)[0])


def test_bad_input(model, glass):
    with pytest.raises(ValueError, match='does not fit the bottle'):
        simulate_pour(model, [0, 1], mouth_poses([0, 0]), 5.0, glass)
    with pytest.raises(ValueError, match='NaN'):
        simulate_pour(model, [0, 1], np.full((2, 4, 4), np.nan), 0.1, glass)


def test_surface_height_inverts_the_tilts_volume_row_as_numpy_does(model):
    """The compiled inversion (:func:`liquid_kernels.surface_height`) against ``np.interp`` of
    the tilt's row, interpolated between the table's rows: off the grid, on it, in the flat
    stretches of a full or empty bottle, and beyond both ends."""
    table, h_grid = model.table, model.h_grid
    for theta in np.radians([0.0, 0.3, 37.1, 89.9, 90.0, 133.7, 180.0]):
        pos = theta / np.pi * (len(table) - 1)
        i = min(int(pos), len(table) - 2)
        row = (1 - (pos - i)) * table[i] + (pos - i) * table[i + 1]
        volumes = np.concatenate([[-1e-6, 0.0, row[350], row[-1], 2 * row[-1]],
                                  np.linspace(0.0, row[-1], 97)])
        got = [model.surface_height(theta, v) for v in volumes]
        assert got == pytest.approx(np.interp(volumes, row, h_grid), abs=1e-12)


def test_steps_along_poses_are_the_single_steps_and_end_once_upright(model, glass):
    """:meth:`PourState.steps` (the controller's way upright in one call) takes the same steps
    as :meth:`PourState.step` pose by pose, and with ``upright_from`` ends at the first step
    without flow that holds what is left."""
    t = np.arange(0, 4, 0.02)
    poses = mouth_poses(human_tilt(t, 95))
    one, many = (PourState(model, glass, 0.5, jet_speeds=(0.7, 1.3)) for _ in range(2))
    rates = [one.step(pose, 0.02, substep=0.01)[0] for pose in poses]
    got, _, taken = many.steps(poses, np.full(len(t), 0.02), np.full(len(t), 0.01))
    assert taken == len(t) and got == pytest.approx(rates, abs=1e-12)
    assert (many.bottle, many.in_glass, many.spilled, *many.jet_spilled) == pytest.approx(
        (one.bottle, one.in_glass, one.spilled, *one.jet_spilled), abs=1e-12)
    flowing = np.flatnonzero(np.array(rates) > 0)
    after = flowing[-1] + 1                       # the first step of the tilt back without flow
    upright = PourState(model, glass, 0.5)
    _, _, taken = upright.steps(poses, np.full(len(t), 0.02), np.full(len(t), 0.01),
                                upright_from=flowing[0])
    assert taken == after + 1 and upright.bottle == pytest.approx(one.bottle, abs=1e-12)
