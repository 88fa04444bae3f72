"""Bags under faults: a recorder killed with SIGKILL, a full disk, cut and damaged files.

What a bag holds after a fault is read back by two readers the bag tools do not contain:
the ``mcap`` package (MCAP files, with its CRC checks) or Python's ``sqlite3`` (.db3 files),
and ``rosbags``. The writer under test is the real one, in a process of its own that is
really killed; the full disk is a real tmpfs. Figures (loss windows) are printed: run with
``-s`` to see them.
"""

import contextlib
import io
import os
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support import reserve_domain_id, start, stop, wait_for

from robolab_ros.bag.catalog import MessageCatalog
from robolab_ros.bag.cli import main
from robolab_ros.bag.info import bag_info
from robolab_ros.bag.storage import BagWriter, open_reader, read_metadata
from robolab_ros.launch.harness import graph_env

pytestmark = [pytest.mark.graph,  # starts real processes (bag tools, talkers)
              pytest.mark.filterwarnings('ignore:module .sre_:DeprecationWarning')]
FIXTURES = Path(__file__).parent / 'bag_fixtures'
TALKER = str(FIXTURES / 'talker.py')
BAG = ['python', '-m', 'robolab_ros.bag']
SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}

# A writer process: Int32 i = 0, 1, … at ~1 kHz, bag time = its monotonic clock; after each
# write it prints "i stamp", so the parent knows what had been written when it kills it.
WRITER = r'''
import sys, time
from robolab_ros.bag.catalog import MessageCatalog
from robolab_ros.bag.storage import BagWriter
out, storage, period, split_ns = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
catalog = MessageCatalog()
store = catalog.typestore
writer = BagWriter(out, storage, flush_period_s=period, max_bag_duration_ns=split_ns).open()
tid = writer.add_topic('/n', 'std_msgs/msg/Int32', *catalog.definition('std_msgs/msg/Int32'))
Int32 = store.types['std_msgs/msg/Int32']
i = 0
while True:
    data = store.serialize_cdr(Int32(data=i), 'std_msgs/msg/Int32')  # (the first builds code)
    stamp = time.monotonic_ns()
    writer.write(tid, stamp, data)
    print(i, stamp, flush=True)
    i += 1
    time.sleep(0.001)
'''


# -- independent readers ----------------------------------------------------------------------
def ints_by_mcap(bag):
    """[Int32.data] of every message of an MCAP bag, by the mcap package (CRCs checked)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = []
    for name in read_metadata(bag)['relative_file_paths']:
        with open(Path(bag) / name, 'rb') as f:
            reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
            out += [m.data for _, _, _, m in reader.iter_decoded_messages(log_time_order=True)]
    return out


def ints_by_sqlite(bag):
    """[Int32.data] of a .db3 bag: CDR little endian, the int32 after the 4-byte header."""
    out = []
    for name in read_metadata(bag)['relative_file_paths']:
        db = sqlite3.connect(Path(bag) / name)
        out += [int.from_bytes(bytes(d)[4:8], 'little', signed=True) for (d,) in
                db.execute('SELECT data FROM messages ORDER BY timestamp')]
        db.close()
    return out


def messages_by_rosbags(bag):
    """[(stamp, cdr bytes)] of a bag, read by rosbags."""
    reader = open_reader(bag)
    try:
        return [(stamp, bytes(data)) for _, stamp, data in reader.messages()]
    finally:
        reader.close()


def independent_ints(bag, storage):
    return ints_by_mcap(bag) if storage == 'mcap' else ints_by_sqlite(bag)


def one_line_error(capsys, argv, code=1):
    """Run the bag CLI in-process: exit code ``code`` and one line on stderr (returned)."""
    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == code, err
    assert len(err.splitlines()) == 1, err
    return err


def ok(capsys, argv):
    with contextlib.redirect_stdout(io.StringIO()) as out:
        rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 0, err
    return out.getvalue()


def int_bag(path, storage, n=400, flush_every=50):
    """A closed bag of Int32 0..n-1 (1 ms apart), flushed every ``flush_every`` messages."""
    catalog = MessageCatalog()
    store = catalog.typestore
    writer = BagWriter(path, storage, flush_period_s=3600).open()
    tid = writer.add_topic('/n', 'std_msgs/msg/Int32', *catalog.definition('std_msgs/msg/Int32'))
    for i in range(n):
        msg = store.types['std_msgs/msg/Int32'](data=i)
        writer.write(tid, 10**9 + i * 10**6, store.serialize_cdr(msg, 'std_msgs/msg/Int32'))
        if i % flush_every == flush_every - 1:
            writer.flush()
    writer.close()
    return path, path / f'{path.name}_0{SUFFIX[storage]}'


def record_while_talking(rec, bag, env, stream, until):
    """Once recorder ``rec`` made ``bag``, a talker of ``stream``; ``until()``, then stop
    both: the recorder's (exit code, output)."""
    talker = None
    try:
        assert wait_for(lambda: bag.exists() or rec.poll() is not None, 30)
        talker = start(['python', TALKER, '--stream', stream], env)
        until()
        return stop(rec)
    finally:
        stop(rec)
        if talker is not None:
            stop(talker)


