"""Discovery-sensitive behaviour, under both ROS_AUTOMATIC_DISCOVERY_RANGE values.

- The project's Fast DDS profile (config/fastdds_discovery.xml, robolab_ros/dds.py) is what
  the launcher, ``robolab run`` and the bag tools give their processes, unless the user set a
  profiles file; and Fast DDS really reads it.
- A new subscriber gets its first message from a running publisher without waiting for the
  publisher's 3-s periodic announcement.
- ``bag play`` into a listener that is already running delivers every message, run after
  run; ``--wait-for-subscribers`` waits on the publishers' matched status and names the
  topics that have no subscriber.
- ``bag record`` of a named topic records it from within 0.5 s of its publisher's
  appearance; with ``--type`` the subscription exists before the publisher does.

Every graph runs on its own ROS domain (test/support.py); processes are real (rclpy over Fast
DDS), each in its own process group, stopped by that group. Bounds are the issue's (0.5 s),
not the bench's p95 target: bench/bench_discovery.py measures that.
"""

import json
import os
import re
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from support import reserve_domain_id, start, stop, wait_for

from robolab_ros.launch import harness
from robolab_ros import dds
from robolab_ros.bag.catalog import MessageCatalog
from robolab_ros.bag.storage import BagWriter, open_reader

# mcap-ros2-support's vendored lark (imported with the bag tools' readers) imports sre_parse
pytestmark = pytest.mark.filterwarnings('ignore:module .sre_:DeprecationWarning')
HERE = Path(__file__).parent
PROBE = str(HERE / 'discovery_probe.py')
BAG = ['python', '-m', 'robolab_ros.bag']
RANGES = ('LOCALHOST', 'SUBNET')
PLAY_RUNS = 20  # the issue: 20 runs out of 20, both ranges
N_JS, N_BE = 100, 20  # messages of the replayed bag: reliable /js at 500 Hz, best effort /be
FAIL_FAST_S = 30.0


def graph_env(discovery_range, **extra):
    """An isolated domain, the discovery range under test, and the project's DDS profile."""
    env = harness.graph_env(reserve_domain_id(), discovery_range, **extra)
    for name in dds.PROFILE_ENV_VARS:
        env.pop(name, None)
    return dds.apply_profile(env)


class Lines:
    """Collects a process's output lines in a thread, so the test can wait on them."""

    def __init__(self, proc):
        self.proc, self.lines, self._lock = proc, [], threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip('\n'))

    def snapshot(self):
        with self._lock:
            return list(self.lines)

    def wait(self, pred, timeout=FAIL_FAST_S):
        return wait_for(lambda: pred(self.snapshot()) or self.proc.poll() is not None, timeout)

    def stop(self):
        rc, _ = stop(self.proc)  # the reader thread owns stdout
        time.sleep(0.1)
        return rc, '\n'.join(self.snapshot())


# -- the profile ----------------------------------------------------------------------------
def test_profile_file_sets_fast_announcements():
    path = dds.profile_path()
    assert path and Path(path).name == dds.PROFILE_NAME
    ns = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(path).getroot()
    part = root.find('f:profiles/f:participant', ns)
    assert part.get('is_default_profile') == 'true'
    disc = part.find('f:rtps/f:builtin/f:discovery_config', ns)
    lease = disc.find('f:leaseAnnouncement', ns)
    assert (int(lease.find('f:sec', ns).text), int(lease.find('f:nanosec', ns).text)) == \
        (0, 100_000_000)
    initial = disc.find('f:initialAnnouncements', ns)
    assert int(initial.find('f:count', ns).text) >= 5


def test_apply_profile_sets_both_names_unless_the_user_chose_a_file():
    env = dds.apply_profile({})
    assert env[dds.LEGACY_PROFILE_ENV] == env[dds.PROFILE_ENV] == dds.profile_path()
    assert env[dds.TRANSPORTS_ENV] == dds.TRANSPORTS
    mine = {dds.LEGACY_PROFILE_ENV: '/my/profile.xml'}
    assert dds.apply_profile(mine)[dds.PROFILE_ENV] == '/my/profile.xml'
    assert dds.TRANSPORTS_ENV not in mine  # a user's profile decides its transports
    assert dds.apply_profile({dds.TRANSPORTS_ENV: 'SHM'})[dds.TRANSPORTS_ENV] == 'SHM'
    # a Fast DDS 3 name alone is made to work with Jazzy's Fast DDS 2.14 too
    fastdds3 = dds.apply_profile({dds.PROFILE_ENV: '/my/v3.xml'})
    assert fastdds3[dds.LEGACY_PROFILE_ENV] == '/my/v3.xml'


