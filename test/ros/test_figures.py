"""The figures tool writes non-trivial PNGs with the expected content."""
import numpy as np
import pytest
from conftest import rosrun
from matplotlib import image

from tams_pour import plots
from tams_pour.motion.motion import Motion
from tams_pour.motion.smoothing import smooth

pytestmark = pytest.mark.slow          # make test-fast leaves it out


def test_motions_figure_draws_one_line_per_motion():
    t = np.linspace(0, 3, 300)
    motions = [Motion.from_arrays(t, np.column_stack([0 * t + k * 0.01, 0.3 - 0.1 * t,
                                                      0.2 + 0 * t]),
                                  np.tile([0, 0, 0, 1.0], (300, 1))) for k in range(7)]
    fig, lines = plots.motions_figure(motions, 'test', 'direction')
    assert lines == 7
    assert len(fig.axes[0].collections) == 7 and len(fig.axes[1].collections) == 7
    result = smooth(motions[0], 10)
    (fig7, fig8), lines7 = plots.smoothing_figures(motions[0], result, 10)
    assert lines7 == 12 and len(fig7.axes[1].lines) == 12     # kernels, original, fit


def test_figures_tool_on_extracted_motions(tmp_path, small_lab):
    folder, truth = small_lab
    rosrun('extract', '--bag-folder', str(folder), '--out-bag', str(tmp_path / 't.bag'))
    out = tmp_path / 'figs'
    result = rosrun('figures', '--trajectories', str(tmp_path / 't.bag'), '--out', str(out),
                    '--labels', str(folder / 'ground_truth.json'))
    names = sorted(p.name for p in out.iterdir())
    assert {'fig_7_5_regular.png', 'fig_7_6_spout.png', 'fig_7_7_initial.png',
            'fig_7_7_poured.png', 'fig_7_8_high.png', 'fig_7_9_slow.png',
            'fig_6_7_smoothing.png', 'fig_6_8_smoothing.png', 'table_7_1.png'} <= set(names)
    assert len([n for n in names if n.startswith('fig_7_1_')]) == 3        # one per recording
    for name in names:
        rgb = image.imread(str(out / name))[..., :3]
        assert rgb.shape[0] > 150 and rgb.std() > 0.05, name            # not blank
    assert 'regular' in result.stdout and 'difference' in result.stdout


def failed_and_valid():
    from dataclasses import replace

    from tams_pour.motion.motion import MotionMeta
    from tams_pour.motion.recording import Failure
    t = np.linspace(0, 3, 100)
    x = np.linspace(0.0, 0.3, 100)                     # crosses the 0.2 m x-limit at 2/3
    pos = np.column_stack([x, 0 * t, 0.2 + 0 * t])
    quat = np.tile([0, 0, 0, 1.0], (100, 1))
    failed = Motion.from_arrays(t, pos, quat, meta=MotionMeta(
        id=0, valid=False, failure=Failure.OUT_OF_RANGE, x_limit=0.2, poured_mass=0.0))
    light = Motion.from_arrays(t, pos * 0.5, quat, meta=MotionMeta(id=1, poured_mass=0.040,
                                                                   x_limit=0.2))
    heavy = replace(light, meta=replace(light.meta, id=2, poured_mass=0.110))
    return failed, light, heavy


def test_failed_motions_are_black_with_their_out_of_area_poses_red():
    # fig. 7.1 as the thesis draws it, from the x-limit carried with the motion
    failed, _, _ = failed_and_valid()
    assert failed.out_of_range().sum() == 33
    fig, _ = plots.motions_figure([failed], 'test', 'time')
    colours = fig.axes[0].collections[0].get_colors()[:, :3]
    red = np.all(np.isclose(colours, [1, 0, 0]), axis=1)
    black = np.all(np.isclose(colours, [0, 0, 0]), axis=1)
    assert red.sum() >= 32 and black.sum() >= 65 and np.all(red[-32:])
    # a colour bar with units next to the views
    assert len(fig.axes) == 3 and fig.axes[2].get_ylabel() == 'time (% of each motion)'


def test_amount_colours_spread_over_the_selection_and_say_their_range():
    from tams_pour.ros.markers import motion_markers
    _, light, heavy = failed_and_valid()
    markers = motion_markers([light, heavy], 'poured').markers
    strips = [m for m in markers if m.ns == 'motions']
    rgb = [np.array([strips[k].colors[0].r, strips[k].colors[0].g, strips[k].colors[0].b])
           for k in range(2)]
    assert np.allclose(rgb[0], [1.0, 0.9, 0.1]) and np.allclose(rgb[1], [1.0, 0.0, 0.0])
    legend = [m for m in markers if m.ns == 'legend']
    assert legend[0].text == 'poured amount: yellow 40 g -> red 110 g'
    fig, _ = plots.motions_figure([light, heavy], 'test', 'poured')
    assert fig.axes[2].get_ylabel() == 'poured amount (g)'
    assert fig.axes[2].get_ylim() == (40.0, 110.0)


def test_the_x_limit_travels_with_the_motion_through_a_bag(tmp_path):
    import rospy

    from tams_pour.ros.bag_io import read_messages, write_messages
    from tams_pour.ros.motion_msgs import motion_from_trajectory, trajectory_from_motion
    failed, _, _ = failed_and_valid()
    path = str(tmp_path / 'm.bag')
    write_messages(path, '/trajectories', [trajectory_from_motion(failed)], [rospy.Time(1)])
    back = motion_from_trajectory(next(iter(read_messages(path, '/trajectories'))))
    assert back.meta.x_limit == 0.2
    assert np.array_equal(back.out_of_range(), failed.out_of_range())
