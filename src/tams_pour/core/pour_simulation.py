"""The simulated cell in one process: a pour of a requested amount without ROS.

The same parts as the ROS nodes use (:class:`~tams_pour.core.arm_simulation.SimulatedArm`,
:class:`~tams_pour.core.liquid_plant.LiquidPlant` with its scale and wrist sensor, the
preparation of :mod:`tams_pour.core.amount_pour` and the loop of
:mod:`tams_pour.core.pour_loop`) on one simulated clock: the arm's state every 8 ms (its
125 Hz), the scale's readings at its rate, the controller every ``cycle``; a cut reaches the arm
``transmission`` s after the decision. For the unit tests and for ``tune_pouring``, which
repeats hundreds of pours; the acceptance tables run through the ROS interfaces.

The world frame here is the arm's base frame (z up, like the world's). Masses in kg, times in
seconds.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .amount_pour import (
    WEIGH_TIME,
    AmountRequest,
    check_request,
    fill_from_wrench,
    mouths_in_base,
    prepare_pour,
)
from .arm_simulation import SimulatedArm
from .errors import PlanningError, RequestRefused
from .evaluation import executed_limits
from .geometry import Array, transform_from
from .liquid import BottleModel, GlassGeometry
from .liquid_plant import LiquidPlant, PlantParameters
from .motion import Motion
from .planning import Pourer, PourParameters
from .pour_control import ControlParameters, PourController
from .pour_loop import PourLoop
from .pour_tuning import PourRecord

__all__ = ['SimulatedPour', 'simulate_amount_pour']

ARM_STEP = 0.008


@dataclass(frozen=True)
class SimulatedPour:
    """Outcome of one simulated pour, kg (``measured``: the settled scale less its tare)."""

    request: AmountRequest
    fill: float                      # the true fill
    fill_measured: float
    success: bool
    reason: str
    motion: int = -1
    poured: float = 0.0              # true, in the glass
    measured: float = 0.0
    spilled: float = 0.0
    predicted: float = float('nan')  # the controller's final at the cut
    predicted_spill: float = float('nan')   # what the controller expected the cut to spill
    cut_time: float = float('nan')   # s into the trajectory
    duration: float = 0.0            # s of the executed trajectory
    within_limits: bool = True
    record: PourRecord | None = field(default=None, repr=False)   # what the sensors saw

    @property
    def error(self) -> float:
        return self.measured - self.request.amount


def simulate_amount_pour(pourer: Pourer, motions: list[Motion], request: AmountRequest,
                         fill: float, q_home: Array, plant: PlantParameters,
                         control: ControlParameters, params: PourParameters = PourParameters(),
                         transmission: float = 0.005, settle: float = 2.0,
                         cycle_times: list[float] | None = None) -> SimulatedPour:
    """Pour ``request`` from a bottle holding ``fill`` kg, the arm at rest at ``q_home`` (6,),
    the glass at ``pourer.base2glass``, the physics of ``plant``, the controller believing
    ``control``; ``cycle_times`` collects the seconds each control cycle of the pour part took
    (wall clock, for ``bench/pour_loop.py``)."""
    cell = pourer.cell
    spout = request.kind == 'spout'
    def world2mouth(q: Array) -> Array:     # the base frame is this cell's world
        return mouths_in_base(pourer, q)
    glass = GlassGeometry.of(pourer.base2glass, cell.glass)
    liquid = LiquidPlant(cell.bottle, glass, plant, fill, spout)
    # the fill, weighed at rest by the wrist sensor for as long as the server weighs it
    base2tool = pourer.kin.fk(q_home, pourer.tool)
    centre = (pourer.tool2mouth @ transform_from(np.eye(3), [0, 0, -cell.bottle.height / 2]))
    samples = round(WEIGH_TIME * plant.force_torque.rate)
    forces = np.array([liquid.wrench(base2tool, centre[:3, 3], True)[0]
                       for _ in range(samples)])
    measured_fill = fill_from_wrench(forces, control.empty_mass(cell.bottle))
    model = BottleModel(cell.bottle, spout=spout, liquid=control.liquid)
    room = (cell.glass.capacity * model.liquid.density - liquid.state.in_glass)
    glass_frame = GlassGeometry(np.eye(4), cell.glass.inner_radius, cell.glass.inner_height)
    try:
        check_request(request, measured_fill, room, {m.meta.id: m for m in motions})
        prepared = prepare_pour(pourer, motions, request, measured_fill, q_home, params, model,
                                glass_frame, control=control)
    except (RequestRefused, PlanningError) as err:
        return SimulatedPour(request, fill, measured_fill, False, str(err))
    plan = prepared.plan
    arm = SimulatedArm(cell.joint_names, cell.limits, q_home)
    arm.execute(cell.joint_names, plan.trajectory.joint_trajectory(), 0.0, 0.0)
    controller = PourController(cell.bottle, glass, control, measured_fill, request.amount,
                                spout)
    tare = float(np.mean([liquid.scale.reading() for _ in range(5)]))   # 0.5 s at rest
    controller.set_tare(tare)
    limits = prepared.params.limits(cell.limits)
    loop = PourLoop.for_plan(plan, controller, world2mouth, limits,
                             lambda q: pourer.collision.first_collisions([q])[0] < 0)
    scale_period = 1.0 / plant.scale.rate
    t, next_scale, next_cycle, reading, read_at = 0.0, scale_period, 0.0, None, 0.0
    pending = None
    times, qs, qds, mouths, readings = [], [], [], [], []
    while t < arm.end_time + settle:
        state = arm.state(t)
        times.append(t)
        qs.append(state.q)
        qds.append(state.qd)
        mouths.append(world2mouth(state.q)[0])
        liquid.advance(t + ARM_STEP, mouths[-1])
        t = round(t + ARM_STEP, 9)
        if t >= next_scale - 1e-9:
            reading, read_at = liquid.scale.reading(), t
            readings.append((t, reading - tare))
            next_scale += scale_period
        if pending is not None and t >= pending[0]:
            arm.execute(cell.joint_names, pending[1].trajectory.joint_trajectory(),
                        pending[1].start, t)
            loop.commit(pending[1])
            pending = None
        if not request.open_loop and t >= next_cycle - 1e-9:
            began = time.perf_counter()
            cut = loop.cycle(t, reading, read_at) if pending is None else None
            if cycle_times is not None and loop.pour_window[0] <= t < loop.pour_window[1]:
                cycle_times.append(time.perf_counter() - began)
            reading, next_cycle = None, next_cycle + control.cycle
            if cut is not None:
                pending = (t + transmission, cut)
    within = executed_limits(np.array(times), np.array(qs), np.array(qds), cell.limits).within
    measured = liquid.scale.reading() - tare
    cut = loop.cut
    if request.open_loop:
        reason = 'replayed open loop'
    elif cut is None:
        reason = 'the plan ended before the prediction reached the target'
    else:
        reason = 'ended by the loop'
    return SimulatedPour(
        request, fill, measured_fill, True, reason, prepared.adaptation.motion.meta.id,
        poured=liquid.landed, measured=measured, spilled=liquid.spilled,
        predicted=cut.prediction.final if cut and cut.prediction else math.nan,
        predicted_spill=cut.prediction.spill if cut and cut.prediction else math.nan,
        cut_time=cut.start if cut else math.nan, duration=arm.end_time,
        within_limits=bool(within),
        record=PourRecord(np.array(times), np.array(mouths), np.array([r[0] for r in readings]),
                          np.array([r[1] for r in readings]), measured_fill, spout))
