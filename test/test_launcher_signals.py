"""Launcher process handling: SIGTERM stops the whole graph, and a node that cannot start
(bad parameter) is reported with its one-line reason and exit code."""

import os
import signal
import time

from probe import Launched
from support import reserve_domain_id, ros_env


def _alive(pid):
    try:
        os.kill(pid, 0)
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split()[2] != 'Z'
    except (ProcessLookupError, FileNotFoundError):
        return False


def test_sigterm_stops_every_process_within_5_s():
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d)], ros_env(d))
    try:
        assert launched.wait_line('started joint_controller', 30), launched.output()
        pids = launched.pids()
        assert set(pids) == {'manipulator_plant', 'joint_controller'}
        assert all(_alive(p) for p in pids.values())
        time.sleep(3.0)  # let the nodes come up fully
        t0 = time.monotonic()
        os.kill(launched.proc.pid, signal.SIGTERM)
        code = launched.proc.wait(10)
        elapsed = time.monotonic() - t0
        assert elapsed < 5.0, f'stop took {elapsed:.1f} s'
        assert code == 0, launched.output()
        assert not any(_alive(p) for p in pids.values())
        assert 'stopping (SIGTERM)' in launched.output()
    finally:
        launched.kill()


def test_node_failing_validation_is_reported():
    d = reserve_domain_id()
    # A joints list that the plant's URDF does not have: the plant stops at start with one
    # line naming the parameter; with --exit-on-failure the launcher stops the rest.
    launched = Launched(['manipulator', '--domain-id', str(d), '--exit-on-failure', '--set',
                         'manipulator_plant.joints=[a, b, c, d, e, f, g]'], ros_env(d))
    try:
        code = launched.proc.wait(60)
        out = launched.output()
        assert code == 1, out
        assert 'manipulator_plant exited with code 2' in out
        assert "parameter 'joints'" in out and "['a', 'b'" in out
    finally:
        launched.kill()
