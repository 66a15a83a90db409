"""Self-collision: every pair of body classes is checked except the commented exclusions.

Distances are checked against an independent brute-force value (points sampled densely along
each capsule's segment), and for every checked pair of body classes that the arm can bring
together a configuration is found where that pair overlaps deepest: the model must collide
there and name the pair (it names another if the pair is not checked).
"""
import itertools

import numpy as np
import pytest

from tams_pour.arm.collision import SELF_EXCLUDED, SELF_MARGIN
from tams_pour.planning.pourer import Pourer

CLASSES = ('base_link', 'shoulder_link', 'upper_arm_link', 'forearm_link', 'wrist_1_link',
           'wrist_2_link', 'wrist_3_link', 'ft150_link', 'wireless_link', 's_model_palm',
           'fingers', 'bottle')
# pairs the capsule geometry keeps apart in every configuration (their least distance over
# the random configurations below, m): checked, but no configuration can make them meet
CANNOT_MEET = {('base_link', 'upper_arm_link'): 0.0069, ('forearm_link', 'wrist_2_link'): 0.008,
               ('wrist_1_link', 'wrist_3_link'): 0.0097, ('wrist_1_link', 'ft150_link'): 0.0122,
               ('wrist_1_link', 'wireless_link'): 0.0158, ('wrist_1_link', 's_model_palm'): 0.0337,
               ('wrist_1_link', 'fingers'): 0.0704, ('wrist_1_link', 'bottle'): 0.1274,
               ('wrist_2_link', 'wireless_link'): 0.0348, ('wrist_2_link', 's_model_palm'): 0.0898,
               ('wrist_2_link', 'fingers'): 0.1498, ('wrist_2_link', 'bottle'): 0.2123,
               ('wrist_3_link', 'fingers'): 0.0804, ('ft150_link', 'fingers'): 0.0484,
               ('wireless_link', 'fingers'): 0.0205}


@pytest.fixture(scope='module')
def model(cell):
    return Pourer(cell).collision


@pytest.fixture(scope='module')
def samples(cell, model):
    rng = np.random.default_rng(7)
    q = rng.uniform(cell.limits.lower, cell.limits.upper, (4000, 6))
    q[:, 2] = rng.uniform(-np.pi, np.pi, len(q))          # the elbow turns +-pi
    return q


def brute_force(model, q, pairs, points=41):
    """Pair surface distances (m, pairs) from ``points`` points along each segment; never
    below the true distance, above it by at most half the point spacing."""
    a, b, r = model.segments(q)
    s = np.linspace(0, 1, points)[:, None]
    out = np.empty((len(q), len(pairs)))
    for k, (i, j) in enumerate(pairs):
        pi = a[:, i, None, :] + (b - a)[:, i, None, :] * s            # (m, 41, 3)
        pj = a[:, j, None, :] + (b - a)[:, j, None, :] * s
        d = np.linalg.norm(pi[:, :, None] - pj[:, None], axis=-1).min(axis=(1, 2))
        out[:, k] = d - r[i] - r[j]
    return out


def test_every_class_pair_is_checked_except_the_exclusions(model):
    checked = {tuple(sorted(name.split('-'))) for name in model.self_pair_names}
    for a, b in itertools.combinations(CLASSES, 2):
        pair = tuple(sorted((a, b)))
        assert (pair in checked) != (frozenset(pair) in SELF_EXCLUDED), pair
    # the capsule pairs behind each class pair: all of them, not a chosen few
    for a, b in checked:
        n = sum(1 for x, y in itertools.combinations(model.classes, 2) if {x, y} == {a, b})
        assert model.self_pair_names.count(f'{a}-{b}') + model.self_pair_names.count(
            f'{b}-{a}') == n


def test_issue_configuration_palm_in_forearm_collides(model):
    q = np.array([-1.09, 2.246, 1.573, 2.586, 2.196, 2.772])
    clearance, what = model.clearance(q)
    assert model.colliding(q)[0]
    assert what[0] == 'self (forearm_link-s_model_palm)'
    assert clearance[0] < -0.07                       # the palm sinks ~79 mm into the forearm


def test_self_distances_equal_a_brute_force_value(model, samples):
    q = samples[:400]
    a, b, r = model.segments(q)
    fast = model.self_distances(a, b, r)
    slow = brute_force(model, q, model.self_pairs)
    assert np.abs(fast - slow).max() < 2e-3          # point spacing of the brute force


@pytest.mark.slow
def test_each_pair_that_can_meet_collides_where_it_overlaps(model, samples):
    # candidate pairs: all capsule pairs of different classes, checked or not
    pairs = [(i, j) for i, j in itertools.combinations(range(len(model.capsules)), 2)
             if model.classes[i] != model.classes[j]]
    slow = brute_force(model, samples, pairs, points=31)
    a, b, r = model.segments(samples)
    fast = model.self_distances(a, b, r)
    names = np.array(model.self_pair_names)
    for x, y in itertools.combinations(CLASSES, 2):
        mine = [k for k, (i, j) in enumerate(pairs)
                if {model.classes[i], model.classes[j]} == {x, y}]
        overlap = slow[:, mine].min(axis=1)
        if frozenset((x, y)) in SELF_EXCLUDED:
            continue
        if (x, y) in CANNOT_MEET:
            assert overlap.min() == pytest.approx(CANNOT_MEET[x, y], abs=2e-3), f'{x}-{y}'
            continue
        hits = np.flatnonzero(overlap < -0.005)
        assert len(hits), f'no configuration found where {x} and {y} overlap'
        checked = (names == f'{x}-{y}') | (names == f'{y}-{x}')
        assert checked.any(), f'{x}-{y} is not checked'
        assert np.all(fast[hits][:, checked].min(axis=1) < -0.004), f'{x}-{y}'
        assert model.colliding(samples[hits]).all(), f'{x}-{y}'


@pytest.mark.slow
def test_free_states_are_free(model, cell, samples):
    assert not model.colliding(cell.named_states['pour_default'])[0]
    slow = brute_force(model, samples[:1500], model.self_pairs)
    # clear by the margin and 1.5 mm (the base and the upper arm stay 6.9 mm apart): the model
    # must not see a self-collision
    free = samples[:1500][slow.min(axis=1) > SELF_MARGIN + 0.0015]
    assert len(free) > 100
    distance, _ = model.self_clearance(free)
    assert np.all(distance > SELF_MARGIN)


def test_first_collisions_equal_the_state_by_state_check(model, cell):
    # smooth random joint paths from the pour pose, some into collision (table, glass, self)
    rng = np.random.default_rng(11)
    q0 = cell.named_states['pour_default']
    paths = []
    for _ in range(40):
        direction = rng.normal(0.0, 1.0, 6)
        steps = np.linspace(0.0, rng.uniform(0.3, 2.5), int(rng.integers(5, 300)))[:, None]
        paths.append(q0 + steps * direction / np.linalg.norm(direction))
    exact = []
    for path in paths:
        hit = model.clearance(path)[0] < model.margin          # the vectorised distances
        exact.append(int(np.argmax(hit)) if hit.any() else -1)
        assert np.array_equal(model.colliding(path), hit)
    assert 5 < sum(e > 0 for e in exact) < 35                 # both kinds are there
    assert model.first_collisions(paths) == exact                  # anchors as needed
    assert model.first_collisions(paths, reanchor=-1) == exact     # every state an anchor
    assert model.first_collisions(paths, reanchor=10 ** 6) == exact  # one anchor per path
    assert model.first_collisions([]) == []
