"""The reachability scan and the pour figures on extracted motions (no master)."""
import json

import numpy as np
import pytest
from conftest import rosrun
from matplotlib import image

pytestmark = pytest.mark.slow          # make test-fast leaves it out


@pytest.fixture(scope='module')
def trajectories(small_lab, tmp_path_factory):
    folder, _ = small_lab
    out = tmp_path_factory.mktemp('traj')
    rosrun('extract', '--bag-folder', str(folder), '--out-bag', str(out / 't.bag'),
           '--summary-json', str(out / 's.json'))
    summary = json.loads((out / 's.json').read_text())
    return out / 't.bag', next(i for i, m in enumerate(summary) if m['valid'])


def test_scan_one_motion_writes_json_and_the_top_view(tmp_path, trajectories):
    bag, motion = trajectories
    result = rosrun('scan', '--trajectories', str(bag), '--id', str(motion), '--step', '30',
                    '--out', str(tmp_path))
    data = json.loads((tmp_path / f'scan_{motion}.json').read_text())
    assert len(data['rotations']) == 12
    assert 0 <= data['average'] <= data['best'] <= 1
    assert f'average {data["average"]:.2%}' in result.stdout
    rgb = image.imread(str(tmp_path / f'scan_{motion}.png'))[..., :3]
    green = np.all(np.abs(rgb - [0.17, 0.63, 0.17]) < 0.15, axis=-1).mean()
    assert green > 0.002                                   # poses in the plan are drawn


def test_scan_refuses_an_unknown_motion(tmp_path, trajectories):
    bag, _ = trajectories
    result = rosrun('scan', '--trajectories', str(bag), '--id', '9999', '--out', str(tmp_path),
                    check=False)
    assert result.returncode != 0 and 'unknown motion id 9999' in result.stderr


def test_pour_figures(tmp_path, trajectories):
    bag, motion = trajectories
    result = rosrun('figures', '--trajectories', str(bag), '--out', str(tmp_path), '--pour',
                    str(motion))
    for name in ('fig_7_13_speed', 'fig_7_14_joints', 'fig_7_16_timeline'):
        rgb = image.imread(str(tmp_path / f'{name}_{motion}.png'))[..., :3]
        assert rgb.std() > 0.05, name
    assert 'duration ratio robot/human' in result.stdout


def test_pour_result_json_is_strict():
    import json

    from tams_pour.ros.pour_service import finite_or_null
    report = {'duration_ratio_bound': float('inf'), 'shares': {'velocity': float('nan')},
              'rows': [1.5, float('-inf')], 'ok': True}
    text = json.dumps(finite_or_null(report), allow_nan=False)
    assert json.loads(text) == {'duration_ratio_bound': None, 'shares': {'velocity': None},
                                'rows': [1.5, None], 'ok': True}


def test_the_scan_plot_says_what_green_red_and_grey_mean():
    from types import SimpleNamespace

    from tams_pour.nodes.scan import scan_figure
    path = np.column_stack([np.linspace(0.05, 0.1, 20), np.zeros(20)])
    achieved = np.arange(20) < 12
    scan = SimpleNamespace(path_xy=path, results=[
        SimpleNamespace(angle=0.0, reachable=True, achieved=achieved),
        SimpleNamespace(angle=1.0, reachable=False, achieved=np.zeros(20, dtype=bool))])
    fig = scan_figure(scan, 0.037, 'test')
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ['planned (Cartesian path reached)', 'not reached in a reachable rotation',
                      'rotation unreachable (first pose)', 'glass']


def test_tune_pouring_asks_a_person_at_a_real_cell():
    from tams_pour.nodes.tune_pouring import ask_to_prepare
    asked = []
    ask_to_prepare(3, 412.4, True, ask=asked.append)
    assert 'pour 3' in asked[0] and 'about 412 g' in asked[0]
    assert 'put the pour spout on' in asked[0] and 'empty the glass' in asked[0]
    ask_to_prepare(4, 300.0, False, ask=asked.append)
    assert 'take the pour spout off' in asked[1]

    def closed(text):
        raise EOFError
    with pytest.raises(SystemExit, match='stopped before pour 5'):
        ask_to_prepare(5, 300.0, False, ask=closed)


def test_tune_pouring_help_offers_the_prompt_mode():
    result = rosrun('tune_pouring', '--help')
    assert '--prompt' in result.stdout and 'a real cell' in result.stdout
