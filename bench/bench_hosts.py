"""Several hosts, side by side in one run (issue 18): the manipulator graph on one simulated
host against the same graph split over two (the plant in network namespace A, planner,
generator and controllers in B, joined by a veth pair), and the split with the veth
rate-limited by a token bucket (``tc qdisc ... tbf rate 1mbit burst 32kbit latency 50ms`` on
both ends, so both directions; and at 4 Mbit/s, just above what the idle loop sends).

Each configuration runs on its own domain and its own pair of namespaces (SUBNET discovery,
multicast over the veth), idle in joint mode (the joint controller answers every state at
500 Hz, as in bench_realtime's "joint mode idle, real time" row). After a warm-up, over a
fixed wall window, a probe in A (test/host_probe.py diag) collects every node's
``/diagnostics``:

- the loop, as the plant measures it: the fraction of joint states that got a fresh command
  before the next one, and the answer latency (a state's publication -> the DDS source time
  of the command that answers it; the median of the per-second p50, the largest per-second
  p99); the seconds the plant held (no valid command for ``command_timeout``);
- per topic, the rate sent (the publisher's own diagnostics) against the rate received on
  the other host (the subscriber's own diagnostics: no extra reader crosses the link);
  ``/diagnostics`` of the nodes in B as received in A;
- the wire: bytes per second each way on the veth and the packets the tbf queue dropped.

Needs root (network namespaces); without them the table says why and holds no rows.
"""

import datetime
import os
import sys
import time

import numpy as np

from bench.common import Table
from robolab_ros.launch.harness import Launched, reserve_domain_id

WARMUP_S = 8.0
WINDOW_S = 20.0
TBF = ('32kbit', '50ms')                   # burst, latency of tc tbf
B_NODES = ('joint_controller', 'trajectory_generator', 'manipulator_planner',
           'endpoint_controller')

CONFIGS = (      # name, split over the veth, tbf rate (None: no limit)
    ('one host (every node in A)', False, None),
    ('two hosts over the veth', True, None),
    ('two hosts, veth limited by tbf 4 Mbit/s', True, '4mbit'),
    ('two hosts, veth limited by tbf 1 Mbit/s', True, '1mbit'),
)


def _test_helpers():
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, os.path.join(here, '..', 'test'))
    import test_graph_hosts
    return test_graph_hosts


def _values(diag, name):
    return [d['values'] for d in diag if d['name'] == name]


def _num(values, key):
    return [float(v[key]) for v in values if key in v]


def _med(xs):
    return float(np.median(xs)) if xs else float('nan')


def measure(name, split, limit):
    """One configuration: a dict of the figures (or {'error': reason})."""
    th = _test_helpers()
    hosts = th.Hosts('b')
    reason = hosts.create()
    if reason:
        return {'error': reason}
    launched = []
    try:
        hosts.multicast(True)
        d = str(reserve_domain_id())
        env = th._env(d)
        if split:
            plant = Launched(['manipulator', '--only', 'manipulator_plant', '--domain-id', d],
                             env, prefix=hosts.prefix('A'))
            rest = Launched(['manipulator', '--without', 'manipulator_plant',
                             '--domain-id', d], env, prefix=hosts.prefix('B'))
            launched += [plant, rest]
        else:
            plant = Launched(['manipulator', '--domain-id', d], env, prefix=hosts.prefix('A'))
            launched.append(plant)
        probe = th.Probe(hosts.prefix('A'), env, 'diag')
        launched.append(probe.proc)
        if not plant.wait_line('graph ready after', 120):
            return {'error': f'{name}: the graph did not get ready in 120 s'}
        if limit:
            reason = hosts.limit(limit, *TBF)
            if reason:
                return {'error': reason}
        time.sleep(WARMUP_S)
        c0 = {h: hosts.counters(h) for h in 'AB'}
        k0, t0 = len(probe.diag), time.monotonic()
        time.sleep(WINDOW_S)
        wall = time.monotonic() - t0
        c1 = {h: hosts.counters(h) for h in 'AB'}
        diag = list(probe.diag[k0:])
        running = all(x.running() for x in launched)
        crashed = any('exited with code' in x.output() for x in launched)
    finally:
        th._stop(*launched)
        hosts.delete()
    p = _values(diag, 'manipulator_plant')
    jc = _values(diag, 'joint_controller')
    states = sum(_num(p, 'joint states'))
    answered = sum(_num(p, 'answered'))
    return {
        'answered': answered / states if states else float('nan'),
        'p50': _med(_num(p, 'answer latency p50 (us)')),
        'p99': max(_num(p, 'answer latency p99 (us)'), default=float('nan')),
        'holding s': float(sum(v.get('holding') == 'true' for v in p)),
        'js sent': _med(_num(p, 'joint_states out rate (Hz)')),
        'js received': _med(_num(jc, 'joint_states in rate (Hz)')),
        'cmd sent': _med(_num(jc, 'commands out rate (Hz)')),
        'cmd received': _med(_num(p, 'commands in rate (Hz)')),
        'diag received': len([x for x in diag if x['name'] in B_NODES]) / wall / len(B_NODES),
        'a to b kbit': (c1['A']['tx_bytes'] - c0['A']['tx_bytes']) * 8 / wall / 1e3,
        'b to a kbit': (c1['B']['tx_bytes'] - c0['B']['tx_bytes']) * 8 / wall / 1e3,
        'dropped': (c1['A']['dropped'] - c0['A']['dropped']
                    + c1['B']['dropped'] - c0['B']['dropped']) / wall,
        'ok': running and not crashed,
    }


def run():
    today = datetime.date.today().isoformat()
    columns = ['configuration', 'answered', 'latency p50 us', 'latency p99 us',
               'plant holding (s)', 'processes alive']
    loop = Table(f'Several hosts ({today}): plant -> controller answers (plant /diagnostics), '
                 f'joint mode idle, {WINDOW_S:.0f} s window', columns)
    topics = Table(f'Several hosts ({today}): what crosses the link, rates sent (publisher '
                   'diagnostics) / received (subscriber diagnostics on the other host)',
                   ['configuration', '/joint_states A->B Hz', '/forward_position_controller/'
                    'commands B->A Hz', '/diagnostics B->A per node /s', 'wire A->B kbit/s',
                    'wire B->A kbit/s', 'tbf drops /s'])
    if os.geteuid() != 0:
        loop.title += ' -- skipped: network namespaces need root'
        return [loop]
    for name, split, limit in CONFIGS:
        r = measure(name, split, limit)
        if 'error' in r:
            loop.rows.append([name, f'skipped: {r["error"]}', '', '', '', ''])
            continue
        loop.rows.append([name, r['answered'], r['p50'], r['p99'], r['holding s'],
                          'yes' if r['ok'] else 'NO'])
        if split:
            topics.rows.append([name, f'{r["js sent"]:.0f} / {r["js received"]:.0f}',
                                f'{r["cmd sent"]:.0f} / {r["cmd received"]:.0f}',
                                f'1 / {r["diag received"]:.2f}', r['a to b kbit'],
                                r['b to a kbit'], r['dropped']])
    return [loop, topics]