# -- SIGKILL ------------------------------------------------------------------------------------
@pytest.mark.parametrize('storage,split_s', [('mcap', 0), ('sqlite3', 0), ('mcap', 0.3)])
def test_writer_killed_with_sigkill_is_readable_after_reindex_up_to_its_last_flush(
        tmp_path, capsys, storage, split_s):
    period = 0.5
    bag = tmp_path / 'killed'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag), storage, str(period),
                             str(int(split_s * 1e9))],
                            stdout=subprocess.PIPE, text=True, start_new_session=True)
    written = {}
    try:
        for line in proc.stdout:  # until 1.6 s of writing (several flushes)
            i, stamp = map(int, line.split())
            written[i] = stamp
            if stamp - written[0] > 1.6e9:
                break
        os.killpg(proc.pid, signal.SIGKILL)
        for line in proc.stdout:  # what it printed before the kill landed
            i, stamp = map(int, line.split())
            written[i] = stamp
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    if split_s:  # the finished files are listed, the open one is named as not listed
        before = ok(capsys, ['info', str(bag)])
        assert 'Not listed:        killed_' in before and 'reindex' in before, before
        assert bag_info(bag).message_count < len(written)
    else:
        assert 'reindex' in one_line_error(capsys, ['info', str(bag)])  # no metadata.yaml yet
    out = ok(capsys, ['reindex', str(bag)])
    assert 'unfinished' in out, out
    readable = independent_ints(bag, storage)
    n = len(readable)
    assert readable == list(range(n))  # a prefix of what was written: no gap, no garbage
    last = max(written)
    assert 0 < n <= last + 2  # (the message after the last printed one may have been written)
    via_rosbags = messages_by_rosbags(bag)
    assert [int.from_bytes(d[4:8], 'little') for _, d in via_rosbags] == readable
    assert [s for s, _ in via_rosbags] == [written[i] for i in range(n)]
    info = bag_info(bag)
    assert info.message_count == n and info.topics[0].message_count == n
    assert not info.unlisted and len(info.files) >= (4 if split_s else 1)
    window = (written[last] - written[n - 1]) / 1e9
    print(f'\n{storage}{" split" if split_s else ""}: SIGKILL after {last + 1} writes; {n} '
          f'readable after reindex; lost {last + 1 - n} = the last {window:.3f} s (flush '
          f'period {period} s)')
    assert window < period + 0.5, (n, last)  # one flush period (+ scheduling, loaded host)


