"""The install space: `make install` of the workspace into a temporary prefix, then the tools
and the library run from there alone (config and URDF found through the installed share)."""
import os
import subprocess

import pytest

pytestmark = pytest.mark.slow          # make test-fast leaves it out

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(command, **kwargs):
    return subprocess.run(command, capture_output=True, text=True, timeout=600, **kwargs)


def test_install_into_a_prefix_and_run_from_there(tmp_path):
    build, prefix = tmp_path / 'build', tmp_path / 'install'
    python = os.path.join(ROOT, '.venv', 'bin', 'python3')
    configure = run(['cmake', '-S', os.path.join(ROOT, '.ws', 'src'), '-B', str(build),
                     f'-DCMAKE_INSTALL_PREFIX={prefix}', f'-DPYTHON_EXECUTABLE={python}',
                     f'-DCATKIN_DEVEL_PREFIX={tmp_path / "devel"}',
                     '-DCATKIN_ENABLE_TESTING=OFF'])
    assert configure.returncode == 0, configure.stdout[-2000:] + configure.stderr[-2000:]
    install = run(['make', '-C', str(build), 'install', '-j2'])
    assert install.returncode == 0, install.stdout[-3000:] + install.stderr[-2000:]
    # a shell that knows nothing of the source tree or its devel space
    script = f"""
        source {ROOT}/.venv/bin/activate
        source {prefix}/setup.bash
        export ROS_HOME={tmp_path}/ros_home ROS_MASTER_URI=http://localhost:1
        cd {tmp_path}
        rosrun tams_pour extract --help | head -1
        rosrun tams_pour cell_urdf -o {tmp_path}/cell.urdf
        python3 -c 'import tams_pour, tams_pour.cell.config as c; print(tams_pour.__file__,
            c.CONFIG_DIR, len(c.load_cell().joint_names), sep=chr(10))'
    """
    env = {'HOME': str(tmp_path), 'PATH': '/usr/bin:/bin', 'LANG': 'C.UTF-8'}
    result = run(['bash', '-c', script], env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith('usage: extract')
    assert lines[1].startswith(str(prefix))                        # the installed library
    assert lines[2] == str(prefix / 'share' / 'tams_pour' / 'config')
    assert lines[3] == '6'
    assert run(['check_urdf', str(tmp_path / 'cell.urdf')]).returncode == 0
    for data in ('config/cell.yaml', 'launch/pour.launch', 'rviz/pour.rviz', 'launch/web.launch',
                 'web/index.html', 'web/js/main.js', 'web/node_modules/roslib/build/roslib.min.js',
                 'web/node_modules/chart.js/dist/chart.umd.js',
                 'web/node_modules/bootstrap/dist/css/bootstrap.min.css'):
        assert (prefix / 'share' / 'tams_pour' / data).is_file(), data
    for dev in ('web/test', 'web/node_modules/eslint', 'web/eslint.config.js'):  # not served
        assert not (prefix / 'share' / 'tams_pour' / dev).exists(), dev
