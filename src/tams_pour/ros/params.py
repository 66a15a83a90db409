"""Parameter loading shared by the node shells: read once in main(), into plain values."""
from __future__ import annotations

import os
from typing import Any

import rospy

from ..cell.config import CONFIG_DIR, Cell, load_cell

__all__ = ['param', 'load_cell_from_params', 'config_path']


def param(name: str, default: Any) -> Any:
    """A private parameter (``~name``), converted to the type of ``default``."""
    value = rospy.get_param('~' + name, default)
    kind = type(default)
    if default is None or isinstance(value, kind) and not (kind is int and isinstance(value, bool)):
        return value
    try:
        if kind is bool or kind in (list, dict) or kind is str:
            raise TypeError
        return kind(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f'parameter ~{name}: expected {kind.__name__}, got {value!r}') from err


def config_path(name: str) -> str:
    return os.path.join(CONFIG_DIR, name)


def load_cell_from_params() -> Cell:
    """The cell from ``~cell_config`` and ``~bottles_config`` (defaults: the package's)."""
    return load_cell(param('cell_config', config_path('cell.yaml')),
                     param('bottles_config', config_path('bottles.yaml')))