def test_recorder_killed_with_sigkill_mid_run_is_readable_after_reindex(tmp_path, capsys):
    """``bag record`` (the process ``launch --record`` starts) killed while /js streams."""
    env = graph_env(reserve_domain_id())
    bag = tmp_path / 'rec'
    live = bag / 'rec_0' / 'rec_0.mcap'

    def kill():
        assert wait_for(lambda: live.exists() and live.stat().st_size > 4000, 30)
        time.sleep(1.0)
        kill.t_ns = time.time_ns()  # bag time is the recorder's system clock at receipt
        os.killpg(rec.pid, signal.SIGKILL)

    rec = start(BAG + ['record', '-o', str(bag), '/js'], env)
    rc, out = record_while_talking(rec, bag, env, '/js:js:1500:200:reliable', kill)
    t_kill = kill.t_ns
    assert rc == -signal.SIGKILL, out
    assert 'reindex' in one_line_error(capsys, ['info', str(bag)])
    assert 'unfinished' in ok(capsys, ['reindex', str(bag)])
    decoded = joint_states(bag, 'mcap')
    first = [round(d.position[0]) for d in decoded]
    assert first == list(range(first[0], first[0] + len(first)))  # contiguous, as published
    stamps = [s for s, _ in messages_by_rosbags(bag)]
    assert len(stamps) == len(decoded) == bag_info(bag).message_count
    window = (t_kill - stamps[-1]) / 1e9
    print(f'\nbag record SIGKILLed: {len(decoded)} /js messages readable after reindex; the '
          f'last {window:.3f} s before the kill lost (~{window * 200:.0f} messages at 200 Hz)')
    assert 0 <= window < 2.0
    player = start(BAG + ['play', str(bag), '--rate', '20', '--wait-for-subscribers', '0'], env)
    with contextlib.suppress(subprocess.TimeoutExpired):
        player.wait(60)  # ends by itself at the end of the bag
    p_rc, p_out = stop(player)
    assert p_rc == 0, p_out
    assert f'playback done: {len(decoded)} messages published' in p_out


# -- a full disk ----------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs (root only; the test is skipped with the reason otherwise)."""
    disk = tmp_path / 'disk'
    disk.mkdir()
    r = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(disk)],
                       capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f'cannot mount a tmpfs: {(r.stderr or r.stdout).strip()}')
    try:
        yield disk
    finally:
        if subprocess.run(['umount', str(disk)], capture_output=True).returncode:
            subprocess.run(['umount', '-l', str(disk)], capture_output=True)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_full_disk_stops_the_recorder_with_one_error_and_keeps_what_was_written(
        small_disk, capsys, storage):
    env = graph_env(reserve_domain_id())
    bag = small_disk / 'full'
    rec = start(BAG + ['record', '-o', str(bag), '/js', '--storage', storage], env)
    rc, out = record_while_talking(rec, bag, env, '/js:js:4000:500:reliable',
                                   lambda: wait_for(lambda: rec.poll() is not None, 40))
    assert rc == 1, out
    errors = [line for line in out.splitlines() if line.startswith('error:')]
    assert len(errors) == 1, out
    full = 'No space left on device' if storage == 'mcap' else 'database or disk is full'
    assert full in errors[0], out
    assert str(bag / 'full_0' / f'full_0{SUFFIX[storage]}') in errors[0], out
    assert 'Traceback' not in out, out
    written = int(out.split('/js: received ')[1].split('written ')[1].split()[0])
    assert 'reindex' in one_line_error(capsys, ['info', str(bag)])
    # reindex on the still full disk: the writer's reserve left room for the index
    assert 'unfinished' in ok(capsys, ['reindex', str(bag)])
    got = [round(m.position[0]) for m in joint_states(bag, storage)]
    assert got and got == list(range(got[0], got[0] + len(got)))  # as published, no gap
    assert len(got) == bag_info(bag).message_count <= written
    print(f'\nfull disk (256 KiB tmpfs, {storage}): {written} messages written, {len(got)} '
          f'readable after reindex on the full disk ({written - len(got)} unflushed lost)')


