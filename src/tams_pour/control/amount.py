"""The amount pour's records: how the sequence runs (:class:`SequenceConfig`), what it says
while it runs (:class:`Feedback`) and what it gives (:class:`AmountOutcome`). Masses kg, times
s."""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..cell.config import Cell
from ..geometry.transforms import Array
from ..planning.pourer import Pourer
from .controller import ControlParameters
from .devices import Arm, Clock, Scale, Wrist
from .guard import Topics
from .watchdog import (
    Fault,
    WatchParameters,
)

__all__ = ['SequenceConfig', 'Feedback', 'AmountOutcome', 'Host', 'classify', 'weighed',
           'SENSOR_NAMES', 'UPRIGHT_MARGIN']

#: the bottle counts as upright once its mouth is this far below the onset of what it holds
UPRIGHT_MARGIN = math.radians(10.0)
#: s of a default horizon beyond the least (with the send-ahead, the cut then has 0.15 s to
#: spare over a held lease's way upright while the renewals keep their rate)
HORIZON_MARGIN = 0.03


@dataclass(frozen=True)
class SequenceConfig:
    """How the sequence runs a pour (the server's ``~control/*``; module docstring).

    ``horizon`` s of pouring each goal holds before its way upright, renewed every ``renewal``
    s (the horizon must exceed the controller's latency plus a renewal and a cycle, so that the
    controller's own cut always comes before a lease's way upright; None: that least plus
    :data:`HORIZON_MARGIN`, 0.4 s with the shipped 0.25 s latency: the shorter the horizon,
    the less a dead server or a slow network pours on); ``send_ahead`` s from
    sending a goal to its start (a goal that reaches the driver after its start would jump);
    ``tolerance`` kg and ``tolerance_share`` of the request: success within the larger;
    ``accept_slack`` s a goal may reach the driver after its start before the goals count as
    late (a lease that lands a little late drops only points the arm has passed).
    """

    horizon: float | None = None
    renewal: float = 0.1
    send_ahead: float = 0.12
    start_delay: float = 0.6
    settle: float = 1.0
    settle_timeout: float = 8.0
    tolerance: float = 0.002
    tolerance_share: float = 0.03
    accept_slack: float = 0.2             # s a goal may be accepted after its start
    driver_wait: float = 120.0            # s to wait for a driver that died, for the upright
    paused_wait: float = 5.0              # s a request waits for a paused arm (speed 0)
    # the speed scaling a falling one is anticipated to reach: the cell's safeguard slow-down
    # (:mod:`~tams_pour.control.plan_clock`)
    slowest: float = 0.3
    watch: WatchParameters = field(default_factory=WatchParameters)

    def __post_init__(self) -> None:
        if not (self.renewal > 0 and (self.horizon is None or self.horizon > self.renewal)
                and self.send_ahead > 0
                and self.start_delay > self.send_ahead and self.settle >= 0
                and self.settle_timeout > 0 and self.tolerance > 0
                and 0 <= self.tolerance_share < 1 and self.driver_wait > 0
                and self.paused_wait >= 0 and 0.02 <= self.slowest <= 1
                and self.accept_slack >= 0):
            raise ValueError(f'sequence parameters out of range: {self}')

    def tolerance_of(self, amount: float) -> float:
        """kg a pour of ``amount`` kg may miss and still succeed."""
        return max(self.tolerance, self.tolerance_share * amount)

    def horizon_for(self, control: ControlParameters) -> float:
        """The horizon (s) with ``control``'s latency and cycle (class docstring)."""
        least = control.latency + self.renewal + control.cycle
        return least + HORIZON_MARGIN if self.horizon is None else self.horizon

    def check_against(self, control: ControlParameters) -> None:
        """Refuse a horizon the controller's cut could come after (ValueError)."""
        least = control.latency + self.renewal + control.cycle
        if self.horizon is not None and self.horizon <= least:
            raise ValueError(f'horizon {self.horizon:g} s: must exceed the latency, a renewal '
                             f'and a cycle ({least:g} s), or the controller\'s cut can come '
                             f'after a lease\'s way upright')


@dataclass(frozen=True)
class Feedback:
    """``phase`` choose | plan | approach | pour | return | stopping; kg; the fault's text."""

    phase: str
    poured: float = 0.0
    predicted: float = 0.0
    fault: str = ''


