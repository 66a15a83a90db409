"""Each numba kernel of the liquid model against its own source interpreted
(test/kernel_reference.py), on the arguments of a short real pour: a tilt up and down over
the glass edge (so that the stream flows, lands and glugs), with a faster jet variant."""
import numpy as np
from kernel_reference import assert_every_kernel_checked

from tams_pour.geometry.transforms import rotation_about_axis, transform_from
from tams_pour.liquid import kernels
from tams_pour.liquid.model import BottleModel, GlassGeometry, PourState, simulate_pour

MODULES = (kernels,)


def workload(model, glass):
    t = np.linspace(0.0, 0.6, 7)
    tilt = np.radians([60, 100, 130, 140, 130, 100, 60])
    poses = np.array([transform_from(rotation_about_axis([0, -1, 0], a), [0.045, 0, 0.147])
                      for a in tilt])
    simulate_pour(model, t, poses, 0.5, glass, substep=1.0 / 120)
    state = PourState(model, glass, 0.5, jet_speeds=(1.5,))
    for pose in poses[1:4]:
        state.step(pose, 0.05, substep=1.0 / 120)
    state.stream(poses[3], *state.last_flow)
    model.volume_below(1.0, 0.02)
    model.surface_height(1.0, 1e-4)
    model.hold_volume(1.0)
    model.outflow(2.0, 2e-4)


def test_every_liquid_kernel_equals_its_interpreted_source(cell):
    glass = GlassGeometry(np.eye(4), 0.034, 0.107)
    assert_every_kernel_checked(MODULES, workload, BottleModel(cell.bottle), glass)
