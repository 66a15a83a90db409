"""The simulated scale and wrist sensor: lag, rounding, and the weight seen in the sensor frame."""
import math

import numpy as np
import pytest

from tams_pour.cell.sensors import ForceTorqueParameters, ScaleParameters
from tams_pour.geometry.transforms import matrix_from_rpy, transform_from
from tams_pour.liquid.model import GRAVITY
from tams_pour.sim.sensors import ForceTorqueSensor, KitchenScale, payload_wrench


def test_the_scale_follows_a_step_with_its_time_constant_and_rounds_to_its_resolution():
    scale = KitchenScale(ScaleParameters(lag=0.3, noise=0.0), load=0.2)
    for _ in range(30):                                   # 0.3 s in 10 ms steps
        scale.advance(0.3, 0.01)
    # a first-order lag reaches 1 - 1/e of a step after one time constant
    assert scale.filtered == pytest.approx(0.2 + 0.1 * (1 - math.exp(-1)), abs=1e-9)
    reading = scale.reading()
    assert reading == pytest.approx(round(scale.filtered / 1e-4) * 1e-4, abs=1e-12)
    assert abs(reading - scale.filtered) <= 0.5e-4 + 1e-12


def test_scale_noise_averages_out_and_is_seeded():
    a = KitchenScale(ScaleParameters(noise=5e-5), load=0.25, seed=3)
    b = KitchenScale(ScaleParameters(noise=5e-5), load=0.25, seed=3)
    readings = [a.reading() for _ in range(2000)]
    assert readings == [b.reading() for _ in range(2000)]
    assert np.mean(readings) == pytest.approx(0.25, abs=5e-6)
    assert np.std(readings) == pytest.approx(5.9e-5, rel=0.15)  # noise with the rounding


def test_bad_scale_parameters_are_refused():
    with pytest.raises(ValueError, match='scale parameters'):
        ScaleParameters(rate=0.0)


def test_payload_weight_in_a_tilted_sensor_frame():
    # the sensor turned 90 deg about x: its y axis points up, so the weight pulls along -y
    world2sensor = transform_from(matrix_from_rpy([math.pi / 2, 0, 0]), [0.3, 0.1, 1.0])
    force, torque = payload_wrench(world2sensor, 0.5, np.array([0.0, 0.0, 0.1]))
    assert np.allclose(force, [0.0, -0.5 * GRAVITY, 0.0], atol=1e-12)
    assert np.allclose(torque, np.cross([0, 0, 0.1], force))


def test_an_accelerating_payload_reads_its_weight_less_what_accelerates_it():
    # the same sensor turned 90 deg about x; the bottle's centre accelerating 0.4 m/s² up and
    # 0.3 m/s² along world x: m (g - a) in the sensor frame, 2 % heavier than at rest
    world2sensor = transform_from(matrix_from_rpy([math.pi / 2, 0, 0]), [0.3, 0.1, 1.0])
    force, _ = payload_wrench(world2sensor, 0.5, np.zeros(3), np.array([0.3, 0.0, 0.4]))
    expected_world = 0.5 * np.array([-0.3, 0.0, -GRAVITY - 0.4])
    assert np.allclose(force, world2sensor[:3, :3].T @ expected_world, atol=1e-12)
    assert np.linalg.norm(force) - 0.5 * GRAVITY == pytest.approx(0.2022, abs=1e-3)


def test_wrist_sensor_rounds_to_a_fifth_of_a_newton():
    sensor = ForceTorqueSensor(ForceTorqueParameters(noise=0.0, bias=(0.05, 0.0, 0.0)))
    force, _ = sensor.reading(np.eye(4), 0.4567, np.zeros(3))
    assert np.allclose(force, [0.0, 0.0, round(-0.4567 * GRAVITY / 0.2) * 0.2])


def test_a_zero_with_the_gripper_empty_takes_the_bias_out_and_one_held_the_bottle_too():
    bias = (0.4, -0.3, 0.8)
    sensor = ForceTorqueSensor(ForceTorqueParameters(noise=0.08, bias=bias, resolution=0.0),
                               seed=3)
    with pytest.raises(ValueError, match='no reading'):
        sensor.zero()
    empty, _ = sensor.reading(np.eye(4), 0.0, np.zeros(3))
    assert np.allclose(empty, bias, atol=0.3)
    sensor.zero()
    held = np.mean([sensor.reading(np.eye(4), 0.6, np.zeros(3))[0] for _ in range(400)], axis=0)
    # the zero's own noise: a mean of 16 readings, 0.02 N a joint
    assert np.allclose(held, [0.0, 0.0, -0.6 * GRAVITY], atol=0.07)
    sensor.zero()                                        # with the bottle held: it is gone
    again = np.mean([sensor.reading(np.eye(4), 0.6, np.zeros(3))[0] for _ in range(400)],
                    axis=0)
    assert np.allclose(again, 0.0, atol=0.07)
