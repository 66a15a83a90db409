"""Preparing a pour of a requested amount: check the goal, measure, choose, adapt, plan.

What ``/pourAmount`` does before the arm moves (thesis 4.2, table 4.1), shared by the action
server (:mod:`tams_pour.ros.amount_service`) and the in-process cell
(:mod:`tams_pour.sim.pour`):

1. the goal is checked: a known type, an amount > 0 that the bottle holds now and the glass
   still takes, finite numbers, a known motion id of that type (or -1);
2. the bottle's fill is what the wrist sensor weighs at rest minus the empty bottle (the
   bottle table's, or the one ``tune_pouring`` found: :func:`fill_from_wrench`);
3. the recorded motions of the type are ranked for amount and fill, adapted
   (:mod:`tams_pour.control.adaptation`) and planned in that order until one plan succeeds, the
   transports with an upright tolerance that follows the fill (:func:`transport_tolerance`,
   thesis 8.3.3.2: the emptier the bottle, the freer the tilt);
4. a closed-loop plan must also *end* without spilling: the loop is run dry on it with the
   controller's model as the plant (:func:`ending_spill`), and a plan whose cuts near the
   amount the model sees spilling (a stream slower than the model's falls short of the glass
   as the bottle comes upright, for any cut of a motion held high and off the glass's centre:
   0.15 g at 90 g and up to 3.6 g at 70 g on the +-30 % plant's high motion 153) gives way to
   the next candidate; when none ends clean, the one that spills least is taken.

Masses in kg, angles in rad.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import numpy as np

from ..errors import Canceled, PlanningError, RequestRefused
from ..geometry.transforms import Array
from ..liquid.model import GRAVITY, BottleModel, GlassGeometry, jet_variants, simulate_pour
from ..motion.analysis import rank_by_amounts
from ..motion.motion import Motion
from ..planning.parameters import PourParameters
from ..planning.plan import Plan
from ..planning.pourer import Pourer
from .adaptation import POUR_TYPES, Adaptation, adapt_motion, choose_and_adapt, pour_type
from .controller import Controller, ControlParameters
from .evaluation import mouth_path
from .loop import SPILL_TOLERANCE, Loop

__all__ = ['AmountRequest', 'check_amount', 'check_form', 'check_request', 'fill_from_wrench',
           'transport_tolerance',
           'PreparedPour', 'prepare_pour', 'planned_spill', 'ending_spill', 'mouths_in_base',
           'WEIGH_TIME']

#: below the onset of the fill, the transports keep this much tilt in reserve: the quasi-static
#: liquid model knows no sloshing, and a transport accelerates
TRANSPORT_RESERVE = math.radians(30.0)
TRANSPORT_TOLERANCE = (math.radians(20.0), math.radians(60.0))
# s of wrist sensor readings at rest for the fill: the FT150's noise (0.08 N, 8 g) averages
# to 0.6 g over 2 s at 100 Hz (over 0.5 s to 1.2 g: near the onset that is a flow 10 % off)
WEIGH_TIME = 2.0
#: kg: a plan the model sees spilling more than this before the amount is in is not taken
MAX_PLANNED_SPILL = 1e-4
#: kg: a plan whose cuts near the amount the model sees spilling more is a last resort
MAX_ENDING_SPILL = SPILL_TOLERANCE


#: what a pour's amount may be closed on: the scale under the glass, the wrist sensor
MEASURED_BY = ('scale', 'wrist')


@dataclass(frozen=True)
class AmountRequest:
    """A PourAmount goal in SI units: ``amount`` kg, ``kind`` one of :data:`POUR_TYPES`,
    ``motion_id`` -1 to choose, ``open_loop`` to replay the chosen motion as the thesis did
    (no adaptation, no feedback: the baseline), ``sensor`` what the amount is closed on, one
    of :data:`MEASURED_BY` (the wrist for a glass on no scale: :mod:`.feed`)."""

    amount: float
    kind: str = 'normal'
    motion_id: int = -1
    open_loop: bool = False
    sensor: str = 'scale'


def check_amount(amount: float, in_bottle: float, glass_room: float, *,
                 known_by: str = 'measured', bottle_capacity: float = math.inf) -> None:
    """The one check of an amount to pour (RequestRefused naming the input and the reason,
    in grams): ``amount`` kg positive, no more than the ``in_bottle`` kg (``known_by``: how
    that is known, 'measured' or 'the initial amount') and the ``glass_room`` kg; an
    ``in_bottle`` said by the caller positive and within the ``bottle_capacity`` kg."""
    _check_positive(amount)
    if not math.isfinite(in_bottle) or in_bottle <= 0:
        raise RequestRefused(f'the bottle\'s amount ({known_by}) must be a positive number of '
                             f'grams, got {in_bottle * 1000:g}')
    if in_bottle > bottle_capacity:
        raise RequestRefused(f'{known_by} {in_bottle * 1000:.0f} g is more than the bottle can '
                             f'hold ({bottle_capacity * 1000:.0f} g)')
    if amount > in_bottle:
        raise RequestRefused(f'{amount * 1000:.0f} g is more than the bottle holds now '
                             f'({in_bottle * 1000:.0f} g {known_by})')
    if amount > glass_room:
        raise RequestRefused(f'{amount * 1000:.0f} g is more than the glass takes '
                             f'({glass_room * 1000:.0f} g of room left)')


def _check_positive(amount: float) -> None:
    if not math.isfinite(amount) or amount <= 0:
        raise RequestRefused(f'amount must be a positive number of grams, got {amount * 1000:g}')


def check_form(request: AmountRequest, motions: dict[int, Motion]) -> None:
    """Refuse a goal that could not be poured whatever the bottle and the glass hold
    (RequestRefused with the reason): its type, its amount and its motion. Checked before
    anything is weighed, so such a refusal is answered at once."""
    if request.kind not in POUR_TYPES:
        raise RequestRefused(f'unknown pouring type {request.kind!r} (one of '
                             f'{", ".join(POUR_TYPES)})')
    if request.sensor not in MEASURED_BY:
        raise RequestRefused(f'unknown sensor {request.sensor!r} to close the amount on (one '
                             f'of {", ".join(MEASURED_BY)})')
    _check_positive(request.amount)
    if request.motion_id >= 0:
        motion = motions.get(request.motion_id)
        if motion is None:
            raise RequestRefused(f'unknown motion id {request.motion_id}')
        if not motion.meta.valid:
            raise RequestRefused(f'motion {request.motion_id} is marked invalid by the '
                                 f'extractor ({motion.meta.failure or "no reason"})')
        if pour_type(motion.meta) != request.kind:
            raise RequestRefused(f'motion {request.motion_id} is of type '
                                 f'{pour_type(motion.meta)!r}, not {request.kind!r}')
    elif request.motion_id != -1:
        raise RequestRefused(f'motion_id must be -1 (choose) or an id, got {request.motion_id}')


def check_request(request: AmountRequest, fill: float, glass_room: float,
                  motions: dict[int, Motion]) -> None:
    """Refuse a goal that cannot be poured (RequestRefused with the reason); ``fill`` kg in
    the bottle, ``glass_room`` kg the glass still takes."""
    check_form(request, motions)
    check_amount(request.amount, fill, glass_room)


def fill_from_wrench(forces: Array, empty_mass: float) -> float:
    """The liquid (kg) in a bottle weighing ``forces`` (k, 3) N at rest (the wrist sensor's
    readings with the gripper calibrated out) with an empty bottle of ``empty_mass`` kg."""
    forces = np.asarray(forces, dtype=float)
    if forces.ndim != 2 or forces.shape[1] != 3 or len(forces) == 0:
        raise ValueError(f'forces: expected shape (k, 3) with k > 0, got {forces.shape}')
    if not np.all(np.isfinite(forces)):
        raise ValueError('forces: contain NaN or infinite values')
    return float(np.linalg.norm(forces.mean(axis=0)) / GRAVITY - empty_mass)


def transport_tolerance(model: BottleModel, fill: float) -> float:
    """Upright tolerance (rad) of the transports for ``fill`` kg: the fill's onset tilt less
    :data:`TRANSPORT_RESERVE`, within :data:`TRANSPORT_TOLERANCE`."""
    onset = model.onset_tilt(max(fill, 0.0) / model.liquid.density)
    low, high = TRANSPORT_TOLERANCE
    return float(np.clip(onset - TRANSPORT_RESERVE, low, high))


@dataclass(frozen=True)
class PreparedPour:
    adaptation: Adaptation
    plan: Plan
    params: PourParameters
    tried: tuple[str, ...]           # why earlier candidates did not plan


def prepare_pour(pourer: Pourer, motions: Iterable[Motion], request: AmountRequest,
                 fill: float, q_now: Array, params: PourParameters, model: BottleModel,
                 glass_in_glass: GlassGeometry, tries: int = 4,
                 progress: Callable[[str], None] | None = None,
                 control: ControlParameters | None = None,
                 abort: Callable[[], bool] | None = None) -> PreparedPour:
    """Choose, adapt and plan (module docstring); raises PlanningError with every reason when
    no candidate plans. With ``control`` (the closed loop's parameters), a plan must also end
    clean (:func:`ending_spill`). ``abort`` (a cancel) is checked inside the planner and
    between the checks of a plan: Canceled at the first check after it is true."""
    params = replace(params, upright_tolerance=transport_tolerance(model, fill))
    motions = list(motions)

    def check_abort(doing: str) -> None:
        if abort is not None and abort():
            raise Canceled(f'cancelled while planning ({doing})')
    if request.motion_id >= 0:
        chosen = next(m for m in motions if m.meta.id == request.motion_id)
        candidates: Iterable[Adaptation] = iter([_as_recorded(chosen) if request.open_loop
                                                 else adapt_motion(chosen, model, fill,
                                                                   request.amount,
                                                                   glass_in_glass,
                                                                   abort=check_abort)])
    elif request.open_loop:
        candidates = (_as_recorded(m) for m in _open_loop_choice(motions, request, fill))
    else:
        candidates = choose_and_adapt(motions, request.kind, request.amount, fill, model,
                                      glass_in_glass, abort=check_abort)
    tried: list[str] = []
    spilling: list[tuple[float, PreparedPour]] = []       # plans that do not end clean

    def passed_over(reason: str) -> None:
        tried.append(reason)
        if progress:
            progress(reason)
    for k, adaptation in enumerate(candidates):
        if k >= tries:
            break
        check_abort('choosing a motion')
        motion = adaptation.motion
        if progress:
            progress(f'planning motion {motion.meta.id} (tilt '
                     f'{math.degrees(adaptation.tilt_shift):+.1f} deg, flow '
                     f'x{adaptation.stretch:.2f})')
        try:
            plan = pourer.plan(motion, q_now, params, progress=progress, abort=abort)
        except (PlanningError, ValueError) as err:
            passed_over(f'motion {motion.meta.id}: {err}')
            continue
        check_abort(f'checking motion {motion.meta.id} for spills')
        if not request.open_loop:
            spilled = planned_spill(pourer, plan, model, fill, request.amount)
            if spilled > MAX_PLANNED_SPILL:
                passed_over(f'motion {motion.meta.id}: as planned it spills '
                            f'{spilled * 1000:.1f} g in the model before the amount is in')
                continue
        if control is not None and not request.open_loop:
            ending, at = ending_spill(pourer, plan, params, control, fill, request.amount,
                                      request.kind == 'spout', abort=check_abort)
            if ending > MAX_ENDING_SPILL:
                passed_over(f'motion {motion.meta.id}: ended at {at * 1000:.0f} g it spills '
                            f'{ending * 1000:.2f} g in the model')
                spilling.append((ending, PreparedPour(adaptation, plan, params, ())))
                continue
        return PreparedPour(adaptation, plan, params, tuple(tried))
    if spilling:                       # none ends clean: the least spilling
        ending, least = min(spilling, key=lambda item: item[0])
        if progress:
            progress(f'no candidate ends clean: motion {least.adaptation.motion.meta.id}, '
                     f'the least ({ending * 1000:.2f} g in the model)')
        return replace(least, tried=tuple(tried))
    raise PlanningError(f'no plan for {request.amount * 1000:.0f} g of type {request.kind!r}: '
                        + ('; '.join(tried) or 'no candidate motion'))


def mouths_in_base(pourer: Pourer, q: Array) -> Array:
    """Mouth poses (n, 4, 4) in the arm's base frame of joint states ``q`` (n, 6)."""
    return mouth_path(pourer.kin, np.atleast_2d(q), np.eye(4), pourer.tool2mouth, pourer.tool)


def planned_spill(pourer: Pourer, plan: Plan, model: BottleModel, fill: float,
                  amount: float, step: float = 0.02) -> float:
    """The most the model's :func:`~tams_pour.liquid.model.jet_variants` spill (kg) along
    the planned trajectory from ``fill`` kg until the cell's glass (at the pourer's glass
    pose) holds ``amount`` kg. The adaptation checks the recorded poses at the person's pace;
    the arm follows them slower and a few centimetres off (the planner's tolerance), and a
    stream that landed in the glass can then fall short of it."""
    traj = plan.trajectory
    every = max(1, int(round(step / max(float(traj.t[1] - traj.t[0]), 1e-9))))
    index = np.union1d(np.arange(0, len(traj.t), every), [len(traj.t) - 1])
    mouths = mouths_in_base(pourer, traj.q[index])
    placed = GlassGeometry.of(pourer.base2glass, pourer.cell.glass)
    return max(simulate_pour(variant, traj.t[index], mouths, fill, placed,
                             substep=step).spilled_before(amount)
               for variant in jet_variants(model))


def ending_spill(pourer: Pourer, plan: Plan, params: PourParameters,
                 control: ControlParameters, fill: float, amount: float,
                 spout: bool, abort: Callable[[str], None] | None = None
                 ) -> tuple[float, float]:
    """The most the controller expects a cut of ``plan`` to spill (kg), among the cuts that
    would end the pour near ``amount`` kg, and where (the glass's kg then): the closed loop
    (:class:`~tams_pour.control.loop.Loop`) run dry on the plan from ``fill`` kg with the
    controller's model as the plant (:meth:`~tams_pour.control.loop.Loop.ending_spill`).
    The real flow is the model's times the flow factor, known to ``control.flow_spread``: so
    the model's amounts from ``amount / (1 + 2 spread)`` to ``amount / (1 - 2 spread)`` (the
    spread at most 0.25) are where the loop may cut. ``abort(doing)`` is called between its
    steps (it raises to stop)."""
    cell = pourer.cell
    # no scale reads the dry run, so no other fill could become the likeliest: the weighed
    # one alone (the other shadows of an untuned bottle would be stepped for nothing)
    controller = Controller(cell.bottle, GlassGeometry.of(pourer.base2glass, cell.glass),
                            replace(control, fill_spread=0.0), fill, amount,
                            spout)
    loop = Loop.for_plan(plan, controller, lambda q: mouths_in_base(pourer, q),
                             params.limits(cell.limits), lambda q: True)
    spread = 2.0 * min(control.flow_spread, 0.25)
    return loop.ending_spill(amount / (1.0 + spread), amount / (1.0 - spread), abort=abort)


def _as_recorded(motion: Motion) -> Adaptation:
    return Adaptation(motion, 0.0, 1.0, float('nan'), float('nan'), float('nan'))


def _open_loop_choice(motions: list[Motion], request: AmountRequest,
                      fill: float) -> list[Motion]:
    """The thesis' choice (PourHumanly, 6.7) among the motions of the type."""
    of_type = [m for m in motions if pour_type(m.meta) == request.kind]
    try:
        return rank_by_amounts(of_type, request.amount * 1000, fill * 1000)
    except ValueError as err:
        raise RequestRefused(f'type {request.kind!r}: {err}') from err