def joint_states(bag, storage):
    """The JointStates of a one-file bag: the mcap package's decoder, or the .db3's rows
    deserialized by rclpy."""
    file = bag / f'{bag.name}_0{SUFFIX[storage]}'
    if storage == 'mcap':
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory

        with open(file, 'rb') as f:
            return [d for _, _, _, d in make_reader(
                f, validate_crcs=True,
                decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    db = sqlite3.connect(file)
    try:
        return [deserialize_message(bytes(d), JointState) for (d,) in
                db.execute('SELECT data FROM messages ORDER BY timestamp')]
    finally:
        db.close()


# -- cut and damaged files ------------------------------------------------------------------------
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_file_cut_in_half_is_one_error_from_info_and_play(tmp_path, capsys, storage):
    bag, file = int_bag(tmp_path / 'cut', storage)
    data = file.read_bytes()
    file.write_bytes(data[:len(data) // 2])
    for verb in ('info', 'play'):
        err = one_line_error(capsys, [verb, str(bag)])
        assert 'damaged' in err or 'malformed' in err, err
    if storage == 'sqlite3':  # SQLite cannot rebuild half a b-tree: one error, nothing changed
        assert 'cannot be read by SQLite' in one_line_error(capsys, ['reindex', str(bag)])
        assert file.read_bytes() == data[:len(data) // 2]
        return
    assert 'unfinished' in ok(capsys, ['reindex', str(bag)])  # a cut file is a crashed one
    readable = ints_by_mcap(bag)
    assert readable == list(range(len(readable)))
    assert 150 <= len(readable) < 250  # half of 400, to a flushed chunk (50 messages)
    assert bag_info(bag).message_count == len(readable)


def test_overwritten_bytes_are_one_error_or_harmless(tmp_path, capsys):
    """16 random bytes at 40 random places of an MCAP file: info and play either say so in
    one line (exit 1) or, where no reader looks (the metadata record's copy of the YAML),
    read exactly the original messages."""
    bag, file = int_bag(tmp_path / 'good', 'mcap')
    original = messages_by_rosbags(bag)
    data = file.read_bytes()
    rng = random.Random(19)
    detected = 0
    for k in range(40):
        damaged = tmp_path / f'd{k}'
        shutil.copytree(bag, damaged)
        pos = rng.randrange(len(data) - 16)
        bad = bytearray(data)
        bad[pos:pos + 16] = rng.randbytes(16)
        (damaged / file.name).write_bytes(bad)
        with contextlib.redirect_stdout(io.StringIO()):
            rc = main(['info', str(damaged)])
        err = capsys.readouterr().err.strip()
        if rc == 0:
            assert messages_by_rosbags(damaged) == original, pos
            continue
        assert rc == 1 and len(err.splitlines()) == 1 and f'bag {damaged}' in err, (pos, err)
        assert one_line_error(capsys, ['play', str(damaged)]) == err.replace('bag info',
                                                                              'bag play')
        detected += 1
    print(f'\noverwritten bytes: {detected} of 40 reported, the rest harmless')
    assert detected >= 30


def test_sqlite_header_overwritten_is_one_error(tmp_path, capsys):
    bag, file = int_bag(tmp_path / 'db', 'sqlite3')
    data = bytearray(file.read_bytes())
    data[:16] = random.Random(3).randbytes(16)
    file.write_bytes(data)
    for verb in ('info', 'play', 'reindex'):
        assert 'not a database' in one_line_error(capsys, [verb, str(bag)])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_missing_or_garbled_metadata_is_one_error_and_reindex_rebuilds_it(
        tmp_path, capsys, storage):
    bag, file = int_bag(tmp_path / 'meta', storage)
    before = bag_info(bag)
    data = file.read_bytes()
    meta = bag / 'metadata.yaml'
    original = meta.read_text()
    meta.write_text(original[:len(original) // 3] + '\n  - [unclosed')
    for verb in ('info', 'play'):
        assert 'corrupt metadata.yaml' in one_line_error(capsys, [verb, str(bag)])
    meta.unlink()
    for verb in ('info', 'play'):
        assert 'no metadata.yaml' in one_line_error(capsys, [verb, str(bag)])
    assert 'complete' in ok(capsys, ['reindex', str(bag)])
    assert file.read_bytes() == data  # a finished file is not touched
    after = bag_info(bag)
    assert (after.message_count, after.start_ns, after.duration_ns, after.files) == \
        (before.message_count, before.start_ns, before.duration_ns, before.files)
    assert [(t.name, t.msgtype, t.message_count) for t in after.topics] == \
        [(t.name, t.msgtype, t.message_count) for t in before.topics] == \
        [('/n', 'std_msgs/msg/Int32', 400)]
    old, new = (read_metadata_text(original), read_metadata(bag))
    assert new['topics_with_message_count'][0]['topic_metadata']['type_description_hash'] == \
        old['topics_with_message_count'][0]['topic_metadata']['type_description_hash']
    assert independent_ints(bag, storage) == list(range(400))


def read_metadata_text(text):
    from ruamel.yaml import YAML

    return YAML(typ='safe').load(text)['rosbag2_bagfile_information']


def test_a_damaged_bag_never_prints_a_traceback(tmp_path):
    bag, file = int_bag(tmp_path / 'tb', 'mcap')
    file.write_bytes(file.read_bytes()[:-100])
    for verb in ('info', 'play'):
        r = subprocess.run([sys.executable, '-m', 'robolab_ros.bag', verb, str(bag)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 1, r.stderr
        assert r.stdout == '' and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert 'Traceback' not in r.stderr
