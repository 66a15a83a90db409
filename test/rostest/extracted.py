"""A small simulated lab, extracted, and a trajectory server over it (rostest suites)."""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path


def extracted_lab(tmp_path_factory, seed, bags, configs):
    """simulate_lab + extract into a temporary folder; (Trajectory bag, summary JSON) paths.

    Under ``tools/run_tests.sh`` (``$TAMS_POUR_LAB_CACHE``, a folder of that run) suites asking
    for the same lab share one: it is written complete into a folder of its own and then
    renamed, so a suite reads a whole lab or builds it."""
    cache = os.environ.get('TAMS_POUR_LAB_CACHE')
    if not cache:
        return _simulate_and_extract(tmp_path_factory.mktemp('lab'), seed, bags, configs)
    lab = os.path.join(cache, f'seed{seed}-bags{bags}-configs{configs.replace(",", "_")}')
    if not os.path.isdir(lab):
        os.makedirs(cache, exist_ok=True)
        building = tempfile.mkdtemp(prefix='building-', dir=cache)   # renamed in place
        _simulate_and_extract(building, seed, bags, configs)
        try:
            os.rename(building, lab)
        except OSError:                         # another process renamed its own first
            if not os.path.isdir(lab):
                raise
            shutil.rmtree(building, ignore_errors=True)
    return _paths(lab)


def _paths(lab):
    lab = Path(lab)
    return lab / 'trajectories.bag', lab / 'summary.json'


def _simulate_and_extract(lab, seed, bags, configs):
    subprocess.run(['rosrun', 'tams_pour', 'simulate_lab', '--out', str(lab), '--seed', str(seed),
                    '--bags', str(bags), '--configs', configs], check=True, capture_output=True)
    bag, summary = _paths(lab)
    subprocess.run(['rosrun', 'tams_pour', 'extract', '--bag-folder', str(lab), '--out-bag',
                    str(bag), '--summary-json', str(summary)], check=True, capture_output=True)
    return bag, summary


def trajectory_server(bag, learned='', params=()):
    """The trajectory_server node over ``bag`` (terminate it when done), learning from every
    pour into the database ``learned`` ('': not learning, so each test's pours start from the
    package's values, not from what an earlier test or run taught); ``params``: more private
    parameters as ``_name:=value``."""
    return subprocess.Popen(['rosrun', 'tams_pour', 'trajectory_server', f'_trajectories:={bag}',
                             '__name:=trajectory_server', f"_learned:={learned or repr('')}",
                             *params])
