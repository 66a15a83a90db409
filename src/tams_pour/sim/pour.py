"""A pour of a requested amount on the in-process cell, without ROS.

The amount-pour sequence (:class:`~tams_pour.control.sequence.AmountSequence`, the same
code ``/pourAmount`` runs) on the simulated cell of :mod:`tams_pour.sim.cell`:
the arm's state every 8 ms, the scale and the wrist sensor at their rates, goals reaching the
arm ``transmission`` s after they are sent, faults injected at exact times. For the unit tests,
the fault table's fast version and ``tune_pouring``'s fits, which repeat hundreds of pours; the
acceptance tables run through the ROS interfaces.

The world frame here is the arm's base frame (z up, like the world's). Masses in kg, times in
seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.amount import AmountOutcome, SequenceConfig
from ..control.controller import ControlParameters
from ..control.learning import Learning
from ..control.preparation import AmountRequest
from ..control.sequence import AmountSequence
from ..control.top_up import topped_up
from ..control.tuning import Record
from ..geometry.transforms import Array
from ..motion.motion import Motion
from ..planning.parameters import PourParameters
from ..planning.pourer import Pourer
from .cell import ServerKilled, SimulatedCell, Truth
from .plant import PlantParameters

__all__ = ['SimulatedPour', 'simulate_amount_pour']


@dataclass(frozen=True)
class SimulatedPour:
    """Outcome of one simulated pour, kg (``measured``: what the sequence measured, by the
    scale or the wrist sensor; ``poured``, ``spilled``: the truth)."""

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
    record: Record | None = field(default=None, repr=False)   # what the sensors saw
    outcome: AmountOutcome | None = field(default=None, repr=False)
    early: AmountOutcome | None = field(default=None, repr=False)  # the first report
    reported_at: float = float('nan')   # clock s of the first report
    truth: Truth | None = field(default=None, repr=False)
    killed: bool = False             # the sequence was killed (server_killed)

    @property
    def error(self) -> float:
        return self.measured - self.request.amount


def simulate_amount_pour(pourer: Pourer, motions: list[Motion], request: AmountRequest,
                         fill: float, q_home: Array, plant: PlantParameters,
                         control: ControlParameters, params: PourParameters = PourParameters(),
                         transmission: float = 0.005, settle: float = 2.0,
                         cycle_times: list[float] | None = None,
                         injections=(), config: SequenceConfig | None = None,
                         progress=None, arrival: float = 0.0, seed: int = 0,
                         learning: Learning | None = None) -> SimulatedPour:
    """Pour ``request`` from a bottle holding ``fill`` kg, the arm at rest at ``q_home`` (6,),
    the glass at ``pourer.base2glass``, the physics of ``plant``, the controller believing
    ``control``, the faults ``injections`` (:class:`~tams_pour.sim.cell.
    Injection`); the cell runs on ``settle`` s after the sequence ends (or is killed) for the
    truth. ``cycle_times`` collects the seconds each control cycle of the pour part took
    (wall clock, for ``bench/pour_loop.py``). ``arrival`` s is the median delay of a reading on
    its way to the sequence (seeded by ``seed``; :class:`~tams_pour.sim.cell.SimulatedCell`).
    With ``learning`` the controller believes its values instead of ``control``, and the pour
    updates them (:mod:`tams_pour.control.learning`)."""
    config = config or SequenceConfig()
    cell = SimulatedCell(pourer, plant, fill, q_home, request.kind == 'spout', transmission,
                         injections, arrival, seed)
    reports: list[tuple[float, AmountOutcome]] = []

    def sequence_of(believed: ControlParameters) -> AmountSequence:
        return AmountSequence(pourer, motions, cell.arm_port, cell.scale_port,
                              cell.wrist_port, cell.clock, believed, params, config, np.eye(4),
                              cancelled=cell.cancelled,
                              report=lambda o: reports.append((cell.t, o)),
                              progress=progress)
    killed = False
    try:
        outcome = (sequence_of(control).run(request) if learning is None else
                   _learning_pour(sequence_of, learning, request, config, progress))
    except ServerKilled:
        killed, outcome = True, None
    cell.run_until(cell.t + settle if not killed else
                   min(cell.arm.end_time_after(cell.t), cell.t + 60.0) + settle)
    truth = cell.truth
    if outcome is None:
        return SimulatedPour(request, fill, math.nan, False, 'the server was killed',
                             poured=cell.liquid.landed, measured=math.nan,
                             spilled=cell.liquid.spilled, truth=truth, killed=True)
    if cycle_times is not None and math.isfinite(outcome.t0):
        start, end = (outcome.t0 + x for x in outcome.pour_window)
        cycle_times.extend(wall for t, wall in cell.wall_cycles if start <= t < end)
    record = None
    times = np.asarray(truth.t)
    readings = outcome.readings
    if len(readings) >= 3 and math.isfinite(outcome.t0):
        keep = times >= outcome.t0 - config.start_delay
        record = Record(times[keep] - outcome.t0, np.asarray(truth.mouths)[keep],
                        readings[:, 0], readings[:, 1],
                        outcome.model_fill if math.isfinite(outcome.model_fill)
                        else outcome.fill, request.kind == 'spout')
    return SimulatedPour(
        request, fill, outcome.fill, outcome.success, outcome.reason, outcome.motion,
        poured=cell.liquid.landed, measured=outcome.poured, spilled=cell.liquid.spilled,
        predicted=outcome.predicted, predicted_spill=outcome.predicted_spill,
        cut_time=outcome.cut_time, duration=outcome.duration,
        within_limits=outcome.within_limits, record=record, outcome=outcome,
        early=reports[0][1] if reports else None,
        reported_at=reports[0][0] if reports else math.nan, truth=truth)


def _learning_pour(sequence_of, learning: Learning, request: AmountRequest,
                   config: SequenceConfig, progress) -> AmountOutcome:
    """``request`` on the learned values, each motion learned from; an untuned bottle's aimed
    short and topped up (:mod:`tams_pour.control.top_up`)."""
    def motion(wanted: AmountRequest, believed: ControlParameters, _) -> AmountOutcome:
        sequence = sequence_of(believed)
        outcome = sequence.run(wanted)
        line = learning.after_pour(sequence, wanted, outcome)
        if progress is not None:
            progress(line)
        return outcome
    return topped_up(request, learning.control(), config.tolerance_of(request.amount), motion,
                     learning.control)
