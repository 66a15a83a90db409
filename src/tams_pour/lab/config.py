"""The recording lab's geometry as configured in config/lab.yaml: where the table and the glass
stand in the motion-capture world, the scale's plate, the frames and the topics (thesis 5.1).

What a real lab's tools (``lab_frames``, the trajectory server's scene) need of the file; the
simulated lab (:mod:`tams_pour.sim.lab`) reads the rest (its people, failures, noise). Lengths
in m, rates in Hz.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import yaml

from ..cell.config import CONFIG_DIR, Cell, load_cell
from ..errors import ConfigError
from ..geometry.transforms import Array, transform_from_xyz_rpy

__all__ = ['LabSetup', 'load_lab_setup']


@dataclass(frozen=True)
class LabSetup:
    """config/lab.yaml's geometry, parsed once (``raw`` is the YAML)."""

    raw: dict
    path: str                           # the file it was read from
    cell: Cell
    world2table: Array
    table2glass: Array
    frames: tuple[str, str, str]        # world, table, glass
    topics: tuple[str, str]             # pose, weight
    pose_rate: float                    # Hz
    weight_rate: float                  # Hz
    scale_in_glass: tuple[float, float, float]   # m, the weighing plate in the glass frame

    @property
    def world2glass(self) -> Array:
        return self.world2table @ self.table2glass


def load_lab_setup(path: str | None = None, cell: Cell | None = None) -> LabSetup:
    """The lab of ``path`` (default config/lab.yaml) with ``cell`` (default the cell's)."""
    path = path or os.path.join(CONFIG_DIR, 'lab.yaml')
    try:
        with open(path) as f:
            raw = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f'{path}: cannot read the lab description ({err})') from err
    cell = cell or load_cell()
    try:
        w2t, t2g = raw['world_to_table'], raw['table_to_glass']
        return LabSetup(
            raw, path, cell, transform_from_xyz_rpy(w2t['xyz'], w2t['rpy']),
            transform_from_xyz_rpy(t2g['xyz'], t2g['rpy']),
            frames=(str(raw['frames']['world']), str(raw['frames']['table']),
                    str(raw['frames']['glass'])),
            topics=(str(raw['topics']['pose']), str(raw['topics']['weight'])),
            pose_rate=float(raw['pose_rate']), weight_rate=float(raw['weight_rate']),
            scale_in_glass=(float(raw['scale_in_glass'][0]), float(raw['scale_in_glass'][1]),
                            float(raw['scale_in_glass'][2])))
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise ConfigError(f'{path}: missing or bad entry {err}') from err
