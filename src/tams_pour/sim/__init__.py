"""The simulated cell and lab: arm, gripper, sensors, liquid plant, person, lab, in-process cell."""

from .arm import SimulatedArm
from .cell import Injection, SimulatedCell
from .gripper import SimulatedGripper
from .lab import Lab, load_lab, plan_recordings, simulate_recording
from .plant import LiquidPlant, PlantParameters
from .pour import simulate_amount_pour
from .pty_scale import PtyScale

__all__ = ['SimulatedArm', 'SimulatedGripper', 'LiquidPlant', 'PlantParameters', 'Lab', 'load_lab',
           'plan_recordings', 'simulate_recording', 'SimulatedCell', 'Injection',
           'simulate_amount_pour', 'PtyScale']
