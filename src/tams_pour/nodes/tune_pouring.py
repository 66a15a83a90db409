"""Self-tuning (thesis 8.3.1): pour on the cell, weigh on the glass scale, fit, write the file.

    roslaunch tams_pour pour.launch rviz:=false [plant:="{...}"] &
    rosrun tams_pour tune_pouring [--pours 4] [--validate 4] [--output FILE]

Needs **4 pours** to fit (one of each type, fills from 350 to 600 g: the glugging of a full
bottle, the weir of an emptier one, the spout), each a ``/pourAmount`` goal (closed loop,
with the parameters the server has now) from a fill set through ``/sim_cell/set_liquid``
into an emptied glass. While each runs it records the arm's ``/joint_states`` (the mouth
through the kinematics and the grasp) and the glass scale; then
:func:`tams_pour.control.tuning.fit_pours` finds the liquid's discharge and glugging
coefficients, the scale's lag and the empty bottle's mass (from where the flow started) that
make the model reproduce the scale, and the flow factor's remaining spread. The result is
written to ``--output`` (default: the file the trajectory server reads, its
``~pouring_config``, by default the package's ``config/pouring.yaml``) and, with the fit's
spreads, as the bottle's and liquid's entry of the database the server learns into from every
pour (its ``~learned``: :mod:`tams_pour.control.learning`; the server's learning is off during
the fitting pours, which all run from the file); the server is told to read them
(``<server>/reload``), and ``--validate`` further requests (drawn with ``--seed``) are poured
with them and tabulated (and learned from). Nothing reads the simulated cell's own
parameters: only the sensors. ``--records`` saves the recorded pours (``.npz``).

On a real cell (``--prompt``) there is no ``/sim_cell/set_liquid``: before each pour the tool
says what to do (fill the bottle to about the fill asked for, on a scale or by the bottle's
marks: the wrist sensor weighs it anyway; put the spout on or take it off; empty the glass and
set it back on its scale; hand the bottle to the gripper) and waits for Enter.
"""
from __future__ import annotations

import argparse
import dataclasses
import threading

import actionlib
import numpy as np
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from tams_pour.msg import PourAmountAction, PourAmountGoal, PourAmountResult
from tams_pour.srv import SetLiquid

from .. import cli
from ..arm.kinematics import UR5Kinematics
from ..cell.gripper import grasp_transform
from ..cell.sensors import settled
from ..cell.tree import cell_tree
from ..control.controller import load_control_parameters, save_control_parameters
from ..control.evaluation import batch_requests, mouth_path
from ..control.learning import LearnedDatabase, entry_key, tuned_estimate
from ..control.tuning import Record, fit_pours, tuned_parameters
from ..errors import ConfigError
from ..liquid.model import GlassGeometry
from ..ros.params import config_path, load_cell_from_params
from ..ros.server_config import default_learned_path, set_server_params

#: the fitting pours: (amount g, type, fill g)
FIT_POURS = ((80.0, 'normal', 600.0), (50.0, 'high', 350.0), (70.0, 'slow', 500.0),
             (60.0, 'spout', 400.0), (100.0, 'normal', 300.0), (40.0, 'high', 650.0),
             (90.0, 'slow', 250.0), (110.0, 'spout', 550.0))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='tune_pouring', description=__doc__.splitlines()[0])
    parser.add_argument('--pours', type=cli.count(1, len(FIT_POURS)), default=4,
                        help='pours to fit from (the first N of a fixed set)')
    parser.add_argument('--validate', type=cli.count(0), default=4,
                        help='requests poured afterwards with the fitted values')
    parser.add_argument('--seed', type=int, default=7, help='of the validation requests')
    parser.add_argument('--output', type=cli.output_file, default=None,
                        help="the controller's file (default: the server's ~pouring_config)")
    parser.add_argument('--server', default='/trajectory_server',
                        help='the trajectory server node (its ~pouring_config and ~reload)')
    parser.add_argument('--records', type=cli.output_file, default=None,
                        help='also save the recorded pours (.npz)')
    parser.add_argument('--prompt', action='store_true',
                        help='a real cell: ask a person to refill the bottle and empty the '
                             'glass before each pour (no /sim_cell/set_liquid)')
    parser.add_argument('--timeout', type=cli.positive, default=30.0,
                        help='s to wait for the master and the action server')
    args = parser.parse_args(argv)
    cli.interruptible('tune_pouring', lambda: run(args))


