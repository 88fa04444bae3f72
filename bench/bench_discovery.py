"""DDS discovery: from a new subscriber's node creation to its first message.

A publisher process sends a 7-joint JointState at 500 Hz (as the plant sends
``/joint_states``); then, 20 times, a new subscriber process creates its node, subscribes and
takes the time to its first message (``test/discovery_probe.py``). Separate processes, each
configuration on its own ROS domain, under both ``ROS_AUTOMATIC_DISCOVERY_RANGE`` values and
four participant set-ups, measured interleaved (one graph per set-up, all running, the new
subscribers alternating between them: ``measure_interleaved``):

- Fast DDS defaults (no profile file);
- faster initial announcements only (10 x 50 ms), the tweak tried first (DESIGN.md);
- the project's profile alone, shared memory on (how robolab ran until 2026-12-18);
- the project's set-up: ``config/fastdds_discovery.xml`` and ``FASTDDS_BUILTIN_TRANSPORTS``
  (:data:`robolab_ros.dds.TRANSPORTS`), what the launcher, ``robolab run`` and the bag tools
  give their processes (:mod:`robolab_ros.dds`): UDP only, with 2 MiB socket buffers. Under
  SUBNET that removes the shared-memory port check (a 333 ms sleep) and the dropped bursts of
  endpoint data (repaired after 1 s), see dds.py; under LOCALHOST rmw_fastrtps sets the
  transports itself and the two rows measure the same set-up.

``measure_zombies`` tests whether the zombie files SIGKILLed processes leave in /dev/shm slow
that: rounds that leave a killed graph's files in place alternate with rounds that remove them
(:func:`robolab_ros.dds.clean_shared_memory`) before the next graph on the same domain. They
do not (README "DDS set-up"; dds.py has the cause of the LOCALHOST tail, a live listener).

"crowd" is the number of other participants (idle nodes) on the domain, started before the
publisher: a graph has 5-8 processes, so the publisher and the new subscriber do not get the
first participant slots. "set-up" is the subscriber's own work from node creation until its
subscription exists (rclpy creates parameter services, rosout and the time source; the type
support loads): CPU-bound Python, slower on a loaded machine; "after set-up" is discovery and
delivery.
"""

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import Table
from robolab_ros import dds
from robolab_ros.launch.harness import graph_env, reserve_domain_id, stop_process

ROOT = Path(__file__).resolve().parent.parent
PROBE = ROOT / 'test' / 'discovery_probe.py'
RANGES = ('SUBNET', 'LOCALHOST')
TRIALS = 20
CROWDS = (0, 6)
SUB_TIMEOUT_S = 10.0
PROJECT = (dds.profile_path(), dds.TRANSPORTS)  # what robolab_ros.dds.apply_profile gives

ANNOUNCEMENTS_ONLY = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="announcements_only" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def _env(domain, discovery_range, setup):
    """``setup``: a profiles file (or None: Fast DDS defaults), or (file, transports): the
    file and a ``FASTDDS_BUILTIN_TRANSPORTS`` value."""
    profile, transports = setup if isinstance(setup, tuple) else (setup, None)
    env = graph_env(domain, discovery_range)
    for name in (*dds.PROFILE_ENV_VARS, dds.TRANSPORTS_ENV):
        env.pop(name, None)
    if profile:
        dds.set_profile(env, profile)
    if transports:
        env[dds.TRANSPORTS_ENV] = transports
    return env


