"""Pouring an amount: adaptation, preparation, the controller, the loop, the sequence, tuning."""

from .amount import AmountOutcome, SequenceConfig
from .controller import Controller, ControlParameters, load_control_parameters
from .devices import Arm, Clock, Scale, Wrist
from .preparation import AmountRequest, check_amount
from .sequence import AmountSequence
from .tuning import fit_pours, tuned_parameters
from .watchdog import Fault, WatchParameters

__all__ = ['ControlParameters', 'Controller', 'load_control_parameters', 'AmountRequest',
           'check_amount', 'AmountSequence', 'AmountOutcome', 'SequenceConfig', 'Arm', 'Scale',
           'Wrist', 'Clock', 'WatchParameters', 'Fault', 'fit_pours', 'tuned_parameters']