def test_launcher_gives_its_nodes_and_itself_the_profile(monkeypatch):
    from robolab_ros.launch.launcher import Launcher, build_parser
    from robolab_ros.launch.manipulator import GRAPH

    for name in dds.PROFILE_ENV_VARS:  # set, then removed: monkeypatch restores the original
        monkeypatch.setenv(name, 'x')
        monkeypatch.delenv(name)
    launcher = Launcher(GRAPH, build_parser('t').parse_args([]))
    launcher.prepare()
    assert launcher.env[dds.LEGACY_PROFILE_ENV] == dds.profile_path()
    # the launcher's own participant (its graph clock) announces fast too
    assert os.environ[dds.LEGACY_PROFILE_ENV] == dds.profile_path()
    monkeypatch.setenv(dds.LEGACY_PROFILE_ENV, '/my/profile.xml')
    monkeypatch.delenv(dds.PROFILE_ENV)
    launcher = Launcher(GRAPH, build_parser('t').parse_args([]))
    launcher.prepare()
    assert launcher.env[dds.LEGACY_PROFILE_ENV] == '/my/profile.xml'


def test_robolab_run_applies_the_profile_before_the_node_starts():
    # a stand-in node entry point that prints what its process was given
    code = ('import os, sys; from robolab_ros import cli; '
            "cli.NODES['env_probe'] = 'json:dumps'; "
            "import json; json.dumps = lambda: print(os.environ.get('"
            f"{dds.LEGACY_PROFILE_ENV}')) or 0; "
            "sys.exit(cli.main(['run', 'env_probe']))")
    env = {k: v for k, v in os.environ.items() if k not in dds.PROFILE_ENV_VARS}
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == dds.profile_path()


def test_fast_dds_reads_the_profile_variable(tmp_path):
    """A profile that turns discovery off stops a publisher and a subscriber from meeting:
    proof that FASTRTPS_DEFAULT_PROFILES_FILE reaches Jazzy's Fast DDS (2.14 ignores the
    FASTDDS_ name, which is why dds.py sets both)."""
    off = tmp_path / 'off.xml'
    off.write_text(
        '<?xml version="1.0" encoding="UTF-8" ?>\n'
        '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>'
        '<participant profile_name="off" is_default_profile="true"><rtps><builtin>'
        '<discovery_config><discoveryProtocol>NONE</discoveryProtocol></discovery_config>'
        '</builtin></rtps></participant></profiles></dds>\n')
    env = graph_env('LOCALHOST')
    dds.set_profile(env, off)
    pub = start(['python', PROBE, 'pub', '/probe', '--rate', '100'], env)
    try:
        sub = subprocess.run([sys.executable, PROBE, 'sub', '/probe', '--timeout', '3'],
                             env=env, capture_output=True, text=True, timeout=60)
    finally:
        stop(pub)
    assert json.loads(sub.stdout.strip().splitlines()[-1])['delay'] is None


def test_subnet_participant_uses_no_shared_memory():
    """Under SUBNET robolab's DDS set-up keeps Fast DDS to UDP (FASTDDS_BUILTIN_TRANSPORTS,
    robolab_ros/dds.py): a new participant's first send to another's shared-memory port can
    sleep 333 ms in Fast DDS's port health check. A participant with shared memory on maps
    its ports from /dev/shm (fastrtps_port<N>); this one must map none."""
    env = graph_env('SUBNET')
    idle = start(['python', PROBE, 'idle'], env)
    try:
        assert idle.stdout.readline().startswith('ready')
        with open(f'/proc/{idle.pid}/maps') as f:
            ports = sorted({ln.split()[-1] for ln in f if 'fastrtps_port' in ln})
    finally:
        stop(idle)
    assert ports == [], ports