def _start(args, env):
    return subprocess.Popen([sys.executable, str(PROBE), *args], env=env,
                            start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _stop(proc):
    stop_process(proc)
    if proc.stdout:
        proc.stdout.close()


def _wait_ready(proc, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line or line.startswith('ready'):
            return bool(line)
    return False


def _graph(discovery_range, profile, crowd, rate):
    """A domain of its own with ``crowd`` idle participants, then the publisher: (env, procs)."""
    env = _env(reserve_domain_id(), discovery_range, profile)
    procs = []
    for _ in range(crowd):
        procs.append(_start(['idle'], env))
        _wait_ready(procs[-1])
    procs.append(_start(['pub', '/probe', '--rate', str(rate)], env))
    _wait_ready(procs[-1])
    return env, procs


def _trial(env):
    sub = subprocess.run([sys.executable, str(PROBE), 'sub', '/probe', '--timeout',
                          str(SUB_TIMEOUT_S)], env=env, capture_output=True, text=True,
                         timeout=SUB_TIMEOUT_S + 60)
    lines = [ln for ln in sub.stdout.splitlines() if ln.startswith('{')]
    return (json.loads(lines[-1]) if lines else
            {'delay': None, 'setup': None, 'after_setup': None})


def measure_interleaved(discovery_range, profiles, trials=TRIALS, crowd=0, rate=500.0,
                        gap=0.2):
    """A/B on a shared machine: one graph per profile (each on its own domain, all running
    at once), and the new subscribers alternate between them trial by trial, so a change of
    load during the run falls on every profile alike. Returns one list of ``trials``
    timings (dicts of seconds, see ``discovery_probe.py``) per profile, in order.
    """
    graphs = []
    try:
        for profile in profiles:
            graphs.append(_graph(discovery_range, profile, crowd, rate))
        time.sleep(1.0)
        results = [[] for _ in profiles]
        for _ in range(trials):
            for (env, _procs), out in zip(graphs, results):
                out.append(_trial(env))
                time.sleep(gap)
        return results
    finally:
        for _env_, procs in graphs:
            for p in reversed(procs):
                _stop(p)


def measure(discovery_range, profile, trials=TRIALS, crowd=0, rate=500.0, gap=0.2):
    """``trials`` new subscribers' timings (dicts of seconds, see ``discovery_probe.py``).

    Parameters
    ----------
    discovery_range : {'SUBNET', 'LOCALHOST'}
    profile : str or Path or None or tuple
        Fast DDS XML profiles file every process uses (None = Fast DDS defaults), or
        (file, ``FASTDDS_BUILTIN_TRANSPORTS`` value); :data:`PROJECT` is robolab's set-up.
    crowd : int
        Idle participants started on the domain before the publisher.
    """
    return measure_interleaved(discovery_range, [profile], trials, crowd, rate, gap)[0]


def measure_zombies(discovery_range='LOCALHOST', crowd=6, rounds=4, trials=TRIALS,
                    rate=500.0, gap=0.2, setup=PROJECT):
    """Do zombie shared-memory files slow discovery? Issue 12's hypothesis, tested where
    zombies would matter most: each round SIGKILLs a whole graph (``crowd`` idle participants
    and the publisher) on one domain, which leaves its segments and ports in /dev/shm as
    zombies (lock files nobody holds) under the very port numbers the next graph on that
    domain takes; then a new graph on the same domain and ``trials`` new subscribers.
    Rounds alternate: the zombies left in place, or removed first by
    :func:`robolab_ros.dds.clean_shared_memory`.

    Returns ``{'zombies': [...], 'clean': [...]}``: the timings of every trial of each kind
    (dicts of seconds, see ``discovery_probe.py``), and ``'removed'``: how many files each
    clean removed.
    """
    env = _env(reserve_domain_id(), discovery_range, setup)

    def graph():
        procs = []
        for args in [['idle']] * crowd + [['pub', '/probe', '--rate', str(rate)]]:
            procs.append(_start(args, env))
            _wait_ready(procs[-1])
        return procs

    out = {'zombies': [], 'clean': [], 'removed': []}
    for r in range(rounds):
        victims = graph()
        time.sleep(1.0)
        for p in victims:
            os.killpg(p.pid, signal.SIGKILL)
        for p in victims:
            p.wait()
            p.stdout.close()
        clean = r % 2 == 1
        if clean:
            time.sleep(dds.MIN_ZOMBIE_AGE_S)
            out['removed'].append(len(dds.clean_shared_memory()))
        procs = graph()
        try:
            time.sleep(1.0)
            for _ in range(trials):
                out['clean' if clean else 'zombies'].append(_trial(env))
                time.sleep(gap)
        finally:
            for p in reversed(procs):
                _stop(p)
    return out


def percentiles_ms(values, qs=(50, 95, 100)):
    """Percentiles (ms) of the values that are not None; nan when there are none."""
    got = np.array([v for v in values if v is not None], dtype=float) * 1e3
    if not len(got):
        return [float('nan')] * len(qs)
    return [float(np.percentile(got, q)) for q in qs]


def run():
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        announcements = Path(tmp) / 'announcements_only.xml'
        announcements.write_text(ANNOUNCEMENTS_ONLY)
        profiles = (('Fast DDS defaults', None),
                    ('initial announcements 10 x 50 ms', announcements),
                    ('profile alone (shared memory on)', dds.profile_path()),
                    (f'config/{dds.PROFILE_NAME} + UDPv4 transports', PROJECT))
        table = Table(f'DDS discovery: new subscriber node -> first message from a running '
                      f'500 Hz publisher ({TRIALS} trials each, interleaved, separate '
                      f'processes, load average {load:.1f} at the start)',
                      ['discovery range', 'profile', 'crowd', 'p50 ms', 'p95 ms', 'max ms',
                       'set-up p50 ms', 'after set-up p95 ms', 'no message in 10 s'])
        for discovery_range in RANGES:
            for crowd in CROWDS:
                rows = measure_interleaved(discovery_range, [path for _, path in profiles],
                                           crowd=crowd)
                for (label, _path), res in zip(profiles, rows):
                    p50, p95, worst = percentiles_ms([r['delay'] for r in res])
                    setup = percentiles_ms([r['setup'] for r in res], (50,))[0]
                    after = percentiles_ms([r['after_setup'] for r in res], (95,))[0]
                    missed = sum(r['delay'] is None for r in res)
                    table.rows.append([discovery_range, label, crowd, p50, p95, worst, setup,
                                       after, missed])
    return [table]


if __name__ == '__main__':
    for t in run():
        print(t.render())
