"""rviz loads rviz/cell.rviz and draws the cell (rviz under Xvfb, a real roslaunch)."""
import os
import subprocess

import numpy as np
import pytest
from matplotlib import image

pytestmark = pytest.mark.slow          # make test-fast leaves it out

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..')
# rviz itself (software OpenGL under Xvfb) sometimes segfaults on start on a loaded machine;
# that one crash is retried once, any other death of a process fails the test
RVIZ_CRASH = 'process has died [pid'


def screenshot(tmp_path, out, *launch, env):
    """tools/screenshot.sh; returns its log. Retries once when rviz alone crashed (SIGSEGV)."""
    for attempt in (1, 2):
        subprocess.run([os.path.join(ROOT, 'tools', 'screenshot.sh'), str(out), *launch],
                       check=True, env=env, timeout=180, capture_output=True)
        log = (tmp_path / 'tams_pour_screenshot.log').read_text()
        crashed = [line for line in log.splitlines() if RVIZ_CRASH in line]
        if attempt == 1 and crashed and all('[rviz-' in line and 'exit code -11' in line
                                            for line in crashed):
            continue
        return log
    return log


def test_cell_rviz_renders_the_cell(tmp_path):
    out = tmp_path / 'cell.png'
    env = dict(os.environ, SCREENSHOT_WAIT='12', SCREENSHOT_TIMEOUT='90',
               TMPDIR=str(tmp_path))
    log = screenshot(tmp_path, out, 'sim.launch', env=env)
    assert 'process has died' not in log, log
    rgb = (image.imread(str(out))[..., :3] * 255).astype(int)
    view = rgb[80:760, 370:1180]                  # rviz's 3D view in its 1200x800 window
    colours = {tuple(c) for c in view.reshape(-1, 3)[::7]}
    assert len(colours) > 200, 'the 3D view is (nearly) blank'

    def share(rgba, tolerance=40):
        return np.mean(np.all(np.abs(view - np.array(rgba)) < tolerance, axis=-1))
    # the lit table top and the UR5's blue links (colours as rviz shades them)
    assert share((96, 73, 48), 30) > 0.05
    assert share((116, 137, 165), 30) > 0.003


def test_analysis_rviz_shows_the_selected_motions(tmp_path, small_lab):
    folder, _ = small_lab
    bag = tmp_path / 'trajectories.bag'
    subprocess.run(['rosrun', 'tams_pour', 'extract', '--bag-folder', str(folder), '--out-bag',
                    str(bag)], check=True, capture_output=True, timeout=120)
    out = tmp_path / 'analysis.png'
    env = dict(os.environ, SCREENSHOT_WAIT='8', TMPDIR=str(tmp_path), SCREENSHOT_THEN=(
        'rosrun tams_pour analyzer --configs 1 --max-distance 0.5 --color direction'))
    log = screenshot(tmp_path, out, 'analysis.launch', f'trajectories:={bag}', env=env)
    assert 'motions shown, coloured by direction' in log, log
    rgb = (image.imread(str(out))[..., :3] * 255).astype(int)
    view = rgb[80:760, 370:1180]
    blue = np.all(np.abs(view - [26, 77, 255]) < 60, axis=-1).mean()
    red = np.all(np.abs(view - [255, 0, 0]) < 60, axis=-1).mean()
    assert blue > 0.0005 and red > 0.0005, (blue, red)       # towards and away strokes
