"""Bench helper process: subscribe to a JointState topic the way a controller does (the
project's executor, reliable, depth 100) and log (stamp ns, receive wall ns) to a JSON file
when stopped (SIGINT/SIGTERM). Usage: python -m bench.latency_sub TOPIC OUT.json
"""

import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

from robolab_ros.ros.runtime import run_node


def main():
    topic, out = sys.argv[1], sys.argv[2]
    log = []

    def factory():
        node = rclpy.create_node('latency_sub')
        node.create_subscription(
            JointState, topic,
            lambda m: log.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                                  time.time_ns())), 100)
        return node

    code = run_node(factory, args=[])
    with open(out, 'w') as f:
        json.dump(log, f)
    return code


if __name__ == '__main__':
    sys.exit(main())
