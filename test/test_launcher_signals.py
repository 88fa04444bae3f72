"""Launcher process handling: SIGTERM stops the whole graph, and a node that cannot start
(bad parameter) is reported with its one-line reason and exit code."""

import os
import re
import signal
import time

import pytest

from support import reserve_domain_id

from robolab_ros.launch.harness import Launched, graph_env


def _alive(pid):
    try:
        os.kill(pid, 0)
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split()[2] != 'Z'
    except (ProcessLookupError, FileNotFoundError):
        return False


def test_sigterm_stops_every_process_within_5_s():
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d)], graph_env(d))
    try:
        assert launched.wait_line('started joint_controller', 30), launched.output()
        pids = launched.pids()
        assert {'manipulator_plant', 'joint_controller'} <= set(pids)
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
                         'manipulator_plant.joints=[a, b, c, d, e, f, g]'], graph_env(d))
    try:
        code = launched.proc.wait(60)
        out = launched.output()
        assert code == 1, out
        assert 'manipulator_plant exited with code 2' in out
        assert "parameter 'joints'" in out and "['a', 'b'" in out
    finally:
        launched.kill()


@pytest.mark.parametrize('ending', ['duration', 'sigterm'])
def test_record_closes_the_bag_however_the_run_ends(tmp_path, ending):
    from robolab_ros.bag.info import bag_info
    from test_bag import assert_readers_agree

    d = reserve_domain_id()
    bag = tmp_path / 'run'
    args = ['manipulator', '--domain-id', str(d), '--record', str(bag)]
    if ending == 'duration':
        args += ['--duration', '8.0']
    launched = Launched(args, graph_env(d))
    try:
        if ending == 'sigterm':
            assert launched.wait_line('graph ready after', 90), \
                launched.output()
            time.sleep(2.0)
            os.kill(launched.proc.pid, signal.SIGTERM)
        assert launched.proc.wait(60) == 0, launched.output()
    finally:
        launched.kill()
    out = launched.output()
    assert 'recorder stopped with code 0' in out and 'bag closed' in out
    rows = re.findall(r'\[recorder\]\s+(/\S+): received (\d+), written (\d+)', out)
    assert rows and all(received == written for _, received, written in rows), rows
    written = {topic: int(n) for topic, _, n in rows}
    info = bag_info(str(bag))
    topics = {t.name: t.message_count for t in info.topics}
    assert topics['/joint_states'] > 100
    assert all(topics[t] == n for t, n in written.items() if t in topics)
    assert '/clock' in topics and '/forward_position_controller/commands' in topics
    assert_readers_agree(bag)