@dataclass(frozen=True)
class AmountOutcome:
    """What a pour did (kg, s). ``fault`` names the failed input (watchdog.INPUTS) or '';
    ``poured_by`` 'scale' or 'wrist'; ``after_stop`` what landed after a cancel or fault and
    ``stop_minimum`` what the fastest stop the arm's limits allow would have let land;
    ``upright_after`` s from the fault or cancel to the bottle upright; ``final`` False for
    the early report of a fault (the arm still on its way back)."""

    success: bool
    reason: str
    canceled: bool = False
    fault: str = ''
    poured: float = 0.0
    poured_by: str = ''
    spilled: float = 0.0
    motion: int = -1
    fill: float = 0.0
    # kg, the fill the model poured from: the rest weighing, or the wrist's fit over the
    # approach (:mod:`.feed`; nan: no pour)
    model_fill: float = math.nan
    tare: float = math.nan
    predicted: float = math.nan
    predicted_spill: float = math.nan
    tolerance: float = math.nan
    after_stop: float = math.nan
    stop_minimum: float = math.nan
    upright_after: float = math.nan
    cut_time: float = math.nan
    duration: float = 0.0
    within_limits: bool = True
    final: bool = True
    t0: float = math.nan
    pour_window: tuple[float, float] = (math.nan, math.nan)   # s from t0
    executed: tuple = field(default=(), repr=False)       # (t (k,), q, qd (k, 6)) from t0
    readings: Array = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    cycles: Array = field(default_factory=lambda: np.zeros((0, 6)), repr=False)


def classify(poured: float, by: str, notes: str, amount: float, tolerance: float,
             motion_id: int, within: bool, fault: Fault | None, upright_after: float,
             short: bool) -> tuple[bool, str]:
    """``success`` and the reason of a pour (the sequence's step 6): only within ``tolerance``
    kg of the ``amount``, without a ``fault``, within the limits (``within``), and not
    ``short`` (the motion ended before the cut). ``poured`` kg measured ``by`` 'scale',
    'wrist' or '' (nothing could weigh it: ``notes`` says why); ``upright_after`` s from the
    fault to the bottle upright (nan unknown)."""
    error = poured - amount if by else math.nan
    text = (f'poured {poured * 1000:.1f} g of {amount * 1000:.1f} g '
            f'({error * 1000:+.1f} g, tolerance {tolerance * 1000:.1f} g) by '
            f'{SENSOR_NAMES.get(by, "no sensor")}, motion {motion_id}, executed within the '
            f'limits: {within}' if by else
            f'nothing could weigh what was poured ({notes}), motion {motion_id}')
    if notes and by:
        text += f'; {notes}'
    if fault is not None and fault.input == 'cancel':
        return False, f'{fault.text}; {text}'
    if fault is not None:
        reason = f'fault: {fault.text}; {text}'
        if not math.isnan(upright_after):
            reason += f'; upright {upright_after:.2f} s after the fault'
        return False, reason
    if not within:
        return False, f'a limit was exceeded on the executed joint states; {text}'
    if short:
        return False, f'short: the motion ended before the target was reached; {text}'
    if not abs(error) <= tolerance:
        return False, f'missed: {text}'
    return True, text


def weighed(in_glass: float, outflow: float, noise: float) -> tuple[float, str, float, str]:
    """What was poured after a pour: (kg, by which sensor, kg spilled, a note). ``in_glass``
    kg the scale gained (nan: not weighed), ``outflow`` kg the bottle lost by the wrist
    sensor's two weighings (nan: not weighed), ``noise`` kg one weighing's noise. The scale
    first; spilled is 0 within the noise of the two weighings' difference."""
    if not math.isnan(in_glass):
        if math.isnan(outflow):
            return in_glass, 'scale', math.nan, ''
        spread = 3.0 * math.sqrt(2.0) * noise
        spilled = max(outflow - in_glass, 0.0)
        return in_glass, 'scale', 0.0 if spilled <= max(spread, 1e-4) else spilled, ''
    if not math.isnan(outflow):
        return outflow, 'wrist', math.nan, (f'the glass could not be weighed: '
                                            f'{outflow * 1000:.1f} g left the bottle, some of '
                                            f'it may be on the table')
    return math.nan, '', math.nan, ''


#: how the reasons name the sensor that measured a pour
SENSOR_NAMES = {'scale': 'the glass scale', 'wrist': 'the wrist sensor (what left the bottle)'}


class Host(Protocol):
    """What an execution uses of the sequence that runs it
    (:class:`~tams_pour.control.sequence.AmountSequence`)."""

    arm: Arm
    clock: Clock
    scale: Scale
    wrist: Wrist
    config: SequenceConfig
    control: ControlParameters
    cell: Cell
    pourer: Pourer
    world2base: Array
    topics: Topics
    phase: str
    reported: AmountOutcome | None

    cancelled: Callable[[], bool]

    def mouths(self, q: Array) -> Array: ...
    def wait_at_rest(self, still: float = ..., timeout: float = ...,
                     keep: list | None = ...) -> tuple[Array, float]: ...
    def read_scale(self) -> tuple[float, float]: ...
    def weigh_noise(self, seconds: float = ...) -> tuple[float, float]: ...
    def _progress(self, text: str) -> None: ...
    def _feedback(self, phase: str, poured: float = ..., predicted: float = ...,
                  fault: str = ...) -> None: ...
    def _report(self, outcome: AmountOutcome) -> None: ...
