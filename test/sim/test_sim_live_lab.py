"""The live lab's recording session: the rigid body, cut after its first motions."""
import numpy as np
import pytest

from tams_pour.geometry.transforms import matrix_from_quaternion
from tams_pour.sim.lab import load_lab, plan_recordings, simulate_recording
from tams_pour.sim.live_lab import recording_session


def test_a_live_recording_is_the_batch_one_cut_after_its_motions():
    lab = load_lab()
    plan = plan_recordings(lab, 3, 1, [2])[0]
    session = recording_session(lab, plan, motions=2, bag='2/anna/1.bag')
    recording, truths = simulate_recording(plan, lab)
    assert [m.index for m in session.truths] == [0, 1]
    assert all(m.bag == '2/anna/1.bag' for m in session.truths)
    t0 = recording.pose_time[0]
    assert session.truths[1].start == pytest.approx(truths[1].start - t0, abs=1e-3)
    # the recording ends in the rest after the second motion, before the third lift
    assert truths[1].end - t0 < session.duration < truths[2].start - t0
    # the body is the mouth moved by the markers' offset
    mouths = session.world2body @ lab.body2mouth
    n = len(session.pose_time)
    assert np.abs(mouths[:, :3, 3] - recording.pose[:n, :3]).max() < 1e-9
    assert np.abs(mouths[:, :3, :3] - matrix_from_quaternion(recording.pose[:n, 3:])).max() < 1e-9
    assert session.stable.dtype == bool and not session.stable.all()   # lifting is unstable
