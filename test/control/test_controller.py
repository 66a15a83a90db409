"""The controller's observer and prediction, against a plant it does not know exactly."""
import math

import numpy as np
import pytest

from tams_pour.cell.sensors import ScaleParameters
from tams_pour.control.controller import Controller, ControlParameters
from tams_pour.control.observer import GlassObserver
from tams_pour.geometry.transforms import matrix_from_rpy, transform_from
from tams_pour.liquid.model import GlassGeometry
from tams_pour.liquid.stream import Stream
from tams_pour.sim.sensors import KitchenScale


def test_the_observer_finds_the_true_flow_and_undoes_the_scale_lag():
    params = ControlParameters(scale_lag=0.25)
    observer = GlassObserver(params)
    scale = KitchenScale(ScaleParameters(lag=0.25), load=0.0, seed=1)
    true_factor, dt, landed = 1.3, 0.02, 0.0
    for k in range(150):                                  # 3 s, a flow that swells and ebbs
        model_rate = 0.025 * math.sin(math.pi * k / 150)  # kg/s the model expects
        landed += true_factor * model_rate * dt
        for _ in range(2):
            scale.advance(landed, dt / 2)
        observer.predict(model_rate * dt, dt)
        if k % 5 == 4:                                     # 10 Hz readings
            observer.correct(scale.reading())
    assert observer.k == pytest.approx(true_factor, abs=0.05)
    assert observer.landed == pytest.approx(landed, abs=5e-4)
    # the bare reading is far behind while the flow goes on
    assert abs(scale.filtered - landed) > 3 * abs(observer.landed - landed)


def test_by_the_wrist_the_observer_reads_what_left_the_bottle():
    # the wrist weighs what left: landed and what is still in flight (here a steady 30 % of
    # what landed in the last 0.3 s); no lag, 10 g of noise a reading, 50 Hz
    params = ControlParameters(scale_lag=0.0, scale_noise=0.01 / math.sqrt(2))
    wrist, scale_like = GlassObserver(params), GlassObserver(params)
    rng = np.random.default_rng(4)
    true_factor, dt, landed = 1.2, 0.02, 0.0
    for k in range(200):                                  # 4 s of a swelling, ebbing flow
        model_rate = 0.03 * math.sin(math.pi * k / 200)
        in_flight_model = model_rate * 0.3
        landed += true_factor * model_rate * dt
        left = landed + true_factor * in_flight_model + rng.normal(0.0, 0.01 / math.sqrt(2))
        for observer in (wrist, scale_like):
            observer.predict(model_rate * dt, dt)
        wrist.correct(left, in_flight_model)
        scale_like.correct(left)
        if k == 120:
            at_peak = (wrist.landed - landed, scale_like.landed - landed)
    assert wrist.k == pytest.approx(true_factor, abs=0.1)
    assert abs(at_peak[0]) < 0.002                        # kg, while the stream is in the air
    assert at_peak[1] > 0.004                             # read as landed, it is grams ahead


def test_a_fill_reweighed_before_the_flow_moves_the_onset_and_not_after(cell):
    glass = GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)
    controller = Controller(cell.bottle, glass, ControlParameters(), fill=0.5, target=0.05)
    controller.set_tare(0.21)
    onset = controller.onset()
    controller.reweigh(0.49)
    assert controller.fill == 0.49 and controller.shadow.fill == pytest.approx(0.49)
    assert controller.onset() > onset                     # less liquid: it flows later
    tilted = transform_from(matrix_from_rpy([0, math.radians(110), 0]), [0, 0, 0.95])
    for k in range(1, 20):
        controller.advance(0.02 * k, tilted, None)
    with pytest.raises(ValueError, match='only before the flow'):
        controller.reweigh(0.5)


