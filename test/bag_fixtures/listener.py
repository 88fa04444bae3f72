"""Test subscriber process for the bag tests: raw messages received, written to a JSON file.

``python listener.py --out FILE --topic TOPIC:TYPE:QOS:COUNT …`` subscribes raw (depth 1000;
QOS ``reliable``, ``best_effort`` or ``latched``), prints ``ready`` and writes ``FILE.ready``
once subscribed, and exits when every topic has COUNT messages, after ``--timeout`` s, or on
SIGINT/SIGTERM. FILE gets
``{topic: [[receive_monotonic_ns, hex_of_cdr_bytes], ...]}``.
"""

import argparse
import importlib
import json
import signal
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from robolab_ros.ros.runtime import spin


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--topic', action='append', default=[])
    parser.add_argument('--out', required=True)
    parser.add_argument('--timeout', type=float, default=30.0)
    args = parser.parse_args()
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: context.try_shutdown())
    node = rclpy.create_node('bag_test_listener', context=context)
    got, want = {}, {}

    def callback(topic):
        def on_message(data):
            got[topic].append((time.monotonic_ns(), data))
            if all(len(got[t]) >= want[t] for t in want):
                context.try_shutdown()
        return on_message

    for spec in args.topic:
        topic, msgtype, qos, count = spec.rsplit(':', 3)
        pkg, kind, name = msgtype.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.{kind}'), name)
        profile = QoSProfile(
            depth=1000,
            reliability=(ReliabilityPolicy.BEST_EFFORT if qos == 'best_effort'
                         else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos == 'latched'
                        else DurabilityPolicy.VOLATILE))
        got[topic], want[topic] = [], int(count)
        node.create_subscription(cls, topic, callback(topic), profile, raw=True)
    node.create_timer(args.timeout, lambda: context.try_shutdown(),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    print('ready', flush=True)
    with open(args.out + '.ready', 'w') as f:  # for tests that cannot read the pipe yet
        f.write('ready\n')
    try:
        spin(node)
    except ExternalShutdownException:
        pass
    with open(args.out, 'w') as f:
        json.dump({t: [[ns, bytes(d).hex()] for ns, d in v] for t, v in got.items()}, f)
    node.destroy_node()
    context.try_shutdown()
    done = all(len(got[t]) >= want[t] for t in want)
    print(f'received {", ".join(f"{t} {len(v)}" for t, v in got.items())}', flush=True)
    return 0 if done else 1


if __name__ == '__main__':
    sys.exit(main())
