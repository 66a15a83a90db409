"""Command-line tools work without a master."""
import os
import subprocess

import pytest

pytestmark = pytest.mark.slow          # make test-fast leaves it out


def rosrun(*args):
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:1')   # no master there
    return subprocess.run(['rosrun', 'tams_pour', *args], capture_output=True, text=True,
                          env=env, timeout=60, stdin=subprocess.DEVNULL)


def test_cell_urdf_help_and_output(tmp_path):
    assert 'usage: cell_urdf' in rosrun('cell_urdf', '--help').stdout
    out = tmp_path / 'cell.urdf'
    assert rosrun('cell_urdf', '-o', str(out)).returncode == 0
    assert subprocess.run(['check_urdf', str(out)], capture_output=True).returncode == 0


def test_cell_urdf_names_a_bad_config(tmp_path):
    result = rosrun('cell_urdf', '--cell-config', str(tmp_path / 'missing.yaml'))
    assert result.returncode == 2 and 'missing.yaml: no such file' in result.stderr


def test_demo_help():
    assert '--once' in rosrun('demo', '--help').stdout


TOOLS = ('analyzer', 'cell_urdf', 'demo', 'extract', 'figures', 'optimize_extraction',
         'plan_report', 'pour_batch', 'scan', 'simulate_lab')
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_help_of_every_tool_through_env_sh():
    # the README's own example: catkin's setup script must not see --help
    for tool in TOOLS:
        result = subprocess.run([os.path.join(ROOT, 'env.sh'), 'rosrun', 'tams_pour', tool,
                                 '--help'], capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, (tool, result.stderr)
        assert result.stdout.startswith(f'usage: {tool}'), (tool, result.stdout[:200])
        assert 'not found' not in result.stderr, (tool, result.stderr)


def bad(tool, *args, names):
    """The tool refuses with argparse's exit code 2 and one error line naming the argument."""
    result = rosrun(tool, *args)
    lines = [line for line in result.stderr.splitlines() if f'{tool}: error:' in line]
    assert result.returncode == 2 and len(lines) == 1, (tool, args, result.stderr)
    assert names in lines[0], (tool, args, lines[0])
    assert 'Traceback' not in result.stderr
    return lines[0]


def test_bad_arguments_of_every_tool(tmp_path):
    bag = tmp_path / 'motions.bag'
    bag.write_text('not a bag')                # type checks run before the bag is opened
    a_file = tmp_path / 'file'
    a_file.write_text('x')
    folder = tmp_path / 'folder'
    folder.mkdir()
    bad('plan_report', '--trajectories', str(bag), '--kernels', '-1', names='--kernels')
    bad('plan_report', '--trajectories', str(tmp_path / 'none.bag'), names='no such file')
    bad('plan_report', '--trajectories', str(bag), '--acceleration', '0', names='--acceleration')
    bad('plan_report', '--trajectories', str(bag), '--json', str(folder), names='is a folder')
    bad('scan', '--trajectories', str(bag), '--id', '3', '--kernels', '-3', '--out', str(folder),
        names='--kernels')
    bad('scan', '--trajectories', str(bag), '--id', '3', '--step', '0', '--out', str(folder),
        names='--step')
    bad('scan', '--trajectories', str(bag), '--id', '3', '--out', str(a_file), names='--out')
    bad('extract', '--bag-folder', str(tmp_path / 'none'), '--out-bag', str(tmp_path / 'o.bag'),
        names='no such folder')
    bad('extract', '--bag-folder', str(folder), names='nothing to write')
    bad('extract', '--bag-folder', str(folder), '--out-bag', str(folder), names='is a folder')
    bad('extract', '--bag-folder', str(folder), '--summary-json', str(a_file / 'x.json'),
        names='is a file, not a folder')
    bad('extract', '--bag-folder', str(a_file), '--out-bag', str(tmp_path / 'o.bag'),
        names='--bag-folder')
    bad('figures', '--trajectories', str(bag), '--out', str(a_file), names='--out')
    bad('figures', '--trajectories', str(bag), '--out', str(folder), '--kernels', '0',
        names='--kernels')
    bad('optimize_extraction', '--bag-folder', str(folder), '--labels', str(tmp_path / 'none'),
        names='--labels')
    bad('optimize_extraction', '--bag-folder', str(folder), '--labels', str(a_file),
        '--repetitions', '0', names='--repetitions')
    bad('simulate_lab', '--out', str(a_file), '--seed', '1', names='--out')
    bad('simulate_lab', '--out', str(folder), '--seed', '1', '--bags', '0', names='--bags')
    bad('pour_batch', '--count', '0', names='--count')
    bad('pour_batch', '--configs', '12', names='--configs')
    bad('analyzer', '--skip', '0', names='--skip')
    bad('analyzer', '--timeout', '-1', names='--timeout')
    bad('cell_urdf', '-o', str(folder), names='--output')
    bad('demo', '--rviz', 'maybe', names='--rviz')
    # a folder that takes no new file, whatever its permission bits say to root
    line = bad('tune_pouring', '--output', '/proc/x.yaml', names='--output')
    assert 'cannot create a file in /proc' in line
    bad('pour_amount_batch', '--count', '3', '--out', '/proc/x.json', names='--out')


def test_no_master_is_reported_within_the_timeout():
    # the tools that need a master say so and exit 1 instead of retrying for ever
    for tool in ('analyzer', 'pour_batch'):
        result = rosrun(tool, '--timeout', '1')
        assert result.returncode == 1, (tool, result.stderr)
        assert f'{tool}: no ROS master at http://localhost:1 after 1 s' in result.stderr


def roslaunch(*args):
    env = dict(os.environ, ROS_MASTER_URI='http://localhost:1')
    return subprocess.run(['roslaunch', *args], capture_output=True, text=True, env=env,
                          timeout=60, stdin=subprocess.DEVNULL)


def test_the_real_cells_launch_file_parses_without_the_drivers():
    # no UR, Robotiq or FT driver is installed here: the arguments are listed all the same
    listed = roslaunch('--ros-args', 'tams_pour', 'real.launch')
    assert listed.returncode == 0, listed.stderr
    required = listed.stdout.split('Optional Arguments:')[0]
    assert 'robot_ip' in required and 'kinematics_config' in required
    for arg in ('gripper_port', 'ft_port', 'scale_port', 'camera_image', 'ur_driver'):
        assert arg in listed.stdout
    # with the drivers off, the package's own nodes on top of them
    nodes = roslaunch('--nodes', 'tams_pour', 'real.launch', 'robot_ip:=10.0.0.2',
                      'kinematics_config:=/tmp/ur5.yaml', 'ur_driver:=false',
                      'gripper_driver:=false', 'ft_driver:=false')
    assert nodes.returncode == 0, nodes.stderr
    assert set(nodes.stdout.split()) >= {'/robotiq_3f_adapter', '/glass_scale',
                                         '/robot_state_publisher', '/apriltag_localizer',
                                         '/trajectory_server'}


def test_preflight_without_a_master_says_so_and_fails():
    result = rosrun('preflight')
    assert result.returncode == 1 and 'ROS master: not running' in result.stdout
