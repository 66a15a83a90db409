"""The tams_pour demo: simulated lab, extraction, the simulated cell, a pour, an amount.

``make demo`` runs it (``make demo ONCE=1`` exits when done). Steps print what they did; the
exit status is non-zero if a step failed.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

import numpy as np

from ..arm.kinematics import UR5Kinematics
from ..arm.trajectory import JointTrajectory
from ..cell.config import CONFIG_DIR, load_cell
from ..cell.tree import cell_tree
from ..geometry.transforms import rpy_from_matrix

PAGE = 'http://localhost:8000/'
BRIDGE = 'ws://localhost:9090'


class SimulatedCellLaunch:
    """roslaunch of web.launch (the cell, the pourer, the bridge and the page) in a child
    process, stopped on exit."""

    def __init__(self, rviz: bool) -> None:
        self.rviz = rviz
        self.process: subprocess.Popen | None = None

    def __enter__(self) -> SimulatedCellLaunch:
        log = os.path.join(os.environ.get('ROS_HOME', '/tmp'), 'demo_roslaunch.log')
        os.makedirs(os.path.dirname(log), exist_ok=True)
        self.log = open(log, 'w')
        trajectories = os.path.join(CACHE, 'trajectories.bag')
        self.process = subprocess.Popen(
            ['roslaunch', 'tams_pour', 'web.launch', f'rviz:={str(self.rviz).lower()}',
             f'trajectories:={trajectories}'],
            stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        print(f'[demo] roslaunch tams_pour web.launch rviz:={str(self.rviz).lower()} '
              f'(the simulated cell, the trajectory server, the bridge and the web page; '
              f'log: {log})')
        return self

    def __exit__(self, *exc) -> None:
        if self.process and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
        self.log.close()


def wait_for_master(timeout: float = 30.0) -> None:
    import rosgraph
    deadline = time.time() + timeout
    while not rosgraph.is_master_online():
        if time.time() > deadline:
            raise RuntimeError(f'no ROS master after {timeout:.0f} s')
        time.sleep(0.2)


def demo_trajectory(q0: np.ndarray) -> JointTrajectory:
    """A short show of the arm: turn towards the glass, tilt the bottle as if to pour, back."""
    tilt = q0 + np.array([0.35, 0.0, 0.0, 0.0, 0.0, 0.0])
    pour = tilt + np.array([0.0, 0.10, -0.10, 0.0, 0.0, 1.2])
    points = np.array([tilt, pour, tilt, q0])
    return JointTrajectory(np.array([2.0, 4.5, 6.5, 8.5]), points)


def move_arm(cell_desc) -> bool:
    import rospy
    import tf2_ros

    from ..ros.arm_client import ArmClient, TrajectoryRefused
    from ..ros.conversions import transform_from_transform_msg

    tree = cell_tree(cell_desc)
    kin = UR5Kinematics.from_cell(cell_desc, tree)
    arm = ArmClient(cell_desc.joint_names, cell_desc.limits)
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    q0 = arm.wait()
    traj = demo_trajectory(q0)
    print(f'[demo] arm at {np.round(q0, 4).tolist()} rad')
    for t, q in zip(traj.time, traj.q):
        print(f'[demo]   point at {t:4.1f} s: {np.round(q, 4).tolist()}')
    try:
        arm.check(traj)
        print('[demo] limit check passed (positions, velocities, accelerations of the '
              'interpolated motion)')
    except TrajectoryRefused as err:
        print(f'[demo] refused before sending: {err}')
        return False
    started = time.time()
    result = arm.execute(traj)
    print(f'[demo] FollowJointTrajectory result: {result.state_name}, error_code '
          f'{result.error_code} after {time.time() - started:.2f} s')
    rospy.sleep(0.2)
    q_end = arm.wait()
    error = float(np.max(np.abs(q_end - traj.q[-1])))
    print(f'[demo] final joint state {np.round(q_end, 4).tolist()}, max error {error:.2e} rad')
    tool = cell_desc.tool_frame
    msg = buffer.lookup_transform(kin.base, tool, rospy.Time(0), rospy.Duration(2.0))
    T_tf = transform_from_transform_msg(msg.transform)
    T_fk = kin.fk(q_end, tool)
    deviation = float(np.linalg.norm(T_tf[:3, 3] - T_fk[:3, 3]))
    print(f'[demo] {tool} from tf {np.round(T_tf[:3, 3], 4).tolist()} m, rpy '
          f'{np.round(np.degrees(rpy_from_matrix(T_tf[:3, :3])), 2).tolist()} deg; '
          f'core FK differs by {deviation * 1000:.4f} mm')
    return result.succeeded and error < 1e-3 and deviation < 1e-4


ROOT = os.path.dirname(os.path.realpath(CONFIG_DIR))
CACHE = os.path.join(ROOT, '.cache')
LAB = os.path.join(CACHE, 'lab_seed1')


def simulate_lab_once() -> None:
    """The default simulated lab (seed 1), generated once into .cache/."""
    if os.path.exists(os.path.join(LAB, 'ground_truth.json')):
        print(f'[demo] simulated lab: reusing {os.path.relpath(LAB, ROOT)} '
              f'(delete it to simulate again)')
        return
    print(f'[demo] simulating the pouring lab (seed 1, 13 recordings) into '
          f'{os.path.relpath(LAB, ROOT)}')
    # the tool itself, as a user runs it (a node does not import another node)
    done = subprocess.run(['rosrun', 'tams_pour', 'simulate_lab', '--out', LAB, '--seed', '1'])
    if done.returncode != 0:
        print(f'[demo] FAILED: simulate_lab exited with {done.returncode}')
        sys.exit(1)


def extract_motions() -> bool:
    """Extraction with the default parameters; prints the table 7.1 line and the agreement."""
    import json

    from ..motion.extraction import match_labels
    from ..motion.recording import MotionSummary
    from ..ros.extraction_run import ExtractorConfig, run_extraction
    config = ExtractorConfig(bag_folder=LAB, out_bag=os.path.join(CACHE, 'trajectories.bag'),
                             csv_folder=os.path.join(CACHE, 'csv'),
                             summary_json=os.path.join(CACHE, 'extraction.json'))
    print('[demo] extracting the motions (thesis 6.1) ->', os.path.relpath(config.out_bag, ROOT))
    run = run_extraction(config, lambda line: print('[demo]   ' + line, flush=True))
    with open(os.path.join(LAB, 'ground_truth.json')) as f:
        truth = [MotionSummary.from_json(d) for d in json.load(f)]
    agreement = match_labels([m.summary() for m in run.motions], truth)
    print(f'[demo] table 7.1: {run.stats.line() if run.stats else "no statistics"}')
    print(f'[demo] against the ground truth: {agreement.correct} of {agreement.truths} motions '
          f'right ({agreement.share:.1%}), {agreement.invented} invented')
    return not run.errors and agreement.share >= 0.99


def check_page() -> bool:
    """The page is served and the bridge answers a rosapi call, as the page's first one."""
    import asyncio
    import json
    import urllib.request

    from tornado.websocket import websocket_connect

    async def topics() -> list:
        connection = await asyncio.wait_for(websocket_connect(BRIDGE), 10)
        connection.write_message(json.dumps({'op': 'call_service', 'id': 'demo',
                                             'service': '/rosapi/topics'}))
        message = await asyncio.wait_for(connection.read_message(), 10)
        connection.close()
        if message is None:                         # the bridge closed the connection
            return []
        answer = json.loads(message)
        return answer['values']['topics'] if answer.get('result') else []
    deadline = time.time() + 30
    while True:
        try:
            with urllib.request.urlopen(PAGE, timeout=5) as reply:
                page = reply.read().decode()
            served = asyncio.run(topics())
            if '/tams_pour/pour_result' in served:      # the trajectory server is up too
                break
            problem = 'the bridge does not list /tams_pour/pour_result yet'
        except (TimeoutError, OSError) as err:
            problem = f'the web page or the bridge does not answer: {err}'
        if time.time() > deadline:
            print(f'[demo] {problem}')
            return False
        time.sleep(0.5)
    print(f'[demo] web page: {PAGE} ({len(page)} bytes), bridge {BRIDGE} lists '
          f'{len(served)} topics, e.g. {", ".join(served[:3])}')
    return '<title>tams_pour' in page