class _Recorder:
    """The arm's joint states and the glass scale's readings, stamped (thread-safe)."""

    def __init__(self, joints: list[str], scale_topic: str) -> None:
        self.joints = joints
        self.states: list[tuple[float, np.ndarray]] = []
        self.readings: list[tuple[float, float]] = []
        self._lock = threading.Lock()
        self._subs = [rospy.Subscriber('/joint_states', JointState, self._on_joints,
                                       queue_size=50),
                      rospy.Subscriber(scale_topic, Float64, self._on_scale, queue_size=20)]

    def _on_joints(self, msg) -> None:
        index = {n: i for i, n in enumerate(msg.name)}
        if all(n in index for n in self.joints):
            q = np.array([msg.position[index[n]] for n in self.joints])
            with self._lock:
                self.states.append((msg.header.stamp.to_sec(), q))

    def _on_scale(self, msg) -> None:
        import rospy
        with self._lock:
            self.readings.append((rospy.get_time(), float(msg.data)))

    def clear(self) -> None:
        with self._lock:
            self.states, self.readings = [], []

    def taken(self) -> tuple[list, list]:
        with self._lock:
            return list(self.states), list(self.readings)


def ask_to_prepare(number: int, fill: float, spout: bool, ask=input) -> None:
    """Ask the person at a real cell to prepare pour ``number`` from about ``fill`` g (with
    the spout when ``spout``) and wait for Enter (``ask``: :func:`input` or a stand-in)."""
    text = (f'pour {number}: fill the bottle with about {fill:.0f} g of the liquid, '
            f'{"put the pour spout on" if spout else "take the pour spout off"}, empty the '
            f'glass and set it back on its scale, give the bottle to the gripper; then press '
            f'Enter (Ctrl-D stops) ')
    try:
        ask(text)
    except EOFError:
        raise SystemExit(f'tune_pouring: stopped before pour {number}') from None


