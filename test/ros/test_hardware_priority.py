"""The simulated devices' priority: lowered where permitted, said so where not, never raised."""
import os
import subprocess
import sys

import pytest

CHILD = """
import os, sys, threading
from tams_pour.ros.hardware_priority import run_as_hardware
if sys.argv[1] == 'drop':                 # a user with no right to a lower nice value
    os.setgid(65534); os.setuid(65534)
ok = run_as_hardware('sim_test', int(sys.argv[2]))
seen = []
thread = threading.Thread(target=lambda: seen.append(os.getpriority(os.PRIO_PROCESS, 0)))
thread.start(); thread.join()
print(ok, os.getpriority(os.PRIO_PROCESS, 0), seen[0])
"""


def child(mode, nice):
    result = subprocess.run([sys.executable, '-c', CHILD, mode, str(nice)], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    ok, own, thread = result.stdout.split()
    return ok == 'True', int(own), int(thread), result.stderr


@pytest.mark.skipif(os.geteuid() != 0, reason='lowering a nice value needs root here')
def test_a_permitted_node_and_the_threads_it_starts_run_at_the_devices_nice_value():
    assert child('keep', -10)[:3] == (True, -10, -10)


@pytest.mark.skipif(os.geteuid() != 0, reason='needs root to become another user')
def test_a_node_without_the_right_says_so_and_runs_at_the_normal_priority():
    ok, own, thread, err = child('drop', -10)
    assert not ok and own == thread == os.getpriority(os.PRIO_PROCESS, 0)
    assert 'sim_test: runs at the normal priority' in err and 'CAP_SYS_NICE' in err


def test_a_nice_value_already_lower_is_kept():
    start = os.getpriority(os.PRIO_PROCESS, 0)
    ok, own, _, _ = child('keep', start + 5)
    assert ok and own == start
