"""Bag tools: record, play and info against real rclpy processes, and their bad-input errors.

Every bag written here is read back by two independent implementations: the ``mcap`` +
``mcap-ros2-support`` packages (for sqlite3 bags, mcap-ros2-support's CDR decoder fed with
the definition stored in the .db3) and ``rosbags``; sqlite3 messages are also deserialized by
rclpy itself. Each graph runs on its own ROS domain (test/support.py); the publisher and
listener are separate processes (test/bag_fixtures/).
"""

import json
import os
import re
import signal
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import Writer
from ruamel.yaml import YAML
from support import reserve_domain_id, start, stop, wait_for

from robolab_ros.launch.harness import graph_env
from robolab_ros.bag import qos as bag_qos
from robolab_ros.bag.catalog import MessageCatalog, import_message_type
from robolab_ros.bag.cli import main, parse_size
from robolab_ros.bag.errors import BagError
from robolab_ros.bag.info import bag_info, format_info
from robolab_ros.bag.recorder import TopicSelector, record_command
from robolab_ros.bag.storage import MIN_SPLIT_SIZE, BagWriter, open_reader

# mcap-ros2-support's vendored lark imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings('ignore:module .sre_:DeprecationWarning')
FIXTURES = Path(__file__).parent / 'bag_fixtures'
TALKER = str(FIXTURES / 'talker.py')
LISTENER = str(FIXTURES / 'listener.py')
BAG = ['python', '-m', 'robolab_ros.bag']
N_JS, N_BE, N_LATE = 200, 50, 20
TYPES = {'/js': 'sensor_msgs/msg/JointState', '/be': 'geometry_msgs/msg/TwistStamped',
         '/latched': 'std_msgs/msg/String', '/late': 'std_msgs/msg/Int32'}
COUNTS = {'/js': N_JS, '/be': N_BE, '/latched': 1, '/late': N_LATE}
QOS = {'/js': 'reliable', '/be': 'best_effort', '/latched': 'latched', '/late': 'reliable'}
SUMMARY_LINE = re.compile(r'^\s+(/\S+): received (\d+), written (\d+)$', re.M)
INF = QosTime(9223372036, 854775807)
JAZZY_QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                  'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']


# -- helpers ----------------------------------------------------------------------------------
def finish(proc, timeout):
    """Wait for a process to end by itself, then collect (returncode, output)."""
    try:
        proc.wait(timeout)
    except Exception:  # noqa: BLE001 - stop() below kills it and the assert reports
        pass
    return stop(proc)


def summary_counts(output):
    return {t: (int(r), int(w)) for t, r, w in SUMMARY_LINE.findall(output)}