class TuningSession:
    """The cell as the tool pours on it: the ``/pourAmount`` client, the recorder of joint
    states and scale readings, and what turns a recorded pour into a :class:`Record`."""

    def __init__(self, args: argparse.Namespace) -> None:
        cli.wait_for_master('tune_pouring', args.timeout)
        rospy.init_node('tune_pouring', anonymous=True, disable_signals=True)
        self.args = args
        self.cell = cell = load_cell_from_params()
        # what the server pours with: its file (its parameter, or the package's as the server
        # defaults to it); the fit goes to --output, by default the same file
        self.current = rospy.get_param(f'{args.server}/pouring_config',
                                       config_path('pouring.yaml'))
        self.output = args.output or self.current
        try:                                 # refused before any pour, not after 85 s
            cli.output_file(self.output)
        except argparse.ArgumentTypeError as err:
            raise SystemExit(f'tune_pouring: --output {err}') from None
        try:
            self.believed = load_control_parameters(self.current, cell.liquid)
        except ConfigError as err:
            raise SystemExit(f'tune_pouring: {err}') from err
        self.scale_topic = rospy.get_param(f'{args.server}/scale_topic', '/glass_scale/weight')
        self.client = actionlib.SimpleActionClient('/pourAmount', PourAmountAction)
        if not self.client.wait_for_server(rospy.Duration(args.timeout)):
            raise SystemExit('tune_pouring: no /pourAmount action server (is pour.launch '
                             'running?)')
        self.set_liquid = rospy.ServiceProxy('/sim_cell/set_liquid', SetLiquid)
        if not args.prompt:
            try:
                self.set_liquid.wait_for_service(args.timeout)
            except rospy.ROSException as err:
                raise SystemExit('tune_pouring: no /sim_cell/set_liquid: it refills the bottle '
                                 'and empties the glass between pours on the simulated cell '
                                 '(on a real cell: --prompt)') from err
        tree = cell_tree(cell)
        self.kin = UR5Kinematics.from_cell(cell, tree)
        self.world2base = tree.fixed_transform(cell.world_frame, cell.base_frame)
        self.glass = GlassGeometry.of(tree.fixed_transform(cell.world_frame, cell.frame('glass')),
                                      cell.glass)
        self.tool2mouth = grasp_transform(cell.bottle)
        self.recorder = _Recorder(list(cell.joint_names), self.scale_topic)
        self.poured = 0

    def prepare(self, fill: float, spout: bool) -> None:
        """The bottle filled with ``fill`` g and the glass emptied: by the simulated cell, or
        by the person at a real one (``--prompt``)."""
        self.poured += 1
        if self.args.prompt:
            ask_to_prepare(self.poured, fill, spout)
            return
        answer = self.set_liquid(fill, True, 1 if spout else 0)
        if not answer.success:
            raise SystemExit(f'tune_pouring: /sim_cell/set_liquid: {answer.message}')

    def settled_tare(self, timeout: float = 10.0) -> float:
        """The emptied glass's reading (kg) once the scale is at rest."""
        self.recorder.clear()
        deadline = rospy.get_time() + timeout
        while True:
            rospy.sleep(0.5)
            _, before = self.recorder.taken()
            last = [v for _, v in before[-5:]]
            if len(last) == 5 and settled(last):
                return float(np.mean(last))
            if rospy.get_time() > deadline:
                raise SystemExit(f'tune_pouring: the glass scale on {self.scale_topic} does '
                                 f'not settle ({len(before)} readings in {timeout:.0f} s)')

    def pour(self, amount: float, kind: str, fill: float
             ) -> tuple[PourAmountResult, Record | None]:
        """One ``/pourAmount`` of ``amount`` g ``kind`` from ``fill`` g: (its result, the
        recorded pour, None where a fault ended it or too little was recorded)."""
        self.prepare(fill, kind == 'spout')
        tare = self.settled_tare()
        start = rospy.get_time()
        result = cli.pour_goal('tune_pouring', self.client,
                               PourAmountGoal(amount=amount, type=kind, motion_id=-1))
        if result is None:
            raise SystemExit('tune_pouring: no result in 300 s')
        # a pour that missed is what the fit learns from; one a fault ended is not
        if result.fault or not result.final:
            return result, None
        return result, self.record(start, tare, result.fill / 1000, kind == 'spout')

    def record(self, start: float, tare: float, fill: float, spout: bool) -> Record | None:
        """What the recorder took since ``start`` (ROS s) as a pour from ``fill`` kg."""
        states, readings = self.recorder.taken()
        states = [(t, q) for t, q in states if t >= start]
        readings = [(t, v) for t, v in readings if t >= start]
        if len(states) < 2 or len(readings) < 3:
            return None
        times = np.array([t for t, _ in states])
        keep = np.concatenate([[True], np.diff(times) > 0])
        q = np.array([q for _, q in states])[keep]
        mouths = mouth_path(self.kin, q, self.world2base, self.tool2mouth, self.cell.tool_frame)
        return Record(times[keep], mouths, np.array([t for t, _ in readings]),
                          np.array([v - tare for _, v in readings]), fill, spout)


def run(args: argparse.Namespace) -> None:
    """Pour, fit, write, reload, validate (module docstring)."""
    session = TuningSession(args)
    # the fitting pours all run from the controller's file: the server's learning from every
    # pour would move the values (and the empty mass the fills are weighed against) between
    # them; it is off until the fit is written to the same database
    learned = rospy.get_param(f'{args.server}/learned', default_learned_path())
    set_server_params(args.server, {'learned': ''})
    try:
        records = fitting_pours(session, args.pours)
    finally:
        if learned:
            set_server_params(args.server, {'learned': learned})
    if args.records:
        save_records(args.records, records)
    believed, cell = session.believed, session.cell
    result = fit_pours(records, cell.bottle, session.glass, believed,
                       progress=lambda text: print(f'  {text}', flush=True))
    tuned = dataclasses.replace(tuned_parameters(believed, result,
                                                 believed.empty_mass(cell.bottle)),
                                tuned_for=entry_key(cell.bottle.name, cell.liquid.name))
    comment = _comment(believed, tuned, result, args.pours)
    print(comment, flush=True)
    save_control_parameters(session.output, tuned, comment)
    if learned:
        LearnedDatabase(learned).store(cell.bottle.name, cell.liquid.name,
                                       tuned_estimate(tuned, result, cell.bottle, args.pours))
    set_server_params(args.server, {'pouring_config': session.output})
    print(f'tune_pouring: wrote {session.output}' + (f' and {cell.bottle.name} with '
                                                       f'{cell.liquid.name} in {learned}'
                                                       if learned else '')
          + f'; {args.server} reloaded them', flush=True)
    if args.validate:
        validate(session, args.validate, args.seed)


