"""Bag benchmarks: the recorder's loss-free JointState rate, the player's timing, the writer.

- ``bag record /js`` (a separate process, the project's executor, raw subscription depth
  1000) against a publisher process sending a 7-joint JointState (pre-serialized, reliable,
  keep-last 10 as INTERFACES.md gives /joint_states, then 1000) for 2 s at rising rates; the
  highest rate whose messages all reach the bag is the loss-free rate. The publisher is a
  Python process too, so on 2 cores the two share the machine.
- ``bag play`` of a bag of JointState at 500 Hz (exact 2 ms stamps), run in this process with
  its publish calls timed (as bench_graph times the plant), into a listener process that logs
  the monotonic receive time of each message: the error of each interval against the recorded
  inter-message time (scaled by the rate), and of each message against the schedule started
  at the first one (median and p99 of the absolute values), at the player and at the
  listener.
- The writer alone (no ROS): one 7-joint JointState write into an MCAP bag, and the stall a
  file split costs.
"""

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import Table, time_us
from robolab_ros.launch.harness import graph_env, reserve_domain_id, stop_process

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / 'test' / 'bag_fixtures'
RATES = (1000, 2000, 5000, 10000, 20000, 40000)
DEPTHS = (10, 1000)  # INTERFACES.md's /joint_states depth, and a deep publisher queue
SECONDS = 2.0
SUMMARY = re.compile(r'^\s+/js: received (\d+), written (\d+)$', re.M)


def _start(args, env):
    return subprocess.Popen([sys.executable, *args], env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=ROOT)


def _stop(proc, timeout=15.0):
    return stop_process(proc, timeout)[1]


def _record_rate(env, tmp, rate, depth):
    bag = Path(tmp) / f'rate_{rate}_{depth}'
    rec = _start(['-m', 'robolab_ros.bag', 'record', '-o', str(bag), '/js'], env)
    deadline = time.monotonic() + 20
    while not bag.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    count = int(rate * SECONDS)
    talker = _start([str(FIXTURES / 'talker.py'), '--depth', str(depth), '--stream',
                     f'/js:jsraw:{count}:{rate}:reliable'], env)
    try:
        talker.wait(SECONDS * 10 + 30)
    except subprocess.TimeoutExpired:
        pass
    t_out = _stop(talker)
    r_out = _stop(rec)
    m = re.search(r'done /js (\d+) ([\d.]+)', t_out)
    elapsed = float(m.group(2)) if m else float('nan')
    s = SUMMARY.search(r_out)
    received, written = (int(s.group(1)), int(s.group(2))) if s else (0, 0)
    return [depth, rate, count, round(count / elapsed) if m else 'n/a', received, written,
            count - written]


def _write_timed_bag(path, hz, seconds):
    from robolab_ros.bag.catalog import MessageCatalog
    from robolab_ros.bag.storage import BagWriter

    catalog = MessageCatalog()
    store = catalog.typestore
    writer = BagWriter(path).open()
    msgtype = 'sensor_msgs/msg/JointState'
    tid = writer.add_topic('/js', msgtype, *catalog.definition(msgtype))
    data = bytes(_joint_state_cdr(store))
    step = int(1e9 / hz)
    t0 = 1_700_000_000 * 10**9
    n = int(hz * seconds)
    for i in range(n):
        writer.write(tid, t0 + i * step, data)
    writer.close()
    return n, step


def _joint_state_cdr(store):
    msg = store.types['sensor_msgs/msg/JointState'](
        header=store.types['std_msgs/msg/Header'](
            stamp=store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='b'),
        name=[f'j{k}' for k in range(7)], position=np.zeros(7), velocity=np.zeros(7),
        effort=np.zeros(7))
    return store.serialize_cdr(msg, 'sensor_msgs/msg/JointState')


def _errors_us(times_ns, step_ns):
    """Median and p99 of |inter-arrival - step| and of |arrival - schedule| in µs."""
    t = np.asarray(times_ns, dtype=float)
    inter = np.abs(np.diff(t) - step_ns) / 1e3
    sched = t - t[0] - np.arange(t.size) * step_ns
    sched = np.abs(sched - np.median(sched)) / 1e3
    return [float(np.median(inter)), float(np.percentile(inter, 99)),
            float(np.median(sched)), float(np.percentile(sched, 99))]


