"""A small simulated lab, extracted, and a trajectory server over it (rostest suites)."""
import subprocess


def extracted_lab(tmp_path_factory, seed, bags, configs):
    """simulate_lab + extract into a temporary folder; (Trajectory bag, summary JSON) paths."""
    lab = tmp_path_factory.mktemp('lab')
    subprocess.run(['rosrun', 'tams_pour', 'simulate_lab', '--out', str(lab), '--seed', str(seed),
                    '--bags', str(bags), '--configs', configs], check=True, capture_output=True)
    bag, summary = lab / 'trajectories.bag', lab / 'summary.json'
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