def pour_one() -> bool:
    """/pour one valid motion of configuration 1 and print what the pourer did."""
    import json

    from tams_pour.ros.pour_client import PourClient
    with open(os.path.join(CACHE, 'extraction.json')) as f:
        summary = json.load(f)
    motion = next(i for i, m in enumerate(summary) if m['valid'] and m['configuration'] == 1)
    client = PourClient()
    print(f'[demo] /pour motion {motion} ({summary[motion]["poured_amount"]:.0f} g from '
          f'{summary[motion]["initial_amount"]:.0f} g by a person, configuration 1), '
          f'smoothed with 20 kernels')
    started = time.time()
    ok, r = client.pour(motion)
    if not ok or r is None:
        print(f'[demo] the pour failed: {r["reason"] if r else "no result on the result topic"}')
        return False
    print(f'[demo]   planned in {r["planning_s"]:.2f} s (rotation {r["rotation_deg"]:.0f} deg '
          f'about the glass), executed in {time.time() - started:.1f} s')
    print(f'[demo]   human timeline: duration ratio robot/human {r["duration_ratio"]:.2f} (the '
          f'limits allow {r["duration_ratio_bound"]:.2f} at best: the cell\'s acceleration limit '
          f'of 3 rad/s^2, from and to rest), synchronised mouth deviation median '
          f'{r["deviation_median_mm"]:.1f} mm, max {r["deviation_max_mm"]:.1f} mm')
    shares = r['executed_limit_shares']
    print(f'[demo]   executed /joint_states within the limits: {r["executed_within_limits"]} '
          f'(largest shares: velocity {shares["velocity"]:.2f}, acceleration '
          f'{shares["acceleration"]:.2f})')
    print(f'[demo]   liquid model on the executed bottle mouth: robot poured '
          f'{r["robot_poured_g"]:.1f} g (human {r["human_poured_g"]:.1f} g), spilled '
          f'{r["robot_spilled_g"]:.1f} g')
    return bool(r['executed_within_limits'])