def fitting_pours(session: TuningSession, count: int) -> list[Record]:
    """The first ``count`` of :data:`FIT_POURS`, recorded; any that fails ends the tool."""
    records = []
    print(f'tune_pouring: {count} pours to fit from, with {session.current}', flush=True)
    for k, (amount, kind, fill) in enumerate(FIT_POURS[:count]):
        result, record = session.pour(amount, kind, fill)
        if record is None:
            raise SystemExit(f'tune_pouring: pour {k + 1} ({amount:.0f} g {kind} from '
                             f'{fill:.0f} g) failed: {result.reason}')
        records.append(record)
        print(f'  pour {k + 1}/{count}: {amount:.0f} g {kind} from {fill:.0f} g -> '
              f'{result.poured:.1f} g ({len(record.times)} joint states, '
              f'{len(record.readings)} scale readings)', flush=True)
    return records


def validate(session: TuningSession, count: int, seed: int) -> None:
    """``count`` requests (:func:`~tams_pour.control.evaluation.batch_requests`) poured with
    the fitted values, tabulated; every pour that was measured counts, within its tolerance
    or not."""
    print('| request | type | initial | poured | error |\n| --- | --- | --- | --- | --- |')
    errors = []
    for amount, kind, fill in batch_requests(count, seed):
        answer, _ = session.pour(amount, kind, fill)
        if answer.poured_by and not answer.fault:
            errors.append(answer.poured - amount)
            print(f'| {amount:.1f} g | {kind} | {fill:.0f} g | {answer.poured:.1f} g | '
                  f'{errors[-1]:+.1f} g |', flush=True)
        else:
            print(f'| {amount:.1f} g | {kind} | {fill:.0f} g | failed: {answer.reason} | |',
                  flush=True)
    if errors:
        print(f'validation: {len(errors)} pours, median |error| '
              f'{np.median(np.abs(errors)):.1f} g, max {np.max(np.abs(errors)):.1f} g')


def save_records(path: str, records: list) -> None:
    """The recorded pours as one ``.npz`` (arrays ``<field>_<k>``), written atomically."""
    import os
    import tempfile
    arrays = {f'{name}_{k}': np.asarray(getattr(r, name)) for k, r in enumerate(records)
              for name in ('times', 'mouths', 'reading_times', 'readings', 'fill', 'spout')}
    folder = os.path.dirname(os.path.abspath(path))
    with tempfile.NamedTemporaryFile(dir=folder, suffix='.npz', delete=False) as f:
        np.savez_compressed(f, **arrays)
    os.replace(f.name, path)


def _comment(believed, tuned, result, pours: int) -> str:
    """The file's header: what was fitted from what, before and after."""
    lines = ["What the adaptive pour's controller believes and how it decides "
             '(tams_pour.control.controller.ControlParameters),',
             'written by rosrun tams_pour tune_pouring (run it again, or edit by hand).',
             f'tune_pouring: fitted from {pours} pours on the glass scale '
             f'({result.evaluations} model replays); scale residual '
             f'{result.rms_before * 1000:.2f} g -> {result.rms_after * 1000:.2f} g rms']
    for name, old, new in (
            ('discharge_coefficient', believed.liquid.discharge_coefficient,
             tuned.liquid.discharge_coefficient),
            ('glug_coefficient', believed.liquid.glug_coefficient,
             tuned.liquid.glug_coefficient),
            ('scale_lag (s)', believed.scale_lag, tuned.scale_lag),
            ('bottle_empty_mass (kg)', believed.bottle_empty_mass, tuned.bottle_empty_mass),
            ('flow_spread', believed.flow_spread, tuned.flow_spread)):
        was = 'the bottle table' if old is None else f'{old:.4g}'
        lines.append(f'  {name}: {was} -> {new:.4g}')
    lines.append('flow factors left per pour: '
                 + ', '.join(f'{f:.3f}' for f in result.flow_factors))
    lines.append("the liquid's density and viscosity factor come from config/liquids.yaml")
    return '\n'.join(lines)