def test_prediction_counts_what_runs_out_while_the_bottle_comes_upright(cell):
    glass = GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)
    controller = Controller(cell.bottle, glass, ControlParameters(), fill=0.5,
                                target=0.05)
    controller.set_tare(0.21)

    def pose(tilt_deg):
        return transform_from(matrix_from_rpy([0, math.radians(tilt_deg), 0]), [0, 0, 0.95])
    upright_at_once = np.array([pose(0)] * 10)
    slowly = np.array([pose(t) for t in np.linspace(110, 0, 60)])
    for k in range(1, 50):                                # pour for a second at 110 deg
        controller.advance(0.02 * k, pose(110), None)
    quick = controller.predict(lambda s: np.array([pose(110)] * len(s)), 0.0, upright_at_once, 0.02)
    slow = controller.predict(lambda s: np.array([pose(110)] * len(s)), 0.0, slowly, 0.02)
    assert quick.in_flight > 0.0 and quick.to_come == 0.0
    assert slow.to_come > 0.005                            # more than 5 g on the way back
    assert slow.final == pytest.approx(quick.final + slow.to_come, abs=1e-9)


def test_a_reading_before_the_tare_is_refused(cell):
    glass = GlassGeometry.of(np.eye(4), cell.glass)
    controller = Controller(cell.bottle, glass, ControlParameters(), 0.3, 0.05)
    with pytest.raises(ValueError, match='before the tare'):
        controller.advance(0.0, np.eye(4), 0.21)


def test_the_cut_is_timed_by_the_last_cycles_real_duration(cell):
    """Two predictions 50 ms apart (a late cycle, as through ROS) that rose by 10 g, 4 g short
    of the target: the target is reached 40 % of that cycle on, 20 ms, not 40 % of the
    nominal 20 ms cycle."""
    glass = GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)
    controller = Controller(cell.bottle, glass, ControlParameters(cycle=0.02), fill=0.5,
                                target=0.05)
    controller.set_tare(0.21)
    tilted = transform_from(matrix_from_rpy([0, math.radians(110), 0]), [0, 0, 0.95])
    upright = np.array([transform_from(np.eye(3), [0, 0, 0.95])] * 5)
    ahead = lambda s: np.array([tilted] * len(s))           # noqa: E731
    controller.advance(0.0, tilted, None)
    first = controller.predict(ahead, 0.0, upright, 0.02)
    controller.advance(0.05, tilted, None)
    second = controller.predict(ahead, 0.0, upright, 0.02)
    step = second.final - first.final
    assert step > 0 and second.final < controller.target
    controller.target = second.final + 0.4 * step            # 40 % of the last step short
    controller.history.pop()
    again = controller.predict(ahead, 0.0, upright, 0.02)
    assert again.reach == pytest.approx(0.4 * 0.05, rel=1e-6)


def test_the_tuned_flow_prior_holds_through_the_approach_until_liquid_lands():
    """Seconds of approach with nothing landing tell the filter nothing of k: its spread at
    the onset is still the tuned one, and the first grams, read to the scale's 0.1 g, do not
    swing k (a drift over the approach widened it 2.4-fold, and k then swung by 10 %)."""
    params = ControlParameters(scale_lag=0.2, flow_spread=0.05)
    scale = KitchenScale(ScaleParameters(lag=0.2, noise=0.0), load=0.0, seed=2)
    observer = GlassObserver(params)
    dt, landed, worst = 0.02, 0.0, 0.0
    for k in range(300):                         # 5 s still, then the flow swells over 1 s
        rate = 0.0 if k < 250 else 0.01 * (k - 250) / 50          # kg/s, the model's = true
        landed += rate * dt
        scale.advance(landed, dt)
        observer.predict(rate * dt, dt)
        if k % 5 == 4:
            observer.correct(scale.reading())
        if k == 249:
            assert math.sqrt(observer.P[2, 2]) == pytest.approx(0.05, rel=0.01)
        if landed > 5e-4:                       # from half a gram on
            worst = max(worst, abs(observer.k - 1.0))
    assert landed > 2e-3
    assert worst < 0.04