#: g: the demo's amount pour fails beyond this (the nominal table's bound for its largest error)
DEMO_GRAMS = 5.0


def pour_amount(grams: float = 60.0, fill: float = 450.0) -> bool:
    """/pourAmount ``grams`` (type normal) from a bottle the simulated cell fills with
    ``fill`` g, and print the request against the glass scale."""
    import actionlib
    import rospy
    from std_msgs.msg import Float64

    from tams_pour.msg import PourAmountAction, PourAmountGoal
    from tams_pour.srv import SetLiquid

    from ..cell.sensors import settled
    set_liquid = rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid)
    set_liquid.wait_for_service(30)
    if not set_liquid(fill, True, 0).success:
        print('[demo] the simulated cell did not take the fill')
        return False
    readings: list[float] = []
    rospy.Subscriber('/glass_scale/weight', Float64, lambda m: readings.append(m.data))
    # the tare once the scale is at rest: the glass was just emptied, and a tare taken while
    # the reading still moves shows grams the server (which waits for rest) does not
    deadline = time.monotonic() + 15.0
    while not settled(readings[-5:]) and time.monotonic() < deadline:
        rospy.sleep(0.1)
    tare = readings[-1] if readings else float('nan')
    client = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
    if not client.wait_for_server(rospy.Duration(30)):
        print('[demo] no /pourAmount action server')
        return False
    print(f'[demo] /pourAmount {grams:.0f} g (type normal) from a bottle holding {fill:.0f} g; '
          f'the glass scale reads {tare * 1000:.1f} g')
    started = time.time()
    client.send_goal(PourAmountGoal(amount=grams, type='normal', motion_id=-1))
    client.wait_for_result(rospy.Duration(300))
    result = client.get_result()
    if result is None or result.fault or not result.poured_by:
        print(f'[demo] the pour failed: {result.reason if result else "no result"}')
        return False
    rospy.sleep(1.0)
    scale = (readings[-1] - tare) * 1000 if readings else float('nan')
    print(f'[demo]   requested {grams:.1f} g; the glass scale got {scale:.1f} g '
          f'({scale - grams:+.1f} g) in {time.time() - started:.1f} s; the controller predicted '
          f'{result.predicted:.1f} g when it ended the pour (motion {result.motion_id}, bottle '
          f'weighed {result.fill:.0f} g on the wrist sensor)')
    # a miss's reason says 'missed: ...' itself
    print(f'[demo]   {"success: " if result.success else ""}{result.reason}')
    # the demo fails on a fault, or beyond the nominal table's largest error (docs/results.md);
    # a miss of the 2 g tolerance is shown as what it is
    return abs(result.poured - grams) <= DEMO_GRAMS


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='demo', description=__doc__.splitlines()[0])
    parser.add_argument('--once', action='store_true', help='exit when done')
    parser.add_argument('--rviz', choices=['auto', 'true', 'false'], default='auto',
                        help='show rviz (auto: when a display is there and not --once)')
    args = parser.parse_args(argv)
    rviz = (args.rviz == 'true' or args.rviz == 'auto' and not args.once
            and bool(os.environ.get('DISPLAY')) and os.environ.get('CI') != 'true')
    cell_desc = load_cell()
    print('[demo] 1/5 the simulated pouring lab')
    simulate_lab_once()
    print('[demo] 2/5 the extractor')
    if not extract_motions():
        print('[demo] FAILED: the extraction did not reproduce the ground truth')
        sys.exit(1)
    ok = False
    with SimulatedCellLaunch(rviz):
        try:
            wait_for_master()
            import rospy
            rospy.init_node('tams_pour_demo', anonymous=True, disable_signals=True)
            print('[demo] 3/5 moving the simulated UR5 through '
                  '/scaled_pos_joint_traj_controller/follow_joint_trajectory')
            ok = move_arm(cell_desc) and check_page()
            if ok:
                print('[demo] 4/5 the pourer: a recorded human motion on the simulated UR5')
                ok = pour_one()
            if ok:
                print('[demo] 5/5 a requested amount, closed loop on the glass scale')
                ok = pour_amount()
            print(f'[demo] {"done" if ok else "FAILED"}')
            if not args.once:
                print(f'[demo] the cell keeps running: open the web page {PAGE} (rviz: '
                      f'rviz/pour.rviz); Ctrl-C to quit')
                try:
                    signal.pause()
                except KeyboardInterrupt:
                    pass
        except (RuntimeError, KeyboardInterrupt) as err:
            print(f'[demo] stopped: {err}')
    sys.exit(0 if ok else 1)
