"""The held payload's acceleration from the joint state, and the force it puts on the wrist."""
import numpy as np
import pytest

from tams_pour.control.payload import GRAVITY_VECTOR, centre_acceleration, payload_force
from tams_pour.liquid.kernels import GRAVITY

TOOL2CENTRE = np.array([0.0, 0.0, 0.12])        # m, a bottle's centre ahead of the tool
Q0 = np.array([0.2, -1.3, 1.6, -1.8, -1.5, 0.4])
AMPLITUDE = np.array([0.3, 0.2, 0.25, 0.6, 0.4, 0.9])   # rad
RATE = np.array([1.1, 0.7, 0.9, 1.7, 1.3, 2.1])          # rad/s


def joint_state(t):
    """A smooth motion over all six joints: q, q', q'' at time t."""
    return (Q0 + AMPLITUDE * np.sin(RATE * t), AMPLITUDE * RATE * np.cos(RATE * t),
            -AMPLITUDE * RATE ** 2 * np.sin(RATE * t))


def centres(kin, q):
    frames = kin.fk(np.atleast_2d(q), 's_model_tool0')
    return frames[:, :3, :3] @ TOOL2CENTRE + frames[:, :3, 3]


@pytest.mark.parametrize('t', [0.0, 0.4, 1.3, 2.2])
def test_the_centres_acceleration_is_the_second_derivative_of_its_path(kin, t):
    # the reference: the point's own path over time, differenced with a step 100 times finer
    h = 1e-4
    path = centres(kin, np.array([joint_state(t + s)[0] for s in (-h, 0.0, h)]))
    reference = (path[0] - 2 * path[1] + path[2]) / h ** 2
    a = centre_acceleration(lambda q: centres(kin, q), *joint_state(t))
    assert np.linalg.norm(reference) > 0.5                  # m/s²: a motion, not a rest
    assert np.abs(a - reference).max() < 2e-3               # m/s²: 0.02 % of g


def test_at_rest_the_centre_does_not_accelerate(kin):
    a = centre_acceleration(lambda q: centres(kin, q), Q0, np.zeros(6), np.zeros(6))
    assert np.abs(a).max() < 1e-9


def test_the_payload_pulls_with_its_weight_less_what_accelerates_it():
    assert np.allclose(payload_force(0.8, np.zeros(3)), [0.0, 0.0, -0.8 * GRAVITY])
    # lifted at 0.5 m/s²: heavier by 0.4 N; swung sideways: the force leans against it
    assert np.allclose(payload_force(0.8, [0.0, 0.0, 0.5]), [0.0, 0.0, -0.8 * (GRAVITY + 0.5)])
    assert np.allclose(payload_force(0.8, [0.3, 0.0, 0.0]), 0.8 * (GRAVITY_VECTOR - [0.3, 0, 0]))