def read_metadata(bag):
    return YAML(typ='safe').load((Path(bag) / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']


def rosbags_messages(bag):
    """{topic: [(bag_time_ns, cdr_bytes, decoded)]} read and decoded by rosbags."""
    reader = open_reader(bag)
    store = MessageCatalog().typestore
    out = {}
    try:
        for conn, stamp, data in reader.messages():
            out.setdefault(conn.topic, []).append(
                (stamp, bytes(data), store.deserialize_cdr(bytes(data), conn.msgtype)))
    finally:
        reader.close()
    return out


def mcap_messages(bag):
    """{topic: [decoded]} read and decoded by mcap + mcap-ros2-support, file by file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {}
    for name in read_metadata(bag)['relative_file_paths']:
        with open(Path(bag) / name, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, decoded in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append(decoded)
    return out


def assert_readers_agree(bag):
    """rosbags and mcap + mcap-ros2-support both decode every message of an MCAP bag."""
    via_rosbags, via_mcap = rosbags_messages(bag), mcap_messages(bag)
    counts = {t: len(v) for t, v in via_rosbags.items()}
    assert counts == {t: len(v) for t, v in via_mcap.items()}
    assert sum(counts.values()) == read_metadata(bag)['message_count']
    return via_rosbags, via_mcap


def sqlite_messages(bag):
    """{topic: [(cdr_bytes, decoded by mcap-ros2-support, decoded by rclpy)]} of a .db3 bag."""
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import deserialize_message

    out, per_file = {}, []
    for name in read_metadata(bag)['relative_file_paths']:
        db = sqlite3.connect(Path(bag) / name)
        defs = {t: generate_dynamic(t, d)[t] for t, d in db.execute(
            'SELECT topic_type, encoded_message_definition FROM message_definitions')}
        rows = db.execute('SELECT topics.name, topics.type, messages.data FROM messages JOIN '
                          'topics ON messages.topic_id = topics.id ORDER BY timestamp').fetchall()
        per_file.append(len(rows))
        for topic, msgtype, data in rows:
            by_rclpy = deserialize_message(bytes(data), import_message_type(msgtype))
            out.setdefault(topic, []).append((bytes(data), defs[msgtype](data), by_rclpy))
        db.close()
    return out, per_file


def talker_streams(late_delay=1.5):
    return ['--stream', f'/js:js:{N_JS}:200:reliable',
            '--stream', f'/be:twist:{N_BE}:100:best_effort',
            '--stream', f'/late:int:{N_LATE}:50:reliable:{late_delay}']


def start_listener(env, out, topics):
    args = ['python', LISTENER, '--out', str(out), '--timeout', '40']
    for t in topics:
        args += ['--topic', f'{t}:{TYPES.get(t, TYPES["/js"])}:{QOS.get(t, "reliable")}:'
                            f'{COUNTS.get(t, 0)}']
    proc = start(args, env)
    assert wait_for(lambda: Path(f'{out}.ready').exists() or proc.poll() is not None, 30)
    return proc


# -- the recorded bag every live test uses -----------------------------------------------------
@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Bag A: ``record --all`` (MCAP, split by duration) of a talker whose /late starts later."""
    tmp = tmp_path_factory.mktemp('bag')
    env = graph_env(reserve_domain_id())
    latched = start(['python', TALKER, '--stream', '/latched:string:1:0:latched',
                     '--linger', '30'], env)
    bag = tmp / 'a'
    rec = start(BAG + ['record', '-o', str(bag), '--all', '--max-bag-duration', '0.6'], env)
    assert wait_for(lambda: bag.exists() or rec.poll() is not None, 30)
    talker = start(['python', TALKER] + talker_streams(), env)
    t_rc, t_out = finish(talker, 60)
    r_rc, r_out = stop(rec)  # SIGINT
    stop(latched)
    assert t_rc == 0, t_out
    return {'bag': bag, 'env': env, 'tmp': tmp, 'rc': r_rc, 'out': r_out}


def test_record_all_closes_on_sigint_with_equal_counts_and_late_topic(recorded):
    assert recorded['rc'] == 0, recorded['out']
    counts = summary_counts(recorded['out'])
    for topic, n in COUNTS.items():  # /late appeared 1.5 s after the recording started
        assert counts[topic] == (n, n), recorded['out']
    assert all(r == w for r, w in counts.values())
    assert 'recording /late [std_msgs/msg/Int32] (reliable, volatile' in recorded['out']
    assert 'recording /be [geometry_msgs/msg/TwistStamped] (best effort' in recorded['out']
    assert 'recording /latched [std_msgs/msg/String] (reliable, transient local' in \
        recorded['out']


def test_recorded_bag_decodes_with_mcap_and_rosbags(recorded):
    bag = recorded['bag']
    meta = read_metadata(bag)
    assert len(meta['relative_file_paths']) >= 2  # split by --max-bag-duration
    via_rosbags, via_mcap = assert_readers_agree(bag)
    js_mcap = [list(m.position) for m in via_mcap['/js']]
    js_rosbags = [list(m.position) for _, _, m in via_rosbags['/js']]
    expected = [[i + 0.1 * k for k in range(7)] for i in range(N_JS)]  # talker.py's content
    assert js_mcap == expected and js_rosbags == expected
    assert [m.header.stamp.sec for m in via_mcap['/js']] == list(range(N_JS))
    assert [m.twist.linear.x for m in via_mcap['/be']] == list(range(N_BE))
    assert [m.data for m in via_mcap['/late']] == list(range(N_LATE))
    assert [m.data for m in via_mcap['/latched']] == ['latched 0']
    stamps = [s for v in via_rosbags.values() for s, _, _ in v]
    assert min(stamps) == meta['starting_time']['nanoseconds_since_epoch']
    assert max(stamps) - min(stamps) == meta['duration']['nanoseconds']


def test_metadata_has_the_fields_jazzy_writes(recorded):
    meta = read_metadata(recorded['bag'])
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['ros_distro'] == 'jazzy'
    assert meta['compression_format'] == '' and meta['compression_mode'] == ''
    name = recorded['bag'].name
    assert meta['relative_file_paths'] == [f'{name}_{i}.mcap'
                                           for i in range(len(meta['files']))]
    assert [f['path'] for f in meta['files']] == meta['relative_file_paths']
    assert sum(f['message_count'] for f in meta['files']) == meta['message_count']
    per_file = [sum(1 for _ in _mcap_file_messages(recorded['bag'] / f['path']))
                for f in meta['files']]
    assert per_file == [f['message_count'] for f in meta['files']]
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert sum(t['message_count'] for t in topics.values()) == meta['message_count']
    catalog = MessageCatalog(prefer_installed=True)  # installed .msg files, not the typestore
    for topic, msgtype in TYPES.items():
        md = topics[topic]['topic_metadata']
        assert md['type'] == msgtype and md['serialization_format'] == 'cdr'
        assert md['type_description_hash'] == catalog.definition(msgtype)[1]
        assert topics[topic]['message_count'] == COUNTS[topic]
        profiles = md['offered_qos_profiles']
        assert isinstance(profiles, list) and len(profiles) == 1
        assert list(profiles[0]) == JAZZY_QOS_KEYS
        assert profiles[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
        assert profiles[0]['liveliness'] == 'automatic'
    assert topics['/be']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == \
        'best_effort'
    assert topics['/js']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == \
        'reliable'
    latched = topics['/latched']['topic_metadata']['offered_qos_profiles'][0]
    assert latched['durability'] == 'transient_local'


def _mcap_file_messages(path):
    from mcap.reader import make_reader

    with open(path, 'rb') as f:
        yield from make_reader(f).iter_messages()


def test_info_lists_storage_duration_topics_and_counts(recorded, capsys):
    info = bag_info(recorded['bag'])
    meta = read_metadata(recorded['bag'])
    assert info.storage == 'mcap' and info.message_count == meta['message_count']
    assert info.duration_ns == meta['duration']['nanoseconds']
    assert main(['info', str(recorded['bag'])]) == 0
    text = capsys.readouterr().out
    assert text.strip() == format_info(info)
    assert 'Storage id:        mcap' in text
    assert f'Duration:          {info.duration_ns / 1e9:.9f}s' in text
    for topic, msgtype in TYPES.items():
        assert re.search(rf'Topic: {topic}\s+\| Type: {msgtype}\s+\| Count: {COUNTS[topic]} \|',
                         text), text


def test_play_round_trip_delivers_identical_bytes_to_a_listener_started_first(recorded):
    env, tmp = recorded['env'], recorded['tmp']
    out = tmp / 'roundtrip.json'
    listener = start_listener(env, out, list(TYPES))
    player = start(BAG + ['play', str(recorded['bag']), '--exclude',
                          '^/(rosout|parameter_events)$', '--wait-for-subscribers', '20'], env)
    p_rc, p_out = finish(player, 60)
    l_rc, l_out = finish(listener, 30)
    assert p_rc == 0, p_out
    assert l_rc == 0, l_out
    got = json.loads(out.read_text())
    bag = rosbags_messages(recorded['bag'])
    for topic in TYPES:
        assert [bytes.fromhex(h) for _, h in got[topic]] == [d for _, d, _ in bag[topic]], topic
    assert f'/js: {N_JS}' in p_out and 'playback done' in p_out


def test_play_options_and_sim_time_recording_closed_by_sigterm(recorded):
    """play --topics/--remap/--rate/--start-offset/--clock into ``record --use-sim-time``."""
    env, tmp, bag_a = recorded['env'], recorded['tmp'], recorded['bag']
    bag_b = tmp / 'b'
    rec = start(BAG + ['record', '-o', str(bag_b), '--use-sim-time', '--regex',
                       '^/(js2|clock)$'], env)
    assert wait_for(lambda: bag_b.exists() or rec.poll() is not None, 30)
    a = rosbags_messages(bag_a)
    meta_a = read_metadata(bag_a)
    start_a = meta_a['starting_time']['nanoseconds_since_epoch']
    offset = round((a['/js'][N_JS // 2][0] - start_a) / 1e9, 3)  # skips about half of /js
    player = start(BAG + ['play', str(bag_a), '--topics', '/js', '--remap', '/js:=/js2',
                          '--rate', '4', '--start-offset', str(offset), '--clock', '50',
                          '--wait-for-subscribers', '20'], env)
    p_rc, p_out = finish(player, 60)
    r_rc, r_out = _stop_term(rec)
    assert p_rc == 0, p_out
    assert r_rc == 0, r_out
    first = start_a + int(round(offset * 1e9))
    last = start_a + meta_a['duration']['nanoseconds']
    want = [d for s, d, _ in a['/js'] if s >= first]
    b = rosbags_messages(bag_b)
    assert set(b) == {'/js2', '/clock'}  # only the selected, remapped topic and the clock
    assert [d for _, d, _ in b['/js2']] == want and 0 < len(want) < N_JS
    assert summary_counts(r_out)['/js2'] == (len(want), len(want))
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for _, _, m in b['/clock']]
    assert len(clock) >= 2 and clock == sorted(clock)
    assert first <= clock[0] and clock[-1] <= last
    # sim time: B is stamped with the replayed bag time, which ends at A's last message;
    # a wall-clock stamp would be later, since B was recorded after A ended.
    stamps = [s for v in b.values() for s, _, _ in v]
    assert first <= min(stamps) and max(stamps) <= last
    assert_readers_agree(bag_b)


def test_sigterm_closes_a_sqlite3_bag_split_by_duration(tmp_path):
    env = graph_env(reserve_domain_id())
    bag = tmp_path / 'c'
    rec = start(BAG + ['record', '-o', str(bag), '/js', '--storage', 'sqlite3',
                       '--max-bag-duration', '0.3'], env)
    assert wait_for(lambda: bag.exists() or rec.poll() is not None, 30)
    talker = start(['python', TALKER, '--stream', '/js:js:100:100:reliable'], env)
    t_rc, t_out = finish(talker, 60)
    r_rc, r_out = _stop_term(rec)
    assert t_rc == 0, t_out
    assert r_rc == 0, r_out
    assert summary_counts(r_out) == {'/js': (100, 100)}
    meta = read_metadata(bag)
    assert meta['storage_identifier'] == 'sqlite3' and meta['version'] == 9
    assert len(meta['files']) >= 2
    assert all(p.endswith('.db3') for p in meta['relative_file_paths'])
    msgs, per_file = sqlite_messages(bag)
    assert per_file == [f['message_count'] for f in meta['files']]
    expected = [[i + 0.1 * k for k in range(7)] for i in range(100)]
    assert [list(m.position) for _, m, _ in msgs['/js']] == expected  # mcap-ros2-support
    assert [list(m.position) for _, _, m in msgs['/js']] == expected  # rclpy
    assert [d for _, d, _ in rosbags_messages(bag)['/js']] == [d for d, _, _ in msgs['/js']]


def test_record_of_an_unavailable_type_is_one_error_and_a_closed_bag(tmp_path):
    """A recorder that cannot import geometry_msgs, asked for /js and /be (TwistStamped)."""
    env = graph_env(reserve_domain_id())
    bag = tmp_path / 'u'
    hide = ("import sys; sys.modules['geometry_msgs.msg'] = None; "  # its import now fails
            'from robolab_ros.bag.cli import main; sys.exit(main(sys.argv[1:]))')
    rec = start(['python', '-c', hide, 'record', '-o', str(bag), '/js', '/be'], env)
    assert wait_for(lambda: bag.exists() or rec.poll() is not None, 30)
    talker = start(['python', TALKER, '--wait', '5', '--stream', '/js:js:1000:100:reliable',
                    '--stream', '/be:twist:5:50:best_effort:2.0'], env)  # /be comes later
    assert wait_for(lambda: rec.poll() is not None, 30)  # stops by itself
    r_rc, r_out = stop(rec)
    stop(talker)
    assert r_rc == 1, r_out
    errors = [line for line in r_out.splitlines() if line.startswith('error:')]
    assert len(errors) == 1, r_out
    assert 'geometry_msgs/msg/TwistStamped is not available' in errors[0], r_out
    counts = summary_counts(r_out)
    assert counts['/js'][0] == counts['/js'][1] > 0  # what came before is in the bag
    assert len(assert_readers_agree(bag)[1]['/js']) == counts['/js'][1]


def _stop_term(proc, timeout=10.0):
    """SIGTERM (not SIGINT) to the process group, then collect the output."""
    os.killpg(proc.pid, signal.SIGTERM)
    return finish(proc, timeout)


def test_play_loops_until_sigint(tmp_path):
    bag = _small_bag(tmp_path / 'loop')  # two messages 1 s apart
    env = graph_env(reserve_domain_id())
    player = start(BAG + ['play', str(bag), '--loop', '--rate', '8',
                          '--wait-for-subscribers', '0'], env)
    wait_for(lambda: player.poll() is not None, 2.0)  # a loop lasts 0.125 s
    rc, out = stop(player)  # SIGINT
    assert rc == 0, out
    m = re.search(r'playback stopped: (\d+) messages published in (\d+) complete loops', out)
    assert m and int(m.group(2)) >= 2 and int(m.group(1)) >= 2 * int(m.group(2)), out


# -- bad input ----------------------------------------------------------------------------------
def _one_line_error(capsys, argv, code=1):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == code, err
    assert len(err.splitlines()) == 1, err
    return err


def test_bad_bags_are_one_line_errors(tmp_path, capsys):
    assert 'does not exist' in _one_line_error(capsys, ['info', str(tmp_path / 'none')])
    assert 'does not exist' in _one_line_error(capsys, ['play', str(tmp_path / 'none')])
    (tmp_path / 'garbage').mkdir()
    (tmp_path / 'garbage' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [oops')
    assert 'corrupt metadata.yaml' in _one_line_error(capsys, ['info', str(tmp_path / 'garbage')])
    bag = _small_bag(tmp_path / 'ok')
    assert_readers_agree(bag)
    assert main(['info', str(bag)]) == 0
    capsys.readouterr()
    meta = (bag / 'metadata.yaml').read_text()
    (bag / 'metadata.yaml').write_text(meta.replace('storage_identifier: mcap',
                                                    'storage_identifier: floppy'))
    assert "unknown storage 'floppy'" in _one_line_error(capsys, ['info', str(bag)])
    (bag / 'metadata.yaml').write_text(meta)
    data = (bag / 'ok_0.mcap').read_bytes()
    (bag / 'ok_0.mcap').write_bytes(data[:len(data) // 2])  # truncated storage file
    assert 'is damaged at byte' in _one_line_error(capsys, ['info', str(bag)])
    (bag / 'ok_0.mcap').unlink()
    assert 'missing' in _one_line_error(capsys, ['play', str(bag)])
    (bag / 'metadata.yaml').unlink()
    assert 'no metadata.yaml' in _one_line_error(capsys, ['info', str(bag)])


def test_unavailable_type_is_one_error_and_nothing_is_published(tmp_path, capsys):
    bag = tmp_path / 'custom'
    with Writer(bag, version=9) as w:  # a type this environment does not have
        conn = w.add_connection('/thing', 'robolab_test_msgs/msg/Thing', msgdef='int32 x',
                                rihs01='RIHS01_' + '0' * 64)
        w.write(conn, 1, b'\x00\x01\x00\x00\x05\x00\x00\x00')
    err = _one_line_error(capsys, ['play', str(bag)])
    assert 'robolab_test_msgs/msg/Thing is not available' in err
    assert capsys.readouterr().out == ''
    with pytest.raises(BagError, match='robolab_test_msgs/msg/Thing'):
        import_message_type('robolab_test_msgs/msg/Thing')
    with pytest.raises(BagError, match='no definition found'):
        MessageCatalog().definition('robolab_test_msgs/msg/Thing')


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    assert "invalid choice: 'floppy'" in _one_line_error(
        capsys, ['record', '--all', '--storage', 'floppy', '-o', str(tmp_path / 'x')], code=2)
    assert not (tmp_path / 'x').exists()
    existing = tmp_path / 'existing'
    existing.mkdir()
    (existing / 'keep.txt').write_text('mine')
    assert 'exists already' in _one_line_error(capsys, ['record', '--all', '-o', str(existing)])
    assert [p.name for p in existing.iterdir()] == ['keep.txt']
    assert 'nothing to record' in _one_line_error(capsys, ['record', '-o', str(tmp_path / 'y')])
    assert 'not a regular expression' in _one_line_error(
        capsys, ['record', '--regex', '(', '-o', str(tmp_path / 'y')])
    assert not (tmp_path / 'y').exists()
    bag = _small_bag(tmp_path / 'ok')
    assert 'must be > 0' in _one_line_error(capsys, ['play', str(bag), '--rate', '0'], code=2)
    assert 'FROM:=TO' in _one_line_error(capsys, ['play', str(bag), '--remap', '/a/b'])
    assert '/nope not in bag' in _one_line_error(capsys, ['play', str(bag), '--topics', '/nope'])
    assert 'nothing to play' in _one_line_error(capsys, ['play', str(bag), '--exclude', '.'])
    assert 'past the end' in _one_line_error(capsys, ['play', str(bag), '--start-offset', '1.5'])
    assert "'5x' is not a size" in _one_line_error(
        capsys, ['record', '--all', '-b', '5x', '-o', str(tmp_path / 'z')], code=2)


def _small_bag(path):
    """A two-message MCAP bag written by the bag tools' own writer (no ROS graph)."""
    catalog = MessageCatalog()
    msgdef, digest = catalog.definition('std_msgs/msg/String')
    store = catalog.typestore
    writer = BagWriter(path).open()
    tid = writer.add_topic('/s', 'std_msgs/msg/String', msgdef, digest, [_qos()])
    for i in range(2):
        msg = store.types['std_msgs/msg/String'](data=f'm{i}')
        writer.write(tid, 10**9 * (i + 1), store.serialize_cdr(msg, 'std_msgs/msg/String'))
    writer.close()
    return path


def _qos(reliability=QosReliability.RELIABLE, durability=QosDurability.VOLATILE):
    return Qos(QosHistory.UNKNOWN, 0, reliability, durability, INF, INF,
               QosLiveliness.AUTOMATIC, INF, False)


# -- pure pieces --------------------------------------------------------------------------------
def test_writer_splits_by_size_near_the_limit(tmp_path):
    catalog = MessageCatalog()
    store = catalog.typestore
    writer = BagWriter(tmp_path / 's', max_bag_size=MIN_SPLIT_SIZE).open()
    ids = [writer.add_topic(t, m, *catalog.definition(m), [_qos()]) for t, m in (
        ('/js', 'sensor_msgs/msg/JointState'), ('/log', 'rcl_interfaces/msg/Log'))]
    joint_state = store.types['sensor_msgs/msg/JointState']
    stamp = store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    header = store.types['std_msgs/msg/Header'](stamp=stamp, frame_id='f')
    for i in range(2000):
        msg = joint_state(header=header, name=[f'j{k}' for k in range(7)],
                          position=np.full(7, float(i)), velocity=np.zeros(7),
                          effort=np.zeros(7))
        writer.write(ids[0], i, store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
    files = writer.close()
    sizes = [(tmp_path / 's' / f.path).stat().st_size for f in files]
    assert len(files) >= 4 and sum(f.message_count for f in files) == 2000
    assert all(0.8 * MIN_SPLIT_SIZE < s < 1.2 * MIN_SPLIT_SIZE for s in sizes[:-1]), sizes
    via_mcap = assert_readers_agree(tmp_path / 's')[1]
    assert [m.position[0] for m in via_mcap['/js']] == list(range(2000))
    with pytest.raises(BagError, match='below the minimum'):
        BagWriter(tmp_path / 't', max_bag_size=MIN_SPLIT_SIZE - 1)


def test_writer_splits_by_duration_and_rosbags_reads_every_file(tmp_path):
    catalog = MessageCatalog()
    msgdef, digest = catalog.definition('std_msgs/msg/Int32')
    store = catalog.typestore
    writer = BagWriter(tmp_path / 'd', max_bag_duration_ns=10).open()
    tid = writer.add_topic('/i', 'std_msgs/msg/Int32', msgdef, digest, [_qos()])
    for i in range(25):
        writer.write(tid, 1000 + i, store.serialize_cdr(store.types['std_msgs/msg/Int32'](data=i),
                                                         'std_msgs/msg/Int32'))
    files = writer.close()
    assert [f.message_count for f in files] == [10, 10, 5]
    via_rosbags, via_mcap = assert_readers_agree(tmp_path / 'd')
    assert [m.data for _, _, m in via_rosbags['/i']] == list(range(25))
    assert [m.data for m in via_mcap['/i']] == list(range(25))


def test_qos_request_follows_rosbag2_rules():
    rel, be = QosReliability.RELIABLE, QosReliability.BEST_EFFORT
    tl, vol = QosDurability.TRANSIENT_LOCAL, QosDurability.VOLATILE
    req, warn = bag_qos.adapt_request_to_offers([_qos(rel, tl), _qos(rel, tl)])
    assert (req.reliable, req.transient_local, warn) == (True, True, [])
    req, warn = bag_qos.adapt_request_to_offers([_qos(rel, tl), _qos(be, vol)])
    assert (req.reliable, req.transient_local, len(warn)) == (False, False, 2)
    assert bag_qos.compatible(req, _qos(be, vol)) and bag_qos.compatible(req, _qos(rel, tl))
    strict, _ = bag_qos.adapt_request_to_offers([_qos(rel, tl)])
    assert not bag_qos.compatible(strict, _qos(be, tl))
    assert not bag_qos.compatible(strict, _qos(rel, vol))
    assert bag_qos.adapt_request_to_offers([])[0].reliable is False
    replay, recorded = bag_qos.adapt_offer_to_recorded([_qos(be, tl), _qos(be, tl)])
    assert (replay.reliable, replay.transient_local, recorded) == (False, True, _qos(be, tl))
    replay, recorded = bag_qos.adapt_offer_to_recorded([_qos(be, vol), _qos(rel, vol)])
    assert (replay.reliable, replay.transient_local, recorded) == (True, False, None)
    assert bag_qos.qos_time_ns(bag_qos.qos_time(2**63 - 1)) == 2**63 - 1
    assert bag_qos.qos_time(1_500_000_000) == QosTime(1, 500_000_000)


def test_record_command_round_trips_through_the_parser():
    from robolab_ros.bag.cli import build_parser

    argv = record_command('/tmp/x', topics=['js'], all_topics=True, exclude='^/rosout$',
                          use_sim_time=True, max_bag_duration=30, polling_interval=0.1)
    assert argv[1:4] == ['-m', 'robolab_ros.bag', 'record']
    args = build_parser().parse_args(argv[3:])
    assert (args.output, args.topics, args.all_topics, args.exclude, args.use_sim_time,
            args.max_bag_duration, args.storage, args.polling_interval) == (
        '/tmp/x', ['/js'], True, '^/rosout$', True, 30.0, 'mcap', 100.0)


def test_endpoint_qos_converts_by_value():
    from rclpy.duration import Duration, Infinite
    from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    profile = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         lifespan=Duration(seconds=10, nanoseconds=5), deadline=Infinite,
                         liveliness=LivelinessPolicy.MANUAL_BY_TOPIC)
    q = bag_qos.qos_from_endpoint(profile)
    assert (q.history, q.depth, q.reliability, q.durability, q.liveliness) == (
        QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL,
        QosLiveliness.MANUAL_BY_TOPIC)
    assert q.lifespan == QosTime(10, 5) and q.deadline == INF


def test_topic_selection():
    sel = TopicSelector(all_topics=True, exclude='^/rosout$')
    assert sel.wants('/js') and not sel.wants('/rosout') and not sel.wants('/a/_hidden')
    assert TopicSelector(all_topics=True, include_hidden=True).wants('/a/_hidden')
    sel = TopicSelector(topics=['js'], regex='^/odom', exclude='fast')
    assert sel.explicit == ('/js',) and sel.wants('/js') and sel.wants('/odom/x')
    assert not sel.wants('/odom/fast') and not sel.wants('/other')
    with pytest.raises(BagError, match='nothing to record'):
        TopicSelector()


def test_installed_definitions_match_the_typestore_and_sizes_parse():
    installed, store = MessageCatalog(prefer_installed=True), MessageCatalog()
    for msgtype in ['sensor_msgs/msg/JointState', 'nav_msgs/msg/Odometry',
                    'trajectory_msgs/msg/MultiDOFJointTrajectory', 'rosgraph_msgs/msg/Clock']:
        assert installed.definition(msgtype) == store.definition(msgtype)
    with pytest.raises(BagError, match='different versions'):
        store.definition('std_msgs/msg/String', 'RIHS01_' + 'f' * 64)
    assert parse_size('5M') == 5 * 1024**2 and parse_size('64KiB') == 65536
    assert parse_size('1000') == 1000


def test_type_specs_parse_and_round_trip_through_record_command(tmp_path, capsys):
    from robolab_ros.bag.cli import build_parser
    from robolab_ros.bag.recorder import TypedTopic, parse_type_spec, typed_topics

    assert parse_type_spec('js=sensor_msgs/JointState') == TypedTopic(
        '/js', 'sensor_msgs/msg/JointState', reliable=True, transient_local=False)
    assert parse_type_spec('/plan=nav_msgs/msg/Path@transient_local') == TypedTopic(
        '/plan', 'nav_msgs/msg/Path', reliable=True, transient_local=True)
    clock = parse_type_spec('/clock=rosgraph_msgs/msg/Clock@best_effort,volatile')
    assert (clock.reliable, clock.transient_local) == (False, False)
    assert parse_type_spec(clock.spec()) == clock
    for bad, match in (('/js', 'TOPIC=pkg/msg/Type'), ('/js=JointState', 'pkg/msg/Name'),
                       ('/js=sensor_msgs/msg/JointState@fast', "unknown QoS 'fast'")):
        with pytest.raises(BagError, match=match):
            parse_type_spec(bad)
    table = {'/clock': ('rosgraph_msgs/msg/Clock', 'best_effort'),
             '/joint_states': 'sensor_msgs/msg/JointState'}
    argv = record_command('/tmp/x', all_topics=True, types=table)
    args = build_parser().parse_args(argv[3:])
    assert typed_topics(args.types) == typed_topics(table) == (
        TypedTopic('/clock', 'rosgraph_msgs/msg/Clock', reliable=False),
        TypedTopic('/joint_states', 'sensor_msgs/msg/JointState'))
    with pytest.raises(BagError, match='twice'):
        typed_topics(['/a=std_msgs/msg/Int32', 'a=std_msgs/msg/Int32'])
    assert "unknown QoS 'fast'" in _one_line_error(
        capsys, ['record', '--type', '/a=std_msgs/msg/Int32@fast', '-o', str(tmp_path / 't')])
    assert not (tmp_path / 't').exists()