def test_a_refused_cut_is_withdrawn_and_the_motion_it_was_to_replace_goes_on(cell, pourer):
    """The arm refuses a cut that reaches it after its start (it never runs): the loop takes
    it back, commands the motion before it again, and decides anew."""
    from tams_pour.control.evaluation import mouth_path
    from tams_pour.control.loop import Loop
    from tams_pour.planning.transport_timing import move_to
    q0 = np.asarray(cell.named_states['pour_default'], dtype=float)
    tilted = q0 + [0, 0, 0, 0, 0, 1.2]
    rest = (q0, np.zeros(6), np.zeros(6))
    trajectory = move_to([tilted, q0], cell.limits, rest)
    retreat = move_to([q0 + [0.1, 0, 0, 0, 0, 0]], cell.limits, rest)
    kin = pourer.kin
    glass = GlassGeometry(transform_from(np.eye(3), [0.5, 0.2, 0.0]), 0.035, 0.1)
    controller = Controller(cell.bottle, glass, ControlParameters(), 0.4, 0.05)
    controller.set_tare(0.2)

    def world2mouth(q):
        return mouth_path(kin, np.atleast_2d(q), np.eye(4), np.eye(4), cell.tool_frame)
    loop = Loop(trajectory, (0.0, trajectory.t[-1]), retreat, controller, world2mouth,
                    cell.limits, lambda q: True)
    before = loop.commanded(1.5)
    cut = loop.cancel(0.5)
    assert cut is not None
    loop.commit(cut)
    assert np.abs(loop.commanded(1.5)[0] - before[0]).max() > 1e-3     # the cut commands now
    assert loop.withdraw() is cut and loop.cut is None
    for now, then in zip(loop.commanded(1.5), before):
        assert np.allclose(now, then)
    assert loop.cancel(0.6) is not None                    # and it can be cut again
    with pytest.raises(ValueError, match='no goal'):
        loop.withdraw()


def test_a_lease_follows_the_plan_for_its_horizon_then_comes_upright(pourer, cell):
    """The goal the arm holds while healthy: the plan up to ``start + horizon``, then the way
    upright a cut from there takes; renewed, the plan goes on; a cut after a lease's end is
    not offered (its way upright comes first)."""
    from tams_pour.control.evaluation import mouth_path
    from tams_pour.control.loop import Loop
    from tams_pour.planning.transport_timing import move_to
    q0 = np.asarray(cell.named_states['pour_default'], dtype=float)
    rest = (q0, np.zeros(6), np.zeros(6))
    trajectory = move_to([q0 + [0, 0, 0, 0, 0, 2.2], q0], cell.limits, rest)  # to 126 deg
    retreat = move_to([q0 + [0.1, 0, 0, 0, 0, 0]], cell.limits, rest)
    glass = GlassGeometry(transform_from(np.eye(3), [0.5, 0.2, 0.0]), 0.035, 0.1)
    controller = Controller(cell.bottle, glass, ControlParameters(), 0.4, 0.05)
    controller.set_tare(0.2)

    def world2mouth(q):
        return mouth_path(pourer.kin, np.atleast_2d(q), np.eye(4), np.eye(4), cell.tool_frame)
    loop = Loop(trajectory, (0.0, trajectory.t[-1]), retreat, controller, world2mouth,
                    cell.limits, lambda q: True)
    plan = loop.commanded(0.9)
    lease = loop.lease(0.2, 0.5)
    assert lease.end == pytest.approx(0.7)
    loop.commit_lease(lease)
    # on the plan before the lease's end, off it after
    assert np.allclose(loop.commanded(0.65)[0], loop._plan.sample([0.65])[0][0], atol=1e-9)
    assert np.abs(loop.commanded(0.9)[0] - plan[0]).max() > 1e-3
    assert np.allclose(loop.commanded(lease.trajectory.t[-1])[1], 0, atol=1e-6)  # at rest
    assert loop.held_until == pytest.approx(0.7)
    assert loop.stop(0.75) is None                        # its way upright has begun
    assert loop.stop(0.5) is not None
    renewed = loop.lease(0.6, 0.5)
    loop.commit_lease(renewed)
    assert np.allclose(loop.commanded(0.9)[0], plan[0], atol=1e-9)    # the plan goes on
    assert loop.withdraw() is None and loop.held_until == pytest.approx(0.7)