def _play_in_process(bag, rate, env):
    """``play`` in this process with its publish calls timed (as bench_graph times the plant)."""
    import rclpy.publisher

    from robolab_ros.bag.player import PlayOptions, play

    published = []
    original = rclpy.publisher.Publisher.publish

    def timed(self, msg):
        original(self, msg)
        if self.topic_name == '/js':
            published.append(time.monotonic_ns())

    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    rclpy.publisher.Publisher.publish = timed
    try:
        with open(os.devnull, 'w') as quiet:
            play(PlayOptions(bag=str(bag), rate=rate, wait_for_subscribers=20.0), out=quiet)
    finally:
        rclpy.publisher.Publisher.publish = original
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return published


def _play_timing(env, tmp, hz, rate, seconds=3.0):
    bag = Path(tmp) / f'timed_{hz}_{rate}'
    n, step = _write_timed_bag(bag, hz, seconds)
    out = Path(tmp) / f'timed_{hz}_{rate}.json'
    listener = _start([str(FIXTURES / 'listener.py'), '--out', str(out), '--timeout', '60',
                       '--topic', f'/js:sensor_msgs/msg/JointState:reliable:{n}'], env)
    deadline = time.monotonic() + 30
    while not Path(f'{out}.ready').exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    published = _play_in_process(bag, rate, env)
    try:
        listener.wait(20)
    except subprocess.TimeoutExpired:
        pass
    _stop(listener)
    got = [ns for ns, _ in json.loads(out.read_text())['/js']]
    rows = [[f'{hz} Hz x {rate:g}', 'player publish', len(published)]
            + _errors_us(published, step / rate)]
    if len(got) >= 2:
        rows.append([f'{hz} Hz x {rate:g}', 'listener receive', len(got)]
                    + _errors_us(got, step / rate))
    return rows


def _writer_costs(tmp):
    from robolab_ros.bag.catalog import MessageCatalog
    from robolab_ros.bag.storage import MIN_SPLIT_SIZE, BagWriter

    catalog = MessageCatalog()
    data = bytes(_joint_state_cdr(catalog.typestore))
    msgtype = 'sensor_msgs/msg/JointState'
    writer = BagWriter(Path(tmp) / 'writer').open()
    tid = writer.add_topic('/js', msgtype, *catalog.definition(msgtype))
    stamp = iter(range(10**9))
    med, p99 = time_us(lambda: writer.write(tid, next(stamp), data), repeat=20000)
    writer.close()
    split = BagWriter(Path(tmp) / 'split', max_bag_size=MIN_SPLIT_SIZE).open()
    tid = split.add_topic('/js', msgtype, *catalog.definition(msgtype))
    n = 20000
    t0 = time.perf_counter()
    for i in range(n):
        split.write(tid, i, data)
    total = time.perf_counter() - t0
    files = len(split.close())
    per_file_ms = max(0.0, total - n * med / 1e6) / max(1, files - 1) * 1e3
    return [['write one JointState (MCAP)', med, p99, ''],
            ['split into a new file', '', '', f'{per_file_ms:.1f} ms per split '
                                              f'({files} files of {MIN_SPLIT_SIZE} B)']]


def run():
    domain = reserve_domain_id()
    env = graph_env(domain)
    tables = []
    with tempfile.TemporaryDirectory() as tmp:
        for depth in DEPTHS:
            rows = []
            for rate in RATES:
                row = _record_rate(env, tmp, rate, depth)
                rows.append(row)
                if row[6] != 0 or not isinstance(row[3], int) or row[3] < 0.9 * rate:
                    break
            ok = [r[1] for r in rows
                  if r[6] == 0 and isinstance(r[3], int) and r[3] >= 0.9 * r[1]]
            tables.append(Table(
                f'bag record: 7-joint JointState for {SECONDS:g} s from a reliable keep-last '
                f'{depth} publisher -> highest loss-free rate {max(ok) if ok else 0} Hz',
                ['publisher depth', 'target Hz', 'sent', 'achieved Hz', 'received', 'written',
                 'lost'], rows))
        timing = _play_timing(env, tmp, 500, 1.0) + _play_timing(env, tmp, 500, 2.0)
        load = os.getloadavg()[0]
        tables.append(Table('bag play timing error vs the recorded inter-message times, µs '
                            '(player publish calls in this process; listener process receive '
                            f'times; load average {load:.1f} on {os.cpu_count()} cores)',
                            ['bag x rate', 'measured at', 'messages', 'interval median',
                             'interval p99', 'schedule median', 'schedule p99'], timing))
        tables.append(Table('bag writer (no ROS), µs', ['operation', 'median', 'p99', 'note'],
                            _writer_costs(tmp)))
    return tables
