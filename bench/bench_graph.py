"""Graph benchmarks: plant throughput, /joint_states latency over DDS, CPU per node.

- Plant at ``real_time_factor: 0``: physics steps per wall second and the /joint_states rate
  a subscriber in another process receives.
- One-way latency plant -> subscriber process (median, p99) beside a bare rclpy publisher of
  the same 7-joint JointState at the same 500 Hz, measured in the same run: the plant runs in
  this process (its publisher wrapped to log the wall time of each publish), the subscriber
  is ``bench.latency_sub`` in another process (the project's executor, depth 100, as the
  controllers subscribe).
- CPU share of each node process of ``robolab launch manipulator`` at real time.
"""

import json
import os
import tempfile
import threading
import time

import numpy as np

from bench.common import Table
from robolab_ros.launch.harness import (Launched, graph_env, reserve_domain_id, start_process,
                                        stop_process)


def _start(args, env):
    return start_process(['python', *args], env, capture=False)


def _collect(domain, topic, seconds, before=None):
    """Run bench.latency_sub for ``seconds``; return its [(stamp_ns, recv_ns)] log."""
    out = tempfile.mktemp(suffix='.json')
    sub = _start(['-m', 'bench.latency_sub', topic, out], graph_env(domain))
    time.sleep(2.0)  # discovery
    if before:
        before()
    time.sleep(seconds)
    stop_process(sub)
    with open(out) as f:
        return json.load(f)


def plant_throughput(seconds=5.0):
    d = reserve_domain_id()
    plant = _start(['-m', 'sim_nodes.manipulator_plant', '--ros-args', '-p',
                    'real_time_factor:=0.0'], graph_env(d))
    try:
        log = _collect(d, '/joint_states', seconds)
    finally:
        stop_process(plant)
    stamps = np.array([s for s, _ in log]) * 1e-9
    recv = np.array([r for _, r in log]) * 1e-9
    wall = recv[-1] - recv[0]
    steps_per_s = (stamps[-1] - stamps[0]) / 0.001 / wall
    sim_span = stamps[-1] - stamps[0]
    return Table('manipulator_plant, real_time_factor 0 (iiwa, 1 ms step)',
                 ['physics steps / wall s', 'real-time factor', '/joint_states received / wall s',
                  'received / sim s (500 published)'],
                 [[steps_per_s, sim_span / wall, len(log) / wall, len(log) / sim_span]])


def latency(seconds=8.0):
    import rclpy
    from sensor_msgs.msg import JointState

    from robolab_ros.ros.runtime import make_executor
    from sim_nodes.manipulator_plant import ManipulatorPlant

    d = reserve_domain_id()
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', OPENBLAS_NUM_THREADS='1')
    rows = []
    for kind in ('manipulator_plant', 'bare rclpy publisher'):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=d, args=['--ros-args', '-p', 'real_time_factor:=1.0'])
        sent = {}
        stop = threading.Event()
        if kind == 'manipulator_plant':
            node = ManipulatorPlant(context=ctx)
            real_pub = node.js_pub

            class Logged:
                def publish(self, msg):
                    sent[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = \
                        time.time_ns()
                    real_pub.publish(msg)
            node.js_pub = Logged()
            executor = make_executor(ctx)
            executor.add_node(node)

            def run():
                node.loop(executor, keep_going=lambda: not stop.is_set())
        else:
            node = rclpy.create_node('bare_publisher', context=ctx)
            pub = node.create_publisher(JointState, '/joint_states', 10)
            msg = JointState(name=[f'j{i}' for i in range(7)], position=[0.1] * 7,
                             velocity=[0.2] * 7, effort=[0.3] * 7)

            def run():
                k = 0
                t0 = time.monotonic()
                while not stop.is_set():
                    k += 1
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 2_000_000,
                                                                           1_000_000_000)
                    sent[k * 2_000_000] = time.time_ns()
                    pub.publish(msg)
                    ahead = t0 + k * 0.002 - time.monotonic()
                    if ahead > 0:
                        time.sleep(ahead)
        th = threading.Thread(target=run, daemon=True)
        th.start()
        log = _collect(d, '/joint_states', seconds)
        stop.set()
        th.join(5)
        node.destroy_node()
        ctx.try_shutdown()
        lat = np.array([(r - sent[s]) / 1e6 for s, r in log if s in sent])
        rows.append([kind, len(lat), float(np.median(lat)), float(np.percentile(lat, 99))])
    ratio_p50 = rows[0][2] / rows[1][2]
    ratio_p99 = rows[0][3] / rows[1][3]
    rows.append(['ratio plant / bare', '', ratio_p50, ratio_p99])
    return Table('/joint_states one-way latency to another process (500 Hz, 7 joints), ms',
                 ['publisher', 'samples', 'median ms', 'p99 ms'], rows)


def cpu_share(seconds=5.0):
    d = reserve_domain_id()
    launched = Launched(['manipulator', '--domain-id', str(d)], graph_env(d))
    from robolab_ros.launch.manipulator import GRAPH
    t_end = time.monotonic() + 30
    while len(launched.pids()) < len(GRAPH.nodes) and time.monotonic() < t_end:
        time.sleep(0.1)
    pids = launched.pids()
    time.sleep(8.0)  # past every node's start-up (imports, model loading)
    tick = os.sysconf('SC_CLK_TCK')

    def cpu(pid):
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / tick
    c0 = {n: cpu(p) for n, p in pids.items()}
    w0 = time.monotonic()
    time.sleep(seconds)
    c1 = {n: cpu(p) for n, p in pids.items()}
    w1 = time.monotonic()
    launched.stop()
    rows = [[n, 100.0 * (c1[n] - c0[n]) / (w1 - w0)] for n in pids]
    return Table('CPU share per node process, manipulator graph at real time '
                 '(% of one core)', ['node', 'CPU %'], rows)


def run():
    return [plant_throughput(), latency(), cpu_share()]
