"""Test publisher process for the bag tests: deterministic message streams on several topics.

``python talker.py --stream TOPIC:KIND:COUNT:RATE:QOS[:DELAY] …``

KIND is ``js`` (sensor_msgs/JointState, 7 joints, position[k] = i + 0.1 k), ``jsraw`` (one
pre-serialized JointState published COUNT times: for rate benchmarks), ``twist``
(geometry_msgs/TwistStamped, linear.x = i), ``int`` (std_msgs/Int32, data = i) or ``string``
(std_msgs/String, data = 'latched i'). QOS is ``reliable``, ``best_effort`` or ``latched``
(reliable + transient local, depth 1, published at once without waiting for a subscriber).
The other streams (keep last ``--depth``, default 100) start DELAY s after launch (the topic
appears then), wait up to ``--wait`` s for a matched subscription, publish COUNT messages at
RATE Hz (0 = as fast as possible) and wait for reliable acknowledgement. Prints
``done TOPIC COUNT SECONDS`` per stream; exit code 1 if a stream found no subscriber.
"""

import argparse
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

JOINTS = [f'j{k}' for k in range(7)]


def make_message(kind, i):
    if kind in ('js', 'jsraw'):
        from sensor_msgs.msg import JointState

        msg = JointState(name=JOINTS, position=[i + 0.1 * k for k in range(7)],
                         velocity=[-float(i)] * 7)
        msg.header.stamp.sec = i
        msg.header.frame_id = 'talker'
        return msg
    if kind == 'twist':
        from geometry_msgs.msg import TwistStamped

        msg = TwistStamped()
        msg.twist.linear.x = float(i)
        return msg
    if kind == 'int':
        from std_msgs.msg import Int32

        return Int32(data=i)
    if kind == 'string':
        from std_msgs.msg import String

        return String(data=f'latched {i}')
    raise SystemExit(f'unknown kind {kind}')


def profile(qos, depth):
    if qos == 'latched':
        return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rel = ReliabilityPolicy.BEST_EFFORT if qos == 'best_effort' else ReliabilityPolicy.RELIABLE
    return QoSProfile(depth=depth, reliability=rel)


def run_stream(node, spec, wait, depth, results):
    parts = spec.split(':')
    topic, kind, count, rate, qos = parts[:5]
    delay = float(parts[5]) if len(parts) > 5 else 0.0
    count, rate = int(count), float(rate)
    time.sleep(delay)
    pub = node.create_publisher(type(make_message(kind, 0)), topic, profile(qos, depth))
    if qos != 'latched':
        deadline = time.monotonic() + wait
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                results[topic] = None
                print(f'no subscriber on {topic}', flush=True)
                return
            time.sleep(0.01)
        time.sleep(0.1)  # let the subscriber side match too (best effort)
    if kind == 'jsraw':
        from rclpy.serialization import serialize_message

        raw = serialize_message(make_message(kind, 0))
    t0 = time.monotonic()
    for i in range(count):
        if rate > 0:
            ahead = t0 + i / rate - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        pub.publish(raw if kind == 'jsraw' else make_message(kind, i))
    elapsed = time.monotonic() - t0
    if qos != 'best_effort':
        pub.wait_for_all_acked(Duration(seconds=10))
    results[topic] = elapsed
    print(f'done {topic} {count} {elapsed:.3f}', flush=True)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--stream', action='append', default=[])
    parser.add_argument('--wait', type=float, default=15.0)
    parser.add_argument('--linger', type=float, default=0.3)
    parser.add_argument('--depth', type=int, default=100, help='publisher history depth')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('bag_test_talker')
    results = {}
    threads = [threading.Thread(target=run_stream, args=(node, s, args.wait, args.depth, results))
               for s in args.stream]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    time.sleep(args.linger)
    node.destroy_node()
    rclpy.try_shutdown()
    return 1 if any(v is None for v in results.values()) else 0


if __name__ == '__main__':
    sys.exit(main())