# -- a new subscriber and a running publisher --------------------------------------------------
@pytest.mark.parametrize('discovery_range', RANGES)
def test_new_subscriber_gets_a_running_publishers_messages_at_once(discovery_range):
    """Fast DDS defaults: 0-3 s (the publisher's next periodic announcement). With the
    profile the discovery part, after the subscriber's own set-up, stays well under 0.5 s."""
    env = graph_env(discovery_range)
    pub = start(['python', PROBE, 'pub', '/probe', '--rate', '500'], env)
    try:
        assert pub.stdout.readline().startswith('ready')
        after = []
        for _ in range(5):
            sub = subprocess.run([sys.executable, PROBE, 'sub', '/probe', '--timeout', '10'],
                                 env=env, capture_output=True, text=True, timeout=60)
            result = json.loads(sub.stdout.strip().splitlines()[-1])
            assert sub.returncode == 0 and result['delay'] is not None, sub.stdout
            after.append(result['after_setup'])
    finally:
        stop(pub)
    after.sort()
    assert after[len(after) // 2] <= 0.5, after  # the median: one slow run on a busy machine


# -- bag play -----------------------------------------------------------------------------------
def _js_be_bag(path, topics=('/js', '/be')):
    """A bag of reliable JointState at 500 Hz and best-effort TwistStamped at 100 Hz."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, \
        QosReliability, QosTime

    inf = QosTime(9223372036, 854775807)
    from rclpy.serialization import serialize_message

    catalog = MessageCatalog()
    writer = BagWriter(path).open()
    specs = {'/js': ('sensor_msgs/msg/JointState', QosReliability.RELIABLE, N_JS, 2_000_000),
             '/be': ('geometry_msgs/msg/TwistStamped', QosReliability.BEST_EFFORT, N_BE,
                     10_000_000),
             '/nobody': ('std_msgs/msg/Int32', QosReliability.RELIABLE, 5, 50_000_000)}
    for topic in topics:
        msgtype, rel, count, step = specs[topic]
        qos = Qos(QosHistory.UNKNOWN, 0, rel, QosDurability.VOLATILE, inf, inf,
                  QosLiveliness.AUTOMATIC, inf, False)
        tid = writer.add_topic(topic, msgtype, *catalog.definition(msgtype), [qos])
        for i in range(count):
            writer.write(tid, 10**9 + i * step, serialize_message(_message(msgtype, i)))
    writer.close()
    return path


def _message(msgtype, i):
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Int32

    if msgtype.endswith('JointState'):
        msg = JointState(name=['j'], position=[float(i)])
        msg.header.stamp.sec = i
        return msg
    if msgtype.endswith('TwistStamped'):
        msg = TwistStamped()
        msg.twist.linear.x = float(i)
        return msg
    return Int32(data=i)


def _counts(lines):
    out = {}
    for line in lines:
        if line.startswith('msg '):
            out[line[4:]] = out.get(line[4:], 0) + 1
    return out


@pytest.mark.parametrize('discovery_range', RANGES)
def test_play_delivers_every_message_to_a_running_listener_run_after_run(discovery_range,
                                                                          tmp_path):
    env = graph_env(discovery_range)
    bag = _js_be_bag(tmp_path / 'b')
    listener = Lines(start(['python', PROBE, 'listen', '/js:sensor_msgs/msg/JointState:reliable',
                            '/be:geometry_msgs/msg/TwistStamped:best_effort'], env))
    try:
        assert listener.wait(lambda lines: 'ready' in lines), listener.snapshot()
        expected = {'/js': 0, '/be': 0}
        for run in range(PLAY_RUNS):
            t0 = time.monotonic()
            player = subprocess.run([sys.executable, *BAG[1:], 'play', str(bag),
                                     '--wait-for-subscribers', '30'], env=env,
                                    capture_output=True, text=True, timeout=120)
            took = time.monotonic() - t0
            assert player.returncode == 0, player.stdout + player.stderr
            assert 'no subscriber' not in player.stdout, player.stdout
            # it waited on the matched status, not for the whole 30 s
            assert took < 20, (run, took)
            expected = {'/js': expected['/js'] + N_JS, '/be': expected['/be'] + N_BE}
            listener.wait(lambda lines: _counts(lines) == expected, 10)
            assert _counts(listener.snapshot()) == expected, (run, player.stdout)
    finally:
        listener.stop()


@pytest.mark.parametrize('discovery_range', RANGES)
def test_wait_for_subscribers_names_the_topics_without_one(discovery_range, tmp_path):
    env = graph_env(discovery_range)
    bag = _js_be_bag(tmp_path / 'n', topics=('/js', '/nobody'))
    listener = Lines(start(['python', PROBE, 'listen',
                            '/js:sensor_msgs/msg/JointState:reliable'], env))
    try:
        assert listener.wait(lambda lines: 'ready' in lines), listener.snapshot()
        t0 = time.monotonic()
        player = subprocess.run([sys.executable, *BAG[1:], 'play', str(bag),
                                 '--wait-for-subscribers', '1.5'], env=env,
                                capture_output=True, text=True, timeout=120)
        took = time.monotonic() - t0
        assert player.returncode == 0, player.stdout + player.stderr
        named = [ln for ln in player.stdout.splitlines() if ln.startswith('no subscriber')]
        assert named == ['no subscriber after 1.5 s on /nobody; playing anyway'], \
            player.stdout
        assert took >= 1.5  # it did wait for the topic that has none
        listener.wait(lambda lines: _counts(lines).get('/js') == N_JS, 10)
        assert _counts(listener.snapshot()) == {'/js': N_JS}
    finally:
        listener.stop()


# -- bag record ---------------------------------------------------------------------------------
def _recorded_stamps(bag):
    """[(index, monotonic publish ns)] of the probe's JointStates in ``bag``."""
    reader = open_reader(bag)
    store = MessageCatalog().typestore
    try:
        out = []
        for conn, _, data in reader.messages():
            msg = store.deserialize_cdr(bytes(data), conn.msgtype)
            out.append((int(msg.position[0]),
                        msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec))
        return out
    finally:
        reader.close()


def _record_a_publisher_that_appears(env, tmp_path, extra, publisher_qos='reliable',
                                     wait_line='waiting for publishers on /probe'):
    bag = tmp_path / 'r'
    rec = Lines(start(BAG + ['record', '-o', str(bag), '/probe'] + extra, env))
    try:
        assert rec.wait(lambda lines: any(wait_line in ln for ln in lines)), rec.snapshot()
        before = rec.snapshot()
        pub = start(['python', PROBE, 'pub', '/probe', '--rate', '200', '--count', '400',
                     '--qos', publisher_qos], env)
        try:
            pub.wait(60)  # 400 messages at 200 Hz, then it exits
        except subprocess.TimeoutExpired:
            pass
        p_rc, p_out = stop(pub)
    finally:
        r_rc, r_out = rec.stop()
    assert p_rc == 0 and r_rc == 0, p_out + r_out
    created = int(re.search(r'created_ns=(\d+)', p_out).group(1))
    return before, r_out, created, _recorded_stamps(bag), bag


def _assert_recorded_from_within(stamps, created, seconds=0.5, total=400):
    assert stamps, 'nothing recorded'
    indices = [i for i, _ in stamps]
    first = indices[0]
    assert indices == list(range(first, total)), indices[:10]  # nothing lost after the first
    assert (stamps[0][1] - created) / 1e9 <= seconds, (first, (stamps[0][1] - created) / 1e9)


@pytest.mark.parametrize('discovery_range', RANGES)
def test_record_named_topic_starts_within_half_a_second_of_its_publisher(discovery_range,
                                                                          tmp_path):
    env = graph_env(discovery_range)
    _, out, created, stamps, _ = _record_a_publisher_that_appears(env, tmp_path, [])
    assert 'recording /probe [sensor_msgs/msg/JointState] (reliable, volatile' in out
    _assert_recorded_from_within(stamps, created)


@pytest.mark.parametrize('discovery_range', RANGES)
def test_record_with_type_subscribes_before_the_publisher_exists(discovery_range, tmp_path):
    env = graph_env(discovery_range)
    before, out, created, stamps, bag = _record_a_publisher_that_appears(
        env, tmp_path, ['--type', '/probe=sensor_msgs/msg/JointState'],
        wait_line='subscribed before its publishers appear')
    assert any(ln.startswith('recording /probe [sensor_msgs/msg/JointState] (reliable, '
                             'volatile, depth 1000), subscribed before') for ln in before)
    _assert_recorded_from_within(stamps, created)
    meta = open_reader(bag)
    try:
        (conn,) = meta.connections
        assert conn.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
    finally:
        meta.close()


@pytest.mark.parametrize('discovery_range', RANGES)
def test_record_with_type_resubscribes_when_the_publisher_offers_less(discovery_range,
                                                                       tmp_path):
    """--type asked reliable; the publisher is best effort: subscribed again, recorded."""
    env = graph_env(discovery_range)
    _, out, created, stamps, _ = _record_a_publisher_that_appears(
        env, tmp_path, ['--type', '/probe=sensor_msgs/msg/JointState'],
        publisher_qos='best_effort', wait_line='subscribed before its publishers appear')
    assert 'recording /probe [sensor_msgs/msg/JointState] (best effort, volatile, depth ' \
           '1000): subscribed again' in out, out
    indices = [i for i, _ in stamps]
    assert indices and indices[-1] == 399 and len(indices) > 200, out
