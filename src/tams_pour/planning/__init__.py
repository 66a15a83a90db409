"""Planning a pour on the human timeline: parameters, checks, Cartesian path, rotations, timing."""

from .parameters import PourParameters
from .plan import Outcome, Plan
from .pourer import PlanningError, Pourer
from .reachability import Scan, scan_rotations
from .safety import Deadline, SafetyConfig

__all__ = ['PourParameters', 'SafetyConfig', 'Deadline', 'Pourer', 'Plan', 'PlanningError',
           'Outcome', 'Scan', 'scan_rotations']
