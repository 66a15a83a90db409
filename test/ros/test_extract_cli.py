"""The extract tool end to end on simulated recordings (thesis 6.1, 7.1)."""
import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest
from conftest import rosrun

from tams_pour.motion.extraction import match_labels
from tams_pour.motion.recording import MotionSummary

pytestmark = pytest.mark.slow          # make test-fast leaves it out


def extract(folder, out, *extra):
    return rosrun('extract', '--bag-folder', str(folder), '--out-bag', str(out / 'traj.bag'),
                  '--csv-folder', str(out / 'csv'), '--summary-json', str(out / 'summary.json'),
                  *extra, check=False)


def agreement(out, truth):
    extracted = [MotionSummary.from_json(d) for d in json.loads((out / 'summary.json').read_text())]
    return match_labels(extracted, [MotionSummary.from_json(d) for d in truth])


def test_help_without_a_master():
    text = rosrun('extract', '--help').stdout
    for flag in ('--bag-folder', '--bags', '--out-bag', '--csv-folder', '--bottle-weight',
                 '--x-limit', '--y-toggle', '--min-tilt', '--max-weight-diff',
                 '--min-weight-repetition', '--show-whole-bag', '--summary-json',
                 '--pose-topic', '--weight-topic', '--weight-unit', '--glass-calibration'):
        assert flag in text


def test_small_lab_extracted_like_the_truth(tmp_path, small_lab):
    folder, truth = small_lab
    result = extract(folder, tmp_path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith('[1/3] ') and 'motions' in lines[0]         # progress per bag
    assert lines[-1].startswith('Parameters (X, T, W, R) = (20, 50, 045, 2): extracted')
    a = agreement(tmp_path, truth)
    assert a.correct >= 0.99 * a.truths and a.invented == 0
    names = sorted(os.listdir(tmp_path / 'csv'))
    assert len(names) == a.extracted and all(n.startswith('init_') for n in names)
    df = pd.read_csv(tmp_path / 'csv' / names[0])
    assert {'time', 'tilt_deg', 'speed'} <= set(df.columns) and len(df) > 100


def test_a_broken_bag_is_named_and_the_others_still_processed(tmp_path, small_lab):
    folder, truth = small_lab
    copy = tmp_path / 'lab'
    shutil.copytree(folder, copy)
    broken = copy / truth[0]['bag']
    data = broken.read_bytes()
    broken.write_bytes(data[:len(data) // 3])
    out = tmp_path / 'out'
    result = extract(copy, out)
    assert result.returncode == 0
    assert f'{truth[0]["bag"]}: skipped' in result.stdout
    assert 'the bag is not indexed' in result.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary and truth[0]['bag'] not in {m['bag'] for m in summary}


def test_nothing_to_extract_writes_nothing(tmp_path):
    empty = tmp_path / 'empty'
    empty.mkdir()
    result = extract(empty, tmp_path / 'out')
    assert result.returncode != 0 and 'no bags match' in result.stderr
    assert not (tmp_path / 'out').exists()


def test_optimize_extraction_marks_the_best_row(small_lab):
    folder, _ = small_lab
    result = rosrun('optimize_extraction', '--bag-folder', str(folder), '--labels',
                    str(folder / 'ground_truth.json'), '--x-limits', '0.2', '0.3', '--tilts', '50',
                    '--weight-diffs', '0.001', '0.045', '--repetitions', '2')
    rows = [line for line in result.stdout.splitlines()[2:] if line.startswith(('* ', '  '))]
    assert len(rows) == 4 and sum(row.startswith('* ') for row in rows) == 1
    assert 'best: (X, T, W, R) = (20, 50, 045, 2)' in result.stdout


def test_acceptance_on_the_default_simulated_lab(tmp_path, default_lab):
    """simulate_lab --seed 1 (13 bags, ~220 motions), default parameters: >= 99 % of the true
    motions found with the right validity and amounts within 2 g, none invented."""
    folder, truth = default_lab
    assert 200 <= len(truth) <= 240
    result = extract(folder, tmp_path)
    assert result.returncode == 0
    a = agreement(tmp_path, truth)
    assert a.correct >= 0.99 * a.truths, a
    assert a.invented == 0
    # the output bag opens with rosbag and with the independent rosbags reader
    import rosbag
    with rosbag.Bag(str(tmp_path / 'traj.bag')) as bag:
        assert bag.get_message_count('/trajectories') == a.extracted
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    msg_dir = Path(__file__).resolve().parents[2] / 'msg'
    types = {}
    for name in ('PoseStampedArray', 'Trajectory'):
        types.update(get_types_from_msg((msg_dir / f'{name}.msg').read_text(),
                                        f'tams_pour/msg/{name}'))
    store.register(types)
    with AnyReader([tmp_path / 'traj.bag'], default_typestore=store) as reader:
        first = next(reader.messages())
        msg = reader.deserialize(first[2], first[0].msgtype)
    assert len(msg.stampedPoses.data) > 100 and msg.configuration in range(1, 10)


def test_outputs_are_one_set_a_used_csv_folder_is_refused_and_overwrite_replaces_it(
        tmp_path, small_lab):
    folder, _ = small_lab
    (tmp_path / 'csv').mkdir()
    (tmp_path / 'csv' / 'stale.csv').write_text('old')
    refused = extract(folder, tmp_path)
    assert refused.returncode == 2 and '--csv-folder' in refused.stderr and 'not empty' in \
        refused.stderr
    assert not (tmp_path / 'traj.bag').exists()                # checked before any work
    result = extract(folder, tmp_path, '--overwrite')
    assert result.returncode == 0, result.stderr
    names = sorted(os.listdir(tmp_path / 'csv'))
    assert 'stale.csv' not in names                             # replaced whole
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert [m['id'] for m in summary] == list(range(len(summary)))   # the id the services take
    assert len(names) == len(summary)
    failed = [m for m in summary if not m['valid']]
    for m in failed:                                            # the thesis' name + the failure
        assert any(n.endswith(f'_config_{m["configuration"]}_{m["failure"]}.csv') for n in names)
    assert not [n for n in os.listdir(tmp_path) if n.startswith('.')]  # no temporary left


def test_ctrl_c_leaves_the_old_set_and_prints_one_line(tmp_path, default_lab):
    import hashlib
    import signal
    import subprocess
    folder, _ = default_lab
    out = tmp_path
    (out / 'summary.json').write_text('[]\n')
    before = hashlib.sha256((out / 'summary.json').read_bytes()).hexdigest()

    def as_a_terminal_starts_it():
        # a shell starts a foreground command with SIGINT at its default and unblocked,
        # whatever this test process inherited or a library here changed (after the whole core
        # suite the child once inherited SIGINT ignored or blocked and ran to the end)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])

    process = subprocess.Popen(
        ['rosrun', 'tams_pour', 'extract', '--bag-folder', str(folder), '--out-bag',
         str(out / 'traj.bag'), '--summary-json', str(out / 'summary.json')],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=as_a_terminal_starts_it)
    first = process.stdout.readline()                           # the first bag is done
    process.send_signal(signal.SIGINT)
    assert first.startswith('[1/13]'), first
    out_text, err = process.communicate(timeout=120)
    assert process.returncode == 130, (err, out_text)
    assert err.strip().splitlines() == ['extract: interrupted; no output was changed']
    assert hashlib.sha256((out / 'summary.json').read_bytes()).hexdigest() == before
    assert not (out / 'traj.bag').exists()
    assert not [n for n in os.listdir(out) if n.startswith('.')]
