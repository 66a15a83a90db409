"""Shared fixtures: the package's cell, its tree and kinematics (read once per session)."""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
try:                        # inside ./env.sh the devel space provides tams_pour (with .msg)
    import tams_pour  # noqa: F401
except ImportError:         # plain pytest on the core: the sources are enough
    sys.path.insert(0, os.path.join(ROOT, 'src'))

os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture(scope='session')
def cell():
    from tams_pour.cell.config import load_cell
    return load_cell()


@pytest.fixture(scope='session')
def tree(cell):
    from tams_pour.cell.tree import cell_tree
    return cell_tree(cell)


@pytest.fixture(scope='session')
def kin(cell, tree):
    from tams_pour.arm.kinematics import UR5Kinematics
    return UR5Kinematics.from_cell(cell, tree)


@pytest.fixture(scope='session')
def recorded_motions():
    """Valid motions extracted from a small simulated lab (configurations 2 and 8: all four
    pour types), for the pours of a requested amount."""
    from tams_pour.motion.extraction import extract_recording
    from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording
    lab = load_lab()
    out = []
    for plan in plan_recordings(lab, 5, 2, [2, 8]):
        recording, _ = simulate_recording(plan, lab)
        out += [m.motion for m in extract_recording(recording, bag=plan.path,
                                                    configuration=plan.configuration)
                if m.valid]
    return out


@pytest.fixture(scope='session')
def pourer(cell):
    from tams_pour.planning.pourer import Pourer
    return Pourer(cell)
