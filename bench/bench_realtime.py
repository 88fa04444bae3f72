"""Real time, side by side in one run (issue "Real time"): the manipulator graph in lock-step
and at real time, beside a bare rclpy pair as the floor.

For each configuration ``robolab launch manipulator`` runs on its own domain; after a warm-up
the CPU of every node process is read from /proc (utime + stime, as
``shared/tools/graph-cpu`` does) over a fixed wall window, while this process collects the
plant's ``/diagnostics``: the fraction of joint states that got a fresh command before the
next one, and the closed-loop delay (a joint state's publication -> the DDS source time of
the command that answers it, as the plant takes it; the median of the per-second p50 and the
largest per-second p99). The floor is ``bench.rt_pair``: a 500 Hz JointState publisher and
an echoing subscriber (its delay is the round trip).

The endpoint rows hold the pose in ``endpoint_position`` / ``endpoint_force`` mode with the
torque laws and full dynamics: every tick computes the whole law, as while executing.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench.common import Table
from robolab_ros.launch.harness import (Launched, Monitor, graph_env, reserve_domain_id,
                                        stop_process)

WARMUP_S = 8.0
WINDOW_S = 30.0
TICK = os.sysconf('SC_CLK_TCK')

CONFIGS = (
    ('joint mode idle, lock-step', ('manipulator_plant.lockstep=true',)),
    ('joint mode idle, real time', ()),
    ('joint mode idle, real time, thread_priority 0',
     ('/**.thread_priority=0',)),
    ('joint mode idle, effort interface', ('/**.command_interface=effort',)),
    ('endpoint position §3.4, velocity interface',
     ('/**.mode=endpoint_position', '/**.command_interface=velocity')),
    ('endpoint torque §3.5, full dynamics',
     ('/**.mode=endpoint_position', '/**.command_interface=effort',
      'endpoint_controller.dynamics=full')),
    ('endpoint force §3.6, effort', ('/**.mode=endpoint_force', '/**.command_interface=effort')),
    ('endpoint force §3.7, velocity interface',
     ('/**.mode=endpoint_force', '/**.command_interface=velocity')),
)


def _cpu_ticks(pid):
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f'/proc/{p}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
            total += int(fields[11]) + int(fields[12])
            with open(f'/proc/{p}/task/{p}/children') as f:
                todo += [int(c) for c in f.read().split()]
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            pass
    return total


def graph_row(name, sets):
    from diagnostic_msgs.msg import DiagnosticArray

    from robolab_ros.ros.qos import DIAGNOSTICS_QOS
    from robolab_ros.ros.topics import DIAGNOSTICS
    domain = reserve_domain_id()
    mon = Monitor(domain, 'bench_realtime')
    mon.record(DiagnosticArray, DIAGNOSTICS, qos=DIAGNOSTICS_QOS)
    args = ['manipulator', '--domain-id', str(domain)]
    for s in sets:
        args += ['--set', s]
    launched = Launched(args, graph_env(domain))
    try:
        time.sleep(WARMUP_S)
        pids = launched.pids()
        c0 = {n: _cpu_ticks(p) for n, p in pids.items()}
        t0 = time.monotonic()
        mon.clear(DIAGNOSTICS)
        time.sleep(WINDOW_S)
        wall = time.monotonic() - t0
        cpu = {n: (_cpu_ticks(p) - c0[n]) / TICK / wall * 100 for n, p in pids.items()}
        plant = [{kv.key: kv.value for kv in st.values} for msg in mon.messages(DIAGNOSTICS)
                 for st in msg.status if st.name == 'manipulator_plant']
    finally:
        launched.stop()
        mon.close()
    states = sum(int(d.get('joint states', 0)) for d in plant)
    answered = sum(int(d.get('answered', 0)) for d in plant)
    p50 = [float(d['answer latency p50 (us)']) for d in plant
           if 'answer latency p50 (us)' in d]
    p99 = [float(d['answer latency p99 (us)']) for d in plant
           if 'answer latency p99 (us)' in d]
    return [name, cpu.get('manipulator_plant', 0.0), cpu.get('joint_controller', 0.0),
            cpu.get('endpoint_controller', 0.0), cpu.get('manipulator_planner', 0.0),
            cpu.get('trajectory_generator', 0.0), sum(cpu.values()),
            answered / states if states else float('nan'),
            float(np.median(p50)) if p50 else float('nan'), max(p99) if p99 else float('nan')]


def pair_row():
    domain = reserve_domain_id()
    env = graph_env(domain)
    out = tempfile.mktemp(suffix='.json')
    echo = subprocess.Popen([sys.executable, '-m', 'bench.rt_pair', 'echo'], env=env,
                            start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    pub = subprocess.Popen([sys.executable, '-m', 'bench.rt_pair', 'pub',
                            str(WARMUP_S + WINDOW_S), out], env=env, start_new_session=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(WARMUP_S)
        c0 = (_cpu_ticks(pub.pid), _cpu_ticks(echo.pid))
        t0 = time.monotonic()
        time.sleep(WINDOW_S)
        wall = time.monotonic() - t0
        c1 = (_cpu_ticks(pub.pid), _cpu_ticks(echo.pid))
        pub.wait(30)
    finally:
        stop_process(pub)
        stop_process(echo)
    with open(out) as f:
        res = json.load(f)
    rtt = np.array(res['rtt_ns']) / 1e3
    cpu = [(b - a) / TICK / wall * 100 for a, b in zip(c0, c1)]
    return ['bare rclpy pair (500 Hz publisher + echo)', cpu[0], cpu[1], float('nan'),
            float('nan'), float('nan'), sum(cpu), len(rtt) / max(res['sent'], 1),
            float(np.percentile(rtt, 50)), float(np.percentile(rtt, 99))]


def run():
    rows = [pair_row()] + [graph_row(name, sets) for name, sets in CONFIGS]
    return [Table(f'Real time: CPU per node (% of one core, {WINDOW_S:.0f} s window), answered '
                  'fraction and closed-loop delay (plant diagnostics); the pair: publisher / '
                  'echo CPU, round trip',
                  ['configuration', 'plant', 'joint ctrl', 'endpoint ctrl', 'planner',
                   'generator', 'total', 'answered', 'delay p50 us', 'delay p99 us'], rows)]
