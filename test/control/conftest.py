"""Fixtures of the control tests: the controller's parameters of the package's config."""
import os

import pytest

from tams_pour.cell.config import CONFIG_DIR
from tams_pour.control.controller import load_control_parameters


@pytest.fixture(scope='module')
def control(cell):
    return load_control_parameters(os.path.join(CONFIG_DIR, 'pouring.yaml'), cell.liquid)
