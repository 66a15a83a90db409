"""The reachability scan (thesis 7.3, figs. 7.10-7.12) agrees with the planner on every
rotation: its completions equal a slow reference that follows each IK start alone with the
planner's Cartesian path, collisions checked on every state."""
from dataclasses import replace

import numpy as np
import pytest

from tams_pour.geometry.transforms import rotate_about_z
from tams_pour.motion.extraction import extract_recording
from tams_pour.planning.cartesian import cartesian_path
from tams_pour.planning.parameters import PourParameters, regrasp
from tams_pour.planning.pourer import Pourer
from tams_pour.planning.reachability import scan_rotations
from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording


@pytest.fixture(scope='module')
def recorded():
    """The first valid motion of each of three simulated recordings."""
    lab = load_lab()
    motions = []
    for plan in plan_recordings(lab, 3, 3, [1]):
        rec, _ = simulate_recording(replace(plan, bottles=1), lab)
        motions.append(next(m.motion for m in extract_recording(rec, bag=plan.path,
                                                                configuration=1) if m.valid))
    return motions


@pytest.fixture(scope='module')
def setup(cell, recorded):
    motion = recorded[0]
    pourer = Pourer(cell)
    # the glass 0.35 m along the table's x, near the edge of the arm's reach: some rotations
    # cannot be completed there
    shift = np.eye(4)
    shift[0, 3] = 0.35
    pourer.set_glass(pourer.base2table @ shift @ pourer.table2base @ pourer.base2glass)
    return pourer, motion


def reference(pourer, segment, angle, params, seed):
    """Best completion of one rotation, every IK start followed on its own."""
    best, reachable = 0.0, False
    for side in (1.0, -1.0):
        poses = pourer.tool_poses(regrasp(rotate_about_z(segment.transforms(), angle), side))
        for q0 in pourer.kin.ik(poses[0], pourer.tool, seed=seed).solutions(0):
            if pourer.collision.colliding(q0[None])[0]:
                continue
            reachable = True
            path = cartesian_path(pourer.kin, poses, segment.time, q0, pourer.collision,
                                  pourer.tool, params.eef_step)
            best = max(best, path.fraction)
    return reachable, best


def test_the_scan_agrees_with_a_start_by_start_reference(setup, cell):
    pourer, motion = setup
    params = PourParameters()
    q0 = cell.named_states['pour_default']
    scan = scan_rotations(pourer, motion, q0, params, step_deg=30.0)
    assert len(scan.results) == 12
    segment = pourer.prepare(motion, params)
    for result in scan.results:
        reachable, best = reference(pourer, segment, result.angle, params, q0)
        assert result.reachable == reachable, np.degrees(result.angle)
        assert result.completion == pytest.approx(best, abs=1e-12), np.degrees(result.angle)
    assert 0.0 <= scan.average <= scan.best <= 1.0
    assert any(r.completion < 1.0 for r in scan.results)      # not trivially all complete


@pytest.mark.parametrize('which', [1, 2])
def test_the_scan_agrees_with_the_reference_on_other_motions(setup, recorded, cell, which):
    pourer, _ = setup
    params = PourParameters()
    q0 = cell.named_states['pour_default']
    motion = recorded[which]
    scan = scan_rotations(pourer, motion, q0, params, step_deg=40.0, chunk=4)
    segment = pourer.prepare(motion, params)
    for result in scan.results:
        reachable, best = reference(pourer, segment, result.angle, params, q0)
        assert result.reachable == reachable, np.degrees(result.angle)
        assert result.completion == pytest.approx(best, abs=1e-12), np.degrees(result.angle)


def test_a_complete_rotation_is_one_the_planner_accepts(setup, cell):
    # where the scan says 100 %, the planner's rotation search finds a complete path there
    pourer, motion = setup
    params = PourParameters()
    q0 = cell.named_states['pour_default']
    scan = scan_rotations(pourer, motion, q0, params, step_deg=45.0)
    segment = pourer.prepare(motion, params)
    for result in scan.results:
        fractions = [path.fraction for side in (1.0, -1.0)
                     for _, path, _ in pourer.cartesian_for_rotation(segment, result.angle,
                                                                     params, q0, side)[1]
                     if path is not None]
        assert max(fractions, default=0.0) == pytest.approx(result.completion, abs=1e-12)


def regrasp_loop(glass2mouth, side=1.0):
    """The pose-by-pose definition regrasp was written from (the reference)."""
    out = np.array(glass2mouth, dtype=float)
    prev = None
    for k in range(len(out)):
        z = out[k, :3, 2]
        h = np.cross([0.0, 0.0, 1.0], z) * side
        norm = np.linalg.norm(h)
        if norm < 1e-3:
            h = prev if prev is not None else out[k, :3, 0]
        else:
            h = h / norm
        if prev is not None and h @ prev < 0:
            h = -h
        y = np.cross(z, h)
        out[k, :3, 0], out[k, :3, 1] = h, y / np.linalg.norm(y)
        prev = h
    return out


@pytest.mark.parametrize('side', [1.0, -1.0])
def test_vectorised_regrasp_equals_the_pose_by_pose_definition(side):
    from tams_pour.geometry.transforms import matrix_from_rpy
    rng = np.random.default_rng(3)
    n = 400
    rpy = np.cumsum(rng.normal(0, 0.15, (n, 3)), axis=0)
    frames = np.tile(np.eye(4), (n, 1, 1))
    frames[:, :3, :3] = [matrix_from_rpy(a) for a in rpy]
    frames[:30, :3, :3] = np.eye(3)                    # upright at the start ...
    frames[200:220, :3, :3] = np.eye(3)               # ... and later
    frames[:, :3, 3] = rng.normal(0, 0.1, (n, 3))
    expected = regrasp_loop(frames, side)
    got = regrasp(frames, side)
    assert np.allclose(got, expected, atol=1e-12)
    assert np.allclose(got[:, :3, 2], frames[:, :3, 2])            # the bottle axis is kept
    assert regrasp(frames[:0], side).shape == (0, 4, 4)
