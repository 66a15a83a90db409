"""The cell as configured: the records of config/cell.yaml, the gripper's grasp, the sensors."""

from .config import CONFIG_DIR, Bottle, Cell, load_cell
from .gripper import FingerGeometry, grasp_transform
from .sensors import ForceTorqueParameters, ScaleParameters, settled
from .tree import cell_tree

__all__ = ['Cell', 'Bottle', 'load_cell', 'cell_tree', 'CONFIG_DIR', 'FingerGeometry',
           'grasp_transform', 'ScaleParameters', 'ForceTorqueParameters', 'settled']