def test_a_reading_that_arrives_a_cycle_late_reads_the_same_flow(cell):
    """Through ROS a scale reading can reach the cycle after the one it was taken in: the
    controller's state is then past the reading's time. Compared with the present state, a
    rising flow read a cycle late looks weaker (the flow factor falls, the cut comes late:
    overshoots of 3-5 g through ROS); moved to the present by the model's change it reads the
    flow the reading on time does. The plant is the controller's own model here (k = 1)."""
    glass = GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)
    params = ControlParameters(scale_lag=0.25, flow_spread=0.05)

    def pose(t):                                    # tilting on from 80 deg at 15 deg/s
        tilt = math.radians(80 + 15 * t)
        return transform_from(matrix_from_rpy([0, tilt, 0]), [0, 0, 0.95])
    truth = Stream(cell.bottle, glass, params.liquid, 0.0)
    truth.set_fill(0.5)
    scale = KitchenScale(ScaleParameters(lag=0.25, noise=0.0, resolution=0.0), load=0.0)
    on_time, late = (Controller(cell.bottle, glass, params, 0.5, 0.2) for _ in range(2))
    for controller in (on_time, late):
        controller.set_tare(0.0)
    dt, pending, worst = 0.02, (None, None), {on_time: 0.0, late: 0.0}
    for k in range(1, 201):
        t, middle = k * dt, pose((k - 0.5) * dt)
        truth.advance(t, middle)
        scale.advance(truth.landed, dt)
        reading = (scale.reading(), t) if k % 5 == 0 else (None, None)
        on_time.advance(t, middle, *reading)
        late.advance(t, middle, *pending)
        pending = reading
        if truth.landed > 0.002:
            for controller in worst:
                worst[controller] = max(worst[controller], abs(controller.observer.k - 1.0))
    assert truth.landed > 0.03
    assert worst[on_time] < 0.01 and worst[late] < 0.01, worst


def _pour_weighed_wrong(cell, weighed: float, fill_spread: float) -> tuple[Controller, Stream]:
    """A bottle holding 450 g weighed as ``weighed`` kg (its empty mass off), tilted on from
    60 deg at 6 deg/s over the glass until 20 g have landed, the scale read at 10 Hz; the plant
    is the controller's own model but for the fill."""
    glass = GlassGeometry.of(transform_from(np.eye(3), [0.0, 0.0, 0.8]), cell.glass)
    params = ControlParameters(scale_lag=0.25, flow_spread=0.3, fill_spread=fill_spread)

    def pose(t):
        tilt = math.radians(60 + 6 * t)
        return transform_from(matrix_from_rpy([0, tilt, 0]), [0, 0, 0.95])
    truth = Stream(cell.bottle, glass, params.liquid, 0.45)
    scale = KitchenScale(ScaleParameters(lag=0.25), load=0.0, seed=3)
    controller = Controller(cell.bottle, glass, params, weighed, 0.2)
    controller.set_tare(scale.reading())
    dt, k = 0.02, 0
    while truth.landed < 0.02:
        k += 1
        t, middle = k * dt, pose((k - 0.5) * dt)
        truth.advance(t, middle)
        scale.advance(truth.landed, dt)
        controller.advance(t, middle, scale.reading() if k % 5 == 0 else None, t)
    return controller, truth


def test_a_bottle_weighed_40_g_too_full_is_found_by_where_its_flow_starts(cell):
    """The model expects the flow about a degree before it comes. Taken as a weak flow, the onset
    sends the flow factor to its floor and the filter then lags the real flow (the old
    controller, which took the weighed fill as the truth); weighing the fills the empty
    bottle's spread allows, the readings pick the one 38 g less (the nearest of the grid's,
    19 g apart) and the flow factor stays near the truth's 1."""
    taken, truth = _pour_weighed_wrong(cell, 0.49, fill_spread=0.0)
    weighed, _ = _pour_weighed_wrong(cell, 0.49, fill_spread=0.038)
    assert weighed.fill_offset == pytest.approx(-0.038)
    assert abs(weighed.observer.k - 1.0) < 0.06
    assert weighed.observer.landed == pytest.approx(truth.landed, abs=5e-4)
    # the fill taken as weighed: the flow factor 0.66, the landed 2.3 g low (at 20 g)
    assert taken.fill_offset == 0.0
    assert abs(taken.observer.k - 1.0) > 0.2
    assert abs(taken.observer.landed - truth.landed) > 1.5e-3
